"""What the ground station knows of the swarm, built from the MAVLink it receives.

Pure: no sockets and no clock; every update takes the receive time as an argument, so tests
feed it messages and times and check the result. A UAV exists once its HEARTBEAT (component 1,
not a ground station) has been heard, as QGroundControl creates vehicles. Per UAV and per link
it keeps the age of the last message, the loss seen in the MAVLink sequence numbers (each OBC
numbers the packets of one link in one sequence and every ground station on that link receives
all of them, so a gap is a loss) and, on the radio, the RSSI of the last frame.

:class:`LinkLoad` is the radio budget as the ground station sees it: bytes per second on its
serial port, and the share of the 250 kbps channel taken by the frames it hears and sends
(payload plus the firmware's air overhead, :mod:`link.channel`). Frames it cannot hear
(unicasts between others, acknowledgements) are not in it, so it is a lower bound.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from obc import formation
from wire import geo, hil, modes
from wire.hil import OBC_COMPID, mavlink

LOSS_WINDOW_S = 10.0  # sequence-gap loss is counted over this window
LOAD_WINDOW_S = 5.0
STATUS_KEEP = 8
STATUS_CHARS = 50
PHI_NAME = hil.TELEMETRY_PHI_NAME.decode()
RHO_USED_NAME = hil.TELEMETRY_RHO_USED_NAME.decode()
MAX_CHUNKS = 20


def mode_name(custom_mode: int | None) -> str:
    """A HEARTBEAT custom_mode by its pursuit mode's name (:mod:`wire.modes`); '-' before any."""
    if custom_mode is None:
        return "-"
    return modes.MODE_BY_CUSTOM.get(custom_mode, str(custom_mode))


@dataclass
class LinkQuality:
    """One UAV as heard on one link."""

    last_seq: int | None = None
    last_s: float = -math.inf
    received: int = 0
    lost: int = 0
    rssi_dbm: float | None = None
    _window: deque[tuple[float, int, int]] = field(default_factory=deque)

    def heard(self, seq: int, now_s: float, rssi_dbm: float | None) -> None:
        lost = 0
        if self.last_seq is not None:
            gap = (seq - self.last_seq - 1) & 0xFF
            # A jump of more than half the sequence space is a restart or reordering, not
            # loss: counting it would report a dead link for one wrapped number.
            lost = gap if gap < 128 else 0
        self.last_seq = seq
        self.last_s = now_s
        self.received += 1
        self.lost += lost
        if rssi_dbm is not None:
            self.rssi_dbm = rssi_dbm
        self._window.append((now_s, 1, lost))
        self._trim(now_s)

    def _trim(self, now_s: float) -> None:
        while self._window and self._window[0][0] < now_s - LOSS_WINDOW_S:
            self._window.popleft()

    def counts(self, now_s: float) -> tuple[int, int]:
        """(received, lost) over the last LOSS_WINDOW_S."""
        self._trim(now_s)
        return sum(w[1] for w in self._window), sum(w[2] for w in self._window)

    def loss_fraction(self, now_s: float) -> float | None:
        """Lost / (received + lost) over the last LOSS_WINDOW_S, None with nothing heard."""
        got, lost = self.counts(now_s)
        return None if got + lost == 0 else lost / (got + lost)


class StatusChunks:
    """STATUSTEXT reassembly: MAVLink 2 sends a text longer than 50 characters as chunks of
    one non-zero id; a chunk shorter than 50 characters ends it."""

    def __init__(self) -> None:
        self._parts: dict[int, list[str]] = {}

    def add(self, msg: Any) -> str | None:
        """The whole text once complete, else None."""
        text = text_of(msg.text)
        sid = int(getattr(msg, "id", 0) or 0)
        if sid == 0:
            return text
        parts = self._parts.setdefault(sid, [])
        parts.append(text)
        if len(text) >= STATUS_CHARS and len(parts) < MAX_CHUNKS:
            return None
        del self._parts[sid]
        return "".join(parts)


