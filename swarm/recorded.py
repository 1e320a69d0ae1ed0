"""A finished run read for the web ground station: truth.csv, the journals, events.json.

The files are read with the readers every other tool uses (:func:`swarm.trajectory.read_truth`,
:func:`swarm.replay.journal_paths`, :func:`obc.journal.read`), so a change of their format
reaches the recording too, and handed as plain data to
:class:`groundstation.web.recording.RecordedRun`.

A run counts as finished when the launcher wrote ``run.json`` (it does at the end) or when
none of the processes named in ``endpoints.json`` is alive (a killed run).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.swarmstate import Geometry
from groundstation.web.live import supervision_text
from groundstation.web.recording import ParamChange, RecordedRun
from link import geo
from link.modes import CUSTOM_MODE
from obc import journal
from swarm import modes as modesmod
from swarm import rundir
from swarm.scenario import Scenario

RADIO_BIN_S = 1.0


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


def load(run_dir: Path, scn: Scenario) -> RecordedRun:
    """Everything the page plays back (ValueError with a one-line reason if it cannot)."""
    from swarm.replay import ReplayError, journal_paths
    from swarm.trajectory import read_truth

    traj = read_truth(run_dir / rundir.TRUTH_FILE, scn.n)
    n = scn.n
    initial: list[dict[str, float]] = [{"PUR_RHO": float(scn.agents.rho[i]),
                                        "PUR_K": float(scn.agents.k)} for i in range(n)]
    changes: list[list[ParamChange]] = [[] for _ in range(n)]
    modes: list[list[tuple[float, int]]] = [[] for _ in range(n)]
    events: list[dict[str, Any]] = []
    t_end = float(traj.time_s[-1])
    radio = np.zeros(int(t_end // RADIO_BIN_S) + 1)
    try:
        paths = journal_paths(run_dir)
    except ReplayError:
        paths = []  # ground truth alone still plays
    seen: set[int] = set()
    for path in paths:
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
        for rec in j.outputs():
            b = int(rec.time_us * 1e-6 // RADIO_BIN_S)
            if rec.channel == journal.Channel.RADIO and 0 <= b < len(radio):
                radio[b] += len(rec.payload)
        for rec, ev in j.events():
            what = ev.get("event")
            t = float(ev.get("t", rec.time_us * 1e-6))
            change = modesmod.change_of(rec, ev)
            if change is not None:
                modes[k].append((change.t_s, CUSTOM_MODE.get(change.mode, 0)))
                events.append({"t": change.t_s, "uav": uav, "kind": "mode",
                               "text": f"mode {change.previous} -> {change.mode}"})
            elif what == "param":
                changes[k].append(ParamChange(t, str(ev.get("name")), float(ev.get("new"))))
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
