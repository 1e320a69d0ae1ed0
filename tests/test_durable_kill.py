"""Durable logs: a run whose whole process tree is killed with SIGKILL mid-flight leaves every
log readable up to its last complete record, and `swarm report` and `swarm replay` work on it
(about 10 s).

What a SIGKILL loses (none of it is a partial record; each writer hands whole blocks or lines
to the kernel with one write): the journals, what the OBC gathered since its last flush (every
JOURNAL_FLUSH_S of wall time, obc/process.py); truth.csv, what the sim gathered since its last
flush (every 0.2 s of wall time, sim/process.py); in sim time that is those wall times times
the run's speed (at 40x real time, 2 s and 8 s). The tlogs are written from the journals
afterwards (`swarm tlog`), so they hold what the journals hold. The files written only at a
clean exit:
link-stats.json (the radio network's counters: it writes them on exit or SIGUSR1),
sim-result.json and run.json (the launcher's, at the end of the run), and each OBC's exit
record (its I/O statistics and drop counters).
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import pytest
from gcs_rig import Rig
from pymavlink import mavutil
from sitl_util import assert_no_process_left, pid_alive, scenario_copy, swarm

from obc import journal
from obc.journal import Channel, Kind
from obc.process import JOURNAL_FLUSH_S
from swarm.runs.trajectory import read_truth

KILL_AT_S = 40.0  # long enough to see truth.csv grow a few times (its speed, below)


def tlog_records(path: Path) -> tuple[int, int]:
    """(whole records, bytes after the last whole record) of a tlog, parsed by its layout."""
    data = path.read_bytes()
    pos = records = 0
    while pos + 8 + 12 <= len(data):
        length = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0)
        if pos + 8 + length > len(data):
            break
        pos += 8 + length
        records += 1
    return records, len(data) - pos


def fly_to(rig: Rig, t_s: float, timeout_s: float = 120.0) -> float:
    """Wait until the run's sim time reaches `t_s`; return its speed (sim s per wall s), from
    the moments truth.csv grew (the sim flushes it every 0.2 s of wall time)."""
    grew: list[tuple[float, float]] = []
    deadline = time.monotonic() + timeout_s
    last = rig.sim_time()
    while last < t_s:
        assert rig.proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.002)
        now = rig.sim_time()
        if now != last:
            grew.append((time.monotonic(), now))
            last = now
    assert len(grew) >= 3, grew
    (w0, s0), (w1, s1) = grew[0], grew[-1]
    return (s1 - s0) / (w1 - w0)


def test_sigkill_of_the_whole_run_leaves_readable_logs(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig6-three", duration=1000)
    rig = Rig(scn, tmp_path / "run", "--lockstep")
    run = rig.out
    try:
        ends = rig.wait_started()
        speed = fly_to(rig, KILL_AT_S)
        pids = [pid for pid in ends["pids"].values() if pid] + [rig.proc.pid]
        for pid in pids:  # children first, the launcher last: nobody gets to clean up
            os.kill(pid, signal.SIGKILL)
        rig.proc.wait(10)
        deadline = time.monotonic() + 5
        while any(pid_alive(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        if rig.proc.poll() is None:
            rig.proc.kill()
        rig.proc.communicate()
    assert_no_process_left(run)

    traj = read_truth(run / "truth.csv", 3)
    t_truth = float(traj.time_s[-1])
    assert KILL_AT_S <= t_truth < 900

    last_frames = {}
    for uav in (1, 2, 3):
        j = journal.read(run / "journal" / f"uav-{uav}.journal")
        assert j.stopped is None, f"UAV {uav}: the journal ends inside a record: {j.stopped}"
        kinds = {r.kind for r in j.records}
        assert kinds == {Kind.INPUT, Kind.OUTPUT, Kind.EVENT}
        assert json.loads([r for r in j.records if r.kind == Kind.EVENT][-1].payload)[
            "event"] != "exit"  # killed: no exit record
        last_frame = max(r.time_us for r in j.records
                         if r.kind == Kind.OUTPUT and r.channel == Channel.SIM) * 1e-6
        # the journal's last flush was at most JOURNAL_FLUSH_S of wall time before the kill,
        # plus one pass of the OBC's loop a loaded machine may delay by as much again (the
        # speed measured over 40 s of flight, give or take 25 %); truth.csv's at most 0.2 s
        assert last_frame >= t_truth - 2 * 1.25 * speed * JOURNAL_FLUSH_S - 0.1, \
            (uav, last_frame, t_truth, speed)
        last_frames[uav] = last_frame

    written = swarm("tlog", str(run), timeout=120)
    assert written.returncode == 0, written.stderr
    for uav in (1, 2, 3):
        tlog = run / "tlog" / f"uav-{uav}.tlog"
        records, tail = tlog_records(tlog)
        assert tail == 0, f"UAV {uav}: the tlog ends inside a record ({tail} bytes)"
        conn = mavutil.mavlink_connection(str(tlog), dialect="common")
        read = 0
        last = None
        while (msg := conn.recv_match()) is not None:
            assert msg.get_type() != "BAD_DATA"
            read += 1
            last = msg
        conn.close()
        assert read == records > 2 * 50 * KILL_AT_S
        # the tlog is written from the journal: it ends with the journal's last answer
        assert last is not None and getattr(last, "time_usec", 0) * 1e-6 == \
            pytest.approx(last_frames[uav], abs=1e-6), (uav, last, last_frames[uav])

    for log in (run / "logs").glob("*.log"):
        log.read_text(encoding="utf-8")
    assert isinstance(json.loads((run / "events.json").read_text()), list)
    assert not (run / "run.json").exists() and not (run / "sim-result.json").exists()

    report = swarm("report", str(run), timeout=120)
    assert report.returncode == 0, report.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["duration_s"] == t_truth
    replayed = swarm("replay", str(run), timeout=120)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    lines = replayed.stdout.strip().splitlines()
    assert len(lines) == 3 and all(": identical: " in line and "no exit record" in line
                                   for line in lines)
