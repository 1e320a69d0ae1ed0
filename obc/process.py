"""The OBC process: a thin I/O wrapper around :class:`obc.core.ObcCore`.

It owns the sockets and the radio port, journals every input before the core sees it and every
output the core produced, persists tuned parameters, and keeps lockstep radio traffic in step
with the sim (the RADIO_RX / RADIO_TX byte counts of :mod:`wire.hil`). Nothing here decides
anything the core could decide: replaying the journal into a fresh core reproduces the outputs.

Ports: the HIL port (sim traffic), the GCS port (any ground station that sends to it becomes a
peer and receives the telemetry; peers silent for 60 s are forgotten), optional static GCS
outputs (e.g. 127.0.0.1:14550 for QGroundControl), and the radio (a pty path such as
``DIR/radio-3``, a real ``/dev/ttyUSB0`` or ``socket://host:port``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import signal
import socket
import time
from pathlib import Path

import serial

from obc import provenance
from obc.answercost import AnswerCost
from obc.config import ObcConfig, ObcEndpoints
from obc.core import ObcCore
from obc.frameorder import FrameOrder
from obc.journal import HEADER_FORMAT, Channel, JournalWriter, Kind
from obc.paramdefs import accepted_values
from obc.params import read_values, write_values
from wire import bytecount, fastmav, hil

log = logging.getLogger("obc")

GCS_PEER_TTL_S = 60.0
RADIO_SYNC_TIMEOUT_S = 0.5
RADIO_RETRY_S = 0.5  # wall time between attempts to reopen a radio that went away
JOURNAL_FLUSH_S = 0.05  # wall time between journal writes: at most this much is lost to SIGKILL
IDLE_WAIT_S = 0.5  # the loop's longest sleep, so a lost radio is retried on time
WRITE_FAILED_EXIT = 74  # sysexits' EX_IOERR: the journal or the parameters could not be written
WRITE_FAILED = "WRITE-FAILED"  # the line on stdout that tells the launcher which file and why


class ObcProcess:
    def __init__(self, config: ObcConfig, ends: ObcEndpoints, journal_path: Path | None,
                 params_path: Path | None, signing_key: bytes | None = None,
                 frame_order: FrameOrder | None = None) -> None:
        self.config = config
        self.frame_order = frame_order  # lockstep across hosts: frames back in the sim's order
        self.ends = ends
        self.params_path = params_path
        persisted: dict[str, float] = {}
        if params_path is not None:
            raw, problems = read_values(params_path)
            # Only what the table accepts is restored (and journaled as the starting point).
            persisted, refused = accepted_values(config.model, config.param_defaults, raw,
                                                config.law)
            for problem in problems + refused:
                log.warning("%s", problem)
        self.core = ObcCore(config, persisted, signing_key)
        if persisted:
            log.info("restored %d persisted parameters from %s", len(persisted), params_path)
        self.journal = None
        if journal_path is not None:
            header = {"config": config.to_dict(), "params": persisted,
                      "format": HEADER_FORMAT}
            self.journal = JournalWriter(journal_path, header, provenance.current().to_dict())
        self.hil = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.hil.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.hil.bind(ends.hil_bind)
        self.hil.setblocking(False)
        self.gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs.bind(ends.gcs_bind)
        self.gcs.setblocking(False)
        self.gcs_peers: dict[tuple[str, int], float] = {}
        self.radio: serial.SerialBase | None = None
        self.radio_fd = -1
        self.radio_read = 0
        self.radio_written = 0
        self._radio_tx_told = 0
        self._radio_rx_base: int | None = None  # set by the first RADIO_RX (see _sync_radio)
        # The sync counts are the wrapper's, not the core's: its own codec (own sequence).
        self._sync_codec = hil.new_mavlink(config.sysid, hil.OBC_COMPID)
        self._poller: select.epoll | None = None
        self._radio_retry_at = 0.0
        if ends.radio:
            self._open_radio(ends.radio)
        self._stop = False
        # stop() writes here: a signal handler runs between poll's retries (PEP 475), so
        # without a descriptor to wake it the loop would sleep out its timeout first
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        self.write_failed: str | None = None  # the first file that could not be written
        self.stats = {"sim_datagrams": 0, "gcs_datagrams": 0, "radio_bytes_in": 0,
                      "radio_sync_timeouts": 0, "radio_write_errors": 0, "radio_sync_bad": 0,
                      "radio_reopens": 0, "gcs_send_errors": 0}
        self.answer_cost = AnswerCost.empty()  # reported in the exit event (swarm bench)

    # -- journaling wrappers ---------------------------------------------------------------------
    def _feed(self, channel: Channel, data: bytes) -> None:
        if self.journal is not None:
            self.journal.add(Kind.INPUT, channel, self.core.time_us, data)
        cpu_ns = time.thread_time_ns()
        outputs = self.core.on_input(channel, data)
        self.answer_cost.core_ran(time.thread_time_ns() - cpu_ns)
        sim_out = []
        for out_channel, payload in outputs:
            if self.journal is not None:
                self.journal.add(Kind.OUTPUT, out_channel, self.core.time_us, payload)
            if out_channel == Channel.SIM:
                sim_out.append(payload)
            elif out_channel == Channel.RADIO:
                self._radio_write(payload)
            else:
                self._gcs_send(payload)
        for ev in self.core.take_events():
            if self.journal is not None:
                self.journal.event(self.core.time_us, ev)
            if ev["event"] == "param" and self.params_path is not None:
                try:
                    write_values(self.params_path, self.core.params.values())
                except OSError as exc:
                    self._write_failed(self.params_path, exc)
                self._flush_journal()  # a tuned gain is journaled before it is confirmed
            log.info("event %s", ev)
        for payload in sim_out:  # after the radio writes, so RADIO_TX counts them
            self._sim_send(payload)

    def _flush_journal(self) -> None:
        if self.journal is not None:
            try:
                self.journal.flush()
            except OSError as exc:
                self._write_failed(self.journal.path, exc)

    def _write_failed(self, path: Path, exc: OSError) -> None:
        """A file that cannot be written (a full disk) stops this OBC: a journal that misses
        records cannot be replayed. What was written before stays readable (whole blocks; a
        block cut short by the failure is a torn tail)."""
        if self.write_failed is None:
            self.write_failed = f"cannot write {path}: {exc.strerror or exc}"
            log.error("%s; stopping", self.write_failed)
        self._stop = True
        if self.journal is not None:
            self.journal.close_quietly()
            self.journal = None

    def _sim_send(self, payload: bytes) -> None:
        if self.config.lockstep and self.radio is not None \
                and self.radio_written != self._radio_tx_told:
            payload = fastmav.pack_named_int(self._sync_codec, self.core.time_us // 1000,
                                             hil.RADIO_TX_NAME,
                                             self.radio_written) + payload
            self._radio_tx_told = self.radio_written
        try:
            self.hil.sendto(payload, self.ends.sim)
        except OSError as exc:
            log.warning("sim unreachable: %s", exc)
        self.answer_cost.answered(time.thread_time_ns())

    def _radio_write(self, payload: bytes) -> None:
        if self.radio is None:
            self.stats["radio_write_errors"] += 1  # no radio now: what it would send is lost
            return
        try:
            done = os.write(self.radio_fd, payload)
        except BlockingIOError:
            done = 0
        except OSError as exc:
            self.stats["radio_write_errors"] += 1
            self._radio_lost(str(exc))
            return
        self.radio_written += done
        if done < len(payload):  # the port's buffer is full: like a UART overrun, it is lost
            self.stats["radio_write_errors"] += 1

    def _gcs_send(self, payload: bytes) -> None:
        now = time.monotonic()
        for peer, seen in list(self.gcs_peers.items()):
            if now - seen > GCS_PEER_TTL_S:
                del self.gcs_peers[peer]
                continue
            self._gcs_send_to(payload, peer)
        for peer in self.ends.gcs_out:
            if peer not in self.gcs_peers:
                self._gcs_send_to(payload, peer)

    def _gcs_send_to(self, payload: bytes, peer: tuple[str, int]) -> None:
        try:
            self.gcs.sendto(payload, peer)
        except OSError as exc:
            # A ground station that went away (or is not up yet) refuses: the next period
            # sends again; the first refusal is logged, the exit event's stats count them all.
            self.stats["gcs_send_errors"] += 1
            if self.stats["gcs_send_errors"] == 1:
                log.warning("ground station %s:%d refused telemetry (%s); counting "
                            "gcs_send_errors", peer[0], peer[1], exc)

    # -- the radio port ----------------------------------------------------------------------------
    def _open_radio(self, url: str) -> None:
        """Open (or reopen) the radio; counters restart, as the port they count is new.

        pyserial opens and configures the port (raw mode for a tty, a TCP connection for
        socket://); reads and writes then go straight to its descriptor without blocking: one
        system call each, and a dead peer never stalls the control loop.
        """
        self.radio = serial.serial_for_url(url, baudrate=self.ends.radio_baud, timeout=0)
        self.radio_fd = self.radio.fileno()
        os.set_blocking(self.radio_fd, False)
        if url.startswith("socket://"):
            # A radio over TCP (the radio network on another host): each write goes out at
            # once, as the serial bytes would, instead of waiting for the previous one's ACK.
            with socket.socket(fileno=os.dup(self.radio_fd)) as sock:
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.radio_read = 0
        self.radio_written = 0
        self._radio_tx_told = -1  # report the new count at the next frame
        self._radio_rx_base = None
        self._radio_exact = True
        if self._poller is not None:
            self._watch_radio(self._poller)

    def _watch_radio(self, poller: select.epoll) -> None:
        # Lockstep reads the radio in _sync_radio; the poll then only watches for a hang-up
        # (epoll always reports EPOLLHUP / EPOLLERR, even with no events asked for).
        poller.register(self.radio_fd, 0 if self.config.lockstep else select.EPOLLIN)

    def _radio_lost(self, why: str) -> None:
        """The radio went away (the radio network stopped): close it, retry the path later."""
        log.warning("radio lost (%s); retrying %s", why, self.ends.radio)
        self.stats["radio_reopens"] += 1
        # The port is already broken (logged and counted above): closing it may fail too, and
        # there is nothing more to tell.
        if self._poller is not None:
            with contextlib.suppress(OSError, ValueError):
                self._poller.unregister(self.radio_fd)
        assert self.radio is not None  # called only while the radio is open
        with contextlib.suppress(OSError, serial.SerialException):
            self.radio.close()
        self.radio = None
        self.radio_fd = -1
        self._radio_retry_at = time.monotonic() + RADIO_RETRY_S

    def _retry_radio(self) -> None:
        if self.radio is not None or not self.ends.radio or \
                time.monotonic() < self._radio_retry_at:
            return
        try:
            self._open_radio(self.ends.radio)
            log.info("radio reopened: %s", self.ends.radio)
        except (OSError, serial.SerialException):
            self._radio_retry_at = time.monotonic() + RADIO_RETRY_S

    # -- readers ---------------------------------------------------------------------------------
    def _read_radio(self, limit: int = 65536) -> int | None:
        """Bytes read (0 at end of file or on error), None when nothing was there."""
        try:
            data = os.read(self.radio_fd, limit)
        except BlockingIOError:
            return None
        except OSError as exc:
            self._radio_lost(str(exc))
            return 0
        if not data:
            self._radio_lost("end of file")
            return 0
        if data:
            self.radio_read += len(data)
            self.stats["radio_bytes_in"] += len(data)
            self._feed(Channel.RADIO, data)
        return len(data)

    def _sync_radio(self, expected: int) -> None:
        """Read the radio until it has given `expected` cumulative bytes (lockstep).

        The radio network counts the bytes it wrote to this port since it started; an OBC
        counts what it read since it opened the port. Opened at the start of a run (the first
        count is 0) the two agree, and the OBC reads exactly up to each count: every radio byte
        lands on the same frame in every run. Opened late (a restarted OBC, a restarted radio
        network), the port may hold bytes the count cannot place: then the first count is taken
        as the starting point and each sync also drains what is there, so nothing is left
        behind (exactness is lost after such a fault, and only then).
        """
        if self._radio_rx_base is None:
            self._radio_rx_base = bytecount.remaining(self.radio_read, expected)
            self._radio_exact = expected == 0 and self.stats["radio_reopens"] == 0
        target = bytecount.remaining(self._radio_rx_base, expected)
        deadline = time.monotonic() + RADIO_SYNC_TIMEOUT_S
        while not bytecount.reached(self.radio_read, target):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.stats["radio_sync_timeouts"] += 1
                log.warning("radio sync: %d of %d bytes after %.1f s", self.radio_read,
                            target, RADIO_SYNC_TIMEOUT_S)
                return
            if self.radio is None:
                return
            readable, _, _ = select.select([self.radio_fd], [], [], remaining)
            # no more than the count: later bytes belong to a later frame (determinism)
            if readable and self._read_radio(bytecount.remaining(self.radio_read, target)) == 0:
                return  # end of file: the radio network went away
        # A tty in raw mode (VMIN = VTIME = 0) reads 0 bytes when it is empty, like an end of
        # file: drain only what select calls readable (a hang-up is readable, then reads 0).
        while not self._radio_exact and self.radio is not None and \
                select.select([self.radio_fd], [], [], 0)[0]:
            if not self._read_radio():
                break

    def _read_sim(self) -> None:
        try:
            data = self.hil.recv(65536)
        except BlockingIOError:
            return
        self.stats["sim_datagrams"] += 1
        if self.frame_order is None:
            self._take_sim(data)
            return
        for datagram in self.frame_order.on_datagram(data, time.monotonic()):
            self._take_sim(datagram)

    def _take_sim(self, data: bytes) -> None:
        """A sim datagram in the sim's frame order: the radio synced to its count, then fed."""
        if self.radio is None:
            self._retry_radio()
        if self.radio is not None and hil.first_message_id(data) == hil.MSG_ID_NAMED_VALUE_INT:
            expected = self._radio_rx_count(data)
            if expected is None:
                self.stats["radio_sync_bad"] += 1
            else:
                self._sync_radio(expected)
        self._feed(Channel.SIM, data)

    def _radio_rx_count(self, datagram: bytes) -> int | None:
        """The RADIO_RX count at the head of a sim datagram (see :mod:`wire.hil`)."""
        named = fastmav.unpack_named_int(datagram[:hil.first_packet_length(datagram)])
        if named is not None and named[0] == hil.RADIO_RX_NAME:
            return bytecount.from_int32(named[1])
        return None

    def _read_gcs(self) -> None:
        try:
            data, peer = self.gcs.recvfrom(65536)
        except BlockingIOError:
            return
        self.stats["gcs_datagrams"] += 1
        self.gcs_peers[peer] = time.monotonic()
        self._feed(Channel.GCS, data)

    def run(self) -> None:
        # One datagram per readiness report: the poll (level-triggered) reports again at once
        # if more is queued, and we save the failing recv that would end a drain loop.
        poller = self._poller = select.epoll()
        hil_fd, gcs_fd = self.hil.fileno(), self.gcs.fileno()
        poller.register(hil_fd, select.EPOLLIN)
        poller.register(gcs_fd, select.EPOLLIN)
        poller.register(self._wake_r, select.EPOLLIN)
        if self.radio_fd >= 0:
            self._watch_radio(poller)
        next_flush = time.monotonic() + JOURNAL_FLUSH_S
        try:
            while not self._stop:
                # Wake for the journal's next flush too, so an idle OBC's last records land.
                wait = IDLE_WAIT_S
                if self.journal is not None and self.journal.pending:
                    wait = max(0.0, min(wait, next_flush - time.monotonic()))
                order = self.frame_order
                if order is not None and order.deadline_s is not None:
                    wait = max(0.0, min(wait, order.deadline_s - time.monotonic()))
                for fd, events in poller.poll(wait):
                    if fd == hil_fd:
                        self._read_sim()
                    elif fd == gcs_fd:
                        self._read_gcs()
                    elif fd == self.radio_fd:
                        if events & select.EPOLLIN:
                            self._read_radio()
                        elif events & (select.EPOLLHUP | select.EPOLLERR):
                            self._radio_lost("hung up")
                if order is not None:
                    for datagram in order.on_time(time.monotonic()):
                        self._take_sim(datagram)
                if self.radio is None:
                    self._retry_radio()
                if self.journal is not None and time.monotonic() >= next_flush:
                    self._flush_journal()
                    next_flush = time.monotonic() + JOURNAL_FLUSH_S
        finally:
            poller.close()
        self.close()

    def stop(self, *_: object) -> None:
        self._stop = True
        with contextlib.suppress(BlockingIOError):  # already woken
            os.write(self._wake_w, b"x")

    def close(self) -> None:
        if self.frame_order is not None:
            self.stats["frames_reordered"] = self.frame_order.reordered
            self.stats["frames_released_alone"] = self.frame_order.released_alone
        if self.journal is not None:
            self.journal.event(self.core.time_us, {"event": "exit", "stats": self.stats,
                                                   "dropped": self.core.dropped,
                                                   "answer_cpu": self.answer_cost.to_dict()})
            self._flush_journal()
            if self.journal is not None:
                self.journal.close()
                self.journal = None
        self.hil.close()
        self.gcs.close()
        os.close(self._wake_r)
        os.close(self._wake_w)
        if self.radio is not None:
            self.radio.close()


def main(config: ObcConfig, ends: ObcEndpoints, journal_path: Path | None,
         params_path: Path | None, signing_key: bytes | None = None,
         frame_order: FrameOrder | None = None) -> int:
    proc = ObcProcess(config, ends, journal_path, params_path, signing_key, frame_order)
    signal.signal(signal.SIGTERM, proc.stop)
    signal.signal(signal.SIGINT, proc.stop)
    print("READY", flush=True)
    proc.run()
    if proc.write_failed is not None:
        print(f"{WRITE_FAILED} {proc.write_failed}", flush=True)
        return WRITE_FAILED_EXIT
    return 0
