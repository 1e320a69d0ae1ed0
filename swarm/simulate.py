"""`swarm simulate`: the paper's unicycle model in one process, no networking.

The pursuit law is the OBC's own (:mod:`obc.pursuit`), sampled at the scenario's pursuit rate
and held in between, exactly as the on-board computer applies it; the airframes are the sim's
RK4 unicycle kernel. Bearings come from true positions (ideal sensors). Another control law, or
a steady wind, is flown by :mod:`swarm.lawflight` through the law object the OBC runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator

import numpy as np

from obc import pursuit
from swarm.scenario import Scenario
from swarm.trajectory import Trajectory


def turn_rates(east_m: np.ndarray, north_m: np.ndarray, heading_rad: np.ndarray,
               target_en_m: tuple[float, float], rho: np.ndarray, k: float | np.ndarray,
               sees_target: np.ndarray, vision_range_m: float | None,
               range_schedule_near_m: float | None, omega_max_radps: float | None
               ) -> np.ndarray:
    """Turn-rate commands (rad/s) from true positions and paper headings, last axis the agents.

    Works on (n,) arrays of one run and on (runs, n) arrays of many (`k` then (runs, 1)); the
    same arithmetic either way, so a batch of runs flies as each run alone does.
    """
    tx, ty = target_en_m
    n = east_m.shape[-1]
    nxt = np.roll(np.arange(n), -1)
    phi_t = pursuit.bearing(pursuit.line_of_sight(east_m, north_m, tx, ty), heading_rad)
    phi_n = pursuit.bearing(pursuit.line_of_sight(east_m, north_m, east_m[..., nxt],
                                                  north_m[..., nxt]), heading_rad)
    ranged = vision_range_m is not None or range_schedule_near_m is not None
    range_m = np.hypot(east_m - tx, north_m - ty) if ranged else None
    sees = sees_target if vision_range_m is None else sees_target & (range_m <= vision_range_m)
    rho_used = pursuit.effective_rho(rho, sees, range_m, range_schedule_near_m)
    phi_t = np.where(sees, phi_t, 0.0)
    return pursuit.pursuit_turn_rate(phi_t, phi_n, rho_used, k, omega_max_radps)


def pursuit_turn_rates(scn: Scenario, east_m: np.ndarray, north_m: np.ndarray,
                       heading_rad: np.ndarray) -> np.ndarray:
    """Turn-rate commands (rad/s) of every agent of `scn` from true positions."""
    a = scn.agents
    return turn_rates(east_m, north_m, heading_rad, scn.target_en_m, np.asarray(a.rho), a.k,
                      np.asarray(a.sees_target), scn.sim.vision_range_m,
                      a.range_schedule_near_m, a.omega_max_radps)


def chunks(total_steps: int, every_pursuit: int, every_record: int
           ) -> Iterator[tuple[int, int, bool]]:
    """The integration's pieces: (first step, number of steps, ends on a recorded sample).

    A piece starts where the pursuit law was just sampled or a sample was recorded, and the
    turn rate is held over it; the law is sampled at the start of a piece whose first step is
    a multiple of `every_pursuit`.
    """
    s = 0
    while s < total_steps:
        nxt = min((s // every_pursuit + 1) * every_pursuit,
                  (s // every_record + 1) * every_record, total_steps)
        yield s, nxt - s, nxt % every_record == 0 or nxt == total_steps
        s = nxt


def step_counts(scn: Scenario, duration_s: float) -> tuple[int, int, int]:
    """(total steps, steps per pursuit update, steps per recorded sample)."""
    step = scn.sim.step_s
    return (int(round(duration_s / step)),
            int(round(1.0 / (scn.control.pursuit_rate_hz * step))),
            int(round(1.0 / (scn.sim.record_rate_hz * step))))


def simulate(scn: Scenario, duration_s: float | None = None,
             progress: Callable[[float], None] | None = None) -> Trajectory:
    """Integrate the scenario; `progress(sim_time_s)` is called every recorded sample (at the
    end only for a law other than the paper's, or in wind: :mod:`swarm.lawflight`)."""
    from sim import unicycle  # the compiled kernel: not loaded by the sweep's fast path
    from swarm import lawflight

    duration = scn.duration_s if duration_s is None else duration_s
    if not lawflight.calm_paper_law(scn):
        from swarm.sweep.fast import trajectory

        flown_scn = dataclasses.replace(scn, duration_s=duration)
        traj = trajectory(lawflight.fly([flown_scn], batch=False), 0, flown_scn)
        if progress is not None:
            progress(float(traj.time_s[-1]))
        return traj
    step = scn.sim.step_s
    total, every_pursuit, _ = step_counts(scn, duration)

    init = scn.initial_states()
    state = np.column_stack([init[:, 0], init[:, 1], pursuit.compass_to_paper(init[:, 2])])
    speed = np.full(scn.n, scn.agents.speed_mps)
    omega = np.zeros(scn.n)
    times, rows = [0.0], [state.copy()]
    for s, m, record in chunks(*step_counts(scn, duration)):
        if s % every_pursuit == 0:
            omega = pursuit_turn_rates(scn, state[:, 0], state[:, 1], state[:, 2])
        unicycle.advance(state, speed, omega, step, m)
        if record:
            times.append((s + m) * step)
            rows.append(state.copy())
            if progress is not None:
                progress((s + m) * step)
    cube = np.asarray(rows)
    course = np.degrees(pursuit.paper_to_compass(cube[:, :, 2]))
    alt = np.full(cube.shape[:2], scn.agents.altitude_m)
    return Trajectory(np.asarray(times), cube[:, :, 0], cube[:, :, 1], alt, course,
                      np.broadcast_to(speed, cube.shape[:2]).copy())
