"""The shared 2.4 GHz channel: who hears each RF frame, and when. Pure and seeded.

Time is an argument (seconds of link time, driven by :class:`Scheduler`); randomness comes from
the ``random.Random`` passed in. Same inputs, same seed: same outcome.

Model, per IEEE 802.15.4-2003 (the MAC and PHY under both XBee personalities):

* Geometry: received power ``P_rx = P_tx - (PL0 + 10 n log10(d / d0))`` (log-distance path
  loss). A receiver hears a frame when it is on the same channel (CH), within ``range_m`` and
  ``P_rx >= sensitivity``; the frame is delivered when the PAN (ID) also matches (or the
  802.15.4 broadcast-PAN option is set).
* Air time: ``(payload + overhead) * 8 / 250 kbps``; the overhead (PHY, MAC/NWK/APP headers,
  FCS) comes from the firmware personality. MAC acknowledgements are 11 bytes (352 us).
* Access: unslotted CSMA-CA. Backoff ``random(0 .. 2^BE - 1)`` unit periods of 320 us, a CCA of
  128 us, then a 192 us RX-to-TX turnaround before the frame starts; busy = another radio's
  transmission reaches this one at or above its CCA threshold (CA). BE starts at RN
  (``csma_min_be``), grows to 5; after 4 busy backoffs the request fails with "CCA failure".
* Collisions: a frame is lost at a receiver when any overlapping transmission also reaches that
  receiver (no capture effect), or when the receiver itself transmitted during it (half duplex).
  The radios one transmitter cannot sense but a receiver hears are hidden terminals.
* Independent loss: each (frame, receiver) is lost with ``loss_probability``.
* Unicast: the destination acknowledges after the turnaround; without an ACK within
  macAckWaitDuration (864 us) the frame is sent again after a new CSMA, up to ``mac_retries``
  retries; 802.15.4 RR adds rounds of MAC attempts (200 ms application ACK wait plus a random
  delay up to 48 ms, S2C 802.15.4 guide "RR (XBee Retries)"). Receivers drop duplicates.
* Broadcast: never acknowledged; sent ``copies`` times (DigiMesh MT+1, 802.15.4 RR+2 when RR>0),
  each after its own CSMA; a receiver keeps the first copy it hears. DigiMesh puts each copy in
  one of ``slots`` (NN) random network delay slots of ``BROADCAST_SLOT_S``, and every radio that
  hears a broadcast with hops left relays it (its own MT+1 copies, one hop fewer): a radio that
  missed the source can hear a relay; the others drop it as a duplicate.
* DigiMesh firmware: ``processing_s`` of the radio's own work before each packet it sends, and
  unicasts that end only when the destination's network ACK (a frame of its own, queued behind
  the destination's traffic, MAC-acknowledged) is back; without it the packet is sent again, up
  to MR times (``net_retries``), then fails with "network ACK failure".
* Serial receive buffer: the radio's queue of requests waiting for the air holds at most
  ``queue_limit_bytes`` of API frames (:meth:`Channel.has_room`); ``on_room`` is called when
  a request leaves it (what the host holds back or loses meanwhile is the network's).

Not modelled: mesh routing of unicasts (every radio hears a destination directly or not at
all), capture effect, fading beyond the independent loss draw.
"""

from __future__ import annotations

import heapq
import random
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from link.config import LinkConfig
from link.stats import RadioStats
from wire.settings import declared

