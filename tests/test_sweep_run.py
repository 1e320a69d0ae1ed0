"""`swarm sweep` end to end: the fast path against `swarm simulate` run by run, Ctrl-C and
--resume, a worker killed mid-sweep, and `swarm sweep rerun` of a unicycle row."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from numpy.testing import assert_allclose
from sweep_util import intrinsic, read_rows

from swarm.flight.metrics import METRIC_COLUMNS, unicycle_metrics
from swarm.flight.simulate import simulate
from swarm.runs import modes, report
from swarm.sweep import rows, stats
from swarm.sweep import spec as spec_mod

ROOT = Path(__file__).resolve().parents[1]
# Figs. 6-8's fragile gains: some starts encircle, some do not.
SMALL = {
    "name": "fig6-small",
    "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
    "level": "unicycle",
    "seed": 5,
    "runs": 12,
    "vary": {"agents.initial": {"random": {"half_width": 300}}, "agents.k": [0.2, 0.25]},
}
# Long enough to interrupt: 2 x 30 Table I runs of 1500 s, two runs per task.
LONG_RUNS = 120  # runs x the two values of agents.k
LONG = {
    "name": "table1-long",
    "base": str(ROOT / "scenarios" / "paper-table1-d3.yaml"),
    "level": "unicycle",
    "seed": 9,
    # enough runs that the sweep cannot finish between the test's look at runs.csv and its
    # signal, even on a loaded machine where finished batches arrive together
    "runs": 60,
    "vary": {"agents.initial": {"random": {"half_width": 300}}, "agents.k": [0.1, 0.12]},
}


def write(tmp: Path, data: dict) -> Path:
    path = tmp / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def swarm(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def close(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=0, abs_tol=1e-6)
    return a == b


def test_fast_path_rows_equal_swarm_simulate_run_by_run(tmp_path):
    sweep_file = write(tmp_path, SMALL)
    out = tmp_path / "sweep"
    proc = swarm("sweep", str(sweep_file), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    got = read_rows(out)
    assert sorted(got) == [f"c{c:02d}-{i:05d}" for c in range(2) for i in range(12)]
    spec = spec_mod.load(out / "sweep.yaml")
    settled = 0
    for rid, row in got.items():
        run = spec.find(rid)
        scn = run.scenario
        traj = simulate(scn)
        a = scn.agents
        # what `swarm simulate` writes: rundir.write_summary's analysis, modes by design
        ref = unicycle_metrics(traj, report.summary(
            scn.name, scn.model, traj, scn.target_en_m, list(a.rho), a.k, a.speed_mps,
            scn.duration_s, None, modes.by_design(scn, traj), tuple(a.sees_target)))
        for col in METRIC_COLUMNS:  # to 1e-6 deg and 1e-6 m, as the issue asks
            assert close(row[col], ref[col]), (rid, col, row[col], ref[col])
        assert row["agents.k"] == a.k and row["error"] is None
        assert_allclose(row["initial"], [[e, n, math.degrees(h)]
                                         for e, n, h in scn.initial_states()], atol=1e-9)
        settled += row["settled"]
    # These gains encircle from some starts only: the sweep must see both outcomes.
    assert 0 < settled < len(got)
    cells = json.loads((out / "cells.json").read_text())
    assert [c["runs"] for c in cells] == [12, 12]
    assert sum(c["settled"] for c in cells) == settled
    for c in cells:  # every share with its Wilson interval; the median inside its bootstrap's
        assert c["p_settled_ci"] == list(stats.wilson(c["settled"], 12))
        for d in c["d"].values():
            assert d["share_ci"] == list(stats.wilson(d["runs"], 12))
        mine = [r for r in got.values() if r["cell"] == c["cell"]]
        assert c["closer_than_m"]["5"]["runs"] == sum(r["min_distance_m"] < 5 for r in mine)
        lo, hi = c["settling_time_median_ci_s"]
        assert lo <= c["settling_time_median_s"] <= hi
    written = ("summary.md", "d-distribution.png", "settling-time.png", "p-settled-intervals.png",
               "closest-approach.png", "end-centre.png")
    for f in written:
        assert (out / f).stat().st_size > 0
    # `swarm sweep report` writes the same cells.json and every plot again from runs.csv alone.
    first = (out / "cells.json").read_text()
    for f in ("cells.json", *written):
        (out / f).unlink()
    again = swarm("sweep", "report", str(out))
    assert again.returncode == 0, again.stderr
    assert (out / "cells.json").read_text() == first
    assert all((out / f).stat().st_size > 0 for f in written)
    # The sweep's run time is the rows' own, not the last invocation's (which may be a --resume).
    run_wall_s = sum(row["wall_s"] for row in got.values())
    assert f"took {run_wall_s:.0f} s of wall time in all" in (out / "summary.md").read_text()

    # `swarm simulate` of one run's scenario file gives that row's formation.
    rid = next(r for r, row in got.items() if row["settled"])
    scn_file = tmp_path / "one.yaml"
    scn_file.write_text(yaml.safe_dump(spec.find(rid).mapping))
    sim = swarm("simulate", str(scn_file), "--out", str(tmp_path / "one"), "--quiet")
    assert sim.returncode == 0, sim.stderr
    summary = json.loads((tmp_path / "one" / "summary.json").read_text())
    from swarm.flight.metrics import fallback_share_of, metrics

    # the closest approach too: summary.json's measured block carries it
    from_file = metrics(summary, summary["measured"], fallback_share_of(summary),
                        (got[rid]["end_centre_east_m"], got[rid]["end_centre_north_m"]))
    for col in METRIC_COLUMNS:
        assert close(from_file[col], got[rid][col]), (col, from_file[col], got[rid][col])

    # `swarm sweep rerun` turns the row into a run directory whose summary is the row.
    again = swarm("sweep", "rerun", str(out), rid, "--out", str(tmp_path / "rerun"))
    assert again.returncode == 0, again.stdout + again.stderr
    assert "reproduces the sweep's row" in again.stdout
    for f in ("truth.csv", "summary.json", "trajectory.png", "scenario.yaml"):
        assert (tmp_path / "rerun" / f).stat().st_size > 0


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> dict[str, dict]:
    tmp = tmp_path_factory.mktemp("ref")
    proc = swarm("sweep", str(write(tmp, LONG)), "--out", str(tmp / "sweep"), "--quiet",
                 "--batch", "2")
    assert proc.returncode == 0, proc.stderr
    return read_rows(tmp / "sweep")


def wait_rows(path: Path, at_least: int, proc: subprocess.Popen, timeout_s: float = 300) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().count("\n") > at_least:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"fewer than {at_least} rows in {path} after {timeout_s} s")


def test_ctrl_c_then_resume_gives_the_rows_of_an_uninterrupted_sweep(tmp_path, uninterrupted):
    sweep_file = write(tmp_path, LONG)
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "swarm.cli", "sweep", str(sweep_file), "--out", str(out),
           "--quiet", "--batch", "2"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        wait_rows(out / "runs.csv", 6, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err, err
    partial = read_rows(out)
    assert 6 <= len(partial) < LONG_RUNS
    assert intrinsic(partial) == {k: v for k, v in intrinsic(uninterrupted).items()
                                  if k in partial}
    # Without --resume the directory is refused; with it only the missing runs fly.
    refused = swarm("sweep", str(sweep_file), "--out", str(out), "--quiet")
    assert refused.returncode == 2 and "--resume" in refused.stderr
    resumed = swarm("sweep", str(sweep_file), "--out", str(out), "--quiet", "--resume",
                    "--batch", "2")
    assert resumed.returncode == 0, resumed.stderr
    final = read_rows(out)
    assert intrinsic(final) == intrinsic(uninterrupted)
    # The file is in run-id order, each run once.
    ids = [line.split(",", 1)[0] for line in (out / "runs.csv").read_text().splitlines()[1:]]
    assert ids == sorted(uninterrupted)


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=open(log, "w"), stderr=subprocess.STDOUT,  # noqa: SIM115
                            start_new_session=True)


def test_a_worker_killed_mid_sweep_loses_and_doubles_nothing(tmp_path, uninterrupted):
    dask = str(Path(sys.executable).parent / "dask")
    sched_file = tmp_path / "scheduler.json"
    procs = [_start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(sched_file)],
                    tmp_path / "scheduler.log")]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for i in range(2):
            procs.append(_start([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                 "--no-nanny", "--no-dashboard", "--name", f"w{i}"],
                                tmp_path / f"worker{i}.log"))
        out = tmp_path / "sweep"
        sweep = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "sweep", str(write(tmp_path, LONG)), "--out",
             str(out), "--quiet", "--batch", "2", "--scheduler", address], cwd=ROOT,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        deadline = time.monotonic() + 300
        while len({r["worker"] for r in read_rows(out).values()}) < 2 if (
                out / "runs.csv").exists() else True:
            assert sweep.poll() is None and time.monotonic() < deadline, sweep.communicate()
            time.sleep(0.05)
        procs[1].kill()  # SIGKILL: the worker's tasks in flight are lost with it
        _, err = sweep.communicate(timeout=600)
        assert sweep.returncode == 0, err
        final = read_rows(out)
        assert intrinsic(final) == intrinsic(uninterrupted)
        ids = [line.split(",", 1)[0] for line in (out / "runs.csv").read_text().splitlines()[1:]]
        assert len(ids) == len(set(ids)) == LONG_RUNS
        workers = {r["worker"] for r in final.values()}
        assert len(workers) == 2  # both flew runs before one was killed
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


def test_a_run_that_keeps_failing_is_retried_once_and_recorded_with_its_error(tmp_path):
    from swarm.sweep import engine

    key = tmp_path / "key.txt"
    key.write_text("a passphrase for the test\n")
    base = yaml.safe_load((ROOT / "scenarios" / "paper-fig6-three.yaml").read_text())
    base["signing"] = {"key_file": str(key)}
    spec = spec_mod.from_mapping({"name": "failing", "base": base, "level": "unicycle",
                                  "seed": 1, "runs": 3, "set": {"duration": 100}})
    key.unlink()  # valid when checked; every worker that rebuilds a run now fails
    got = engine.execute(spec, tmp_path / "sweep", workers=1)
    assert sorted(got) == ["c00-00000", "c00-00001", "c00-00002"]
    for row in got.values():
        assert row["error"].startswith("failed 2 times; last: ConfigError"), row["error"]
        assert "signing.key_file" in row["error"] and row["d"] is None
    log = rows.RowLog(tmp_path / "sweep" / "runs.csv", rows.columns(spec.varied_paths))
    assert log.read() == got  # recorded, durably


@pytest.mark.slow
def test_a_rig_sweep_keeps_rows_and_summaries_or_with_keep_all_the_run_directories(tmp_path):
    data = {"name": "keep", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
            "level": "rig", "seed": 2, "runs": 1, "set": {"duration": 10}, "keep": "all",
            "vary": {"agents.initial": {"random": {"half_width": 200}}}}
    out = tmp_path / "sweep"
    proc = swarm("sweep", str(write(tmp_path, data)), "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    row = read_rows(out)["c00-00000"]
    kept = out / "runs" / "c00-00000"
    summary = json.loads((kept / "summary.json").read_text())
    assert json.loads((out / "summaries" / "c00-00000.json").read_text()) == summary
    assert summary["measured"]["d"] == row["d"] and summary["duration_s"] == 10
    # the rig level flies lockstep: no realtime verdict; the worker's version flew the row
    assert row["realtime_held"] is None and summary["realtime"]["reason"] == "lockstep"
    assert row["version"] == summary["provenance"]["version"]
    assert (kept / "logs" / "sim.log").exists()
    for f in ("truth.csv", "journal/uav-1.journal", "journal/uav-3.journal", "link-stats.json"):
        assert (kept / f).stat().st_size > 0, f
    replay = swarm("replay", str(kept))
    assert replay.returncode == 0, replay.stdout + replay.stderr


def _sweep_processes() -> list[str]:
    out = subprocess.run(["pgrep", "-af", "/tmp/sweep-"], capture_output=True, text=True)
    return [line for line in out.stdout.splitlines() if "pgrep" not in line]


@pytest.mark.slow
def test_a_killed_rig_sweep_leaves_no_process_and_resumes(tmp_path):
    data = {"name": "crash", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
            "level": "rig", "seed": 3, "runs": 1,
            "vary": {"agents.initial": {"random": {"half_width": 200}},
                     "duration": [20, 600]}}  # c00 done quickly, c01 in flight when killed
    sweep_file = write(tmp_path, data)
    out = tmp_path / "sweep"
    driver = subprocess.Popen([sys.executable, "-m", "swarm.cli", "sweep", str(sweep_file),
                               "--out", str(out), "--quiet", "--workers", "1"], cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_rows(out / "runs.csv", 1, driver)  # the first run done, the second in flight
        deadline = time.monotonic() + 120
        while not _sweep_processes():
            assert time.monotonic() < deadline and driver.poll() is None
            time.sleep(0.1)
    finally:
        driver.kill()  # SIGKILL: the driver cannot clean up; its workers and runs must go too
        driver.communicate(timeout=60)
    deadline = time.monotonic() + 5
    while _sweep_processes() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _sweep_processes() == []  # the 600 s run did not fly on, orphaned
    assert list(read_rows(out)) == ["c00-00000"]
    resumed = swarm("sweep", str(sweep_file), "--out", str(out), "--quiet", "--resume")
    assert resumed.returncode == 0, resumed.stderr
    final = read_rows(out)
    assert sorted(final) == ["c00-00000", "c01-00000"]
    assert all(r["error"] is None and r["d"] is not None for r in final.values())
