"""The recorded face: a finished run, played back as the same page the live swarm gets.

Pure: a :class:`RecordedRun` holds what the run wrote (ground truth, and from the journals the
gains in force, the pursuit modes and the events, each at its sim time; the radio bytes the
OBCs wrote), already read from the files by the command line (:mod:`swarm.runs.recorded`).
:meth:`Recording.frame` fills a :class:`~groundstation.swarmstate.SwarmState` with the sample
of ``truth.csv`` at or before a time and renders it with :func:`groundstation.web.snapshot
.snapshot`, so the picture, the prediction and the table are made by the same code as live.
The page owns the play clock (slider, play/pause, speed) and asks for frames.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from groundstation.swarmstate import Geometry, SwarmState, UavState
from groundstation.web import protocol, snapshot
from groundstation.web.live import param_catalogue
from obc import formation

EVENTS_SHOWN = 100


@dataclass(frozen=True)
class ParamChange:
    t_s: float
    name: str
    value: float


@dataclass(frozen=True)
class RecordedRun:
    title: str
    geometry: Geometry
    time_s: NDArray[np.float64]  # (T,)
    east_m: NDArray[np.float64]  # (T, n)
    north_m: NDArray[np.float64]
    alt_m: NDArray[np.float64]
    course_deg: NDArray[np.float64]  # compass
    speed_mps: NDArray[np.float64]
    initial_params: list[dict[str, float]]  # per UAV (index 0 = UAV 1)
    param_changes: list[list[ParamChange]]  # per UAV, in time order
    # per UAV: (t, MAVLink custom_mode), in time order; init from each journal's first record
    modes: list[list[tuple[float, int]]]
    events: list[dict[str, Any]]  # {"t", "uav", "kind", "text"}, in time order
    radio_bin_s: float = 1.0
    # per bin, all OBCs
    radio_bytes: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        return int(self.east_m.shape[1])


class Recording:
    def __init__(self, run: RecordedRun) -> None:
        if len(run.time_s) == 0:
            raise ValueError("a recording needs at least one ground-truth sample")
        self.run = run
        dt = float(np.median(np.diff(run.time_s))) if len(run.time_s) > 1 else 1.0
        steps = np.hypot(np.diff(run.east_m, axis=0), np.diff(run.north_m, axis=0))
        self._path_m = np.vstack([np.zeros((1, run.n)), np.cumsum(steps, axis=0)])  # (T, n)
        self._series_stride = max(1, round(snapshot.SERIES_PERIOD_S / dt))
        self._event_times = [float(e["t"]) for e in run.events]
        m = formation.measure(run.east_m, run.north_m, run.geometry.target_en_m or (0.0, 0.0))
        self._seps_deg = np.degrees(m.separations_rad)
        self._radii_m = m.radii_m

    def hello(self) -> dict[str, Any]:
        r = self.run
        return {"type": "hello", "mode": "recording", "title": r.title, "signed": False,
                "n": r.n, "params": param_catalogue(), "t0": float(r.time_s[0]),
                "t1": float(r.time_s[-1]), "timeline": r.events}

    def request(self, page: int, req: protocol.Request) -> dict[str, Any] | None:
        if isinstance(req, protocol.FrameRequest):
            return self.frame(req.t_s)
        return {"type": "error", "error": "this is a recording: nothing can be sent to it"}

    def index_at(self, t_s: float) -> int:
        """The last sample at or before `t_s` (the first one before the start)."""
        return max(0, int(np.searchsorted(self.run.time_s, t_s, side="right")) - 1)

    def state_at(self, i: int) -> SwarmState:
        r = self.run
        t = float(r.time_s[i])
        state = SwarmState(r.geometry, expected=r.n)
        for k in range(r.n):
            u = UavState(k + 1, float(r.time_s[0]), last_s=t, position_s=t)
            u.east_m, u.north_m = float(r.east_m[i, k]), float(r.north_m[i, k])
            u.alt_rel_m = float(r.alt_m[i, k])
            u.heading_deg = float(r.course_deg[i, k])
            u.groundspeed_mps = float(r.speed_mps[i, k])
            u.params = dict(r.initial_params[k])
            for ch in r.param_changes[k]:
                if ch.t_s > t:
                    break
                u.params[ch.name] = ch.value
            modes = r.modes[k]
            j = bisect_right([m[0] for m in modes], t)
            u.mode = modes[j - 1][1] if j else None  # before its OBC's first record
            state.uavs[u.sysid] = u
        return state

    def frame(self, t_s: float) -> dict[str, Any]:
        r = self.run
        i = self.index_at(t_s)
        t = float(r.time_s[i])
        state = self.state_at(i)
        tracks = {str(k + 1): self._track(i, k) for k in range(r.n)}
        lo = int(np.searchsorted(r.time_s, t - snapshot.SERIES_S, side="left"))
        rows = list(range(i, lo - 1, -self._series_stride))[::-1]
        radius = [{k + 1: float(self._radii_m[j, k]) for k in range(r.n)} for j in rows]
        seps = [{k + 1: float(self._seps_deg[j, k]) for k in range(r.n)} for j in rows]
        load = [self._radio_rate(float(r.time_s[j])) for j in rows]
        series = snapshot.series_doc([float(r.time_s[j]) for j in rows], radius, seps, load,
                                     "radio bytes written by the OBCs (B/s)")
        shown = bisect_right(self._event_times, t)
        doc = snapshot.snapshot(
            state, t, mode="recording", tracks=tracks, series=series,
            load={"label": "radio", "bytes_per_s": self._radio_rate(t), "busy_pct": None},
            writes=[], events=r.events[max(0, shown - EVENTS_SHOWN):shown], signed=False)
        doc["requested_t"] = t_s
        return doc

    def _track(self, i: int, k: int) -> list[list[float]]:
        """UAV k's last TRACK_LENGTH_M of path up to sample i, a point per TRACK_STEP_M."""
        path = self._path_m[: i + 1, k]
        lo = int(np.searchsorted(path, path[i] - snapshot.TRACK_LENGTH_M, side="left"))
        marks = np.arange(path[lo], path[i] + 1e-9, snapshot.TRACK_STEP_M)
        rows = np.unique(np.searchsorted(path, marks, side="left").clip(lo, i))
        r = self.run
        return [[round(float(r.east_m[j, k]), 2), round(float(r.north_m[j, k]), 2)]
                for j in rows]

    def _radio_rate(self, t_s: float) -> float | None:
        b = self.run.radio_bytes
        k = math.floor((t_s - self.run.radio_bin_s) / self.run.radio_bin_s)  # last whole bin
        if not 0 <= k < len(b):
            return None
        return float(b[k]) / self.run.radio_bin_s