RF_BITRATE_BPS = 250_000
SYMBOL_S = 16e-6  # 2.4 GHz O-QPSK PHY: 62.5 ksymbol/s
UNIT_BACKOFF_S = 20 * SYMBOL_S  # aUnitBackoffPeriod
CCA_S = 8 * SYMBOL_S
TURNAROUND_S = 12 * SYMBOL_S  # aTurnaroundTime
ACK_WAIT_S = 54 * SYMBOL_S  # macAckWaitDuration
ACK_BYTES = 11  # 4 preamble + 1 SFD + 1 length + 2 frame control + 1 sequence + 2 FCS
MAX_BE = 5  # macMaxBE
MAX_CSMA_BACKOFFS = 4  # macMaxCSMABackoffs
APP_RETRY_WAIT_S = 0.200
APP_RETRY_JITTER_S = 0.048
# DigiMesh broadcasts: "BroadcastTxTime = NN * NH * (MT + 1) * 18 ms" (XBee/XBee-PRO DigiMesh
# 2.4 user guide 90000991, "Transmission timeouts"). Each of the MT + 1 copies goes out in one
# of NN random delay slots of 18 ms, so one hop of a broadcast takes at most NN (MT + 1) 18 ms.
BROADCAST_SLOT_S = 18e-3
NETWORK_ACK_PAYLOAD_BYTES = 4  # what a DigiMesh network ACK carries besides the mesh header
# Position changes are applied at most this often (link time): a UAV moves ~1 m meanwhile,
# a fraction of a dB at any range that matters, and a fast feed costs no geometry per step.
GEOMETRY_PERIOD_S = 0.020

# Request outcomes reported to on_complete.
OK = 0
NO_ACK = 1
CCA_FAILURE = 2

NOBODY = -1  # destination index of a unicast to an address no radio has


class Scheduler:
    """Time-ordered callbacks shared by the channel and the network around it."""

    __slots__ = ("now", "_heap", "_seq")

    def __init__(self, start_s: float = 0.0) -> None:
        self.now = start_s
        self._heap: list[tuple[float, int, Callable[[Any], None], Any]] = []
        self._seq = 0

    def at(self, t_s: float, fn: Callable[[Any], None], arg: Any = None) -> None:
        """Call ``fn(arg)`` at link time `t_s` (s; a time already past means now).

        Parameters
        ----------
        t_s
            When, s of link time.
        fn, arg
            The callback and its one argument (whatever the caller's event needs).
        """
        self._seq += 1
        heapq.heappush(self._heap, (t_s if t_s > self.now else self.now, self._seq, fn, arg))

    def next_time(self) -> float | None:
        """When the next callback is due.

        Returns
        -------
        The link time of the earliest pending callback, s; None when there is none.
        """
        return self._heap[0][0] if self._heap else None

    def run_until(self, t_s: float) -> None:
        """Run every callback due up to link time `t_s` (s), in time order, then stand at it.

        Parameters
        ----------
        t_s
            Link time to advance to, s; callbacks scheduled meanwhile run too if due.
        """
        heap = self._heap
        while heap and heap[0][0] <= t_s:
            t, _, fn, arg = heapq.heappop(heap)
            self.now = t
            fn(arg)
        if t_s > self.now:
            self.now = t_s


class RfRequest:
    """One transmit request on its way through the MAC."""

    __slots__ = ("src", "dest", "ack", "copies", "rounds", "payload_len", "frame_bytes",
                 "pan_broadcast", "handle", "attempts", "tries", "round", "round_start", "nb",
                 "be", "sent", "got", "acked", "done", "slots", "hops", "net_retries",
                 "net_tries", "answers", "origin", "copy_base")

    def __init__(self, src: int, dest: int | None, *, ack: bool, payload_len: int,
                 frame_bytes: int, copies: int = 1, rounds: int = 1, pan_broadcast: bool = False,
                 handle: object = None, slots: int = 0, hops: int = 1,
                 net_retries: int | None = None) -> None:
        self.src = src
        self.dest = dest  # receiver index, None = broadcast, NOBODY = unknown address
        self.ack = ack and dest is not None
        self.copies = copies if dest is None else 1
        self.rounds = rounds
        self.payload_len = payload_len
        self.frame_bytes = frame_bytes
        self.pan_broadcast = pan_broadcast
        self.handle = handle
        self.attempts = 0  # data frames put on air
        self.tries = 0  # attempts in the current round
        self.round = 0
        self.round_start = 0.0
        self.nb = 0
        self.be = 0
        self.sent = 0  # copies on air (broadcast)
        self.got: set[int] = set()
        self.acked = False
        self.done = False
        self.slots = slots if dest is None else 0  # DigiMesh NN random delay slots per copy
        self.hops = hops  # broadcast: hops it may still travel, this one included
        # DigiMesh unicast: network retries (MR) when no network ACK comes back; None = no
        # network ACK (802.15.4, MR = 0)
        self.net_retries = net_retries if ack and dest is not None else None
        self.net_tries = 0
        self.answers: RfRequest | None = None  # a network ACK: the request it acknowledges
        self.origin: RfRequest | None = None  # a relayed broadcast: the source's request
        self.copy_base = 0.0


