"""The whole emulated network as a pure function of host bytes, positions and link time.

:class:`Network` owns one firmware per radio, the RF :class:`~link.channel.Channel`, and a
model of each radio's serial port. Its inputs are what the hosts write (with the link time they
wrote it), node positions and the time to advance to; its outputs are the bytes each radio
writes back to its host, each with the time its last byte leaves the radio's UART. No sockets,
no clock: the emulator process does the I/O, and tests drive this class directly.

Host writes: the bytes a host wrote during one frame of the sim (``host_write``'s ``frame``)
reach the radio after a random delay within ``host_jitter_s`` (default half the frame): a
seeded function of the radio and the frame, so it does not depend on when or in which order the
emulator happened to read the ports.

Serial port: every byte takes ``10 / baud`` s (start, 8 data, stop bits) in each direction. A
frame from the host is handled when its last byte has arrived; a transmit request then waits
in the serial receive buffer for the air (:meth:`link.channel.Channel.submit`: held back by
CTS, or dropped without it, when it does not fit). Output frames queue behind each other in
the radio's serial transmit buffer (``serial_buffer_bytes``, by default the firmware's); a
received packet that does not fit is dropped whole (``rx_buffer`` loss), as the XBee does.
Receive latency, jitter and latency spikes (see :mod:`link.config`) delay received packets
before they enter that buffer, keeping each radio's receptions in order.
"""

from __future__ import annotations

import random
from collections import deque

import numpy as np

from link import frames as F
from link.channel import (
    CCA_FAILURE,
    NO_ACK,
    NOBODY,
    OK,
    Channel,
    ChannelParams,
    RfRequest,
    Scheduler,
)
from link.config import LinkConfig
from link.firmware import (
    DM_CCA_FAILURE,
    DM_DISCOVERY_NONE,
    DM_DISCOVERY_ROUTE,
    DM_NETWORK_ACK_FAILURE,
    DM_ROUTE_NOT_FOUND,
    DM_SUCCESS,
    FIRMWARE_802,
    ST802_CCA_FAILURE,
    ST802_NO_ACK,
    ST802_SUCCESS,
    RadioFirmware,
    RadioSettings,
    TxRequest,
    address64,
    personality,
)
from link.stats import NetworkStats, RadioStats, document

# A spike process that has fallen this many mean periods behind restarts at the query time
# (the Poisson process is memoryless), bounding the catch-up loop.
_SPIKE_CATCH_UP_PERIODS = 100.0


