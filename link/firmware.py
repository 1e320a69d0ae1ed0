"""What one emulated radio's firmware does with the frames its host writes.

Two personalities, chosen per network:

* ``802.15.4``: XBee-PRO 802.15.4 ("Series 1"). Requests TX64 0x00 / TX16 0x01, receive
  RX64 0x80 / RX16 0x81 (with RSSI), transmit status 0x89. Sources: XBee/XBee-PRO RF Modules
  802.15.4 v1.xEx product manual (Digi 90000982), "API Operation"; XBee/XBee-PRO S2C 802.15.4
  RF Module User Guide (Digi 90001500), "Frame descriptions".
* ``digimesh``: XBee-PRO DigiMesh 2.4. Transmit request 0x10, receive packet 0x90, transmit
  status 0x8B with delivery and discovery status. Sources: XBee/XBee-PRO DigiMesh 2.4 user
  guide (Digi 90000991) and XBee 3 DigiMesh 2.4 user guide (Digi 90002277), "Frame descriptions"
  and "Maximum payload".

Both answer local AT commands (0x08, and 0x09 queued until AC or the next 0x08) with 0x88 and the
real status codes (0 OK, 1 ERROR, 2 invalid command, 3 invalid parameter). Pure: the radio's
state is its AT parameters; the RF side (who hears what, when) is :mod:`link.channel`.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from link import frames as F

FIRMWARE_802 = "802.15.4"
FIRMWARE_DIGIMESH = "digimesh"
FIRMWARES = (FIRMWARE_802, FIRMWARE_DIGIMESH)

# 64-bit addresses: Digi's OUI-based upper half (every XBee's SH is 0x0013A200) and a lower half
# derived from the node number, so radio n is 0013A200 4000000n (hex) in every run.
SERIAL_HIGH = 0x0013A200
SERIAL_LOW_BASE = 0x40000000


def address64(node: int) -> int:
    return (SERIAL_HIGH << 32) | (SERIAL_LOW_BASE + node)


# AT command status (0x88 byte 7), all firmwares.
AT_OK = 0
AT_ERROR = 1
AT_INVALID_COMMAND = 2
AT_INVALID_PARAMETER = 3

# 0x89 TX status (802.15.4). S2C 802.15.4 guide, "TX Status frame - 0x89": 0x74 "the payload in
# the frame was larger than allowed". (The older v1.xEx manual lists only 0..3 and does not say
# what an oversize request does; we follow the later 802.15.4 firmware.)
ST802_SUCCESS = 0x00
ST802_NO_ACK = 0x01
ST802_CCA_FAILURE = 0x02
ST802_PURGED = 0x03
ST802_PAYLOAD_TOO_LARGE = 0x74

# 0x8B delivery status (DigiMesh). 90002277 "Transmit Status frame - 0x8B" and "Maximum payload".
DM_SUCCESS = 0x00
DM_MAC_ACK_FAILURE = 0x01
DM_CCA_FAILURE = 0x02
DM_NETWORK_ACK_FAILURE = 0x21
DM_ROUTE_NOT_FOUND = 0x25
DM_PAYLOAD_TOO_LARGE = 0x74
DM_DISCOVERY_NONE = 0x00
DM_DISCOVERY_ROUTE = 0x02

STATUS_NAMES = {
    FIRMWARE_802: {0x00: "success", 0x01: "no ACK received", 0x02: "CCA failure",
                   0x03: "purged", 0x74: "payload too large"},
    FIRMWARE_DIGIMESH: {0x00: "success", 0x01: "MAC ACK failure", 0x02: "CCA failure",
                        0x21: "network ACK failure", 0x25: "route not found",
                        0x74: "data payload too large"},
}

MODEM_WATCHDOG_RESET = 0x01

# TX options.
OPT_DISABLE_ACK = 0x01
OPT_BROADCAST_PAN = 0x04  # 802.15.4 only
# RX options. 802.15.4: bit 1 address broadcast, bit 2 PAN broadcast. DigiMesh: 0x01 packet
# acknowledged, 0x02 broadcast, bits 6-7 delivery method (0xC0 = DigiMesh).
RXOPT_802_BROADCAST = 0x02
RXOPT_802_PAN_BROADCAST = 0x04
RXOPT_DM_ACKED = 0x01
RXOPT_DM_BROADCAST = 0x02
RXOPT_DM_DIGIMESH = 0xC0

# XBee-PRO S1 power levels PL 0..4 = 10, 12, 14, 16, 18 dBm (v1.xEx manual, "PL (Power Level)").
PL_STEP_DB = 2.0
PL_MAX = 4

STANDARD_BAUDS = (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200)  # BD 0..7
MAX_NONSTANDARD_BAUD = 250000  # v1.xEx: BD 0x80..0x3D090 sets a non-standard rate


@dataclass(frozen=True)
class Personality:
    """The constants that tell one firmware family from the other."""

    name: str
    hardware_version: int  # HV: 0x18xx is XBee-PRO (XBP24 "S1") hardware in digi-xbee's table
    firmware_version: int  # VR: digi-xbee calls hw 0x17/0x18 with a 4-digit VR 8xxx DigiMesh
    max_payload: int  # NP, bytes of RF data per frame
    tx_types: frozenset[int]
    status_type: int  # 0x89 or 0x8B
    # Bytes on air besides the payload: PHY (4 preamble + 1 SFD + 1 length) + MAC/NWK/APP
    # headers + 2 FCS. 802.15.4: a 100-byte payload fills the 127-byte PSDU (133 bytes with PHY,
    # 4.256 ms at 250 kbps). DigiMesh: "125 bytes ... remaining space is 73 bytes for payload"
    # (90002277, "Maximum payload"), i.e. 52 header bytes.
    air_overhead_bytes: int
    # The serial receive buffer (the frames waiting for the air), and the serial transmit
    # buffer, bytes: see SERIAL_BUFFER_802 and SERIAL_BUFFER_DIGIMESH.
    serial_buffer_bytes: int
    default_pan_id: int
    max_pan_id: int
    default_my16: int  # MY default: 0xFFFE = 16-bit addressing off (64-bit sources)
    # Broadcast retransmissions: DigiMesh sends every broadcast MT+1 times (MT default 3).
    default_mt: int | None
    # The firmware's own work per RF packet it sends (data or network ACK), between taking the
    # packet from its queue and the CSMA-CA: see DIGIMESH_PROCESSING_S.
    processing_s: float = 0.0
    # DigiMesh unicasts wait for the destination's network ACK (an RF frame of its own, with
    # the mesh header) and are sent again up to MR times without one.
    network_ack: bool = False


# The mesh firmware's per-packet processing, from Digi's one published throughput figure:
# "1 hop, encryption disabled: 27.0 kb/s", 100 000 bytes at 115200 baud (XBee/XBee-PRO
# DigiMesh 2.4 user guide 90000991, "DigiMesh throughput"), i.e. 73 * 8 / 27 000 = 21.63 ms per
# full (73-byte) packet. What the model puts on air per packet (CSMA, 133-byte data frame, MAC
# ACK, 64-byte network ACK frame, its MAC ACK) is 8.03 ms; the rest, 13.6 ms, is processing,
# half at the sender before the data and half at the destination before the network ACK.
# tests/test_link_throughput.py checks the figure and the other sizes against this budget.
DIGIMESH_PROCESSING_S = 6.80e-3
# Serial buffers. 802.15.4: "DI buffer size (202 bytes)"; CTS is de-asserted 17 bytes before it
# is full and re-asserted with 34 bytes free (v1.xEx manual 90000982, "Flow Control").
# DigiMesh: CTS is de-asserted at FT bytes in the serial receive buffer (default 0xBE = 190) and
# re-asserted below FT - 16; FT goes up to 0xEE (90000991, "FT (Flow Control Threshold)"). The
# guide states no size; Digi's guides that do keep 17 bytes above the highest FT (XBee-PRO 900HP:
# "DI buffer size minus 0x11"; XBee Wi-Fi: 2100 bytes, FT at most 2083), so 0xEE + 17 = 255.
# Frames are the model's unit: one that fits whole enters; with the host honouring CTS (it
# stops within the 17 bytes of headroom) the rest of a frame that does not fit waits in the
# host, and without it the frame is lost (the firmware discards a frame with bytes missing).
SERIAL_BUFFER_802 = 202
SERIAL_BUFFER_DIGIMESH = 0xEE + 17
DEFAULT_NN = 3  # NN (Network Delay Slots) default
DEFAULT_NH = 7  # NH (Network Hops) default: a TX request's broadcast radius 0 means NH
DEFAULT_MR = 1  # MR (Mesh Unicast Retries) default


PERSONALITIES: dict[str, Personality] = {
    FIRMWARE_802: Personality(
        name=FIRMWARE_802, hardware_version=0x1842, firmware_version=0x10EF, max_payload=100,
        tx_types=frozenset((F.TX64, F.TX16)), status_type=F.TX_STATUS_802,
        air_overhead_bytes=33, serial_buffer_bytes=SERIAL_BUFFER_802, default_pan_id=0x3332,
        max_pan_id=0xFFFF,
        default_my16=0xFFFE, default_mt=None,
    ),
    FIRMWARE_DIGIMESH: Personality(
        name=FIRMWARE_DIGIMESH, hardware_version=0x1842, firmware_version=0x8075,
        max_payload=73, tx_types=frozenset((F.TX_REQUEST,)), status_type=F.TX_STATUS,
        air_overhead_bytes=60, serial_buffer_bytes=SERIAL_BUFFER_DIGIMESH,
        default_pan_id=0x7FFF, max_pan_id=0x7FFF,
        default_my16=0xFFFE, default_mt=3, processing_s=DIGIMESH_PROCESSING_S,
        network_ack=True,
    ),
}


def personality(name: str) -> Personality:
    try:
        return PERSONALITIES[name]
    except KeyError:
        raise ValueError(f"firmware {name!r} is not one of {', '.join(FIRMWARES)}") from None


@dataclass(slots=True)
class TxRequest:
    """A transmit request the firmware accepted, for the RF channel to carry."""

    frame_id: int
    payload: bytes
    broadcast: bool
    dest64: int | None  # None when addressed by 16-bit address
    dest16: int | None
    ack: bool  # unicast with MAC acknowledgement and retries
    pan_broadcast: bool
    frame_bytes: int  # size of the API frame (what it occupies in the serial receive buffer)
    radius: int = 0  # DigiMesh broadcast radius in hops (0 = NH)


@dataclass(frozen=True)
class _Param:
    width: int  # bytes in a query response
    lo: int
    hi: int
    writable: bool = True


_CHANNELS_PRO = (0x0C, 0x17)  # XBee-PRO S1: CH 0x0C..0x17 (v1.xEx, "CH (Channel)")


def _param_table(p: Personality) -> dict[str, _Param]:
    table = {
        "AP": _Param(1, 1, 2),  # 0 (transparent) is not emulated: refused as invalid parameter
        "HV": _Param(2, 0, 0xFFFF, writable=False),
        "VR": _Param(2, 0, 0xFFFF, writable=False),
        "SH": _Param(4, 0, 0xFFFFFFFF, writable=False),
        "SL": _Param(4, 0, 0xFFFFFFFF, writable=False),
        "NP": _Param(2, 0, 0xFFFF, writable=False),
        "DB": _Param(1, 0, 0xFF, writable=False),
        "CE": _Param(1, 0, 1 if p.name == FIRMWARE_802 else 0),
        "ID": _Param(2, 0, p.max_pan_id),
        "CH": _Param(1, *_CHANNELS_PRO),
        "BD": _Param(4, 0, MAX_NONSTANDARD_BAUD),
        "DH": _Param(4, 0, 0xFFFFFFFF),
        "DL": _Param(4, 0, 0xFFFFFFFF),
        "PL": _Param(1, 0, PL_MAX),
        "CA": _Param(1, 0x24, 0x50),  # CCA threshold, -dBm
        "RN": _Param(1, 0, 3),
        "EC": _Param(2, 0, 0xFFFF),
        "EA": _Param(2, 0, 0xFFFF),
    }
    if p.name == FIRMWARE_802:
        table["MY"] = _Param(2, 0, 0xFFFF)
        table["RR"] = _Param(1, 0, 6)
        table["MM"] = _Param(1, 0, 3)
    else:
        table["MT"] = _Param(1, 0, 0x0F)
        table["NH"] = _Param(1, 1, 0x20)
        table["NN"] = _Param(1, 1, 0x0A)
        table["MR"] = _Param(1, 0, 7)
        table["TO"] = _Param(1, 0, 0xFF)
    return table


_EXECUTE = ("AC", "WR", "RE", "FR")
NI_MAX_CHARS = 20


@dataclass
class RadioSettings:
    """Factory settings of one radio (what RE restores)."""

    node: int
    api_mode: int
    baud: int
    node_id: str
    csma_min_be: int
    cca_threshold_dbm: float
    tx_power_dbm: float  # at PL=4


@dataclass
class FirmwareCounters:
    at_commands: int = 0
    at_errors: int = 0
    unsupported_frames: int = 0  # frame types this firmware does not accept
    malformed_frames: int = 0  # known type, too short
    oversize_payloads: int = 0  # payload above NP: status 0x74


@dataclass
class HandleResult:
    replies: list[bytes] = field(default_factory=list)  # frame data to send back at once
    request: TxRequest | None = None
    changed: bool = False  # an AT command changed a setting the RF model or port uses


class RadioFirmware:
    """The AT parameter state of one radio and its handling of host frames."""

    def __init__(self, p: Personality, settings: RadioSettings) -> None:
        self.p = p
        self.settings = settings
        self.address64 = address64(settings.node)
        self._table = _param_table(p)
        self.counters = FirmwareCounters()
        self.last_rssi_byte = 0
        self.ec = 0  # CCA failures (EC)
        self.ea = 0  # ACK failures (EA)
        self._queued: list[tuple[str, bytes]] = []
        self.values = self._defaults()
        self.saved = dict(self.values)
        self.node_id = settings.node_id
        self.saved_node_id = self.node_id

    # -- parameters ----------------------------------------------------------------------------
    def _defaults(self) -> dict[str, int]:
        s = self.settings
        baud = s.baud
        bd = STANDARD_BAUDS.index(baud) if baud in STANDARD_BAUDS else baud
        values = {
            "AP": s.api_mode, "CE": 0, "ID": self.p.default_pan_id, "CH": 0x0C, "BD": bd,
            "DH": 0, "DL": 0, "PL": PL_MAX, "CA": int(round(-s.cca_threshold_dbm)),
            "RN": s.csma_min_be,
        }
        if self.p.name == FIRMWARE_802:
            values.update(MY=self.p.default_my16, RR=0, MM=0)
        else:
            values.update(MT=self.p.default_mt or 0, NH=DEFAULT_NH, NN=DEFAULT_NN, MR=DEFAULT_MR,
                          TO=0xC0)
        return values

    @property
    def api_mode(self) -> int:
        return self.values["AP"]

    @property
    def channel(self) -> int:
        return self.values["CH"]

    @property
    def pan_id(self) -> int:
        return self.values["ID"]

    @property
    def my16(self) -> int:
        return self.values.get("MY", F.UNKNOWN16)

    @property
    def baud(self) -> int:
        bd = self.values["BD"]
        return STANDARD_BAUDS[bd] if bd < len(STANDARD_BAUDS) else bd

    @property
    def tx_power_dbm(self) -> float:
        return self.settings.tx_power_dbm - PL_STEP_DB * (PL_MAX - self.values["PL"])

    @property
    def cca_threshold_dbm(self) -> float:
        return -float(self.values["CA"])

    @property
    def csma_min_be(self) -> int:
        return self.values["RN"]

    @property
    def broadcast_copies(self) -> int:
        """RF transmissions per broadcast request."""
        if self.p.name == FIRMWARE_802:
            rr = self.values["RR"]
            return 1 if rr == 0 else rr + 2  # S2C 802.15.4 guide, "RR (XBee Retries)"
        return self.values["MT"] + 1

    @property
    def unicast_rounds(self) -> int:
        """Rounds of MAC attempts per unicast (RR application retries, 802.15.4 only)."""
        return self.values["RR"] + 1 if self.p.name == FIRMWARE_802 else 1

    @property
    def broadcast_slots(self) -> int:
        """Random delay slots (NN) before each broadcast copy; 0 = none (802.15.4)."""
        return 0 if self.p.name == FIRMWARE_802 else self.values["NN"]

    @property
    def network_retries(self) -> int | None:
        """MR: network-layer retries of a unicast; None = no network ACK (802.15.4)."""
        return self.values["MR"] if self.p.network_ack else None

    def broadcast_hops(self, radius: int) -> int:
        """Hops a broadcast may travel: its radius, 0 meaning NH; 1 on 802.15.4 (no mesh)."""
        if self.p.name == FIRMWARE_802:
            return 1
        return radius if radius else self.values["NH"]

    @property
    def mac_acks(self) -> bool:
        # MM 1 and 3 are the no-ACK MAC modes (S2C 802.15.4 guide, "MM (MAC Mode)")
        return self.values.get("MM", 0) not in (1, 3)

    def _read(self, cmd: str) -> bytes | None:
        if cmd == "NI":
            return self.node_id.encode("ascii")
        value: int
        if cmd == "HV":
            value = self.p.hardware_version
        elif cmd == "VR":
            value = self.p.firmware_version
        elif cmd == "SH":
            value = self.address64 >> 32
        elif cmd == "SL":
            value = self.address64 & 0xFFFFFFFF
        elif cmd == "NP":
            value = self.p.max_payload
        elif cmd == "DB":
            value = self.last_rssi_byte
        elif cmd == "EC":
            value = self.ec & 0xFFFF
        elif cmd == "EA":
            value = self.ea & 0xFFFF
        elif cmd in self.values:
            value = self.values[cmd]
        else:
            return None
        return value.to_bytes(self._table[cmd].width, "big")

    def _write(self, cmd: str, param: bytes) -> int:
        if cmd == "NI":
            try:
                text = param.decode("ascii")
            except UnicodeDecodeError:
                return AT_INVALID_PARAMETER
            if len(text) > NI_MAX_CHARS or not text.isprintable():
                return AT_INVALID_PARAMETER
            self.node_id = text
            return AT_OK
        spec = self._table[cmd]
        if not spec.writable:
            return AT_ERROR
        if len(param) > max(spec.width, 4):
            return AT_INVALID_PARAMETER
        value = int.from_bytes(param, "big")
        if not spec.lo <= value <= spec.hi:
            return AT_INVALID_PARAMETER
        if cmd == "BD" and len(STANDARD_BAUDS) <= value < STANDARD_BAUDS[0]:
            return AT_INVALID_PARAMETER
        if cmd == "EC":
            self.ec = value
        elif cmd == "EA":
            self.ea = value
        else:
            self.values[cmd] = value
        return AT_OK

    def _execute(self, cmd: str, out: list[bytes]) -> None:
        if cmd == "WR":
            self.saved = dict(self.values)
            self.saved_node_id = self.node_id
        elif cmd == "RE":
            self.values = self._defaults()
            self.node_id = self.settings.node_id
        elif cmd == "FR":
            # software reset: unsaved changes are lost; the radio announces the reset
            self.values = dict(self.saved)
            self.node_id = self.saved_node_id
            out.append(F.build_modem_status(MODEM_WATCHDOG_RESET))

    def _at(self, frame_id: int, cmd_raw: bytes, param: bytes, queue: bool, res: HandleResult,
            ) -> None:
        self.counters.at_commands += 1
        cmd = cmd_raw.decode("ascii", "replace").upper()
        status = AT_OK
        value = b""
        tail: list[bytes] = []
        if cmd in _EXECUTE:
            if param:
                status = AT_INVALID_PARAMETER
            else:
                if cmd == "AC":
                    self._apply_queue()
                self._execute(cmd, tail)
                res.changed = True
        elif cmd != "NI" and cmd not in self._table:
            status = AT_INVALID_COMMAND
        elif not param:
            if not queue:
                self._apply_queue()
                res.changed = True
            value = self._read(cmd) or b""
        elif queue:
            # validate now, apply on AC or the next immediate AT command
            status = self._check_write(cmd, param)
            if status == AT_OK:
                self._queued.append((cmd, param))
        else:
            self._apply_queue()
            status = self._write(cmd, param)
            res.changed = True
        if status != AT_OK:
            self.counters.at_errors += 1
        if frame_id:
            res.replies.append(F.build_at_response(frame_id, cmd_raw, status, value))
        res.replies.extend(tail)

    def _check_write(self, cmd: str, param: bytes) -> int:
        saved = (dict(self.values), self.node_id, self.ec, self.ea)
        status = self._write(cmd, param)
        self.values, self.node_id, self.ec, self.ea = saved
        return status

    def _apply_queue(self) -> None:
        for cmd, param in self._queued:
            self._write(cmd, param)
        self._queued.clear()

    # -- frames from the host --------------------------------------------------------------------
    def handle(self, data: bytes) -> HandleResult:
        """React to one valid frame (frame data, type byte first) from the host."""
        res = HandleResult()
        kind = data[0]
        if kind in (F.AT_COMMAND, F.AT_COMMAND_QUEUE):
            if len(data) < 4:
                self.counters.malformed_frames += 1
                return res
            self._at(data[1], data[2:4], data[4:], kind == F.AT_COMMAND_QUEUE, res)
            return res
        if kind not in self.p.tx_types:
            self.counters.unsupported_frames += 1
            return res
        decoded = _DECODERS[kind](data)
        if decoded is None:
            self.counters.malformed_frames += 1
            return res
        frame_id, dest64, dest16, options, payload, radius = decoded
        if len(payload) > self.p.max_payload:
            self.counters.oversize_payloads += 1
            if frame_id:
                res.replies.append(self.status_frame(
                    frame_id, ST802_PAYLOAD_TOO_LARGE if self.p.name == FIRMWARE_802
                    else DM_PAYLOAD_TOO_LARGE))
            return res
        broadcast = dest64 == F.BROADCAST64 if dest16 is None else dest16 == F.BROADCAST16
        ack = not broadcast and not (options & OPT_DISABLE_ACK) and self.mac_acks
        res.request = TxRequest(
            frame_id=frame_id, payload=payload, broadcast=broadcast,
            dest64=None if dest16 is not None else dest64, dest16=dest16, ack=ack,
            pan_broadcast=self.p.name == FIRMWARE_802 and bool(options & OPT_BROADCAST_PAN),
            frame_bytes=len(data) + F.FRAME_OVERHEAD_BYTES, radius=radius,
        )
        return res

    # -- frames to the host ----------------------------------------------------------------------
    def status_frame(self, frame_id: int, status: int, retries: int = 0, discovery: int = 0,
                     ) -> bytes:
        if self.p.status_type == F.TX_STATUS_802:
            return F.build_tx_status_802(frame_id, status)
        return F.build_tx_status(frame_id, status, retries=retries, discovery=discovery)

    def rx_frame(self, source: RadioFirmware, payload: bytes, rssi_byte: int, broadcast: bool,
                 pan_broadcast: bool) -> bytes:
        """The receive frame this radio emits for `payload` heard from `source`."""
        if self.p.name == FIRMWARE_802:
            opts = (RXOPT_802_BROADCAST if broadcast else 0) | (
                RXOPT_802_PAN_BROADCAST if pan_broadcast else 0)
            my = source.my16
            if my < F.UNKNOWN16:  # the source has a 16-bit address: RX16
                return F.build_rx16(my, rssi_byte, opts, payload)
            return F.build_rx64(source.address64, rssi_byte, opts, payload)
        opts = RXOPT_DM_DIGIMESH | (RXOPT_DM_BROADCAST if broadcast else RXOPT_DM_ACKED)
        return F.build_rx_packet(source.address64, opts, payload)


_Decoded = tuple[int, int, int | None, int, bytes, int]  # id, dest64, dest16, opts, data, radius


def _decode_tx64(d: bytes) -> _Decoded | None:
    if len(d) < 11:
        return None
    _, fid, dest, opts = struct.unpack_from(">BBQB", d)
    return fid, dest, None, opts, d[11:], 0


def _decode_tx16(d: bytes) -> _Decoded | None:
    if len(d) < 5:
        return None
    _, fid, dest16, opts = struct.unpack_from(">BBHB", d)
    return fid, 0, dest16, opts, d[5:], 0


def _decode_tx_request(d: bytes) -> _Decoded | None:
    if len(d) < 14:
        return None
    _, fid, dest, _dest16, radius, opts = struct.unpack_from(">BBQHBB", d)
    return fid, dest, None, opts, d[14:], radius


_DECODERS: dict[int, Callable[[bytes], _Decoded | None]] = {
    F.TX64: _decode_tx64, F.TX16: _decode_tx16, F.TX_REQUEST: _decode_tx_request,
}
