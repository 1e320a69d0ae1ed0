"""The pursuit law in steady wind, away from the rig: an ideal unicycle of its own here (no
autopilot, no sensors, no radio; bearings from the direction of motion, as the OBC measures
them after its crab correction), so that what the rig sweep `sweeps/rig-sixdof-wind-loss.yaml`
shows in wind (no start settles; the swarm ends far downwind) can be told apart from a fault of
the rig: the law itself has no term against wind, and how much wind it stands depends on how
much of the turn rate the target's bearing commands, 1 - rho.

Each case flies 20 random starts (+-300 m, random headings) for 800 s, the rig sweep's
duration, at 15 m/s with k = 0.2 and the law at 1 Hz (held in between), the rig's numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from obc import formation

V_MPS, K, T_S, DT_S, LAW_HZ = 15.0, 0.2, 800.0, 0.02, 1.0
FIG7_RHO = (0.9, 0.8, 0.7)


def _final_distances_m(rho: tuple[float, ...], wind_north_mps: float,
                       starts: int = 20) -> np.ndarray:
    """Distance of every agent from the target after T_S, one row per start."""
    rng = np.random.default_rng(1)
    n, r = len(rho), np.asarray(rho)
    east, north = rng.uniform(-300, 300, (2, starts, n))
    heading = rng.uniform(0, 2 * np.pi, (starts, n))
    omega = np.zeros((starts, n))
    every = round(1 / (LAW_HZ * DT_S))
    for step in range(round(T_S / DT_S)):
        v_e = V_MPS * np.cos(heading)
        v_n = V_MPS * np.sin(heading) + wind_north_mps
        if step % every == 0:
            course = np.arctan2(v_n, v_e)
            phi_t = np.mod(np.arctan2(-north, -east) - course, 2 * np.pi)
            phi_n = np.mod(np.arctan2(np.roll(north, -1, 1) - north,
                                      np.roll(east, -1, 1) - east) - course, 2 * np.pi)
            omega = K * ((1 - r) * phi_t + r * phi_n)
        heading += omega * DT_S
        east += v_e * DT_S
        north += v_n * DT_S
    return np.hypot(east, north)


def test_in_calm_air_fig7_gains_settle_on_the_analytic_circle():
    radius = formation.equilibrium(FIG7_RHO, 1, V_MPS, K).radius_m  # 64.86 m
    dist = _final_distances_m(FIG7_RHO, 0.0)
    assert np.median(dist) == pytest.approx(radius, rel=0.01)


@pytest.mark.parametrize("wind_mps, beyond_m", [(2.0, 500.0), (4.0, 2000.0)])
def test_wind_carries_fig7_gains_away_from_the_target(wind_mps, beyond_m):
    """rho = 0.7-0.9 leaves 10-30 % of the turn to the target's bearing: in 2 m/s of wind
    (13 % of the airspeed) most starts end hundreds of metres downwind, in 4 m/s every one."""
    dist = _final_distances_m(FIG7_RHO, -wind_mps)
    print(f"{wind_mps} m/s: distance after {T_S:g} s, min / median / max "
          f"{dist.min():.0f} / {np.median(dist):.0f} / {dist.max():.0f} m")
    assert np.median(dist) > beyond_m
    if wind_mps >= 4.0:
        assert dist.min() > beyond_m


def test_pursuing_the_target_alone_holds_in_4_mps_of_wind():
    """rho = 0: the whole turn follows the target's bearing, and the orbit stays near its
    calm-air radius V / (k pi / 2) = 47.7 m, pushed about by the wind."""
    dist = _final_distances_m((0.0, 0.0, 0.0), -4.0)
    assert dist.max() < 2 * V_MPS / (K * np.pi / 2)
