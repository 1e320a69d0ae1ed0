"""Write the MAVLink telemetry logs (.tlog) of a run from its OBC journals.

    swarm tlog RUN_DIR [--uav N] [--out DIR]

One tlog per UAV (default RUN_DIR/tlog/uav-N.tlog) with the sim <-> OBC traffic its OBC
journaled: the sim's sensor datagrams and the OBC's actuator answers, stamped with the run's
start time plus sim time (swarm/runs/tlogs.py), for pymavlink's mavlogdump.py and MAVExplorer. A
journal cut short or damaged gives what is readable of it, and a line saying so.

Exit status: 0 written; 1 a tlog could not be written (the line says which and why); 2 no
journal to write from.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm.errors import UsageError, UserError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("run_dir", type=Path, help="a run directory of swarm run")
    p.add_argument("--uav", type=int, help="only this UAV")
    p.add_argument("--out", type=Path, help="directory for the tlogs (default RUN_DIR/tlog)")


def run(args: argparse.Namespace) -> int:
    from swarm.runs import replay, tlogs

    if not args.run_dir.is_dir():
        raise UsageError(f"{args.run_dir}: no such run directory")
    try:
        written = tlogs.write_tlogs(args.run_dir, args.uav, args.out)
    except replay.ReplayError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or 'a tlog'}: {exc.strerror}") from None
    for w in written:
        print(f"{w.path}: {w.packets} packets from {w.journals} journal"
              f"{'' if w.journals == 1 else 's'}")
        for problem in w.problems:
            print(f"  {problem}", file=sys.stderr)
    return 0
