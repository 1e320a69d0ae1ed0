"""Settings of the emulated radio network (the scenario's ``link:`` section), with defaults.

Defaults describe a network of XBee-PRO 802.15.4 ("S1") radios, in the open, line of sight:

* ``tx_power_dbm`` 18: XBee-PRO S1 output power at PL=4, 60 mW (v1.xEx product manual
  90000982, specifications table).
* ``sensitivity_dbm`` -100: receiver sensitivity at 1 % packet error rate, same table.
* ``range_m`` 1500: outdoor line-of-sight range, same table (up to 1 mile) and Digi's XBee-PRO
  S1 product information (1.5 km).
* ``reference_loss_db`` 40.1: free-space path loss at ``reference_distance_m`` = 1 m on channel
  0x0C (2.410 GHz): 20 log10(4 pi f d / c).
* ``path_loss_exponent`` 2.45: chosen so that the link budget (18 dBm - (-100 dBm) = 118 dB)
  runs out at the 1.5 km range: n = (118 - 40.1) / (10 log10 1500). Free space would be 2.
* ``cca_threshold_dbm`` -44: CA default 0x2C (v1.xEx, "CA (CCA Threshold)"); energy below it does
  not hold off a transmitter, so distant radios are hidden terminals, as on real hardware.
* ``csma_min_be`` 0: RN default 0, "no delay between a request to transmit and the first
  iteration of CSMA-CA" (S2C 802.15.4 guide 90001500, "RN (Random Delay Slots)").
* ``mac_retries`` 3: the 802.15.4 MAC's three retries (90001500, "RR (XBee Retries)").
* ``serial_buffer_bytes`` (default: the firmware's): the serial buffers, 202 bytes on 802.15.4
  (the DI buffer, v1.xEx "Flow Control") and 255 on DigiMesh (see
  :data:`link.firmware.SERIAL_BUFFER_DIGIMESH`); a received packet that does not fit in the
  serial transmit buffer is dropped whole (XBee DigiMesh 2.4 manual, "Serial Transmit Buffer").
  Both directions use this size.
* ``flow_control`` true: the host honours CTS (Digi's advice for bursts larger than the DI
  buffer), so a frame that does not fit in the serial receive buffer waits in the host until
  it does, and none is lost. With false the host ignores CTS: a frame that arrives when the
  buffer has no room for it is dropped, unanswered (``di_overflow``), as the manuals say ("the
  new data will be discarded"). A pty or a TCP socket has no CTS line: the emulator holds the
  frames for the host, and stops reading a host that is more than ``HOST_BACKLOG_BYTES_MAX``
  ahead of its radio, whose writes then block (docs/radio.md, "A host that writes faster than
  the air").
* ``baud`` 115200: BD=7. The factory default is 9600 (BD=3), too slow for MAVLink telemetry, so
  XBee telemetry links are normally set faster.

What keeps real radios from colliding period after period (issue 16: without it, UAVs whose
broadcasts fell in the same 20 ms frame collided every time in lockstep):

* ``host_jitter_s`` (default: half the sim frame): the bytes a host writes during a frame reach
  its radio after a seeded random delay within this window, as an OBC's write lands wherever
  its own loop and computation put it, not on the sim's frame boundary. Half a frame keeps a
  UAV's burst (up to 10 ms of serial time and 6 ms on air for 133 bytes) inside its own slot
  of the broadcast schedule, so UAVs in different frames never meet on air, while two that
  share a frame collide at random. Seeded per radio, so lockstep runs stay bit-identical.
* ``clock_drift_ppm`` 0: the tolerance of the OBCs' clocks. Each OBC's radio schedule runs at
  a rate off by a seeded draw in +-this (the link process itself does not use it). The default
  is a schedule on GPS time (the sim clock), as a slotted schedule must be: with free-running
  clocks (20 ppm is a common crystal specification) the slots wander across frames, 40 ppm
  apart is one 20 ms frame in 500 s, and UAVs whose slots meet share a frame for minutes.
* The random back-off: the CSMA-CA of :mod:`link.channel` (RN), and on DigiMesh the random
  network delay slots (NN) before every broadcast copy.

Latency, jitter, latency spikes and random loss default to zero: the model's serial time, air
time, CSMA and retries already give the radio's own delays. A latency spike is an episode of
``spike_duration_s`` during which a radio's received packets are held and delivered, in order,
at its end; spikes start at random (Poisson, ``spike_rate_hz`` per radio).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

from link.firmware import FIRMWARES, MAX_NONSTANDARD_BAUD
from wire import configfile

# (lo, hi, unit) for every numeric field: the one place both LinkConfig and the scenario reader
# take their ranges from. None = unbounded.
LIMITS: dict[str, tuple[float | None, float | None, str]] = {
    "api_mode": (1, 2, ""),
    "baud": (1200, MAX_NONSTANDARD_BAUD, "baud"),
    "range_m": (0.0, None, "m"),
    "tx_power_dbm": (-40.0, 40.0, "dBm"),
    "sensitivity_dbm": (-150.0, 0.0, "dBm"),
    "path_loss_exponent": (1.0, 6.0, ""),
    "reference_loss_db": (0.0, 120.0, "dB"),
    "reference_distance_m": (0.01, 1000.0, "m"),
    "loss_probability": (0.0, 1.0, ""),
    "latency_s": (0.0, 60.0, "s"),
    "jitter_s": (0.0, 60.0, "s"),
    "spike_rate_hz": (0.0, 100.0, "Hz"),
    "spike_duration_s": (0.0, 600.0, "s"),
    "mac_retries": (0, 15, ""),
    "cca_threshold_dbm": (-80.0, -36.0, "dBm"),
    "csma_min_be": (0, 3, ""),
    "serial_buffer_bytes": (128, 1 << 20, "bytes"),
    "seed": (0, 2**63 - 1, ""),
    "sync_timeout_s": (0.001, 600.0, "s"),
    "host_jitter_s": (0.0, 1.0, "s"),
    "clock_drift_ppm": (0.0, 1000.0, "ppm"),
    "feed_port": (0, 65535, ""),
    "tcp_base_port": (1, 65535, ""),
}

# Bytes a host may be ahead of its radio (written but not yet through the serial line, or held
# back by CTS) before the emulator stops reading its port: what an OS's serial driver buffers
# for a writer before the write blocks. Not applied in lockstep, where each FEED's byte count
# is read whole.
HOST_BACKLOG_BYTES_MAX = 65536

Position = tuple[float, float, float]  # east, north, up in metres (local frame)


@dataclass(frozen=True)
class LinkConfig:
    """Everything the emulator needs besides the number of radios. Units are in the names."""

    firmware: str = "802.15.4"
    api_mode: int = 1
    baud: int = 115200
    range_m: float = 1500.0
    tx_power_dbm: float = 18.0
    sensitivity_dbm: float = -100.0
    path_loss_exponent: float = 2.45
    reference_loss_db: float = 40.1
    reference_distance_m: float = 1.0
    loss_probability: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    spike_rate_hz: float = 0.0
    spike_duration_s: float = 2.0
    mac_retries: int = 3
    cca_threshold_dbm: float = -44.0
    csma_min_be: int = 0
    serial_buffer_bytes: int | None = None  # None: the firmware's (Personality)
    flow_control: bool = True
    seed: int = 0
    sync_timeout_s: float = 1.0
    host_jitter_s: float | None = None  # None: half the frame period of the sim feed
    clock_drift_ppm: float = 0.0
    feed_host: str = "127.0.0.1"
    feed_port: int | None = None  # UDP port of the sim->link feed; None = no feed
    tcp_host: str = "127.0.0.1"
    tcp_base_port: int | None = None  # radio n also listens on TCP tcp_base_port + n - 1
    # static positions of nodes the feed does not move (e.g. the ground station); others start
    # at the origin
    positions_m: tuple[tuple[int, Position], ...] = ()

    def __post_init__(self) -> None:
        if self.firmware not in FIRMWARES:
            raise ValueError(f"firmware {self.firmware!r} is not one of {', '.join(FIRMWARES)}")
        for f in fields(self):
            if f.name not in LIMITS:
                continue
            value = getattr(self, f.name)
            if value is None and f.name in ("feed_port", "tcp_base_port", "host_jitter_s",
                                            "serial_buffer_bytes"):
                continue
            lo, hi, unit = LIMITS[f.name]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                    value) or (lo is not None and value < lo) or (hi is not None and value > hi):
                raise ValueError(f"{f.name} = {value!r} outside [{lo}, {hi}] {unit}".rstrip())
        if self.range_m <= 0:
            raise ValueError(f"range_m = {self.range_m!r} must be positive")
        for node, pos in self.positions_m:
            if node < 1 or len(pos) != 3 or not all(math.isfinite(x) for x in pos):
                raise ValueError(f"positions_m: bad entry {node!r}: {pos!r}")

    def position_of(self, node: int) -> Position:
        for n, pos in self.positions_m:
            if n == node:
                return pos
        return (0.0, 0.0, 0.0)

    def check_nodes(self, nodes: int) -> tuple[str, object, str] | None:
        """What does not fit a network of `nodes` radios: (field, value, what is allowed)."""
        for node, _ in self.positions_m:
            if node > nodes:
                return "positions_m", node, f"node numbers of the {nodes} radios"
        if self.tcp_base_port is not None and self.tcp_base_port + nodes - 1 > 65535:
            return ("tcp_base_port", self.tcp_base_port,
                    f"a base whose {nodes} ports end at 65535 at most")
        return None

    @property
    def byte_time_s(self) -> float:
        """Serial time of one byte: start bit, 8 data bits, stop bit."""
        return 10.0 / self.baud


MAX_NODES = 1000  # radios one network process serves
KIND = "link"  # the `process` of the radio network's configuration file


@dataclass(frozen=True)
class NetworkConfig:
    """Everything the radio network process is told: ``config/link.json`` of a run."""

    link: LinkConfig
    nodes: int  # radios: the UAVs' (1..N), then the ground station's
    radio_dir: str  # where the radio-<n> serial ports appear
    stats_path: str | None = None  # statistics JSON; None = radio_dir/link-stats.json
    lockstep: bool = False  # the sim's feed is lockstep: no port is read before its first FEED

    @classmethod
    def from_dict(cls, data: object, source: str = "<link config>", where: str = ""
                  ) -> NetworkConfig:
        cfg = configfile.decode(cls, data, source, where)
        at = f"{where}." if where else ""
        if not 1 <= cfg.nodes <= MAX_NODES:
            raise configfile.bad_value(source, f"{at}nodes", cfg.nodes, f"1..{MAX_NODES}")
        problem = cfg.link.check_nodes(cfg.nodes)
        if problem is not None:
            field, value, allowed = problem
            raise configfile.bad_value(source, f"{at}link.{field}", value, allowed)
        return cfg

    @classmethod
    def load(cls, path: str | Path) -> NetworkConfig:
        """Read a radio network configuration file (ConfigFileError naming the field)."""
        return configfile.read(path, KIND, cls)
