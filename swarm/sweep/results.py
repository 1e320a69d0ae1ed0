"""A sweep's results: per-cell statistics (``cells.json``, ``summary.md``) and plots.

For each cell: the runs flown and failed, P(settled) (the share of flown runs whose formation
settled), the distribution of the winding number d over the settled runs with the analytic
radius of each d, the median and 90th percentile settling time, the worst separation and radius
errors of the settled runs against the analytic formation of their d, the smallest distance
between two UAVs over every run (and which run), its median over the runs and the share of runs
closer than 1 m and 5 m, and the mean share of time in a fallback mode.

Every proportion carries its 95 % Wilson score interval, every median and p90 a percentile
bootstrap interval (:mod:`swarm.sweep.stats`) from a generator seeded by the sweep's seed and
the cell's key, so the same rows always give the same summary. The smallest distance over all
runs is an extreme and has no interval of its own (a bootstrap of a minimum never goes below
it); the shares under the thresholds say how often runs come that close.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from obc import provenance
from swarm.sweep import boundary as boundary_mod
from swarm.sweep import plots
from swarm.sweep import sensitivity as sensitivity_mod
from swarm.sweep import spec as spec_mod
from swarm.sweep import stats as st
from swarm.sweep.rows import Row
from swarm.sweep.spec import INLINE_BASE, SweepSpec

CELLS_FILE = "cells.json"
SUMMARY_FILE = "summary.md"
BOUNDARY_FILE = "boundary.json"
SENSITIVITY_FILE = "sensitivity.json"
CLOSE_THRESHOLDS_M = (1.0, 5.0)
BOOTSTRAP_DOMAIN = 2  # tells the bootstrap's generator of a cell from its runs' seeds


def _quantile(values: list[float], q: float) -> float | None:
    return float(np.quantile(values, q)) if values else None


def _worst(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return max(present) if present else None


def proportion(k: int, n: int) -> dict[str, Any]:
    """k of n as runs, share and Wilson interval."""
    return {"runs": k, "share": k / n if n else None, "share_ci": _ci(st.wilson(k, n))}


def _ci(ci: tuple[float, float] | None) -> list[float] | None:
    return None if ci is None else list(ci)


def cell_stats(spec: SweepSpec, rows: Mapping[str, Row]) -> list[dict[str, Any]]:
    out = []
    for cell in spec.cells():
        mine = [r for r in rows.values() if r["cell"] == cell.id]
        if not mine and spec.boundary is not None:
            continue  # a value the boundary search did not need
        flown = [r for r in mine if not r.get("error")]
        rng = np.random.default_rng([spec.seed, cell.key, BOOTSTRAP_DOMAIN])
        settled = [r for r in flown if r["settled"]]
        ds = Counter(int(r["d"]) for r in settled)
        radius_of: dict[int, float | None] = {}
        for d in ds:
            radii = [r["analytic_radius_m"] for r in settled if r["d"] == d
                     and r["analytic_radius_m"] is not None]
            radius_of[d] = float(np.median(radii)) if radii else None
        times = [float(r["settling_time_s"]) for r in settled
                 if r["settling_time_s"] is not None]
        closest = min(flown, key=lambda r: r["min_distance_m"], default=None)
        distances = [float(r["min_distance_m"]) for r in flown]
        in_3d = [(d3, r) for r in flown
                 if (d3 := r["min_distance_3d_m"]) is not None]  # null: an older row
        closest_3d = min(in_3d, key=lambda dr: dr[0], default=None)
        shares = [fb for r in flown if (fb := r.get("fallback_share")) is not None]
        drifts = centre_drifts_m(spec, cell, flown)
        p_settled = proportion(len(settled), len(flown))
        out.append({
            "cell": cell.id,
            "values": dict(cell.values),
            "runs": len(mine),
            "failed": len(mine) - len(flown),
            "settled": len(settled),
            "p_settled": p_settled["share"],
            "p_settled_ci": p_settled["share_ci"],
            "d": {str(d): {**proportion(ds[d], len(flown)),
                           "analytic_radius_m": radius_of[d]} for d in sorted(ds)},
            # the winding every run ended in, settled or not: the formation it reached
            "d_end": {str(d): proportion(k, len(flown))
                      for d, k in sorted(Counter(int(r["d"]) for r in flown).items())},
            "settling_time_median_s": _quantile(times, 0.5),
            "settling_time_median_ci_s": _ci(st.bootstrap_quantile(times, 0.5, rng)),
            "settling_time_p90_s": _quantile(times, 0.9),
            "settling_time_p90_ci_s": _ci(st.bootstrap_quantile(times, 0.9, rng)),
            "worst_sep_error_deg": _worst([r["sep_error_deg"] for r in settled]),
            "worst_radius_error_m": _worst([r["radius_error_m"] for r in settled]),
            "min_distance_m": None if closest is None else closest["min_distance_m"],
            "min_distance_run": None if closest is None else closest["run_id"],
            "min_distance_median_m": _quantile(distances, 0.5),
            "min_distance_median_ci_m": _ci(st.bootstrap_quantile(distances, 0.5, rng)),
            "closer_than_m": {f"{t:g}": proportion(sum(x < t for x in distances), len(flown))
                              for t in CLOSE_THRESHOLDS_M},
            "min_distance_3d_m": None if closest_3d is None else closest_3d[0],
            "min_distance_3d_run": None if closest_3d is None else closest_3d[1]["run_id"],
            "centre_drift_median_m": _quantile(drifts, 0.5),
            "centre_drift_median_ci_m": _ci(st.bootstrap_quantile(drifts, 0.5, rng)),
            "fallback_share_mean": float(np.mean(shares)) if shares else None,
        })
    return out


def centre_drifts_m(spec: SweepSpec, cell: Any, flown: list[Row]) -> list[float]:
    """How far each run's formation centre ended from the target (m): the drift in wind; runs
    recorded before the end-centre columns have none."""
    centres = [(e, n) for r in flown if (e := r.get("end_centre_east_m")) is not None
               and (n := r["end_centre_north_m"]) is not None]
    if not centres:
        return []
    tx, ty = spec.run(cell, 0).scenario.target_en_m
    return [math.hypot(e - tx, n - ty) for e, n in centres]


def _fmt(x: Any, spec: str = ".1f") -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return format(x, spec)


def share_text(share: float | None, ci: list[float] | None) -> str:
    """``60% (39-78)``: a share and its 95 % interval, in per cent (a tenth of a per cent when
    the interval is narrower than 5 points: ``100.0% (99.6-100.0)``)."""
    if share is None or ci is None:
        return "-"
    f = ".1f" if ci[1] - ci[0] < 0.05 else ".0f"
    return f"{100 * share:{f}}% ({100 * ci[0]:{f}}-{100 * ci[1]:{f}})"


def value_text(x: float | None, ci: list[float] | None, spec: str = ".0f") -> str:
    """``197 (150-260)``: an estimate and its 95 % interval."""
    if x is None or ci is None:
        return "-"
    return f"{_fmt(x, spec)} ({_fmt(ci[0], spec)}-{_fmt(ci[1], spec)})"


def table(stats: list[dict[str, Any]]) -> str:
    """The per-cell table, as Markdown (readable as plain text too); every share and median
    with its 95 % interval in parentheses."""
    close = [f"{t:g}" for t in CLOSE_THRESHOLDS_M]
    head = ("| cell | values | runs | failed | P(settled) | d: share (R m) | settling p50 s "
            "| settling p90 s | worst sep err deg | worst R err m | closest m | closest 3-D m | "
            "closest p50 m | " + " | ".join(f"closer than {t} m" for t in close)
            + " | centre drift p50 m | fallback |")
    lines = [head, "|" + "---|" * (15 + len(close))]
    for s in stats:
        values = ", ".join(f"{k} = {json.dumps(v)}" for k, v in s["values"].items()) or "base"
        ds = " ".join(f"{d}: {share_text(v['share'], v['share_ci'])} "
                      f"[R {_fmt(v['analytic_radius_m'], '.2f')}]"
                      for d, v in s["d"].items()) or "-"
        closer = " | ".join(share_text(s["closer_than_m"][t]["share"],
                                       s["closer_than_m"][t]["share_ci"]) for t in close)
        lines.append(
            f"| {s['cell']} | {values} | {s['runs']} | {s['failed']} | "
            f"{share_text(s['p_settled'], s['p_settled_ci'])} | {ds} | "
            f"{value_text(s['settling_time_median_s'], s['settling_time_median_ci_s'])} | "
            f"{value_text(s['settling_time_p90_s'], s['settling_time_p90_ci_s'])} | "
            f"{_fmt(s['worst_sep_error_deg'], '.3f')} | {_fmt(s['worst_radius_error_m'], '.3f')}"
            f" | {_fmt(s['min_distance_m'], '.1f')} | {_fmt(s.get('min_distance_3d_m'), '.1f')} | "
            f"{value_text(s['min_distance_median_m'], s['min_distance_median_ci_m'], '.1f')} | "
            f"{closer} | "
            f"{value_text(s['centre_drift_median_m'], s['centre_drift_median_ci_m'], '.1f')} | "
            f"{_fmt(s['fallback_share_mean'], '.1%')} |")
    return "\n".join(lines)


def boundary_stats(spec: SweepSpec, rows: Mapping[str, Row],
                   stats: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each boundary search: its probes, bisection's bracket, the logistic fit and its
    crossing, and the runs a uniform grid of the bracket's spacing would have flown."""
    b = spec.boundary
    if b is None:
        return []
    by_cell = {s["cell"]: s for s in stats}
    out = []
    for label, search, probes in spec.searches(rows):
        flown = [(j, by_cell[probes[j].id]) for j in sorted(set(search.probes))
                 if probes[j].id in by_cell]
        xs = [b.value(j) for j, _ in flown]
        settled = [s["settled"] for _, s in flown]
        runs = [s["runs"] - s["failed"] for _, s in flown]
        bracket = None if search.bracket is None else [b.value(j) for j in search.bracket]
        x0 = (b.lo + b.hi) / 2 if bracket is None else sum(bracket) / 2
        f = boundary_mod.fit(xs, settled, runs, b.level, x0)
        total = sum(s["runs"] for _, s in flown)
        out.append({
            "search": label, "path": b.path, "p_settled": b.level, "done": search.done,
            "bracket": bracket,
            "crossing": None if f is None else f.crossing,
            "crossing_ci": None if f is None or f.crossing_ci is None else list(f.crossing_ci),
            "fit": None if f is None else {"x0": f.x0, "a": f.a, "b": f.b,
                                           "cov": [list(r) for r in f.cov]},
            "probes": [{"cell": s["cell"], "value": x, "runs": n, "settled": k,
                        "p_settled": s["p_settled"], "p_settled_ci": s["p_settled_ci"]}
                       for (_, s), x, k, n in zip(flown, xs, settled, runs, strict=True)],
            "runs": total,
            "uniform_grid_runs": (b.last + 1) * math.ceil(total / max(1, len(flown))),
        })
    return out


