"""Helpers of the tests of a swarm spread over the network namespace hosts of
:mod:`swarm.rig.netns` (`swarm run --scheduler`): the hosts or a skip, a spread run
launched from the scheduler's host, the radio bytes a journal holds."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from obc import journal
from obc.journal import Channel, Kind
from swarm.rig.netns import ROOT, Hosts, NamespacesUnavailable


def radio_bytes(j: journal.Journal) -> bytes:
    """Every radio byte an OBC journaled reading."""
    return b"".join(r.payload for r in j.records
                    if r.kind == Kind.INPUT and r.channel == Channel.RADIO)


def hosts_or_skip(names: list[str]) -> Hosts:
    """The namespace hosts, entered (the caller exits them); the test skips with the reason
    when this machine cannot make them."""
    try:
        return Hosts(names).__enter__()
    except NamespacesUnavailable as exc:
        pytest.skip(f"cannot create network namespaces: {exc}")


def run_events(out: Path) -> list[dict[str, object]]:
    """The run directory's events so far ([] before the launcher wrote any)."""
    try:
        return json.loads((out / "events.json").read_text())
    except (OSError, ValueError):
        return []


def launch_spread_lockstep(hosts: Hosts, scenario: Path, out: Path, scheduler: str,
                           log: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    """`swarm run --scheduler` of a 1500 s lockstep run from the scheduler's host, returned once
    its sim process has started (the launcher's log in the failure when it does not)."""
    launcher = hosts.popen("sched", [sys.executable, "-m", "swarm.cli", "run", str(scenario),
                                     "--lockstep", "--duration", "1500", "--out", str(out),
                                     "--quiet", "--no-plots", "--scheduler", scheduler],
                           log=log, env=env, cwd=ROOT)
    deadline = time.monotonic() + 120
    while not any(e["event"] == "started" and e["process"] == "sim" for e in run_events(out)):
        assert launcher.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.2)
    return launcher
