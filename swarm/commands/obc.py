"""Run one UAV's on-board computer from its configuration file (what `swarm run` starts).

FILE is an OBC configuration written by `swarm run` (RUN/config/obc-N.json) or by `swarm
configs SCENARIO --out DIR` on the development machine (DIR/obc-N.json), so a companion computer
needs the file, not the scenario or the simulator. The OBC listens for the sim on its HIL port,
serves ground stations on its GCS port, talks to the other UAVs through its radio (a pty path,
a real /dev/ttyUSB0 or socket://host:port), and with a run directory keeps its journal in
journal/ and its tuned parameters in params/ (restored when it restarts). It prints READY
once listening.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

from swarm.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, metavar="FILE",
                   help="OBC configuration file (swarm configs / a run's config/obc-N.json)")
    p.add_argument("--radio", help="serial port of this UAV's radio (instead of the file's)")
    p.add_argument("--sim-host", help="host of the sim (instead of the file's)")
    p.add_argument("--out", type=Path, help="run directory for journal/ and params/ "
                   "(instead of the file's)")
    p.add_argument("--restart", type=int, default=0, help="restart count (journal name)")


def run(args: argparse.Namespace) -> int:
    # Imports stay light: this process must not load the simulator's libraries (numba,
    # scipy, matplotlib); everything designed from the airframe is already in the file.
    from obc import process
    from obc.config import ObcProcessConfig
    from swarm.runlayout import RunLayout
    from wire.configfile import ConfigFileError

    try:
        start = ObcProcessConfig.load(args.config)
    except ConfigFileError as exc:
        raise UsageError(str(exc)) from None
    if args.restart < 0:
        raise UsageError(f"--restart {args.restart}: must be 0 or more")
    cfg, ends = start.config, start.endpoints
    if args.radio is not None:
        ends = dataclasses.replace(ends, radio=args.radio)
    if args.sim_host is not None:
        ends = dataclasses.replace(ends, sim=(args.sim_host, ends.sim[1]))
    uav = cfg.sysid
    logging.basicConfig(stream=sys.stderr, level=logging.INFO,
                        format=f"%(asctime)s obc-{uav} %(levelname)s %(message)s")
    run_dir = args.out if args.out is not None else (
        None if start.run_dir is None else Path(start.run_dir))
    journal = params = None
    if run_dir is not None:
        layout = RunLayout(run_dir)
        layout.make()
        journal = layout.journal(uav, args.restart)
        params = layout.params(uav)
    from swarm.profiling import maybe_profile

    key = None
    if cfg.signing and start.signing_key_file is not None:  # load() refuses one without other
        from obc.signing import SigningKeyError, load_key, now_timestamp

        try:
            key = load_key(start.signing_key_file)
        except SigningKeyError as exc:
            raise UsageError(f"UAV {uav}: {exc}") from None
        # Signed packets stamped more than a minute before this start cannot open a stream
        # (replays into a restarted OBC); kept in the config, so the journal replays it.
        cfg = dataclasses.replace(cfg, signing_epoch_us=now_timestamp() * 10)
    order = None
    if start.lockstep_frame_us is not None:
        from obc.frameorder import FrameOrder

        order = FrameOrder(start.lockstep_frame_us)
    try:
        with maybe_profile(f"obc-{uav}"):
            return process.main(cfg, ends, journal, params, key, order)
    except OSError as exc:
        raise UsageError(f"UAV {uav}: cannot start the OBC: {exc}") from None
