"""The flight-dynamics process: the real-time target PC of the paper's HILS, in software.

It holds every airframe of the run, owns the sim clock, and exchanges MAVLink with each OBC
over UDP (one socket for all: OBCs answer to it, the sender's system id says who answered).
Per IMU frame it sends every OBC its sensor datagram (:mod:`link.hil`), collects the actuator
answers and integrates the airframes over the frame with those commands held.

``lockstep``: a frame advances only once every OBC has answered the previous one, or after
``lockstep_timeout_s`` of wall time; an OBC that misses the deadline is marked *absent* and
not waited for again until it answers, so one dead OBC slows the run for one timeout, not for
every frame. The answers to frame k act from frame k+1 on (one frame of actuator delay, as in
``realtime`` and on a real rig), so the sim integrates frame k while the OBCs compute, and the
OBCs get frame k+1 as soon as it is ready, before frame k's answers are in. With a radio network
the sim sends it each frame's FEED and waits for its ACK, and passes each OBC the byte counts
that make radio delivery reproducible.

``realtime``: frame k is sent at wall time k * period / speed_factor; answers that arrive
before the next frame are applied, late ones on the frame after (as on a real rig).

Status goes to stdout as JSON lines (the launcher reads them); truth.csv (and with ``tlog``
one live .tlog per UAV of the sim <-> OBC traffic) goes to the run directory.
"""

from __future__ import annotations

import contextlib
import gc
import json
import select
import signal
import socket
import struct
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from link import fastmav, feed, geo, hil
from sim import atmosphere, hilmsgs
from sim.config import SimConfig
from sim.kinematic_fleet import KinematicFleet
from sim.sensors import SensorSuite
from sim.tlog import TlogWriter
from sim.truth import Truth

TRUTH_HEADER = "time_s,uav,east_m,north_m,alt_m,course_deg,speed_mps"
RECV_SLICE_US = 20_000  # lockstep: the kernel returns from a receive at least this often


@dataclass
class Ahead:
    """Lockstep: frame k+1, ready while frame k's answers are collected."""

    t_us: int
    frames: list[list[bytes]]  # each OBC's packets
    sent: bool = False


class Stop(Exception):
    """SIGTERM/SIGINT: finish the current frame, close the logs, exit."""


def build_fleet(cfg: SimConfig, rng: np.random.Generator) -> Any:
    init = np.asarray(cfg.initial, dtype=float)
    rho = atmosphere.isa_density(cfg.home_alt_m + cfg.altitude_m)
    if cfg.model == "sixdof":
        from sim.airframe import load_airframe
        from sim.sixdof_fleet import SixdofFleet

        return SixdofFleet(load_airframe(cfg.airframe or "zagi"), init[:, 0], init[:, 1],
                           init[:, 2], cfg.speed_mps, cfg.altitude_m, rho, rng,
                           cfg.wind.steady_ned_mps, cfg.wind.turbulence)
    return KinematicFleet(init[:, 0], init[:, 1], init[:, 2], np.full(cfg.n, cfg.speed_mps),
                          cfg.altitude_m, rho)


