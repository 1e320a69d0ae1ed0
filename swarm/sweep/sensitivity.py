"""Which drawn inputs decide a sweep's outcome: Sobol' indices with SALib.

``analysis: {sensitivity: {samples: N}}`` (or ``analysis: sensitivity``, N = 128) turns a
one-cell sweep's draws into the inputs of a variance-based sensitivity analysis. Every
``{uniform: [lo, hi]}`` draw is an input (one per element of a list field: ``agents.rho[1]``
.. ``agents.rho[n]``, numbered as the paper's rho_i), and so are random starts: their half width
when drawn (``{random: {half_width: [lo, hi]}}``) and the starts themselves (positions and
headings, through a uniform variable that picks their seed). SALib's Sobol' sequence (Saltelli's
scheme without second-order terms) gives N (D + 2) points for D inputs; point i is run i of the
cell, flown by the same engine as every sweep. First-order (S1) and total (ST) indices, with
95 % bootstrap intervals, are computed for three outputs: settled (0 or 1: its variance is
P(settled)'s), the settling time (an unsettled run counts as the run's duration: a censored
value) and the closest approach of two UAVs.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from swarm.scenario.schema import ConfigError, Section
from swarm.sweep.rows import Row
from wire.settings import Rule, declared, setting

DEFAULT_SAMPLES = 128
SEED_SPAN = 2**31 - 1  # the starts' seed is the starts' input times this
RESAMPLES = 200
# Below this share of runs off the common value (a P(settled) of 99.8 %), Saltelli's estimators
# of an indicator rest on a handful of runs and their intervals collapse to zero.
RARE_SHARE = 0.01


_POWER_OF_2 = "a power of 2 (Sobol' points keep their balance only in powers of 2)"


def _broken_samples(v: Mapping[str, Any]) -> tuple[object, str] | None:
    n = v["samples"]
    return None if not n & (n - 1) else (n, _POWER_OF_2)


@dataclass(frozen=True)
class Sensitivity:
    """``analysis: {sensitivity: {samples: N}}``, its key declared (:mod:`wire.settings`)."""

    RULES: ClassVar[tuple[Rule, ...]] = (Rule("samples", _POWER_OF_2, _broken_samples),)

    samples: int = setting(DEFAULT_SAMPLES, "N: the Sobol' base samples; the runs are N "
                           "(inputs + 2)", lo=2)

    def to_dict(self) -> dict[str, Any]:
        return {"sensitivity": {"samples": self.samples}}


@dataclass(frozen=True)
class Input:
    """One input of the analysis: a uniform draw (or one element of it), or random starts."""

    name: str  # agents.rho[3], agents.k, agents.initial.half_width, agents.initial (starts)
    path: str
    kind: str  # element, scalar, half_width, starts
    lo: float
    hi: float
    element: int = 0  # 0-based, for kind element
    length: int = 0  # the list's length, for kind element
    half_width: float | None = None  # kind starts: the fixed half width, when not drawn


def parse(value: object, source: str) -> Sensitivity | None:
    if value is None:
        return None
    if value == "sensitivity":
        return Sensitivity(DEFAULT_SAMPLES)
    if not isinstance(value, dict) or list(value) != ["sensitivity"]:
        raise ConfigError(source, "analysis", value,
                          "sensitivity or {sensitivity: {samples: N}} (N a power of 2)")
    sec = Section(value["sensitivity"] or {}, source, "analysis.sensitivity")
    values = {d.name: sec.take_declared(d) for d in declared(Sensitivity)}
    sec.finish()
    sec.check_rules(Sensitivity, values)
    return Sensitivity(**values)


def runs(sens: Sensitivity, inputs: list[Input]) -> int:
    return sens.samples * (len(inputs) + 2)


def problem(inputs: list[Input]) -> dict[str, Any]:
    return {"num_vars": len(inputs), "names": [i.name for i in inputs],
            "bounds": [[i.lo, i.hi] for i in inputs]}


def sample(sens: Sensitivity, inputs: list[Input], seed: int) -> np.ndarray:
    """The (N (D + 2), D) points: row i is run i's inputs."""
    from SALib.sample import sobol

    return np.asarray(sobol.sample(problem(inputs), sens.samples, calc_second_order=False,
                                   scramble=True, seed=seed))


