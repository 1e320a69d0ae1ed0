"""The sweep's intervals against independent computations: the Wilson formula by hand and
SciPy's, Newcombe's published example, Fisher's test summed by hand, and the bootstrap of a
distribution whose median and its spread are known."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import binomtest, hypergeom

from swarm.sweep import stats


def wilson_by_hand(k: int, n: int) -> tuple[float, float]:
    # Wilson (1927) in its counts form: (k + z^2/2 +- z sqrt(k (n-k)/n + z^2/4)) / (n + z^2)
    z = 1.959963984540054
    root = z * math.sqrt(k * (n - k) / n + z * z / 4)
    return ((k + z * z / 2 - root) / (n + z * z), (k + z * z / 2 + root) / (n + z * z))


@pytest.mark.parametrize(("k", "n"), [(12, 20), (9, 20), (0, 20), (20, 20), (1, 3), (832, 1000)])
def test_wilson_interval_matches_the_formula_by_hand_and_scipy(k, n):
    lo, hi = stats.wilson(k, n)
    assert (lo, hi) == pytest.approx(wilson_by_hand(k, n), abs=1e-12)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-9)


def test_the_rig_sweeps_calm_cells_have_the_intervals_quoted_for_them():
    # 12/20 and 9/20: about 39-78 % and 26-66 %, which overlap
    assert [round(100 * x) for x in stats.wilson(12, 20)] == [39, 78]
    assert [round(100 * x) for x in stats.wilson(9, 20)] == [26, 66]
    assert stats.wilson(0, 0) is None and stats.halfwidth(0, 0) == math.inf


def test_newcombe_interval_reproduces_his_published_example():
    # Newcombe (1998), Stat. Med. 17:873, Table II example (a): 56/70 - 48/80, method 10
    lo, hi = stats.newcombe(48, 80, 56, 70)
    assert (round(lo, 4), round(hi, 4)) == (0.0524, 0.3339)


def test_fisher_p_value_is_the_hypergeometric_sum_by_hand():
    k1, n1, k2, n2 = 12, 20, 9, 20
    dist = hypergeom(n1 + n2, k1 + k2, n1)  # the first row's successes, margins fixed
    observed = dist.pmf(k1)
    by_hand = sum(dist.pmf(x) for x in range(0, k1 + k2 + 1)
                  if dist.pmf(x) <= observed * (1 + 1e-7))
    assert stats.fisher_p(k1, n1, k2, n2) == pytest.approx(by_hand, rel=1e-9)
    assert stats.fisher_p(k1, n1, k2, n2) > 0.5  # 12/20 against 9/20: no evidence at all


def test_runs_to_resolve_is_the_textbook_sample_size():
    # n = (z_a sqrt(2 pbar qbar) + z_b sqrt(p1 q1 + p2 q2))^2 / (p1 - p2)^2, by hand: 172.8
    assert stats.runs_to_resolve(0.6, 0.45) == 173
    assert stats.runs_to_resolve(0.5, 0.5) is None


def test_bootstrap_interval_of_the_median_has_its_asymptotic_width_and_coverage():
    # Exp(1): median ln 2, density 1/2 there, so the sample median's sd is 1 / sqrt(n).
    rng = np.random.default_rng(7)
    n, trials, covered, widths = 100, 200, 0, []
    for _ in range(trials):
        x = rng.exponential(1.0, n)
        lo, hi = stats.bootstrap_quantile(x, 0.5, rng, resamples=1000)
        covered += lo <= math.log(2) <= hi
        widths.append(hi - lo)
    assert 0.88 <= covered / trials <= 0.99
    assert np.median(widths) == pytest.approx(2 * 1.96 / math.sqrt(n), rel=0.2)
    # seeded: the same generator state gives the same interval
    x = rng.exponential(1.0, 50)
    assert (stats.bootstrap_quantile(x, 0.9, np.random.default_rng(1))
            == stats.bootstrap_quantile(x, 0.9, np.random.default_rng(1)))
    assert stats.bootstrap_quantile([], 0.5, rng) is None


def test_bootstrap_difference_of_medians_covers_the_true_shift():
    # the medians of Exp(1) and 2 + Exp(1) differ by 2; each median's sd is 1 / sqrt(n)
    rng = np.random.default_rng(3)
    n, trials, covered, widths = 100, 150, 0, []
    for _ in range(trials):
        a, b = rng.exponential(1.0, n), 2.0 + rng.exponential(1.0, n)
        lo, hi = stats.bootstrap_difference(a, b, 0.5, rng, resamples=500)
        covered += lo <= 2.0 <= hi
        widths.append(hi - lo)
    assert 0.88 <= covered / trials <= 0.99
    assert np.median(widths) == pytest.approx(2 * 1.96 * math.sqrt(2 / n), rel=0.2)

