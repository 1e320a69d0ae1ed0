"""The ground station and standard clients against a running swarm (realtime x2, 3 UAVs).

One swarm serves every test of this module (it is started once, stopped at the end, and no
process may be left behind). Each test works on its own UAV or parameter.
Marked slow: about 60 s in all (MAVProxy alone takes ~10 s to connect and fetch).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from gcs_rig import Client, Rig, circle_scenario, gcs, param_events

from groundstation.swarmstate import RHO_USED_NAME
from wire.hil import mavlink

pytestmark = pytest.mark.slow

RHO = [0.5, 0.5, 0.5]
MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    tmp = tmp_path_factory.mktemp("gcs-rig")
    scn = circle_scenario(tmp, RHO, duration_s=3600, name="gcs-rig")
    r = Rig(scn, tmp / "run", "--realtime", "--speed", "2")
    try:
        r.wait_started()
        r.wait_sim_time(4.0)
        yield r
    finally:
        r.stop()


def endpoints(rig: Rig) -> dict[int, str]:
    doc = json.loads((rig.out / "endpoints.json").read_text())
    return {u["sysid"]: u["gcs_udp"] for u in doc["uavs"]}


def client(rig: Rig, uav: int, **kw: Any) -> Client:
    c = Client(endpoints(rig)[uav], **kw)
    c.hello()
    return c


def test_vehicle_identity_and_parameter_protocol_as_qgc_expects(rig: Rig) -> None:
    c = client(rig, 1)
    try:
        hb = c.wait_for(lambda m: m.get_type() == "HEARTBEAT", 3.0)
        # QGroundControl creates a vehicle only from HEARTBEAT of component 1, autopilot not
        # INVALID; MAV_TYPE tells it a fixed wing.
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        assert hb.autopilot == mavlink.MAV_AUTOPILOT_GENERIC
        assert hb.type == mavlink.MAV_TYPE_FIXED_WING
        c.send(mavlink.MAVLink_param_request_list_message(1, 1))
        values: dict[int, Any] = {}

        def complete(m: Any) -> bool:
            if m.get_type() == "PARAM_VALUE":
                values[m.param_index] = m
            return bool(values) and len(values) == next(iter(values.values())).param_count

        c.receive(5.0, complete)
        count = next(iter(values.values())).param_count
        assert sorted(values) == list(range(count))  # index 0..count-1, each once
        assert {v.param_count for v in values.values()} == {count}
        assert {v.param_type for v in values.values()} == {mavlink.MAV_PARAM_TYPE_REAL32}
        names = {v.param_id for v in values.values()}
        assert {"PUR_RHO", "PUR_K", "TEL_UDP_HZ", "TEL_RADIO_HZ", "RAD_BCAST_HZ"} <= names
        # read by index answers that index
        c.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 1))
        got = c.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and m.param_index == 1, 3.0)
        assert got.param_id == values[1].param_id
        # commands are acknowledged (as unsupported) so that a ground station stops retrying
        c.send(mavlink.MAVLink_command_long_message(
            1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0))
        ack = c.wait_for(lambda m: m.get_type() == "COMMAND_ACK", 3.0)
        assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED
    finally:
        c.close()


BAD_SETS = [
    # (name, value, param_type, words the STATUSTEXT must contain, old value echoed?)
    ("NO_SUCH_PARAM", 1.0, 9, "unknown parameter", False),
    ("PUR_RHO", math.nan, 9, "not a finite number", True),
    ("PUR_RHO", math.inf, 9, "not a finite number", True),
    ("PUR_RHO", -math.inf, 9, "not a finite number", True),
    ("PUR_RHO", 1.5, 9, "outside [0.001, 1]", True),
    ("PUR_RHO", 0.0, 9, "outside [0.001, 1]", True),
    ("PUR_K", -0.2, 9, "outside [0.0001, 2]", True),
    ("PUR_RHO", 0.4, mavlink.MAV_PARAM_TYPE_INT32, "param_type 6, expected 9", True),
]


def test_each_kind_of_bad_param_set_is_refused_with_the_old_value_and_a_reason(
        rig: Rig) -> None:
    c = client(rig, 1)
    try:
        for name, value, ptype, reason, echoed in BAD_SETS:
            c.set(name, value, ptype)
            echo, status = c.answer_to_set(name)
            assert status is not None, (name, value)
            assert status.startswith("PARAM refused") and reason in status, status
            if echoed:
                assert echo is not None and echo.param_value == pytest.approx(
                    {"PUR_RHO": RHO[0], "PUR_K": 0.2}[name]), (name, value)
            else:
                assert echo is None  # no such parameter: nothing to echo
    finally:
        c.close()
    got = gcs("get", str(rig.out), "--uav", "1", "PUR_RHO")
    assert got.returncode == 0 and "UAV 1: PUR_RHO = 0.5" in got.stdout
    events = param_events(rig.out / "journal" / "uav-1.journal")
    assert [e["event"] for e in events].count("param-refused") >= len(BAD_SETS)
    assert not [e for e in events if e["event"] == "param"]  # nothing changed


def test_accepted_set_acts_next_step_is_journaled_persisted_and_survives_a_restart(
        rig: Rig) -> None:
    c = client(rig, 2)
    try:
        c.set("PUR_RHO", 0.35)
        echo, status = c.answer_to_set("PUR_RHO")
        assert status is None and echo.param_value == pytest.approx(0.35)

        def rho_used(m: Any) -> bool:
            return m.get_type() == "NAMED_VALUE_FLOAT" and m.name == RHO_USED_NAME and \
                abs(m.value - 0.35) < 1e-6

        # the pursuit law runs at 1 Hz of sim time (0.5 s of wall time here)
        assert c.wait_for(rho_used, 3.0) is not None
    finally:
        c.close()
    journal_path = rig.out / "journal" / "uav-2.journal"
    (change,) = [e for e in param_events(journal_path) if e["event"] == "param"]
    assert (change["name"], change["old"], change["via"]) == ("PUR_RHO", 0.5, "udp")
    assert change["new"] == pytest.approx(0.35)
    persisted = json.loads((rig.out / "params" / "uav-2.json").read_text())["values"]
    assert persisted["PUR_RHO"] == pytest.approx(0.35)

    pid = json.loads((rig.out / "endpoints.json").read_text())["pids"]["obc-2"]
    os.kill(pid, signal.SIGKILL)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        events = json.loads((rig.out / "events.json").read_text())
        if any(e["event"] == "restarted" and e["process"] == "obc-2" for e in events):
            break
        time.sleep(0.2)
    else:
        pytest.fail("obc-2 was not restarted")
    got = gcs("get", str(rig.out), "--uav", "2", "PUR_RHO")
    assert got.returncode == 0, got.stderr
    assert "UAV 2: PUR_RHO = 0.35" in got.stdout


def _reader(proc: subprocess.Popen[str]) -> queue.Queue[str]:
    lines: queue.Queue[str] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line)

    threading.Thread(target=pump, daemon=True).start()
    return lines


def _expect(lines: queue.Queue[str], pattern: str, timeout_s: float, seen: list[str]) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.2)
        except queue.Empty:
            continue
        seen.append(line)
        if re.search(pattern, line):
            return line
    raise AssertionError(f"no {pattern!r} within {timeout_s} s; output:\n{''.join(seen)}")


def test_mavproxy_fetches_the_parameters_and_sets_pur_rho(rig: Rig, tmp_path: Path) -> None:
    """A real client nobody here wrote: MAVProxy from PyPI, scripted through its stdin."""
    address = endpoints(rig)[3]
    proc = subprocess.Popen(
        [sys.executable, str(MAVPROXY), f"--master=udpout:{address}", "--target-system", "3",
         "--state-basedir", str(tmp_path)], cwd=tmp_path, stdin=subprocess.PIPE,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    seen: list[str] = []
    try:
        lines = _reader(proc)
        assert proc.stdin is not None
        _expect(lines, r"Detected vehicle 3:1", 20, seen)
        # MAVProxy first tries MAVLink FTP (the OBC's NAK sends it to the parameter protocol)
        _expect(lines, r"Received 10 parameters", 30, seen)
        proc.stdin.write("param set PUR_RHO 0.42\n")
        proc.stdin.flush()
        time.sleep(1.0)
        proc.stdin.write("param show PUR_RHO\n")
        proc.stdin.flush()
        shown = _expect(lines, r"PUR_RHO\s+0\.4", 10, seen)
        assert float(shown.split()[-1]) == pytest.approx(0.42)
        proc.stdin.write("exit\n")
        proc.stdin.close()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    changes = [e for e in param_events(rig.out / "journal" / "uav-3.journal")
               if e["event"] == "param"]
    assert [(e["name"], e["via"]) for e in changes] == [("PUR_RHO", "udp")]
    assert changes[0]["new"] == pytest.approx(0.42)
    c = client(rig, 3)  # ...and the pursuit law flies with it
    try:
        assert c.wait_for(lambda m: m.get_type() == "NAMED_VALUE_FLOAT"
                          and m.name == RHO_USED_NAME and abs(m.value - 0.42) < 1e-6,
                          3.0) is not None
    finally:
        c.close()


def test_one_shot_commands_over_the_radio(rig: Rig) -> None:
    run = str(rig.out)
    t0 = time.monotonic()
    listed = gcs("list", run, "--uav", "1", "--via", "radio")
    assert listed.returncode == 0, listed.stderr
    assert "UAV 1: 10 parameters" in listed.stdout
    assert re.search(r"PUR_K\s+0\.2 1/s", listed.stdout)
    setting = gcs("set", run, "--uav", "1", "PUR_NBR_TMO", "4.5", "--via", "radio")
    assert setting.returncode == 0, setting.stderr
    assert "UAV 1: PUR_NBR_TMO = 4.5 s confirmed" in setting.stdout
    got = gcs("get", run, "PUR_NBR_TMO", "--via", "radio")
    assert got.returncode == 0, got.stderr
    assert "UAV 1: PUR_NBR_TMO = 4.5 s" in got.stdout
    assert "UAV 3: PUR_NBR_TMO = 5 s" in got.stdout
    assert time.monotonic() - t0 < 30
    changes = [e for e in param_events(rig.out / "journal" / "uav-1.journal")
               if e["event"] == "param"]
    assert [(e["name"], e["new"], e["via"]) for e in changes] == [("PUR_NBR_TMO", 4.5, "radio")]


def test_one_shot_failures_exit_non_zero_with_one_line(rig: Rig) -> None:
    run = str(rig.out)
    refused = gcs("set", run, "--uav", "3", "PUR_RHO", "7")
    assert refused.returncode == 1
    (line,) = refused.stderr.strip().splitlines()
    assert "UAV 3 refused PUR_RHO = 7" in line and "outside [0.001, 1]" in line
    no_such = gcs("set", run, "--uav", "9", "PUR_RHO", "0.3")
    assert no_such.returncode == 2 and "UAVs 1..3" in no_such.stderr
    silent = gcs("get", "--udp", "127.0.0.1:9", "--uav", "1", "PUR_RHO", "--timeout", "1.5")
    assert silent.returncode == 1 and "not heard" in silent.stderr


def headless(rig: Rig, *args: str, command: str | None = None, until: str | None = None,
             timeout_s: float = 20.0) -> list[str]:
    """Frames of `swarm gcs RUN ARGS` on pipes: `command` is typed once every UAV row shows,
    and the session quits once a frame contains `until` (or every row, without one)."""
    proc = subprocess.Popen([sys.executable, "-m", "swarm.cli", "gcs", str(rig.out),
                             "--refresh", "0.3", *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    frames: list[str] = []
    try:
        assert proc.stdin is not None and proc.stdout is not None
        buf = ""
        deadline = time.monotonic() + timeout_s
        typed = command is None
        while time.monotonic() < deadline:
            chunk = os.read(proc.stdout.fileno(), 65536).decode()
            if not chunk:
                break
            buf += chunk
            *done, buf = buf.split("\f")
            frames += done
            if not frames or _rows(frames[-1]) != set(range(1, len(RHO) + 1)):
                continue
            if not typed:
                proc.stdin.write(command + "\n")  # type: ignore[operator]
                proc.stdin.flush()
                typed = True
            elif until is None or until in frames[-1]:
                break
        proc.stdin.write("quit\n")
        proc.stdin.flush()
        assert proc.wait(10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert frames, "no screen rendered"
    return frames


def test_terminal_view_renders_headless_with_every_uav_row(rig: Rig) -> None:
    last = headless(rig, command="set 1 TEL_UDP_HZ 5", until="TEL_UDP_HZ = 5 Hz confirmed")[-1]
    assert _rows(last) == {1, 2, 3}
    assert "UAV 1: TEL_UDP_HZ = 5 Hz confirmed" in last
    assert "predicted circle R =" in last and re.search(r"^measured\s+\d", last, re.M)
    assert re.search(r"^udp:\s+\d+ B/s in", last, re.M)


def test_terminal_view_over_the_radio_shows_rssi_and_the_link_load(rig: Rig) -> None:
    frames = headless(rig, "--via", "radio", until="channel busy")
    last = frames[-1]
    load = re.search(r"^radio:\s+(\d+) B/s in, channel busy ~\s*(\d+\.\d) %", last, re.M)
    assert load and int(load.group(1)) > 0 and 0.0 < float(load.group(2)) < 50.0
    rows = [ln.split() for ln in last.splitlines() if re.match(r"\s+[123]\s+pursuit", ln)]
    assert len(rows) == 3
    for cells in rows:
        assert cells[-1] == "radio" and -100 <= int(cells[13]) < 0  # RSSI in dBm


def _rows(frame: str) -> set[int]:
    """UAV rows whose position and distance to the target are numbers."""
    rows = set()
    for line in frame.splitlines():
        m = re.match(r"\s+(\d+)\s+\S+\s+(-?\d+\.\d)\s+(-?\d+\.\d)\s+\S+\s+\S+\s+\S+\s+(\d+\.\d)",
                     line)
        if m:
            rows.add(int(m.group(1)))
    return rows


def _autogroup_nice(pid: int) -> int | None:
    """The nice value of a process's autogroup (None on a kernel without autogroups)."""
    try:
        text = Path(f"/proc/{pid}/autogroup").read_text()
    except OSError:
        return None
    return int(text.split("nice")[1])


def test_in_realtime_the_obcs_yield_to_the_sim_and_the_radio_network_does_not(rig: Rig) -> None:
    """OBCs: SCHED_BATCH and nice 10, for the process and for its session's scheduling group
    (the nice that weighs against the sim, in another session). The sim and, in realtime, the
    radio network keep the defaults: the radio network dates what each OBC writes by when it
    reads it, so it must read on time (niced, 87 % of receptions collided at 30 UAVs)."""
    pids = json.loads((rig.out / "endpoints.json").read_text())["pids"]
    assert {"sim", "link", "obc-1", "obc-2", "obc-3"} <= set(pids)
    for name, pid in pids.items():
        yields = name.startswith("obc-")
        assert os.sched_getscheduler(pid) == (os.SCHED_BATCH if yields else os.SCHED_OTHER), name
        assert os.getpriority(os.PRIO_PROCESS, pid) == (10 if yields else 0), name
        assert _autogroup_nice(pid) in ((10 if yields else 0), None), name
