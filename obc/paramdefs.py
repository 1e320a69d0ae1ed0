"""The OBC's parameters: the control law's, the radio and telemetry rates, the autopilot's.

A law declares its own (:attr:`obc.laws.base.Law.params`: the paper's law ``PUR_*``); the
autopilot's gains and limits (6-DOF airframes) are declared beside the autopilot in
:mod:`obc.autopilot`; they are joined here in that order, which is the MAVLink param_index.
Names are MAVLink param_ids (at most 16 characters).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from obc.laws import registry
from obc.params import ParamRejected, ParamSpec, ParamTable

# What every OBC has whatever law it flies: its radio and telemetry rates.
OBC_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("RAD_BCAST_HZ", 2.0, "Hz", 0.1, 20.0,
              "rate of this UAV's own-state broadcast (GLOBAL_POSITION_INT) on the radio"),
    ParamSpec("TEL_UDP_HZ", 4.0, "Hz", 0.0, 50.0,
              "telemetry rate to ground stations on UDP (0 = heartbeats only)"),
    ParamSpec("TEL_RADIO_HZ", 0.5, "Hz", 0.0, 10.0,
              "telemetry rate (VFR_HUD, ATTITUDE) to the ground station on the radio"),
)


def param_specs(model: str, overrides: Mapping[str, float] | None = None,
                law: str = registry.DEFAULT) -> list[ParamSpec]:
    """Every parameter of an OBC flying `model` with `law`, scenario defaults applied."""
    specs = [*registry.load(law).params, *OBC_PARAMS]
    if model == "sixdof":
        from obc.autopilot import AUTOPILOT_PARAMS

        specs.extend(AUTOPILOT_PARAMS)
    if overrides:
        by_name = {s.name: s for s in specs}
        unknown = sorted(set(overrides) - set(by_name))
        if unknown:
            raise ValueError(f"unknown parameters {', '.join(unknown)}")
        specs = [dataclasses.replace(s, default=float(overrides[s.name]))
                 if s.name in overrides else s for s in specs]
    return specs


def new_table(model: str, defaults: Mapping[str, float] | None = None,
              values: Mapping[str, float] | None = None, law: str = registry.DEFAULT
              ) -> ParamTable:
    """A table with scenario defaults, then persisted/tuned `values` applied on top."""
    table = ParamTable(param_specs(model, defaults, law))
    for name, value in (values or {}).items():
        table.set(name, value)
    return table


def accepted_values(model: str, defaults: Mapping[str, float] | None,
                    values: Mapping[str, float], law: str = registry.DEFAULT
                    ) -> tuple[dict[str, float], list[str]]:
    """The persisted `values` a table would take, and why it refuses the others."""
    table = ParamTable(param_specs(model, defaults, law))
    ok: dict[str, float] = {}
    problems: list[str] = []
    for name, value in values.items():
        try:
            ok[name] = table.set(name, value)
        except ParamRejected as exc:
            problems.append(f"persisted value skipped: {exc}")
    return ok, problems
