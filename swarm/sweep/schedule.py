"""How many runs each cell of a sweep needs, given the rows it has: a fixed count, or runs added
in steps until P(settled) is known precisely enough.

``runs: {until: {p_settled_halfwidth: 0.03}, min: 100, max: 5000, step: 100}`` flies runs
0..min-1 of every cell, then, while the 95 % Wilson interval of P(settled) over runs 0..n-1 is
wider than +-0.03 and n < max, the next ``step`` runs. The decision at n reads only runs 0..n-1,
and each run's outcome depends only on (cell, index): the stop is the same whatever the number
of workers, the order runs finish in, or how often the sweep was interrupted and resumed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from swarm.scenario.schema import ConfigError, Section
from swarm.sweep import stats as st
from swarm.sweep.rows import Row


@dataclass(frozen=True)
class Until:
    """Add runs to a cell until P(settled)'s interval is at most +-halfwidth, or `max` runs."""

    halfwidth: float
    min: int
    max: int
    step: int

    def to_dict(self) -> dict[str, Any]:
        return {"until": {"p_settled_halfwidth": self.halfwidth}, "min": self.min,
                "max": self.max, "step": self.step}

    def stop_at(self, outcome: dict[int, bool | None]) -> int:
        """The runs the cell needs, given the outcomes known by index (True: settled, False:
        not, None: failed): the first n of min, min + step, ..., max whose runs 0..n-1 are
        precise enough, or the first n of them with a run still missing."""
        n = self.min
        while True:
            known = [outcome.get(i, "missing") for i in range(n)]
            if "missing" in known:
                return n
            flown = [x for x in known if x is not None]
            if n >= self.max or st.halfwidth(sum(map(bool, flown)), len(flown)) <= self.halfwidth:
                return n
            n = min(n + self.step, self.max)


def parse_runs(value: object, source: str) -> tuple[int, Until | None]:
    """``runs:`` as (the most runs a cell may have, the sequential rule or None)."""
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 1:
            raise ConfigError(source, "runs", value, "an integer in [1, inf]")
        return value, None
    if not isinstance(value, dict):
        raise ConfigError(source, "runs", value, "an integer in [1, inf] or {until: "
                          "{p_settled_halfwidth: H}, min: N, max: M, step: S}")
    sec = Section(value, source, "runs")
    until = Section(sec.take_raw("until"), source, "runs.until")
    half = until.take_float("p_settled_halfwidth", lo=0.0, hi=0.5, lo_open=True)
    until.finish()
    lo = sec.take_int("min", lo=1)
    hi = sec.take_int("max", lo=lo)
    step = sec.take_int("step", lo, lo=1)
    sec.finish()
    return hi, Until(half, lo, hi, step)


def targets(cell_ids: list[str], runs: int, until: Until | None,
            rows: Mapping[str, Row]) -> dict[str, int]:
    """Runs each cell needs now: `runs` each, or by the sequential rule from the rows so far."""
    if until is None:
        return dict.fromkeys(cell_ids, runs)
    outcome: dict[str, dict[int, bool | None]] = {c: {} for c in cell_ids}
    for r in rows.values():
        if r["cell"] in outcome:
            outcome[r["cell"]][int(r["index"])] = None if r.get("error") else bool(r["settled"])
    return {c: until.stop_at(outcome[c]) for c in cell_ids}
