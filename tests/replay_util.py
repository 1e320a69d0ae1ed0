"""Journals for the replay and bad-input tests, written by the current OBC code.

The golden run's inputs are fed to a fresh core and journaled the way obc/process.py journals
(each input, then the core's outputs, then its events; the exit record last). Tests that edit
or damage a journal start from these, so that a deliberate change of the OBC's behaviour fails
tests/test_replay_golden.py (until the golden run is re-recorded) and nothing else.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from obc import journal
from obc.config import ObcConfig
from obc.core import ObcCore
from obc.journal import Channel, JournalWriter, Kind
from swarm.rig import golden

GOLDEN = Path(__file__).resolve().parent / "golden" / golden.GOLDEN_NAME
N_UAVS = 3
# A block per ~1 s of sim time, as a lockstep OBC at 20x writes one every 50 ms of wall time
FLUSH_EVERY_INPUTS = 55


def record(path: Path, config: ObcConfig, params: dict[str, float], key: bytes | None,
           inputs: list[tuple[Channel, bytes]]) -> Path:
    """A journal as obc/process.py writes it, of a core fed `inputs`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    core = ObcCore(config, params, key)
    w = JournalWriter(path, {"config": config.to_dict(), "params": params, "format": 1})
    for k, (channel, payload) in enumerate(inputs):
        if k and k % FLUSH_EVERY_INPUTS == 0:
            w.flush()
        w.add(Kind.INPUT, channel, core.time_us, payload)
        feed = {Channel.SIM: core.on_sim, Channel.RADIO: core.on_radio}.get(channel,
                                                                             core.on_gcs)
        for out_channel, out in feed(payload):
            w.add(Kind.OUTPUT, out_channel, core.time_us, out)
        for ev in core.take_events():
            w.event(core.time_us, ev)
    w.event(core.time_us, {"event": "exit", "stats": {}, "dropped": core.dropped})
    w.close()
    return path


def golden_inputs(uav: int, first: int = 0, count: int | None = None,
                  gcs: dict[int, bytes] | None = None
                  ) -> tuple[ObcConfig, list[tuple[Channel, bytes]]]:
    """UAV `uav`'s golden configuration and its inputs from sensor frame `first` on (`count`
    frames, or all), with the datagrams `gcs` (by frame number) from a ground station after
    the frames they are keyed by."""
    source = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal")
    inputs: list[tuple[Channel, bytes]] = []
    frame = -1
    for r in source.records:
        if r.kind != Kind.INPUT:
            continue
        if r.channel == Channel.SIM:
            frame += 1
        if frame < first or (count is not None and frame >= first + count):
            continue
        inputs.append((r.channel, r.payload))
        if r.channel == Channel.SIM and gcs and frame - first in gcs:
            inputs.append((Channel.GCS, gcs[frame - first]))
    return ObcConfig.from_dict(source.header["config"]), inputs


def current_run(dst: Path) -> Path:
    """A run directory like the golden one whose journals the current code wrote."""
    dst.mkdir(parents=True)
    for name in ("scenario.yaml", "truth.csv"):
        shutil.copy2(GOLDEN / name, dst / name)
    for uav in range(1, N_UAVS + 1):
        config, inputs = golden_inputs(uav)
        record(dst / "journal" / f"uav-{uav}.journal", config, {}, None, inputs)
    return dst
