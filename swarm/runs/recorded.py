"""A finished run read for the web ground station: truth.csv, the journals, events.json.

The files are read with the readers every other tool uses (:func:`swarm.runs.trajectory.read_truth`,
:func:`swarm.runs.replay.journal_paths`, :func:`obc.journal.read`), so a change of their format
reaches the recording too, and handed as plain data to
:class:`groundstation.web.recording.RecordedRun`.

A run counts as finished when the launcher wrote ``run.json`` (it does at the end) or when
none of the processes named in ``endpoints.json`` is alive (a killed run).

Reading is most of the time a recording takes to open (the journals of 7 OBCs over 1500 s
hold 1.2 million records): :func:`load` tells a ``progress`` callback each file before it
reads it, so the command line can say what it is reading.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.swarmstate import Geometry
from groundstation.web.live import supervision_text
from groundstation.web.recording import ParamChange, RecordedRun
from obc import journal
from swarm.runs import modes as modesmod
from swarm.runs import rundir
from swarm.scenario.model import Scenario
from wire import geo
from wire.modes import CUSTOM_MODE

RADIO_BIN_S = 1.0
# Told before each file is read: every file load() reads (truth.csv first, then the
# journals) and the index of the one it is about to read.
Progress = Callable[[Sequence[Path], int], None]


def is_finished(run_dir: Path, endpoints: dict[str, Any] | None) -> bool:
    if (run_dir / rundir.RUN_FILE).exists():
        return True
    pids = [p for p in ((endpoints or {}).get("pids") or {}).values() if isinstance(p, int)]
    return bool(pids) and not any(_alive(p) for p in pids)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _quiet(files: Sequence[Path], i: int) -> None:
    """No progress shown."""


def load(run_dir: Path, scn: Scenario, progress: Progress = _quiet) -> RecordedRun:
    """Everything the page plays back (ValueError with a one-line reason if it cannot)."""
    from swarm.runs.replay import ReplayError, journal_paths
    from swarm.runs.trajectory import read_truth

    try:
        paths = journal_paths(run_dir)
    except ReplayError:
        paths = []  # ground truth alone still plays
    files = [run_dir / rundir.TRUTH_FILE, *paths]
    progress(files, 0)
    traj = read_truth(files[0], scn.n)
    n = scn.n
    initial: list[dict[str, float]] = [{"PUR_RHO": float(scn.agents.rho[i]),
                                        "PUR_K": float(scn.agents.k)} for i in range(n)]
    changes: list[list[ParamChange]] = [[] for _ in range(n)]
    modes: list[list[tuple[float, int]]] = [[] for _ in range(n)]
    events: list[dict[str, Any]] = []
    t_end = float(traj.time_s[-1])
    radio = np.zeros(int(t_end // RADIO_BIN_S) + 1)
    seen: set[int] = set()
    for i, path in enumerate(paths, start=1):
        progress(files, i)
        try:
            j = journal.read(path)
        except journal.JournalError as exc:
            events.append({"t": 0.0, "uav": None, "kind": "event", "text": str(exc)})
            continue
        config = j.header.get("config", {}) if isinstance(j.header, dict) else {}
        uav = int(config.get("sysid", 0))
        if not 1 <= uav <= n:
            continue
        k = uav - 1
        restored = {**config.get("param_defaults", {}), **(j.header.get("params") or {})}
        first_t = j.records[0].time_us * 1e-6 if j.records else 0.0
        if uav in seen:
            events.append({"t": first_t, "uav": uav, "kind": "restart",
                           "text": f"restarted ({path.name})"})
            changes[k] += [ParamChange(first_t, name, float(v))
                           for name, v in sorted(restored.items())]
        else:
            initial[k].update({name: float(v) for name, v in restored.items()})
        seen.add(uav)
        _add_radio_bytes(radio, j)
        modes[k] += [(t, CUSTOM_MODE.get(m, 0)) for t, m in modesmod.journal_timeline(j)]
        for rec, ev in j.events():
            what = ev.get("event")
            t = float(ev.get("t", rec.time_us * 1e-6))
            change = modesmod.change_of(rec, ev)
            if change is not None:
                events.append({"t": change.t_s, "uav": uav, "kind": "mode",
                               "text": f"mode {change.previous} -> {change.mode}"})
            elif what == "param":
                changes[k].append(ParamChange(t, str(ev.get("name")), float(ev["new"])))
                events.append({"t": t, "uav": uav, "kind": "gain",
                               "text": f"{ev.get('name')} {ev.get('old'):g} -> "
                                       f"{ev.get('new'):g} ({ev.get('via')})"})
            elif what in ("param-refused", "sign-refused"):
                events.append({"t": t, "uav": uav, "kind": "refused",
                               "text": f"{what}: {ev.get('reason')}"})
    for ev in _json_list(run_dir / rundir.EVENTS_FILE):
        sim_t = ev.get("sim_t")
        if isinstance(sim_t, int | float):
            events.append({"t": float(sim_t), "uav": None, "kind": "supervision",
                           "text": supervision_text(ev)})
    sim = _json_dict(run_dir / rundir.SIM_RESULT_FILE)
    if sim.get("missed_frames"):
        events.append({"t": t_end, "uav": None, "kind": "missed",
                       "text": f"{sim['missed_frames']} sensor frames missed in the run"})
    events.sort(key=lambda e: e["t"])
    for lst in changes:
        lst.sort(key=lambda c: c.t_s)
    home = scn.sim.home
    geometry = Geometry(geo.GeoOrigin(home[0], home[1], home[2]), scn.target_en_m,
                        scn.agents.speed_mps)
    return RecordedRun(f"{scn.name} (recorded, {run_dir})", geometry, traj.time_s, traj.east_m,
                       traj.north_m, traj.alt_m, traj.course_deg, traj.speed_mps, initial,
                       changes, modes, events, RADIO_BIN_S, radio)


def _add_radio_bytes(bins: np.ndarray, j: journal.Journal) -> None:
    """Add the bytes the OBC of `j` wrote to its radio to each RADIO_BIN_S bin of its time."""
    out, radio = journal.Kind.OUTPUT, journal.Channel.RADIO
    sent = [(r.time_us, len(r.payload)) for r in j.records
            if r.kind == out and r.channel == radio]
    if not sent:
        return
    time_us, size = np.array(sent, dtype=np.int64).T
    b = (time_us * 1e-6 // RADIO_BIN_S).astype(np.int64)
    inside = (b >= 0) & (b < len(bins))
    bins += np.bincount(b[inside], weights=size[inside], minlength=len(bins))


def _json_list(path: Path) -> list[dict[str, Any]]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    return [e for e in doc if isinstance(e, dict)] if isinstance(doc, list) else []


def _json_dict(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}
