"""Run the kinematic (unicycle) model in one process: a quick numerical experiment.

Prints a Table-I-style comparison of the analytic and simulated formation and writes a run
directory: scenario.yaml (as resolved), truth.csv, summary.json, trajectory.png, radius.png.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from swarm.errors import UsageError, UserError
from swarm.flight.simulate import simulate
from swarm.progress import ProgressLine
from swarm.runs import rundir
from swarm.runs.trajectory import write_truth
from swarm.scenario import model as scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", type=Path, help="run directory (default runs/NAME-simulate-TIME)")
    p.add_argument("--duration", type=float, help="override the scenario's duration (s)")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def run(args: argparse.Namespace) -> int:
    scn = scenario.load(args.scenario)
    if scn.model != "unicycle":
        raise UsageError(f"{args.scenario}: model: {scn.model!r}: swarm simulate flies the "
                         "unicycle model; use `swarm run` for the 6-DOF stack")
    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration {args.duration}: must be a positive number of seconds")
    duration = scn.duration_s if args.duration is None else args.duration
    out = rundir.prepare(args.out or rundir.default_dir(scn, "simulate"), scn)
    line = ProgressLine(enabled=False if args.quiet else None)
    started = time.perf_counter()
    traj = simulate(scn, duration,
                    progress=lambda t: line.show(f"simulate {scn.name}: {t:7.1f} / "
                                                 f"{duration:g} s"))
    wall = time.perf_counter() - started
    line.done()
    try:
        write_truth(out / rundir.TRUTH_FILE, traj)
    except OSError as exc:
        raise UserError(f"cannot write {out / rundir.TRUTH_FILE}: {exc.strerror}") from None
    s = rundir.write_summary(out, scn, traj, {"wall_time_s": wall})
    from swarm.runs.report import comparison_table

    print(comparison_table(s))
    print(f"simulated {duration:g} s in {wall:.2f} s of wall time; run directory: {out}")
    return 0
