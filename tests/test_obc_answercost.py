"""What an OBC answer costs: the histogram behind `swarm bench`'s OBC CPU per answer."""

from __future__ import annotations

import numpy as np

from obc.answercost import MAX_US, AnswerCost, CostHistogram


def test_mean_is_exact_and_p99_matches_the_sorted_costs() -> None:
    rng = np.random.default_rng(3)
    costs = np.concatenate([rng.gamma(4.0, 30.0, 5000), rng.uniform(400.0, 900.0, 60)])
    hist = CostHistogram.empty()
    for c in costs:
        hist.add(float(c))
    assert hist.count == len(costs)
    assert abs(hist.mean_us() - costs.mean()) < 1e-9 * costs.mean()
    # the bins hold whole microseconds: the quantile is the sorted value's floor
    rank = int(np.ceil(0.99 * len(costs)))
    assert hist.quantile_us(0.99) == float(np.floor(np.sort(costs)[rank - 1]))
    assert hist.quantile_us(1.0) == float(np.floor(costs.max()))


def test_a_cost_beyond_the_last_bin_counts_there() -> None:
    hist = CostHistogram.empty()
    hist.add(3.0 * MAX_US)
    hist.add(-1.0)  # a clock reading that went backwards counts as nothing, not an error
    assert hist.count == 2 and hist.quantile_us(1.0) == float(MAX_US)
    assert hist.quantile_us(0.5) == 0.0


def test_answers_split_the_process_time_from_the_cores() -> None:
    cost = AnswerCost.empty()
    cost.answered(1_000_000)  # the first answer only starts the count (start-up before it)
    for k in range(1, 101):
        cost.core_ran(30_000)  # 30 us in the core...
        cost.core_ran(10_000)  # ...over two inputs
        cost.answered(1_000_000 + k * 100_000)  # 100 us of the process per answer
    d = cost.to_dict()
    assert d["answers"] == 100
    assert d["mean_us"] == 100.0 and d["p99_us"] == 100.0
    assert d["core_mean_us"] == 40.0 and d["core_p99_us"] == 40.0
    assert abs(d["outside_core_share"] - 0.6) < 1e-12


def test_no_answer_reports_nothing_rather_than_zero() -> None:
    d = AnswerCost.empty().to_dict()
    assert d["answers"] == 0 and d["mean_us"] is None and d["outside_core_share"] is None
