"""The flight-dynamics process's deterministic core: the sim <-> OBC frame protocol.

No sockets and no clock inside: the wall clock comes in as an argument (``now_s``, seconds of a
monotonic clock, read by the caller), datagrams come in as bytes, and what the core decides
comes out as values. The process (:mod:`sim.process`) only moves bytes, sleeps until the next
deadline and handles signals; the tests drive the same core with a clock value they choose.

In (each call returns the datagrams to send now, in order, as ``(destination, bytes)``;
``destination`` is an OBC's index 0..n-1 or :data:`LINK`, the radio network's feed port):

* :meth:`SimCore.start`       once, when the run starts;
* :meth:`SimCore.on_datagram` a datagram that arrived on the sim's port (an OBC's answer, the
  radio network's ACK, or anything else);
* :meth:`SimCore.on_time`     the clock reached :attr:`SimCore.deadline_s` with nothing else
  to hand over;
* :meth:`SimCore.stop`        finish the frame in progress, then :attr:`SimCore.done`.

Out, besides the datagrams: :attr:`SimCore.deadline_s`, the wall time by which the core must be
called again if no datagram comes (``now_s`` of the last call when it is due at once); the
records the process writes (:class:`Records`: ground truth, tlog packets, status lines), which
it takes after every call; :meth:`SimCore.result` at the end.

A frame is the IMU period. At each frame the sim sends every OBC its sensor packets (GPS and
the target bearing when due, HIL_SENSOR last), integrates the airframes over the frame with
the commands held, and moves its clock on. Between two frames (:attr:`SimCore.deadline_s` is
then due at once) the process writes the frame's records; a datagram handed over there is
taken only after the next frame has begun. Rules, lockstep:

* A frame advances only once every present OBC has answered it (a HIL_ACTUATOR_CONTROLS
  stamped with the frame's time) and, with a radio network, the network has acknowledged the
  frame's FEED.
* The answers to frame k act from frame k+1 on: frame k is integrated while the OBCs compute.
  Frame k+1 goes out as soon as it is integrated and the radio network has acknowledged frame
  k (its RADIO_RX counts are in that ACK), before frame k's answers are in: nothing in it
  depends on them.
* Held answers: an answer to frame k+1 that comes while frame k is collected is held, and
  handled (its command, its RADIO_TX count) once frame k+1 has been integrated, as if it had
  come then; it neither acts early nor answers frame k.
* Absent OBCs: an OBC that has not answered ``lockstep_timeout_s`` of wall time after the
  frame began (``first_frame_timeout_s`` for the first frame) is counted (``timeouts``),
  reported, marked absent and not waited for again until it answers, so one dead OBC costs
  one timeout, not one per frame. A radio network that has not acknowledged within
  ``max(1, 2 * lockstep_timeout_s)`` is likewise counted (``link_ack_timeouts``) and not waited
  for until an ACK comes; the frame sent ahead then goes out with the counts known.
* Late and overtaken answers: an answer to an earlier frame acts (counted in
  ``late_answers``) unless the UAV already holds the command of a later frame (overtaken: also
  counted, the newer command stays).

Realtime: frame k is sent once the clock reaches ``start + t_k / speed_factor`` (its lateness
recorded, and counted in ``missed_frames`` beyond one frame period); the datagrams handed over
before the next call act over frame k, later ones from frame k+1 on; an answer is late once the
sim has integrated past the frame after the one it answers.

Both modes: a datagram that is neither an answer nor a RADIO_TX count of a UAV of the run,
nor a well-formed ACK, is counted in ``bad_datagrams`` and changes nothing; an answer whose
command is not a finite number on a channel the airframe flies by is counted in
``bad_controls``, the UAV keeps its previous command, and the answer still counts as one.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim import hilmsgs
from sim.config import SimConfig
from sim.fleet import Fleet
from sim.sensors import SensorSuite
from sim.truth import Truth
from wire import fastmav, feed, hil

LINK = -1  # the destination of a datagram for the radio network (OBCs are 0..n-1)
Datagram = tuple[int, bytes]  # (destination, payload)


class Phase(enum.Enum):
    BOUNDARY = "boundary"  # between two frames (or at the start): due at once
    COLLECT = "collect"  # lockstep: the frame's answers and the radio network's ACK
    WAIT = "wait"  # realtime: until the frame's wall-clock deadline
    SENT = "sent"  # realtime: the frame is out; integrated after the datagrams already in
    DONE = "done"


@dataclass
class Ahead:
    """Lockstep: frame k+1, ready while frame k's answers are collected."""

    t_us: int
    frames: list[list[bytes]]  # each OBC's packets
    sent: bool = False


