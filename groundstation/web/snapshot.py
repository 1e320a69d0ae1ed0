"""What the page shows, as one JSON-ready dict: the picture, the table, the plots' history.

Pure: the functions take the ground station's :class:`~groundstation.swarmstate.SwarmState`
and the time, never a clock or a socket, so a live swarm and a recorded run (which fills a
SwarmState from ``truth.csv`` and the journals) give the page the same document. The predicted
formation is :mod:`obc.formation`'s equilibrium of the gains in force (through
:meth:`SwarmState.predicted`); nothing here re-derives it.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from groundstation.swarmstate import SwarmState, UavState
from obc import formation
from wire import modes

SILENT_S = 3.0  # a UAV unheard this long is drawn as silent (3 telemetry periods at 1 Hz)
FALLBACK_MODES = {modes.CUSTOM_MODE[m]: m for m in modes.FALLBACK_MODES}
# A fading track is the last TRACK_LENGTH_M of path (about one orbit of the paper's
# circles), one point per TRACK_STEP_M: by distance, not time, so that it looks the same
# whatever the speed-up of a realtime run or the telemetry rate.
TRACK_LENGTH_M = 500.0
TRACK_STEP_M = 2.0
SERIES_S = 300.0  # time plots' window
SERIES_PERIOD_S = 1.0


def _num(value: float | None, digits: int = 2) -> float | None:
    """A finite number rounded for the page, or None (JSON null)."""
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), digits)


def predicted_places(eq: formation.Equilibrium, east_m: Sequence[float],
                     north_m: Sequence[float], target_en: Sequence[float]
                     ) -> list[tuple[float, float]]:
    """Where each UAV sits in the equilibrium `eq`, turned to match the swarm now.

    The equilibrium fixes the separations and the radius but not the polygon's rotation (it
    turns at V / R): the rotation drawn is the circular mean of (measured angle of UAV i minus
    its place in the polygon), the one closest to the UAVs in the least-squares sense on the
    circle."""
    theta = np.arctan2(np.asarray(north_m) - target_en[1], np.asarray(east_m) - target_en[0])
    offsets = np.concatenate(([0.0], np.cumsum(eq.separations_rad)[:-1]))
    rot = float(np.angle(np.mean(np.exp(1j * (theta - offsets)))))
    angles = rot + offsets
    return [(float(target_en[0] + eq.radius_m * math.cos(a)),
             float(target_en[1] + eq.radius_m * math.sin(a))) for a in angles]


def equilibrium_doc(eq: formation.Equilibrium, k: float,
                    places: list[tuple[float, float]] | None) -> dict[str, Any]:
    return {"d": eq.d, "radius_m": _num(eq.radius_m, 3), "rho_eq": _num(eq.rho_eq, 6),
            "k": _num(k, 6), "separations_deg": [_num(f, 3) for f in eq.separations_deg],
            "inter_agent_m": [_num(c, 2) for c in eq.inter_agent_m],
            "places": None if places is None else [[_num(e), _num(n)] for e, n in places]}


def uav_doc(state: SwarmState, u: UavState, now_s: float) -> dict[str, Any]:
    """One row of the table and one marker of the picture."""
    loss = u.loss_fraction(now_s)
    age = now_s - u.last_s
    return {
        "sysid": u.sysid, "mode": u.mode_name, "fallback": FALLBACK_MODES.get(u.mode or 0),
        "silent": not age < SILENT_S,
        "east_m": _num(u.east_m), "north_m": _num(u.north_m), "alt_m": _num(u.alt_rel_m, 1),
        "airspeed_mps": _num(u.airspeed_mps), "groundspeed_mps": _num(u.groundspeed_mps),
        "heading_deg": _num(u.heading_deg, 1), "target_m": _num(state.distance_to_target_m(u)),
        "separation_deg": _num(state.separation_deg(u)),
        "neighbour_m": _num(state.neighbour_distance_m(u)),
        "rho": _num(u.rho, 6), "k": _num(u.k, 6), "rho_used": _num(u.rho_used, 4),
        "loss_pct": _num(None if loss is None else 100 * loss, 1),
        "rssi_dbm": _num(u.rssi_dbm, 0), "age_s": _num(age, 1), "links": sorted(u.links),
        "params": {name: _num(v, 7) for name, v in u.params.items()},
    }


def picture_doc(state: SwarmState) -> dict[str, Any]:
    """Measured and predicted formation: separations, radius, places."""
    measured = state.measured()
    predicted = state.predicted()
    m_doc = None
    if measured is not None:
        m_doc = {"d": int(measured.d),
                 "separations_deg": [_num(math.degrees(f), 3) for f in measured.separations_rad],
                 "radii_m": [_num(r) for r in measured.radii_m],
                 "radius_m": _num(float(np.mean(measured.radii_m)), 3)}
    p_doc = None
    gains = state.gains()
    if predicted is not None and gains is not None:
        positions = state.positions()
        places = None
        if positions is not None and state.geometry.target_en_m is not None:
            places = predicted_places(predicted, positions[0], positions[1],
                                      state.geometry.target_en_m)
        p_doc = equilibrium_doc(predicted, gains[1], places)
    return {"measured": m_doc, "predicted": p_doc}


@dataclass
class History:
    """The fading tracks and the time plots' samples, kept by the live ground station.

    Time is an argument (the ground station's clock); tracks are thinned by distance and
    plot samples to one per period, both windowed, so the document stays the same size
    however long the swarm flies."""

    tracks: dict[int, deque[tuple[float, float, float]]] = field(default_factory=dict)
    # per UAV: (path length from its first point, east, north)
    series: deque[tuple[float, dict[int, float | None], dict[int, float | None], float | None]] \
        = field(default_factory=deque)
    _next_series_s: float = -math.inf

    def add(self, state: SwarmState, now_s: float, load: float | None) -> None:
        for u in state.sorted():
            if u.east_m is None or u.north_m is None:
                continue
            track = self.tracks.setdefault(u.sysid, deque())
            if not track:
                track.append((0.0, u.east_m, u.north_m))
                continue
            step = math.hypot(u.east_m - track[-1][1], u.north_m - track[-1][2])
            if step >= TRACK_STEP_M:
                track.append((track[-1][0] + step, u.east_m, u.north_m))
            while track and track[-1][0] - track[0][0] > TRACK_LENGTH_M:
                track.popleft()
        if now_s >= self._next_series_s:
            self._next_series_s = now_s + SERIES_PERIOD_S
            self.series.append((now_s,
                                {u.sysid: state.distance_to_target_m(u) for u in state.sorted()},
                                {u.sysid: state.separation_deg(u) for u in state.sorted()},
                                load))
            while self.series and self.series[0][0] < now_s - SERIES_S:
                self.series.popleft()

    def tracks_doc(self) -> dict[str, list[list[float | None]]]:
        return {str(k): [[_num(e), _num(n)] for _, e, n in v] for k, v in self.tracks.items()}

    def series_doc(self, label: str) -> dict[str, Any]:
        return series_doc([s[0] for s in self.series], [s[1] for s in self.series],
                          [s[2] for s in self.series], [s[3] for s in self.series], label)


def series_doc(times: Sequence[float], radius: Sequence[Mapping[int, float | None]],
               separation: Sequence[Mapping[int, float | None]], load: Sequence[float | None],
               label: str) -> dict[str, Any]:
    ids = sorted({k for r in radius for k in r})
    return {"t": [_num(t, 2) for t in times],
            "radius_m": {str(i): [_num(r.get(i)) for r in radius] for i in ids},
            "separation_deg": {str(i): [_num(s.get(i)) for s in separation] for i in ids},
            "load": [_num(x, 1) for x in load], "load_label": label}


def snapshot(state: SwarmState, now_s: float, *, mode: str, tracks: dict[str, Any],
             series: dict[str, Any], load: dict[str, Any] | None,
             writes: Sequence[Mapping[str, object]],
             events: list[dict[str, Any]], signed: bool) -> dict[str, Any]:
    """The whole document pushed to every page."""
    target = state.geometry.target_en_m
    return {"type": "snapshot", "mode": mode, "t": _num(now_s, 3), "n": state.size,
            "target": None if target is None else [target[0], target[1]],
            "uavs": [uav_doc(state, u, now_s) for u in state.sorted()],
            **picture_doc(state), "tracks": tracks, "series": series, "load": load,
            "writes": writes, "events": events, "signed": signed}
