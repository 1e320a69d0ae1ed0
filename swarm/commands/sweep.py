"""Monte Carlo sweeps: many runs over starts, gains, wind and radio loss, on Dask.

    swarm sweep SWEEP.yaml [--out DIR] [--workers N] [--scheduler tcp://HOST:8786] [--resume]
                           [--allow-mixed]
    swarm sweep rerun SWEEP_DIR RUN_ID [--out DIR]
    swarm sweep report SWEEP_DIR
    swarm sweep compare SWEEP_DIR[:CELL] SWEEP_DIR[:CELL]

The first flies every run of the sweep file (this machine's cores through a Dask LocalCluster,
or the Dask cluster at --scheduler), appending each finished run's row to DIR/runs.csv, and ends
with cells.json, summary.md, the plots and the per-cell table. The second turns one row into an
ordinary run directory (logs, journals, plots) and checks that it reproduces the row. The third
writes cells.json, summary.md and the plots again from runs.csv, flying nothing. The fourth
prints the differences of two cells' figures with their intervals and exact-test p-values, and
whether the data resolve each.
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path
from typing import TYPE_CHECKING

from swarm.errors import UsageError
from swarm.progress import ProgressLine

if TYPE_CHECKING:
    from swarm.sweep.compare import Side


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", help="a sweep YAML file, `rerun` followed by SWEEP_DIR RUN_ID, "
                   "`report` followed by SWEEP_DIR, or `compare` followed by two "
                   "SWEEP_DIR[:CELL]")
    p.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    p.add_argument("--out", type=Path, help="sweep directory (default runs/sweep-NAME-TIME); "
                   "for rerun, the run directory")
    p.add_argument("--workers", type=int, help="local Dask workers (default: every core)")
    p.add_argument("--scheduler", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--resume", action="store_true",
                   help="fly only the runs missing from --out's runs.csv")
    p.add_argument("--allow-mixed", action="store_true",
                   help="with --resume: fly the missing runs also when the rows there were "
                   "flown by another version of swarm-hils (each row names its version)")
    p.add_argument("--batch", type=int, help="unicycle runs flown together per task")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    if args.sweep == "rerun":
        return _rerun(args)
    if args.sweep == "report":
        return _report(args)
    if args.sweep == "compare":
        return _compare(args)
    if args.rest:
        raise UsageError(f"unexpected arguments {' '.join(args.rest)!r} after the sweep file")
    from swarm.sweep import engine, results
    from swarm.sweep import spec as spec_mod

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be at least 1")
    if args.batch is not None and args.batch < 1:
        raise UsageError(f"--batch {args.batch}: must be at least 1")
    if args.workers is not None and args.scheduler is not None:
        raise UsageError("--workers is for the local cluster; the --scheduler's cluster has "
                         "its own workers")
    if args.allow_mixed and not args.resume:
        raise UsageError("--allow-mixed goes with --resume: a new sweep has no rows to mix with")
    if args.resume and args.out is None:
        raise UsageError("--resume needs --out: the sweep directory to complete")
    spec = spec_mod.load(args.sweep)
    out = args.out or Path("runs") / f"sweep-{spec.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    line = ProgressLine(enabled=False if args.quiet else None)
    started = time.perf_counter()
    rows = engine.execute(spec, out, workers=args.workers, scheduler=args.scheduler,
                          resume=args.resume, batch=args.batch, show=line.show,
                          allow_mixed=args.allow_mixed)
    wall = time.perf_counter() - started
    line.done()
    print(results.write(out, spec, rows, wall))
    failed = sum(1 for r in rows.values() if r.get("error"))
    print(f"{len(rows)} runs ({failed} failed); this invocation took {wall:.1f} s of wall time; "
          f"sweep directory: {out}")
    return 0


def _report(args: argparse.Namespace) -> int:
    if len(args.rest) != 1:
        raise UsageError("usage: swarm sweep report SWEEP_DIR")
    from swarm.sweep import engine, results

    sweep_dir = Path(args.rest[0])
    spec, rows = engine.read_dir(sweep_dir)
    print(results.write(sweep_dir, spec, rows))
    print(f"{len(rows)} runs; cells.json, summary.md and the plots written again in {sweep_dir}")
    return 0


def _side(arg: str) -> Side:
    """SWEEP_DIR[:CELL] as one side of a comparison (the only cell when CELL is left out)."""
    from swarm.sweep import engine, results
    from swarm.sweep.compare import Side

    named = re.fullmatch(r"(.+):(c\d+)", arg)  # cell ids are c00, c01, ...
    folder, cell_id = (named.group(1), named.group(2)) if named else (arg, "")
    spec, rows = engine.read_dir(Path(folder))
    cells = {c.id: c for c in spec.cells()}
    if not cell_id and len(cells) == 1:
        cell_id = next(iter(cells))
    if cell_id not in cells:
        raise UsageError(f"{arg}: name a cell of {folder} as {folder}:CELL, one of "
                         + ", ".join(f"{c.id} ({c.label()})" for c in cells.values()))
    stats = next(s for s in results.cell_stats(spec, rows) if s["cell"] == cell_id)
    cell = cells[cell_id]
    return Side(f"{folder}:{cell_id} ({cell.label()})", stats,
                [r for r in rows.values() if r["cell"] == cell_id], spec.seed, cell.key)


def _compare(args: argparse.Namespace) -> int:
    if len(args.rest) != 2:
        raise UsageError("usage: swarm sweep compare SWEEP_DIR[:CELL] SWEEP_DIR[:CELL]")
    from swarm.sweep.compare import report

    print(report(_side(args.rest[0]), _side(args.rest[1])))
    return 0


def _rerun(args: argparse.Namespace) -> int:
    if len(args.rest) != 2:
        raise UsageError("usage: swarm sweep rerun SWEEP_DIR RUN_ID [--out DIR]")
    from swarm.sweep.rerun import rerun

    sweep_dir, rid = Path(args.rest[0]), args.rest[1]
    result = rerun(sweep_dir, rid, args.out)
    diffs = result.differences()
    print(f"{rid}: run directory {result.out}")
    if result.recorded is None:
        print(f"{rid}: not yet in {sweep_dir / 'runs.csv'}: nothing to compare")
        return 0
    if diffs:
        print(f"{rid}: DIFFERS from the sweep's row: " + "; ".join(diffs))
        return 1
    print(f"{rid}: reproduces the sweep's row (d = {result.row['d']}, settled: "
          f"{result.row['settled']}, settling time {result.row['settling_time_s']} s)")
    return 0
