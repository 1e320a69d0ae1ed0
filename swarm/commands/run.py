"""Run a HILS-style scenario: the sim, the radio network and one OBC process per UAV.

Starts every process, wires their ports from the scenario, shows a progress line (sim time,
real-time factor, settled or not), stops everything in order at the end or on Ctrl-C, and
writes the run directory: summary.json and plots (as `swarm simulate`), endpoints.json,
journals, tuned parameters, radio statistics, ground truth and each process's log. The tlogs
are written from the journals by `swarm tlog RUN_DIR` (or live by the sim with --tlog).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm.errors import UsageError
from swarm.runs import rundir
from swarm.runs.realtime import ADVICE
from swarm.scenario import model as scenario


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true",
                      help="advance a frame only when every OBC answered (default)")
    mode.add_argument("--realtime", action="store_true", help="pace sim time to the wall clock")
    p.add_argument("--speed", type=float, help="with --realtime: X times faster than real time")
    p.add_argument("--duration", type=float, help="s of sim time (default: the scenario's)")
    p.add_argument("--out", type=Path, help="run directory (default runs/NAME-run-TIME)")
    p.add_argument("--port-offset", type=int, default=0,
                   help="move every UDP port of the scenario by N (two swarms side by side)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--no-plots", dest="plots", action="store_false",
                   help="no trajectory.png and radius.png (about a second less per run; "
                        "`swarm report RUN` draws them later)")
    p.add_argument("--scheduler", metavar="tcp://HOST:8786",
                   help="run the processes on the workers of this Dask cluster: the sim and "
                   "the radio network on one, the OBCs spread over the others "
                   "(docs/multihost.md)")
    p.add_argument("--hil-via", metavar="HOST",
                   help="the sim and the OBCs send their HIL datagrams to HOST, a relay or "
                   "proxy listening on the same ports, instead of to one another "
                   "(docs/multihost.md)")
    p.add_argument("--radio-via", metavar="HOST",
                   help="with --scheduler: the OBCs open their radios' TCP connections at HOST, "
                   "a relay or proxy listening on the same ports, instead of at the radio "
                   "network's host (docs/multihost.md)")
    p.add_argument("--tlog", action="store_true",
                   help="the sim also writes tlog/uav-N.tlog live (twice the volume; "
                   "`swarm tlog RUN_DIR` writes them from the journals afterwards)")


def checked_clock(args: argparse.Namespace) -> float:
    """The speed factor of --realtime [--speed X] (1 in lockstep), with --duration checked:
    UsageError naming the option (`swarm run` and `swarm configs` take the same ones)."""
    if args.speed is not None and not args.realtime:
        raise UsageError("--speed needs --realtime")
    speed = 1.0 if args.speed is None else args.speed
    if speed <= 0:
        raise UsageError(f"--speed {speed}: must be positive")
    if args.duration is not None and args.duration <= 0:
        raise UsageError(f"--duration {args.duration}: must be a positive number of seconds")
    return speed


def run(args: argparse.Namespace) -> int:
    from swarm.rig import launcher
    from swarm.runs.report import comparison_table

    speed = checked_clock(args)
    if args.radio_via is not None and args.scheduler is None:
        raise UsageError("--radio-via needs --scheduler (on one host the radios are serial "
                         "ports, not TCP connections)")
    scn = scenario.load(args.scenario)
    out = args.out or rundir.default_dir(scn, "run")
    opts = launcher.RunOptions(lockstep=not args.realtime, speed_factor=speed,
                               duration_s=args.duration, quiet=args.quiet, plots=args.plots,
                               port_offset=args.port_offset, tlog=args.tlog,
                               scheduler=args.scheduler, hil_via=args.hil_via,
                               radio_via=args.radio_via)
    if args.scheduler is None:
        summary = launcher.run(scn, out, opts)
    else:  # distributed is imported only for a run that needs it
        from swarm.rig import cluster

        summary = cluster.run(scn, out, opts)
    print(comparison_table(summary))
    sim = summary.get("sim", {})
    restarts = summary["supervision"]["restarts"]
    print(f"{summary['mode']}: {summary['duration_s']:g} s of sim time in "
          f"{summary['wall_time_s']:.1f} s (RTF {sim.get('rtf', 0.0):.1f}x)"
          + (f"; restarts: {restarts}" if restarts else "")
          + ("; INTERRUPTED" if summary["interrupted"] else ""))
    print(f"run directory: {out}")
    verdict = summary.get("realtime")
    if verdict is not None and verdict["held"] is False:
        print(f"swarm run: warning: realtime x{speed:g} did not keep up: {verdict['reason']}; "
              f"{ADVICE}", file=sys.stderr)
    if summary["interrupted"]:
        return 130
    sim_exit = summary["processes"].get("sim", {}).get("exit_code")
    if not sim.get("done") or sim_exit != 0:
        print(f"swarm run: the flight-dynamics process ended before the run did (exit code "
              f"{sim_exit}) at t = {summary['duration_s']:g} s; see {out / 'logs' / 'sim.log'}",
              file=sys.stderr)
        return 1
    return 0
