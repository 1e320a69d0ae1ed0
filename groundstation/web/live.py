"""The live face: the ground station's MAVLink loop, feeding the web server.

:meth:`LiveFace.step` is one turn of the loop the terminal view also runs around
:meth:`GroundStation.pump`: traffic in, the parameter operations' requests out, and, every
``push_period_s``, one document (:mod:`groundstation.web.snapshot`) handed to the server.
Requests from pages arrive on a thread-safe queue and are acted on here, in the loop's own
thread, so the swarm's model has a single writer and never waits for a page.

Writes are the terminal's confirmed writes (:mod:`groundstation.actions`): each one is listed
for every page as pending, then confirmed (the echoed PARAM_VALUE matched) or refused (the OBC
echoed its unchanged value and said why in a STATUSTEXT, shown as it came) or failed (no echo
after three tries). With a signing key the station's codec signs every write; the key stays
in this process.
"""

from __future__ import annotations

import itertools
import json
import math
import queue
import threading
from collections import deque
from pathlib import Path
from typing import Any, NotRequired, TypedDict

from groundstation import actions, reshape
from groundstation.links import RadioLink, UdpLink
from groundstation.paramclient import FetchParams, ParamOp, SetParam
from groundstation.station import GroundStation
from groundstation.swarmstate import mode_name
from groundstation.web import protocol, snapshot
from groundstation.web.server import WebServer
from obc.formation import FormationError

PUSH_PERIOD_S = 0.25  # the OBCs' default UDP telemetry rate is 4 Hz
WRITES_KEPT = 60
EVENTS_KEPT = 100
SUPERVISION_POLL_S = 1.0


def param_catalogue() -> list[dict[str, Any]]:
    """Every parameter an OBC may have: name, unit, range, meaning (for the page's editor)."""
    return [{"name": s.name, "unit": s.unit, "lo": s.lo, "hi": s.hi, "doc": s.doc,
             "default": s.default} for s in actions.known_specs().values()]


def plan_doc(state: Any, p: reshape.Plan) -> dict[str, Any]:
    """A designed formation, for the page to show before it is sent."""
    places = None
    ring = state.complete()
    if ring is not None and state.geometry.target_en_m is not None:
        places = snapshot.predicted_places(p.predicted, [u.east_m for u in ring],
                                           [u.north_m for u in ring],
                                           state.geometry.target_en_m)
    return {"requested_deg": list(p.requested_deg), "radius_kept_m": round(p.radius_kept_m, 3),
            "radius_source": p.radius_source, "k": p.design.k, "d": p.design.d,
            "rho_now": list(p.current_rho), "rho_new": list(p.design.rho),
            "predicted": snapshot.equilibrium_doc(p.predicted, p.design.k, places)}


class WriteEntry(TypedDict):
    """One parameter write as the page lists it (its JSON document)."""

    id: int
    uav: int
    name: str
    value: float
    state: str  # pending, confirmed, refused or failed
    reason: str | None
    group: str  # "set" or "formation"
    t: float  # s since the station started
    echo: NotRequired[float | None]  # the value the UAV reported back, once confirmed


