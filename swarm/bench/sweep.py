"""The sweep figures of `swarm bench`: how fast many runs go, and what the engine costs.

* unicycle: N random starts of the paper's Table I case (7 agents, 1500 s each) flown by
  ``swarm sweep``'s fast path on this machine's Dask LocalCluster (wall time from the call to
  the last row, the cluster's start included), the same tasks on a ``ProcessPoolExecutor``
  (the alternative engine, measured for the comparison), and a few runs of the same scenarios by
  calling ``swarm simulate`` once per run (a subprocess each, as a shell loop does) and by its
  ``simulate()`` in one process;
* boundary: the shipped boundary search ``sweeps/fig6-gain-boundary.yaml`` (bisection on k),
  and the uniform grid of the same spacing and runs per cell, each with its logistic fit: the
  runs each flies, and the width of each crossing's interval;
* law: N random starts of ``scenarios/dcf-fig6-three.yaml`` (Paparazzi's DCF, 3 agents, 800 s
  each, the law at 10 Hz) on the generic law path (:mod:`swarm.flight.laws`, the law's batch
  update), on the same Dask LocalCluster;
* rig: a sweep of short 3-UAV 6-DOF rig runs (``paper-fig7-sixdof``): the share of the
  machine's CPU kept busy over the sweep (from ``/proc/stat``), and the engine's overhead per
  run (a task's wall time against the same run started alone with ``swarm run``).
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from swarm.bench.rig import read_machine_busy_s

ROOT = Path(__file__).resolve().parents[2]  # the repository: swarm/bench/sweep.py
TABLE1 = ROOT / "scenarios" / "paper-table1-d3.yaml"
SIXDOF3 = ROOT / "scenarios" / "paper-fig7-sixdof.yaml"
GAIN_BOUNDARY = ROOT / "sweeps" / "fig6-gain-boundary.yaml"
DCF3 = ROOT / "scenarios" / "dcf-fig6-three.yaml"


def _sweep(tmp: Path, name: str, base: Path, level: str, runs: int,
           extra: dict[str, Any] | None = None) -> Path:
    data: dict[str, Any] = {"name": name, "base": str(base), "level": level, "seed": 1,
                            "runs": runs, "vary": {"agents.initial":
                                                   {"random": {"half_width": 300}}}}
    data.update(extra or {})
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def unicycle(runs: int, simulate_runs: int, workers: int | None = None) -> dict[str, Any]:
    from swarm.flight.simulate import simulate
    from swarm.sweep import engine, tasks
    from swarm.sweep import spec as spec_mod

    nworkers = workers or engine.default_workers()
    with tempfile.TemporaryDirectory(prefix="swarm-bench-sweep-") as tmp_s:
        tmp = Path(tmp_s)
        spec = spec_mod.load(_sweep(tmp, "bench-table1", TABLE1, "unicycle", runs))
        started = time.perf_counter()
        rows = engine.execute(spec, tmp / "dask", workers=nworkers)
        dask_wall = time.perf_counter() - started
        if len(rows) != runs or any(r.get("error") for r in rows.values()):
            raise RuntimeError("the benchmark sweep did not fly every run")

        plan = engine.plan(spec, {}, nworkers, None)
        started = time.perf_counter()
        with concurrent.futures.ProcessPoolExecutor(nworkers) as pool:
            done = list(pool.map(tasks.fly_unicycle, [spec] * len(plan),
                                 [list(t.keys) for t in plan]))
        pool_wall = time.perf_counter() - started
        if sum(len(d) for d in done) != runs:
            raise RuntimeError("the process pool did not fly every run")

        runs_alone = [spec.run(spec.cells()[0], i) for i in range(simulate_runs)]
        scns = [r.scenario for r in runs_alone]
        started = time.perf_counter()
        for i, run in enumerate(runs_alone):
            path = tmp / f"run{i}.yaml"
            path.write_text(yaml.safe_dump(run.mapping))
            subprocess.run([sys.executable, "-m", "swarm.cli", "simulate", str(path), "--out",
                            str(tmp / f"sim{i}"), "--quiet"], check=True, capture_output=True,
                           env=dict(os.environ, MPLBACKEND="Agg"), timeout=600)
        cli_wall = time.perf_counter() - started
        simulate(scns[0], 10.0)  # the kernel compiled or loaded before timing
        started = time.perf_counter()
        for scn in scns:
            simulate(scn)
        fn_wall = time.perf_counter() - started
    sweep_rate = runs / dask_wall
    cli_rate = simulate_runs / cli_wall
    return {
        "runs": runs, "workers": nworkers, "scenario": TABLE1.name,
        "sweep_unicycle_runs_per_s": sweep_rate, "dask_wall_s": dask_wall,
        "process_pool_wall_s": pool_wall, "process_pool_runs_per_s": runs / pool_wall,
        "simulate_runs": simulate_runs, "simulate_runs_per_s": cli_rate,
        "simulate_fn_runs_per_s": simulate_runs / fn_wall,
        "speedup_vs_simulate": sweep_rate / cli_rate,
        "speedup_vs_simulate_fn": sweep_rate / (simulate_runs / fn_wall),
    }


def law(runs: int, workers: int | None = None) -> dict[str, Any]:
    """Runs per second of a law other than the paper's at the unicycle level (DCF)."""
    from swarm.sweep import engine
    from swarm.sweep import spec as spec_mod

    nworkers = workers or engine.default_workers()
    with tempfile.TemporaryDirectory(prefix="swarm-bench-law-") as tmp_s:
        tmp = Path(tmp_s)
        spec = spec_mod.load(_sweep(tmp, "bench-dcf", DCF3, "unicycle", runs,
                                    {"set": {"duration": 800}}))
        started = time.perf_counter()
        rows = engine.execute(spec, tmp / "dask", workers=nworkers)
        wall = time.perf_counter() - started
    if len(rows) != runs or any(r.get("error") for r in rows.values()):
        raise RuntimeError("the law benchmark sweep did not fly every run")
    return {"runs": runs, "workers": nworkers, "scenario": DCF3.name, "duration_s": 800.0,
            "wall_s": wall, "sweep_law_runs_per_s": runs / wall}