@dataclass
class UavState:
    sysid: int
    first_s: float
    last_s: float = -math.inf
    mode: int | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_msl_m: float | None = None
    alt_rel_m: float | None = None
    east_m: float | None = None
    north_m: float | None = None
    heading_deg: float | None = None
    groundspeed_mps: float | None = None
    airspeed_mps: float | None = None
    position_s: float = -math.inf
    phi_deg: float | None = None
    rho_used: float | None = None
    params: dict[str, float] = field(default_factory=dict)
    param_count: int | None = None
    links: dict[str, LinkQuality] = field(default_factory=dict)
    status: deque[tuple[float, str]] = field(default_factory=lambda: deque(maxlen=STATUS_KEEP))
    status_total: int = 0  # STATUSTEXTs ever received (the deque keeps the last few)
    chunks: StatusChunks = field(default_factory=lambda: StatusChunks())

    @property
    def mode_name(self) -> str:
        return mode_name(self.mode)

    @property
    def en_m(self) -> tuple[float, float] | None:
        """(east_m, north_m), or None before the first position (both are set together)."""
        if self.east_m is None or self.north_m is None:
            return None
        return self.east_m, self.north_m

    @property
    def rho(self) -> float | None:
        return self.params.get("PUR_RHO")

    @property
    def k(self) -> float | None:
        return self.params.get("PUR_K")

    def loss_fraction(self, now_s: float) -> float | None:
        """Over every link it is heard on."""
        got = lost = 0
        for q in self.links.values():
            g, lo = q.counts(now_s)
            got += g
            lost += lo
        return None if got + lost == 0 else lost / (got + lost)

    @property
    def rssi_dbm(self) -> float | None:
        q = self.links.get("radio")
        return None if q is None else q.rssi_dbm


class LinkLoad:
    """Bytes and air time of the radio over a sliding window."""

    def __init__(self, air_overhead_bytes: int, bitrate_bps: float,
                 window_s: float = LOAD_WINDOW_S) -> None:
        self.air_overhead_bytes = air_overhead_bytes
        self.bitrate_bps = bitrate_bps
        self.window_s = window_s
        self._events: deque[tuple[float, int, float]] = deque()  # (t, serial bytes, air s)
        self._start_s: float | None = None
        self.total_serial_bytes = 0
        self.frames = 0

    def _add(self, now_s: float, serial_bytes: int, air_s: float) -> None:
        if self._start_s is None:
            self._start_s = now_s
        self._events.append((now_s, serial_bytes, air_s))
        self.total_serial_bytes += serial_bytes
        self._trim(now_s)

    def serial_in(self, now_s: float, nbytes: int) -> None:
        """Bytes read from the radio's serial port (API frames of every kind)."""
        if nbytes:
            self._add(now_s, nbytes, 0.0)

    def frame_on_air(self, now_s: float, payload_bytes: int) -> None:
        """One RF frame heard or sent, carrying `payload_bytes` of data."""
        self.frames += 1
        self._add(now_s, 0, (payload_bytes + self.air_overhead_bytes) * 8 / self.bitrate_bps)

    def _trim(self, now_s: float) -> None:
        while self._events and self._events[0][0] < now_s - self.window_s:
            self._events.popleft()

    def _span(self, now_s: float) -> float:
        if self._start_s is None:
            return self.window_s
        return max(1e-3, min(self.window_s, now_s - self._start_s))

    def bytes_per_s(self, now_s: float) -> float:
        self._trim(now_s)
        return sum(e[1] for e in self._events) / self._span(now_s)

    def occupancy(self, now_s: float) -> float:
        """Fraction of the channel's time carrying frames we heard or sent."""
        self._trim(now_s)
        return sum(e[2] for e in self._events) / self._span(now_s)