def assign(inputs: list[Input], point: np.ndarray) -> dict[str, Any]:
    """A point as the values of the drawn paths (what the draws would have given)."""
    out: dict[str, Any] = {}
    for inp, x in zip(inputs, point, strict=True):
        if inp.kind == "element":
            out.setdefault(inp.path, [0.0] * inp.length)[inp.element] = float(x)
        elif inp.kind == "scalar":
            out[inp.path] = float(x)
        else:
            starts = out.setdefault(inp.path, {"random": {}})["random"]
            if inp.kind == "starts":
                starts["seed"] = min(int(x * SEED_SPAN), SEED_SPAN - 1)
                if inp.half_width is not None:
                    starts["half_width"] = inp.half_width
            else:
                starts["half_width"] = float(x)
    return out


def _settling(duration_s: float) -> Callable[[Row], float]:
    def value(r: Row) -> float:
        t = r["settling_time_s"]
        return float(t) if r["settled"] and t is not None else duration_s
    return value


def outputs(duration_s: float) -> dict[str, Callable[[Row], float]]:
    return {"settled": lambda r: float(bool(r["settled"])),
            "settling_time_s": _settling(duration_s),
            "min_distance_m": lambda r: float(r["min_distance_m"])}


def analyse(inputs: list[Input], ordered: list[Row | None], duration_s: float,
            seed: int) -> dict[str, Any]:
    """S1 and ST of each output over the rows in run order (a row missing or failed: no
    analysis, and the reason)."""
    from SALib.analyze import sobol

    if any(r is None or r.get("error") for r in ordered):
        missing = sum(1 for r in ordered if r is None or r.get("error"))
        return {"inputs": [i.name for i in inputs], "outputs": {},
                "note": f"{missing} of {len(ordered)} runs missing or failed: no analysis"}
    rows = [r for r in ordered if r is not None]
    out: dict[str, Any] = {}
    for name, value in outputs(duration_s).items():
        y = np.array([value(r) for r in rows])
        if not np.all(np.isfinite(y)) or float(np.var(y)) == 0.0:
            out[name] = {"note": "no variance: every run gave the same value"}
            continue
        _, counts = np.unique(y, return_counts=True)
        others = len(y) - int(counts.max())
        if others < RARE_SHARE * len(y):
            out[name] = {"note": f"only {others} of {len(y)} runs differ from the rest: too few "
                                 "to rank the inputs"}
            continue
        res = sobol.analyze(problem(inputs), y, calc_second_order=False,
                            num_resamples=RESAMPLES, conf_level=0.95, seed=seed)
        out[name] = {inp.name: {"S1": float(res["S1"][k]), "S1_halfwidth": float(res["S1_conf"][k]),
                                "ST": float(res["ST"][k]), "ST_halfwidth": float(res["ST_conf"][k])}
                     for k, inp in enumerate(inputs)}
    return {"inputs": [i.name for i in inputs], "outputs": out}


def text(found: dict[str, Any]) -> str:
    """One table per output, inputs by total index, largest first."""
    if "note" in found:
        return f"Sensitivity: {found['note']}."
    parts = []
    for name, res in found["outputs"].items():
        if "note" in res:
            parts.append(f"Sensitivity of {name}: {res['note']}.")
            continue
        lines = [f"Sensitivity of {name} (Sobol' indices, 95 % intervals):", "",
                 "| input | first order S1 | total ST |", "|---|---|---|"]
        for inp, s in sorted(res.items(), key=lambda kv: -kv[1]["ST"]):
            lines.append(f"| {inp} | {s['S1']:.3f} +- {s['S1_halfwidth']:.3f} | "
                         f"{s['ST']:.3f} +- {s['ST_halfwidth']:.3f} |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts)

