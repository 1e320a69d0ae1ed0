"""Replay a run's OBC journals into fresh cores and check that the outputs are identical.

    swarm replay RUN_DIR [--uav N] [--key FILE]
    swarm replay RUN_DIR/journal/uav-2.r1.journal

Each journal (uav-N.journal, and uav-N.rK.journal for restarts) is fed, input by input, to a
new OBC core built by the current code from the journal's header; every output (channel,
sim time, bytes), every core event and the final drop counters must be what was recorded
(the contract is in swarm/runs/replay.py). One line per journal: `identical` with its records,
frames and sim time span; or `DIVERGED` with the first difference: sim time, channel,
message, field, recorded and replayed value; or `DAMAGED`; or `UNUSABLE` and why. Each line
also names the version that recorded the journal beside the one replaying it. A journal
with a torn tail (killed run, truncated file: the last record incomplete, nothing readable
after it) is replayed as far as it is readable, and the line says where and why it stops. A
damaged journal (an unreadable stretch with readable records after it) is replayed up to the
damage and on after it from where the reader resynchronised; the line gives each unreadable
stretch (bytes, records lost, sim time), the records verified after it and those that could
not be checked.

The signing key (journals of OBCs that required signed ground-station writes) is read from
the file the run's scenario.yaml names, or from --key.

Exit status: 0 every journal identical (also when cut short); 1 at least one diverged
(before any damage); 2 none diverged but at least one was unusable (not a journal,
unreadable header, configuration the current code rejects, no complete record at all, no
signing key), or no journal at all; 3 none of these, but at least one journal is damaged.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm.errors import UsageError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("run_dir", type=Path, help="a run directory of swarm run (or one journal)")
    p.add_argument("--uav", type=int, help="only this UAV's journals (its restarts too)")
    p.add_argument("--key", type=Path,
                   help="signing key file (default: the scenario's signing.key_file)")


def run(args: argparse.Namespace) -> int:
    from swarm.runs import replay

    try:
        results = replay.replay_run(args.run_dir, args.uav, args.key)
    except replay.ReplayError as exc:
        raise UsageError(str(exc)) from None
    for result in results:
        print(result.line())
    return replay.exit_code(results)