class _Row:
    """What one transmitter's signal does at every radio (built when first needed)."""

    __slots__ = ("rssi", "reach", "reach_mask", "cca", "member", "members", "members_any_pan",
                 "targets", "targets_any_pan")

    def __init__(self, rssi: NDArray[np.float64], reach: NDArray[np.bool_],
                 cca: NDArray[np.bool_], member: NDArray[np.bool_],
                 same_ch: NDArray[np.bool_]) -> None:
        self.rssi: list[float] = rssi.tolist()
        self.reach: list[bool] = reach.tolist()
        self.reach_mask = reach  # the same as an array: a broadcast's collisions in one go
        self.cca: list[bool] = cca.tolist()  # whether this transmitter holds off radio r
        self.member: list[bool] = member.tolist()
        self.members: list[int] = np.flatnonzero(member).tolist()
        self.members_any_pan: list[int] = np.flatnonzero(same_ch).tolist()
        self.targets: list[int] = np.flatnonzero(member & reach).tolist()
        self.targets_any_pan: list[int] = np.flatnonzero(reach).tolist()


class _Tx:
    __slots__ = ("src", "start", "end", "req", "is_ack", "attempt", "overlaps")

    def __init__(self, src: int, start: float, end: float, req: RfRequest, is_ack: bool,
                 attempt: int) -> None:
        self.src = src
        self.start = start
        self.end = end
        self.req = req
        self.is_ack = is_ack
        self.attempt = attempt
        self.overlaps: list[_Tx] = []


ReceiveFn = Callable[[RfRequest, list[int], list[float]], None]
CompleteFn = Callable[[RfRequest, int, int, bool], None]


@dataclass(frozen=True)
class ChannelParams:
    """What the medium model needs to know: the firmware's constants and the scenario's radio
    settings. A field named as one of :class:`~link.config.LinkConfig`'s is that setting (its
    unit, range and meaning are declared there, once) and :meth:`of` copies it by name."""

    air_overhead_bytes: int  # PHY + MAC/NWK/APP headers + FCS around each payload on the air
    queue_limit_bytes: int  # a radio's serial receive buffer: requests waiting for the air
    range_m: float
    sensitivity_dbm: float
    path_loss_exponent: float
    reference_loss_db: float
    reference_distance_m: float
    loss_probability: float
    mac_retries: int  # unicast retries after a missing MAC acknowledgement (RR / MR)
    tx_power_dbm: float  # every radio's power at start (AT PL changes one with set_node)
    cca_threshold_dbm: float  # every radio's CCA threshold at start (AT CA)
    csma_min_be: int  # every radio's initial backoff exponent at start (AT RN)
    processing_s: float = 0.0  # the firmware's own work before each packet it sends

    @classmethod
    def of(cls, config: LinkConfig, *, air_overhead_bytes: int, queue_limit_bytes: int,
           processing_s: float) -> ChannelParams:
        """The medium's parameters: `config`'s settings by name, the firmware's constants.

        Parameters
        ----------
        config
            The radio network's settings; every field of the same name is taken from it.
        air_overhead_bytes
            Bytes around each payload on the air (PHY, MAC/NWK/APP headers, FCS).
        queue_limit_bytes
            A radio's serial receive buffer, bytes.
        processing_s
            The firmware's own work before each packet it sends, s.

        Returns
        -------
        ChannelParams
            The frozen parameter object a :class:`Channel` takes.
        """
        own = {f.name for f in fields(cls)}
        shared = {d.name: getattr(config, d.name) for d in declared(LinkConfig) if d.name in own}
        return cls(air_overhead_bytes=air_overhead_bytes, queue_limit_bytes=queue_limit_bytes,
                   processing_s=processing_s, **shared)


