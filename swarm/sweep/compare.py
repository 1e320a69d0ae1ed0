"""``swarm sweep compare``: two cells, of one sweep or of two, figure by figure.

For each proportion (P(settled), each d's share, the shares closer than 1 m and 5 m) the
difference B - A carries Newcombe's score interval and the two-sided p-value of Fisher's exact
test; for the median and p90 settling times a bootstrap interval of the difference (seeded by
both sweeps' seeds and both cells' keys). A difference counts as resolved when its 95 % interval
excludes 0 (and, for a proportion, Fisher's p is below 0.05); an unresolved difference of
proportions is given the runs per cell that would resolve one of its size (80 % power).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.sweep import stats as st
from swarm.sweep.results import CLOSE_THRESHOLDS_M, share_text, value_text
from swarm.sweep.rows import Row

ALPHA = 0.05
COMPARE_DOMAIN = 3  # tells the comparison's bootstrap generator from a summary's


@dataclass(frozen=True)
class Side:
    """One cell to compare: its name for the reader, its statistics and its rows."""

    name: str
    stats: dict[str, Any]
    rows: list[Row]
    seed: int
    key: int

    @property
    def flown(self) -> list[Row]:
        return [r for r in self.rows if not r.get("error")]

    def settling_times(self) -> list[float]:
        return [float(r["settling_time_s"]) for r in self.flown
                if r["settled"] and r["settling_time_s"] is not None]


@dataclass(frozen=True)
class Line:
    """One figure compared: A, B, the difference with its interval, p, and the verdict."""

    figure: str
    a: str
    b: str
    difference: str
    p: float | None
    verdict: str


def _points(x: float) -> str:
    return f"{100 * x:+.0f}"


def _proportion(figure: str, ka: int, na: int, kb: int, nb: int) -> Line:
    a_ci, b_ci = st.wilson(ka, na), st.wilson(kb, nb)
    diff = st.newcombe(ka, na, kb, nb)
    if a_ci is None or b_ci is None or diff is None:
        return Line(figure, "-", "-", "-", None, "no runs to compare")
    pa, pb = ka / na, kb / nb
    p = st.fisher_p(ka, na, kb, nb)
    text = f"{_points(pb - pa)} points ({_points(diff[0])} to {_points(diff[1])})"
    if p < ALPHA and (diff[0] > 0 or diff[1] < 0):
        verdict = f"resolved: B is {'higher' if pb > pa else 'lower'}"
    else:
        need = st.runs_to_resolve(pa, pb)
        verdict = ("not resolved: no difference seen" if need is None else
                   f"not resolved: about {need} runs per cell would resolve a difference of "
                   f"{abs(100 * (pb - pa)):.2g} points")
    return Line(figure, share_text(pa, list(a_ci)), share_text(pb, list(b_ci)), text, p,
                verdict)


def _quantile(figure: str, q: float, a: Side, b: Side, rng: np.random.Generator) -> Line:
    ta, tb = a.settling_times(), b.settling_times()
    key = "median" if q == 0.5 else "p90"
    a_text = value_text(a.stats[f"settling_time_{key}_s"], a.stats[f"settling_time_{key}_ci_s"])
    b_text = value_text(b.stats[f"settling_time_{key}_s"], b.stats[f"settling_time_{key}_ci_s"])
    diff = st.bootstrap_difference(ta, tb, q, rng)
    if diff is None:
        return Line(figure, a_text, b_text, "-", None, "no settled runs on one side")
    est = float(np.quantile(tb, q) - np.quantile(ta, q))
    text = f"{est:+.0f} s ({diff[0]:+.0f} to {diff[1]:+.0f})"
    verdict = (f"resolved: B is {'slower' if est > 0 else 'faster'}" if diff[0] > 0
               or diff[1] < 0 else "not resolved: the interval includes 0")
    return Line(figure, a_text, b_text, text, None, verdict)


def compare(a: Side, b: Side) -> list[Line]:
    """Every figure of the two cells, B against A."""
    na, nb = len(a.flown), len(b.flown)
    out = [_proportion("P(settled)", a.stats["settled"], na, b.stats["settled"], nb)]
    for d in sorted({*a.stats["d"], *b.stats["d"]}, key=int):
        out.append(_proportion(f"d = {d} share", a.stats["d"].get(d, {}).get("runs", 0), na,
                               b.stats["d"].get(d, {}).get("runs", 0), nb))
    for t in (f"{t:g}" for t in CLOSE_THRESHOLDS_M):
        out.append(_proportion(f"closer than {t} m", a.stats["closer_than_m"][t]["runs"], na,
                               b.stats["closer_than_m"][t]["runs"], nb))
    rng = np.random.default_rng([a.seed, a.key, b.seed, b.key, COMPARE_DOMAIN])
    out.append(_quantile("settling p50 s", 0.5, a, b, rng))
    out.append(_quantile("settling p90 s", 0.9, a, b, rng))
    return out


def report(a: Side, b: Side) -> str:
    """The comparison as a Markdown table and one plain sentence per figure."""
    lines = compare(a, b)
    out = [f"A: {a.name}, {len(a.flown)} runs", f"B: {b.name}, {len(b.flown)} runs", "",
           "| figure | A | B | B - A (95 %) | Fisher p |", "|---|---|---|---|---|"]
    out += [f"| {ln.figure} | {ln.a} | {ln.b} | {ln.difference} | "
            f"{'-' if ln.p is None else format(ln.p, '.3g')} |" for ln in lines]
    out.append("")
    out += [f"{ln.figure}: {ln.verdict}." for ln in lines]
    return "\n".join(out)