@dataclass
class Records:
    """What the process writes, in the order the core produced it; it empties the lists."""

    truth: list[tuple[float, Truth]] = field(default_factory=list)  # (sim time s, truth)
    tlog: list[tuple[int, int, list[Any]]] = field(default_factory=list)  # (uav, t_us, packets)
    status: list[dict[str, Any]] = field(default_factory=list)  # status lines (JSON objects)


class SimCore:
    def __init__(self, cfg: SimConfig, fleet: Fleet, sensors: SensorSuite) -> None:
        self.cfg = cfg
        self.fleet = fleet
        self.sensors = sensors
        self.codec = hil.new_mavlink(hil.SIM_SYSID, hil.SIM_COMPID)
        self.has_link = bool(cfg.link_feed)
        self.records = Records()
        self.time_us = 0
        self.frame = 0
        self.uavs = set(range(cfg.n))  # indices
        self.absent: set[int] = set()  # not waited for until they answer again
        self.pending: set[int] = set()  # present OBCs that have not answered this frame yet
        self.node_ids = np.arange(1, cfg.n + 1)
        self.tx_bytes = [feed.TX_BYTES_UNKNOWN] * cfg.n  # RADIO_TX reported by each OBC
        self.rx_bytes: list[int | None] = [None] * cfg.n  # the link's ACK counts
        self.rx_sent: list[int | None] = [None] * cfg.n  # last RADIO_RX told to each OBC
        self.answered_us = [-1] * cfg.n  # frame time of the answer whose command each UAV holds
        self.ack_pending = False
        self.link_absent = False
        self.ahead: Ahead | None = None  # lockstep: the next frame, while this one is collected
        self.held: list[bytes] = []  # lockstep: answers to the frame sent ahead, until its turn
        self.counters = {"frames": 0, "late_answers": 0, "timeouts": 0, "bad_datagrams": 0,
                         "link_ack_timeouts": 0, "missed_frames": 0, "bad_controls": 0}
        self.lateness_ms: list[float] = []
        self.absent_events: list[dict[str, Any]] = []
        self.deadline_s = math.inf
        self._phase = Phase.BOUNDARY
        self._out: list[Datagram] = []
        self._stop = False
        self._end_us = int(round(cfg.duration_s * 1e6))
        self._truth_every = cfg.frames_per(cfg.truth_rate_hz)
        self._frame_ms = cfg.frame_period_us * 1e-3 / cfg.speed_factor  # realtime, wall
        self._wall0_s = self._last_status_s = 0.0
        self._answer_deadline_s = self._ack_deadline_s = math.inf
        self._obs = np.zeros(0)
        self._truth: Truth | None = None

    # -- the entry points ----------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._phase is Phase.DONE

    def start(self, now_s: float) -> list[Datagram]:
        """The run starts at wall time `now_s`: ground truth at t = 0, in lockstep frame 0."""
        self._wall0_s = self._last_status_s = now_s
        self._status(event="start")
        self._obs = self.fleet.observe()
        self._truth = Truth.from_state(self.fleet.state, self._obs)
        self.records.truth.append((self.time_us * 1e-6, self._truth))
        if self.cfg.lockstep:
            self._send_frame(self._frame_parts(self.time_us, self.frame, self._truth, self._obs),
                             self.time_us)
        self._phase = Phase.BOUNDARY
        self.deadline_s = now_s
        return self._take()

    def on_datagram(self, data: bytes, now_s: float) -> list[Datagram]:
        """A datagram that arrived on the sim's port by wall time `now_s`."""
        while self._phase is Phase.BOUNDARY:
            self._advance(now_s)  # the next frame begins before anything else is taken in
        if self._phase is Phase.DONE:
            return self._take()
        self._on_datagram(data)
        if self._phase is Phase.COLLECT:
            self._collect(now_s)
        return self._take()

    def on_time(self, now_s: float) -> list[Datagram]:
        """The clock read `now_s`: do what is due by then."""
        self._advance(now_s)
        return self._take()

    def stop(self) -> None:
        """Finish the frame in progress, then stop (SIGTERM, a log that cannot be written)."""
        self._stop = True

    def result(self, now_s: float, write_failed: str | None = None) -> dict[str, Any]:
        """The run's summary at wall time `now_s` (`write_failed`: the process's log failure)."""
        wall = now_s - self._wall0_s
        result: dict[str, Any] = {
            "done": not self._stop, "t": self.time_us * 1e-6, "wall_s": wall,
            "rtf": (self.time_us * 1e-6) / wall if wall > 0 else 0.0,
            "counters": self.counters, "absent_events": self.absent_events}
        if write_failed is not None:
            result["write_failed"] = write_failed
        if self.lateness_ms:
            arr = np.asarray(self.lateness_ms)
            result["lateness_ms"] = {"p50": float(np.percentile(arr, 50)),
                                     "p99": float(np.percentile(arr, 99)),
                                     "max": float(arr.max())}
        return result

    def _take(self) -> list[Datagram]:
        out = self._out
        self._out = []
        return out

    # -- the frame's steps ---------------------------------------------------------------------
    def _advance(self, now_s: float) -> None:
        while True:
            phase = self._phase
            if phase is Phase.BOUNDARY:
                if self._stop or self.time_us >= self._end_us:
                    self._phase = Phase.DONE
                    self.deadline_s = math.inf
                    return
                if self.cfg.lockstep:
                    self._begin_lockstep(now_s)
                    return
                self._phase = Phase.WAIT
                self.deadline_s = self._wall0_s + self.time_us * 1e-6 / self.cfg.speed_factor
            elif phase is Phase.WAIT:
                if now_s < self.deadline_s:
                    return
                self._send_realtime(now_s)
                return
            elif phase is Phase.SENT:
                self._integrate_frame()
                self._end_frame(now_s)
                return
            elif phase is Phase.COLLECT:
                self._collect(now_s)
                return
            else:
                return

    def _begin_lockstep(self, now_s: float) -> None:
        """Frame k: feed the radio network, integrate [t_k, t_k+1] with the commands answered
        to frame k-1, send frame k+1 when it may go, take in the answers held for frame k."""
        cfg = self.cfg
        assert self._truth is not None
        if self.has_link:
            self._feed_link(self._truth)
        self.pending = self.uavs - self.absent
        self._integrate_frame()
        t_next = self.time_us + cfg.frame_period_us
        if t_next < self._end_us:
            self.ahead = Ahead(t_next, self._frame_parts(t_next, self.frame + 1, self._truth,
                                                         self._obs))
            self._send_ahead()
        held, self.held = self.held, []  # the answers to this frame that came during the last
        for data in held:
            self._on_obc_datagram(data)
        timeout = cfg.first_frame_timeout_s if self.frame == 0 else cfg.lockstep_timeout_s
        self._answer_deadline_s = now_s + timeout
        self._ack_deadline_s = now_s + max(1.0, 2 * cfg.lockstep_timeout_s)
        self._phase = Phase.COLLECT
        self._collect(now_s)

    def _collect(self, now_s: float) -> None:
        """Lockstep: end the frame once every present OBC answered it and the radio network
        acknowledged it; time out who has not by the deadlines."""
        pending = self.pending
        while True:
            if not pending and not self.ack_pending:
                if self.ahead is not None:
                    # into the tlogs after this frame's answers: each stays in sim-time order
                    self._log_frame(self.ahead.frames, self.ahead.t_us)
                    self.ahead = None
                self._end_frame(now_s)
                return
            if self.ack_pending and now_s >= self._ack_deadline_s:
                self.ack_pending = False
                self.link_absent = True
                self.counters["link_ack_timeouts"] += 1
                ev = {"t": self.time_us * 1e-6, "process": "link", "event": "timeout"}
                self.absent_events.append(ev)
                self._status(event=ev)
                self._send_ahead()  # with the RADIO_RX counts it has
                continue
            if pending and now_s >= self._answer_deadline_s:
                for i in sorted(pending):
                    self.absent.add(i)
                    self.counters["timeouts"] += 1
                    ev = {"t": self.time_us * 1e-6, "uav": i + 1, "event": "timeout"}
                    self.absent_events.append(ev)
                    self._status(event=ev)
                pending.clear()
                continue
            break
        self.deadline_s = min(self._answer_deadline_s if pending else math.inf,
                              self._ack_deadline_s if self.ack_pending else math.inf)

    def _send_realtime(self, now_s: float) -> None:
        """Realtime: frame k at its deadline (`deadline_s`), reached at `now_s`."""
        late_ms = (now_s - self.deadline_s) * 1e3
        self.lateness_ms.append(late_ms)
        if late_ms > self._frame_ms:
            self.counters["missed_frames"] += 1
        assert self._truth is not None
        if self.has_link:
            self._feed_link(self._truth)
        self._send_frame(self._frame_parts(self.time_us, self.frame, self._truth, self._obs),
                         self.time_us)
        self._phase = Phase.SENT
        self.deadline_s = now_s

    def _integrate_frame(self) -> None:
        """Advance the airframes over the frame; what they look like at its end."""
        self.fleet.advance(self.cfg.step_s, self.cfg.steps_per_frame)
        self._obs = self.fleet.observe()
        self._truth = Truth.from_state(self.fleet.state, self._obs)

    def _end_frame(self, now_s: float) -> None:
        """The clock moves to the frame just integrated: truth, status, then a boundary."""
        cfg = self.cfg
        self.time_us += cfg.frame_period_us
        self.frame += 1
        self.counters["frames"] = self.frame
        if self.frame % self._truth_every == 0 or self.time_us >= self._end_us:
            assert self._truth is not None
            self.records.truth.append((self.time_us * 1e-6, self._truth))
        if now_s - self._last_status_s >= 1.0 / cfg.status_rate_hz:
            self._last_status_s = now_s
            wall = now_s - self._wall0_s
            truth = self._truth
            assert truth is not None
            extra = {} if cfg.lockstep else {"missed": self.counters["missed_frames"]}
            self._status(rtf=(self.time_us * 1e-6) / wall if wall > 0 else 0.0, **extra,
                         pos=[[round(float(e), 2), round(float(n), 2)] for e, n in
                              zip(truth.east_m, truth.north_m, strict=True)])
        self._phase = Phase.BOUNDARY
        self.deadline_s = now_s

    # -- outgoing ------------------------------------------------------------------------------
    def _feed_link(self, truth: Truth) -> None:
        """Send the frame's FEED (positions, time, the OBCs' RADIO_TX counts)."""
        # A radio network that stopped answering is not waited for until it answers again.
        self.ack_pending = self.cfg.lockstep and not self.link_absent
        self._out.append((LINK, feed.encode_feed_arrays(
            self.time_us, self.frame, self.node_ids, truth.east_m, truth.north_m,
            -truth.down_m, self.tx_bytes, self.cfg.lockstep)))

    def _frame_parts(self, t_us: int, frame: int, truth: Truth,
                     obs: NDArray[np.float64]) -> list[list[bytes]]:
        """Each OBC's MAVLink packets of frame `frame` (sim time `t_us`), RADIO_RX aside."""
        cfg = self.cfg
        state = self.fleet.state
        sens = self.sensors
        imu = sens.imu.sample(state, obs, 1.0 / cfg.imu_rate_hz)
        sensor_packets = hilmsgs.hil_sensor(self.codec, t_us, imu, sens.mag.sample(state),
                                            sens.baro.sample(state),
                                            sens.pitot.sample(obs, self.fleet.params))
        if frame % cfg.frames_per(cfg.gps_rate_hz) == 0:
            sens.gps.measure(t_us * 1e-6, state, obs)
        gps_msgs = [hilmsgs.hil_gps(fix) for fix in sens.gps.due(t_us * 1e-6)]
        vision_due = frame % cfg.frames_per(cfg.vision_rate_hz) == 0
        if vision_due:
            bearing, depression, rng = hilmsgs.target_bearings(truth, cfg.target_en_m)
        frames = []
        for i in range(cfg.n):
            parts = [fastmav.pack(fix[i], self.codec) for fix in gps_msgs]
            if vision_due and cfg.sees_target[i] and (
                    cfg.vision_range_m is None or rng[i] <= cfg.vision_range_m):
                parts.append(fastmav.pack(hilmsgs.landing_target(
                    t_us, float(bearing[i]), float(depression[i]),
                    float(rng[i]) if cfg.vision_ranging else 0.0), self.codec))
            parts.append(sensor_packets[i])
            frames.append(parts)
        return frames

    def _send_frame(self, frames: list[list[bytes]], t_us: int, log: bool = True) -> None:
        """Send each OBC its frame at sim time `t_us`, led in lockstep by the radio network's
        latest RADIO_RX count; with `log`, into the tlogs at once."""
        out = self._out
        for i, parts in enumerate(frames):
            rx = self.rx_bytes[i]
            if self.cfg.lockstep and rx is not None and rx != self.rx_sent[i]:
                parts.insert(0, fastmav.pack_named_int(self.codec, t_us // 1000,
                                                       hil.RADIO_RX_NAME, rx))
                self.rx_sent[i] = rx
            out.append((i, b"".join(parts)))
        if log:
            self._log_frame(frames, t_us)

    def _log_frame(self, frames: list[list[bytes]], t_us: int) -> None:
        if self.cfg.tlog:
            tlog = self.records.tlog
            for i, parts in enumerate(frames):
                tlog.append((i, t_us, parts))

    def _send_ahead(self) -> None:
        """Lockstep: send every OBC the next frame, once the radio network acknowledged this
        one (the next frame's RADIO_RX counts are in that ACK)."""
        ahead = self.ahead
        if ahead is not None and not ahead.sent and not self.ack_pending:
            ahead.sent = True
            self._send_frame(ahead.frames, ahead.t_us, log=False)

    def _status(self, **extra: Any) -> None:
        self.records.status.append({"t": self.time_us * 1e-6, "frame": self.frame,
                                    "absent": sorted(i + 1 for i in self.absent), **extra})

    # -- incoming ------------------------------------------------------------------------------
    def _on_datagram(self, data: bytes) -> None:
        if data[:4] == feed.MAGIC:
            self._on_link_ack(data)
        else:
            self._on_obc_datagram(data)

    def _on_link_ack(self, data: bytes) -> None:
        try:
            ack = feed.decode_ack(data)
        except feed.FeedError:
            self.counters["bad_datagrams"] += 1
            return
        if ack.seq != self.frame & 0xFFFFFFFF:
            return
        self.ack_pending = False
        if self.link_absent:
            self.link_absent = False
            ev = {"t": self.time_us * 1e-6, "process": "link", "event": "answering"}
            self.absent_events.append(ev)
            self._status(event=ev)
        for node, count in ack.rx_bytes:
            if 1 <= node <= self.cfg.n:
                self.rx_bytes[node - 1] = count
        self._send_ahead()

    def _on_obc_datagram(self, data: bytes) -> None:
        pkts = fastmav.packets(data)
        sysid = 0
        act = None
        radio_tx = None
        for pkt in pkts:
            if not 1 <= pkt[5] <= self.cfg.n:
                continue
            mid = fastmav.message_id(pkt)
            if mid == fastmav.HIL_ACTUATOR_CONTROLS.msgid:
                act = fastmav.unpack_actuators(pkt)
                if act is not None:
                    sysid = pkt[5]
            elif mid == hil.MSG_ID_NAMED_VALUE_INT:
                named = fastmav.unpack_named_int(pkt)
                if named is not None and named[0] == hil.RADIO_TX_NAME:
                    sysid = pkt[5]
                    radio_tx = named[1] & 0xFFFFFFFF
        if not sysid:
            self.counters["bad_datagrams"] += 1
            return
        i = sysid - 1
        ahead = self.ahead
        if act is not None and ahead is not None and act[0] == ahead.t_us:
            # An answer to the frame sent ahead: it acts (and its RADIO_TX count goes to the
            # radio network) only once this frame is done, as if it had come after it.
            self.held.append(data)
            return
        if self.cfg.tlog:
            self.records.tlog.append((i, self.time_us, pkts))
        if radio_tx is not None:
            self.tx_bytes[i] = radio_tx
        if act is None:
            return
        time_usec, _, controls = act
        if i in self.absent:
            self.absent.discard(i)
            self.absent_events.append({"t": self.time_us * 1e-6, "uav": sysid,
                                       "event": "answering"})
            self._status(event={"uav": sysid, "event": "answering"})
        if time_usec < self.answered_us[i]:
            # overtaken by the answer to a later frame: the newer command stays
            self.counters["late_answers"] += 1
            return
        self.answered_us[i] = min(time_usec, self.time_us)  # no frame after ours: a bad stamp
        if not self.fleet.apply_controls(i, controls):
            self.counters["bad_controls"] += 1  # an answer all the same: its last command holds
        if self.cfg.lockstep:
            on_time = time_usec == self.time_us
        else:  # the answer to frame k acts from t_k+1: late once the sim integrated past that
            on_time = time_usec >= self.time_us - self.cfg.frame_period_us
        if not on_time:
            self.counters["late_answers"] += 1
            return
        self.pending.discard(i)
