"""The volume a default run writes (issue 14, item 6): the default scenario (paper-table1-d3,
7 UAVs, lockstep), shortened to 120 s, leaves at most 6 KB per UAV-second of journals and
ground truth (what grows with the run; before, the journals alone took 12 KB and the tlogs,
the same datagrams again, 9 KB), and nothing is stored twice (no tlog unless asked for). The
run still replays identically, and `swarm tlog` writes tlogs from the journals that pymavlink's
`mavlogdump.py` reads: every sensor frame and every answer.
"""

from __future__ import annotations

import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from sitl_util import assert_no_process_left, scenario_copy, swarm

from swarm.runs.volume import run_volume

N_UAVS = 7
DURATION_S = 120.0
FRAMES = int(DURATION_S * 50)
TARGET_KB_PER_UAV_S = 6.0  # issue 14


@pytest.mark.slow  # a 120 s lockstep run of seven UAVs, its replay and a mavlogdump pass
def test_the_default_run_is_within_the_volume_target_and_still_replays(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-table1-d3")
    run = tmp_path / "run"
    proc = swarm("run", str(scn), "--duration", str(DURATION_S), "--out", str(run), "--quiet",
                 timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(run)
    volume = run_volume(run, N_UAVS, DURATION_S)
    assert volume["tlog_bytes"] == 0 and not (run / "tlog").exists()
    assert volume["journal_bytes"] > 0
    assert volume["growing_kb_per_uav_s"] <= TARGET_KB_PER_UAV_S, volume

    replayed = swarm("replay", str(run), timeout=600)
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    lines = replayed.stdout.strip().splitlines()
    assert len(lines) == N_UAVS and all(": identical: " in line for line in lines)
    assert all(f"{FRAMES} frames" in line for line in lines)

    written = swarm("tlog", str(run), timeout=300)
    assert written.returncode == 0, written.stderr
    assert sorted(p.name for p in (run / "tlog").iterdir()) == sorted(
        f"uav-{u}.tlog" for u in range(1, N_UAVS + 1))
    dump = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run([sys.executable, str(dump), str(run / "tlog" / "uav-1.tlog")],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    # "2026-12-17 07:18:07.31: HIL_SENSOR {time_usec : 0, ...}"
    counts = Counter(line.split(": ", 1)[1].split(" ", 1)[0]
                     for line in out.stdout.splitlines() if ": " in line)
    assert counts["HIL_SENSOR"] == FRAMES and counts["HIL_ACTUATOR_CONTROLS"] == FRAMES
    assert abs(counts["HIL_GPS"] - DURATION_S * 5) <= 1
    assert abs(counts["LANDING_TARGET"] - DURATION_S) <= 1  # the 1 Hz vision sensor
    assert "BAD_DATA" not in counts
