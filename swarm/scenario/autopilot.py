"""The autopilot a scenario's airframe gets: trim, linearise, design (sim.trim -> obc design).

The scenario wiring calls it for a 6-DOF run whose gains are not given, `swarm airframe` to
print them; it joins the simulator's trim to the OBC's loop design, which never import each
other.
"""

from __future__ import annotations

from obc.autopilot_design import DesignChoices, Gains, SurfaceLimits, design_gains
from sim.airframe import Airframe
from sim.trim import Trim, transfer_functions, trim
from wire.plant import PlantModel


def design_autopilot(
    af: Airframe, airspeed_mps: float, rho_kgm3: float, choices: DesignChoices | None = None
) -> tuple[Trim, PlantModel, Gains]:
    """Trim `af`, linearise it and design the autopilot gains (sim.trim -> obc design)."""
    t = trim(af, airspeed_mps, rho_kgm3)
    tf = transfer_functions(af, t)
    limits = SurfaceLimits(
        af.aileron_max_rad, af.elevator_max_rad, af.rudder_max_rad, af.elevon_max_rad
    )
    gains = design_gains(tf, limits, choices)
    return t, tf, gains
