"""A delaying, jittering, reordering UDP relay for the multi-host tests: this machine's kernel
has no ``netem`` (``CONFIG_NET_SCH_NETEM`` is not set), so the tests put this between hosts.

Each route listens on one port of the relay's address and forwards what arrives there to one
destination. Every datagram waits ``delay_ms`` plus a uniform jitter in [0, ``jitter_ms``),
and with probability ``reorder`` another ``reorder_ms``, all drawn from a generator seeded by
``seed``: datagrams of different flows (a flow: one route and one sender) overtake one
another. Within a flow the order is kept (a datagram never leaves before the one its sender
sent before it), as on a LAN or a network that hashes flows onto paths, unless
``--reorder-within-flows``: then a datagram overtakes the earlier ones of its own flow too, as
per-packet load balancing or a Wi-Fi retry does (two sim frames can be on their way to an OBC
at once, and the OBC must put them back in order: obc/frameorder.py).

    python tests/udp_relay.py --listen 10.0.0.5 --route 14550=10.0.0.2:14550 \\
        --tcp-route 15001=10.0.0.2:15001 \\
        --delay-ms 2 --jitter-ms 4 --reorder 0.2 --reorder-ms 8 --seed 1 --stats stats.json

A TCP route (``--tcp-route``) joins each connection to one to its destination and delays and
jitters the chunks of both directions, each direction in order (a stream is never reordered).

The relay prints READY once every port is bound; on SIGTERM it writes ``--stats`` (datagrams and
bytes per route, connections and bytes each way per TCP route, how many datagrams overtook one
that came before them) and exits 0.
"""

from __future__ import annotations

import argparse
import contextlib
import heapq
import json
import random
import select
import signal
import socket
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

Address = tuple[str, int]


@dataclass(frozen=True)
class NetProfile:
    """What the relay does to each datagram (milliseconds of wall time)."""

    delay_ms: float = 2.0
    jitter_ms: float = 3.0
    reorder: float = 0.1  # probability of reorder_ms more
    reorder_ms: float = 10.0
    within_flows: bool = False  # a datagram may overtake earlier ones of its own flow

    def __post_init__(self) -> None:
        if min(self.delay_ms, self.jitter_ms, self.reorder_ms) < 0 \
                or not 0.0 <= self.reorder <= 1.0:
            raise ValueError(f"bad network profile {self}")


@dataclass(order=True)
class _Pending:
    leave_s: float
    seq: int  # arrival order: ties leave in it
    dest: Any = field(compare=False)  # a UDP address, or the TCP connection to write to
    data: bytes = field(compare=False)
    via: int = field(compare=False)  # the route's listening port (sent from that socket)
    flow: tuple[int, Any] = field(compare=False)  # (via, sender)


class DelayLine:
    """Pure: when each datagram leaves, given when it came (seconds of a monotonic clock)."""

    def __init__(self, profile: NetProfile, rng: random.Random) -> None:
        self.profile = profile
        self.rng = rng
        self._heap: list[_Pending] = []
        self._flow_last_s: dict[tuple[int, Any], float] = {}
        self._seq = 0
        self.overtaken = 0  # datagrams that left before one that had come earlier
        self.overtaken_in_flow = 0  # ... before an earlier one of their own flow

    def push(self, via: int, sender: Any, dest: Any, data: bytes, now_s: float,
             stream: bool = False) -> float:
        """Queue a datagram that came on port `via` from `sender` (with `stream`, a chunk of a
        TCP connection: never reordered within its flow); when it leaves."""
        p = self.profile
        wait_ms = p.delay_ms + self.rng.uniform(0.0, p.jitter_ms)
        if self.rng.random() < p.reorder:
            wait_ms += p.reorder_ms
        flow = (via, sender)
        leave_s = now_s + wait_ms * 1e-3
        if stream or not p.within_flows:
            leave_s = max(leave_s, self._flow_last_s.get(flow, 0.0))
        self._flow_last_s[flow] = leave_s
        heapq.heappush(self._heap, _Pending(leave_s, self._seq, dest, data, via, flow))
        self._seq += 1
        return leave_s

    def next_s(self) -> float | None:
        return self._heap[0].leave_s if self._heap else None

    def due(self, now_s: float) -> list[tuple[int, Any, bytes]]:
        """What leaves by `now_s`, in order: (listening port, destination, bytes)."""
        out = []
        while self._heap and self._heap[0].leave_s <= now_s:
            item = heapq.heappop(self._heap)
            if any(p.seq < item.seq for p in self._heap):
                self.overtaken += 1
            if any(p.seq < item.seq and p.flow == item.flow for p in self._heap):
                self.overtaken_in_flow += 1
            out.append((item.via, item.dest, item.data))
        return out


