"""`swarm sweep compare` on the shipped rig results: the calm cells with and without radio loss
(12/20 against 9/20) are not told apart, calm against wind (12/20 against 0/20) is; the p-values
are SciPy's exact tests on the same counts."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from scipy.stats import fisher_exact

ROOT = Path(__file__).resolve().parents[1]
RIG = "sweeps/results/rig-sixdof-wind-loss"


def compare(a: str, b: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", "sweep", "compare", a, b],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


def row(text: str, figure: str) -> list[str]:
    line = next(ln for ln in text.splitlines() if ln.startswith(f"| {figure} |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_radio_loss_in_calm_air_is_not_resolved_by_twenty_runs_a_cell():
    proc = compare(f"{RIG}:c00", f"{RIG}:c09")  # loss 0 against 0.5, no wind
    assert proc.returncode == 0, proc.stderr
    cells = row(proc.stdout, "P(settled)")
    assert cells[1:3] == ["60% (39-78)", "45% (26-66)"]
    assert float(cells[4]) == pytest.approx(fisher_exact([[12, 8], [9, 11]]).pvalue, rel=1e-3)
    assert re.search(r"P\(settled\): not resolved: about 173 runs per cell", proc.stdout)
    # the median settling time, 197 s against 408 s, is resolved
    assert "settling p50 s: resolved: B is slower." in proc.stdout


def test_wind_is_resolved_and_a_missing_cell_is_one_line_exit_2():
    proc = compare(f"{RIG}:c00", f"{RIG}:c01")  # calm against 2 m/s
    assert proc.returncode == 0, proc.stderr
    assert float(row(proc.stdout, "P(settled)")[4]) == pytest.approx(
        fisher_exact([[12, 8], [0, 20]]).pvalue, rel=1e-3)
    assert "P(settled): resolved: B is lower." in proc.stdout
    bad = compare(RIG, f"{RIG}:c99")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "c00 (link.loss_probability = 0.0" in bad.stderr
