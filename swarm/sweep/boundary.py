"""The value of one axis at which P(settled) crosses a level: bisection, then a logistic fit.

``vary: {PATH: {boundary: {lo: 1.0, hi: 2.0, p_settled: 0.5, steps: 6}}}`` places cells on the
dyadic grid ``lo + (hi - lo) j / 2**steps`` (j = 0..2**steps), and flies only those bisection
asks for: both ends, then ``steps`` midpoints, each time keeping the half whose ends lie on
either side of the level. Every probe is an ordinary cell of the sweep (its runs, its seeds,
``--resume`` and ``swarm sweep rerun``), and the next probe depends only on the complete probes
before it, so the search is as deterministic as a grid. With other grid axes or ``cells``, each
combination of their values gets a search of its own.

At the end a logistic curve ``P(settled) = 1 / (1 + exp(-(a + b (x - x0))))`` is fitted by
maximum likelihood to every run of the probes (iteratively reweighted least squares, x0 the
middle of the final bracket), and the crossing ``x* = x0 + (logit(level) - a) / b`` is reported
with its 95 % delta-method interval. Bisection's probes cluster around the crossing, where the
curve's slope is measured; a uniform grid of the final bracket's spacing flies 2**steps + 1
cells to bracket it as closely, against steps + 2 here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from swarm.scenario.schema import Section
from swarm.sweep import stats as st
from wire.settings import Rule, about, declared, setting

MAX_STEPS = 10
FIT_ITERATIONS = 50
FIT_TOLERANCE = 1e-10


def _broken_hi(v: Mapping[str, Any]) -> tuple[object, str] | None:
    return None if v["hi"] > v["lo"] else (v["hi"], f"a number above lo = {v['lo']:g}")


@dataclass(frozen=True)
class Boundary:
    """Search `path` in [lo, hi] for the value where P(settled) crosses `level`. The keys of
    ``{boundary: ...}`` are declared here (:mod:`wire.settings`)."""

    RULES: ClassVar[tuple[Rule, ...]] = (Rule("hi", "above `lo`", _broken_hi),)

    path: str
    lo: float = field(metadata=about("the lowest value searched"))
    hi: float = field(metadata=about("the highest value searched"))
    level: float = field(metadata=about("the P(settled) whose crossing is searched", lo=0.0,
                                        hi=1.0, lo_open=True, hi_open=True, key="p_settled"))
    steps: int = setting(6, "bisection steps: the values probed are lo + (hi - lo) j / 2^steps",
                         lo=1, hi=MAX_STEPS)

    @property
    def last(self) -> int:
        return 2 ** self.steps

    def value(self, j: int) -> float:
        return self.lo + (self.hi - self.lo) * j / self.last

    def values(self) -> tuple[float, ...]:
        return tuple(self.value(j) for j in range(self.last + 1))

    def to_dict(self) -> dict[str, Any]:
        return {"boundary": {"lo": self.lo, "hi": self.hi, "p_settled": self.level,
                             "steps": self.steps}}


def parse(path: str, arg: object, source: str, where: str) -> Boundary:
    sec = Section(arg, source, f"{where}.boundary")
    lo_decl, hi_decl, level_decl, steps_decl = declared(Boundary)
    values = {"lo": sec.take_declared(lo_decl), "hi": sec.take_declared(hi_decl)}
    sec.check_rules(Boundary, values)
    values |= {"level": sec.take_declared(level_decl), "steps": sec.take_declared(steps_decl)}
    sec.finish()
    return Boundary(path, **values)


@dataclass(frozen=True)
class Search:
    """Where bisection stands: the probes flown or asked for, in order, and the bracket."""

    probes: tuple[int, ...]  # grid indices j, in the order bisection asked for them
    bracket: tuple[int, int] | None  # (j_lo, j_hi) around the crossing; None: not bracketed
    done: bool  # every step taken (or the ends on one side of the level)


def bisect(b: Boundary, p_of: Callable[[int], float | None]) -> Search:
    """Bisection on the grid indices; `p_of(j)` is the probe's P(settled), None while it is
    incomplete (the search then waits there)."""
    ends = (0, b.last)
    p_lo, p_hi = p_of(0), p_of(b.last)
    if p_lo is None or p_hi is None:
        return Search(ends, (0, b.last), False)
    if (p_lo >= b.level) == (p_hi >= b.level):
        return Search(ends, None, True)
    probes, j_lo, j_hi = [0, b.last], 0, b.last
    while j_hi - j_lo > 1:
        mid = (j_lo + j_hi) // 2
        probes.append(mid)
        p_mid = p_of(mid)
        if p_mid is None:
            return Search(tuple(probes), (j_lo, j_hi), False)
        if (p_mid >= b.level) == (p_lo >= b.level):
            j_lo = mid
        else:
            j_hi = mid
    return Search(tuple(probes), (j_lo, j_hi), True)


@dataclass(frozen=True)
class Fit:
    """The logistic curve through the probes and its crossing of the level."""

    x0: float
    a: float
    b: float
    cov: tuple[tuple[float, float], tuple[float, float]]  # of (a, b)
    crossing: float | None
    crossing_ci: tuple[float, float] | None

    def curve(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """P(settled) on x and its pointwise 95 % band (delta method on the linear predictor)."""
        u = x - self.x0
        eta = self.a + self.b * u
        c = np.asarray(self.cov)
        se = np.sqrt(np.maximum(c[0, 0] + 2 * u * c[0, 1] + u * u * c[1, 1], 0.0))
        return _expit(eta), _expit(eta - st.Z * se), _expit(eta + st.Z * se)


def _expit(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def fit(xs: list[float], settled: list[int], runs: list[int], level: float, x0: float
        ) -> Fit | None:
    """Maximum-likelihood logistic fit of `settled` of `runs` at each x; None when the data do
    not determine a slope (fewer than two distinct x, or outcomes separated perfectly)."""
    x = np.asarray(xs, dtype=float) - x0
    k, n = np.asarray(settled, dtype=float), np.asarray(runs, dtype=float)
    if len(set(xs)) < 2 or n.sum() == 0:
        return None
    design = np.column_stack([np.ones_like(x), x])
    beta = np.zeros(2)
    for _ in range(FIT_ITERATIONS):
        p = _expit(design @ beta)
        w = n * p * (1 - p)
        info = design.T @ (design * w[:, None])
        if np.linalg.cond(info) > 1e12:
            return None
        step = np.linalg.solve(info, design.T @ (k - n * p))
        beta = beta + step
        if np.max(np.abs(step)) < FIT_TOLERANCE:
            break
    else:
        return None  # separated outcomes: the slope grows without bound
    p = _expit(design @ beta)
    info = design.T @ (design * (n * p * (1 - p))[:, None])
    cov = np.linalg.inv(info)
    a, b = float(beta[0]), float(beta[1])
    crossing = ci = None
    if b != 0:
        target = math.log(level / (1 - level))
        u = (target - a) / b
        grad = np.array([-1 / b, -(target - a) / (b * b)])
        se = math.sqrt(max(float(grad @ cov @ grad), 0.0))
        crossing = x0 + u
        ci = (crossing - st.Z * se, crossing + st.Z * se)
    return Fit(x0, a, b, ((cov[0, 0], cov[0, 1]), (cov[1, 0], cov[1, 1])), crossing, ci)
