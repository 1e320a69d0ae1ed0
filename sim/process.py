"""The flight-dynamics process: the real-time target PC of the paper's HILS, in software.

A thin I/O wrapper around :class:`sim.core.SimCore`, which holds the airframes, owns the sim
clock and decides the whole frame protocol (lockstep and realtime, held, late and overtaken
answers, absent OBCs, bad datagrams and controls: see its module). This process binds one UDP
socket for everything (OBCs answer to it, the sender's system id says who answered; the radio
network's ACKs come back to it), sends what the core returns, hands it every datagram and the
clock, sleeps until the core's next deadline, and writes the logs and status lines the core
produces.

``lockstep``: the socket blocks in the kernel with a short timeout, so a datagram costs one
system call and the deadlines are looked at at least every RECV_SLICE_US. ``realtime``: it is
polled with select() against the frame deadlines.

Status goes to stdout as JSON lines (the launcher reads them); truth.csv (and with ``tlog``
one live .tlog per UAV of the sim <-> OBC traffic) goes to the run directory.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import select
import signal
import socket
import struct
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from sim.config import SimConfig
from sim.core import LINK, Datagram, SimCore
from sim.fleet import build_fleet
from sim.sensors import SensorSuite
from sim.tlog import TlogWriter
from sim.truth import Truth
from wire import geo

TRUTH_HEADER = "time_s,uav,east_m,north_m,alt_m,course_deg,speed_mps"
RECV_SLICE_US = 20_000  # lockstep: the kernel returns from a receive at least this often


class SimProcess:
    def __init__(self, cfg: SimConfig, control_fd: int | None = None) -> None:
        """`control_fd`: where the launcher writes ``obc UAV HOST PORT`` lines, to send UAV's
        frames to an OBC restarted on another host (None: the addresses stay)."""
        self.cfg = cfg
        self.control_fd = control_fd
        self._control_buf = b""
        # One generator per source of randomness, all from the scenario's seed, so a change in
        # one model (say, turbulence on) does not change another's draws.
        seeds = np.random.SeedSequence(cfg.seed).spawn(2)
        fleet = build_fleet(cfg, np.random.default_rng(seeds[0]))
        fleet.warm_up()
        origin = geo.GeoOrigin(cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m)
        sensors = SensorSuite(cfg.sensors, cfg.n, origin,
                              np.random.default_rng(seeds[1]))
        self.core = SimCore(cfg, fleet, sensors)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
        self.sock.bind((cfg.host, cfg.sim_port))
        if cfg.lockstep:
            self.sock.setblocking(True)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                                 struct.pack("ll", 0, RECV_SLICE_US))
        else:
            self.sock.setblocking(False)
        self.obc_addr = [cfg.obc_address(uav) for uav in range(1, cfg.n + 1)]
        self.link_addr = cfg.link_feed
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
        self._frame_logged = 0  # the core's frame counter when the logs were last looked at
        self.write_failed: str | None = None  # the first log that could not be written

    # -- the loop ------------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        core = self.core
        now = time.monotonic()
        sends = core.start(now)
        if self.cfg.lockstep:
            self._run_lockstep(sends, now)
        else:
            self._run_realtime(sends)
        result = core.result(time.monotonic(), self.write_failed)
        self.close()
        return result

    def _run_lockstep(self, sends: list[Datagram], now: float) -> None:
        """Block in the kernel for the next datagram (a slice at a time, to look at the
        deadline); between frames the core is due at once."""
        core = self.core
        sock = self.sock
        while True:
            if sends:
                self._send(sends)
            self._write_records()
            if core.done:
                return
            if core.deadline_s <= now:
                now = time.monotonic()
                sends = core.on_time(now)
                continue
            try:
                data = sock.recv(65536)
            except (BlockingIOError, TimeoutError):
                now = time.monotonic()
                sends = core.on_time(now)  # a receive slice passed: the deadlines
                continue
            now = time.monotonic()
            sends = core.on_datagram(data, now)

    def _run_realtime(self, sends: list[Datagram]) -> None:
        """Wait in select() until the core's deadline, handing over what arrives; at the
        deadline, what has arrived by then first."""
        core = self.core
        sock = self.sock
        while True:
            if sends:
                self._send(sends)
            self._write_records()
            if core.done:
                return
            remaining = core.deadline_s - time.monotonic()
            ready, _, _ = select.select([sock], [], [], max(0.0, remaining))
            while ready:
                try:
                    data = sock.recv(65536)
                except BlockingIOError:
                    break
                sends = core.on_datagram(data, time.monotonic())
                if sends:
                    self._send(sends)
            now = time.monotonic()
            sends = core.on_time(now) if now >= core.deadline_s else []

    def _send(self, sends: list[Datagram]) -> None:
        sock = self.sock
        obc_addr = self.obc_addr
        for dest, data in sends:
            if dest == LINK:
                assert self.link_addr is not None  # the core sends to LINK only with a link
                sock.sendto(data, self.link_addr)
            else:
                # An OBC whose port is gone (crashed) is simply not answering.
                with contextlib.suppress(OSError):
                    sock.sendto(data, obc_addr[dest])

    # -- logs and status -----------------------------------------------------------------------
    def _write_records(self) -> None:
        """Write what the core produced: tlog packets, ground truth, status lines."""
        rec = self.core.records
        if rec.tlog:
            if self.tlogs:
                epoch = self.epoch_us
                for i, t_us, packets in rec.tlog:
                    self.tlogs[i].add_packets(epoch + t_us, packets)
            rec.tlog.clear()
        if rec.truth:
            for t_s, truth in rec.truth:
                self._record_truth(t_s, truth)
            rec.truth.clear()
        if self.core.frame != self._frame_logged:
            self._frame_logged = self.core.frame
            self._flush_logs()
        if rec.status:
            for line in rec.status:
                sys.stdout.write(json.dumps(line) + "\n")
            sys.stdout.flush()
            rec.status.clear()

    def _record_truth(self, t: float, truth: Truth) -> None:
        if self.truth_file is None:
            return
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
            self._read_control()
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

    def _read_control(self) -> None:
        """Apply the launcher's ``obc UAV HOST PORT`` lines (an OBC moved to another host)."""
        fd = self.control_fd
        if fd is None or not select.select([fd], [], [], 0)[0]:
            return
        try:
            data = os.read(fd, 4096)
        except OSError:
            data = b""
        if not data:
            self.control_fd = None  # the launcher closed it: nothing more will come
            return
        *lines, self._control_buf = (self._control_buf + data).split(b"\n")
        for line in lines:
            moved = parse_move(line.decode(errors="replace"), self.cfg.n)
            if moved is None:
                print(f"swarm sim: ignored control line {line!r}", file=sys.stderr)
                continue
            uav, host, port = moved
            self.obc_addr[uav - 1] = (host, port)
            print(f"swarm sim: UAV {uav}'s OBC now at {host}:{port}", file=sys.stderr)

    def _write_failed(self, path: str, exc: OSError) -> None:
        """A log that cannot be written (a full disk) stops the run: what was written stays
        readable (whole lines and packets up to the last flush), nothing is written after."""
        if self.write_failed is None:
            self.write_failed = f"cannot write {path}: {exc.strerror or exc}"
        self.core.stop()
        if self.truth_file is not None:
            with contextlib.suppress(OSError):
                self.truth_file.close()  # its buffer goes: the next flush would fail too
            self.truth_file = None
        for t in self.tlogs:
            t.close_quietly()
        self.tlogs = []

    def stop(self, *_: Any) -> None:
        self.core.stop()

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


def parse_move(line: str, n: int) -> tuple[int, str, int] | None:
    """``obc UAV HOST PORT`` as (uav, host, port); None when it is not one."""
    parts = line.split()
    if len(parts) != 4 or parts[0] != "obc" or not parts[1].isdigit() or not parts[3].isdigit():
        return None
    uav, port = int(parts[1]), int(parts[3])
    if not 1 <= uav <= n or not 1 <= port <= 65535:
        return None
    return uav, parts[2], port


def main(cfg: SimConfig, control_fd: int | None = None) -> int:
    proc = SimProcess(cfg, control_fd)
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