@dataclass
class RouteStats:
    datagrams: int = 0  # UDP datagrams, or TCP connections accepted
    bytes: int = 0  # towards the route's destination
    bytes_back: int = 0  # TCP: from the destination back to the connecting side


class _Tcp:
    """The TCP routes: each accepted connection joined to a new one to the route's destination;
    the chunks of both directions go through the delay line, each direction in order."""

    def __init__(self, listen_host: str, routes: dict[int, Address],
                 stats: dict[int, RouteStats]) -> None:
        self.routes = routes
        self.stats = stats
        self.listeners: dict[int, socket.socket] = {}
        for port in routes:
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind((listen_host, port))
            s.listen(16)
            s.setblocking(False)
            self.listeners[port] = s
        # a connection's socket: (its peer, the route's port, True when it is the dest side)
        self.peer: dict[socket.socket, tuple[socket.socket, int, bool]] = {}

    def sockets(self) -> list[socket.socket]:
        return [*self.listeners.values(), *self.peer]

    def on_ready(self, sock: socket.socket, line: DelayLine) -> None:
        port = next((p for p, s in self.listeners.items() if s is sock), None)
        if port is not None:
            self._accept(sock, port)
            return
        if sock not in self.peer:
            return  # closed while in this round's ready list
        other, port, back = self.peer[sock]
        try:
            data = sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self._close(sock)
            return
        if back:
            self.stats[port].bytes_back += len(data)
        else:
            self.stats[port].bytes += len(data)
        line.push(port, sock, other, data, time.monotonic(), stream=True)

    def _accept(self, listener: socket.socket, port: int) -> None:
        try:
            conn, _ = listener.accept()
        except (BlockingIOError, InterruptedError):
            return
        try:
            out = socket.create_connection(self.routes[port], timeout=5.0)
        except OSError:
            conn.close()  # nothing listens there: as the destination itself would refuse
            return
        for s in (conn, out):
            s.setblocking(False)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.peer[conn] = (out, port, False)
        self.peer[out] = (conn, port, True)
        self.stats[port].datagrams += 1

    def send(self, sock: socket.socket, data: bytes) -> None:
        if sock not in self.peer:
            return  # its connection closed meanwhile
        sock.setblocking(True)
        try:
            sock.sendall(data)
        except OSError:
            self._close(sock)
            return
        sock.setblocking(False)

    def _close(self, sock: socket.socket) -> None:
        other = self.peer.pop(sock, (None, 0, False))[0]
        sock.close()
        if other is not None and other in self.peer:
            self.peer.pop(other)
            other.close()

    def close(self) -> None:
        for s in [*self.listeners.values(), *self.peer]:
            s.close()


