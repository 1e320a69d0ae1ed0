"""The scenario's control law: ``control: {law: NAME, params: {PARAM: value}}``.

``law`` (declared on :class:`obc.config.ObcConfig`, whose choices and check are the
registry's) selects a law (:mod:`obc.laws.registry`: a built-in, an installed entry point or
``package.module:Class``); ``params`` sets any OBC parameter of that law, of the radio and
telemetry rates and, for the 6-DOF model, of the autopilot, as one number for every UAV or a
list of one number per UAV. Each value is checked against the parameter's declared range when
the scenario loads, so a value the OBC would refuse stops the run before it starts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from obc.params import ParamSpec
from swarm.scenario.schema import ConfigError


def parse_params(raw: object, source: str, where: str, specs: list[ParamSpec], n: int
                 ) -> dict[str, tuple[float, ...]]:
    """``control.params``: each name's value per UAV (n entries), checked against `specs`."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ConfigError(source, where, raw, "a mapping of OBC parameter names to values")
    by_name = {s.name: s for s in specs}
    out: dict[str, tuple[float, ...]] = {}
    for name, value in raw.items():
        at = f"{where}.{name}"
        spec = by_name.get(str(name))
        if spec is None:
            raise ConfigError(source, at, value, "a parameter of this law, the radio or the "
                              f"autopilot: {', '.join(by_name)}")
        values = value if isinstance(value, list) else [value] * n
        if len(values) != n:
            raise ConfigError(source, at, value, f"one number, or a list of {n} (one per UAV)")
        out[spec.name] = tuple(_checked(spec, v, source, at) for v in values)
    return out


def _checked(spec: ParamSpec, value: object, source: str, where: str) -> float:
    allowed = f"a number in [{spec.lo:g}, {spec.hi:g}] {spec.unit}".rstrip() \
        + (", an integer" if spec.integer else "") + f" ({spec.doc})"
    if isinstance(value, bool) or not isinstance(value, int | float) \
            or not math.isfinite(value) or not spec.lo <= value <= spec.hi \
            or (spec.integer and value != round(value)):
        raise ConfigError(source, where, value, allowed)
    return float(value)
