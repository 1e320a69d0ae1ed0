"""The paper's Table II, for any scenario: one formation flown by three models of the vehicle.

From the same starting positions: the unicycle (point-mass) model in one process (`swarm
simulate`), the unicycle in the multi-process rig, and the 6-DOF airframes with their PID
autopilots in the rig (our HILS). The report is a table of final radius and separations against
the analytic values, and a plot of each agent's distance to the target over time for all three.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from obc import formation
from swarm.flight.simulate import simulate
from swarm.rig import launcher
from swarm.runs import rundir
from swarm.runs.summarydoc import Summary
from swarm.runs.trajectory import read_truth, write_truth
from swarm.scenario.model import Scenario

MODELS = (("unicycle", "point-mass model (in process)"),
          ("unicycle-rig", "unicycle, multi-process rig"),
          ("sixdof-rig", "6-DOF + autopilot, multi-process rig"))


def compare(scn: Scenario, out: Path, duration_s: float | None = None, port_offset: int = 0,
            quiet: bool = True) -> dict[str, Any]:
    scn.require_system_ids()
    out.mkdir(parents=True, exist_ok=True)
    duration = scn.duration_s if duration_s is None else duration_s
    unicycle = dataclasses.replace(scn, model="unicycle")
    sixdof = dataclasses.replace(scn, model="sixdof")
    summaries: dict[str, Summary] = {}

    d_uni = rundir.prepare(out / "unicycle", unicycle)
    traj = simulate(unicycle, duration)
    write_truth(d_uni / rundir.TRUTH_FILE, traj)
    summaries["unicycle"] = rundir.write_summary(d_uni, unicycle, traj)

    opts = launcher.RunOptions(lockstep=True, duration_s=duration, quiet=quiet,
                               port_offset=port_offset)
    summaries["unicycle-rig"] = launcher.run(unicycle, out / "unicycle-rig", opts)
    summaries["sixdof-rig"] = launcher.run(sixdof, out / "sixdof-rig", opts)

    table = comparison_rows(summaries, scn)
    doc = {"scenario": scn.name, "duration_s": duration, "rows": table}
    (out / "compare.json").write_text(json.dumps(doc, indent=2) + "\n")
    (out / "compare.md").write_text(markdown(doc) + "\n")
    plot_radius(out, scn)
    return doc


def comparison_rows(summaries: dict[str, Summary], scn: Scenario) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    a = scn.agents
    ds = {s["measured"]["d"] for s in summaries.values()}
    for d in sorted(ds):
        if not 1 <= d <= scn.n - 1:
            continue
        eq = formation.equilibrium(list(a.rho), d, a.speed_mps, a.k)
        if eq.feasible:
            rows.append({"model": f"analytic (d = {d})", "d": d,
                         "separations_deg": eq.separations_deg, "radius_m": eq.radius_m,
                         "settled": None})
    for key, label in MODELS:
        m = summaries[key]["measured"]
        rows.append({"model": label, "d": m["d"], "separations_deg": m["separations_deg"],
                     "radius_m": float(np.mean(m["radius_m"])),
                     "radius_spread_m": float(np.ptp(m["radius_m"])),
                     "settled": m["settled"], "settling_time_s": m["settling_time_s"]})
    return rows


def markdown(doc: dict[str, Any]) -> str:
    rows = doc["rows"]
    n = len(rows[0]["separations_deg"])
    heads = [f"f{i + 1}{(i + 1) % n + 1}" for i in range(n)]
    lines = [f"# {doc['scenario']}: {doc['duration_s']:g} s, three models of the vehicle", "",
             "| model | d | " + " | ".join(heads) + " | R (m) | settled |",
             "|---|---|" + "---|" * n + "---|---|"]
    for r in rows:
        settled = "" if r["settled"] is None else ("yes" if r["settled"] else "no")
        lines.append(f"| {r['model']} | {r['d']} | "
                     + " | ".join(f"{x:.2f}" for x in r["separations_deg"])
                     + f" | {r['radius_m']:.2f} | {settled} |")
    lines.append("")
    lines.append("Separations in degrees (agent i to i+1, seen from the target), measured over the"
                 " last 10 % of the run; R is the mean distance of the agents to the target.")
    return "\n".join(lines)


def plot_radius(out: Path, scn: Scenario) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    styles = {"unicycle": "-", "unicycle-rig": "--", "sixdof-rig": ":"}
    colors = plt.cm.tab10(np.arange(scn.n) % 10)
    for key, label in MODELS:
        traj = read_truth(out / key / rundir.TRUTH_FILE, scn.n)
        m = formation.measure(traj.east_m, traj.north_m, scn.target_en_m)
        for i in range(scn.n):
            ax.plot(traj.time_s, m.radii_m[:, i], styles[key], color=colors[i], lw=0.9,
                    label=label if i == 0 else None)
    a = scn.agents
    for d in formation.feasible_windings(list(a.rho)):
        r = formation.equilibrium(list(a.rho), d, a.speed_mps, a.k).radius_m
        if math.isfinite(r):
            ax.axhline(r, color="k", lw=0.6, alpha=0.5)
            ax.text(0, r, f" R(d={d}) = {r:.1f} m", va="bottom", fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance to target (m)")
    ax.set_title(f"{scn.name}: distance to the target, three models (line style)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "radius_compare.png", dpi=110)
    plt.close(fig)
