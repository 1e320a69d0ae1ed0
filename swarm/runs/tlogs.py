"""MAVLink telemetry logs (.tlog) written from the OBC journals, on demand.

The journal of UAV N holds every sim datagram its OBC processed and every answer its core
produced, so the sim <-> OBC traffic of a run is there once; ``swarm tlog RUN_DIR`` writes
``tlog/uav-N.tlog`` from it (the journals of a restarted OBC, ``uav-N.rK.journal``, follow
in order) for ``mavlogdump.py`` and MAVExplorer. Each packet is stamped with the wall-clock
time the run started plus the core's sim time once it had the packet (for an input: the sim
time after processing it, the time of the record that follows it). The wrapper's lockstep
RADIO_TX counts are not in the journals and not in these tlogs; nor is radio or
ground-station traffic.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from obc import journal
from obc.journal import Channel, Kind
from sim.tlog import TlogWriter
from swarm.runs import replay
from wire.fastmav import packets


@dataclass(frozen=True)
class TlogWritten:
    path: Path
    packets: int
    journals: int
    problems: list[str]  # journals that could not be read, or were read only in part


def run_epoch_us(run_dir: Path) -> int:
    """Wall-clock microseconds at the start of the run: the launcher's first event
    (events.json), else the modification time of the scenario file."""
    try:
        events = json.loads((run_dir / "events.json").read_text(encoding="utf-8"))
        return int(float(events[0]["wall_s"]) * 1e6)
    except (OSError, ValueError, LookupError, TypeError):
        pass
    try:
        return int((run_dir / "scenario.yaml").stat().st_mtime * 1e6)
    except OSError:
        return 0


def write_tlogs(run_dir: Path, uav: int | None = None,
                out_dir: Path | None = None) -> list[TlogWritten]:
    """One tlog per UAV of the run (or of `uav`) into `out_dir` (default RUN/tlog/).

    ReplayError when the run has no journal; OSError when a tlog cannot be written (the
    others written before it are complete)."""
    run_dir = Path(run_dir)
    paths = replay.journal_paths(run_dir, uav)
    by_uav: dict[int, list[Path]] = {}
    for p in paths:
        by_uav.setdefault(int(p.name.split(".")[0].removeprefix("uav-")), []).append(p)
    out_dir = Path(out_dir) if out_dir is not None else run_dir / "tlog"
    out_dir.mkdir(parents=True, exist_ok=True)
    epoch = run_epoch_us(run_dir)
    written = []
    for n, journals in sorted(by_uav.items()):
        target = out_dir / f"uav-{n}.tlog"
        tmp = target.with_suffix(".tlog.tmp")
        count = 0
        problems = []
        writer = TlogWriter(tmp)
        try:
            for path in journals:
                try:
                    jr = journal.read(path)
                except journal.JournalError as exc:
                    problems.append(str(exc))
                    continue
                if jr.gaps or jr.stopped:
                    problems.append(f"{path.name}: {jr.integrity()}")
                count += _add_journal(writer, jr, epoch)
                writer.flush()
            writer.close()
            os.replace(tmp, target)
        except OSError:
            writer.close_quietly()
            tmp.unlink(missing_ok=True)
            raise
        written.append(TlogWritten(target, count, len(journals), problems))
    return written


def _add_journal(writer: TlogWriter, jr: journal.Journal, epoch_us: int) -> int:
    records = jr.records
    count = 0
    for k, rec in enumerate(records):
        if rec.channel != Channel.SIM or rec.kind == Kind.EVENT:
            continue
        t_us = rec.time_us
        if rec.kind == Kind.INPUT and k + 1 < len(records):
            t_us = records[k + 1].time_us  # the core's time once it had processed it
        pkts = packets(rec.payload)
        writer.add_packets(epoch_us + t_us, pkts)
        count += len(pkts)
    return count
