"""Regenerate summary.json and the plots of a run directory from its logs.

Works on a finished run and on one that was killed or stopped by a full disk: it reads
scenario.yaml, truth.csv (up to its last complete sample), events.json, sim-result.json and
link-stats.json, whichever exist, and checks each OBC journal's integrity (its CRCs: the
`journals` block of summary.json; `swarm replay` replays them).

Exit status: 0 written; 1 no usable ground truth, or a file that cannot be written (the line
names it and why; the table is printed all the same, and what was there stays whole); 2 a
damaged scenario.yaml; 3 written, but a journal is damaged (a line per damaged journal, as
`swarm replay` would exit 3).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm.errors import UserError
from swarm.runs import rundir
from swarm.runs.replay import DAMAGED_EXIT
from swarm.scenario import model as scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run_dir", type=Path, help="a run directory of swarm run or swarm simulate")


def run(args: argparse.Namespace) -> int:
    from swarm.runs.report import comparison_table

    out = args.run_dir
    if not (out / rundir.SCENARIO_FILE).is_file():
        raise UserError(f"{out}: not a run directory (no {rundir.SCENARIO_FILE})")
    scn = scenario.load(out / rundir.SCENARIO_FILE)
    try:
        s = rundir.summarize(out, scn)
    except rundir.RunDirError as exc:
        raise UserError(f"{out}: {exc}") from None
    except rundir.RunDirWriteError as exc:
        print(comparison_table(exc.summary))
        raise UserError(str(exc)) from None
    print(comparison_table(s))
    print(f"wrote {out / rundir.SUMMARY_FILE}, {out / rundir.TRAJECTORY_PLOT}, "
          f"{out / rundir.RADIUS_PLOT}")
    damaged = {name: j for name, j in s.get("journals", {}).items()
               if j["status"] in ("damaged", "unreadable")}
    for name, j in damaged.items():
        print(f"swarm report: journal {name}: {j['detail']}", file=sys.stderr)
    return DAMAGED_EXIT if damaged else 0
