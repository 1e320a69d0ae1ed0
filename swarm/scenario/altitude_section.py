"""The scenario's flight altitudes: ``agents.altitude``, m above home, one per UAV.

Three spellings: one number (every UAV at it), a list of one number per UAV, or altitude
layers ``{base: B, step: S}`` (UAV i at B + (i - 1) S, :class:`Layers`). Every altitude lies in
the range ``agents.altitude`` declares (``swarm.scenario.model.Agents``); a layer stack is
checked at its top and bottom UAV, so the message names the base and step that put a UAV out
of range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from swarm.scenario.schema import ConfigError, Section, check_float, check_float_list
from wire.settings import Declared, about, declared

DEFAULT_ALTITUDE_M = 100.0
MAX_ALTITUDE_M = 10000.0


@dataclass(frozen=True)
class Layers:
    """``agents.altitude: {base: B, step: S}``: the keys' declarations (the reader resolves
    them into one altitude per UAV)."""

    base_m: float = field(metadata=about("UAV 1's altitude above home", unit="m", lo=0.0,
                                         hi=MAX_ALTITUDE_M, key="base"))
    step_m: float = field(metadata=about("how much higher each next UAV flies (below 0: lower)",
                                         unit="m", key="step"))


def parse_altitude(value: object, source: str, where: str, n: int, decl: Declared
                   ) -> tuple[float, ...]:
    """The altitude of each of the `n` UAVs (m above home), each within the bounds of `decl`
    (``agents.altitude``'s declaration); ConfigError naming the field."""
    s = decl.setting
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError(source, where, value, f"one altitude per UAV ({n} numbers)")
        return tuple(check_float_list(value, source, where, **decl.bounds()))
    if isinstance(value, dict):
        sec = Section(value, source, where)
        base, step = (sec.take_declared(d) for d in declared(Layers))
        sec.finish()
        layers = tuple(base + i * step for i in range(n))
        if not all(s.admits(x) for x in (min(layers), max(layers))):
            raise ConfigError(source, where, value,
                              f"layers within {s.interval()} {s.unit} (UAV {n} would fly at "
                              f"{layers[-1]:g} {s.unit})")
        return layers
    if isinstance(value, int | float) and not isinstance(value, bool):
        one = check_float(value, source, where, **decl.bounds())
        return (one,) * n
    raise ConfigError(source, where, value,
                      f"a number in {s.interval()} {s.unit}, a list of one per UAV, or "
                      "{base: B, step: S} (UAV i at B + (i - 1) S)")


def altitude_to_yaml(altitudes_m: tuple[float, ...]) -> float | list[float]:
    """The resolved altitudes as a scenario file says them: one number when all are equal."""
    if len(set(altitudes_m)) == 1:
        return altitudes_m[0]
    return list(altitudes_m)


def layers_middle_m(altitudes_m: tuple[float, ...]) -> float:
    """Half-way between the lowest and the highest UAV (the mean of evenly spaced layers;
    exactly the altitude when all UAVs share one)."""
    return 0.5 * (min(altitudes_m) + max(altitudes_m))
