"""Unicycles flown by a control law at its own rate: the tests' model of a swarm.

Each UAV flies at a constant speed with course = heading (no wind); the law's course rate is held
between updates and the arc it gives is integrated exactly. Each update every UAV hears every
other's position and payload (``hear`` may drop, age or replace it): with ``delayed=False`` the
payload its neighbour broadcasts at this same update (the papers' model, no delay: each UAV's
update is run once to learn the payloads and again with them), with ``delayed=True`` the one of
the previous update, as a radio delivers it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from obc.laws.base import Law, LawContext, LawInputs, LawOutput, Neighbour, OwnState, TargetInfo

# (time s, listener sysid, speaker sysid, the payload it broadcast) -> (payload, age s)
Hear = Callable[[float, int, int, tuple[float, ...] | None], tuple[tuple[float, ...] | None, float]]


@dataclass
class Flight:
    t_s: np.ndarray  # (updates,) time of each update
    east_m: np.ndarray  # (updates, n) positions at the updates
    north_m: np.ndarray
    modes: list[tuple[str, ...]]  # per update, per UAV
    telemetry: list[tuple[dict[str, float], ...]]

    def rho_m(self, centre: tuple[float, float]) -> np.ndarray:
        return np.hypot(self.east_m - centre[0], self.north_m - centre[1])

    def theta_rad(self, centre: tuple[float, float]) -> np.ndarray:
        return np.arctan2(self.north_m - centre[1], self.east_m - centre[0])


def arc(east_m: float, north_m: float, course_rad: float, speed_mps: float, omega_radps: float,
        dt_s: float) -> tuple[float, float, float]:
    """The unicycle's state after `dt_s` at a constant course rate (exact)."""
    course = course_rad + omega_radps * dt_s
    if abs(omega_radps) < 1e-12:
        return (east_m + speed_mps * dt_s * math.cos(course_rad),
                north_m + speed_mps * dt_s * math.sin(course_rad), course)
    radius = speed_mps / omega_radps
    return (east_m + radius * (math.sin(course) - math.sin(course_rad)),
            north_m - radius * (math.cos(course) - math.cos(course_rad)), course)


def heard_as_sent(t_s: float, listener: int, speaker: int,
                  payload: tuple[float, ...] | None) -> tuple[tuple[float, ...] | None, float]:
    return payload, 0.0


def fly(law: Law, params: Sequence[Mapping[str, float]],
        start: Sequence[tuple[float, float, float]], centre: tuple[float, float],
        duration_s: float, speed_mps: float = 15.0, hear: Hear = heard_as_sent,
        delayed: bool = False) -> Flight:
    """Fly len(start) UAVs (east m, north m, course rad CCW from east) for `duration_s`.

    `params` holds each UAV's parameter values; the update period is 1 / rate_param of UAV 1.
    """
    n = len(start)
    dt = 1.0 / params[0][law.rate_param]
    states = [law.initial_state(LawContext(i, n)) for i in range(1, n + 1)]
    pose = [tuple(map(float, s)) for s in start]
    payloads: list[tuple[float, ...] | None] = [None] * n
    target = TargetInfo(east_m=centre[0], north_m=centre[1])
    steps = int(round(duration_s / dt))
    east, north = np.empty((steps, n)), np.empty((steps, n))
    modes, telemetry = [], []
    for k in range(steps):
        swarm = _Swarm(law, params, pose, states, target, speed_mps, k * dt, hear)
        if not delayed:  # the payloads of this update, from the UAVs' own states
            payloads = [out.payload for out, _ in swarm.update(payloads)]
        results = swarm.update(payloads)
        outputs = [out for out, _ in results]
        states = [state for _, state in results]
        east[k] = [p[0] for p in pose]
        north[k] = [p[1] for p in pose]
        modes.append(tuple(o.mode for o in outputs))
        telemetry.append(tuple(dict(o.telemetry) for o in outputs))
        payloads = [o.payload for o in outputs]
        pose = [arc(*pose[i], speed_mps, outputs[i].course_rate_radps, dt) for i in range(n)]
    return Flight(np.arange(steps) * dt, east, north, modes, telemetry)


@dataclass(frozen=True)
class _Swarm:
    """Every UAV at one update, ready to be told what it hears."""

    law: Law
    params: Sequence[Mapping[str, float]]
    pose: list[tuple[float, ...]]
    states: list[Any]
    target: TargetInfo
    speed_mps: float
    t_s: float
    hear: Hear

    def update(self, payloads: list[tuple[float, ...] | None]) -> list[tuple[LawOutput, Any]]:
        n = len(self.pose)
        results = []
        for i in range(1, n + 1):
            e, nn, chi = self.pose[i - 1]
            neighbours = []
            for j in range(1, n + 1):
                if j == i:
                    continue
                ej, nj, cj = self.pose[j - 1]
                payload, age = self.hear(self.t_s, i, j, payloads[j - 1])
                neighbours.append(Neighbour(j, ej, nj, 100.0, self.speed_mps * math.cos(cj),
                                            self.speed_mps * math.sin(cj), age, payload,
                                            None if payload is None else age))
            own = OwnState(e, nn, 100.0, chi, self.speed_mps, 0.0)
            inputs = LawInputs(self.t_s, i, n, own, self.target, tuple(neighbours))
            results.append(self.law.update(inputs, self.params[i - 1], self.states[i - 1]))
        return results
