"""Run one UAV's on-board computer (what `swarm run` starts; or on a companion computer).

It listens for the sim on `ports.obc_hil_base + N`, serves ground stations on
`ports.obc_gcs_base + N`, talks to the other UAVs through its radio (--radio: a pty path, a real
/dev/ttyUSB0, or socket://host:port), and with --out keeps its journal in OUT/journal/ and its
tuned parameters in OUT/params/ (restored when it restarts). It prints READY once listening.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from swarm import scenario
from swarm.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--uav", type=int, required=True, help="UAV number (1-based) = system id")
    p.add_argument("--lockstep", action="store_true", help="the sim runs in lockstep")
    p.add_argument("--radio", help="serial port of this UAV's radio (default: none)")
    p.add_argument("--sim-host", help="host of the sim (default: ports.host)")
    p.add_argument("--out", type=Path, help="run directory (journal/, params/)")
    p.add_argument("--restart", type=int, default=0, help="restart count (journal name)")
    p.add_argument("--port-offset", type=int, default=0, help="move every UDP port by N")


def run(args: argparse.Namespace) -> int:
    from obc import process
    from swarm.wiring import RunLayout, obc_config, obc_endpoints, with_port_offset

    scn = with_port_offset(scenario.load(args.scenario), args.port_offset)
    scn.require_system_ids()
    if not 1 <= args.uav <= scn.n:
        raise UsageError(f"--uav {args.uav}: the scenario has UAVs 1..{scn.n}")
    logging.basicConfig(stream=sys.stderr, level=logging.INFO,
                        format=f"%(asctime)s obc-{args.uav} %(levelname)s %(message)s")
    cfg = obc_config(scn, args.uav, lockstep=args.lockstep)
    ends = obc_endpoints(scn, args.uav, radio=args.radio, sim_host=args.sim_host)
    journal = params = None
    if args.out is not None:
        layout = RunLayout(args.out)
        layout.make()
        journal = layout.journal(args.uav, args.restart)
        params = layout.params(args.uav)
    from swarm.profiling import maybe_profile

    key = None
    if scn.signing.key_file is not None:
        import dataclasses

        from obc.signing import SigningKeyError, load_key, now_timestamp

        try:
            key = load_key(scn.signing.key_file)
        except SigningKeyError as exc:
            raise UsageError(f"UAV {args.uav}: {exc}") from None
        # Signed packets stamped more than a minute before this start cannot open a stream
        # (replays into a restarted OBC); kept in the config, so the journal replays it.
        cfg = dataclasses.replace(cfg, signing_epoch_us=now_timestamp() * 10)
    try:
        with maybe_profile(f"obc-{args.uav}"):
            return process.main(cfg, ends, journal, params, key)
    except OSError as exc:
        raise UsageError(f"UAV {args.uav}: cannot start the OBC: {exc}") from None
