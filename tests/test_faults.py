"""Faults a swarm rig must survive, each measured on a real multi-process run.

A run is started in the background; at a chosen sim time the test injects the fault (kill -9,
SIGSTOP, a lossy radio configuration, Ctrl-C) and then checks what the launcher did, what the
report says, that the logs are readable and that no process is left.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from numpy.testing import assert_allclose
from sitl_util import ROOT, assert_no_process_left, descendants, scenario_copy

from obc import formation
from obc.journal import Channel, Kind
from obc.journal import read as read_journal
from swarm.runs.trajectory import read_truth

pytestmark = pytest.mark.slow

FIG6 = formation.equilibrium([0.9, 0.8, 0.7], 1, 15.0, 0.2)  # d = 1, R = 64.86 m


class Run:
    """`swarm run` in the background, with what a test needs to poke at it."""

    def __init__(self, tmp_path: Path, duration: float, *args: str, **changes: object) -> None:
        self.scn = scenario_copy(tmp_path, "paper-fig6-three", **changes)
        self.out = tmp_path / "run"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "run", str(self.scn), "--out", str(self.out),
             "--quiet", "--no-plots", "--duration", str(duration), *args],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def sim_time(self) -> float:
        truth = self.out / "truth.csv"
        if not truth.exists():
            return 0.0
        lines = truth.read_text().splitlines()
        try:
            return float(lines[-2].split(",")[0]) if len(lines) > 2 else 0.0
        except ValueError:
            return 0.0

    def wait_for(self, t_s: float, timeout: float = 180.0) -> None:
        deadline = time.monotonic() + timeout
        while self.sim_time() < t_s:
            assert self.proc.poll() is None, self.proc.communicate()[1][-2000:]
            assert time.monotonic() < deadline, f"the run never reached {t_s} s"
            time.sleep(0.1)

    def pid(self, name: str) -> int:
        return json.loads((self.out / "endpoints.json").read_text())["pids"][name]

    def finish(self, timeout: float = 400.0) -> tuple[int, str, str]:
        try:
            out, err = self.proc.communicate(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        return self.proc.returncode, out, err

    def summary(self) -> dict:
        return json.loads((self.out / "summary.json").read_text())


def _events(s: dict) -> list[tuple[str, str | None]]:
    return [(e["event"], e.get("process")) for e in s["supervision"]["events"]]


def _mode_events(path: Path) -> list[tuple[float, str]]:
    return [(json.loads(r.payload)["t"], json.loads(r.payload)["mode"])
            for r in read_journal(path).records
            if r.kind == Kind.EVENT and json.loads(r.payload).get("event") == "mode"]


def _radio_gaps_s(path: Path) -> list[tuple[float, float]]:
    """(sim time, length) of each pause between radio inputs of a journal."""
    ts = [r.time_us * 1e-6 for r in read_journal(path).records
          if r.kind == Kind.INPUT and r.channel == Channel.RADIO]
    return [(a, b - a) for a, b in zip(ts, ts[1:], strict=False)]


def test_radio_network_killed_and_restarted(tmp_path):
    run = Run(tmp_path, 400)
    run.wait_for(100.0)
    kill_t = run.sim_time()
    os.kill(run.pid("link"), signal.SIGKILL)
    code, _, err = run.finish()
    assert code == 0, err[-2000:]
    s = run.summary()
    assert ("exited", "link") in _events(s) and ("restarted", "link") in _events(s)
    assert s["supervision"]["restarts"] == {"link": 1}
    # Each OBC saw its radio hang up and reopened it; broadcasts flow again. In lockstep the
    # sim waits for the radio network (up to its ACK timeout), so the restart costs wall time
    # and almost no sim time: the gap stays under PUR_NBR_TMO, the neighbours' extrapolation
    # bridges it and the pursuit law never lets go (an outage longer than PUR_NBR_TMO falls
    # back to target-only: test_sitl.py::test_silent_neighbours_fall_back_to_the_target).
    timeout_s = 5.0
    for uav in (1, 2, 3):
        path = run.out / "journal" / f"uav-{uav}.journal"
        exit_event = json.loads(read_journal(path).records[-1].payload)
        assert exit_event["stats"]["radio_reopens"] >= 1
        gaps = [(t, g) for t, g in _radio_gaps_s(path) if t > kill_t - 5.0]
        longest = max(g for _, g in gaps)
        print(f"UAV {uav}: longest radio silence after the kill {longest:.2f} s of sim time")
        assert longest < timeout_s
        assert max(t for t, _ in gaps) > 390.0  # still hearing its neighbours at the end
        assert [m for t, m in _mode_events(path) if t > 100.0] == []  # pursuit throughout
    m = s["measured"]
    print(f"settled {m['settled']} after {m['settling_time_s']} s: {m.get('unsettled_reason')}")
    assert m["settled"] and m["d"] == 1
    assert_allclose(m["radius_m"], [FIG6.radius_m] * 3, rtol=0.01)
    assert_no_process_left(run.out)


def test_lossy_radio_with_latency_spikes_still_settles(tmp_path):
    """30 % of frames lost per receiver, and 2 s latency spikes (one every 20 s per radio on
    average). The formation still settles; how well is printed (see docs/faults.md)."""
    run = Run(tmp_path, 800, **{"link.loss_probability": 0.3, "link.spike_rate_hz": 0.05,
                                "link.spike_duration_s": 2.0})
    code, _, err = run.finish()
    assert code == 0, err[-2000:]
    s = run.summary()
    lost = s["link"]["totals"]["lost"]
    delivered = s["link"]["totals"]["delivered"]
    assert 0.25 < lost["loss"] / (lost["loss"] + delivered) < 0.35
    m = s["measured"]
    print(f"30 % loss + 2 s spikes: separations {m['separations_deg']} deg "
          f"(analytic {[round(x, 2) for x in FIG6.separations_deg]}), radius {m['radius_m']} m "
          f"(analytic {FIG6.radius_m:.2f}), std {m['radius_std_m']} m, "
          f"settled after {m['settling_time_s']} s")
    assert m["settled"] and m["d"] == 1
    assert_allclose(m["radius_m"], [FIG6.radius_m] * 3, rtol=0.02)
    assert_allclose(m["separations_deg"], FIG6.separations_deg, atol=2.0)


def test_hung_obc_is_timed_out_then_restarted(tmp_path):
    # Long enough that the hang timeout (5 s of wall time) passes well before the end even at
    # 40x real time (the run flies on without the absent OBC, faster).
    run = Run(tmp_path, 600)
    run.wait_for(50.0)
    victim = run.pid("obc-2")
    os.kill(victim, signal.SIGSTOP)  # it stops answering, but it is not dead
    code, _, err = run.finish()
    assert code == 0, err[-2000:]
    s = run.summary()
    events = s["supervision"]["events"]
    assert ("absent", "obc-2") in _events(s)
    restart = [e for e in events if e["event"] == "restarted"]
    assert restart and restart[0]["process"] == "obc-2" and restart[0]["reason"] == "hung"
    assert s["sim"]["counters"]["timeouts"] >= 1
    assert s["sim"]["t"] == pytest.approx(600.0)  # the run went on
    assert_no_process_left(run.out)


def test_flight_dynamics_killed(tmp_path):
    run = Run(tmp_path, 300)
    run.wait_for(60.0)
    os.kill(run.pid("sim"), signal.SIGKILL)
    code, _, err = run.finish(timeout=60)
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "flight-dynamics process ended" in lines[0], err
    s = run.summary()
    assert ("exited", "sim") in _events(s)
    assert s["processes"]["sim"]["exit_code"] == -signal.SIGKILL
    assert all(p["exit_code"] == 0 for name, p in s["processes"].items() if name != "sim")
    # Every log is readable up to the kill.
    traj = read_truth(run.out / "truth.csv", 3)
    assert traj.time_s[-1] >= 55.0
    for uav in (1, 2, 3):
        jr = read_journal(run.out / "journal" / f"uav-{uav}.journal")
        assert jr.stopped is None and jr.records[-1].kind == Kind.EVENT  # the exit event
    assert_no_process_left(run.out)


@pytest.mark.parametrize("when", ["starting", "flying"])
def test_ctrl_c_leaves_nothing_behind(tmp_path, when):
    run = Run(tmp_path, 600)
    if when == "starting":
        # Interrupt while the launcher is still starting its children: as soon as the first one
        # exists (how long the imports take before that depends on the machine's load).
        deadline = time.monotonic() + 60.0
        while not descendants(run.proc.pid):
            assert run.proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.005)
    else:
        run.wait_for(30.0)
    seen = descendants(run.proc.pid)
    run.proc.send_signal(signal.SIGINT)
    code, _, err = run.finish(timeout=60)
    assert code == 130, err[-2000:]
    assert_no_process_left(run.out, also=seen)
    if when == "flying":
        s = run.summary()
        assert s["interrupted"] is True
        for uav in (1, 2, 3):
            jr = read_journal(run.out / "journal" / f"uav-{uav}.journal")
            assert jr.stopped is None and json.loads(jr.records[-1].payload)["event"] == "exit"


def test_realtime_frames_sent_late_are_events_a_ground_station_shows(tmp_path):
    from groundstation.web.live import supervision_text

    run = Run(tmp_path, 40, "--realtime", "--speed", "4")
    run.wait_for(8.0, timeout=60.0)
    sim = run.pid("sim")
    os.kill(sim, signal.SIGSTOP)  # a machine that stalls for one second of wall time
    time.sleep(1.0)
    os.kill(sim, signal.SIGCONT)
    code, _, err = run.finish(timeout=120)
    assert code == 0, err[-2000:]
    events = json.loads((run.out / "events.json").read_text())
    missed = [e for e in events if e["event"] == "missed-frames"]
    assert missed and all(e["process"] == "sim" for e in missed)
    counted = json.loads((run.out / "sim-result.json").read_text())["counters"]["missed_frames"]
    # Every one is in events.json (the last ones with the sim's result), at most one event
    # per 5 s of wall time while the run flies.
    assert sum(e["frames"] for e in missed) == missed[-1]["total"] == counted
    assert all(b["wall_s"] - a["wall_s"] >= 4.9 for a, b in
               zip(missed[:-2], missed[1:-1], strict=True))
    # A 1 s stall at x4 puts 4 s of sim (200 frames of 20 ms) behind the wall clock.
    assert counted >= 150
    text = supervision_text(missed[-1])
    assert text.startswith("sim missed-frames at sim t = ") and f"total={counted}" in text
    assert_no_process_left(run.out)
