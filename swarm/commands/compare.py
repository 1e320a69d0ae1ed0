"""Fly one scenario with three vehicle models and compare them (the paper's Table II).

From the same starts: the unicycle in one process, the unicycle in the multi-process rig, and
the 6-DOF airframes with their autopilots in the rig. Writes OUT/compare.md (the table),
OUT/compare.json, OUT/radius_compare.png and one run directory per model.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm.errors import UsageError
from swarm.runs import rundir
from swarm.scenario import model as scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file (its model is ignored: all three fly)")
    p.add_argument("--out", type=Path, help="output directory (default runs/NAME-compare-TIME)")
    p.add_argument("--duration", type=float, help="s of sim time (default: the scenario's)")
    p.add_argument("--port-offset", type=int, default=0, help="move every UDP port by N")


def run(args: argparse.Namespace) -> int:
    from swarm.flight.compare import compare, markdown

    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration {args.duration}: must be a positive number of seconds")
    scn = scenario.load(args.scenario)
    out = args.out or rundir.default_dir(scn, "compare")
    doc = compare(scn, out, args.duration, args.port_offset)
    print(markdown(doc))
    print(f"wrote {out / 'compare.md'}, {out / 'radius_compare.png'}")
    return 0
