"""Helpers for tests that run the multi-process rig: free ports, scenario copies, clean-up."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from obc import journal
from obc.journal import Kind
from swarm.rig.freeports import free_udp_block

ROOT = Path(__file__).resolve().parents[1]


def scenario_copy(tmp: Path, name: str, **changes: Any) -> Path:
    """A shipped scenario with free ports and `changes` (dotted keys) applied."""
    data = yaml.safe_load((ROOT / "scenarios" / f"{name}.yaml").read_text())
    n = len(data["agents"]["rho"])
    base = free_udp_block(2 * n + 8)
    data["ports"] = {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                     "obc_gcs_base": base + 3 + n}
    for key, value in changes.items():
        node = data
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def swarm(*args: str, timeout: float = 600, **kw: Any) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, **kw)


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie is dead for our purpose.
    with contextlib.suppress(OSError):
        stat = Path(f"/proc/{pid}/stat").read_text()
        if stat.rsplit(")", 1)[1].split()[0] == "Z":
            return False
    return True


def run_pids(run_dir: Path) -> dict[str, int]:
    """Every pid the launcher recorded: endpoints.json and the supervision events."""
    pids: dict[str, int] = {}
    ends = run_dir / "endpoints.json"
    if ends.exists():
        pids.update({k: v for k, v in json.loads(ends.read_text())["pids"].items() if v})
    events = run_dir / "events.json"
    if events.exists():
        for ev in json.loads(events.read_text()):
            if ev.get("pid"):
                pids[f"{ev['process']}@{ev['pid']}"] = ev["pid"]
    return pids


def descendants(pid: int) -> list[int]:
    """Every live process below `pid` (children start their own sessions, so the process
    group would miss them; the parent links in /proc do not)."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            parents[int(stat.parent.name)] = int(stat.read_text().rsplit(")", 1)[1].split()[1])
    found: list[int] = []
    frontier = [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, parent in parents.items() if parent == p]
        found.extend(kids)
        frontier.extend(kids)
    return found


def assert_no_process_left(run_dir: Path, wait_s: float = 5.0,
                           also: list[int] | None = None) -> None:
    """Every process the run recorded (and `also`, seen alive earlier) is gone."""
    pids = run_pids(run_dir)
    pids.update({f"seen@{p}": p for p in also or []})
    assert pids, "the run recorded no processes"
    deadline = time.monotonic() + wait_s
    alive = [p for p in pids.values() if pid_alive(p)]
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [p for p in alive if pid_alive(p)]
    for p in alive:
        with contextlib.suppress(ProcessLookupError):
            os.kill(p, signal.SIGKILL)
    assert not alive, f"processes left alive after the run: {alive}"


def produced(j: journal.Journal) -> list[tuple[int, int, int, bytes]]:
    """Outputs and core events in order, with the wrapper's I/O statistics left out (of its
    exit record only the drop counts)."""
    out = []
    for r in j.records:
        if r.kind == Kind.INPUT:
            continue
        payload = r.payload
        if r.kind == Kind.EVENT and json.loads(payload).get("event") == "exit":
            payload = json.dumps(json.loads(payload)["dropped"], sort_keys=True).encode()
        out.append((r.kind, r.channel, r.time_us, payload))
    return out