class Channel:
    """The radios' shared medium. Node indices are 0..n-1."""

    def __init__(self, n: int, params: ChannelParams, sched: Scheduler, rng: random.Random,
                 stats: list[RadioStats], on_receive: ReceiveFn, on_complete: CompleteFn
                 ) -> None:
        self.n = n
        self.params = params
        self.sched = sched
        self.rng = rng
        self.stats = stats
        self.on_receive = on_receive
        self.on_complete = on_complete
        # called with a radio's index when a request left its serial receive buffer
        self.on_room: Callable[[int], None] | None = None
        self._pos = np.zeros((n, 3))
        self._tx_power = np.full(n, float(params.tx_power_dbm))
        self._cca_thr = np.full(n, float(params.cca_threshold_dbm))
        self._ch = np.zeros(n, dtype=np.int64)
        self._pan = np.zeros(n, dtype=np.int64)
        self._min_be = [params.csma_min_be] * n
        self._queue: list[deque[RfRequest]] = [deque() for _ in range(n)]
        self._queued_bytes = [0] * n
        self._current: list[RfRequest | None] = [None] * n
        self._active: list[_Tx] = []
        self._ack_air_s = ACK_BYTES * 8 / RF_BITRATE_BPS
        # derived tables: matrices rebuilt by _refresh, per-transmitter rows on demand
        self._settings_dirty = True  # power, CCA threshold, channel, PAN: apply at once
        self._moved = False  # positions: apply at most every GEOMETRY_PERIOD_S
        self._geometry_time = -GEOMETRY_PERIOD_S
        self._geo_pos = np.zeros((n, 3))
        self._rows: list[_Row | None] = [None] * n

    # -- configuration -------------------------------------------------------------------------
    def set_positions(self, positions_m: NDArray[np.float64]) -> None:
        """Move the radios.

        Parameters
        ----------
        positions_m
            East, north, up of every radio, m, shape (n, 3); applied at most every
            :data:`GEOMETRY_PERIOD_S` of link time.
        """
        if not np.array_equal(positions_m, self._pos):
            self._pos = np.array(positions_m, dtype=float, copy=True)
            self._moved = True

    def set_node(self, i: int, *, tx_power_dbm: float, cca_threshold_dbm: float, min_be: int,
                 channel: int, pan: int) -> None:
        """One radio's settings from its firmware (AT PL, CA, RN, CH, ID).

        Parameters
        ----------
        i
            Radio index, 0..n-1.
        tx_power_dbm
            Transmit power, dBm.
        cca_threshold_dbm
            Received power at or above which the channel counts as busy, dBm.
        min_be
            Initial CSMA backoff exponent (0..3).
        channel, pan
            RF channel and PAN id: radios hear each other only on the same channel.
        """
        if (self._tx_power[i], self._cca_thr[i], self._ch[i], self._pan[i]) != (
                tx_power_dbm, cca_threshold_dbm, channel, pan):
            self._tx_power[i] = tx_power_dbm
            self._cca_thr[i] = cca_threshold_dbm
            self._ch[i] = channel
            self._pan[i] = pan
            self._settings_dirty = True
            self._rows = [None] * self.n  # rows read the settings when they are built
        self._min_be[i] = min_be

    def air_time_s(self, payload_len: int) -> float:
        """Time on air of one packet, s.

        Parameters
        ----------
        payload_len
            RF payload, bytes (the firmware's overhead is added).

        Returns
        -------
        (payload + overhead) * 8 bits / 250 kbps, s.
        """
        return (payload_len + self.params.air_overhead_bytes) * 8 / RF_BITRATE_BPS

    def _refresh(self) -> None:
        if not self._settings_dirty and not (
                self._moved and self.sched.now - self._geometry_time >= GEOMETRY_PERIOD_S):
            return
        self._settings_dirty = self._moved = False
        self._geometry_time = self.sched.now
        # Rows are built from this snapshot when a radio first transmits: O(N) per sender
        # instead of O(N^2) per refresh (with N = 100 most radios are silent in any 20 ms).
        self._geo_pos = self._pos.copy()
        self._rows = [None] * self.n

    def _row(self, s: int) -> _Row:
        row = self._rows[s]
        if row is None:
            p = self._geo_pos
            d = np.sqrt(((p[s][None, :] - p) ** 2).sum(axis=-1))
            d0 = self.params.reference_distance_m
            loss = self.params.reference_loss_db + 10.0 * self.params.path_loss_exponent * np.log10(
                np.maximum(d, d0) / d0)
            rssi = self._tx_power[s] - loss
            same_ch = self._ch == self._ch[s]
            same_ch[s] = False
            in_range = (d <= self.params.range_m) & same_ch
            reach = in_range & (rssi >= self.params.sensitivity_dbm)
            cca = in_range & (rssi >= self._cca_thr)
            member = same_ch & (self._pan == self._pan[s])
            row = self._rows[s] = _Row(rssi, reach, cca, member, same_ch)
        return row

    # -- requests ------------------------------------------------------------------------------
    def submit(self, req: RfRequest) -> None:
        """A request the radio's firmware accepted at the scheduler's current time.

        Parameters
        ----------
        req
            The request, which :meth:`has_room` let in; its outcome comes later through
            ``on_complete``.
        """
        s = req.src
        self._queue[s].append(req)
        self._queued_bytes[s] += req.frame_bytes
        if self._current[s] is None:
            self._next(s)

    def has_room(self, i: int, frame_bytes: int) -> bool:
        """Whether an API frame fits in radio i's serial receive buffer now.

        Parameters
        ----------
        i
            Radio index, 0..n-1.
        frame_bytes
            The whole frame, delimiter to checksum, bytes.

        Returns
        -------
        True when the requests waiting for the air and the frame fit ``queue_limit_bytes``.
        """
        return self._queued_bytes[i] + frame_bytes <= self.params.queue_limit_bytes

    def _next(self, s: int) -> None:
        q = self._queue[s]
        if not q:
            self._current[s] = None
            return
        req = q.popleft()
        self._queued_bytes[s] -= req.frame_bytes
        self._current[s] = req
        if req.frame_bytes and self.on_room is not None:
            self.on_room(s)
        if self.params.processing_s:
            self.sched.at(self.sched.now + self.params.processing_s, self._begin, req)
        else:
            self._begin(req)

    def _begin(self, req: RfRequest) -> None:
        req.round_start = self.sched.now
        if req.slots:
            req.copy_base = self.sched.now
            self._slot_copy(req)
        else:
            self._start_attempt(req)

    def _slot_copy(self, req: RfRequest) -> None:
        """Copy number req.sent of a DigiMesh broadcast, in a random one of its NN slots."""
        frame = req.slots * BROADCAST_SLOT_S
        t = req.copy_base + req.sent * frame + self.rng.randrange(req.slots) * BROADCAST_SLOT_S
        self.sched.at(t, self._start_attempt, req)

    def relay(self, heard: RfRequest, r: int, copies: int, slots: int) -> None:
        """Radio r relays a broadcast it heard first from `heard` (one hop fewer left).

        Parameters
        ----------
        heard
            The broadcast as radio r received it.
        r
            The relaying radio's index.
        copies
            Copies to send (MT + 1).
        slots
            Random delay slots per copy (NN).
        """
        origin = heard.origin or heard
        req = RfRequest(r, None, ack=False, payload_len=heard.payload_len, frame_bytes=0,
                        copies=copies, handle=heard.handle, slots=slots, hops=heard.hops - 1)
        req.origin = origin
        req.got = origin.got  # one packet: whoever has it drops the relay as a duplicate
        origin.got.add(origin.src)
        self._enqueue(req)

    def _enqueue(self, req: RfRequest) -> None:
        """A packet the firmware makes itself (network ACK, relay): no serial buffer."""
        self._queue[req.src].append(req)
        if self._current[req.src] is None:
            self._next(req.src)

    def _start_attempt(self, req: RfRequest) -> None:
        req.nb = 0
        req.be = self._min_be[req.src]
        self._backoff(req)

    def _backoff(self, req: RfRequest) -> None:
        slots = self.rng.randrange(1 << req.be) if req.be else 0
        self.sched.at(self.sched.now + slots * UNIT_BACKOFF_S + CCA_S, self._cca_done, req)

    def _cca_done(self, req: RfRequest) -> None:
        s = req.src
        self._refresh()
        for o in self._active:
            if o.src != s and self._row(o.src).cca[s]:
                break
        else:
            self.sched.at(self.sched.now + TURNAROUND_S, self._tx_start, req)
            return
        req.nb += 1
        if req.nb <= MAX_CSMA_BACKOFFS:
            req.be = min(req.be + 1, MAX_BE)
            self._backoff(req)
            return
        self.stats[s].cca_failures += 1
        if req.dest is None:
            self._after_broadcast_copy(req)
        else:
            self._finish(req, CCA_FAILURE)

    def _tx_start(self, req: RfRequest) -> None:
        now = self.sched.now
        air = self.air_time_s(req.payload_len)
        req.attempts += 1
        req.tries += 1
        tx = _Tx(req.src, now, now + air, req, False, req.attempts)
        self._register(tx)
        st = self.stats[req.src]
        st.rf_frames += 1
        st.airtime_s += air
        if req.attempts > 1 and req.dest is not None:
            st.retries += 1
        self.sched.at(tx.end, self._tx_end, tx)

    def _register(self, tx: _Tx) -> None:
        for o in self._active:
            o.overlaps.append(tx)
            tx.overlaps.append(o)
        self._active.append(tx)

    def _lost_cause(self, tx: _Tx, r: int) -> int:
        """0 = received; otherwise 1 collision, 2 loss draw."""
        if tx.overlaps:
            for o in tx.overlaps:
                if o.src == r or self._row(o.src).reach[r]:
                    return 1
        p = self.params.loss_probability
        if p and self.rng.random() < p:
            return 2
        return 0

    def _collided(self, tx: _Tx) -> list[bool] | None:
        """Per radio, whether an overlapping transmission spoils `tx` there (it reaches the
        radio, or is the radio's own); None with no overlap. The same rule as
        :meth:`_lost_cause`, for every receiver at once."""
        if not tx.overlaps:
            return None
        mask = np.zeros(self.n, dtype=bool)
        for o in tx.overlaps:
            mask |= self._row(o.src).reach_mask
            mask[o.src] = True
        return mask.tolist()

    def _tx_end(self, tx: _Tx) -> None:
        self._active.remove(tx)
        self._refresh()
        if tx.is_ack:
            self._ack_end(tx)
            return
        req = tx.req
        s = req.src
        st = self.stats[s]
        row = self._row(s)
        if req.dest is None:
            if req.pan_broadcast:
                members, targets = row.members_any_pan, row.targets_any_pan
            else:
                members, targets = row.members, row.targets
            st.lost_range += len(members) - len(targets)
            rssi = row.rssi
            got = req.got
            receivers: list[int] = []
            levels: list[float] = []
            collided = self._collided(tx)
            p = self.params.loss_probability
            rng = self.rng
            for r in targets:  # in order: the loss draws come in the same sequence as ever
                if r in got:
                    continue
                if collided is not None and collided[r]:
                    st.lost_collision += 1
                elif p and rng.random() < p:
                    st.lost_loss += 1
                else:
                    got.add(r)
                    receivers.append(r)
                    levels.append(rssi[r])
            if receivers:
                self.on_receive(req, receivers, levels)
            self._after_broadcast_copy(req)
            return
        d = req.dest
        if d != NOBODY and (req.pan_broadcast or row.member[d]):
            if not row.reach[d]:
                st.lost_range += 1
            else:
                cause = self._lost_cause(tx, d)
                if cause == 0:
                    if d in req.got:
                        self.stats[d].duplicates += 1
                    else:
                        req.got.add(d)
                        if req.answers is None:  # a network ACK stays in the firmware
                            self.on_receive(req, [d], [row.rssi[d]])
                    if req.ack:
                        self.sched.at(self.sched.now + TURNAROUND_S, self._ack_start,
                                      (req, tx.attempt))
                elif cause == 1:
                    st.lost_collision += 1
                else:
                    st.lost_loss += 1
        if req.ack:
            self.sched.at(tx.end + ACK_WAIT_S, self._ack_timeout, (req, tx.attempt))
        else:
            self._finish(req, OK)

    def _after_broadcast_copy(self, req: RfRequest) -> None:
        req.sent += 1
        if req.sent < req.copies:
            if req.slots:
                self._slot_copy(req)
            else:
                self._start_attempt(req)
        else:
            # OK once any copy went out, even if nobody heard it (broadcasts are not
            # acknowledged); CCA failure only when no copy got on air
            self._finish(req, OK if req.attempts else CCA_FAILURE)

    def _ack_start(self, arg: tuple[RfRequest, int]) -> None:
        req, attempt = arg
        d = req.dest
        assert d is not None
        now = self.sched.now
        tx = _Tx(d, now, now + self._ack_air_s, req, True, attempt)
        self._register(tx)
        self.stats[d].rf_acks += 1
        self.sched.at(tx.end, self._tx_end, tx)

    def _ack_end(self, tx: _Tx) -> None:
        req = tx.req
        if req.done or req.acked or tx.attempt != req.attempts:
            return
        if self._row(tx.src).reach[req.src] and self._lost_cause(tx, req.src) == 0:
            req.acked = True
            if req.net_retries is not None:
                self._network_ack(req)
            else:
                self._finish(req, OK)

    def _network_ack(self, req: RfRequest) -> None:
        """The destination answers a delivered DigiMesh unicast with a network ACK."""
        d = req.dest
        assert d is not None and d >= 0
        ack = RfRequest(d, req.src, ack=True, payload_len=NETWORK_ACK_PAYLOAD_BYTES,
                        frame_bytes=0)
        ack.answers = req
        self._enqueue(ack)

    def _network_ack_done(self, req: RfRequest, ok: bool) -> None:
        if req.done:
            return
        if ok:
            self._finish(req, OK)
            return
        assert req.net_retries is not None
        if req.net_tries < req.net_retries:
            req.net_tries += 1
            req.tries = 0
            req.acked = False
            self._begin(req)
            return
        self.stats[req.src].no_ack += 1
        self._finish(req, NO_ACK)

    def _ack_timeout(self, arg: tuple[RfRequest, int]) -> None:
        req, attempt = arg
        if req.done or req.acked or attempt != req.attempts:
            return
        if req.tries <= self.params.mac_retries:
            self._start_attempt(req)
        elif req.round + 1 < req.rounds:
            req.round += 1
            req.tries = 0
            t = max(self.sched.now, req.round_start + APP_RETRY_WAIT_S)
            t += self.rng.random() * APP_RETRY_JITTER_S
            req.round_start = t
            self.sched.at(t, self._start_attempt, req)
        else:
            self.stats[req.src].no_ack += 1
            self._finish(req, NO_ACK)

    def _finish(self, req: RfRequest, outcome: int) -> None:
        req.done = True
        s = req.src
        d = req.dest
        self._refresh()
        if req.answers is not None or req.origin is not None:
            # the firmware's own packet: nothing to tell the host
            self._next(s)
            if req.answers is not None:
                self._network_ack_done(req.answers, outcome == OK)
            return
        reachable = d is not None and d != NOBODY and self._row(s).reach[d]
        self.on_complete(req, outcome, max(req.attempts - 1, 0), reachable)
        self._next(s)
