"""How many runs each cell of a sweep needs, given the rows it has: a fixed count, or runs added
in steps until P(settled) is known precisely enough.

``runs: {until: {p_settled_halfwidth: 0.03}, min: 100, max: 5000, step: 100}`` flies runs
0..min-1 of every cell, then, while the 95 % Wilson interval of P(settled) over runs 0..n-1 is
wider than +-0.03 and n < max, the next ``step`` runs. The decision at n reads only runs 0..n-1,
and each run's outcome depends only on (cell, index): the stop is the same whatever the number
of workers, the order runs finish in, or how often the sweep was interrupted and resumed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from swarm.scenario.schema import ConfigError, Section
from swarm.sweep import stats as st
from swarm.sweep.rows import Row
from wire.settings import Rule, about, declared


def _broken_max(v: Mapping[str, Any]) -> tuple[object, str] | None:
    return None if v["max"] >= v["min"] else (v["max"], f"an integer in [{v['min']}, inf]")


@dataclass(frozen=True)
class Until:
    """Add runs to a cell until P(settled)'s interval is at most +-halfwidth, or `max` runs.
    The keys of ``runs: {until: ...}`` are declared here (:mod:`wire.settings`)."""

    RULES: ClassVar[tuple[Rule, ...]] = (Rule("max", "at least `min`", _broken_max),)

    halfwidth: float = field(metadata=about(
        "stop once P(settled)'s 95 % interval is within +-this", lo=0.0, hi=0.5, lo_open=True,
        key="until.p_settled_halfwidth"))
    min: int = field(metadata=about("runs 0..min-1 of every cell first", lo=1))
    max: int = field(metadata=about("the most runs a cell may have", lo=1))
    step: int = field(metadata=about("runs added at a time", lo=1, default_doc="`min`"))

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
    half_decl, min_decl, max_decl, step_decl = declared(Until)
    section, _, key = half_decl.key.partition(".")  # until.p_settled_halfwidth: nested
    until = Section(sec.take_raw(section), source, sec.where(section))
    half = until.take_declared(dataclasses.replace(half_decl, key=key))
    until.finish()
    lo = sec.take_declared(min_decl)
    hi = sec.take_declared(max_decl)
    sec.check_rules(Until, {"min": lo, "max": hi})
    step = sec.take_declared(step_decl, default=lo)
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
