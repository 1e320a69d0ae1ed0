"""How long each UAV spent in each pursuit mode: from its OBC journals, or by design.

The OBC journals a ``mode`` event whenever its pursuit mode changes (``pursuit``, ``blind``,
``target-only``, ``hold``; ``init`` before its first pursuit step), so a UAV's journals (with
those of its restarts, in order) are the authoritative record of its modes. ``swarm simulate``
has no OBC: there a UAV is blind exactly when it cannot see the target (not in
``agents.sees_target``, or beyond ``sim.vision_range``) and in pursuit otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from obc import journal
from swarm.scenario.model import Scenario
from swarm.runs.trajectory import Trajectory
from wire.modes import BLIND, FALLBACK_MODES, INIT, PURSUIT

# One UAV's modes: (sim time s from which it holds, mode), in time order.
Timeline = list[tuple[float, str]]


@dataclass(frozen=True)
class ModeChange:
    """One ``mode`` event of an OBC journal."""

    t_s: float  # sim time of the change
    mode: str
    previous: str | None  # as journaled (None if the event did not say)


def change_of(rec: journal.Record, ev: dict[str, object]) -> ModeChange | None:
    """The mode change a journal event holds (None for other events)."""
    if ev.get("event") != "mode":
        return None
    t = ev.get("t", rec.time_us * 1e-6)
    previous = ev.get("previous")
    return ModeChange(float(t) if isinstance(t, int | float) else rec.time_us * 1e-6,
                      str(ev.get("mode")), None if previous is None else str(previous))


def changes(jr: journal.Journal) -> list[ModeChange]:
    """Every mode change an OBC journaled, in order."""
    return [c for rec, ev in jr.events() if (c := change_of(rec, ev)) is not None]


def journal_timeline(jr: journal.Journal) -> Timeline:
    """One journal's modes: ``init`` from its first record (an OBC starts, and restarts, in
    it), then every change it journaled."""
    start = [(jr.records[0].time_us * 1e-6, INIT)] if jr.records else []
    return start + [(c.t_s, c.mode) for c in changes(jr)]


def from_journals(run_dir: Path, n: int) -> list[Timeline] | None:
    """Every UAV's mode timeline from RUN/journal/uav-N[.rK].journal; None if a UAV has none."""
    from swarm.runs.replay import ReplayError, journal_paths

    out: list[Timeline] = []
    for uav in range(1, n + 1):
        try:
            paths = journal_paths(run_dir, uav)
        except ReplayError:
            return None
        timeline: Timeline = []
        for path in paths:
            try:
                jr = journal.read(path)
            except journal.JournalError:
                continue
            timeline += journal_timeline(jr)
        out.append(timeline)
    return out


def law_errors(run_dir: Path, n: int) -> list[dict[str, Any]]:
    """Every ``law-error`` event the OBCs journaled (the law raised; the UAV held its last
    command), as events.json entries: sim time, UAV, law and error, in time order."""
    from swarm.runs.replay import ReplayError, journal_paths

    out: list[dict[str, Any]] = []
    for uav in range(1, n + 1):
        try:
            paths = journal_paths(run_dir, uav)
        except ReplayError:
            continue
        for path in paths:
            try:
                jr = journal.read(path)
            except journal.JournalError:
                continue
            out += [{"sim_t": ev.get("t", rec.time_us * 1e-6), "event": "law-error", "uav": uav,
                     "law": ev.get("law"), "error": ev.get("error")}
                    for rec, ev in jr.events() if ev.get("event") == "law-error"]
    return sorted(out, key=lambda e: float(e["sim_t"]))


def by_design(scn: Scenario, traj: Trajectory) -> list[Timeline]:
    """The modes of the in-process model: for the paper's law blind when the target cannot be
    seen; another law flies as designed (``pursuit``) throughout, every agent heard."""
    from obc.laws import registry

    if scn.control.law != registry.DEFAULT:
        return [[(float(traj.time_s[0]), PURSUIT)] for _ in range(traj.n)]
    a = scn.agents
    tx, ty = scn.target_en_m
    sees = np.asarray(a.sees_target, dtype=bool)[None, :].repeat(len(traj.time_s), axis=0)
    if scn.sim.vision_range_m is not None:
        sees &= np.hypot(traj.east_m - tx, traj.north_m - ty) <= scn.sim.vision_range_m
    out: list[Timeline] = []
    for i in range(traj.n):
        col = sees[:, i]
        starts = [0, *(np.flatnonzero(col[1:] != col[:-1]) + 1).tolist()]  # where it changes
        out.append([(float(traj.time_s[j]), PURSUIT if col[j] else BLIND) for j in starts])
    return out


def shares(timeline: Timeline, t0_s: float, t1_s: float) -> dict[str, float]:
    """Share of [t0_s, t1_s] spent in each mode (``init`` before the first event)."""
    span = t1_s - t0_s
    if span <= 0:
        return {}
    times: dict[str, float] = {}
    mode, since = INIT, t0_s
    for t, m in timeline:
        if t > since:
            lo, hi = max(since, t0_s), min(t, t1_s)
            if hi > lo:
                times[mode] = times.get(mode, 0.0) + hi - lo
        mode, since = m, max(t, since)
    lo = max(since, t0_s)
    if t1_s > lo:
        times[mode] = times.get(mode, 0.0) + t1_s - lo
    return {m: round(v / span, 6) for m, v in sorted(times.items())}


def fallback(share: dict[str, float]) -> float:
    return round(sum(share.get(m, 0.0) for m in FALLBACK_MODES), 6)
