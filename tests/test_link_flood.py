"""A host that writes faster than the air carries: Digi's digi-xbee floods one emulated radio.

The flood is Digi's own throughput test, 100 000 bytes at 115200 baud in full packets (90000991
"DigiMesh throughput"; Digi KB 2176 for 802.15.4), written back to back with
``send_data_async`` on a pty, which has no CTS line: the scenario's ``flow_control`` says
whether the host is taken to honour CTS. Every frame sent is accounted for: delivered to the
other radio, dropped by the radio's serial receive buffer (``di_overflow``) or answered with a
failed transmit status. How many are delivered is computed here independently, from the
serial time of a frame, the time the radio needs per packet and the serial receive buffer's
size in the firmware's manual.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from digi.xbee.devices import DigiMeshDevice, Raw802Device, RemoteDigiMeshDevice, RemoteRaw802Device
from digi.xbee.models.message import XBeeMessage
from test_link_digi import addr, emulator

from link import frames as F
from link.config import LinkConfig
from link.emulator import Emulator
from link.firmware import address64
from link.network import Network

BAUD = 115200
SERIAL_S = 10 / BAUD  # per byte: start, 8 data, stop
AIR_S = 8 / 250_000  # per byte on air
SYMBOL_S = 16e-6
CSMA_S = 20 * SYMBOL_S  # CCA + RX-to-TX turnaround (RN = 0: no back-off)
MAC_ACK_S = 12 * SYMBOL_S + 11 * AIR_S  # turnaround + the 11-byte acknowledgement

# firmware: (device classes, packets, payload bytes, API frame bytes around the payload,
# serial receive buffer bytes from the manual, radio time per packet)
FLOODS = {
    # v1.xEx manual (90000982) "Flow Control": DI buffer 202 bytes. Per packet: CSMA, 133 bytes
    # on air (100 + 33 of PHY/MAC), MAC ACK.
    "802.15.4": (Raw802Device, RemoteRaw802Device, 1000, 100, 11 + 4, 202,
                 CSMA_S + 133 * AIR_S + MAC_ACK_S),
    # 90000991: FT at most 0xEE with 17 bytes left above it: 255 bytes. Per packet: Digi's
    # 27.0 kb/s for 73-byte packets, 1 hop.
    "digimesh": (DigiMeshDevice, RemoteDigiMeshDevice, 1369, 73, 14 + 4, 255, 73 * 8 / 27_000),
}


def expected_delivered(packets: int, frame_bytes: int, buffer_bytes: int, per_packet_s: float,
                       ) -> int:
    """Frames a radio sends when `packets` frames arrive back to back at the serial rate and
    each takes `per_packet_s` to send; a frame that does not fit in the serial receive buffer
    (the frames waiting behind the one being sent) is lost."""
    arrive_s = frame_bytes * SERIAL_S
    waiting: list[float] = []  # arrival times of frames in the buffer
    busy_until = 0.0
    sent = 0
    for k in range(1, packets + 1):
        t = k * arrive_s
        while waiting and busy_until <= t:  # the radio takes the next frame from the buffer
            busy_until = max(busy_until, waiting.pop(0)) + per_packet_s
            sent += 1
        if busy_until <= t:
            busy_until = t + per_packet_s
            sent += 1
        elif (len(waiting) + 1) * frame_bytes <= buffer_bytes:
            waiting.append(t)
    return sent + len(waiting)


def _tx_frame(firmware: str, fid: int, payload: bytes) -> bytes:
    if firmware == "802.15.4":
        return F.encode_frame(F.build_tx64(fid, address64(2), 0, payload), 1)
    return F.encode_frame(F.build_tx_request(fid, address64(2), payload), 1)


# Digi's measurements of these floods: 802.15.4 about 80 kb/s (KB 2176), DigiMesh 27.0 kb/s
# (90000991); without flow control DigiMesh still carries 27.0 kb/s of what it keeps.
PUBLISHED_KBPS = {"802.15.4": 80.0, "digimesh": 27.0}


@pytest.mark.parametrize("flow_control", [False, True])
@pytest.mark.parametrize("firmware", sorted(FLOODS))
def test_the_model_carries_a_flood_at_digis_rate(firmware: str, flow_control: bool) -> None:
    """The same floods written at once (as a pty delivers them), in link time."""
    _, _, packets, size, header, buffer_bytes, per_packet_s = FLOODS[firmware]
    net = Network(LinkConfig(firmware=firmware, flow_control=flow_control,
                             positions_m=((2, (50.0, 0.0, 0.0)),)), 2)
    net.host_write(0, 0.0, b"".join(_tx_frame(firmware, k % 255 + 1, b"f" * size)
                                    for k in range(packets)))
    parsers = [F.FrameParser(1), F.FrameParser(1)]
    times: list[float] = []
    statuses: list[int] = []
    for t, i, data in net.run():
        for fr in parsers[i].feed(data):
            if i == 1:
                times.append(t)
            else:
                statuses.append(fr.data[-2 if firmware == "digimesh" else -1])
    st = net.stats[0]
    failed = sum(1 for c in statuses if c != 0)
    assert len(times) + st.di_overflow + failed == packets
    assert statuses.count(0) == len(times) == net.stats[1].rx_frames
    want = packets if flow_control else expected_delivered(packets, size + header,
                                                           buffer_bytes, per_packet_s)
    assert len(times) == pytest.approx(want, abs=1)
    if flow_control:
        assert st.di_overflow == 0
        assert (st.cts_held > 0) == (firmware == "digimesh")  # only there the air is slower
    kbps = (len(times) - 1) * size * 8 / (times[-1] - times[0]) / 1000
    print(f"{firmware} flow control {flow_control}: {len(times)} of {packets} delivered, "
          f"{st.di_overflow} dropped, {kbps:.1f} kb/s")
    assert kbps == pytest.approx(PUBLISHED_KBPS[firmware], rel=0.03)


def _stats(emu: Emulator, path: Path) -> dict:
    emu.request_stats()
    for _ in range(50):
        time.sleep(0.05)
        if path.exists():
            return json.loads(path.read_text(encoding="utf-8"))
    raise AssertionError("no statistics written")


@pytest.mark.slow
@pytest.mark.parametrize("firmware, flow_control", [
    ("802.15.4", False),
    ("digimesh", False),
    # issue 24: 1222 of 1369 delivered, 147 dropped by the emulator's cap on what CTS held back
    ("digimesh", True),
])
def test_a_flood_is_delivered_dropped_or_failed_as_the_manual_says(
        tmp_path: Path, firmware: str, flow_control: bool) -> None:
    """About 10 s of serial time per flood; 30 s for DigiMesh when CTS holds the host back."""
    cls, remote_cls, packets, size, header, buffer_bytes, per_packet_s = FLOODS[firmware]
    got: list[int] = []  # the packet numbers radio 2's host received, in order
    with emulator(tmp_path, 2, firmware=firmware, flow_control=flow_control) as emu:
        a = cls(str(tmp_path / "radio-1"), BAUD)
        b = cls(str(tmp_path / "radio-2"), BAUD)
        a.open()
        b.open()
        try:
            lock = threading.Lock()

            def on_data(msg: XBeeMessage) -> None:
                with lock:
                    got.append(int.from_bytes(msg.data[:4], "big"))

            b.add_data_received_callback(on_data)
            remote = remote_cls(a, addr(2))
            for k in range(packets):
                a.send_data_async(remote, k.to_bytes(4, "big") * (size // 4) + b"x" * (size % 4))
            # until every frame is answered or dropped, then what is still on its way
            stats_path = tmp_path / "link-stats.json"
            deadline = time.monotonic() + 120
            while True:
                stats_path.unlink(missing_ok=True)
                r1 = _stats(emu, stats_path)["radios"]["1"]
                if r1["di_overflow"] + sum(r1["tx_status"].values()) >= packets:
                    break
                assert time.monotonic() < deadline, r1
                time.sleep(0.5)
            time.sleep(0.5)
        finally:
            a.close()
            b.close()
    doc = json.loads((tmp_path / "link-stats.json").read_text(encoding="utf-8"))
    r1, r2 = doc["radios"]["1"], doc["radios"]["2"]
    failed = sum(n for code, n in r1["tx_status"].items() if code != "0x00")
    dropped = r1["di_overflow"]
    print(f"{firmware}: {len(got)} delivered, {dropped} dropped at the serial receive buffer, "
          f"{failed} failed of {packets}; statuses {r1['tx_status']}; host paused "
          f"{r1['host_paused']} times")
    assert len(got) + dropped + failed == packets
    assert r2["rx_frames"] == len(got) == r1["delivered"]
    assert got == sorted(set(got))  # in order, none twice
    if flow_control:  # what does not fit waits in the host: nothing is lost
        assert dropped == 0 and r1["cts_held"] > 0
        assert len(got) == packets
        # the host wrote 125 kB in far less than the 30 s the air needs: its writes blocked
        assert r1["host_paused"] > 0
    else:
        want = expected_delivered(packets, size + header, buffer_bytes, per_packet_s)
        assert len(got) == pytest.approx(want, rel=0.02, abs=3)
        assert r1["cts_held"] == 0
