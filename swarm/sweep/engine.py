"""Running a sweep on Dask: this machine's cores by default, or an existing cluster.

The driver (``swarm sweep``) submits one task per batch of unicycle runs or per rig run to a
``distributed.Client``: a ``LocalCluster`` of this machine's cores when no scheduler is given, or
the cluster at ``--scheduler tcp://HOST:8786`` (``dask scheduler`` / ``dask worker``,
``SSHCluster``, ``dask-jobqueue``, ``dask-kubernetes``: whatever gives a Client). Results come
back as tasks finish; each finished run's row is appended to ``runs.csv`` and synced before it
counts as done, so ``--resume`` after a Ctrl-C, a crash or a lost scheduler flies only what is
missing. A task that raises is submitted once more, then its runs are recorded with the error;
a task whose worker dies is rescheduled by Dask on another worker (the row is written once, by
the driver, keyed by run id, so nothing is counted twice).
"""

from __future__ import annotations

import logging
import math
import os
import tarfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from obc import provenance
from swarm.errors import Interrupted, UsageError, UserError
from swarm.sweep import rows as rows_mod
from swarm.sweep import spec as spec_mod
from swarm.sweep.rows import Row
from swarm.sweep.spec import SweepSpec

if TYPE_CHECKING:
    from swarm.sweep.tasks import RigResult

SWEEP_FILE = "sweep.yaml"
RUNS_FILE = "runs.csv"
SUMMARIES_DIR = "summaries"
RUNS_DIR = "runs"
MAX_BATCH = 250  # unicycle runs per task: about 210 MB of samples for 7 agents, 1500 s
TRIES = 2  # a failing task is submitted twice in all


@dataclass
class Tally:
    """What the progress line shows."""

    total: int
    done: int = 0
    failed: int = 0
    started_s: float = field(default_factory=time.monotonic)
    done_at_start: int = 0

    def line(self, name: str) -> str:
        elapsed = time.monotonic() - self.started_s
        flown = self.done - self.done_at_start
        rate = flown / elapsed if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        return (f"sweep {name}: {self.done}/{self.total} runs done, {self.failed} failed, "
                f"{rate:.1f} runs/s, ETA {eta}")


@dataclass(frozen=True)
class Task:
    """A unit of work: unicycle runs flown together, or one rig run."""

    keys: tuple[tuple[str, int], ...]

    @property
    def name(self) -> str:
        first, last = self.keys[0], self.keys[-1]
        return f"{spec_mod.run_id(*first)}..{spec_mod.run_id(*last)}"


def plan(spec: SweepSpec, done: Mapping[str, Row], workers: int, batch: int | None
         ) -> list[Task]:
    """The tasks still to run, in (cell, index) order: the runs each cell needs given the rows
    done (all of them, or with `until` the next step's)."""
    needed = spec.needed(done)
    missing = [(c.id, i) for c in spec.cells() for i in range(needed[c.id])
               if spec_mod.run_id(c.id, i) not in done]
    if spec.level == "rig":
        return [Task((k,)) for k in missing]
    size = batch or max(1, min(MAX_BATCH, math.ceil(len(missing) / (4 * max(1, workers)))))
    tasks = []
    for cell in spec.cells():
        keys = [k for k in missing if k[0] == cell.id]
        tasks += [Task(tuple(keys[i:i + size])) for i in range(0, len(keys), size)]
    return tasks


def prepare_dir(spec: SweepSpec, out: Path, resume: bool) -> rows_mod.RowLog:
    """Create or reopen the sweep directory; refuse to mix two sweeps in one."""
    out.mkdir(parents=True, exist_ok=True)
    resolved = out / SWEEP_FILE
    log = rows_mod.RowLog(out / RUNS_FILE, rows_mod.columns(spec.varied_paths))
    started_by: dict[str, Any] | None = provenance.current().to_dict()
    if resolved.exists():
        old = spec_mod.load(resolved)
        if old.to_dict() != spec.to_dict():
            raise UsageError(f"{out}: holds another sweep ({resolved} differs from "
                             f"{spec.source}); use another --out")
        if log.path.exists() and log.path.stat().st_size > 0:
            if not resume:
                raise UsageError(f"{out}: already holds runs of this sweep; add --resume to "
                                 "fly the missing ones, or use another --out")
            # what started the sweep stays what sweep.yaml names; each row names its own
            started_by = (yaml.safe_load(resolved.read_text(encoding="utf-8")) or {}).get(
                "provenance")
    spec_mod.write_resolved(spec, resolved, started_by)
    return log


def check_versions(out: Path, done: Mapping[str, Row], allow_mixed: bool) -> None:
    """Refuse to add runs of this version to rows flown by another, unless `allow_mixed`."""
    this = provenance.current().version
    others = sorted({r.get("version") or provenance.UNKNOWN for r in done.values()} - {this})
    if others and not allow_mixed:
        raise UsageError(f"{out}: its runs were flown by swarm-hils {', '.join(others)}; this "
                         f"is swarm-hils {this}: add --allow-mixed to fly the missing ones "
                         "with it (runs.csv's version column names the version of each row), "
                         "or use another --out")


def open_dir(sweep_dir: Path, strict: bool = False) -> tuple[SweepSpec, rows_mod.RowLog]:
    """The sweep of a sweep directory and its rows' log (not strict: an older runs.csv's
    columns are read by its own header)."""
    resolved = sweep_dir / SWEEP_FILE
    if not resolved.is_file():
        raise UsageError(f"{sweep_dir}: not a sweep directory (no {SWEEP_FILE})")
    spec = spec_mod.load(resolved)
    return spec, rows_mod.RowLog(sweep_dir / RUNS_FILE, rows_mod.columns(spec.varied_paths))


