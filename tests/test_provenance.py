"""What software made a result (issue 24 item 1): `swarm --version`, the provenance blocks of a
run (run.json, summary.json, every journal's header, beside what replay compares) and of a
sweep (sweep.yaml, cells.json, runs.csv's version column), and `--resume` of a sweep flown by
another version: refused in one line unless --allow-mixed, then every row names its version.

The git fields are checked against git itself, on this checkout and on a scratch repository.
"""

from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
import yaml
from sitl_util import assert_no_process_left, scenario_copy
from sweep_util import read_rows

from obc import journal, provenance
from swarm.sweep import rows

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / "sixdof-3"
GIT = shutil.which("git")
needs_git = pytest.mark.skipif(GIT is None, reason="no git on this machine")


def swarm(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t",
                           *args], check=True, capture_output=True, text=True).stdout.strip()


@needs_git
def test_the_commit_and_dirty_flag_are_what_git_says(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    repo.mkdir()
    _git(repo, "init", "-q")
    assert provenance.git_state(repo) == (None, None)  # no commit yet
    (repo / "a.txt").write_text("one\n")
    _git(repo, "add", "a.txt")
    _git(repo, "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "HEAD")
    assert provenance.git_state(repo) == (head, False)
    (repo / "new.txt").write_text("untracked\n")  # not part of the code that ran
    assert provenance.git_state(repo) == (head, False)
    (repo / "a.txt").write_text("two\n")
    assert provenance.git_state(repo) == (head, True)
    p = provenance.collect(repo)
    assert p.git_commit == head and p.git_dirty is True
    assert p.version == f"{metadata.version('swarm-hils')}+g{head[:12]}.dirty"


def test_without_a_checkout_or_without_git_the_commit_is_null(tmp_path: Path,
                                                               monkeypatch) -> None:
    p = provenance.collect(tmp_path)  # an installed copy: no .git beside the package
    assert (p.git_commit, p.git_dirty) == (None, None)
    assert p.version == p.swarm_hils == metadata.version("swarm-hils")
    assert p.python == platform.python_version() and p.host == platform.node()
    assert p.numpy == metadata.version("numpy") and p.dask == metadata.version("dask")
    (tmp_path / ".git").mkdir()
    monkeypatch.setenv("PATH", str(tmp_path))  # a companion computer without git
    assert provenance.collect(tmp_path).git_commit is None


@needs_git
def test_swarm_version_names_this_checkout() -> None:
    proc = swarm("--version")
    assert proc.returncode == 0 and proc.stderr == ""
    head = _git(ROOT, "rev-parse", "HEAD")
    dirty = _git(ROOT, "status", "--porcelain", "--untracked-files=no") != ""
    version = f"{metadata.version('swarm-hils')}+g{head[:12]}" + (".dirty" if dirty else "")
    assert proc.stdout.startswith(f"swarm-hils {version} (git {head}")
    assert f"Python {platform.python_version()}, numpy {metadata.version('numpy')}, " \
           f"pymavlink {metadata.version('pymavlink')}, Dask {metadata.version('dask')}" \
           in proc.stdout


def test_a_journal_keeps_its_provenance_apart_from_its_header(tmp_path: Path) -> None:
    header = {"config": {"sysid": 1}, "params": {}, "format": journal.HEADER_FORMAT}
    block = provenance.current().to_dict()
    w = journal.JournalWriter(tmp_path / "a.journal", header, block)
    w.add(journal.Kind.EVENT, journal.Channel.NONE, 0, b"{}")
    w.flush()
    jr = journal.read(tmp_path / "a.journal")
    assert jr.header == header and jr.provenance == block and len(jr.records) == 1
    # a journal of before: no provenance, the same header
    kept = journal.read(GOLDEN / "journal" / "uav-1.journal")
    assert kept.provenance is None and "provenance" not in kept.header
    assert provenance.version_of(kept.provenance) == provenance.UNKNOWN


@pytest.mark.slow
def test_a_run_names_the_software_that_made_it(tmp_path: Path) -> None:
    """A 10 s lockstep run of three UAVs (a few seconds)."""
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    out = tmp_path / "run"
    proc = swarm("run", str(scn), "--out", str(out), "--quiet", "--duration", "10")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(out)
    here = provenance.current().to_dict()  # this test runs the same checkout on this host
    run = json.loads((out / "run.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert run["provenance"] == summary["provenance"] == here
    for uav in (1, 2, 3):
        jr = journal.read(out / "journal" / f"uav-{uav}.journal")
        assert jr.provenance == here and "provenance" not in jr.header
    assert summary["realtime"]["held"] is None and summary["realtime"]["reason"] == "lockstep"
    replayed = swarm("replay", str(out))
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    lines = replayed.stdout.strip().splitlines()
    assert len(lines) == 3 and all(
        ln.endswith(f"; recorded by swarm-hils {here['version']}, replayed by swarm-hils "
                    f"{here['version']}") for ln in lines), lines
    # swarm report keeps the run's provenance (run.json's), whoever regenerates the summary
    run["provenance"] = dict(here, version="0.0.1", git_commit=None)
    (out / "run.json").write_text(json.dumps(run))
    assert swarm("report", str(out)).returncode == 0
    assert json.loads((out / "summary.json").read_text())["provenance"]["version"] == "0.0.1"


def _sweep_file(tmp: Path) -> Path:
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump({
        "name": "tiny", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
        "level": "unicycle", "seed": 3, "runs": 4, "set": {"duration": 60},
        "vary": {"agents.initial": {"random": {"half_width": 300}}}}))
    return path


@pytest.mark.slow
def test_resume_of_a_sweep_flown_by_another_version_refuses_unless_allowed(
        tmp_path: Path) -> None:
    """Three `swarm sweep` of four 60 s unicycle runs on one local worker (a few s each)."""
    sweep, out = _sweep_file(tmp_path), tmp_path / "sweep"
    this = provenance.current()
    first = swarm("sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet")
    assert first.returncode == 0, first.stderr[-2000:]
    flown = read_rows(out)
    assert len(flown) == 4 and {r["version"] for r in flown.values()} == {this.version}
    assert yaml.safe_load((out / "sweep.yaml").read_text())["provenance"] == this.to_dict()
    cells = json.loads((out / "cells.json").read_text())
    assert [c["provenance"] for c in cells] == [this.to_dict()]
    # as if another version had flown three of them and been stopped before the fourth
    table = list(csv.reader((out / "runs.csv").read_text().splitlines()))
    at = table[0].index("version")
    for values in table[1:4]:
        values[at] = "0.0.9"
    with open(out / "runs.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(table[:4])
    missing = table[4][0]
    before = (out / "runs.csv").read_bytes(), (out / "sweep.yaml").read_bytes()

    refused = swarm("sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet",
                    "--resume")
    assert refused.returncode == 2 and refused.stdout == ""
    assert refused.stderr.count("\n") == 1 and "flown by swarm-hils 0.0.9;" in refused.stderr
    assert f"this is swarm-hils {this.version}: add --allow-mixed" in refused.stderr
    assert ((out / "runs.csv").read_bytes(), (out / "sweep.yaml").read_bytes()) == before

    mixed = swarm("sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet",
                  "--resume", "--allow-mixed")
    assert mixed.returncode == 0, mixed.stderr[-2000:]
    after = read_rows(out)
    versions = {rid: r["version"] for rid, r in after.items()}
    assert sorted(versions.values()) == ["0.0.9"] * 3 + [this.version]
    assert versions[missing] == this.version
    assert after[missing]["d"] == flown[missing]["d"]  # the same run, flown again


def test_rows_of_a_sweep_from_before_the_version_column_read_with_it_null(
        tmp_path: Path) -> None:
    cols = rows.columns([])
    old = [c for c in cols if c not in ("version", "realtime_held")]
    path = tmp_path / "runs.csv"
    row = {"run_id": "c00-00000", "cell": "c00", "index": 0, "seed": 7, "d": 1}
    path.write_text(",".join(old) + "\n" + rows.encode(row, old))
    log = rows.RowLog(path, cols)
    (got,) = log.read().values()
    assert log.older and got["version"] is None and got["seed"] == 7 and got["d"] == 1
    log.rewrite_sorted({got["run_id"]: got})
    again = rows.RowLog(path, cols)
    assert again.read() == {"c00-00000": got} and not again.older
    path.write_text("run_id,nonsense\nc00-00000,1\n")  # another sweep's file: still refused
    with pytest.raises(ValueError, match="its columns are not this sweep's"):
        rows.RowLog(path, cols).read()
