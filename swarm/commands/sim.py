"""Run the flight-dynamics process (what `swarm run` starts; for other hosts too).

With --config FILE (a run's config/sim.json, or one written by `swarm configs`) everything comes
from the file. With a SCENARIO instead it is resolved here, from the options below. The sim binds
the sim port of the scenario's `ports:` section, sends each OBC its sensor frames at
`ports.obc_hil_base + i` on the OBC host, feeds the radio network at `ports.link_feed`, and
writes truth.csv under its run directory (and with --tlog live tlogs of its traffic with each
OBC in tlog/). Status lines (JSON) go to standard output.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from swarm.errors import UsageError

if TYPE_CHECKING:
    from sim.config import SimConfig


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", help="scenario YAML file (or --config)")
    p.add_argument("--config", metavar="FILE", help="sim configuration file (swarm configs / "
                   "a run's config/sim.json): takes none of the options below")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true", help="advance only when every OBC "
                      "answered (default)")
    mode.add_argument("--realtime", action="store_true", help="pace sim time to the wall clock")
    p.add_argument("--speed", type=float, default=1.0, help="with --realtime: X times faster")
    p.add_argument("--duration", type=float, help="s of sim time (default: the scenario's)")
    p.add_argument("--out", type=Path, help="run directory for truth.csv (and tlog/)")
    p.add_argument("--tlog", action="store_true",
                   help="also write tlog/uav-N.tlog live (swarm tlog writes them from the "
                   "journals after the run)")
    p.add_argument("--no-radio", action="store_true", help="do not feed a radio network")
    p.add_argument("--obc-host", help="host the OBCs run on (default: ports.host)")
    p.add_argument("--port-offset", type=int, default=0, help="move every UDP port by N")
    p.add_argument("--control-stdin", action="store_true",
                   help="read `obc UAV HOST PORT` lines on stdin: UAV's OBC now listens there "
                   "(swarm run --scheduler moves a restarted OBC this way)")


_SCENARIO_OPTIONS = ("lockstep", "realtime", "duration", "out", "tlog", "no_radio", "obc_host")


def run(args: argparse.Namespace) -> int:
    from sim import process

    if args.config is not None:
        given = [f"--{name.replace('_', '-')}" for name in _SCENARIO_OPTIONS
                 if getattr(args, name) not in (None, False)]
        given += ["SCENARIO"] if args.scenario is not None else []
        given += ["--speed"] if args.speed != 1.0 else []
        given += ["--port-offset"] if args.port_offset else []
        if given:
            raise UsageError(f"--config {args.config}: {', '.join(given)} cannot be given too "
                             "(the file holds every setting)")
        cfg = _load(args.config)
    elif args.scenario is None:
        raise UsageError("give a SCENARIO or --config FILE")
    else:
        cfg = _resolve(args)
    from swarm.profiling import maybe_profile

    try:
        with maybe_profile("sim"):
            return process.main(cfg, control_fd=sys.stdin.fileno() if args.control_stdin
                                else None)
    except OSError as exc:
        raise UsageError(f"cannot start the sim: {exc}") from None


def _load(path: str) -> SimConfig:
    from sim.config import SimConfig
    from wire.configfile import ConfigFileError

    try:
        return SimConfig.load(path)
    except ConfigFileError as exc:
        raise UsageError(str(exc)) from None


def _resolve(args: argparse.Namespace) -> SimConfig:
    from swarm.scenario import model as scenario
    from swarm.scenario.wiring import sim_config, with_port_offset

    if args.speed <= 0:
        raise UsageError(f"--speed {args.speed}: must be positive")
    scn = with_port_offset(scenario.load(args.scenario), args.port_offset)
    scn.require_system_ids()
    return sim_config(scn, lockstep=not args.realtime, speed_factor=args.speed,
                      duration_s=args.duration, run_dir=args.out, radio=not args.no_radio,
                      obc_host=args.obc_host, tlog=args.tlog)
