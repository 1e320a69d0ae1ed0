"""Boundary search: bisection on a synthetic cell function with a known crossing, the logistic
fit against a direct maximisation of its likelihood and its interval's coverage, and a real
unicycle sweep (the gain at which Figs. 6-8's 1 Hz pursuit law stops settling)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import minimize
from sweep_util import intrinsic, read_rows

from swarm.scenario.schema import ConfigError
from swarm.sweep import engine, rows
from swarm.sweep import spec as spec_mod
from swarm.sweep.boundary import Boundary, bisect, fit

ROOT = Path(__file__).resolve().parents[1]
TRUE_X = 1.37  # the synthetic crossing


def truth(x: float) -> float:
    return 1 / (1 + math.exp(8 * (x - TRUE_X)))  # 0.5 at TRUE_X, falling


def test_bisection_brackets_the_known_crossing_in_steps_plus_two_probes():
    b = Boundary("x", 0.0, 4.0, 0.5, 6)
    search = bisect(b, lambda j: truth(b.value(j)))
    assert search.done and len(search.probes) == 8 and len(set(search.probes)) == 8
    lo, hi = (b.value(j) for j in search.bracket)
    assert lo <= TRUE_X <= hi and hi - lo == pytest.approx(4 / 64)
    # waits at the first probe not yet complete; refuses a range the level does not cross
    partial = bisect(b, lambda j: truth(b.value(j)) if j in (0, 64) else None)
    assert partial.probes == (0, 64, 32) and not partial.done
    assert bisect(b, lambda j: 0.9).bracket is None


def test_logistic_fit_is_the_maximum_likelihood_and_its_interval_covers_the_crossing():
    b = Boundary("x", 0.0, 4.0, 0.5, 5)
    rng = np.random.default_rng(11)
    covered, trials = 0, 200
    for t in range(trials):
        draws: dict[int, int] = {}

        def p_hat(j: int, draws: dict[int, int] = draws) -> float:
            if j not in draws:
                draws[j] = int(rng.binomial(100, truth(b.value(j))))
            return draws[j] / 100

        search = bisect(b, p_hat)
        xs = [b.value(j) for j in draws]
        ks, ns = list(draws.values()), [100] * len(draws)
        x0 = sum(b.value(j) for j in search.bracket) / 2
        f = fit(xs, ks, ns, 0.5, x0)
        covered += f.crossing_ci[0] <= TRUE_X <= f.crossing_ci[1]
        if t == 0:  # the same curve as maximising the binomial likelihood directly
            x, k, n = np.array(xs) - x0, np.array(ks), np.array(ns)

            def nll(beta: np.ndarray, x=x, k=k, n=n) -> float:
                eta = beta[0] + beta[1] * x
                return float(np.sum(n * np.logaddexp(0, eta) - k * eta))

            best = minimize(nll, [0.0, -1.0], method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 20000}).x
            assert (f.a, f.b) == pytest.approx(tuple(best), abs=1e-4)
            p, lo, hi = f.curve(np.array([f.crossing]))
            assert p[0] == pytest.approx(0.5) and lo[0] < 0.5 < hi[0]
    assert 0.88 <= covered / trials <= 0.99
    assert fit([1.0, 2.0], [10, 0], [10, 10], 0.5, 1.5) is None  # separated: no slope


SWEEP = {
    "name": "gain-boundary", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
    "level": "unicycle", "seed": 1, "runs": 20, "set": {"duration": 1500},
    "vary": {"agents.initial": {"random": {"half_width": 300}},
             "agents.k": {"boundary": {"lo": 1.0, "hi": 2.0, "p_settled": 0.5, "steps": 4}}},
}


def test_a_real_sweep_finds_the_gain_where_the_sampled_law_stops_settling(tmp_path):
    spec = spec_mod.from_mapping(SWEEP)
    got = engine.execute(spec, tmp_path / "s", workers=2)
    from swarm.sweep import results

    results.write(tmp_path / "s", spec, got)
    found = json.loads((tmp_path / "s" / "boundary.json").read_text())[0]
    assert (tmp_path / "s" / "boundary.png").stat().st_size > 0
    assert "Boundary of agents.k at P(settled) = 0.5: between 1.062 and 1.125" in (
        tmp_path / "s" / "summary.md").read_text()
    values = sorted(p["value"] for p in found["probes"])
    assert values == [1.0, 1.0625, 1.125, 1.25, 1.5, 2.0]  # both ends, then 4 midpoints
    assert {r["agents.k"] for r in got.values()} == set(values)  # no other value flown
    lo, hi = found["bracket"]
    by_value = {p["value"]: p["p_settled"] for p in found["probes"]}
    assert by_value[lo] >= 0.5 > by_value[hi] and hi - lo == 0.0625
    assert lo <= found["crossing"] <= hi
    assert found["runs"] == 120 and found["uniform_grid_runs"] == 17 * 20
    # a sweep that lost its last probe's runs resumes into the same search
    log = rows.RowLog(tmp_path / "s" / "runs.csv", rows.columns(spec.varied_paths))
    log.rewrite_sorted({k: r for k, r in got.items() if r["agents.k"] != 1.0625})
    resumed = engine.execute(spec, tmp_path / "s", workers=1, resume=True)
    assert intrinsic(resumed) == intrinsic(got) == intrinsic(read_rows(tmp_path / "s"))


BAD = [
    ({"lo": 2.0, "hi": 1.0, "p_settled": 0.5}, "vary.agents.k.boundary.hi"),
    ({"lo": 1.0, "hi": 2.0, "p_settled": 1.5}, "vary.agents.k.boundary.p_settled"),
    ({"lo": 1.0, "hi": 2.0, "p_settled": 0.5, "steps": 40}, "vary.agents.k.boundary.steps"),
    ({"lo": 1.0, "hi": 2.0, "p_settled": 0.5, "tol": 1}, "vary.agents.k.boundary.tol"),
    ({"hi": 2.0, "p_settled": 0.5}, "vary.agents.k.boundary.lo"),
    ("fast", "vary.agents.k.boundary"),
]


@pytest.mark.parametrize(("arg", "field"), BAD)
def test_a_bad_boundary_names_its_field(arg, field):
    data = {**SWEEP, "vary": {"agents.k": {"boundary": arg}}}
    with pytest.raises(ConfigError) as err:
        spec_mod.from_mapping(data, "bad.yaml")
    assert f"bad.yaml: {field}:" in str(err.value)


def test_two_boundary_axes_or_a_bad_one_exit_2_with_one_line(tmp_path):
    two = {"agents.k": {"boundary": {"lo": 1.0, "hi": 2.0, "p_settled": 0.5}},
           "agents.speed": {"boundary": {"lo": 10.0, "hi": 20.0, "p_settled": 0.5}}}
    with pytest.raises(ConfigError, match="vary.agents.speed: .* one boundary axis per sweep"):
        spec_mod.from_mapping({**SWEEP, "vary": two}, "bad.yaml")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, "vary": {"agents.k": {"boundary": BAD[1][0]}}}))
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "sweep", str(path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "vary.agents.k.boundary.p_settled: 1.5 is not allowed" in lines[0]
