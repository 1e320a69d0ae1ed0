"""`swarm simulate`: the paper's unicycle model in one process, no networking.

The pursuit law is the OBC's own (:mod:`obc.pursuit`), sampled at the scenario's pursuit rate
and held in between, exactly as the on-board computer applies it; the airframes are the sim's
RK4 unicycle kernel. Bearings come from true positions (ideal sensors). Another control law, or
a steady wind, is flown by :mod:`swarm.flight.laws` through the law object the OBC runs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from obc import pursuit
from swarm.flight import laws as lawflight
from swarm.flight.fast import trajectory
from swarm.flight.kernel import chunks, pursuit_turn_rates, step_counts
from swarm.runs.trajectory import Trajectory
from swarm.scenario.model import Scenario


def simulate(scn: Scenario, duration_s: float | None = None,
             progress: Callable[[float], None] | None = None) -> Trajectory:
    """Integrate the scenario; `progress(sim_time_s)` is called every recorded sample (at the
    end only for a law other than the paper's, or in wind: :mod:`swarm.flight.laws`)."""
    from sim import unicycle  # the compiled kernel: not loaded by the sweep's fast path

    duration = scn.duration_s if duration_s is None else duration_s
    if not lawflight.calm_paper_law(scn):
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
