"""``swarm sweep rerun``: one row of a sweep as an ordinary run directory.

The run is rebuilt from the resolved ``sweep.yaml`` and its (cell, index), so it is the same run
the sweep flew: unicycle level through `swarm simulate`'s integrator (truth.csv, summary.json,
plots), rig level through `swarm run` in lockstep (journals, tlogs, logs; `swarm replay` works on
it). The recomputed row is compared with the recorded one.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

from swarm.errors import UsageError
from swarm.flight.metrics import METRIC_COLUMNS, unicycle_metrics
from swarm.runs import rundir
from swarm.sweep import engine, rows
from swarm.sweep.rows import Row, RunMetrics
from swarm.sweep.tasks import fly_rig_into, key_row, rig_row

# A row recomputed by `swarm simulate` agrees with the fast path's to rounding.
REL_TOL = 1e-9
ABS_TOL = 1e-6


@dataclass
class Rerun:
    out: Path
    row: RunMetrics  # recomputed from the new run directory
    recorded: Row | None  # the sweep's row, when it has one

    def differences(self) -> list[str]:
        if self.recorded is None:
            return []
        out = []
        for col in METRIC_COLUMNS:
            a, b = self.recorded.get(col), self.row.get(col)
            if a is None and col in rows.ADDED_COLUMNS:  # a row recorded before the column
                continue
            if isinstance(a, int | float) and isinstance(b, int | float) and not (
                    isinstance(a, bool) or isinstance(b, bool)):
                if not math.isclose(float(a), float(b), rel_tol=REL_TOL, abs_tol=ABS_TOL):
                    out.append(f"{col}: recorded {a}, now {b}")
            elif a != b:
                out.append(f"{col}: recorded {a}, now {b}")
        return out


def rerun(sweep_dir: Path, rid: str, out: Path | None) -> Rerun:
    spec, log = engine.open_dir(sweep_dir)
    try:
        run = spec.find(rid)
    except KeyError:
        cells = ", ".join(c.id for c in spec.cells())
        raise UsageError(f"{rid}: no such run in {sweep_dir} (run ids are CELL-INDEX with "
                         f"cells {cells} and indices 00000..{spec.runs - 1:05d})") from None
    recorded = log.read().get(rid) if log.path.exists() else None
    row: RunMetrics
    target = out or Path("runs") / f"{spec.name}-{rid}-{time.strftime('%Y%m%d-%H%M%S')}"
    if spec.level == "rig":
        fly_rig_into(run, target)
        row, _ = rig_row(spec, run, target)
    else:
        from swarm.flight.simulate import simulate
        from swarm.runs.trajectory import write_truth

        scn = run.scenario
        rundir.prepare(target, scn)
        started = time.perf_counter()
        traj = simulate(scn)
        write_truth(target / rundir.TRUTH_FILE, traj)
        summary = rundir.write_summary(target, scn, traj,
                                       {"wall_time_s": time.perf_counter() - started,
                                        "sweep": {"dir": str(sweep_dir), "run_id": rid}})
        row = {**key_row(spec, run), **unicycle_metrics(traj, summary)}
    return Rerun(target, row, recorded)