def serve(listen_host: str, routes: dict[int, Address], line: DelayLine,
          stop: list[bool], tcp_routes: dict[int, Address] | None = None,
          tcp_stats: dict[int, RouteStats] | None = None) -> dict[int, RouteStats]:
    """Forward until `stop[0]`; the datagrams and bytes that came on each UDP route (and, into
    `tcp_stats`, the connections and bytes of each TCP route)."""
    socks = {}
    for port in routes:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        s.bind((listen_host, port))
        s.setblocking(False)
        socks[port] = s
    by_fd = {s.fileno(): port for port, s in socks.items()}
    stats = {port: RouteStats() for port in routes}
    if tcp_stats is None:
        tcp_stats = {}
    tcp_stats.update({port: RouteStats() for port in tcp_routes or {}})
    tcp = _Tcp(listen_host, tcp_routes or {}, tcp_stats)
    print("READY", flush=True)
    try:
        while not stop[0]:
            nxt = line.next_s()
            timeout = 0.1 if nxt is None else min(0.1, max(0.0, nxt - time.monotonic()))
            try:
                ready, _, _ = select.select([*by_fd, *tcp.sockets()], [], [], timeout)
            except InterruptedError:
                continue
            for fd in ready:
                if not isinstance(fd, int):
                    tcp.on_ready(fd, line)
                    continue
                port = by_fd[fd]
                while True:
                    try:
                        data, sender = socks[port].recvfrom(65536)
                    except (BlockingIOError, ConnectionRefusedError):
                        break
                    stats[port].datagrams += 1
                    stats[port].bytes += len(data)
                    line.push(port, sender, routes[port], data, time.monotonic())
            for via, dest, data in line.due(time.monotonic()):
                if isinstance(dest, socket.socket):
                    tcp.send(dest, data)
                    continue
                # nobody listens there (yet): as on a network, the datagram is lost
                with contextlib.suppress(OSError):
                    socks[via].sendto(data, dest)
    finally:
        for s in socks.values():
            s.close()
        tcp.close()
    return stats


def parse_route(text: str) -> tuple[int, Address]:
    """``PORT=HOST:PORT``."""
    port, _, dest = text.partition("=")
    host, _, dest_port = dest.rpartition(":")
    if not host:
        raise argparse.ArgumentTypeError(f"route {text!r}: PORT=HOST:PORT")
    return int(port), (host, int(dest_port))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--listen", required=True, help="the relay's address")
    ap.add_argument("--route", type=parse_route, action="append", default=[],
                    metavar="PORT=HOST:PORT", help="UDP: datagrams to PORT go to HOST:PORT")
    ap.add_argument("--tcp-route", type=parse_route, action="append", default=[],
                    metavar="PORT=HOST:PORT", help="TCP: a connection to PORT is joined to "
                    "one to HOST:PORT, both directions delayed and jittered, each in order")
    ap.add_argument("--delay-ms", type=float, default=NetProfile.delay_ms)
    ap.add_argument("--jitter-ms", type=float, default=NetProfile.jitter_ms)
    ap.add_argument("--reorder", type=float, default=NetProfile.reorder)
    ap.add_argument("--reorder-ms", type=float, default=NetProfile.reorder_ms)
    ap.add_argument("--reorder-within-flows", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--stats", type=Path)
    args = ap.parse_args(argv)
    line = DelayLine(NetProfile(args.delay_ms, args.jitter_ms, args.reorder, args.reorder_ms,
                                args.reorder_within_flows), random.Random(args.seed))
    stop = [False]

    def on_term(*_: Any) -> None:
        stop[0] = True

    signal.signal(signal.SIGTERM, on_term)
    if not args.route and not args.tcp_route:
        ap.error("at least one --route or --tcp-route")
    routes = dict(args.route)
    tcp_routes = dict(args.tcp_route)
    tcp_stats: dict[int, RouteStats] = {}
    stats = serve(args.listen, routes, line, stop, tcp_routes, tcp_stats)
    if args.stats is not None:
        args.stats.write_text(json.dumps({
            "routes": {str(port): {"dest": f"{host}:{dest_port}",
                                   "datagrams": stats[port].datagrams, "bytes": stats[port].bytes}
                       for port, (host, dest_port) in routes.items()},
            "tcp_routes": {str(port): {"dest": f"{host}:{dest_port}",
                                       "connections": tcp_stats[port].datagrams,
                                       "bytes": tcp_stats[port].bytes,
                                       "bytes_back": tcp_stats[port].bytes_back}
                           for port, (host, dest_port) in tcp_routes.items()},
            "overtaken": line.overtaken, "overtaken_in_flow": line.overtaken_in_flow},
            indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
