"""The unicycle fast path: many runs of the paper's model integrated together.

`swarm simulate` advances each agent with the sim's RK4 kernel, the turn rate held over each
pursuit period. With the turn rate omega held, RK4's step is a fixed rotation: the heading
advances by delta = omega dt exactly, and the position by

    dt V (1 + 4 e^{i delta/2} + e^{i delta}) / 6 * e^{i h}

(Simpson's rule on the unit velocity, which is what RK4 computes here). The sum over m steps is a
geometric series, so a whole piece of m steps is one closed-form update:

    dz = dt V (1 + 4 e^{i delta/2} + e^{i delta}) / 6 * e^{i h} * e^{i (m-1) delta/2}
         * sin(m delta/2) / sin(delta/2)

This is RK4's own result, not the exact arc, so the positions equal `swarm simulate`'s to
rounding (about 1e-12 m); the pursuit law is the same function (`swarm.simulate.turn_rates`)
on arrays of (runs, agents), sampled at the same steps. Runs are grouped into batches that share
the per-scenario constants (agent count, rates, duration, target, limits); everything a draw can
change per run (starts, rho, k, speed, who sees the target) is an array.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from obc import pursuit
from swarm import report
from swarm.scenario import Scenario
from swarm.simulate import chunks, step_counts, turn_rates
from swarm.sweep.metrics import closest_approach, unicycle_metrics
from swarm.trajectory import Trajectory


def batch_key(scn: Scenario) -> tuple[object, ...]:
    """What every run of one batch must share."""
    a = scn.agents
    return (scn.n, scn.duration_s, scn.sim.step_s, scn.control.pursuit_rate_hz,
            scn.sim.record_rate_hz, scn.target_en_m, scn.sim.vision_range_m,
            a.range_schedule_near_m, a.omega_max_radps)


@dataclass
class Flown:
    """Recorded samples of a batch of runs."""

    time_s: np.ndarray  # (T,)
    east_m: np.ndarray  # (runs, T, n): each run's samples contiguous
    north_m: np.ndarray  # (runs, T, n)


@dataclass
class HeldTurn:
    """One pursuit period's closed-form pieces: the turn rate held, RK4's m-step update.

    For a piece of m steps, ``dz = gain(m) * e^{i h}`` and ``e^{i h}`` turns by ``turn(m)``;
    the period's constants are computed once, each piece is then two complex products.
    """

    speed_dt_m: np.ndarray  # V dt (m)
    delta_rad: np.ndarray  # omega dt: the heading change of one step
    _cache: dict[int, tuple[np.ndarray, np.ndarray]]

    @classmethod
    def of(cls, speed_mps: np.ndarray, omega_radps: np.ndarray, dt_s: float) -> HeldTurn:
        return cls(speed_mps * dt_s, omega_radps * dt_s, {})

    def piece(self, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """(gain, turn) of a piece of `steps` steps."""
        if steps not in self._cache:
            delta = self.delta_rad
            half = 0.5 * delta
            stage = (1.0 + 4.0 * np.exp(1j * half) + np.exp(1j * delta)) / 6.0
            s_half = np.sin(half)
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = np.where(s_half == 0.0, float(steps), np.sin(steps * half) / s_half)
            gain = self.speed_dt_m * stage * np.exp(1j * (steps - 1) * half) * ratio
            self._cache[steps] = (gain, np.exp(1j * steps * delta))
        return self._cache[steps]


def fly(scns: Sequence[Scenario]) -> Flown:
    """Integrate runs that share :func:`batch_key`, all at once."""
    first = scns[0]
    key = batch_key(first)
    if any(batch_key(s) != key for s in scns[1:]):
        raise ValueError("a batch mixes runs with different agent counts, rates or limits")
    a = first.agents
    runs, n = len(scns), first.n
    init = np.stack([s.initial_states() for s in scns])  # (R, n, 3), compass rad
    east, north = init[:, :, 0].copy(), init[:, :, 1].copy()
    heading = pursuit.compass_to_paper(init[:, :, 2])
    rho = np.array([s.agents.rho for s in scns])
    k = np.array([[s.agents.k] for s in scns])
    speed = np.array([[s.agents.speed_mps] for s in scns])
    sees = np.array([s.agents.sees_target for s in scns])
    total, every_pursuit, every_record = step_counts(first, first.duration_s)
    pieces = list(chunks(total, every_pursuit, every_record))
    samples = 1 + sum(1 for p in pieces if p[2])
    t_rec = np.empty(samples)
    e_rec = np.empty((runs, samples, n))
    n_rec = np.empty((runs, samples, n))
    t_rec[0], e_rec[:, 0], n_rec[:, 0] = 0.0, east, north
    step = first.sim.step_s
    two_pi = 2.0 * math.pi
    row = 1
    for s, m, record in pieces:
        if s % every_pursuit == 0:
            omega = turn_rates(east, north, heading, first.target_en_m, rho, k, sees,
                               first.sim.vision_range_m, a.range_schedule_near_m,
                               a.omega_max_radps)
            held = HeldTurn.of(speed, omega, step)
            z = np.exp(1j * heading)
        gain, turn = held.piece(m)
        dz = gain * z
        east += dz.real
        north += dz.imag
        z = z * turn
        heading = np.mod(heading + m * held.delta_rad, two_pi)
        if record:
            t_rec[row] = (s + m) * step
            e_rec[:, row], n_rec[:, row] = east, north
            row += 1
    return Flown(t_rec, e_rec, n_rec)


def trajectory(flown: Flown, r: int, scn: Scenario) -> Trajectory:
    """Run `r` of a batch as an ordinary trajectory (course and speed are not recorded)."""
    east, north = flown.east_m[r], flown.north_m[r]
    shape = east.shape
    return Trajectory(flown.time_s, east, north, np.full(shape, scn.agents.altitude_m),
                      np.zeros(shape), np.full(shape, scn.agents.speed_mps))


def rows(scns: Sequence[Scenario]) -> list[dict[str, object]]:
    """The formation columns of every run: what `swarm simulate` would report for each."""
    flown = fly(scns)
    closest_m, closest_s = closest_approach(flown.time_s, flown.east_m.transpose(1, 0, 2),
                                            flown.north_m.transpose(1, 0, 2))
    out = []
    for r, scn in enumerate(scns):
        traj = trajectory(flown, r, scn)
        a = scn.agents
        analysis = report.analyse(traj, scn.target_en_m, list(a.rho), a.k, a.speed_mps)
        out.append(unicycle_metrics(scn, traj, analysis, (closest_m[r], closest_s[r])))
    return out
