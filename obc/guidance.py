"""One update of the pursuit law from what the OBC knows, with its fallbacks.

Modes (reported to the ground station and journaled when they change):

``pursuit``      target seen and neighbour heard: the paper's law with the UAV's rho.
``blind``        no fresh target sighting (older than PUR_TGT_TMO): rho = 1, follow the
                 neighbour only (the paper's limited-information rule).
``target-only``  the neighbour is silent (no broadcast younger than PUR_NBR_TMO): rho = 0,
                 pursue the target alone; the UAV then orbits the target at V / (k pi/2) until
                 the neighbour is heard again.
``hold``         neither: keep the last turn-rate command (a steady loiter circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from link.modes import BLIND, HOLD, PURSUIT, TARGET_ONLY
from obc import pursuit
from obc.navigation import NavState
from obc.neighbours import Estimate


@dataclass(frozen=True)
class Sighting:
    """The vision sensor's last report of the target."""

    time_s: float
    bearing_rad: float  # paper convention: CCW from the nose, [0, 2 pi)
    course_at_sighting_rad: float  # own course when it was taken
    range_m: float | None


@dataclass(frozen=True)
class GuidanceParams:
    rho: float
    k: float
    omega_max_radps: float | None
    near_m: float | None
    target_timeout_s: float


@dataclass(frozen=True)
class Command:
    mode: str
    phi_rad: float  # virtual-leader bearing (the 6-DOF autopilot's lateral input)
    omega_radps: float  # k * phi (the kinematic airframe's command)
    rho_used: float
    phi_target_rad: float | None
    phi_neighbour_rad: float | None


def update(nav: NavState, sighting: Sighting | None, neighbour: Estimate | None,
           p: GuidanceParams, previous: Command | None) -> Command:
    now = nav.time_s
    phi_t = None
    range_m = None
    if sighting is not None and now - sighting.time_s <= p.target_timeout_s:
        # The sighting is up to a vision period old: turn it by how far the UAV has turned since.
        phi_t = pursuit.wrap_2pi(sighting.bearing_rad
                                 - (nav.course_rad - sighting.course_at_sighting_rad))
        range_m = sighting.range_m
    phi_n = None
    if neighbour is not None:
        los = math.atan2(neighbour.north_m - nav.north_m, neighbour.east_m - nav.east_m)
        phi_n = pursuit.bearing(los, nav.course_rad)

    if phi_t is not None and phi_n is not None:
        mode = PURSUIT
        rho = pursuit.effective_rho(p.rho, True, range_m, p.near_m)
    elif phi_n is not None:
        mode, rho = BLIND, 1.0
    elif phi_t is not None:
        mode, rho = TARGET_ONLY, 0.0
    else:
        if previous is not None:
            return Command(HOLD, previous.phi_rad, previous.omega_radps, previous.rho_used,
                           None, None)
        return Command(HOLD, 0.0, 0.0, p.rho, None, None)
    phi = pursuit.virtual_leader_bearing(phi_t or 0.0, phi_n or 0.0, rho)
    omega = pursuit.turn_rate(phi, p.k, p.omega_max_radps)
    return Command(mode, float(phi), float(omega), float(rho), phi_t, phi_n)
