"""Any control law at the unicycle level, in steady wind: many runs flown together.

The paper's unicycle (`swarm simulate`, the sweeps' fast path) extended to every law of
:mod:`obc.laws` and to a steady wind: each agent flies at its airspeed V along its heading psi
through an air mass moving at w (the scenario's ``wind.steady``), so its ground velocity is
``V (cos psi, sin psi) + w``; the law is told the ground course chi and speed V_g (what GPS gives
the OBC) and its course-rate command becomes the heading rate of a constant-airspeed turn in
constant wind, ``psi_dot = V_g chi_dot / (V cos(chi - psi))`` (``docs/laws.md``). In calm air
course and heading are one and the command is the turn rate, as in the paper.

Sensors are ideal: true positions, the target's bearing from the course (NaN where the agent
does not see it: ``agents.sees_target``, ``sim.vision_range``), its range where the sensor
ranges (or the paper's range schedule is on), its position where the law needs it, every other
agent heard now; a law's payloads reach the others one update late, as a broadcast would.

The law is sampled at its rate and its command held in between; with the heading rate held,
each integration step is RK4's closed-form piece (:class:`swarm.flight.fast.HeldTurn`) plus the
wind's drift, so in calm air the positions equal `swarm simulate`'s for the paper's law to
rounding. `batch=True` flies a law's :meth:`update_batch` over arrays of runs x agents (the
sweeps); otherwise, or when the law has none, its :meth:`update` agent by agent, the call the
OBC makes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from obc import pursuit
from obc.laws import registry
from obc.laws.base import BatchInputs, Law, LawContext, LawInputs, Neighbour, OwnState, TargetInfo
from swarm.flight.fast import Flown, HeldTurn, Recorder, advance, periods
from swarm.flight.kernel import step_counts
from swarm.scenario.model import Scenario

MIN_COS_CRAB = 0.05  # a crab beyond ~87 deg: the wind is about as fast as the aircraft


def calm_paper_law(scn: Scenario) -> bool:
    """Whether the paper's own fast paths fly `scn` (the paper's law in still air)."""
    return scn.control.law == registry.DEFAULT and not any(scn.wind.steady_ned_mps[:2])


def law_params(scn: Scenario, law: Law) -> dict[str, np.ndarray]:
    """Each of the law's parameters as the scenario sets it for every UAV: name -> (n,)."""
    from swarm.scenario.wiring import param_defaults

    given = [param_defaults(scn, uav) for uav in range(1, scn.n + 1)]  # checked at load
    return {s.name: np.array([g.get(s.name, s.default) for g in given]) for s in law.params}


def update_rate_hz(scn: Scenario) -> float:
    law = registry.load(scn.control.law)
    rates = set(law_params(scn, law)[law.rate_param].tolist())
    if len(rates) != 1:
        raise ValueError(f"{scn.source}: control.params.{law.rate_param}: every UAV must "
                         "update at one rate at the unicycle level")
    return rates.pop()


def batch_key(scn: Scenario) -> tuple[object, ...]:
    """What every run of one batch must share (with :func:`swarm.flight.batch.batch_key`)."""
    return scn.control.law, update_rate_hz(scn)


def fly(scns: Sequence[Scenario], *, batch: bool = True) -> Flown:
    """Integrate runs that share :func:`batch_key` and the fast path's key, all at once."""
    first = scns[0]
    law = registry.load(first.control.law)
    runs, n = len(scns), first.n
    step = first.sim.step_s
    rate_hz = update_rate_hz(first)
    params = {name: np.stack([law_params(s, law)[name] for s in scns])
              for name in (p.name for p in law.params)}  # (runs, n)
    init = np.stack([s.initial_states() for s in scns])
    east, north = init[:, :, 0].copy(), init[:, :, 1].copy()
    heading = pursuit.compass_to_paper(init[:, :, 2])
    airspeed = np.array([[s.agents.speed_mps] for s in scns])
    wind = np.array([[s.wind.steady_ned_mps[1], s.wind.steady_ned_mps[0]] for s in scns])
    target = np.array([s.target_en_m for s in scns])  # (runs, 2)
    sees = np.array([s.agents.sees_target for s in scns])
    vision = first.sim.vision_range_m
    ranged = first.sim.vision_ranging or vision is not None \
        or first.agents.range_schedule_near_m is not None
    total = int(round(first.duration_s / step))
    every_law = int(round(1.0 / (rate_hz * step)))
    _, _, every_record = step_counts(first, first.duration_s)
    plan = periods(total, every_law, every_record)
    rec = Recorder(plan, east, north)
    flier = _Batch(law, params) if batch and hasattr(law, "update_batch") \
        else _OneByOne(law, params, runs, n)
    payload: np.ndarray | None = None
    period_s = every_law * step
    for s, lengths, flags in plan:
        v_e = airspeed * np.cos(heading) + wind[:, 0:1]
        v_n = airspeed * np.sin(heading) + wind[:, 1:2]
        course = np.mod(np.arctan2(v_n, v_e), 2.0 * math.pi)
        ground_speed = np.hypot(v_e, v_n)
        los = pursuit.line_of_sight(east, north, target[:, 0:1], target[:, 1:2])
        rng = np.hypot(east - target[:, 0:1], north - target[:, 1:2])
        visible = sees if vision is None else sees & (rng <= vision)
        inputs = BatchInputs(
            s * step, east, north, course, ground_speed,
            np.where(visible, pursuit.bearing(los, course), np.nan), rng if ranged else None,
            target if law.needs_target_position else None, payload, period_s)
        chi_dot, payload = flier.update(inputs, v_e, v_n)
        cos_crab = np.maximum(np.cos(course - heading), MIN_COS_CRAB)
        omega = ground_speed * chi_dot / (airspeed * cos_crab)
        east, north, heading = advance(east, north, heading, HeldTurn.of(airspeed, omega, step),
                                       s, lengths, flags, step, rec, wind)
    return rec.flown()


