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
from dataclasses import dataclass, field
from pathlib import Path

from link.firmware import FIRMWARES, MAX_NONSTANDARD_BAUD
from wire import configfile, settings
from wire.settings import setting

# Bytes a host may be ahead of its radio (written but not yet through the serial line, or held
# back by CTS) before the emulator stops reading its port: what an OS's serial driver buffers
# for a writer before the write blocks. Not applied in lockstep, where each FEED's byte count
# is read whole.
HOST_BACKLOG_BYTES_MAX = 65536

Position = tuple[float, float, float]  # east, north, up in metres (local frame)


@dataclass(frozen=True)
class LinkConfig:
    """Everything the emulator needs besides the number of radios. Units are in the names; each
    field's unit, range and meaning are its declaration (:mod:`wire.settings`), which the
    scenario reader, the configuration file and the documents' table all read."""

    firmware: str = setting(
        "802.15.4", "XBee-PRO 802.15.4 (TX 0x00/0x01, RX 0x80/0x81 with RSSI, status 0x89) or "
        "DigiMesh (0x10 / 0x90 / 0x8B)", choices=FIRMWARES)
    api_mode: int = setting(1, "API mode; 2 escapes 0x7E 0x7D 0x11 0x13", lo=1, hi=2)
    baud: int = setting(115200, "serial rate of every radio's port (serial time is modelled)",
                        unit="baud", lo=1200, hi=MAX_NONSTANDARD_BAUD)
    range_m: float = setting(1500.0, "hard range limit", unit="m", lo=0.0, lo_open=True)
    tx_power_dbm: float = setting(18.0, "every radio's transmit power (XBee-PRO S1 at PL=4)",
                                  unit="dBm", lo=-40.0, hi=40.0)
    sensitivity_dbm: float = setting(-100.0, "weakest received power a radio decodes",
                                     unit="dBm", lo=-150.0, hi=0.0)
    path_loss_exponent: float = setting(
        2.45, "n of the log-distance path loss (the 118 dB budget ends at 1.5 km); RSSI is "
        "reported", lo=1.0, hi=6.0)
    reference_loss_db: float = setting(40.1, "path loss at `reference_distance_m`", unit="dB",
                                       lo=0.0, hi=120.0)
    reference_distance_m: float = setting(1.0, "d0 of the log-distance path loss", unit="m",
                                          lo=0.01, hi=1000.0)
    loss_probability: float = setting(0.0, "independent loss per frame and receiver", lo=0.0,
                                      hi=1.0)
    latency_s: float = setting(0.0, "extra per-frame latency", unit="s", lo=0.0, hi=60.0)
    jitter_s: float = setting(0.0, "extra per-frame latency, uniform in [0, this]", unit="s",
                              lo=0.0, hi=60.0)
    spike_rate_hz: float = setting(0.0, "latency spikes: Poisson starts per radio", unit="Hz",
                                   lo=0.0, hi=100.0)
    spike_duration_s: float = setting(
        2.0, "a latency spike's length: receptions are held until it ends", unit="s", lo=0.0,
        hi=600.0)
    mac_retries: int = setting(3, "unicast MAC retries (broadcasts are never acknowledged)",
                               lo=0, hi=15)
    cca_threshold_dbm: float = setting(-44.0, "clear-channel assessment threshold (CA)",
                                       unit="dBm", lo=-80.0, hi=-36.0)
    csma_min_be: int = setting(0, "CSMA-CA's initial back-off exponent (RN)", lo=0, hi=3)
    serial_buffer_bytes: int | None = setting(
        None, "the radio's serial buffers: 202 bytes on 802.15.4, 255 on DigiMesh", unit="bytes",
        lo=128, hi=1 << 20, default_doc="the firmware's")
    flow_control: bool = setting(
        True, "the host honours CTS: a frame that does not fit in the serial receive buffer "
        "waits; false: it is lost (docs/radio.md, \"A host that writes faster than the air\")")
    seed: int = setting(0, "channel model seed", lo=0, hi=2**63 - 1)
    sync_timeout_s: float = setting(
        1.0, "lockstep: wall time the radio network waits for an OBC's reported bytes before it "
        "counts a `sync_timeouts` and goes on", unit="s", lo=0.001, hi=600.0)
    host_jitter_s: float | None = setting(
        None, "the bytes a host writes during a frame reach its radio after a seeded random delay "
        "within this window (in lockstep: at a random instant of the frame's first half, so a "
        "burst stays in its own slot)", unit="s", lo=0.0, hi=1.0,
        default_doc="half a sim frame")
    clock_drift_ppm: float = setting(
        0.0, "tolerance of the OBCs' clocks: each one's radio schedule runs off by a seeded draw "
        "within +-this (0: on GPS time, as a slotted schedule must be)", unit="ppm", lo=0.0,
        hi=1000.0)
    feed_host: str = setting("127.0.0.1", "the address of the sim's feed (the rig sets it from "
                             "`ports:`)")
    feed_port: int | None = setting(
        None, "UDP port of the sim's feed (the rig sets it from `ports:`, `swarm link` from "
        "`--feed-port`)", lo=0, hi=65535, default_doc="no feed")
    tcp_host: str = setting("127.0.0.1", "the address the radios' TCP ports bind")
    tcp_base_port: int | None = setting(
        None, "radio n also on TCP `tcp_base_port + n - 1`, for pyserial's `socket://` (`swarm "
        "link --tcp-base`)", lo=1, hi=65535, default_doc="no TCP")
    positions_m: tuple[tuple[int, Position], ...] = setting(
        (), "`{node: [east_m, north_m, up_m]}` for radios the sim does not move (the ground "
        "station's)", unit="m", key="positions", default_doc="origin")

    def __post_init__(self) -> None:
        settings.check(self)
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
    nodes: int = field(metadata=settings.about(
        "radios: the UAVs' (1..N), then the ground station's", lo=1, hi=MAX_NODES))
    radio_dir: str  # where the radio-<n> serial ports appear
    stats_path: str | None = None  # statistics JSON; None = radio_dir/link-stats.json
    lockstep: bool = False  # the sim's feed is lockstep: no port is read before its first FEED

    @classmethod
    def from_dict(cls, data: object, source: str = "<link config>", where: str = ""
                  ) -> NetworkConfig:
        cfg = configfile.decode(cls, data, source, where)  # and the declared ranges
        at = f"{where}." if where else ""
        problem = cfg.link.check_nodes(cfg.nodes)
        if problem is not None:
            field, value, allowed = problem
            raise configfile.bad_value(source, f"{at}link.{field}", value, allowed)
        return cfg

    @classmethod
    def load(cls, path: str | Path) -> NetworkConfig:
        """Read a radio network configuration file (ConfigFileError naming the field)."""
        return configfile.read(path, KIND, cls)
