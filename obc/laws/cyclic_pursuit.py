"""The paper's law as a plug-in: bearing-only cyclic pursuit (Daingade et al., ICC 2015).

Each update: ``phi_i = (1 - rho) phi_it + rho phi_i(i+1)`` and ``omega_i = k phi_i``
(:mod:`obc.pursuit`), from the vision sensor's bearing of the target and the bearing of UAV
i + 1 computed from its broadcast position. Modes (reported to the ground stations and journaled
when they change):

``pursuit``      target seen and neighbour heard: the paper's law with the UAV's rho.
``blind``        no fresh target sighting (older than PUR_TGT_TMO): rho = 1, follow the
                 neighbour only (the paper's limited-information rule).
``target-only``  the neighbour is silent (no broadcast younger than PUR_NBR_TMO): rho = 0,
                 pursue the target alone; the UAV then orbits the target at V / (k pi/2) until
                 the neighbour is heard again.
``hold``         neither: keep the last turn-rate command (a steady loiter circle).

The 6-DOF autopilot flies the virtual-leader bearing phi_i as its course error (``bearing_rad``,
paper Sec. IV); the kinematic airframe the turn rate. Its formation (which depends on the
winding d the swarm settles into) is predicted by :mod:`obc.formation`, which the reports use.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from obc import pursuit
from obc.laws.base import BatchInputs, LawBase, LawContext, LawInputs, LawOutput
from obc.params import ParamSpec
from wire.hil import TELEMETRY_PHI_NAME, TELEMETRY_RHO_USED_NAME
from wire.modes import BLIND, HOLD, PURSUIT, TARGET_ONLY

if TYPE_CHECKING:  # numpy is imported only by the batch path, when it runs
    from numpy.typing import NDArray

PHI_NAME = TELEMETRY_PHI_NAME.decode()
RHO_USED_NAME = TELEMETRY_RHO_USED_NAME.decode()


@dataclass(frozen=True, slots=True)
class Held:
    """The last command: what ``hold`` keeps flying."""

    phi_rad: float
    omega_radps: float
    rho_used: float


class CyclicPursuit(LawBase):
    name: ClassVar[str] = "cyclic-pursuit"
    summary: ClassVar[str] = ("the paper's bearing-only cyclic pursuit: omega = k ((1 - rho) "
                              "phi_target + rho phi_next)")
    params: ClassVar[tuple[ParamSpec, ...]] = (
        ParamSpec("PUR_RHO", 0.5, "", 0.001, 1.0,
                  "pursuit gain rho_i: weight of the neighbour's bearing against the target's"),
        ParamSpec("PUR_K", 0.1, "1/s", 0.0001, 2.0, "controller gain k of omega = k * phi"),
        ParamSpec("PUR_OMEGA_MAX", 0.0, "rad/s", 0.0, 10.0,
                  "turn-rate bound of the pursuit law (0 = none)"),
        ParamSpec("PUR_RATE_HZ", 1.0, "Hz", 0.1, 50.0,
                  "update rate of the pursuit law (the paper's 1 Hz)"),
        ParamSpec("PUR_NEAR_M", 0.0, "m", 0.0, 10000.0,
                  "range schedule: rho * min(1, near / range) beyond this range (0 = off)"),
        ParamSpec("PUR_TGT_TMO", 2.5, "s", 0.1, 60.0,
                  "a target sighting older than this counts as 'cannot see the target' "
                  "(rho = 1)"),
        ParamSpec("PUR_NBR_TMO", 5.0, "s", 0.1, 60.0,
                  "a neighbour broadcast older than this counts as silent (target-only "
                  "fallback)"),
    )
    rate_param: ClassVar[str] = "PUR_RATE_HZ"

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int]:
        return frozenset({next_uav(ctx.sysid, ctx.n_uavs)})

    def idle_telemetry(self, params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        return ((PHI_NAME, 0.0), (RHO_USED_NAME, params["PUR_RHO"]))

    def update(self, inputs: LawInputs, params: Mapping[str, float], state: Held | None
               ) -> tuple[LawOutput, Held]:
        own, target = inputs.own, inputs.target
        phi_t = None
        range_m = None
        if target.bearing_rad is not None and target.bearing_age_s is not None \
                and target.bearing_age_s <= params["PUR_TGT_TMO"]:
            phi_t = target.bearing_rad
            range_m = target.range_m
        phi_n = None
        nbr = inputs.neighbour(next_uav(inputs.sysid, inputs.n_uavs))
        if nbr is not None and nbr.age_s <= params["PUR_NBR_TMO"]:
            los = math.atan2(nbr.north_m - own.north_m, nbr.east_m - own.east_m)
            phi_n = pursuit.bearing(los, own.course_rad)

        rho_param = params["PUR_RHO"]
        if phi_t is not None and phi_n is not None:
            mode = PURSUIT
            near = params["PUR_NEAR_M"] or None
            rho = pursuit.effective_rho(rho_param, True, range_m, near)
        elif phi_n is not None:
            mode, rho = BLIND, 1.0
        elif phi_t is not None:
            mode, rho = TARGET_ONLY, 0.0
        else:
            held = state if state is not None else Held(0.0, 0.0, rho_param)
            return _output(HOLD, held), held
        phi = pursuit.virtual_leader_bearing(phi_t or 0.0, phi_n or 0.0, rho)
        omega = pursuit.turn_rate(phi, params["PUR_K"], params["PUR_OMEGA_MAX"] or None)
        held = Held(float(phi), float(omega), float(rho))
        return _output(mode, held), held


    def update_batch(self, inputs: BatchInputs, params: Mapping[str, Any], state: None
                     ) -> tuple[Any, None, None]:
        """:meth:`update` for every UAV of many runs (every neighbour heard, as at the unicycle
        level; a UAV that does not see the target is blind)."""
        import numpy as np

        east, north, course = inputs.east_m, inputs.north_m, inputs.course_rad
        nxt = np.roll(np.arange(east.shape[-1]), -1)
        phi_n = pursuit.bearing(pursuit.line_of_sight(east, north, east[..., nxt],
                                                      north[..., nxt]), course)
        sees = np.isfinite(inputs.target_bearing_rad)
        near = params["PUR_NEAR_M"]
        scheduled: NDArray[np.bool_] = near > 0
        rho = pursuit.effective_rho(params["PUR_RHO"], sees, inputs.target_range_m,
                                    None) if inputs.target_range_m is None else np.where(
            scheduled, pursuit.effective_rho(params["PUR_RHO"], sees, inputs.target_range_m,
                                             np.where(scheduled, near, 1.0)),
            pursuit.effective_rho(params["PUR_RHO"], sees))
        phi = pursuit.virtual_leader_bearing(np.where(sees, inputs.target_bearing_rad, 0.0),
                                             phi_n, rho)
        omega = np.multiply(params["PUR_K"], phi)
        omax = params["PUR_OMEGA_MAX"]
        omega = np.where(omax > 0, np.minimum(omega, omax), omega)
        return omega, None, None


def next_uav(sysid: int, n_uavs: int) -> int:
    """The UAV that UAV `sysid` pursues: i + 1 (mod n)."""
    return sysid % n_uavs + 1


def _output(mode: str, held: Held) -> LawOutput:
    return LawOutput(mode, held.omega_radps, bearing_rad=held.phi_rad,
                     telemetry=((PHI_NAME, math.degrees(held.phi_rad)),
                                (RHO_USED_NAME, held.rho_used)))
