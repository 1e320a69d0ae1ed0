"""Whether a realtime run held real time (issue 24 item 2): summary.json's `realtime` verdict.

The verdict is a pure function of the sim's counts and the steal share (swarm/runs/realtime.py),
checked here on the runs its bounds come from (docs/radio.md, docs/multihost.md); the steal
share comes from /proc/stat (swarm/rig/steal.py); and two short realtime rig runs of three UAVs
check it end to end: a quiet one holds real time, one whose OBC is held back for a second of
wall time (SIGSTOP, as tests/test_faults.py does) does not, and `swarm run` says so in one line.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from sitl_util import assert_no_process_left
from test_faults import Run

from swarm.rig import steal
from swarm.runs import realtime
from swarm.runs.realtime import LATE_MAX, STEAL_MAX, judge


def _counters(frames: int, missed: int = 0, late: int = 0) -> dict[str, int]:
    return {"frames": frames, "missed_frames": missed, "late_answers": late, "timeouts": 0}


def test_the_fifty_uav_runs_whose_formation_broke_did_not_hold_real_time() -> None:
    # docs/radio.md: 50 UAVs, realtime x1, 75 s (3750 frames, 187 500 answers): 1.1-3.5 % of
    # the answers late and 0-6 frames missed; the formation broke in three of five runs
    for late_share, missed in ((0.011, 0), (0.035, 6), (0.011, 6)):
        v = judge(False, _counters(3750, missed, round(late_share * 50 * 3750)), 50, 0.0)
        assert v.held is False and "answers came a frame late" in v.reason, v
        assert v.late_answer_share == pytest.approx(late_share, abs=1e-5)
    # the same at half speed: no answer late, no frame missed
    assert judge(False, _counters(3750), 50, 0.0).held is True


def test_the_thirty_uav_runs_that_kept_the_schedule_held_real_time() -> None:
    # docs/multihost.md: 120 s over two hosts (6000 frames, 180 000 answers), 4-885 answers late,
    # no frame missed; a run at 2.7 % steal missed 11 frames
    for late in (4, 885):
        v = judge(False, _counters(6000, 0, late), 30, 0.01)
        assert v.held is True and v.reason.endswith("within the bounds"), v
    v = judge(False, _counters(6000, 11, 885), 30, 0.027)
    assert v.held is False
    assert v.reason == ("11 of 6000 frames went out more than a frame period late (more than "
                        "0.1%); the machine's host took 2.7% of the CPU (steal, more than 2%)")


def test_each_bound_alone_decides_and_lockstep_has_no_verdict() -> None:
    frames, n = 10_000, 4
    assert judge(False, _counters(frames, missed=10), n, None).held is True  # 0.1 %: at it
    assert judge(False, _counters(frames, missed=11), n, None).held is False
    at = int(LATE_MAX * n * frames)
    assert judge(False, _counters(frames, late=at), n, 0.0).held is True
    assert judge(False, _counters(frames, late=at + 1), n, 0.0).held is False
    assert judge(False, _counters(frames), n, STEAL_MAX).held is True
    v = judge(False, _counters(frames), n, STEAL_MAX + 0.001)
    assert v.held is False and v.reason.startswith("the machine's host took 2.1% of the CPU")
    assert judge(False, _counters(frames), n, None).reason.endswith(
        "steal unknown: within the bounds")
    lock = judge(True, _counters(frames, late=500), n, 0.0)
    assert lock.held is None and lock.reason == realtime.LOCKSTEP
    assert lock.late_answer_share == pytest.approx(500 / (n * frames))
    none = judge(False, None, n, None)
    assert none.held is None and "no sim counters" in none.reason
    assert set(lock.to_dict()) == {"held", "missed_frames", "late_answer_share", "steal_share",
                                   "reason"}


def test_the_steal_share_is_read_from_proc_stat(tmp_path: Path) -> None:
    stat = tmp_path / "stat"
    # user nice system idle iowait irq softirq steal guest guest_nice
    stat.write_text("cpu  100 0 50 800 10 0 5 35 0 0\ncpu0 1 2 3\n")
    start = steal.ticks(stat)
    assert start == (35, 1000)
    stat.write_text("cpu  200 0 100 1590 10 0 5 95 0 0\n")
    assert steal.share(start, steal.ticks(stat)) == pytest.approx(60 / 1000)
    assert steal.ticks(tmp_path / "missing") is None and steal.share(None, start) is None
    if steal.PROC_STAT.exists():  # this machine's: a share of all CPU time over a moment
        with steal.StealMeter() as m:
            time.sleep(0.05)
        assert m.fraction is None or 0.0 <= m.fraction <= 1.0


def _realtime_block(run: Run) -> dict:
    s = run.summary()
    counters = s["sim"]["counters"]
    rt = s["realtime"]
    print(f"realtime verdict: {rt}; counters {counters}")
    # the verdict's figures are the sim's own counts
    assert rt["missed_frames"] == counters["missed_frames"]
    assert rt["late_answer_share"] == pytest.approx(
        counters["late_answers"] / (3 * counters["frames"]))
    return rt


@pytest.mark.slow
def test_a_quiet_realtime_run_held_real_time(tmp_path: Path) -> None:
    run = Run(tmp_path, 10, "--realtime")
    code, _, err = run.finish(timeout=120)
    assert code == 0, err[-2000:]
    assert_no_process_left(run.out)
    rt = _realtime_block(run)
    if rt["held"] is False and rt["steal_share"] is not None and rt["steal_share"] > STEAL_MAX:
        pytest.skip(f"the machine's host took the CPU: {rt['reason']}")
    assert rt["held"] is True, rt
    assert "did not keep up" not in err


@pytest.mark.slow
def test_a_realtime_run_whose_obc_was_held_back_did_not_hold_real_time(tmp_path: Path) -> None:
    run = Run(tmp_path, 12, "--realtime")
    run.wait_for(5.0, timeout=60.0)
    victim = run.pid("obc-2")
    os.kill(victim, signal.SIGSTOP)  # its answers wait: 50 frames of 20 ms each
    time.sleep(1.0)
    os.kill(victim, signal.SIGCONT)
    code, _, err = run.finish(timeout=120)
    assert code == 0, err[-2000:]
    assert_no_process_left(run.out)
    rt = _realtime_block(run)
    # 50 of 3 x 600 answers late: 2.8 %; the sim itself kept its frames
    assert rt["held"] is False and rt["late_answer_share"] > LATE_MAX, rt
    assert "of the OBCs' answers came a frame late" in rt["reason"]
    warning = [line for line in err.splitlines() if "did not keep up" in line]
    assert warning == [f"swarm run: warning: realtime x1 did not keep up: {rt['reason']}; "
                       f"{realtime.ADVICE}"]