@dataclass(frozen=True)
class Geometry:
    """Where the swarm flies: the local frame's origin and the target in it."""

    home: geo.GeoOrigin | None = None  # None: the first position heard becomes the origin
    target_en_m: tuple[float, float] | None = None
    speed_mps: float | None = None  # the swarm's cruise speed, when known (else measured)


class SwarmState:
    def __init__(self, geometry: Geometry | None = None, expected: int | None = None) -> None:
        self.geometry = geometry or Geometry()
        self._home = self.geometry.home
        self.expected = expected  # swarm size, when known (run directory)
        self.uavs: dict[int, UavState] = {}

    # -- input -------------------------------------------------------------------------------
    def update(self, msg: Any, link: str, now_s: float, rssi_dbm: float | None = None) -> None:
        kind = msg.get_type()
        src = msg.get_srcSystem()
        comp = msg.get_srcComponent()
        uav = self.uavs.get(src)
        if uav is None:
            if kind != "HEARTBEAT" or comp != OBC_COMPID or msg.type == mavlink.MAV_TYPE_GCS:
                return
            uav = self.uavs[src] = UavState(src, now_s)
        if comp != OBC_COMPID:
            return
        uav.last_s = now_s
        quality = uav.links.get(link)
        if quality is None:
            quality = uav.links[link] = LinkQuality()
        quality.heard(msg.get_seq(), now_s, rssi_dbm)
        handler = getattr(self, f"_on_{kind}", None)
        if handler is not None:
            handler(uav, msg, now_s)

    def _on_HEARTBEAT(self, uav: UavState, msg: Any, now_s: float) -> None:
        uav.mode = int(msg.custom_mode)

    def _on_GLOBAL_POSITION_INT(self, uav: UavState, msg: Any, now_s: float) -> None:
        uav.lat_deg = msg.lat * 1e-7
        uav.lon_deg = msg.lon * 1e-7
        uav.alt_msl_m = msg.alt * 1e-3
        uav.alt_rel_m = msg.relative_alt * 1e-3
        if msg.hdg != 65535:
            uav.heading_deg = msg.hdg * 0.01
        uav.groundspeed_mps = math.hypot(msg.vx, msg.vy) * 0.01
        if self._home is None:
            self._home = geo.GeoOrigin(uav.lat_deg, uav.lon_deg, uav.alt_msl_m)
        north, east, _ = geo.geodetic_to_ned(self._home, uav.lat_deg, uav.lon_deg,
                                             uav.alt_msl_m)
        uav.east_m, uav.north_m = float(east), float(north)
        uav.position_s = now_s

    def _on_VFR_HUD(self, uav: UavState, msg: Any, now_s: float) -> None:
        uav.airspeed_mps = float(msg.airspeed)
        uav.groundspeed_mps = float(msg.groundspeed)
        uav.heading_deg = float(msg.heading)

    def _on_NAMED_VALUE_FLOAT(self, uav: UavState, msg: Any, now_s: float) -> None:
        name = msg.name if isinstance(msg.name, str) else msg.name.decode("ascii", "replace")
        name = name.rstrip("\x00")
        if name == PHI_NAME:
            uav.phi_deg = float(msg.value)
        elif name == RHO_USED_NAME:
            uav.rho_used = float(msg.value)

    def _on_PARAM_VALUE(self, uav: UavState, msg: Any, now_s: float) -> None:
        uav.params[param_name(msg.param_id)] = float(msg.param_value)
        uav.param_count = int(msg.param_count)

    def _on_STATUSTEXT(self, uav: UavState, msg: Any, now_s: float) -> None:
        text = uav.chunks.add(msg)
        if text is not None:
            uav.status.append((now_s, text))
            uav.status_total += 1

    # -- views -------------------------------------------------------------------------------
    def sorted(self) -> list[UavState]:
        return [self.uavs[k] for k in sorted(self.uavs)]

    @property
    def size(self) -> int:
        """The number of UAVs in the ring (the expected size, else the highest id heard)."""
        if self.expected is not None:
            return self.expected
        return max(self.uavs, default=0)

    def neighbour(self, sysid: int) -> UavState | None:
        """The UAV that `sysid` pursues: sysid + 1 (mod n)."""
        n = self.size
        return None if n < 2 else self.uavs.get(sysid % n + 1)

    def distance_to_target_m(self, uav: UavState) -> float | None:
        t = self.geometry.target_en_m
        if t is None or uav.east_m is None or uav.north_m is None:
            return None
        return math.hypot(uav.east_m - t[0], uav.north_m - t[1])

    def separation_deg(self, uav: UavState) -> float | None:
        """The angle, seen from the target, from this UAV to its neighbour (the paper's f_i)."""
        t = self.geometry.target_en_m
        nbr = self.neighbour(uav.sysid)
        if t is None or nbr is None:
            return None
        own, other = uav.en_m, nbr.en_m
        if own is None or other is None:
            return None
        a = math.atan2(own[1] - t[1], own[0] - t[0])
        b = math.atan2(other[1] - t[1], other[0] - t[0])
        return math.degrees((b - a) % (2 * math.pi))

    def neighbour_distance_m(self, uav: UavState) -> float | None:
        nbr = self.neighbour(uav.sysid)
        if nbr is None:
            return None
        own, other = uav.en_m, nbr.en_m
        if own is None or other is None:
            return None
        return math.hypot(other[0] - own[0], other[1] - own[1])

    def complete(self) -> list[UavState] | None:
        """UAVs 1..n, every one with a position, or None while one is missing."""
        n = self.size
        if n < 2:
            return None
        ring = [self.uavs.get(i) for i in range(1, n + 1)]
        placed = [u for u in ring if u is not None and u.east_m is not None]
        return placed if len(placed) == n else None

    def positions(self) -> tuple[list[float], list[float]] | None:
        """East and north (m) of UAVs 1..n, or None while :meth:`complete` is None."""
        ring = self.complete()
        if ring is None:
            return None
        east: list[float] = []
        north: list[float] = []
        for u in ring:
            en = u.en_m
            if en is None:  # not after complete(): east and north are set together
                return None
            east.append(en[0])
            north.append(en[1])
        return east, north

    def measured(self) -> formation.Measured | None:
        """The formation as it is now (separations, radii, winding number)."""
        positions = self.positions()
        t = self.geometry.target_en_m
        if positions is None or t is None:
            return None
        return formation.measure(positions[0], positions[1], t)

    def speed_mps(self) -> float | None:
        """The cruise speed: the scenario's, else the mean measured ground speed."""
        if self.geometry.speed_mps is not None:
            return self.geometry.speed_mps
        speeds = [u.groundspeed_mps for u in self.uavs.values() if u.groundspeed_mps]
        return sum(speeds) / len(speeds) if speeds else None

    def gains(self) -> tuple[list[float], float] | None:
        """(rho of UAVs 1..n, the common k), or None when unknown or the k differ."""
        n = self.size
        if n < 2:
            return None
        rho: list[float] = []
        k: list[float] = []
        for u in (self.uavs.get(i) for i in range(1, n + 1)):
            if u is None or u.rho is None or u.k is None:
                return None
            rho.append(u.rho)
            k.append(u.k)
        ks = {round(x, 6) for x in k}
        if len(ks) != 1:
            return None
        return rho, k[0]

    def predicted(self, d: int | None = None) -> formation.Equilibrium | None:
        """The paper's equilibrium for the gains in force (winding number: measured)."""
        gains = self.gains()
        speed = self.speed_mps()
        if gains is None or speed is None:
            return None
        if d is None:
            m = self.measured()
            d = None if m is None else int(m.d)
        rho, k = gains
        if d is None or not 1 <= d <= len(rho) - 1:
            return None
        eq = formation.equilibrium(rho, d, speed, k)
        return eq if eq.feasible else None


def param_name(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return str(raw).split("\x00", 1)[0]


def text_of(raw: object) -> str:
    return param_name(raw)
