"""`runs: {until: ...}`: runs are added per cell in steps until P(settled)'s Wilson interval is
narrow enough; the stop is the same for one worker or two, and for a sweep that lost runs and
was resumed."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from sweep_util import intrinsic

from swarm.scenario.schema import ConfigError
from swarm.sweep import engine, rows, stats
from swarm.sweep import spec as spec_mod
from swarm.sweep.schedule import Until

ROOT = Path(__file__).resolve().parents[1]
UNTIL = {"until": {"p_settled_halfwidth": 0.12}, "min": 10, "max": 60, "step": 10}
SWEEP = {
    "name": "until", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
    "level": "unicycle", "seed": 4, "runs": UNTIL, "set": {"duration": 600},
    "vary": {"agents.initial": {"random": {"half_width": 300}}, "agents.k": [0.2, 0.6]},
}


def test_the_stop_is_the_first_step_whose_interval_is_narrow_enough():
    rule = Until(0.1, 20, 200, 20)
    # every run settles: 20/20 has a half width of 0.081 (Wilson), so 20 runs are enough
    assert rule.stop_at(dict.fromkeys(range(200), True)) == 20
    # alternate outcomes: P = 0.5 needs n with 1.96 sqrt(0.25 / n) <~ 0.1, n about 96: 100
    alternate = {i: i % 2 == 0 for i in range(200)}
    assert rule.stop_at(alternate) == 100
    assert stats.halfwidth(50, 100) <= 0.1 < stats.halfwidth(40, 80)
    # a run missing below the stop: that step is not complete, it is where the cell stands
    assert rule.stop_at({i: v for i, v in alternate.items() if i != 45}) == 60
    # never past max; failed runs (None) do not count as flown
    assert Until(0.01, 20, 50, 20).stop_at(alternate) == 50
    assert rule.stop_at(dict.fromkeys(range(20), None)) == 40


def run_sweep(out: Path, workers: int, resume: bool = False) -> dict[str, dict]:
    spec = spec_mod.from_mapping(SWEEP)
    return engine.execute(spec, out, workers=workers, resume=resume, batch=7)


def check_stop(spec: spec_mod.SweepSpec, got: dict[str, dict]) -> dict[str, int]:
    counts = {}
    for cell in spec.cells():
        settled = [got[spec_mod.run_id(cell.id, i)]["settled"] for i in range(60)
                   if spec_mod.run_id(cell.id, i) in got]
        n = counts[cell.id] = len(settled)
        assert sorted(r["index"] for r in got.values() if r["cell"] == cell.id) == list(range(n))
        assert n == 60 or stats.halfwidth(sum(settled), n) <= 0.12
        if n > 10:  # one step fewer was not enough
            assert stats.halfwidth(sum(settled[:n - 10]), n - 10) > 0.12
    return counts


def test_the_stop_does_not_depend_on_workers_nor_on_an_interrupted_sweep(tmp_path):
    spec = spec_mod.from_mapping(SWEEP)
    one = run_sweep(tmp_path / "one", workers=1)
    counts = check_stop(spec, one)
    assert sorted(counts.values()) == [50, 60]  # one stops on its interval, one at max
    two = run_sweep(tmp_path / "two", workers=2)
    assert intrinsic(two) == intrinsic(one)
    # a sweep killed with some runs of each step finished: keep an uneven subset of rows
    shutil.copytree(tmp_path / "one", tmp_path / "cut")
    log = rows.RowLog(tmp_path / "cut" / "runs.csv", rows.columns(spec.varied_paths))
    kept = {rid: r for rid, r in one.items() if r["index"] < 13 or r["index"] % 3 == 0}
    log.rewrite_sorted(kept)
    resumed = run_sweep(tmp_path / "cut", workers=2, resume=True)
    assert intrinsic(resumed) == intrinsic(one)


BAD = [
    ({"until": {"p_settled_halfwidth": 0}, "min": 10, "max": 20}, "runs.until.p_settled_halfwidth"),
    ({"until": {"p_settled_halfwidth": 0.1}, "min": 10, "max": 5}, "runs.max"),
    ({"until": {"p_settled_halfwidth": 0.1, "p_d": 1}, "min": 10, "max": 50}, "runs.until.p_d"),
    ({"min": 10, "max": 50}, "runs.until"),
    ({"until": {"p_settled_halfwidth": 0.1}, "max": 50}, "runs.min"),
    ({"until": {"p_settled_halfwidth": 0.1}, "min": 10, "max": 50, "step": 0}, "runs.step"),
    ("many", "runs"),
]


@pytest.mark.parametrize(("runs", "field"), BAD)
def test_a_bad_until_names_its_field(runs, field):
    with pytest.raises(ConfigError) as err:
        spec_mod.from_mapping({**SWEEP, "runs": runs}, "bad.yaml")
    assert f"bad.yaml: {field}:" in str(err.value)


def test_a_bad_until_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, "runs": BAD[0][0]}))
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "sweep", str(path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "runs.until.p_settled_halfwidth: 0 is not allowed" in lines[0]