class LiveFace:
    def __init__(self, station: GroundStation, *, title: str, signed: bool,
                 supervision_file: Path | None = None,
                 push_period_s: float = PUSH_PERIOD_S) -> None:
        self.station = station
        self.title = title
        self.signed = signed
        self.supervision_file = supervision_file
        self.push_period_s = push_period_s
        self.server: WebServer | None = None
        self.history = snapshot.History()
        self.writes: deque[WriteEntry] = deque(maxlen=WRITES_KEPT)
        self.events: deque[dict[str, Any]] = deque(maxlen=EVENTS_KEPT)
        self.pushes = 0
        self._inbox: queue.SimpleQueue[tuple[int, protocol.Request]] = queue.SimpleQueue()
        self._t0 = station.now()
        self._next_push = self._t0
        self._write_ids = itertools.count(1)
        self._pending: list[tuple[WriteEntry, SetParam]] = []
        self._gain_ops: dict[tuple[int, str], ParamOp] = {}
        self._fetch_ops: dict[int, ParamOp] = {}
        self._modes: dict[int, int | None] = {}
        self._status_seen: dict[int, int] = {}
        self._supervision_seen = 0
        self._next_supervision = self._t0
        self._rate_mark: tuple[float, int] | None = None
        self._rate: float | None = None

    # -- what the server asks (from its threads) --------------------------------------------
    def hello(self) -> dict[str, Any]:
        return {"type": "hello", "mode": "live", "title": self.title, "signed": self.signed,
                "n": self.station.state.expected, "params": param_catalogue(),
                "push_period_s": self.push_period_s}

    def request(self, page: int, req: protocol.Request) -> dict[str, Any] | None:
        self._inbox.put((page, req))
        return None

    # -- the loop ---------------------------------------------------------------------------
    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            self.step()

    def step(self) -> None:
        st = self.station
        st.pump(max(0.0, min(0.05, self._next_push - st.now())))
        while True:
            try:
                page, req = self._inbox.get_nowait()
            except queue.Empty:
                break
            reply = self._act(req)
            if reply is not None and self.server is not None:
                self.server.send_to(page, reply)
        now = st.now()
        self._ask_parameters()
        self._follow_writes(now)
        self._collect_events(now)
        if now >= self._next_push:
            self._next_push = now + self.push_period_s
            self.push(now)

    def time_s(self, now: float) -> float:
        return now - self._t0

    def document(self, now: float) -> dict[str, Any]:
        load, label, value = self._load(now)
        self.history.add(self.station.state, self.time_s(now), value)
        return snapshot.snapshot(
            self.station.state, now, mode="live", tracks=self.history.tracks_doc(),
            series=self.history.series_doc(label), load=load, writes=list(self.writes),
            events=list(self.events), signed=self.signed) | {"t": round(self.time_s(now), 3)}

    def push(self, now: float) -> None:
        doc = self.document(now)
        self.pushes += 1
        if self.server is not None:
            self.server.publish(doc)

    # -- requests ---------------------------------------------------------------------------
    def _act(self, req: protocol.Request) -> dict[str, Any] | None:
        state = self.station.state
        if isinstance(req, protocol.SetRequest):
            try:
                uavs = actions.resolve_uavs(state, actions.ALL if req.uav is None
                                            else str(req.uav))
            except ValueError as exc:
                return {"type": "error", "error": str(exc)}
            if not uavs:
                return {"type": "error", "error": "no UAV heard yet"}
            action = actions.set_action(uavs, req.name, req.value)
            ids = [self._start_write(op, "set")  # type: ignore[arg-type]  # set_action: SetParams
                   for op in action.ops]
            return {"type": "sent", "writes": ids}
        if isinstance(req, protocol.FormationRequest):
            try:
                p = reshape.plan(state, req.separations_deg, req.radius_m)
            except FormationError as exc:
                return {"type": "formation", "send": req.send, "error": str(exc)}
            doc = {"type": "formation", "send": req.send, "plan": plan_doc(state, p)}
            if req.send:
                ids = [self._start_write(op, "formation") for op in reshape.operations(p)]
                doc["writes"] = ids
                self._event(self.station.now(), None, "formation sent: " + ", ".join(
                    f"{f:g}" for f in req.separations_deg) + f" deg at R = {p.radius_kept_m:.1f}"
                    " m")
            return doc
        if isinstance(req, protocol.FetchRequest):
            uavs = sorted(state.uavs) if req.uav is None else [req.uav]
            for u in uavs:
                self._fetch_ops[u] = self.station.params.add(FetchParams(u))
            return {"type": "sent", "fetch": uavs}
        return {"type": "error", "error": "frames are for recordings; this swarm is live"}

    def _start_write(self, op: SetParam, group: str) -> int:
        entry: WriteEntry = {"id": next(self._write_ids), "uav": op.sysid, "name": op.name,
                             "value": op.value, "state": "pending", "reason": None,
                             "group": group, "t": round(self.time_s(self.station.now()), 2)}
        self.station.params.add(op)
        self.writes.append(entry)
        self._pending.append((entry, op))
        return int(entry["id"])

    def _follow_writes(self, now: float) -> None:
        still = []
        for entry, op in self._pending:
            if not op.done:
                still.append((entry, op))
                continue
            if op.ok:
                entry["state"] = "confirmed"
                entry["echo"] = op.echo
            else:
                entry["state"] = "refused" if "refused" in (op.error or "") else "failed"
                entry["reason"] = op.error
                if entry["state"] == "failed":  # a refusal is in the events as the OBC said it
                    self._event(now, op.sysid, op.error or "write failed")
        self._pending = still

    def _ask_parameters(self) -> None:
        """PUR_RHO and PUR_K of every UAV (the prediction needs them), and its whole list
        once (the parameter editor shows every value)."""
        st = self.station
        for key, op in list(self._gain_ops.items()):
            if op.done and not op.ok:
                del self._gain_ops[key]
        for op in actions.gain_requests(st.state, set(self._gain_ops)):
            self._gain_ops[(op.sysid, op.name)] = st.params.add(op)
        for u in st.state.uavs:
            if u not in self._fetch_ops:  # once; the page's "read all" asks again
                self._fetch_ops[u] = st.params.add(FetchParams(u))

    # -- events -----------------------------------------------------------------------------
    def _event(self, now: float, uav: int | None, text: str) -> None:
        self.events.append({"t": round(self.time_s(now), 2), "uav": uav, "text": text})

    def _collect_events(self, now: float) -> None:
        for u in self.station.state.sorted():
            before = self._modes.get(u.sysid, -1)
            if u.mode != before:
                if before != -1:
                    self._event(now, u.sysid, f"mode {mode_name(before)} -> "
                                f"{u.mode_name}")
                else:
                    self._event(now, u.sysid, f"heard, mode {u.mode_name}")
                self._modes[u.sysid] = u.mode
            new = u.status_total - self._status_seen.get(u.sysid, 0)
            if new > 0:
                for _, text in list(u.status)[-new:]:
                    self._event(now, u.sysid, text)
            self._status_seen[u.sysid] = u.status_total
        if self.supervision_file is not None and now >= self._next_supervision:
            self._next_supervision = now + SUPERVISION_POLL_S
            for ev in self._read_supervision(self.supervision_file):
                self._event(now, None, supervision_text(ev))

    def _read_supervision(self, path: Path) -> list[dict[str, Any]]:
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return []
        if not isinstance(doc, list):
            return []
        new = [e for e in doc[self._supervision_seen:] if isinstance(e, dict)]
        self._supervision_seen = len(doc)
        return new

    # -- load -------------------------------------------------------------------------------
    def _load(self, now: float) -> tuple[dict[str, Any] | None, str, float | None]:
        radio = self.station.link_of(RadioLink)
        if radio is not None:
            rate = radio.load.bytes_per_s(now)
            busy = 100 * radio.load.occupancy(now)
            return ({"label": "radio", "bytes_per_s": round(rate, 1),
                     "busy_pct": round(busy, 2)}, "radio channel busy (%)", busy)
        udp = self.station.link_of(UdpLink)
        if udp is None:
            return None, "", None
        if self._rate_mark is None or now - self._rate_mark[0] >= 1.0:
            if self._rate_mark is not None:
                self._rate = (udp.bytes_in - self._rate_mark[1]) / (now - self._rate_mark[0])
            self._rate_mark = (now, udp.bytes_in)
        udp_rate = self._rate
        return ({"label": "udp", "bytes_per_s": None if udp_rate is None else round(udp_rate, 1),
                 "busy_pct": None}, "telemetry in on UDP (B/s)", udp_rate)


def supervision_text(ev: dict[str, Any]) -> str:
    """One line for a launcher event (events.json): restarts, exits, absent OBCs."""
    what = str(ev.get("event", "event"))
    who = ev.get("process", "")
    extra = {k: v for k, v in ev.items() if k not in ("event", "process", "wall_s", "sim_t")
             and v is not None}
    sim_t = ev.get("sim_t")
    at = f" at sim t = {sim_t:.1f} s" if isinstance(sim_t, int | float) \
        and math.isfinite(sim_t) else ""
    tail = "".join(f" {k}={v}" for k, v in extra.items())
    return f"{who} {what}{at}{tail}".strip()