def boundary_text(found: list[dict[str, Any]]) -> str:
    """One sentence per boundary search."""
    lines = []
    for f in found:
        where = f"{f['path']} at P(settled) = {f['p_settled']:g}" + (
            f" ({f['search']})" if f["search"] != "(base)" else "")
        if f["bracket"] is None:
            lines.append(f"Boundary of {where}: not crossed between the ends of the range "
                         f"({f['runs']} runs).")
            continue
        lo, hi = f["bracket"]
        fitted = ("no logistic fit (the outcomes are separated)" if f["crossing_ci"] is None
                  else f"fitted logistic crossing {f['crossing']:.4g} (95 %: "
                  f"{f['crossing_ci'][0]:.4g}-{f['crossing_ci'][1]:.4g})")
        state = "" if f["done"] else " (search not finished)"
        lines.append(f"Boundary of {where}: between {lo:.4g} and {hi:.4g} by bisection{state}; "
                     f"{fitted}; {f['runs']} runs in {len(f['probes'])} cells, where a uniform "
                     f"grid of that spacing flies {f['uniform_grid_runs']}.")
    return "\n".join(lines)


def sensitivity_stats(spec: SweepSpec, rows: Mapping[str, Row]) -> dict[str, Any]:
    """Sobol' indices of a sensitivity sweep's outputs (empty for any other sweep)."""
    if spec.sensitivity is None:
        return {}
    cell = spec.cells()[0]
    ordered = [rows.get(spec_mod.run_id(cell.id, i)) for i in range(spec.runs)]
    duration_s = spec.run(cell, 0).scenario.duration_s
    return {"samples": spec.sensitivity.samples, "runs": spec.runs,
            **sensitivity_mod.analyse(spec.inputs(), ordered, duration_s, spec.seed)}


