"""The link emulator process: one serial port per radio around a :class:`~link.network.Network`.

Each radio is a pseudo-terminal with a stable symlink ``DIR/radio-<n>``, which its host opens
exactly like a real XBee on ``/dev/ttyUSB0``; optionally also a TCP port (pyserial
``socket://host:port``) for a host elsewhere; while a TCP client is connected, the radio's output
goes to it instead of the pty. The emulator keeps each pty's slave side open itself, so a host
closing and reopening its port never makes the master fail (EIO).

One single-threaded selector loop; nothing blocks it: when a port's OS buffer is full, up to
``PORT_BUFFER_BYTES`` wait in the emulator and further frames are dropped and counted
(``serial_overflow``). A host more than ``HOST_BACKLOG_BYTES_MAX`` ahead of its radio (bytes
not yet through the modelled serial line or held back by CTS) is not read until the radio
has taken half of them, so its writes block as a real serial port's would (not in lockstep).
Link time is the wall clock until the sim feed (:mod:`wire.feed`) arrives, then the feed's sim
time, in lockstep or extrapolated in realtime (:mod:`link.feedclock`); in lockstep each FEED's
reads are those :mod:`link.lockstep` asks for. Statistics are written as JSON
on exit and on SIGUSR1 (or :meth:`Emulator.request_stats`).
"""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import resource
import select
import selectors
import signal
import socket
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from link.config import HOST_BACKLOG_BYTES_MAX, LinkConfig
from link.feedclock import FeedClock, FeedStep, Frame, Mode
from link.firmware import address64
from link.lockstep import LockstepCounts
from link.network import Network
from link.stats import write_json
from wire import feed as feedmod

log = logging.getLogger(__name__)

PORT_BUFFER_BYTES = 4096  # what the emulator holds for a port whose OS buffer is full
READ_CHUNK = 65536
LATE_S = 0.010  # realtime: an event run more than this after it was due counts as late
PTY, TCP = 0, 1  # endpoint kinds (also the parser stream index in the Network)


@dataclass(frozen=True)
class RadioInfo:
    node: int
    address64: int
    path: Path  # the stable symlink
    tty: str  # what it points to
    tcp_port: int | None

    def line(self) -> str:
        tcp = f" tcp:{self.tcp_port}" if self.tcp_port is not None else ""
        return f"radio {self.node} {self.address64:016X} {self.path}{tcp}"


class _Endpoint:
    __slots__ = ("kind", "node", "fd", "sock", "pending", "writing", "paused")

    def __init__(self, kind: int, node: int, fd: int, sock: socket.socket | None = None) -> None:
        self.kind = kind
        self.node = node  # radio index
        self.fd = fd
        self.sock = sock
        self.pending = bytearray()
        self.writing = False
        self.paused = False  # not read: its host is too far ahead of its radio

    def write(self, data: bytes | bytearray) -> int:
        """Write what the OS takes now; the count of bytes it took."""
        if self.sock is None:
            return os.write(self.fd, data)
        return self.sock.send(data)