class SimProcess:
    def __init__(self, cfg: SimConfig) -> None:
        self.cfg = cfg
        # One generator per source of randomness, all from the scenario's seed, so a change in
        # one model (say, turbulence on) does not change another's draws.
        seeds = np.random.SeedSequence(cfg.seed).spawn(2)
        self.fleet = build_fleet(cfg, np.random.default_rng(seeds[0]))
        self.fleet.warm_up()
        self.origin = geo.GeoOrigin(cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m)
        self.sensors = SensorSuite(cfg.sensors, cfg.n, self.origin,
                                   np.random.default_rng(seeds[1]))
        self.codec = hil.new_mavlink(hil.SIM_SYSID, hil.SIM_COMPID)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind((cfg.host, cfg.sim_port))
        # One socket for everything: OBC answers, and the radio network's ACKs (it answers
        # the FEED's sender). In lockstep it blocks in the kernel with a short timeout, so a
        # datagram costs one system call; in realtime it is polled against frame deadlines.
        if cfg.lockstep:
            self.sock.setblocking(True)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                                 struct.pack("ll", 0, RECV_SLICE_US))
        else:
            self.sock.setblocking(False)
        self.obc_addr = [(cfg.obc_host, cfg.obc_hil_base + i + 1) for i in range(cfg.n)]
        self.link_addr = cfg.link_feed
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
        run_dir = Path(cfg.run_dir) if cfg.run_dir else None
        self.tlogs: list[TlogWriter] = []
        self.truth_file = None
        self.epoch_us = int(time.time() * 1e6)
        if run_dir is not None and cfg.tlog:
            (run_dir / "tlog").mkdir(parents=True, exist_ok=True)
            self.tlogs = [TlogWriter(run_dir / "tlog" / f"uav-{i + 1}.tlog") for i in
                          range(cfg.n)]
        if run_dir is not None:
            run_dir.mkdir(parents=True, exist_ok=True)
            self.truth_file = open(run_dir / "truth.csv", "w", encoding="ascii")  # noqa: SIM115
            self.truth_file.write(TRUTH_HEADER + "\n")
        self._last_truth_flush = time.monotonic()
        self._wall0 = self._last_status = time.monotonic()
        self._end_us = int(round(cfg.duration_s * 1e6))
        self._truth_every = cfg.frames_per(cfg.truth_rate_hz)
        self._stop = False
        self.write_failed: str | None = None  # the first log that could not be written

    # -- outgoing ----------------------------------------------------------------------------
    def _feed_link(self, truth: Truth) -> None:
        """Send the frame's FEED (positions, time, the OBCs' RADIO_TX counts)."""
        assert self.link_addr is not None
        # A radio network that stopped answering is not waited for until it answers again.
        self.ack_pending = self.cfg.lockstep and not self.link_absent
        self.sock.sendto(feed.encode_feed_arrays(
            self.time_us, self.frame, self.node_ids, truth.east_m, truth.north_m,
            -truth.down_m, self.tx_bytes, self.cfg.lockstep), self.link_addr)

    def _frame_parts(self, t_us: int, frame: int, truth: Truth,
                     obs: np.ndarray) -> list[list[bytes]]:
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
        for i, parts in enumerate(frames):
            if self.cfg.lockstep and self.rx_bytes[i] is not None and self.rx_bytes[i] != \
                    self.rx_sent[i]:
                parts.insert(0, fastmav.pack_named_int(self.codec, t_us // 1000,
                                                       hil.RADIO_RX_NAME, self.rx_bytes[i]))
                self.rx_sent[i] = self.rx_bytes[i]
            # An OBC whose port is gone (crashed) is simply not answering.
            with contextlib.suppress(OSError):
                self.sock.sendto(b"".join(parts), self.obc_addr[i])
        if log:
            self._log_frame(frames, t_us)

    def _log_frame(self, frames: list[list[bytes]], t_us: int) -> None:
        if self.tlogs:
            stamp = self.epoch_us + t_us
            for i, parts in enumerate(frames):
                self.tlogs[i].add_packets(stamp, parts)

    def _send_ahead(self) -> None:
        """Lockstep: send every OBC the next frame, once the radio network acknowledged this
        one (the next frame's RADIO_RX counts are in that ACK)."""
        ahead = self.ahead
        if ahead is not None and not ahead.sent and not self.ack_pending:
            ahead.sent = True
            # into the tlogs after this frame's answers, so that each stays in sim-time order
            self._send_frame(ahead.frames, ahead.t_us, log=False)

    # -- incoming ----------------------------------------------------------------------------
    def _pump(self, timeout_s: float) -> None:
        """Realtime: handle what arrives within `timeout_s`."""
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        while ready:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return
            self._on_datagram(data)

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
        if self.tlogs:
            self.tlogs[i].add_packets(self.epoch_us + self.time_us, pkts)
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

    def _wait_answers(self) -> None:
        """Until every present OBC answered this frame and the radio network acknowledged it."""
        cfg = self.cfg
        held, self.held = self.held, []  # the answers to this frame that came during the last
        for data in held:
            self._on_obc_datagram(data)
        timeout = cfg.first_frame_timeout_s if self.frame == 0 else cfg.lockstep_timeout_s
        now = time.monotonic()
        deadline = now + timeout
        ack_deadline = now + max(1.0, 2 * cfg.lockstep_timeout_s)
        pending = self.pending
        while True:
            if not pending and not self.ack_pending:
                return
            now = time.monotonic()
            if self.ack_pending and now >= ack_deadline:
                self.ack_pending = False
                self.link_absent = True
                self.counters["link_ack_timeouts"] += 1
                ev = {"t": self.time_us * 1e-6, "process": "link", "event": "timeout"}
                self.absent_events.append(ev)
                self._status(event=ev)
                self._send_ahead()  # with the RADIO_RX counts it has
                continue
            if pending and now >= deadline:
                for i in sorted(pending):
                    self.absent.add(i)
                    self.counters["timeouts"] += 1
                    ev = {"t": self.time_us * 1e-6, "uav": i + 1, "event": "timeout"}
                    self.absent_events.append(ev)
                    self._status(event=ev)
                pending.clear()
                continue
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, TimeoutError):
                continue  # a receive slice passed: look at the deadlines again
            self._on_datagram(data)

    # -- logs and status -----------------------------------------------------------------------
    def _record_truth(self, truth: Truth) -> None:
        if self.truth_file is None:
            return
        t = self.time_us * 1e-6
        course = np.degrees(truth.course_rad)
        speed = truth.ground_speed_mps
        alt = -truth.down_m
        try:
            self.truth_file.write("".join(
                f"{t:.3f},{i + 1},{truth.east_m[i]:.4f},{truth.north_m[i]:.4f},{alt[i]:.3f},"
                f"{course[i]:.4f},{speed[i]:.4f}\n" for i in range(self.cfg.n)))
        except OSError as exc:
            self._write_failed(self.truth_file.name, exc)

    def _flush_logs(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last_truth_flush >= 0.2:
            self._last_truth_flush = now
            if self.truth_file is not None:
                try:
                    self.truth_file.flush()
                except OSError as exc:
                    self._write_failed(self.truth_file.name, exc)
            for t in self.tlogs:
                try:
                    t.flush()
                except OSError as exc:
                    self._write_failed(str(t.path), exc)

    def _write_failed(self, path: str, exc: OSError) -> None:
        """A log that cannot be written (a full disk) stops the run: what was written stays
        readable (whole lines and packets up to the last flush), nothing is written after."""
        if self.write_failed is None:
            self.write_failed = f"cannot write {path}: {exc.strerror or exc}"
        self._stop = True
        if self.truth_file is not None:
            with contextlib.suppress(OSError):
                self.truth_file.close()  # its buffer goes: the next flush would fail too
            self.truth_file = None
        for t in self.tlogs:
            t.close_quietly()
        self.tlogs = []

    def _status(self, **extra: Any) -> None:
        line = {"t": self.time_us * 1e-6, "frame": self.frame,
                "absent": sorted(i + 1 for i in self.absent), **extra}
        sys.stdout.write(json.dumps(line) + "\n")
        sys.stdout.flush()

    # -- the loop ----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        self._wall0 = time.monotonic()
        self._last_status = self._wall0
        self._status(event="start")
        if cfg.lockstep:
            self._run_lockstep()
        else:
            self._run_realtime()
        wall = time.monotonic() - self._wall0
        result = {"done": not self._stop, "t": self.time_us * 1e-6, "wall_s": wall,
                  "rtf": (self.time_us * 1e-6) / wall if wall > 0 else 0.0,
                  "counters": self.counters, "absent_events": self.absent_events}
        if self.write_failed is not None:
            result["write_failed"] = self.write_failed
        if self.lateness_ms:
            arr = np.asarray(self.lateness_ms)
            result["lateness_ms"] = {"p50": float(np.percentile(arr, 50)),
                                     "p99": float(np.percentile(arr, 99)),
                                     "max": float(arr.max())}
        self.close()
        return result

    def _run_lockstep(self) -> None:
        """Frame k: integrate [t_k, t_k+1] with the commands answered to frame k-1 while the
        OBCs compute frame k, prepare frame k+1 and send it as soon as the radio network has
        acknowledged frame k, then collect frame k's answers, which act from t_k+1 on.

        The answers act one frame after the sensors they answer, as in --realtime and on a
        real rig (where the OBC's computation and the serial link take time), and the sim's
        own work overlaps the OBCs' instead of waiting for it. Frame k+1 holds nothing that
        depends on frame k's answers (its state was integrated with frame k-1's, its RADIO_RX
        counts come from frame k's ACK), so sending it before they are in changes no OBC's
        inputs; it keeps an OBC that has answered frame k from waiting for the slowest one.
        An answer to frame k+1 that comes before frame k is done is held until then.
        """
        cfg = self.cfg
        obs, truth = self._first_frame()
        self._send_frame(self._frame_parts(self.time_us, self.frame, truth, obs), self.time_us)
        while not self._stop and self.time_us < self._end_us:
            if self.link_addr is not None:
                self._feed_link(truth)
            self.pending = self.uavs - self.absent
            obs, truth = self._integrate_frame()
            t_next = self.time_us + cfg.frame_period_us
            if t_next < self._end_us:
                self.ahead = Ahead(t_next, self._frame_parts(t_next, self.frame + 1, truth, obs))
                self._send_ahead()
            self._wait_answers()
            if self.ahead is not None:
                self._log_frame(self.ahead.frames, self.ahead.t_us)
                self.ahead = None
            self._end_frame(truth)

    def _run_realtime(self) -> None:
        """Frame k is sent at wall time t_k / speed; answers that arrived by then act from t_k."""
        cfg = self.cfg
        frame_ms = cfg.frame_period_us * 1e-3 / cfg.speed_factor
        obs, truth = self._first_frame()
        while not self._stop and self.time_us < self._end_us:
            deadline = self._wall0 + self.time_us * 1e-6 / cfg.speed_factor
            while (remaining := deadline - time.monotonic()) > 0:
                self._pump(remaining)
            late_ms = (time.monotonic() - deadline) * 1e3
            self.lateness_ms.append(late_ms)
            if late_ms > frame_ms:
                self.counters["missed_frames"] += 1
            if self.link_addr is not None:
                self._feed_link(truth)
            self._send_frame(self._frame_parts(self.time_us, self.frame, truth, obs),
                             self.time_us)
            self._pump(0.0)
            obs, truth = self._integrate_frame()
            self._end_frame(truth)

    def _first_frame(self) -> tuple[np.ndarray, Truth]:
        obs = self.fleet.observe()
        truth = Truth.from_state(self.fleet.state, obs)
        self._record_truth(truth)
        return obs, truth

    def _integrate_frame(self) -> tuple[np.ndarray, Truth]:
        """Advance the airframes over the frame; what they look like at its end."""
        self.fleet.advance(self.cfg.step_s, self.cfg.steps_per_frame)
        obs = self.fleet.observe()
        return obs, Truth.from_state(self.fleet.state, obs)

    def _end_frame(self, truth: Truth) -> None:
        """The clock moves to the frame just integrated: truth, logs, status."""
        self.time_us += self.cfg.frame_period_us
        self.frame += 1
        self.counters["frames"] = self.frame
        if self.frame % self._truth_every == 0 or self.time_us >= self._end_us:
            self._record_truth(truth)
        self._flush_logs()
        now = time.monotonic()
        if now - self._last_status >= 1.0 / self.cfg.status_rate_hz:
            self._last_status = now
            wall = now - self._wall0
            extra = {} if self.cfg.lockstep else {"missed": self.counters["missed_frames"]}
            self._status(rtf=(self.time_us * 1e-6) / wall if wall > 0 else 0.0, **extra,
                         pos=[[round(float(e), 2), round(float(n), 2)] for e, n in
                              zip(truth.east_m, truth.north_m, strict=True)])

    def stop(self, *_: Any) -> None:
        self._stop = True

    def close(self) -> None:
        self._flush_logs(force=True)
        if self.truth_file is not None:
            try:
                self.truth_file.close()
            except OSError as exc:
                self._write_failed(self.truth_file.name, exc)
            self.truth_file = None
        for t in self.tlogs:
            t.close()
        self.sock.close()


def main(cfg: SimConfig) -> int:
    proc = SimProcess(cfg)
    signal.signal(signal.SIGTERM, proc.stop)
    signal.signal(signal.SIGINT, proc.stop)
    # The start-up objects (numpy, pymavlink, the fleet) never die: out of the collector's
    # view, a full collection no longer walks them (a pause of tens of ms otherwise, which in
    # realtime makes frames late).
    gc.collect()
    gc.freeze()
    result = proc.run()
    sys.stdout.write(json.dumps({"result": result}) + "\n")
    sys.stdout.flush()
    return 0 if result["done"] else 1