def runs_text(spec: SweepSpec, stats: list[dict[str, Any]]) -> str:
    """How many runs per cell, and with `until` why that many."""
    if spec.until is None:
        return f"{spec.runs} runs per cell"
    u = spec.until
    counts = sorted({s["runs"] for s in stats})
    return (f"runs per cell added {u.step} at a time from {u.min} to at most {u.max} until "
            f"P(settled)'s 95 % interval was within +-{u.halfwidth:g} "
            f"({', '.join(map(str, counts))} runs)")


def write(out: Path, spec: SweepSpec, rows: Mapping[str, Row],
          wall_s: float | None = None) -> str:
    """Write cells.json, summary.md (boundary.json with a boundary axis) and the plots;
    return the table and the boundary sentences, as summary.md shows them."""
    stats = cell_stats(spec, rows)
    found = boundary_stats(spec, rows, stats)
    made_by = provenance.current().to_dict()  # each cell's document says what computed it
    (out / CELLS_FILE).write_text(json.dumps([s | {"provenance": made_by} for s in stats],
                                             indent=2) + "\n", encoding="utf-8")
    if found:
        (out / BOUNDARY_FILE).write_text(json.dumps(found, indent=2) + "\n", encoding="utf-8")
    indices = sensitivity_stats(spec, rows)
    if indices:
        (out / SENSITIVITY_FILE).write_text(json.dumps(indices, indent=2) + "\n",
                                            encoding="utf-8")
    header = [f"# Sweep {spec.name}", "",
              f"Level `{spec.level}`, seed {spec.seed}, {runs_text(spec, stats)}, "
              f"{len(stats)} cell{'' if len(stats) == 1 else 's'}, "
              f"base scenario `{spec.base_source}`"
              + ("." if spec.base_source == INLINE_BASE else " (relative to the sweep file).")]
    run_walls = [float(r["wall_s"]) for r in rows.values() if r.get("wall_s") not in (None, "")]
    if run_walls:
        total_s = sum(run_walls)
        header.append(f"The runs took {total_s:.0f} s of wall time in all, "
                      f"{total_s / len(run_walls):.1f} s on average, some in parallel.")
    if wall_s is not None:
        # On --resume the invocation flew only the missing runs: its time is not the sweep's.
        header.append(f"The last `swarm sweep` of this directory took {wall_s:.1f} s of wall time.")
    body = (table(stats) + ("\n\n" + boundary_text(found) if found else "")
            + ("\n\n" + sensitivity_mod.text(indices) if indices else ""))
    (out / SUMMARY_FILE).write_text("\n".join(header) + "\n\n" + body + "\n", encoding="utf-8")
    plots.write(out, spec, rows, stats, found, indices)
    return body

