"""A sweep's results: per-cell statistics (``cells.json``, ``summary.md``) and plots.

For each cell: the runs flown and failed, P(settled) (the share of flown runs whose formation
settled), the distribution of the winding number d over the settled runs with the analytic
radius of each d, the median and 90th percentile settling time, the worst separation and radius
errors of the settled runs against the analytic formation of their d, the smallest distance
between two UAVs over every run (and which run), and the mean share of time in a fallback mode.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from swarm.sweep.spec import SweepSpec

CELLS_FILE = "cells.json"
SUMMARY_FILE = "summary.md"
D_PLOT = "d-distribution.png"
SETTLING_PLOT = "settling-time.png"
HEATMAP_PLOT = "p-settled.png"


def _quantile(values: list[float], q: float) -> float | None:
    return float(np.quantile(values, q)) if values else None


def _worst(values: list[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return max(present) if present else None


def cell_stats(spec: SweepSpec, rows: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for cell in spec.cells():
        mine = [r for r in rows.values() if r["cell"] == cell.id]
        flown = [r for r in mine if not r.get("error")]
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
        in_3d = [r for r in flown if r["min_distance_3d_m"] is not None]  # null: an older row
        closest_3d = min(in_3d, key=lambda r: r["min_distance_3d_m"], default=None)
        shares = [r["fallback_share"] for r in flown if r.get("fallback_share") is not None]
        out.append({
            "cell": cell.id,
            "values": dict(cell.values),
            "runs": len(mine),
            "failed": len(mine) - len(flown),
            "settled": len(settled),
            "p_settled": len(settled) / len(flown) if flown else None,
            "d": {str(d): {"runs": ds[d], "share": ds[d] / len(flown),
                           "analytic_radius_m": radius_of[d]} for d in sorted(ds)},
            "settling_time_median_s": _quantile(times, 0.5),
            "settling_time_p90_s": _quantile(times, 0.9),
            "worst_sep_error_deg": _worst([r["sep_error_deg"] for r in settled]),
            "worst_radius_error_m": _worst([r["radius_error_m"] for r in settled]),
            "min_distance_m": None if closest is None else closest["min_distance_m"],
            "min_distance_run": None if closest is None else closest["run_id"],
            "min_distance_3d_m": None if closest_3d is None else closest_3d["min_distance_3d_m"],
            "min_distance_3d_run": None if closest_3d is None else closest_3d["run_id"],
            "fallback_share_mean": float(np.mean(shares)) if shares else None,
        })
    return out


def _fmt(x: Any, spec: str = ".1f") -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "inf"
    return format(x, spec)


def table(stats: list[dict[str, Any]]) -> str:
    """The per-cell table, as Markdown (readable as plain text too)."""
    head = ("| cell | values | runs | failed | P(settled) | d: share (R m) | settling p50 / p90 s "
            "| worst sep err deg | worst R err m | closest m | fallback |")
    lines = [head, "|" + "---|" * 11]
    for s in stats:
        values = ", ".join(f"{k} = {json.dumps(v)}" for k, v in s["values"].items()) or "base"
        ds = " ".join(f"{d}: {v['share']:.1%} ({_fmt(v['analytic_radius_m'], '.2f')})"
                      for d, v in s["d"].items()) or "-"
        lines.append(
            f"| {s['cell']} | {values} | {s['runs']} | {s['failed']} | "
            f"{_fmt(s['p_settled'], '.1%')} | {ds} | {_fmt(s['settling_time_median_s'], '.0f')}"
            f" / {_fmt(s['settling_time_p90_s'], '.0f')} | {_fmt(s['worst_sep_error_deg'], '.3f')}"
            f" | {_fmt(s['worst_radius_error_m'], '.3f')} | {_fmt(s['min_distance_m'], '.1f')} | "
            f"{_fmt(s['fallback_share_mean'], '.1%')} |")
    return "\n".join(lines)


def write(out: Path, spec: SweepSpec, rows: dict[str, dict[str, Any]],
          wall_s: float | None = None) -> list[dict[str, Any]]:
    stats = cell_stats(spec, rows)
    (out / CELLS_FILE).write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    header = [f"# Sweep {spec.name}", "",
              f"Level `{spec.level}`, seed {spec.seed}, {spec.runs} runs per cell, "
              f"{len(stats)} cells, base scenario `{spec.base_source}`."]
    run_walls = [float(r["wall_s"]) for r in rows.values() if r.get("wall_s") not in (None, "")]
    if run_walls:
        total_s = sum(run_walls)
        header.append(f"The runs took {total_s:.0f} s of wall time in all, "
                      f"{total_s / len(run_walls):.1f} s on average, some in parallel.")
    if wall_s is not None:
        # On --resume the invocation flew only the missing runs: its time is not the sweep's.
        header.append(f"The last `swarm sweep` of this directory took {wall_s:.1f} s of wall time.")
    (out / SUMMARY_FILE).write_text("\n".join(header) + "\n\n" + table(stats) + "\n",
                                    encoding="utf-8")
    plot(out, spec, rows, stats)
    return stats


def plot(out: Path, spec: SweepSpec, rows: dict[str, dict[str, Any]],
         stats: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = [s["cell"] for s in stats]
    all_d = sorted({int(d) for s in stats for d in s["d"]})
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(cells) + 3), 4))
    width = 0.8 / max(1, len(all_d) + 1)
    x = np.arange(len(cells))
    for j, d in enumerate(all_d):
        share = [s["d"].get(str(d), {}).get("share", 0.0) for s in stats]
        ax.bar(x + j * width, share, width, label=f"d = {d}")
    unsettled = [1.0 - (s["p_settled"] or 0.0) for s in stats]
    ax.bar(x + len(all_d) * width, unsettled, width, color="0.6", label="not settled")
    ax.set_xticks(x + 0.4 - width / 2, cells)
    ax.set_ylabel("share of runs")
    ax.set_title(f"{spec.name}: winding number per cell")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / D_PLOT, dpi=100)
    plt.close(fig)

    shown = stats[:12]
    cols = min(4, len(shown))
    nrows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.4 * nrows), squeeze=False)
    for ax, s in zip(axes.flat, shown, strict=False):
        times = [r["settling_time_s"] for r in rows.values() if r["cell"] == s["cell"]
                 and r.get("settled") and r["settling_time_s"] is not None]
        ax.hist(times, bins=20, color="tab:blue")
        ax.set_title(s["cell"], fontsize=8)
        ax.set_xlabel("settling time (s)", fontsize=7)
    for ax in list(axes.flat)[len(shown):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / SETTLING_PLOT, dpi=100)
    plt.close(fig)

    if len(spec.grid) == 2 and not spec.explicit_cells:
        (pa, va), (pb, vb) = spec.grid
        grid = np.full((len(va), len(vb)), np.nan)
        for s in stats:
            i = va.index(s["values"][pa])
            j = vb.index(s["values"][pb])
            grid[i, j] = np.nan if s["p_settled"] is None else s["p_settled"]
        fig, ax = plt.subplots(figsize=(1.2 * len(vb) + 3, 0.8 * len(va) + 2))
        im = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis", origin="lower", aspect="auto")
        ax.set_xticks(range(len(vb)), [json.dumps(v) for v in vb], fontsize=7)
        ax.set_yticks(range(len(va)), [json.dumps(v) for v in va], fontsize=7)
        ax.set_xlabel(pb)
        ax.set_ylabel(pa)
        for i in range(len(va)):
            for j in range(len(vb)):
                if not math.isnan(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", color="w")
        fig.colorbar(im, label="P(settled)")
        fig.tight_layout()
        fig.savefig(out / HEATMAP_PLOT, dpi=100)
        plt.close(fig)
