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
rounding (about 1e-12 m); the pursuit law is the same function (`swarm.flight.kernel.turn_rates`)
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
from swarm.flight.kernel import chunks, step_counts, turn_rates
from swarm.runs.trajectory import Trajectory
from swarm.scenario.model import Scenario


def batch_key(scn: Scenario) -> tuple[object, ...]:
    """What every run of one batch of the paper's law must share."""
    a = scn.agents
    return (scn.n, scn.duration_s, scn.sim.step_s, scn.control.pursuit_rate_hz,
            scn.sim.record_rate_hz, scn.target_en_m, scn.sim.vision_range_m,
            a.range_schedule_near_m, a.omega_max_radps)


@dataclass
class Flown:
    """Recorded samples of a batch of runs."""

    time_s: np.ndarray  # (T,)
    east_m: np.ndarray  # (T, runs, n)
    north_m: np.ndarray  # (T, runs, n)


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
            half = 0.5 * self.delta_rad
            e_half = _cis(half)
            u = steps * half
            e_u = _cis(u)
            stage = (1.0 + 4.0 * e_half + e_half * e_half) / 6.0
            s_half = e_half.imag
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = np.where(s_half == 0.0, float(steps), e_u.imag / s_half)
            # e^{i (m-1) delta/2} = e^{i u} e^{-i delta/2};  e^{i m delta} = (e^{i u})^2
            gain = self.speed_dt_m * stage * (e_u * e_half.conj()) * ratio
            self._cache[steps] = (gain, e_u * e_u)
        return self._cache[steps]


def _cis(angle_rad: np.ndarray) -> np.ndarray:
    """e^{i angle}: one cosine and one sine (cheaper than numpy's complex exp)."""
    out = np.empty(np.shape(angle_rad), dtype=complex)
    out.real = np.cos(angle_rad)
    out.imag = np.sin(angle_rad)
    return out


def periods(total_steps: int, every_pursuit: int, every_record: int
            ) -> list[tuple[int, list[int], list[bool]]]:
    """The integration's pieces (:func:`swarm.flight.kernel.chunks`) grouped by pursuit period:
    (first step, piece lengths, whether each piece ends on a recorded sample)."""
    out: list[tuple[int, list[int], list[bool]]] = []
    for s, m, record in chunks(total_steps, every_pursuit, every_record):
        if s % every_pursuit == 0 or not out:
            out.append((s, [], []))
        out[-1][1].append(m)
        out[-1][2].append(record)
    return out


class Recorder:
    """The recorded samples of a batch of runs, filled period by period."""

    def __init__(self, plan: list[tuple[int, list[int], list[bool]]], east_m: np.ndarray,
                 north_m: np.ndarray) -> None:
        samples = 1 + sum(sum(flags) for _, _, flags in plan)
        self.time_s = np.empty(samples)
        self.east_m = np.empty((samples, *east_m.shape))
        self.north_m = np.empty((samples, *east_m.shape))
        self.time_s[0], self.east_m[0], self.north_m[0] = 0.0, east_m, north_m
        self._row = 1

    def flown(self) -> Flown:
        return Flown(self.time_s, self.east_m, self.north_m)


def advance(east_m: np.ndarray, north_m: np.ndarray, heading_rad: np.ndarray, held: HeldTurn,
            first_step: int, lengths: list[int], flags: list[bool], step_s: float,
            rec: Recorder, wind_en_mps: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One period of pieces with the turn held: the recorded samples into `rec`, and the state
    at its end. Within a period every piece is a closed-form update of the period's start, so
    its samples come from one cumulative sum over its pieces; a steady wind (runs, 2) adds its
    drift."""
    gains, turns = zip(*(held.piece(m) for m in lengths), strict=True)
    z = _cis(heading_rad)
    if len(lengths) > 1:  # e^{i h} at each piece's start: the turns before it
        z = z * np.cumprod(np.stack((np.ones_like(z),) + turns[:-1]), axis=0)
    moved = np.cumsum(np.stack(gains) * z, axis=0)  # (pieces, R, n): from the start
    ends = np.cumsum(lengths)
    moved_e, moved_n = moved.real, moved.imag
    if wind_en_mps is not None:
        drift_s = ends[:, None, None] * step_s  # the wind's time since the period began
        moved_e = moved_e + drift_s * wind_en_mps[None, :, 0:1]
        moved_n = moved_n + drift_s * wind_en_mps[None, :, 1:2]
    picked = [j for j, f in enumerate(flags) if f]
    if picked:
        row = rec._row
        rec.time_s[row:row + len(picked)] = (first_step + ends[picked]) * step_s
        rec.east_m[row:row + len(picked)] = east_m + moved_e[picked]
        rec.north_m[row:row + len(picked)] = north_m + moved_n[picked]
        rec._row = row + len(picked)
    return (east_m + moved_e[-1], north_m + moved_n[-1],
            np.mod(heading_rad + ends[-1] * held.delta_rad, 2.0 * math.pi))


def fly(scns: Sequence[Scenario]) -> Flown:
    """Integrate runs that share :func:`batch_key`, all at once.

    Within a pursuit period every piece is a closed-form update of the period's start, so the
    period's recorded samples come from one cumulative sum over its pieces.
    """
    first = scns[0]
    key = batch_key(first)
    if any(batch_key(s) != key for s in scns[1:]):
        raise ValueError("a batch mixes runs with different agent counts, rates or limits")
    a = first.agents
    init = np.stack([s.initial_states() for s in scns])  # (R, n, 3), compass rad
    east, north = init[:, :, 0].copy(), init[:, :, 1].copy()
    heading = pursuit.compass_to_paper(init[:, :, 2])
    rho = np.array([s.agents.rho for s in scns])
    k = np.array([[s.agents.k] for s in scns])
    speed = np.array([[s.agents.speed_mps] for s in scns])
    sees = np.array([s.agents.sees_target for s in scns])
    total, every_pursuit, every_record = step_counts(first, first.duration_s)
    plan = periods(total, every_pursuit, every_record)
    rec = Recorder(plan, east, north)
    step = first.sim.step_s
    for s, lengths, flags in plan:
        omega = turn_rates(east, north, heading, first.target_en_m, rho, k, sees,
                           first.sim.vision_range_m, a.range_schedule_near_m, a.omega_max_radps)
        east, north, heading = advance(east, north, heading, HeldTurn.of(speed, omega, step),
                                       s, lengths, flags, step, rec)
    return rec.flown()


def trajectory(flown: Flown, r: int, scn: Scenario) -> Trajectory:
    """Run `r` of a batch as an ordinary trajectory (course and speed are not recorded)."""
    east, north = flown.east_m[:, r], flown.north_m[:, r]
    shape = east.shape
    return Trajectory(flown.time_s, east, north, np.full(shape, scn.agents.altitude_m),
                      np.zeros(shape), np.full(shape, scn.agents.speed_mps))
