"""What standard ground stations meet: MAVLink FTP answered with the protocol's NAK, so
MAVProxy's parameter download falls back to the parameter protocol at once, and the pursuit
modes shown by name (ArduPlane's names, the documented mapping of wire/modes.py).

One 3-UAV unicycle swarm (realtime x2; UAV 3 cannot see the target, so it flies `blind`) serves
the module. Marked slow: about 40 s (MAVProxy takes seconds to start).
"""

from __future__ import annotations

import contextlib
import queue
import re
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from gcs_rig import Client, Rig, circle_scenario
from pymavlink import mavutil

from wire.hil import mavlink

pytestmark = pytest.mark.slow

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"
N_PARAMS = 10  # a unicycle OBC's parameters (docs/parameters.md)
FTP_HEADER = struct.Struct("<HBBBBBBI")  # MAVLink FTP payload header (mavlink.io/en/services/ftp)
FTP_OPEN_FILE_RO, FTP_NAK, FTP_ERR_UNKNOWN_COMMAND = 4, 129, 7  # the spec's numbers


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    tmp = tmp_path_factory.mktemp("gcs-mavproxy")
    path = circle_scenario(tmp, [0.5, 0.5, 0.5], duration_s=3600, name="gcs-mavproxy")
    data = yaml.safe_load(path.read_text())
    data["agents"]["sees_target"] = [1, 2]
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    r = Rig(path, tmp / "run", "--realtime", "--speed", "2")
    try:
        r.wait_started()
        r.wait_sim_time(4.0)
        yield r
    finally:
        r.stop()


def gcs_address(rig: Rig, uav: int) -> str:
    import json

    doc = json.loads((rig.out / "endpoints.json").read_text())
    return next(u["gcs_udp"] for u in doc["uavs"] if u["sysid"] == uav)


class MavProxy:
    """MAVProxy from PyPI on one OBC, scripted through its stdin; every output line kept."""

    def __init__(self, address: str, uav: int, tmp: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(MAVPROXY), f"--master=udpout:{address}", "--target-system",
             str(uav), "--state-basedir", str(tmp)], cwd=tmp, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self.lines: queue.Queue[tuple[float, str]] = queue.Queue()
        self.seen: list[tuple[float, str]] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put((time.monotonic(), line))

    def expect(self, pattern: str, timeout_s: float) -> tuple[float, str]:
        """(arrival time, line) of the first new line matching `pattern`."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                item = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            self.seen.append(item)
            if re.search(pattern, item[1]):
                return item
        raise AssertionError(f"no {pattern!r} within {timeout_s} s; output:\n{self.output()}")

    def shown(self, pattern: str, timeout_s: float) -> str:
        """A line matching `pattern`, already printed or new."""
        for _, line in self.seen:
            if re.search(pattern, line):
                return line
        return self.expect(pattern, timeout_s)[1]

    def output(self) -> str:
        return "".join(line for _, line in self.seen)

    def command(self, line: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def close(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.command("exit")
            assert self.proc.stdin is not None
            self.proc.stdin.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def test_mavproxy_param_fetch_gets_the_list_at_once_and_names_the_mode(
        rig: Rig, tmp_path: Path) -> None:
    mp = MavProxy(gcs_address(rig, 3), 3, tmp_path)
    try:
        detected, _ = mp.expect(r"Detected vehicle 3:1", 30)
        # MAVProxy asks for @PARAM/param.pck over FTP first; the NAK sends it to
        # PARAM_REQUEST_LIST on its next one-second check (silence cost it 11 tries and
        # "FTP: request timed out" first)
        received, _ = mp.expect(rf"Received {N_PARAMS} parameters", 20)
        assert received - detected < 4.0, mp.output()
        mp.command("param fetch")
        mp.expect(r"Requested parameter list", 5)
        mp.expect(rf"Received {N_PARAMS} parameters", 5)
        # UAV 3 cannot see the target: `blind`, custom_mode 15, ArduPlane's GUIDED, in the
        # prompt and announced
        mp.shown(r"Mode GUIDED$", 10)
        mp.command("param show PUR_RHO")
        mp.expect(r"PUR_RHO\s+0\.5", 5)
    finally:
        mp.close()
    assert "FTP: request timed out" not in mp.output()
    assert "CIRCLE" not in mp.output()  # what pursuit (custom_mode 1) showed as before


def test_ftp_requests_get_the_specs_nak(rig: Rig) -> None:
    c = Client(gcs_address(rig, 1))
    try:
        c.hello()
        name = b"@PARAM/param.pck"
        for seq in (7, 7, 65535):  # a re-sent request gets the same answer; seq wraps
            header = FTP_HEADER.pack(seq, 0, FTP_OPEN_FILE_RO, len(name), 0, 0, 0, 0)
            c.send(mavlink.MAVLink_file_transfer_protocol_message(
                0, 1, 1, list((header + name).ljust(251, b"\0"))))
            reply = c.wait_for(lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL", 3.0)
            assert reply is not None
            assert (reply.target_system, reply.target_component) == (255, 190)
            payload = bytes(reply.payload)
            r_seq, session, opcode, size, req_opcode, burst, _, offset = \
                FTP_HEADER.unpack(payload[:12])
            assert (r_seq, session, opcode, size, req_opcode, burst, offset) == \
                ((seq + 1) % 65536, 0, FTP_NAK, 1, FTP_OPEN_FILE_RO, 0, 0)
            assert payload[12] == FTP_ERR_UNKNOWN_COMMAND
        # a NAK is a reply: never answered
        nak = FTP_HEADER.pack(3, 0, FTP_NAK, 1, FTP_OPEN_FILE_RO, 0, 0, 0) + b"\x07"
        c.send(mavlink.MAVLink_file_transfer_protocol_message(0, 1, 1,
                                                              list(nak.ljust(251, b"\0"))))
        assert c.wait_for(lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL", 2.0) is None
    finally:
        c.sock.close()


def test_pymavlink_names_each_uavs_mode(rig: Rig) -> None:
    """pymavlink's mavutil (what MAVProxy and every pymavlink script use): AUTO for the UAVs in
    pursuit, GUIDED for the blind one."""
    for uav, shown in ((1, "AUTO"), (2, "AUTO"), (3, "GUIDED")):
        conn = mavutil.mavlink_connection(f"udpout:{gcs_address(rig, uav)}",
                                          source_system=255)
        try:
            conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            assert hb is not None and hb.get_srcSystem() == uav
            assert conn.flightmode == shown, (uav, hb)
        finally:
            conn.close()