def boundary(runs: int, steps: int, workers: int | None = None,
             sweep_file: Path = GAIN_BOUNDARY) -> dict[str, Any]:
    """The boundary search of `sweep_file` against the uniform grid of its final spacing,
    `runs` per cell."""
    from swarm.sweep import boundary as boundary_mod
    from swarm.sweep import engine, results
    from swarm.sweep import spec as spec_mod

    data = yaml.safe_load(sweep_file.read_text(encoding="utf-8"))
    data["base"] = str((sweep_file.parent / data["base"]).resolve())
    data["runs"] = runs
    (path, axis), = ((p, v) for p, v in data["vary"].items() if "boundary" in v)
    axis["boundary"]["steps"] = steps
    searched = spec_mod.from_mapping(data)
    b = searched.boundary
    assert b is not None
    with tempfile.TemporaryDirectory(prefix="swarm-bench-boundary-") as tmp_s:
        tmp = Path(tmp_s)
        started = time.perf_counter()
        rows = engine.execute(searched, tmp / "search", workers=workers)
        search_wall = time.perf_counter() - started
        found = results.boundary_stats(searched, rows, results.cell_stats(searched, rows))[0]
        data["vary"][path] = list(b.values())
        grid = spec_mod.from_mapping(data)
        started = time.perf_counter()
        grid_rows = engine.execute(grid, tmp / "grid", workers=workers)
        grid_wall = time.perf_counter() - started
    cells = results.cell_stats(grid, grid_rows)
    x0 = found["fit"]["x0"] if found["fit"] else (b.lo + b.hi) / 2
    grid_fit = boundary_mod.fit([s["values"][path] for s in cells], [s["settled"] for s in cells],
                                [s["runs"] - s["failed"] for s in cells], b.level, x0)

    def half(ci: Any) -> float | None:
        return None if ci is None else (ci[1] - ci[0]) / 2

    grid_half = None if grid_fit is None else half(grid_fit.crossing_ci)
    search_half = half(found["crossing_ci"]) if found["crossing_ci"] else None
    return {
        "sweep": sweep_file.name, "path": path, "steps": steps, "runs_per_cell": runs,
        "search_runs": len(rows), "search_cells": len(found["probes"]),
        "search_wall_s": search_wall, "search_crossing": found["crossing"],
        "search_halfwidth": half(found["crossing_ci"]),
        "grid_runs": len(grid_rows), "grid_cells": len(cells), "grid_wall_s": grid_wall,
        "grid_crossing": None if grid_fit is None else grid_fit.crossing,
        "grid_halfwidth": grid_half,
        "runs_ratio": len(grid_rows) / len(rows),
        # an interval's half width goes as 1 / sqrt(runs): the grid's runs for the search's
        "grid_runs_equal_precision": None if grid_half is None or search_half is None
        else len(grid_rows) * (grid_half / search_half) ** 2,
    }


def rig(runs: int, sim_s: float, alone_s: float, workers: int | None = None) -> dict[str, Any]:
    from swarm.sweep import engine, tasks
    from swarm.sweep import spec as spec_mod

    nworkers = workers or engine.default_workers()
    with tempfile.TemporaryDirectory(prefix="swarm-bench-rigsweep-") as tmp_s:
        tmp = Path(tmp_s)
        spec = spec_mod.load(_sweep(tmp, "bench-rig", SIXDOF3, "rig", runs,
                                    {"set": {"duration": sim_s}}))
        busy0, t0 = read_machine_busy_s(), time.monotonic()
        rows = engine.execute(spec, tmp / "sweep", workers=nworkers)
        busy1, t1 = read_machine_busy_s(), time.monotonic()
        if len(rows) != runs or any(r.get("error") for r in rows.values()):
            raise RuntimeError("the benchmark rig sweep did not fly every run: " + json.dumps(
                [r.get("error") for r in rows.values() if r.get("error")][:2]))
        share = (busy1 - busy0) / ((t1 - t0) * (os.cpu_count() or 1))

        alone = spec_mod.load(_sweep(tmp, "bench-rig-alone", SIXDOF3, "rig", 1,
                                     {"set": {"duration": alone_s}}))
        run = alone.run(alone.cells()[0], 0)
        started = time.perf_counter()
        tasks.fly_rig_into(run, tmp / "alone")
        alone_wall = time.perf_counter() - started
        started = time.perf_counter()
        one = engine.execute(alone, tmp / "as-sweep", workers=1)
        sweep_wall = time.perf_counter() - started
        task_wall = next(iter(one.values()))["wall_s"]
    walls = sorted(r["wall_s"] for r in rows.values())
    return {
        "runs": runs, "sim_s": sim_s, "workers": nworkers, "scenario": SIXDOF3.name,
        "wall_s": t1 - t0, "cpu_share": share, "runs_per_min": 60.0 * runs / (t1 - t0),
        "run_wall_s_median": walls[len(walls) // 2],
        "alone_sim_s": alone_s, "alone_wall_s": alone_wall,
        "as_sweep_task_wall_s": task_wall, "as_sweep_total_wall_s": sweep_wall,
        "engine_overhead_per_run_s": task_wall - alone_wall,
        "engine_overhead_with_startup_s": sweep_wall - alone_wall,
    }