def read_dir(sweep_dir: Path) -> tuple[SweepSpec, dict[str, Row]]:
    """The sweep of a sweep directory and every row recorded in it."""
    spec, log = open_dir(sweep_dir)
    try:
        return spec, log.read(strict=False)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _connect(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    """(client, cluster or None)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="20s"), None
        except OSError as exc:
            raise UserError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                            f"({exc})") from None
    # Dask's statistical profiler samples each worker's stack every 10 ms; on the fast path's
    # many small numpy calls that cost 40-60 % more CPU per task (measured), for a profile
    # nobody looks at without the dashboard. The nanny's MALLOC_TRIM_THRESHOLD_ (set to give
    # memory back) turns off glibc's adaptive mmap threshold, so every large numpy array is a
    # fresh mmap and its page faults: +50 % CPU per fast-path task here (measured).
    # Worker logs only at CRITICAL: a failed or lost run comes back as its row's error, and
    # the ERROR lines Dask's workers print are tracebacks of heartbeats cut by the cluster
    # closing (after Ctrl-C), not news to the user.
    with dask.config.set({"distributed.worker.profile.enabled": False,
                          "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def default_workers() -> int:
    return len(os.sched_getaffinity(0))


def execute(spec: SweepSpec, out: Path, *, workers: int | None = None,
            scheduler: str | None = None, resume: bool = False, batch: int | None = None,
            show: Callable[[str], None] | None = None, allow_mixed: bool = False
            ) -> dict[str, Row]:
    """Fly every run not yet in ``runs.csv``; returns every row, by run id. `allow_mixed`:
    also when rows of another version are there (see :func:`check_versions`)."""
    from distributed import as_completed

    from swarm.sweep import tasks as task_fns

    log = prepare_dir(spec, out, resume)
    try:
        done = log.read()
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    check_versions(out, done, allow_mixed)
    if log.older:  # the columns added since, null in the old rows, before rows are appended
        log.rewrite_sorted(done)
    nworkers = workers or default_workers()
    todo = plan(spec, done, nworkers, batch)
    tally = Tally(sum(spec.needed(done).values()), done=len(done), done_at_start=len(done),
                  failed=sum(1 for r in done.values() if r.get("error")))
    if not todo:
        return done
    keep = spec.keep == "all"
    (out / SUMMARIES_DIR).mkdir(exist_ok=True) if spec.level == "rig" else None
    client, cluster = _connect(scheduler, nworkers)
    tries: dict[str, int] = {}
    by_future: dict[Any, Task] = {}

    def submit(task: Task) -> Any:
        tries[task.name] = tries.get(task.name, 0) + 1
        key = f"sweep-{spec.name}-{task.name}-try{tries[task.name]}-{os.getpid()}"
        if spec.level == "rig":
            cid, idx = task.keys[0]
            fut = client.submit(task_fns.fly_rig, spec, cid, idx, keep, key=key, pure=False)
        else:
            fut = client.submit(task_fns.fly_unicycle, spec, list(task.keys), key=key,
                                pure=False)
        by_future[fut] = task
        return fut

    def record(new_rows: list[Row]) -> None:
        fresh = [r for r in new_rows if r["run_id"] not in done]
        log.append(fresh)
        for r in fresh:
            done[r["run_id"]] = r
            tally.done += 1
            tally.failed += 1 if r.get("error") else 0
        if show:
            show(tally.line(spec.name))

    try:
        while todo:  # with `until`, each wave's rows decide the next wave
            pending = as_completed([submit(t) for t in todo])
            for fut in pending:
                task = by_future.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:  # a run that fails must not stop the sweep
                    if tries[task.name] < TRIES:
                        pending.add(submit(task))
                    else:
                        record(_error_rows(spec, task, exc, tries[task.name]))
                    continue
                if spec.level == "rig":
                    _store_rig(out, result, keep)
                    record([result["row"]])
                else:
                    record(result)
            todo = plan(spec, done, nworkers, batch)
            tally.total = sum(spec.needed(done).values())
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {len(done)} of {tally.total} runs done and kept in "
                          f"{log.path}; run again with --resume to fly the rest") from None
    except OSError as exc:
        raise UserError(f"lost the Dask cluster ({exc}): {len(done)} of {tally.total} runs "
                        f"kept in {log.path}; run again with --resume") from None
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    log.rewrite_sorted(done)
    return done


def _error_rows(spec: SweepSpec, task: Task, exc: BaseException, tries: int
                ) -> list[Row]:
    from swarm.sweep.tasks import key_row

    text = f"failed {tries} times; last: {type(exc).__name__}: {exc}".replace("\n", " ")[:500]
    out: list[Row] = []
    for cid, idx in task.keys:
        row: dict[str, Any] = dict.fromkeys(rows_mod.columns(spec.varied_paths))
        try:
            row.update(key_row(spec, spec.find(spec_mod.run_id(cid, idx))))
        except Exception:  # the run cannot even be rebuilt here: keep what is known of it
            row.update(run_id=spec_mod.run_id(cid, idx), cell=cid, index=idx,
                       seed=spec.seed_of(cid, idx))
        row.update(error=text, version=provenance.current().version)
        out.append(rows_mod.by_column(row))
    return out


def _store_rig(out: Path, result: RigResult, keep: bool) -> None:
    import io
    import json

    rid = result["row"]["run_id"]
    path = out / SUMMARIES_DIR / f"{rid}.json"
    path.write_text(json.dumps(result["summary"], indent=2) + "\n", encoding="utf-8")
    archive = result["archive"]
    if keep and archive:
        (out / RUNS_DIR).mkdir(exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(archive), mode="r:gz") as tar:
            tar.extractall(out / RUNS_DIR, filter="data")
