"""The scenario's flight altitudes: ``agents.altitude``, m above home, one per UAV.

Three spellings: one number (every UAV at it), a list of one number per UAV, or altitude
layers ``{base: B, step: S}`` (UAV i at B + (i - 1) S). Every altitude lies in
[0, ``MAX_ALTITUDE_M``] m; a layer stack is checked at its top and bottom UAV, so the message
names the base and step that put a UAV out of range.
"""

from __future__ import annotations

from swarm.scenario.schema import ConfigError, Section, check_float, check_float_list

DEFAULT_ALTITUDE_M = 100.0
MAX_ALTITUDE_M = 10000.0
_ALLOWED = (f"a number in [0, {MAX_ALTITUDE_M:g}] m, a list of one per UAV, or "
            "{base: B, step: S} (UAV i at B + (i - 1) S)")


def parse_altitude(value: object, source: str, where: str, n: int) -> tuple[float, ...]:
    """The altitude of each of the `n` UAVs (m above home); ConfigError naming the field."""
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError(source, where, value, f"one altitude per UAV ({n} numbers)")
        return tuple(check_float_list(value, source, where, lo=0.0, hi=MAX_ALTITUDE_M,
                                      unit="m"))
    if isinstance(value, dict):
        sec = Section(value, source, where)
        base = sec.take_float("base", lo=0.0, hi=MAX_ALTITUDE_M, unit="m")
        step = sec.take_float("step", unit="m")
        sec.finish()
        layers = tuple(base + i * step for i in range(n))
        if not 0.0 <= min(layers) <= max(layers) <= MAX_ALTITUDE_M:
            raise ConfigError(source, where, value,
                              f"layers within [0, {MAX_ALTITUDE_M:g}] m (UAV {n} would fly at "
                              f"{layers[-1]:g} m)")
        return layers
    if isinstance(value, int | float) and not isinstance(value, bool):
        one = check_float(value, source, where, lo=0.0, hi=MAX_ALTITUDE_M, unit="m")
        return (one,) * n
    raise ConfigError(source, where, value, _ALLOWED)


def altitude_to_yaml(altitudes_m: tuple[float, ...]) -> float | list[float]:
    """The resolved altitudes as a scenario file says them: one number when all are equal."""
    if len(set(altitudes_m)) == 1:
        return altitudes_m[0]
    return list(altitudes_m)


def layers_middle_m(altitudes_m: tuple[float, ...]) -> float:
    """Half-way between the lowest and the highest UAV (the mean of evenly spaced layers;
    exactly the altitude when all UAVs share one)."""
    return 0.5 * (min(altitudes_m) + max(altitudes_m))
