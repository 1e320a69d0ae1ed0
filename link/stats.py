"""Counters of the emulated network, per radio and overall, and their JSON document.

Loss is counted by cause at the transmitting radio, once per intended receiver of each RF data
frame (every other radio on the same channel and PAN for a broadcast, the destination for a
unicast; a receiver that already has the packet, e.g. from an earlier broadcast copy, is not
counted again):

* ``range``: the receiver is beyond ``range_m`` or below the receiver sensitivity;
* ``collision``: another transmission the receiver can hear overlapped it, or the receiver was
  itself transmitting (half duplex);
* ``loss``: the independent random loss draw (``loss_probability``);
* ``rx_buffer``: the receiving radio's serial transmit buffer had no room for it.

Frames that never reach the air are counted by cause in ``bad_frames`` (parser and firmware
rejections) and ``oversize`` (payload above NP, answered with status 0x74).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

LOSS_CAUSES = ("range", "collision", "loss", "rx_buffer")


@dataclass
class RadioStats:
    node: int
    address64: int
    # serial port (host side)
    bytes_read: int = 0
    bytes_written: int = 0
    serial_overflow: int = 0  # frames dropped because the host's port was full / not read
    frames_in: int = 0  # valid API frames from the host
    # frames lost before the firmware saw them, unanswered: they arrived when the serial receive
    # buffer had no room and the host does not honour CTS (flow_control false)
    di_overflow: int = 0
    cts_held: int = 0  # frames that waited in the host for room in it (flow control)
    host_paused: int = 0  # times the emulator stopped reading a host too far ahead of its radio
    # transmissions
    tx_requests: int = 0
    tx_payload_bytes: int = 0
    rf_frames: int = 0  # frames on air: data with retries and broadcast copies, DigiMesh relays
    # and network ACKs
    rf_acks: int = 0  # MAC acknowledgements this radio sent
    retries: int = 0
    airtime_s: float = 0.0
    cca_failures: int = 0
    no_ack: int = 0  # unicast requests that ran out of retries
    tx_status: dict[str, int] = field(default_factory=dict)  # "0x00" -> count
    # what happened to this radio's RF data frames, per intended receiver
    delivered: int = 0
    lost_range: int = 0
    lost_collision: int = 0
    lost_loss: int = 0
    lost_rx_buffer: int = 0
    # reception
    rx_frames: int = 0  # receive frames written to the host
    rx_payload_bytes: int = 0
    duplicates: int = 0  # copies/retries of a packet already delivered, suppressed
    # per-cause counts merged in at report time (parsers and firmware)
    bad_frames: dict[str, int] = field(default_factory=dict)
    oversize: int = 0
    at_commands: int = 0

    def count_status(self, status: int) -> None:
        key = f"0x{status:02X}"
        self.tx_status[key] = self.tx_status.get(key, 0) + 1

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["address64"] = f"{self.address64:016X}"
        d["lost"] = {c: d.pop(f"lost_{c}") for c in LOSS_CAUSES}
        d["airtime_s"] = round(self.airtime_s, 6)
        return d


@dataclass
class NetworkStats:
    sim_time_s: float = 0.0
    feeds: int = 0
    lockstep_steps: int = 0
    sync_timeouts: int = 0
    feed_errors: int = 0  # undecodable feed datagrams
    feed_unknown_nodes: int = 0
    feed_time_backwards: int = 0
    feed_ack_errors: int = 0  # realtime feed acknowledgements the system refused to send
    # realtime: how late the loop ran events that were due (worst case, and how often > 10 ms)
    max_lag_s: float = 0.0
    late_steps: int = 0
    steps: int = 0


def document(radios: list[RadioStats], network: NetworkStats,
             extra: dict[str, object] | None = None) -> dict[str, object]:
    """The JSON-ready statistics: per radio, totals, network counters."""
    per = [r.to_dict() for r in radios]
    totals: dict[str, object] = {}
    for key in ("bytes_read", "bytes_written", "serial_overflow", "frames_in", "di_overflow",
                "cts_held", "host_paused",
                "tx_requests", "tx_payload_bytes", "rf_frames", "rf_acks", "retries",
                "cca_failures", "no_ack", "delivered", "rx_frames", "rx_payload_bytes",
                "duplicates", "oversize", "at_commands"):
        totals[key] = sum(getattr(r, key) for r in radios)
    totals["airtime_s"] = round(sum(r.airtime_s for r in radios), 6)
    totals["lost"] = {c: sum(getattr(r, f"lost_{c}") for r in radios) for c in LOSS_CAUSES}
    bad: dict[str, int] = {}
    status: dict[str, int] = {}
    for r in radios:
        for k, v in r.bad_frames.items():
            bad[k] = bad.get(k, 0) + v
        for k, v in r.tx_status.items():
            status[k] = status.get(k, 0) + v
    totals["bad_frames"] = dict(sorted(bad.items()))
    totals["tx_status"] = dict(sorted(status.items()))
    doc: dict[str, object] = {"network": asdict(network), "totals": totals,
                              "radios": {str(r.node): d for r, d in zip(radios, per, strict=True)}}
    if extra:
        doc.update(extra)
    return doc


def write_json(path: str | Path, doc: dict[str, object]) -> None:
    """Write atomically, so a reader never sees half a file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)  # a full disk: leave no half file behind
        raise
