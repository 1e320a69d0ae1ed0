"""Run the flight-dynamics process of a scenario (what `swarm run` starts; for other hosts too).

It binds the sim port of the scenario's `ports:` section, sends each OBC its sensor frames at
`ports.obc_hil_base + i` on --obc-host, feeds the radio network at `ports.link_feed`, and
writes truth.csv under --out (and with --tlog live tlogs of its traffic with each OBC in
tlog/). Status lines (JSON) go to standard output.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm import scenario
from swarm.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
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


def run(args: argparse.Namespace) -> int:
    from sim import process
    from swarm.wiring import sim_config, with_port_offset

    if args.speed <= 0:
        raise UsageError(f"--speed {args.speed}: must be positive")
    scn = with_port_offset(scenario.load(args.scenario), args.port_offset)
    scn.require_system_ids()
    cfg = sim_config(scn, lockstep=not args.realtime, speed_factor=args.speed,
                     duration_s=args.duration, run_dir=args.out, radio=not args.no_radio,
                     obc_host=args.obc_host, tlog=args.tlog)
    from swarm.profiling import maybe_profile

    try:
        with maybe_profile("sim"):
            return process.main(cfg)
    except OSError as exc:
        raise UsageError(f"cannot start the sim: {exc}") from None
