"""A full disk (issue 14, item 5): `swarm run` with --out on a 3 MB tmpfs stops with one line
naming the file it could not write and why, leaves every file it wrote before readable, and
`swarm report` works on what is there or names in one line what it cannot write.

Mounting a tmpfs needs root (`mount -t tmpfs -o size=3m`); elsewhere the test is skipped with
the reason. The 6-DOF three-UAV scenario fills 3 MB in about 180 s of sim time (journals
about 5.5 KB per UAV-second, truth.csv 0.25 KB), a few seconds of wall time in lockstep.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from sitl_util import assert_no_process_left, scenario_copy, swarm

from obc import journal
from swarm.runs.trajectory import read_truth

SIZE = "3m"


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a {SIZE} tmpfs: {done.stderr.strip() or done.returncode}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], capture_output=True)


def one_line(text: str) -> str:
    assert text.count("\n") == 1 and "Traceback" not in text, text
    return text.strip()


@pytest.mark.slow  # a 180 s lockstep flight until the disk is full, then report and replay
def test_a_full_disk_stops_the_run_in_one_line_and_keeps_what_was_written(
        tmp_path: Path, small_disk: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig7-sixdof")
    run = small_disk / "run"
    proc = swarm("run", str(scn), "--duration", "900", "--out", str(run), "--quiet",
                 timeout=600)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    line = one_line(proc.stderr)
    assert line.startswith(f"swarm run: cannot write {run}/"), line
    assert "No space left on device; the run stopped at sim time " in line
    assert f"swarm report {run}" in line
    assert shutil.disk_usage(small_disk).free < 64 * 1024  # it was full
    assert_no_process_left(run)

    # every file written before is readable: journals up to a whole block (a torn tail at
    # most, no damage), ground truth up to its last whole sample, the JSON side files
    t_stop = float(line.split("sim time ")[1].split(" s")[0])
    for uav in (1, 2, 3):
        jr = journal.read(run / "journal" / f"uav-{uav}.journal")
        assert jr.gaps == [] and jr.records, (uav, jr.integrity())
        assert jr.records[-1].time_us * 1e-6 > 60.0
    traj = read_truth(run / "truth.csv", 3)
    assert 60.0 < traj.time_s[-1] <= t_stop + 1.0
    for name in ("events.json", "endpoints.json"):
        json.loads((run / name).read_text())
    assert not list(run.rglob("*.tmp*"))  # no half-written temporary file left behind

    # report on what is there: the table, and one line naming the file it cannot write
    rep = swarm("report", str(run), timeout=300)
    assert rep.returncode == 1, rep.stderr
    assert one_line(rep.stderr).startswith(f"swarm report: cannot write {run}/")
    assert "No space left on device" in rep.stderr
    assert "simulated" in rep.stdout  # the comparison table was computed and printed
    assert not (run / "summary.json").exists() or json.loads((run / "summary.json").read_text())

    # the journals replay as far as they go (a tail cut by the full disk is a torn tail)
    rep = swarm("replay", str(run), timeout=300)
    assert rep.returncode == 0, rep.stdout + rep.stderr
    assert rep.stdout.count(": identical: ") == 3

    # with room again, the report writes everything
    grown = subprocess.run(["mount", "-o", "remount,size=16m", str(small_disk)],
                           capture_output=True, text=True)
    assert grown.returncode == 0, grown.stderr
    rep = swarm("report", str(run), timeout=300)
    assert rep.returncode == 0, rep.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["duration_s"] == pytest.approx(float(traj.time_s[-1]))
    # run.json, if the launcher could still write it, says why the run stopped; else the run
    # reads as one that never finished
    assert summary.get("write_failed", "cannot write ").startswith("cannot write ")
    assert summary["interrupted"] or "write_failed" in summary
    assert {summary["journals"][f"uav-{u}"]["status"] for u in (1, 2, 3)} <= {"intact",
                                                                            "cut short"}
