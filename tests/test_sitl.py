"""The multi-process rig (`swarm run`): sim, radio network and one OBC process per UAV.

Each test starts a real run (separate OS processes, real UDP, real pty radios), checks what it
measured against the paper and what crossed the wires, and checks that no process is left.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from numpy.testing import assert_allclose
from pymavlink import mavutil
from sitl_util import ROOT, assert_no_process_left, scenario_copy, swarm

from obc import formation
from obc.journal import Channel, Kind
from obc.journal import read as read_journal
from swarm.runs.realtime import ADVICE

pytestmark = pytest.mark.slow

# Daingade et al., ICC 2015, Table I: separations f12..f71 (deg) and radius (m).
TABLE1 = {
    "paper-table1-d3": (3, [110.09, 145.05, 166.02, 168.35, 162.52, 156.69, 171.26], 99.35),
    "paper-table1-d4": (4, [249.90, 214.95, 193.98, 191.65, 197.47, 203.30, 188.74], 91.92),
}


def _run(tmp_path: Path, name: str, *args: str, timeout: float = 900, **changes: object
         ) -> tuple[Path, dict]:
    scn = scenario_copy(tmp_path, name, **changes)
    out = tmp_path / "run"
    proc = swarm("run", str(scn), "--out", str(out), "--quiet", *args, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(out)
    return out, json.loads((out / "summary.json").read_text())


def _write_tlogs(out: Path) -> None:
    tlogs = swarm("tlog", str(out), timeout=300)  # from the journals
    assert tlogs.returncode == 0, tlogs.stderr[-2000:]


def _tlog_counts(path: Path) -> Counter:
    log = mavutil.mavlink_connection(str(path), dialect="common")
    counts: Counter = Counter()
    while (msg := log.recv_match()) is not None:
        counts[msg.get_type()] += 1
    return counts


@pytest.mark.parametrize(("name", "duration"), [("paper-table1-d3", 800),
                                                ("paper-table1-d4", 800)])
def test_lockstep_run_reproduces_table1(tmp_path, name, duration):
    out, s = _run(tmp_path, name, "--duration", str(duration))
    d, seps, radius = TABLE1[name]
    m = s["measured"]
    assert m["settled"] and m["d"] == d
    assert_allclose(m["separations_deg"], seps, atol=1.0)
    assert_allclose(m["radius_m"], [radius] * 7, rtol=0.01)

    # Separate processes, each ended cleanly.
    procs = s["processes"]
    assert set(procs) == {"sim", "link"} | {f"obc-{i}" for i in range(1, 8)}
    assert len({p["pid"] for p in procs.values()}) == 9
    assert all(p["exit_code"] == 0 for p in procs.values()), procs

    # Traffic crossed UDP: every frame answered, at the configured rates in every tlog.
    _write_tlogs(out)
    assert s["sim"]["counters"]["frames"] == duration * 50
    assert s["sim"]["counters"]["timeouts"] == 0
    counts = _tlog_counts(out / "tlog" / "uav-1.tlog")
    assert counts["HIL_SENSOR"] == duration * 50
    assert counts["HIL_ACTUATOR_CONTROLS"] == duration * 50
    assert abs(counts["HIL_GPS"] - duration * 5) <= 1
    assert abs(counts["LANDING_TARGET"] - duration * 1) <= 1

    # Traffic crossed the radios: each OBC heard its neighbour's broadcasts.
    for i in range(1, 8):
        radio = s["link"]["radios"][str(i)]
        assert radio["delivered"] > duration, radio
    jr = read_journal(out / "journal" / "uav-1.journal")
    assert jr.stopped is None
    for plot in ("trajectory.png", "radius.png"):  # a run draws its plots unless told not to
        assert (out / plot).stat().st_size > 10_000
    radio_in = sum(len(r.payload) for r in jr.records
                   if r.kind == Kind.INPUT and r.channel == Channel.RADIO)
    assert radio_in > 1000 * duration / 100


def test_no_plots_leaves_the_plots_to_swarm_report(tmp_path):
    out, s = _run(tmp_path, "paper-fig6-three", "--duration", "5", "--no-plots")
    assert s["duration_s"] == 5.0 and (out / "summary.json").exists()
    plots = [out / "trajectory.png", out / "radius.png"]
    assert not any(p.exists() for p in plots)
    report = swarm("report", str(out), timeout=120)
    assert report.returncode == 0, report.stderr[-2000:]
    assert all(p.stat().st_size > 10_000 for p in plots)


def test_realtime_run_settles_to_the_same_formation(tmp_path):
    # x10: at x20 this 2-core machine is at its limit with 7 OBCs and the radio network at
    # the sim's priority (answers come late and the transient can end in another winding)
    # 540 s: Table I's d = 4 case settles within 425 s (swarm simulate), then the 60 s window
    out, s = _run(tmp_path, "paper-table1-d4", "--realtime", "--speed", "10",
                  "--duration", "540", "--no-plots")
    d, seps, radius = TABLE1["paper-table1-d4"]
    m = s["measured"]
    assert s["mode"] == "realtime x10"
    assert m["d"] == d
    assert_allclose(m["separations_deg"], seps, atol=3.0)
    assert_allclose(m["radius_m"], [radius] * 7, rtol=0.03)
    # Paced: 540 s at 10x is 54 s of wall time, give or take start-up.
    assert 52 < s["sim"]["wall_s"] < 69


def test_realtime_faster_than_the_machine_can_says_so_and_still_completes(tmp_path):
    """x500: a 20 ms frame every 0.04 ms of wall time, more than any machine keeps up with."""
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    out = tmp_path / "run"
    proc = swarm("run", str(scn), "--out", str(out), "--quiet", "--no-plots", "--realtime",
                 "--speed", "500", "--duration", "20", timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(out)
    sim = json.loads((out / "summary.json").read_text())["sim"]
    missed = sim["counters"]["missed_frames"]
    assert 0 < missed <= sim["counters"]["frames"] == 1000
    realtime = json.loads((out / "summary.json").read_text())["realtime"]
    assert realtime["held"] is False and realtime["missed_frames"] == missed
    assert realtime["reason"].startswith(f"{missed} of 1000 frames went out more than a frame "
                                         "period late (more than 0.1%)")
    warning = [line for line in proc.stderr.splitlines() if "did not keep up" in line]
    assert warning == [f"swarm run: warning: realtime x500 did not keep up: "
                       f"{realtime['reason']}; {ADVICE}"]


def _modes(journal_path: Path) -> Counter:
    jr = read_journal(journal_path)
    modes: Counter = Counter()
    for r in jr.records:
        if r.kind == Kind.EVENT:
            ev = json.loads(r.payload)
            if ev.get("event") == "mode":
                modes[ev["mode"]] += 1
    return modes


def test_blind_agents_follow_their_neighbour(tmp_path):
    duration = 600  # Fig. 5(b)'s gains settle within 430 s (swarm simulate)
    out, s = _run(tmp_path, "paper-fig5b-limited", "--duration", str(duration), "--no-plots")
    m = s["measured"]
    assert m["settled"] and m["d"] == 3
    assert_allclose(m["separations_deg"], s["analytic"]["separations_deg"], atol=1.0)
    _write_tlogs(out)
    for uav in range(1, 8):
        counts = _tlog_counts(out / "tlog" / f"uav-{uav}.tlog")
        modes = _modes(out / "journal" / f"uav-{uav}.journal")
        if uav in (2, 5, 7):  # Fig. 5(b)'s blind agents: no sightings, the rho = 1 rule
            assert counts["LANDING_TARGET"] == 0
            assert "blind" in modes and "pursuit" not in modes
        else:
            assert abs(counts["LANDING_TARGET"] - duration) <= 1
            assert "pursuit" in modes and "blind" not in modes


def test_silent_neighbours_fall_back_to_the_target(tmp_path):
    # Radios that reach 1 m hear nobody: every UAV pursues the target alone (rho = 0), which
    # settles on the circle V / (k pi / 2) (phi_it = pi / 2 at equilibrium).
    out, s = _run(tmp_path, "paper-fig6-three", "--duration", "300", "--no-plots",
                  **{"link.range_m": 1.0})
    for uav in (1, 2, 3):
        modes = _modes(out / "journal" / f"uav-{uav}.journal")
        assert set(modes) == {"target-only"}, modes
    speed, k = 15.0, 0.2
    assert_allclose(s["measured"]["radius_m"], [speed / (k * math.pi / 2)] * 3, rtol=0.01)
    assert s["link"]["totals"]["delivered"] == 0


def test_killed_obc_is_restarted_and_the_run_completes(tmp_path):
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "swarm.cli", "run", str(scn), "--out",
                             str(out), "--quiet", "--no-plots", "--duration", "400"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        victim = None
        while time.monotonic() < deadline:
            truth = out / "truth.csv"
            if (out / "endpoints.json").exists() and truth.exists():
                lines = truth.read_text().splitlines()
                if len(lines) > 1 and float(lines[-1].split(",")[0]) > 100.0:
                    victim = json.loads((out / "endpoints.json").read_text())["pids"]["obc-2"]
                    os.kill(victim, signal.SIGKILL)
                    break
            time.sleep(0.2)
        assert victim is not None, "the run never reached 100 s of sim time"
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    events = [(e["event"], e.get("process")) for e in s["supervision"]["events"]]
    assert ("exited", "obc-2") in events and ("restarted", "obc-2") in events
    assert s["supervision"]["restarts"] == {"obc-2": 1}
    assert s["sim"]["t"] == pytest.approx(400.0)
    # The old journal is intact up to the kill; the new one continues.
    old = read_journal(out / "journal" / "uav-2.journal")
    new = read_journal(out / "journal" / "uav-2.r1.journal")
    assert old.records and new.records
    assert max(r.time_us for r in old.records) < min(
        r.time_us for r in new.records if r.time_us > 0) + 2_000_000
    # And the formation settles again.
    eq = formation.equilibrium([0.9, 0.8, 0.7], 1, 15.0, 0.2)
    assert s["measured"]["settled"]
    assert_allclose(s["measured"]["radius_m"], [eq.radius_m] * 3, rtol=0.01)
    assert_no_process_left(out)
