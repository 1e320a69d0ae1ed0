"""Measure this machine: 6-DOF kernel vs JSBSim, lockstep and realtime rigs, radios, OBC memory.

Prints a table as results come in (on stderr with --json, whose one JSON object is then the
only thing on stdout). The full suite takes about 15 minutes on a 2-core machine (the realtime
hold at N = 50 alone is 5 minutes); --quick takes under a minute with tiny N and durations (a
smoke test, not the figures). --only runs some sections; --n and --duration replace the N and
the simulated seconds of the rig runs (to iterate on one case); --update FILE measures them
again into a saved document. Set SWARM_PROFILE=DIR to get a cProfile of every process of the
rig runs.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from pathlib import Path
from typing import Any

from swarm.bench import report as bench_report
from swarm.bench import suite as bench
from swarm.bench.document import BenchDoc
from swarm.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true",
                   help="tiny N and a few seconds per run (under a minute)")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.add_argument("--only", nargs="+", choices=bench.SECTIONS, metavar="SECTION",
                   help=f"run only these sections ({', '.join(bench.SECTIONS)})")
    p.add_argument("--n", type=int, nargs="+", metavar="N",
                   help="N of the fdm, lockstep and realtime sections instead of the plan's")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated seconds of every lockstep and realtime run")
    p.add_argument("--out", type=Path, metavar="FILE",
                   help="write the JSON document here (rewritten as results come)")
    p.add_argument("--plot", type=Path, metavar="DIR",
                   help=f"write DIR/{bench_report.PLOT_FILE}, cost against N")
    p.add_argument("--markdown", action="store_true",
                   help="print the performance tables (docs/performance.md) at the end")
    p.add_argument("--runs", type=Path, metavar="DIR",
                   help="keep the rig runs' directories here (default: a temporary one)")
    p.add_argument("--update", type=Path, metavar="FILE",
                   help="measure what is selected again into the saved document FILE (kept "
                        "otherwise) and write it back (or to --out)")
    p.add_argument("--from", dest="from_file", type=Path, metavar="FILE",
                   help="show a saved JSON document (table, --markdown, --plot); measure nothing")


def _write(path: Path, doc: BenchDoc) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    tmp.replace(path)


def _load(path: Path, option: str) -> BenchDoc:
    try:
        doc: BenchDoc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise UsageError(f"{option} {path}: not a readable JSON document ({exc})") from None
    if not isinstance(doc, dict) or "machine" not in doc:
        raise UsageError(f"{option} {path}: not a swarm bench document")
    return doc


def run(args: argparse.Namespace) -> int:
    table = sys.stderr if args.json else sys.stdout

    def show(line: str) -> None:
        table.write(line + "\n")
        table.flush()

    if args.from_file is not None:
        doc = _load(args.from_file, "--from")
        show(bench_report.HEADER)
        for line in bench_report.rows(doc) + bench_report.target_rows(doc):
            show(line)
    else:
        if args.n is not None and min(args.n) < 1:
            raise UsageError(f"--n {' '.join(map(str, args.n))}: N must be at least 1")
        if args.duration is not None and not (math.isfinite(args.duration)
                                              and args.duration > 0):
            raise UsageError(f"--duration {args.duration}: must be a positive number of seconds")
        plan = bench.make_plan(args.quick, args.n, args.duration)
        base = None if args.update is None else _load(args.update, "--update")
        out = args.out or args.update
        suite: bench.Suite

        def report(section: str, key: str | None, entry: Any) -> None:
            show(bench_report.row(section, key, entry, suite.doc))
            if out is not None:
                _write(out, suite.doc)

        try:
            suite = bench.Suite(plan, report, args.runs, base)
        except ValueError as exc:
            raise UsageError(f"--update {args.update}: {exc}") from None
        # SIGTERM (and SIGINT, even where a shell started us with it ignored) stop the run in
        # progress cleanly: the launcher is told to stop its processes
        signal.signal(signal.SIGTERM, signal.default_int_handler)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        show(bench_report.HEADER)
        doc = suite.run(args.only or bench.SECTIONS)
        for line in bench_report.target_rows(doc):
            show(line)
        show(f"({doc['elapsed_s']:.0f} s)")
        if out is not None:
            _write(out, doc)
    if args.plot is not None:
        args.plot.mkdir(parents=True, exist_ok=True)
        bench_report.plot(doc, str(args.plot / bench_report.PLOT_FILE))
    if args.markdown:
        show("")
        show(bench_report.markdown(doc))
    if args.json:
        sys.stdout.write(json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return 1 if doc.get("errors") else 0
