"""What a worker does for a sweep: fly runs and return their rows.

Tasks are plain functions of picklable arguments (the sweep spec and run keys), so any Dask
worker that has this package installed can run them; a worker rebuilds each run's scenario
from (cell, index) and never needs a file of the driver's host.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path
from typing import Any, TypedDict

import yaml

from obc import provenance
from swarm.flight.metrics import Metrics, end_centre, fallback_share_of, metrics
from swarm.rig.freeports import free_udp_block
from swarm.rig.spawner import die_with_parent
from swarm.runs.closest import trajectory_closest
from swarm.runs.summarydoc import Summary
from swarm.sweep.rows import Row, RunKey, RunMetrics
from swarm.sweep.spec import MISSING, RunSpec, SweepSpec, get_path

RIG_TIMEOUT_S = 4 * 3600.0  # a rig run hung past this is killed and counted failed
PORT_TRIES = 3


def worker_name() -> str:
    """The Dask worker's address, else host:pid."""
    with contextlib.suppress(ImportError, ValueError):  # not in a Dask worker: host:pid
        from distributed import get_worker

        return str(get_worker().address)
    return f"{socket.gethostname()}:{os.getpid()}"


def key_row(spec: SweepSpec, run: RunSpec) -> RunKey:
    """The columns that say which run this is: ids, seed, varied values, starts."""
    varied: dict[str, Any] = {}
    for path in spec.varied_paths:
        value = run.scenario.n if path == "agents.n" else get_path(run.mapping, path)
        varied[path] = None if value is MISSING else value  # a cell that does not set it
    init = run.scenario.initial_states()
    return {"run_id": run.run_id, "cell": run.cell.id, "index": run.index, "seed": run.seed,
            **varied,  # type: ignore[typeddict-item]  # columns the sweep file names
            "initial": [[float(e), float(n), float(h * 57.29577951308232)] for e, n, h in init]}


def fly_unicycle(spec: SweepSpec, keys: list[tuple[str, int]]) -> list[Row]:
    """Rows of unicycle-level runs, flown together by the fast path."""
    from swarm.flight import batch

    started = time.perf_counter()
    cells = {c.id: c for c in spec.cells()}
    runs = [spec.run(cells[cid], idx) for cid, idx in keys]
    groups: dict[tuple[object, ...], list[int]] = {}
    for i, run in enumerate(runs):
        groups.setdefault(batch.batch_key(run.scenario), []).append(i)
    measured: dict[int, Metrics] = {}  # by the run's place in `runs`: every run is measured
    for members in groups.values():
        for i, m in zip(members, batch.rows([runs[i].scenario for i in members]), strict=True):
            measured[i] = m
    wall = (time.perf_counter() - started) / len(runs)
    where = worker_name()
    version = provenance.current().version
    return [{**key_row(spec, run), **measured[i], "wall_s": wall, "worker": where,
             "version": version, "error": None} for i, run in enumerate(runs)]


def _rig_scenario(run: RunSpec, folder: Path) -> Path:
    """The run's scenario with free ports of this host, as a file for `swarm run`."""
    data = json.loads(json.dumps(run.mapping))
    n = run.scenario.n
    base = free_udp_block(2 * n + 8)
    data["ports"] = {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                     "obc_gcs_base": base + 3 + n}
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def fly_rig_into(run: RunSpec, out: Path) -> None:
    """Fly one run in the full multi-process rig (`swarm run`, lockstep) into `out`."""
    last = ""
    for _ in range(PORT_TRIES):
        with tempfile.TemporaryDirectory(prefix="sweep-scn-") as tmp:
            scn_file = _rig_scenario(run, Path(tmp))
            if out.exists():
                shutil.rmtree(out)
            proc = subprocess.run(
                [sys.executable, "-m", "swarm.cli", "run", str(scn_file), "--out", str(out),
                 "--quiet", "--no-plots"], capture_output=True, text=True, timeout=RIG_TIMEOUT_S,
                env=dict(os.environ, MPLBACKEND="Agg"), check=False,
                preexec_fn=die_with_parent)  # a worker killed takes its run with it
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        last = lines[-1] if lines else f"exit status {proc.returncode}"
        if proc.returncode == 0:
            return
        if "in use" not in last and "cannot be used" not in last:  # a port taken meanwhile
            break
    raise RuntimeError(f"swarm run failed: {last}")


def rig_row(spec: SweepSpec, run: RunSpec, run_dir: Path) -> tuple[RunMetrics, Summary]:
    """The row (but where and when it was flown) and the summary of a finished rig run
    directory."""
    from swarm.runs.trajectory import read_truth

    summary: Summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    traj = read_truth(run_dir / "truth.csv", run.scenario.n)
    realtime = summary.get("realtime")
    row: RunMetrics = {
        **key_row(spec, run),
        **metrics(summary, trajectory_closest(traj), fallback_share_of(summary),
                  end_centre(traj)),
        "realtime_held": None if realtime is None else realtime["held"],
    }
    return row, summary


class RigResult(TypedDict):
    """What a rig-level task returns to the sweep's driver."""

    row: Row
    summary: Summary
    archive: bytes | None  # the run directory as a tar.gz, when the sweep keeps them


def fly_rig(spec: SweepSpec, cell_id: str, index: int, keep: bool) -> RigResult:
    """One rig-level run: its row, its summary and (keep) its run directory as a tar.gz."""
    started = time.perf_counter()
    run = spec.find(f"{cell_id}-{index:05d}")
    with tempfile.TemporaryDirectory(prefix=f"sweep-{run.run_id}-") as tmp:
        run_dir = Path(tmp) / run.run_id
        fly_rig_into(run, run_dir)
        measured, summary = rig_row(spec, run, run_dir)
        archive = None
        if keep:
            buf = io.BytesIO()
            with tarfile.open(fileobj=buf, mode="w:gz") as tar:
                tar.add(run_dir, arcname=run.run_id)
            archive = buf.getvalue()
    row: Row = {**measured, "wall_s": time.perf_counter() - started, "worker": worker_name(),
                "version": provenance.current().version, "error": None}
    return {"row": row, "summary": summary, "archive": archive}
