"""A sweep's plots, each cell named by its values (``k = 0.2``), not by its id.

* ``p-settled-intervals.png``: P(settled) per cell with its 95 % Wilson interval;
* ``p-settled.png``: when exactly two grid axes vary, a heat map of P(settled) with each axis'
  values and each cell's interval written in it;
* ``d-distribution.png``: the share of each winding number d (and of unsettled runs) per cell;
* ``settling-time.png``: settling-time histograms, one per cell;
* ``closest-approach.png``: the distribution (CDF) of each run's closest approach per cell, with
  the 1 m and 5 m thresholds the tables count;
* ``end-centre.png``: where the formation's centre ended relative to the target, run by run
  (settled or not), per cell: the drift in wind;
* ``sensitivity.png``: with ``analysis: sensitivity``, each input's first-order and total
  Sobol' index with its interval, per output;
* ``boundary.png``: with a boundary axis, each probe's P(settled) and interval, the fitted
  logistic curve with its 95 % band, and the crossing with its interval.

Per-cell panels show the first MAX_PANELS cells.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from swarm.sweep import boundary as boundary_mod
from swarm.sweep.rows import Row
from swarm.sweep.spec import SweepSpec

D_PLOT = "d-distribution.png"
SETTLING_PLOT = "settling-time.png"
HEATMAP_PLOT = "p-settled.png"
INTERVALS_PLOT = "p-settled-intervals.png"
CLOSEST_PLOT = "closest-approach.png"
CENTRE_PLOT = "end-centre.png"
BOUNDARY_PLOT = "boundary.png"
SENSITIVITY_PLOT = "sensitivity.png"
MAX_PANELS = 12
LABEL_CHARS = 32


def _compact(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ",".join(_compact(v) for v in value) + "]"
    return json.dumps(value)


def labels(stats: list[dict[str, Any]], sep: str = "\n") -> list[str]:
    """Each cell's values that differ between cells, by the last part of their path, one per
    line (``loss_probability = 0.1`` / ``steady = [-2,0,0]``)."""
    keys = [k for k in dict.fromkeys(k for s in stats for k in s["values"])
            if len({json.dumps(s["values"].get(k)) for s in stats}) > 1]
    out = []
    for s in stats:
        parts = [f"{k.split('.')[-1]} = {_compact(s['values'][k])}" for k in keys
                 if k in s["values"]]
        out.append(sep.join(t if len(t) <= LABEL_CHARS else t[:LABEL_CHARS - 3] + "..."
                            for t in parts) or "base")
    return out


def write(out: Path, spec: SweepSpec, rows: Mapping[str, Row],
          stats: list[dict[str, Any]], found: list[dict[str, Any]],
          indices: dict[str, Any]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = labels(stats)
    by_cell: dict[str, list[Row]] = {s["cell"]: [] for s in stats}
    for r in rows.values():
        if r["cell"] in by_cell and not r.get("error"):
            by_cell[r["cell"]].append(r)
    for name, draw in ((INTERVALS_PLOT, _intervals), (D_PLOT, _d_shares)):
        fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(stats) + 3), 4.5))
        draw(ax, stats, names)
        ax.set_title(spec.name, fontsize=9)
        _save(plt, fig, out / name)
    _panels(plt, out / SETTLING_PLOT, stats, names, by_cell, _settling)
    _panels(plt, out / CLOSEST_PLOT, stats, names, by_cell, _closest)
    _panels(plt, out / CENTRE_PLOT, stats, names, by_cell, _centre, target=_targets(spec, stats))
    if len(spec.grid) == 2 and not spec.explicit_cells and not spec.boundary:
        _heatmap(plt, out / HEATMAP_PLOT, spec, stats)
    if found:
        fig, axes = plt.subplots(len(found), 2, figsize=(12, 4 * len(found)), squeeze=False)
        for row, f in zip(axes, found, strict=True):
            _boundary(row[0], f, zoom=False)
            _boundary(row[1], f, zoom=True)
        _save(plt, fig, out / BOUNDARY_PLOT)
    ranked = {k: v for k, v in indices.get("outputs", {}).items() if "note" not in v}
    if ranked:
        fig, axes = plt.subplots(1, len(ranked), figsize=(4.5 * len(ranked), 4.5),
                                 squeeze=False)
        for ax, (name, res) in zip(axes.flat, ranked.items(), strict=True):
            _sobol(ax, name, res)
        _save(plt, fig, out / SENSITIVITY_PLOT)


def _save(plt: Any, fig: Any, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _intervals(ax: Any, stats: list[dict[str, Any]], names: list[str]) -> None:
    x = np.arange(len(stats))
    p = np.array([np.nan if s["p_settled"] is None else s["p_settled"] for s in stats])
    lo = np.array([np.nan if s["p_settled_ci"] is None else s["p_settled_ci"][0] for s in stats])
    hi = np.array([np.nan if s["p_settled_ci"] is None else s["p_settled_ci"][1] for s in stats])
    ax.errorbar(x, p, yerr=[p - lo, hi - p], fmt="o", capsize=4, color="tab:blue")
    for xi, s in zip(x, stats, strict=True):
        ax.annotate(f"{s['settled']}/{s['runs'] - s['failed']}", (xi, 1.02), ha="center",
                    fontsize=7, annotation_clip=False)
    ax.set_ylim(-0.02, 1.08)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("P(settled), 95 % Wilson interval")


def _d_shares(ax: Any, stats: list[dict[str, Any]], names: list[str]) -> None:
    all_d = sorted({int(d) for s in stats for d in s["d"]})
    width = 0.8 / max(1, len(all_d) + 1)
    x = np.arange(len(stats))
    for j, d in enumerate(all_d):
        share = [s["d"].get(str(d), {}).get("share", 0.0) for s in stats]
        ax.bar(x + j * width, share, width, label=f"d = {d}")
    unsettled = [1.0 - (s["p_settled"] or 0.0) for s in stats]
    ax.bar(x + len(all_d) * width, unsettled, width, color="0.6", label="not settled")
    ax.set_xticks(x + 0.4 - width / 2, names, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("share of runs")
    ax.legend(fontsize=7)


def _panels(plt: Any, path: Path, stats: list[dict[str, Any]], names: list[str],
            by_cell: dict[str, list[Row]], draw: Any, **extra: Any) -> None:
    shown = list(zip(stats, names, strict=True))[:MAX_PANELS]
    cols = min(4, len(shown))
    nrows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.4 * cols, 2.8 * nrows), squeeze=False)
    for ax, (s, name) in zip(axes.flat, shown, strict=False):
        draw(ax, s, by_cell[s["cell"]], **extra)
        ax.set_title(name.replace("\n", ", "), fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(shown):]:
        ax.axis("off")
    _save(plt, fig, path)


def _settling(ax: Any, s: dict[str, Any], mine: list[Row]) -> None:
    times = [r["settling_time_s"] for r in mine if r["settled"] and r["settling_time_s"]
             is not None]
    ax.hist(times, bins=20, color="tab:blue")
    ax.set_xlabel("settling time (s)", fontsize=7)


def _closest(ax: Any, s: dict[str, Any], mine: list[Row]) -> None:
    d = np.sort([float(r["min_distance_m"]) for r in mine if r["min_distance_m"] is not None])
    if len(d):
        ax.step(np.maximum(d, 1e-3), np.arange(1, len(d) + 1) / len(d), where="post")
        ax.set_xscale("log")
    for threshold in s["closer_than_m"]:
        ax.axvline(float(threshold), color="tab:red", lw=0.8, ls="--")
        ax.text(float(threshold), 0.02, f" {threshold} m", color="tab:red", fontsize=7)
    ax.set_ylim(0, 1)
    ax.set_xlabel("closest approach of two UAVs (m)", fontsize=7)
    ax.set_ylabel("share of runs", fontsize=7)


def _targets(spec: SweepSpec, stats: list[dict[str, Any]]) -> dict[str, tuple[float, float]]:
    """Each cell's target (east, north m): its first run's scenario (a sweep may vary it)."""
    cells = {c.id: c for c in spec.cells()}
    return {s["cell"]: spec.run(cells[s["cell"]], 0).scenario.target_en_m for s in stats}


def _centre(ax: Any, s: dict[str, Any], mine: list[Row],
            target: dict[str, tuple[float, float]]) -> None:
    te, tn = target[s["cell"]]
    for settled, colour, label in ((True, "tab:blue", "settled"), (False, "tab:orange",
                                                                   "not settled")):
        pts = [(ce - te, cn - tn) for r in mine if bool(r["settled"]) == settled
               and (ce := r.get("end_centre_east_m")) is not None
               and (cn := r["end_centre_north_m"]) is not None]
        if pts:
            e, n = zip(*pts, strict=True)
            ax.scatter(e, n, s=6, color=colour, label=label)
    ax.plot([0], [0], "k+", ms=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east of target (m)", fontsize=7)
    ax.set_ylabel("north (m)", fontsize=7)
    if any(r.get("end_centre_east_m") is not None for r in mine):
        ax.legend(fontsize=6)
    else:
        ax.text(0.5, 0.5, "not recorded\n(runs.csv of an older version)", ha="center",
                va="center", fontsize=7, transform=ax.transAxes)


def _heatmap(plt: Any, path: Path, spec: SweepSpec, stats: list[dict[str, Any]]) -> None:
    (pa, va), (pb, vb) = spec.grid
    grid = np.full((len(va), len(vb)), np.nan)
    text: dict[tuple[int, int], str] = {}
    for s in stats:
        i, j = va.index(s["values"][pa]), vb.index(s["values"][pb])
        if s["p_settled"] is not None:
            grid[i, j] = s["p_settled"]
            lo, hi = s["p_settled_ci"]
            text[i, j] = f"{s['p_settled']:.2f}\n({lo:.2f}-{hi:.2f})"
    fig, ax = plt.subplots(figsize=(1.5 * len(vb) + 3, 0.9 * len(va) + 2))
    im = ax.imshow(grid, vmin=0, vmax=1, cmap="viridis", origin="lower", aspect="auto")
    ax.set_xticks(range(len(vb)), [json.dumps(v) for v in vb], fontsize=7)
    ax.set_yticks(range(len(va)), [json.dumps(v) for v in va], fontsize=7)
    ax.set_xlabel(pb)
    ax.set_ylabel(pa)
    for (i, j), t in text.items():
        ax.text(j, i, t, ha="center", va="center", color="w" if grid[i, j] < 0.6 else "k",
                fontsize=7)
    fig.colorbar(im, label="P(settled) (95 % interval)")
    ax.set_title(spec.name, fontsize=9)
    _save(plt, fig, path)


def _boundary(ax: Any, f: dict[str, Any], zoom: bool) -> None:
    """The whole range, or (zoom) four bracket widths around the bracket."""
    probes = f["probes"]
    x = np.array([p["value"] for p in probes])
    p = np.array([p["p_settled"] for p in probes])
    lo = np.array([p["p_settled_ci"][0] for p in probes])
    hi = np.array([p["p_settled_ci"][1] for p in probes])
    ax.errorbar(x, p, yerr=[p - lo, hi - p], fmt="o", capsize=3, color="tab:blue",
                label="probes (95 % Wilson)")
    if f["fit"] is not None:
        (c00, c01), (c10, c11) = f["fit"]["cov"]
        fit = boundary_mod.Fit(f["fit"]["x0"], f["fit"]["a"], f["fit"]["b"],
                               ((c00, c01), (c10, c11)), f["crossing"], None)
        grid = np.linspace(x.min(), x.max(), 2000)
        curve, band_lo, band_hi = fit.curve(grid)
        ax.plot(grid, curve, color="tab:green", label="logistic fit")
        ax.fill_between(grid, band_lo, band_hi, color="tab:green", alpha=0.2, label="95 % band")
    if f["crossing_ci"] is not None:
        ax.axvspan(*f["crossing_ci"], color="tab:red", alpha=0.2)
        ax.axvline(f["crossing"], color="tab:red", lw=1,
                   label=f"crossing {f['crossing']:.4g} ({f['crossing_ci'][0]:.4g}-"
                         f"{f['crossing_ci'][1]:.4g})")
    ax.axhline(f["p_settled"], color="0.5", lw=0.8, ls="--")
    ax.set_xlabel(f["path"])
    ax.set_ylabel("P(settled)")
    ax.set_ylim(-0.02, 1.02)
    if zoom and f["bracket"] is not None:
        lo_x, hi_x = f["bracket"]
        ax.set_xlim(lo_x - 4 * (hi_x - lo_x), hi_x + 4 * (hi_x - lo_x))
    ax.set_title(f"boundary of {f['path']}" + ("" if f["search"] == "(base)"
                                                else f" ({f['search']})")
                 + (", around the bracket" if zoom else ""), fontsize=9)
    ax.legend(fontsize=7)


def _sobol(ax: Any, name: str, res: dict[str, dict[str, float]]) -> None:
    names = list(res)
    y = np.arange(len(names))
    for offset, key, colour in ((-0.2, "S1", "tab:blue"), (0.2, "ST", "tab:orange")):
        ax.barh(y + offset, [res[n][key] for n in names], 0.4,
                xerr=[res[n][f"{key}_halfwidth"] for n in names], color=colour,
                label="first order" if key == "S1" else "total", capsize=2)
    ax.set_yticks(y, names, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("Sobol' index (95 % interval)", fontsize=8)
    ax.set_title(name, fontsize=9)
    ax.legend(fontsize=7)
