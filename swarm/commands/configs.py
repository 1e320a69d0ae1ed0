"""Write each rig process's configuration file from a scenario (for processes started by hand).

Resolves SCENARIO as `swarm run` does (defaults, every port with --port-offset applied, the
6-DOF autopilot designed from the airframe's trim) and writes OUT/sim.json, OUT/obc-N.json
(one per UAV) and OUT/link.json. Start them with `swarm sim --config OUT/sim.json`, `swarm
link --config OUT/link.json` and, on each companion computer, `swarm obc --config
OUT/obc-N.json [--radio /dev/ttyUSB0]`. Paths in the files (the run directory, the radios'
ports) are used as written, relative ones from the directory each process starts in.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm.errors import UserError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", type=Path, required=True, help="directory for the files")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", action="store_true",
                      help="the sim advances a frame only when every OBC answered (default)")
    mode.add_argument("--realtime", action="store_true", help="pace sim time to the wall clock")
    p.add_argument("--speed", type=float, help="with --realtime: X times faster than real time")
    p.add_argument("--duration", type=float, help="s of sim time (default: the scenario's)")
    p.add_argument("--port-offset", type=int, default=0, help="move every UDP port by N")
    p.add_argument("--run-dir", type=Path,
                   help="where the processes write truth.csv, journal/, params/ and radio/ "
                   "(default: OUT)")
    p.add_argument("--sim-host", help="where the OBCs find the sim (default: ports.host)")
    p.add_argument("--obc-host", help="where the sim finds the OBCs (default: ports.host)")
    p.add_argument("--tlog", action="store_true", help="the sim also writes live tlogs")


def run(args: argparse.Namespace) -> int:
    from swarm.commands.run import checked_clock
    from swarm.scenario import model as scenario
    from swarm.scenario.wiring import RunOptions, resolve, write_configs

    speed = checked_clock(args)
    scn = scenario.load(args.scenario)
    opts = RunOptions(lockstep=not args.realtime, speed_factor=speed, duration_s=args.duration,
                      port_offset=args.port_offset, tlog=args.tlog, sim_host=args.sim_host,
                      obc_host=args.obc_host)
    resolved = resolve(scn, opts, args.run_dir or args.out)
    try:
        files = write_configs(resolved, args.out)
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or args.out}: {exc.strerror}") from None
    for name, path in files.items():
        print(f"{name} {path}")
    return 0