def _unit(x: int) -> float:
    """A number in [0, 1) from a 64-bit key (splitmix64's finaliser: every bit of the key
    moves about half the output bits)."""
    x = (x + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return ((x ^ (x >> 31)) >> 11) * (1.0 / (1 << 53))


class Network:
    """`n` radios numbered 1..n (index i = node - 1)."""

    def __init__(self, config: LinkConfig, n: int, start_s: float = 0.0) -> None:
        if n < 1:
            raise ValueError("a network needs at least one radio")
        self.config = config
        self.n = n
        self.personality = personality(config.firmware)
        self.is_802 = self.personality.name == FIRMWARE_802
        self.serial_buffer_bytes = (self.personality.serial_buffer_bytes
                                    if config.serial_buffer_bytes is None
                                    else config.serial_buffer_bytes)
        self.sched = Scheduler(start_s)
        self.stats = [RadioStats(node=i + 1, address64=address64(i + 1)) for i in range(n)]
        self.netstats = NetworkStats()
        self.fw = [
            RadioFirmware(self.personality, RadioSettings(
                node=i + 1, api_mode=config.api_mode, baud=config.baud, node_id=f"radio-{i + 1}",
                csma_min_be=config.csma_min_be, cca_threshold_dbm=config.cca_threshold_dbm,
                tx_power_dbm=config.tx_power_dbm))
            for i in range(n)
        ]
        self._by64 = {fw.address64: i for i, fw in enumerate(self.fw)}
        self._by16: dict[int, int] = {}
        params = ChannelParams.of(config, air_overhead_bytes=self.personality.air_overhead_bytes,
                                  queue_limit_bytes=self.serial_buffer_bytes,
                                  processing_s=self.personality.processing_s)
        self.channel = Channel(n, params, self.sched, random.Random(f"{config.seed}:channel"),
                               self.stats, self._on_receive, self._on_complete)
        self.channel.on_room = self._release_held
        # frames a host honouring CTS holds back: (frame data, its API frame bytes), in order
        self._held: list[deque[tuple[bytes, int]]] = [deque() for _ in range(n)]
        self._held_bytes = [0] * n
        self._rng = random.Random(f"{config.seed}:latency")
        self._host_key = random.Random(f"{config.seed}:host").getrandbits(64)
        self._positions = np.array([config.position_of(i + 1) for i in range(n)], dtype=float)
        self.channel.set_positions(self._positions)
        self._parsers: list[dict[int, F.FrameParser]] = [{} for _ in range(n)]
        self._byte_time = [0.0] * n
        self._in_free = [start_s] * n
        self._out_free = [start_s] * n
        self._outq: list[deque[tuple[float, bytes]]] = [deque() for _ in range(n)]
        self._out_pending: set[int] = set()
        self._last_ready = [start_s] * n
        self._spike_start: list[float | None] = [None] * n
        self._delays = bool(config.latency_s or config.jitter_s or (
            config.spike_rate_hz and config.spike_duration_s))
        for i in range(n):
            self._sync_node(i)

    # -- inputs --------------------------------------------------------------------------------
    @property
    def now(self) -> float:
        return self.sched.now

    def host_write(self, i: int, t_s: float, data: bytes, endpoint: int = 0,
                   frame: tuple[float, float, int] | None = None) -> None:
        """Bytes radio i's host wrote at link time t_s (clamped to now) on one endpoint.

        `frame` = (start_s, period_s, number) of the sim frame the host wrote them in (its
        start in link time, its length and a number naming it, e.g. its sim time in us), when
        known:
        they then reach the radio the host's delay of that frame after t_s (or after the
        frame's start, if later; the emulator passes the frame's start), at a random instant
        of the frame: writes the emulator read together (it woke late) do not start together.
        """
        if not data:
            return
        now = self.sched.now
        if frame is not None:
            t_s = max(t_s, frame[0]) + self._host_delay(i, frame[1], frame[2])
        t = t_s if t_s > now else now
        st = self.stats[i]
        st.bytes_read += len(data)
        parser = self._parsers[i].get(endpoint)
        if parser is None:
            parser = self._parsers[i][endpoint] = F.FrameParser(self.fw[i].api_mode)
        pos0 = parser.position
        found = parser.feed(data)
        bt = self._byte_time[i]
        start = self._in_free[i] if self._in_free[i] > t else t
        self._in_free[i] = start + len(data) * bt
        for parsed in found:
            done = start + max(parsed.end - pos0, 0) * bt
            self.sched.at(done, self._on_host_frame, (i, parsed.data))

    def host_backlog_bytes(self, i: int) -> int:
        """Bytes radio i's host wrote that the radio has not taken in yet: still on the serial
        line (a pty or socket carries them faster than the baud) or held back by CTS."""
        line = int((self._in_free[i] - self.sched.now) / self._byte_time[i])
        return (line if line > 0 else 0) + self._held_bytes[i]

    def _host_delay(self, i: int, period_s: float, number: int) -> float:
        """Radio i's host delay in frame `number`: a function of the seed, the radio and the
        frame only, so it does not matter in which step, or after how many other frames, the
        emulator read the bytes (at the start of a run that is a race)."""
        window = self.config.host_jitter_s
        window = 0.5 * period_s if window is None else window
        return _unit(self._host_key ^ ((i + 1) << 48) ^ (number & 0xFFFFFFFFFFFF)) * window

    def reset_endpoint(self, i: int, endpoint: int = 0) -> None:
        """The host closed (or reopened) its port: drop any half-received frame."""
        parser = self._parsers[i].get(endpoint)
        if parser is not None:
            parser.reset()

    def set_positions(self, positions: dict[int, tuple[float, float, float]]) -> None:
        """Move radios (by node number) to east/north/up metres."""
        for node, pos in positions.items():
            if 1 <= node <= self.n:
                self._positions[node - 1] = pos
        self.channel.set_positions(self._positions)

    def advance(self, t_s: float) -> list[tuple[int, bytes]]:
        """Run the model up to t_s; return (radio index, bytes) due at the host by then."""
        self.sched.run_until(t_s)
        self.netstats.sim_time_s = self.sched.now
        return self.pop_outputs(t_s)

    def pop_outputs(self, t_s: float) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        if not self._out_pending:
            return out
        for i in sorted(self._out_pending):
            q = self._outq[i]
            chunks = []
            while q and q[0][0] <= t_s:
                chunks.append(q.popleft()[1])
            if chunks:
                out.append((i, b"".join(chunks)))
            if not q:
                self._out_pending.discard(i)
        return out

    def run(self, until_s: float | None = None) -> list[tuple[float, int, bytes]]:
        """Advance event by event (until idle, or until_s); (due time, radio index, bytes)."""
        out: list[tuple[float, int, bytes]] = []
        while (t := self.next_time()) is not None and (until_s is None or t <= until_s):
            out.extend((t, i, data) for i, data in self.advance(t))
        if until_s is not None:
            out.extend((until_s, i, data) for i, data in self.advance(until_s))
        return out

    def next_time(self) -> float | None:
        """Earliest link time at which something happens or is due at a host."""
        t = self.sched.next_time()
        for i in self._out_pending:
            due = self._outq[i][0][0]
            if t is None or due < t:
                t = due
        return t

    # -- host frames ---------------------------------------------------------------------------
    def _sync_node(self, i: int) -> None:
        fw = self.fw[i]
        self._byte_time[i] = 10.0 / fw.baud
        for parser in self._parsers[i].values():
            parser.api_mode = fw.api_mode
        self.channel.set_node(i, tx_power_dbm=fw.tx_power_dbm,
                              cca_threshold_dbm=fw.cca_threshold_dbm, min_be=fw.csma_min_be,
                              channel=fw.channel, pan=fw.pan_id)
        self._by16 = {f.my16: j for j, f in reversed(list(enumerate(self.fw)))
                      if f.my16 < F.UNKNOWN16}

    def _on_host_frame(self, arg: tuple[int, bytes]) -> None:
        """A whole frame reached radio i's serial receive buffer: in it, if it fits and
        nothing is held back before it; otherwise the host (honouring CTS) holds it, or it is
        lost unanswered (``di_overflow``) as the manuals say of an overflowing buffer."""
        i, data = arg
        size = len(data) + F.FRAME_OVERHEAD_BYTES
        if self._held[i] or not self.channel.has_room(i, size):
            if self.config.flow_control:
                self._held[i].append((data, size))
                self._held_bytes[i] += size
                self.stats[i].cts_held += 1
            else:
                self.stats[i].di_overflow += 1
            return
        self._handle_host_frame(i, data)

    def _release_held(self, i: int) -> None:
        """CTS again: what radio i's host held back comes in while it fits."""
        held = self._held[i]
        while held and self.channel.has_room(i, held[0][1]):
            data, size = held.popleft()
            self._held_bytes[i] -= size
            self._handle_host_frame(i, data)

    def _handle_host_frame(self, i: int, data: bytes) -> None:
        fw = self.fw[i]
        st = self.stats[i]
        st.frames_in += 1
        mode = fw.api_mode  # replies go out in the mode the command arrived in
        res = fw.handle(data)
        for reply in res.replies:
            self._uart_out(i, F.encode_frame(reply, mode), False)
        if res.changed:
            self._sync_node(i)
        if res.request is not None:
            self._submit(i, res.request)

    def _submit(self, i: int, req: TxRequest) -> None:
        st = self.stats[i]
        st.tx_requests += 1
        st.tx_payload_bytes += len(req.payload)
        fw = self.fw[i]
        dest: int | None
        if req.broadcast:
            dest = None
        elif req.dest16 is not None:
            dest = self._by16.get(req.dest16, NOBODY)
        else:
            assert req.dest64 is not None
            dest = self._by64.get(req.dest64, NOBODY)
        if dest == i:
            dest = NOBODY
        self.channel.submit(RfRequest(
            i, dest, ack=req.ack, payload_len=len(req.payload), frame_bytes=req.frame_bytes,
            copies=fw.broadcast_copies, rounds=fw.unicast_rounds,
            pan_broadcast=req.pan_broadcast, handle=req, slots=fw.broadcast_slots,
            hops=fw.broadcast_hops(req.radius), net_retries=fw.network_retries))

    # -- channel callbacks ---------------------------------------------------------------------
    def _on_receive(self, rf: RfRequest, receivers: list[int], levels: list[float]) -> None:
        req: TxRequest = rf.handle  # type: ignore[assignment]  # the handle _submit gave it
        origin = rf.src if rf.origin is None else rf.origin.src
        src = self.fw[origin]
        payload = req.payload
        cache: dict[tuple[int, int], bytes] = {}
        now = self.sched.now
        if rf.dest is None and rf.hops > 1:
            for r in receivers:  # every router repeats a broadcast with hops left
                fw = self.fw[r]
                self.channel.relay(rf, r, fw.broadcast_copies, fw.broadcast_slots)
        for r, level in zip(receivers, levels, strict=True):
            fw = self.fw[r]
            rssi_byte = int(0.5 - level)
            rssi_byte = 0 if rssi_byte < 0 else 255 if rssi_byte > 255 else rssi_byte
            fw.last_rssi_byte = rssi_byte
            key = (rssi_byte if self.is_802 else 0, fw.api_mode)
            frame = cache.get(key)
            if frame is None:
                frame = cache[key] = F.encode_frame(
                    fw.rx_frame(src, payload, rssi_byte, req.broadcast, req.pan_broadcast),
                    fw.api_mode)
            if self._delays:
                t = self._ready_time(r, now)
                if t > now:
                    self.sched.at(t, self._deliver, (r, origin, frame, len(payload)))
                    continue
            self._deliver((r, origin, frame, len(payload)))

    def _ready_time(self, r: int, now: float) -> float:
        c = self.config
        t = now + c.latency_s
        if c.jitter_s:
            t += self._rng.random() * c.jitter_s
        if c.spike_rate_hz and c.spike_duration_s:
            t = self._spike_hold(r, t)
        if t < self._last_ready[r]:
            t = self._last_ready[r]
        self._last_ready[r] = t
        return t

    def _spike_hold(self, r: int, t: float) -> float:
        rate, dur = self.config.spike_rate_hz, self.config.spike_duration_s
        start = self._spike_start[r]
        if start is None:
            start = t + self._rng.expovariate(rate)
        if t - start > _SPIKE_CATCH_UP_PERIODS * (dur + 1.0 / rate):
            start = t - dur + self._rng.expovariate(rate)
        while start + dur <= t:
            start += dur + self._rng.expovariate(rate)
        self._spike_start[r] = start
        return start + dur if start <= t else t

    def _deliver(self, arg: tuple[int, int, bytes, int]) -> None:
        r, src, frame, payload_len = arg
        if self._uart_out(r, frame, True):
            self.stats[src].delivered += 1
            st = self.stats[r]
            st.rx_frames += 1
            st.rx_payload_bytes += payload_len
        else:
            self.stats[src].lost_rx_buffer += 1

    def _on_complete(self, rf: RfRequest, outcome: int, retries: int, reachable: bool) -> None:
        i = rf.src
        st = self.stats[i]
        fw = self.fw[i]
        req: TxRequest = rf.handle  # type: ignore[assignment]  # the handle _submit gave it
        discovery = DM_DISCOVERY_NONE
        if outcome == OK:
            status = ST802_SUCCESS if self.is_802 else DM_SUCCESS
        elif outcome == CCA_FAILURE:
            fw.ec += 1
            status = ST802_CCA_FAILURE if self.is_802 else DM_CCA_FAILURE
        else:
            assert outcome == NO_ACK
            fw.ea += 1
            if self.is_802:
                status = ST802_NO_ACK
            elif reachable:
                status = DM_NETWORK_ACK_FAILURE
            else:
                status, discovery = DM_ROUTE_NOT_FOUND, DM_DISCOVERY_ROUTE
        st.count_status(status)
        if req.frame_id:
            frame = fw.status_frame(req.frame_id, status, retries, discovery)
            self._uart_out(i, F.encode_frame(frame, fw.api_mode), False)

    # -- serial port out -----------------------------------------------------------------------
    def _uart_out(self, i: int, data: bytes, droppable: bool) -> bool:
        now = self.sched.now
        bt = self._byte_time[i]
        free = self._out_free[i]
        start = free if free > now else now
        if droppable and (start - now) / bt + len(data) > self.serial_buffer_bytes:
            return False
        due = start + len(data) * bt
        self._out_free[i] = due
        self._outq[i].append((due, data))
        self._out_pending.add(i)
        return True

    # -- reporting -----------------------------------------------------------------------------
    def stats_document(self, extra: dict[str, object] | None = None) -> dict[str, object]:
        for i, st in enumerate(self.stats):
            fw = self.fw[i]
            bad: dict[str, int] = {}
            for parser in self._parsers[i].values():
                for cause, count in parser.errors.items():
                    bad[cause] = bad.get(cause, 0) + count
            if fw.counters.unsupported_frames:
                bad["unsupported_frame_type"] = fw.counters.unsupported_frames
            if fw.counters.malformed_frames:
                bad["malformed_frame"] = fw.counters.malformed_frames
            st.bad_frames = bad
            st.oversize = fw.counters.oversize_payloads
            st.at_commands = fw.counters.at_commands
        return document(self.stats, self.netstats, extra)