class Emulator:
    """Create with the network's settings, :meth:`start`, then :meth:`run` until :meth:`stop`."""

    def __init__(self, config: LinkConfig, n: int, directory: str | Path, *,
                 stats_path: str | Path | None = None, tick_s: float = 0.001,
                 lockstep: bool = False) -> None:
        """`lockstep`: the sim's feed will be lockstep, so no port is read before the first
        FEED asks (an OBC that answered the sim's first frame before this process saw that
        FEED would otherwise have its bytes stamped with the wall clock)."""
        self.config = config
        self.n = n
        self.directory = Path(directory)
        self.stats_path = Path(stats_path) if stats_path else self.directory / "link-stats.json"
        self.tick_s = tick_s
        self._t0 = time.monotonic()
        self._clock = FeedClock(self._t0, expect_lockstep=lockstep)
        self._counts = LockstepCounts(n)
        self.network = Network(config, n, 0.0)
        self.radios: list[RadioInfo] = []
        self._sel = selectors.DefaultSelector()
        self._poller = select.poll()  # every port, for the lockstep reads
        self._by_fd: dict[int, _Endpoint] = {}
        self._ptys: list[_Endpoint] = []
        self._slaves: list[int] = []
        self._tcp: list[_Endpoint | None] = [None] * n
        self._paused: list[_Endpoint] = []
        self._listeners: list[socket.socket] = []
        self._feed_sock: socket.socket | None = None
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._stop = threading.Event()
        self._stats_requested = threading.Event()
        self._started = False
        self._closed = False

    # -- set-up ----------------------------------------------------------------------------------
    @property
    def feed_address(self) -> tuple[str, int] | None:
        if self._feed_sock is None:
            return None
        host, port = self._feed_sock.getsockname()[:2]
        return host, port

    def start(self) -> list[RadioInfo]:
        """Create the ports and sockets; refuse (OSError) if a path or port is taken."""
        if self._started:
            return self.radios
        self._started = True
        try:
            self._start()
        except BaseException:
            self.close(write_stats=False)
            raise
        return self.radios

    def _start(self) -> None:
        # two descriptors per radio (pty master and slave), plus TCP: raise the soft limit
        needed = 3 * self.n + 64
        soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        if soft != resource.RLIM_INFINITY and soft < needed:
            target = needed if hard == resource.RLIM_INFINITY else min(needed, hard)
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
        self.directory.mkdir(parents=True, exist_ok=True)
        self._sel.register(self._wake_r, selectors.EVENT_READ, None)
        c = self.config
        for i in range(self.n):
            node = i + 1
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            self._slaves.append(slave)
            ep = _Endpoint(PTY, i, master)
            self._ptys.append(ep)
            self._apply_interest(ep)
            self._poll_add(ep)
            path = self.directory / f"radio-{node}"
            if path.is_symlink():
                path.unlink()
            elif path.exists():
                raise FileExistsError(f"{path} exists and is not a symlink")
            name = os.ttyname(slave)
            path.symlink_to(name)
            port = None
            if c.tcp_base_port is not None:
                port = c.tcp_base_port + i
                lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    lsock.bind((c.tcp_host, port))
                except OSError:
                    lsock.close()
                    raise
                lsock.listen(1)
                lsock.setblocking(False)
                self._listeners.append(lsock)
                self._sel.register(lsock, selectors.EVENT_READ, ("listen", i))
            self.radios.append(RadioInfo(node, address64(node), path, name, port))
        if c.feed_port is not None:
            fsock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                fsock.bind((c.feed_host, c.feed_port))
            except OSError:
                fsock.close()
                raise
            fsock.setblocking(False)
            self._feed_sock = fsock
            self._sel.register(fsock, selectors.EVENT_READ, "feed")

    # -- control (thread-safe) ----------------------------------------------------------------
    def stop(self) -> None:
        self._stop.set()
        self._wake()

    def request_stats(self) -> None:
        self._stats_requested.set()
        self._wake()

    def _wake(self) -> None:
        with contextlib.suppress(OSError):  # the pair is full: a wake-up is already pending
            self._wake_w.send(b"\0")

    # -- clock -----------------------------------------------------------------------------------
    def link_now(self) -> float:
        return self._clock.now_s(time.monotonic())

    # -- loop ------------------------------------------------------------------------------------
    def run(self) -> None:
        """Serve until :meth:`stop` (or SIGINT/SIGTERM when run in the main thread)."""
        self.start()
        restore = self._install_signals()
        try:
            while not self._stop.is_set():
                self._iterate()
        finally:
            restore()

    def _install_signals(self) -> Callable[[], None]:
        if threading.current_thread() is not threading.main_thread():
            return lambda: None
        old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1)}
        old_fd = signal.set_wakeup_fd(self._wake_w.fileno(), warn_on_full_buffer=False)

        def on_stop(signum: int, frame: object) -> None:
            self._stop.set()

        def on_stats(signum: int, frame: object) -> None:
            self._stats_requested.set()

        signal.signal(signal.SIGINT, on_stop)
        signal.signal(signal.SIGTERM, on_stop)
        signal.signal(signal.SIGUSR1, on_stats)

        def restore() -> None:
            for s, h in old.items():
                signal.signal(s, h)
            signal.set_wakeup_fd(old_fd)

        return restore

    def _iterate(self) -> None:
        events = self._sel.select(self._clock.timeout_s(self.network.next_time(),
                                                        time.monotonic(), self.tick_s))
        for key, mask in events:
            data = key.data
            if data is None:
                with contextlib.suppress(OSError):  # drained already: awake is all it meant
                    self._wake_r.recv(4096)
            elif data == "feed":
                self._on_feed_readable()
            elif isinstance(data, tuple):
                self._accept(data[1])
            else:
                ep: _Endpoint = data
                if mask & selectors.EVENT_WRITE:
                    self._flush(ep)
                if mask & selectors.EVENT_READ and ep.fd >= 0:
                    self._read_endpoint(ep, *self._clock.read_stamp(time.monotonic()))
        if self._stats_requested.is_set():
            self._stats_requested.clear()
            self.write_stats()
        if self._clock.mode != Mode.LOCKSTEP:
            now = self.link_now()
            nt = self.network.next_time()
            if nt is not None and nt <= now:
                lag = now - nt
                ns = self.network.netstats
                ns.steps += 1
                if lag > LATE_S:
                    ns.late_steps += 1
                if lag > ns.max_lag_s:
                    ns.max_lag_s = lag
                self._write_outputs(self.network.advance(now))
        if self._paused:
            self._resume_reading()

    # -- ports -----------------------------------------------------------------------------------
    def _read_endpoint(self, ep: _Endpoint, t_link: float, frame: Frame | None = None,
                       limit: int | None = None) -> int:
        """Read what the port has, up to `limit` bytes (None: no limit but the chunk's)."""
        size = READ_CHUNK if limit is None else min(limit, READ_CHUNK)
        try:
            if ep.kind == PTY:
                data = os.read(ep.fd, size)
            else:
                assert ep.sock is not None
                data = ep.sock.recv(size)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError as exc:
            if ep.kind == TCP:
                self._drop_tcp(ep)
                return 0
            if exc.errno == errno.EIO:  # cannot happen while we hold the slave open
                return 0
            raise
        if not data:
            if ep.kind == TCP:
                self._drop_tcp(ep)
            return 0
        i = ep.node
        self._counts.on_read(i, len(data))
        self.network.host_write(i, t_link, data, ep.kind, frame)
        if (self._clock.mode != Mode.LOCKSTEP and not ep.paused
                and self.network.host_backlog_bytes(i) > HOST_BACKLOG_BYTES_MAX):
            # what a serial driver does for a writer whose line is slower than its writes (or
            # held by CTS): the host's next write blocks, once the port's OS buffer is full
            ep.paused = True
            self._paused.append(ep)
            self.network.stats[i].host_paused += 1
            self._apply_interest(ep)
        return len(data)

    def _resume_reading(self) -> None:
        """Read again the ports whose radio has taken half of what held them (all of them in
        lockstep, where each FEED's count is read whole)."""
        keep: list[_Endpoint] = []
        for ep in self._paused:
            if ep.fd >= 0 and self._clock.mode != Mode.LOCKSTEP and (
                    self.network.host_backlog_bytes(ep.node) > HOST_BACKLOG_BYTES_MAX // 2):
                keep.append(ep)
                continue
            ep.paused = False
            if ep.fd >= 0:
                self._apply_interest(ep)
        self._paused = keep

    def _accept(self, i: int) -> None:
        lsock = self._listeners[i]
        try:
            conn, _ = lsock.accept()
        except (BlockingIOError, InterruptedError):
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        old = self._tcp[i]
        if old is not None:  # a new connection replaces the old one, like a reopened port
            self._drop_tcp(old)
        ep = _Endpoint(TCP, i, conn.fileno(), conn)
        self._tcp[i] = ep
        self._apply_interest(ep)
        self._poll_add(ep)
        self.network.reset_endpoint(i, TCP)

    def _accept_waiting(self) -> None:
        """Accept every connection the listeners hold: at the first FEED, so that a host that
        connected before the sim started (an OBC on another host says READY once connected)
        gets its radio's output from the first frame on, whatever this loop saw first."""
        for i, lsock in enumerate(self._listeners):
            ready, _, _ = select.select([lsock], [], [], 0)
            if ready:
                self._accept(i)

    def _poll_add(self, ep: _Endpoint) -> None:
        self._poller.register(ep.fd, select.POLLIN)
        self._by_fd[ep.fd] = ep

    def _drop_tcp(self, ep: _Endpoint) -> None:
        if ep.sock is None or ep.fd < 0:
            return
        # A connection dropped before it was registered everywhere: nothing to undo there.
        with contextlib.suppress(KeyError, ValueError):
            self._sel.unregister(ep.sock)
        with contextlib.suppress(KeyError):
            self._poller.unregister(ep.fd)
        self._by_fd.pop(ep.fd, None)
        ep.sock.close()
        ep.fd = -1
        if self._tcp[ep.node] is ep:
            self._tcp[ep.node] = None
        self.network.reset_endpoint(ep.node, TCP)

    def _write_outputs(self, outputs: list[tuple[int, bytes]]) -> None:
        for i, data in outputs:
            ep = self._tcp[i] or self._ptys[i]
            if ep.pending:
                if len(ep.pending) + len(data) > PORT_BUFFER_BYTES:
                    self.network.stats[i].serial_overflow += 1
                    continue
                ep.pending += data
            else:
                try:
                    k = ep.write(data)
                except (BlockingIOError, InterruptedError):
                    k = 0
                except OSError:
                    if ep.kind == TCP:
                        self._drop_tcp(ep)
                    self.network.stats[i].serial_overflow += 1
                    continue
                if k < len(data):
                    rest = data[k:]
                    if len(rest) > PORT_BUFFER_BYTES:
                        rest = rest[:PORT_BUFFER_BYTES]
                        self.network.stats[i].serial_overflow += 1
                    ep.pending += rest
                    self._want_write(ep, True)
                    data = data[: k + len(rest)]
            self._counts.on_written(i, len(data))
            self.network.stats[i].bytes_written += len(data)

    def _want_write(self, ep: _Endpoint, on: bool) -> None:
        if ep.writing == on or ep.fd < 0:
            return
        ep.writing = on
        self._apply_interest(ep)

    def _apply_interest(self, ep: _Endpoint) -> None:
        """Watch an endpoint for what it needs now.

        In lockstep a radio's serial port (pty or TCP) is read only when a FEED asks for its
        bytes (:meth:`_sync_reads`): watching it in between would wake this process for every
        write an OBC makes, and reading it then would stamp bytes of the next frame with the
        link time of this one (runs would differ by the OBCs' scheduling).
        """
        key = ep.sock if ep.sock is not None else ep.fd
        events = 0
        if self._clock.reads_between_feeds and not ep.paused:
            events |= selectors.EVENT_READ
        if ep.writing:
            events |= selectors.EVENT_WRITE
        registered = ep.fd in self._sel.get_map()
        if events and registered:
            self._sel.modify(key, events, ep)
        elif events:
            self._sel.register(key, events, ep)
        elif registered:
            self._sel.unregister(key)

    def _flush(self, ep: _Endpoint) -> None:
        if not ep.pending:
            self._want_write(ep, False)
            return
        try:
            k = ep.write(ep.pending)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            if ep.kind == TCP:
                self._drop_tcp(ep)
            return
        del ep.pending[:k]
        if not ep.pending:
            self._want_write(ep, False)

    # -- feed ------------------------------------------------------------------------------------
    def _on_feed_readable(self) -> None:
        # One datagram per readiness report: the selector (level-triggered) reports again at
        # once if more is queued, and we save the failing receive that would end a drain loop.
        assert self._feed_sock is not None
        try:
            data, addr = self._feed_sock.recvfrom(feedmod.MAX_DATAGRAM_BYTES + 1)
        except OSError:  # nothing after all (BlockingIOError), or an interrupted call
            return
        try:
            msg = feedmod.decode_feed(data)
        except feedmod.FeedError:
            self.network.netstats.feed_errors += 1
            return
        self._on_feed(msg, addr)

    def _on_feed(self, feed: feedmod.Feed, addr: tuple[str, int]) -> None:
        ns = self.network.netstats
        ns.feeds += 1
        if not self._clock.have_feed:
            self._accept_waiting()
        step = self._clock.on_feed(feed, time.monotonic(), self.network.now)
        if step.backwards:
            ns.feed_time_backwards += 1
        positions: dict[int, tuple[float, float, float]] = {}
        for s in feed.nodes:
            if 1 <= s.node <= self.n:
                positions[s.node] = (s.east_m, s.north_m, s.up_m)
            else:
                ns.feed_unknown_nodes += 1
        if step.interest_changed:
            for ep in list(self._by_fd.values()):
                if ep.fd >= 0:
                    self._apply_interest(ep)
        if feed.lockstep:
            ns.lockstep_steps += 1
            self._sync_reads(feed, step)
        self._write_outputs(self.network.advance(step.advance_to_s))
        self.network.set_positions(positions)
        assert self._feed_sock is not None
        try:
            self._feed_sock.sendto(feedmod.encode_ack(self._counts.ack(feed)), addr)
        except OSError:
            if feed.lockstep:  # the sim waits for this very ACK: nothing to go on with
                raise
            # The sim is gone or not listening: the next feed is acknowledged again (the
            # acks carry totals), and the statistics count what was not sent.
            ns.feed_ack_errors += 1

    def _sync_reads(self, feed: feedmod.Feed, step: FeedStep) -> None:
        """Read the ports as far as the lockstep FEED's counts ask (or until time runs out),
        the bytes stamped with the link time and frame the step reads at.

        A port whose frame is complete is not polled again until the step is over: what its
        OBC writes next belongs to the next FEED.
        """
        reads = self._counts.begin_step(feed, time.monotonic(), self.config.sync_timeout_s)
        poller = self._poller
        muted: list[int] = []
        try:
            while True:
                wait_s = reads.wait_s(time.monotonic())
                if wait_s is None:
                    self.network.netstats.sync_timeouts += 1
                    return
                for fd, ev in poller.poll(wait_s * 1000.0):
                    ep = self._by_fd.get(fd)
                    if ep is None or ep.fd < 0 or not ev & select.POLLIN:
                        continue
                    limit = reads.limit(ep.node)
                    got = (self._read_endpoint(ep, step.read_at_s, step.frame, limit)
                           if limit != 0 else 0)
                    if reads.on_read(ep.node, got):
                        poller.modify(fd, 0)
                        muted.append(fd)
                if reads.done():
                    return
        finally:
            for fd in muted:
                with contextlib.suppress(OSError, ValueError):  # dropped meanwhile: not watched
                    poller.modify(fd, select.POLLIN)

    # -- statistics and shutdown ----------------------------------------------------------------
    def stats_document(self) -> dict[str, object]:
        # link time runs on the wall clock until a feed arrives; report it as sim time after
        self.network.netstats.sim_time_s = self.network.now - self._clock.offset_s
        extra = {
            "firmware": self.config.firmware, "api_mode": self.config.api_mode,
            "nodes": self.n, "clock": str(self._clock.mode),
            "wall_time_s": round(time.monotonic() - self._t0, 6),
        }
        return self.network.stats_document(extra)

    def write_stats(self) -> None:
        write_json(self.stats_path, self.stats_document())

    def close(self, write_stats: bool = True) -> None:
        """Remove the symlinks, close every port and socket, write the statistics."""
        if self._closed:
            return
        self._closed = True
        if write_stats and self._started:
            try:
                self.write_stats()
            except OSError as exc:  # shutting down goes on; the user learns the file is missing
                log.warning("link statistics not written to %s: %s", self.stats_path, exc)
        for info in self.radios:
            # A link already removed (the directory's owner cleaned up): nothing left to do.
            with contextlib.suppress(OSError):
                if info.path.is_symlink() and os.readlink(info.path) == info.tty:
                    info.path.unlink()
        for ep in self._tcp:
            if ep is not None and ep.sock is not None:
                ep.sock.close()
        # Descriptors closed when their peer hung up: closing again fails, harmlessly.
        for ep in self._ptys:
            with contextlib.suppress(OSError):
                os.close(ep.fd)
        for fd in self._slaves:
            with contextlib.suppress(OSError):
                os.close(fd)
        for s in self._listeners:
            s.close()
        if self._feed_sock is not None:
            self._feed_sock.close()
        self._sel.close()
        self._wake_r.close()
        self._wake_w.close()

    def __enter__(self) -> Emulator:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve(config: LinkConfig, n: int, directory: str, stats_path: str | None = None) -> None:
    """Run an emulator until SIGTERM/SIGINT (a process entry point, e.g. for the benchmark)."""
    emu = Emulator(config, n, directory, stats_path=stats_path)
    try:
        emu.start()
        emu.run()
    finally:
        emu.close()