class _Batch:
    """The law's update_batch over every run and agent."""

    def __init__(self, law: Any, params: dict[str, np.ndarray]) -> None:
        self._law = law
        self._params = params
        self._state: Any = None

    def update(self, inputs: BatchInputs, v_e: np.ndarray, v_n: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray | None]:
        rate, payload, self._state = self._law.update_batch(inputs, self._params, self._state)
        return np.asarray(rate, dtype=float), payload


class _OneByOne:
    """The law's update for each agent of each run: the OBC's own call."""

    def __init__(self, law: Law, params: dict[str, np.ndarray], runs: int, n: int) -> None:
        self._law = law
        self._params = [[{name: float(v[r, i]) for name, v in params.items()} for i in range(n)]
                        for r in range(runs)]
        self._states = [[law.initial_state(LawContext(i + 1, n)) for i in range(n)]
                        for _ in range(runs)]

    def update(self, inputs: BatchInputs, v_e: np.ndarray, v_n: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray | None]:
        runs, n = inputs.east_m.shape
        rates = np.zeros((runs, n))
        sent: list[list[tuple[float, ...] | None]] = [[None] * n for _ in range(runs)]
        for r in range(runs):
            heard = [self._neighbour(inputs, v_e, v_n, r, j) for j in range(n)]
            for i in range(n):
                own = OwnState(float(inputs.east_m[r, i]), float(inputs.north_m[r, i]), 0.0,
                               float(inputs.course_rad[r, i]),
                               float(inputs.ground_speed_mps[r, i]), 0.0)
                bearing = float(inputs.target_bearing_rad[r, i])
                seen = math.isfinite(bearing)
                tgt = None if inputs.target_en_m is None else inputs.target_en_m[r]
                target = TargetInfo(
                    bearing if seen else None, 0.0 if seen else None,
                    None if inputs.target_range_m is None or not seen
                    else float(inputs.target_range_m[r, i]),
                    None if tgt is None else float(tgt[0]), None if tgt is None else float(tgt[1]))
                li = LawInputs(inputs.time_s, i + 1, n, own, target,
                               tuple(nb for j, nb in enumerate(heard) if j != i))
                out, self._states[r][i] = self._law.update(li, self._params[r][i],
                                                           self._states[r][i])
                rates[r, i] = out.course_rate_radps
                sent[r][i] = out.payload
        width = max((len(p) for row in sent for p in row if p is not None), default=0)
        if width == 0:
            return rates, None
        payload = np.full((runs, n, width), np.nan)
        for r in range(runs):
            for i in range(n):
                p = sent[r][i]
                if p is not None:
                    payload[r, i, :len(p)] = p
        return rates, payload

    @staticmethod
    def _neighbour(inputs: BatchInputs, v_e: np.ndarray, v_n: np.ndarray, r: int, j: int
                   ) -> Neighbour:
        p = None if inputs.payload is None else inputs.payload[r, j]
        values = None if p is None or not np.isfinite(p).any() \
            else tuple(float(x) for x in p[np.isfinite(p)])
        return Neighbour(j + 1, float(inputs.east_m[r, j]), float(inputs.north_m[r, j]), 0.0,
                         float(v_e[r, j]), float(v_n[r, j]), 0.0, values,
                         None if values is None else inputs.payload_age_s)
