"""The benchmark suite behind `swarm bench`: what is measured, how long, and the result document.

Sections (each can be run alone):

* ``fdm``: the 6-DOF RK4 kernel, microseconds per UAV per 2 ms step, N = 1, 7, 30, 100
  (:func:`sim.bench.fdm_us_per_uav_step`, the median of a few timings);
* ``jsbsim``: JSBSim's c172x on the same 2 ms step, in the same run (the reference engine);
* ``lockstep``: whole-rig lockstep runs (``swarm run --lockstep``, 6-DOF, default rates, radios
  on), N = 3, 7, 30, 100: real-time factor, where the CPU goes (see :mod:`swarm.bench.rig`) and
  what the run directory holds per UAV-second (``volume``, :mod:`swarm.runs.volume`);
* ``realtime``: whole-rig ``--realtime`` runs, N = 7, 30, 50, 100: lateness of the sensor
  frames (p50, p99, max), missed frames, CPU; N = 50 holds for 5 minutes (the target's hold);
* ``link``: the radio network with 100 radios at channel saturation (:func:`link.bench.bench_link`);
* ``obc_rss``: resident memory of the OBC processes of a small realtime run, while they fly;
* ``sweep``: 1000 Table I runs by ``swarm sweep``'s unicycle fast path against ``swarm simulate``
  once per run, Dask's LocalCluster against a process pool, and a sweep of 20 short 6-DOF rig
  runs: CPU share and the engine's overhead per run (:mod:`swarm.bench.sweep`).

``quick`` keeps every key with tiny N and durations (lockstep N = 3, realtime N = 7, a few
seconds each); the document's ``plan`` says what was measured. Numbers are plain floats; dicts
keyed by N use the decimal string of N (JSON keys).
"""

from __future__ import annotations

import contextlib
import datetime
import functools
import os
import platform
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from swarm.bench.document import BenchDoc, ObcMemory, RigSection, Target
from swarm.bench.rig import LAUNCHER, RigError, RigResult, RigSpec, answer_cpu, run_rig
from swarm.runs.volume import run_volume

SECTIONS = ("fdm", "jsbsim", "lockstep", "realtime", "link", "obc_rss", "sweep", "multihost")
MULTIHOST_N = (30, 100, 240)  # spread over two namespace hosts (root only); at most 249 UAVs
FDM_N = (1, 7, 30, 100)
LOCKSTEP_N = (3, 7, 30, 100)
REALTIME_N = (7, 30, 50, 100)
HOLD_N = 50  # the realtime target: held at N = 50 for 5 minutes
HOLD_S = 300.0
JSBSIM_AIRCRAFT = "c172x"
FRAME_RATE_HZ = 50.0  # sim.imu_rate_hz default: the lockstep frame rate of the generated runs
ROOT = Path(__file__).resolve().parents[2]


def lockstep_sim_s(n: int) -> float:
    """Simulated seconds of a full lockstep run: a few seconds of wall time at least."""
    return 60.0 if n <= 10 else 30.0 if n <= 40 else 20.0


def realtime_sim_s(n: int) -> float:
    return HOLD_S if n == HOLD_N else 60.0


@dataclass(frozen=True)
class Plan:
    quick: bool
    fdm_n: tuple[int, ...]
    fdm_uav_steps: int  # UAV-steps per timing
    repeats: int  # timings per figure of the fdm and jsbsim sections (the median is reported)
    jsbsim_steps: int
    lockstep: tuple[tuple[int, float], ...]  # (N, simulated seconds)
    realtime: tuple[tuple[int, float], ...]
    link_radios: int
    link_s: float
    rss_n: int
    rss_s: float
    sweep_runs: int = 1000  # unicycle fast-path runs (Table I, 1500 s each)
    sweep_simulate_runs: int = 5  # the same runs by `swarm simulate`, one process each
    boundary_runs: int = 100  # per probe of the boundary search (and per grid cell)
    boundary_steps: int = 6
    rig_sweep_runs: int = 20
    rig_sweep_s: float = 20.0  # simulated seconds of each rig run of the sweep
    rig_alone_s: float = 60.0  # the run timed alone and as a sweep task
    multihost_n: tuple[int, ...] = MULTIHOST_N
    multihost_s: float = 10.0  # simulated seconds of each spread run


def make_plan(quick: bool, ns: Iterable[int] | None = None,
              duration_s: float | None = None) -> Plan:
    """The full or quick plan; `ns` replaces the N of the fdm, lockstep and realtime sections,
    `duration_s` the simulated seconds of every rig run."""
    chosen = None if ns is None else tuple(sorted(set(ns)))
    if chosen is not None and (not chosen or chosen[0] < 1):
        raise ValueError("N must be at least 1")
    rig_n = None if chosen is None else tuple(n for n in chosen if n >= 2)
    if quick:
        lock: tuple[tuple[int, float], ...] = ((3, 30.0),)  # over a second of wall time
        real: tuple[tuple[int, float], ...] = ((7, 4.0),)
        if rig_n is not None:
            lock = tuple((n, 30.0) for n in rig_n)
            real = tuple((n, 4.0) for n in rig_n)
    else:
        lock = tuple((n, lockstep_sim_s(n)) for n in (rig_n or LOCKSTEP_N))
        real = tuple((n, realtime_sim_s(n)) for n in (rig_n or REALTIME_N))
    if duration_s is not None:
        if duration_s <= 0:
            raise ValueError("the duration must be positive")
        lock = tuple((n, duration_s) for n, _ in lock)
        real = tuple((n, duration_s) for n, _ in real)
    return Plan(
        quick=quick, fdm_n=chosen or FDM_N,
        fdm_uav_steps=200_000 if quick else 2_000_000, repeats=1 if quick else 3,
        jsbsim_steps=5_000 if quick else 20_000, lockstep=lock, realtime=real,
        link_radios=100, link_s=2.0 if quick else 10.0,
        rss_n=3, rss_s=4.0 if quick else 10.0,
        sweep_runs=12 if quick else 1000, sweep_simulate_runs=1 if quick else 5,
        boundary_runs=10 if quick else 100, boundary_steps=2 if quick else 6,
        rig_sweep_runs=2 if quick else 20, rig_sweep_s=5.0 if quick else 20.0,
        rig_alone_s=5.0 if quick else 60.0,
        # quick: N = 4 and 8 spread over hosts fly 20-30x real time: 60 s of sim time gives
        # a few seconds of wall time to sample
        multihost_n=(4, 8) if quick else MULTIHOST_N, multihost_s=60.0 if quick else 10.0,
    )


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    model = ""
    # Each of these describes the machine as well as it can be learnt; what cannot be (no
    # /proc, a package not installed, not a git checkout) is left empty in the record.
    with contextlib.suppress(OSError), open("/proc/cpuinfo", encoding="utf-8") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    versions = {}
    for pkg in ("numpy", "numba", "pymavlink", "jsbsim"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            versions[pkg] = metadata.version(pkg)
    commit = None
    modified: list[str] = []
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip() or None
        out = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain",
                              "--untracked-files=no"], capture_output=True, text=True, timeout=10)
        modified = [line[3:] for line in out.stdout.splitlines() if line[3:]]
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "nproc": os.cpu_count() or 1, "cpu_model": model or platform.processor(),
        "python": platform.python_version(), "platform": platform.platform(),
        "packages": versions, "commit": commit, "modified_files": modified,
        "load_avg_1m": os.getloadavg()[0],
    }


def _median_of(repeats: int, fn: Callable[[], float]) -> float:
    return statistics.median(fn() for _ in range(repeats))


def rig_entry(res: RigResult, nproc: int) -> dict[str, Any]:
    """A lockstep or realtime run's numbers, CPU in cores (1.0 = one core kept busy)."""
    sim = res.sim
    counters = sim.get("counters", {})
    rtf = sim.get("rtf")
    if not isinstance(rtf, int | float) or not rtf > 0:
        raise RigError(f"{res.run_dir}: sim-result.json has no positive rtf")
    obc = {k: v for k, v in res.cores.items() if k.startswith("obc-")}
    total = sum(res.cores.values())
    frames_per_s = float(rtf) * FRAME_RATE_HZ  # in the window, at the run's mean pace

    def group(d: dict[str, float]) -> dict[str, float]:
        obcs = [v for k, v in d.items() if k.startswith("obc-")]
        return {"sim": d.get("sim", 0.0), "link": d.get("link", 0.0),
                "obc_mean": sum(obcs) / max(1, len(obcs))}

    obc_rss = [v for k, v in res.rss_mb.items() if k.startswith("obc-")]
    frames = int(counters.get("frames", 0))
    entry: dict[str, Any] = {
        "n": res.spec.n, "sim_s": res.spec.sim_s, "rtf": float(rtf),
        "sim_wall_s": float(sim.get("wall_s", 0.0)),
        "wall_ms_per_frame": 1e3 * float(sim.get("wall_s", 0.0)) / max(1, frames),
        "run_wall_s": res.run_wall_s, "startup_s": res.startup_s,
        "frames": frames, "timeouts": int(counters.get("timeouts", 0)),
        "missed_frames": int(counters.get("missed_frames", 0)),
        "late_answers": int(counters.get("late_answers", 0)),
        "restarts": sum(res.restarts.values()),
        "window_s": res.window_s,
        "cpu_cores": total, "cpu_share": total / nproc,
        "cpu_cores_by_process": {
            "sim": res.cores.get("sim", 0.0), "link": res.cores.get("link", 0.0),
            "obcs": sum(obc.values()), "obc_mean": sum(obc.values()) / max(1, len(obc)),
            "obc_max": max(obc.values(), default=0.0),
            "launcher": res.cores.get(LAUNCHER, 0.0), "bench_sampler": res.bench_cores,
        },
        # busy cores of the machine not accounted for by the run nor the sampler: other load
        # that makes these numbers pessimistic (should be near 0)
        "other_cores": max(0.0, res.machine_cores - total - res.bench_cores),
        # the kernel's part of each process's CPU (sockets, ptys, wake-ups)
        "system_cores": group(res.system_cores) | {
            "obcs": sum(v for k, v in res.system_cores.items() if k.startswith("obc-"))},
        # CPU and context switches per frame: what one frame costs each process
        "cpu_ms_per_frame": {k: 1e3 * v / frames_per_s for k, v in group(res.cores).items()},
        "switches_per_frame": {k: v / frames_per_s
                               for k, v in group(res.switches_per_s).items()},
        "tree_cpu_s": res.tree_cpu_s,
        "rss_mb": {"sim": res.rss_mb.get("sim", 0.0), "link": res.rss_mb.get("link", 0.0),
                   "obc_max": max(obc_rss, default=0.0)},
        # what the run left on disk (swarm/runs/volume.py), per UAV-second of flight
        "volume": run_volume(res.run_dir, res.spec.n, res.spec.sim_s),
        # CPU per answer of the OBC processes, and the share outside the core's code
        "obc_answer_cpu": answer_cpu(res.run_dir, res.spec.n),
    }
    if res.spec.mode == "realtime":
        late = sim.get("lateness_ms")
        if not isinstance(late, dict):
            raise RigError(f"{res.run_dir}: sim-result.json has no lateness_ms")
        entry.update(speed=res.spec.speed, p50_ms=float(late["p50"]), p99_ms=float(late["p99"]),
                     max_ms=float(late["max"]))
    return entry


def linear_fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares (intercept, slope) of ys against xs."""
    n = len(xs)
    if n < 2 or len(set(xs)) < 2:
        raise ValueError("a line needs two distinct x")
    mx, my = sum(xs) / n, sum(ys) / n
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sum(
        (x - mx) ** 2 for x in xs)
    return my - slope * mx, slope


def targets(doc: BenchDoc) -> list[Target]:
    """Issue 8's targets that the document's numbers can judge."""
    out: list[Target] = []

    def add(what: str, measured: float, limit: float, met: bool, unit: str) -> None:
        out.append({"target": what, "measured": measured, "limit": limit, "unit": unit,
                    "met": met})

    fdm = doc.get("fdm_us_per_uav_step", {})
    jsb = doc.get("jsbsim_us_per_step")
    if "100" in fdm and jsb:
        ratio = jsb / fdm["100"]
        add("FDM at N=100 at least 4x cheaper per UAV-step than JSBSim", ratio, 4.0,
            ratio >= 4.0, "x")
    lock = doc.get("lockstep_rtf", {})
    if "7" in lock:
        add("lockstep at N=7 at least 20x real time", lock["7"], 20.0, lock["7"] >= 20.0, "x")
    if "100" in lock:
        add("lockstep at N=100 at least 1x real time", lock["100"], 1.0, lock["100"] >= 1.0,
            "x")
    hold = doc.get("realtime", {}).get(str(HOLD_N))
    if hold is not None:
        full = hold["sim_s"] >= HOLD_S
        add(f"realtime at N=50: p99 lateness under 2 ms"
            f"{'' if full else ' (hold shorter than 5 min)'}", hold["p99_ms"], 2.0,
            hold["p99_ms"] < 2.0 and full, "ms")
        add(f"realtime at N=50: no missed frames over {hold['sim_s']:g} s", hold["missed_frames"],
            0.0, hold["missed_frames"] == 0 and full, "frames")
    sweep = doc.get("sweep")
    if sweep is not None and sweep.get("runs") == 1000:
        add("1000 unicycle Table I runs in under 10 s of wall time", sweep["dask_wall_s"],
            10.0, sweep["dask_wall_s"] < 10.0, "s")
        add("sweep fast path at least 100x the rate of swarm simulate once per run",
            sweep["speedup_vs_simulate"], 100.0, sweep["speedup_vs_simulate"] >= 100.0, "x")
    law = doc.get("sweep_law")
    if law is not None and law.get("runs") == 1000:  # issue 25: the generic law path
        add(f"1000 runs of another law (DCF, 3 agents, {law['duration_s']:g} s) in under a "
            "minute", law["wall_s"], 60.0, law["wall_s"] < 60.0, "s")
    if "obc_rss_mb" in doc:
        add("an OBC process under 60 MB resident", doc["obc_rss_mb"], 60.0,
            doc["obc_rss_mb"] < 60.0, "MB")
    grow = doc.get("lockstep", {}).get("7", {}).get("volume", {}).get("growing_kb_per_uav_s")
    if grow is not None:  # issue 14: journals and ground truth, what grows with the run
        add("run directory at N=7: at most 6 KB per UAV-second (journals + truth)", grow, 6.0,
            grow <= 6.0, "KB")
    return out


Report = Callable[[str, str | None, Any], None]  # (section, N or None, entry) as results come


class Suite:
    """Runs the sections of a plan, filling one result document; `report` hears each result."""

    def __init__(self, plan: Plan, report: Report, runs_dir: Path | None = None,
                 base: BenchDoc | None = None) -> None:
        """`base`: a document to update: what this suite measures replaces its entries, the
        rest is kept, and its ``updates`` list says when and on what each update ran."""
        self.plan = plan
        self.report = report
        self.runs_dir = runs_dir
        self.base = base
        if base is not None:
            if bool(base.get("quick")) != plan.quick:
                raise ValueError("a quick document is updated by quick measurements only, and "
                                 "a full one by full ones")
            self.doc: BenchDoc = base
            self.doc.setdefault("updates", []).append({"machine": machine(),
                                                       "plan": asdict(plan)})
        else:
            self.doc = {"machine": machine(), "quick": plan.quick, "plan": asdict(plan),
                        "notes": [], "errors": []}
        self.nproc = self.doc["machine"]["nproc"]
        if plan.quick and base is None:
            lock = ",".join(str(n) for n, _ in plan.lockstep)
            real = ",".join(str(n) for n, _ in plan.realtime)
            self.doc["notes"].append(
                f"quick mode: lockstep N={lock}, realtime N={real} for a few seconds, link "
                f"{plan.link_radios} radios for {plan.link_s:g} s: a smoke test, not the figures")

    def _measured(self, section: str) -> set[str | None]:
        """The N (as strings) this suite measures in `section`; None for the sections without."""
        p = self.plan
        by_section: dict[str, set[str | None]] = {
            "fdm": {str(n) for n in p.fdm_n}, "jsbsim": {None},
            "lockstep": {str(n) for n, _ in p.lockstep},
            "realtime": {str(n) for n, _ in p.realtime},
            "link": {str(p.link_radios)}, "obc_rss": {str(p.rss_n)},
            "sweep": {None}, "multihost": {str(n) for n in p.multihost_n}}
        return by_section[section]

    def run(self, sections: Iterable[str]) -> BenchDoc:
        wanted = [s for s in SECTIONS if s in set(sections)]
        if self.base is not None:  # the old errors of what is measured again go
            self.doc["errors"] = [e for e in self.doc.get("errors", []) if not (
                e["section"] in wanted and e["n"] in self._measured(e["section"]))]
            self.doc["updates"][-1]["measured"] = {
                s: sorted(n for n in self._measured(s) if n is not None) for s in wanted}
        t0 = time.monotonic()
        with contextlib.ExitStack() as stack:
            workdir = self.runs_dir
            if workdir is None:
                workdir = Path(stack.enter_context(tempfile.TemporaryDirectory(
                    prefix="swarm-bench-")))
            for section in wanted:
                getattr(self, f"_{section}")(workdir)
        self.doc["elapsed_s"] = time.monotonic() - t0
        self._derived()
        return self.doc

    def _error(self, section: str, key: str | None, exc: BaseException) -> None:
        self.doc["errors"].append({"section": section, "n": key, "error": str(exc)})
        self.report(section, key, {"error": str(exc)})

    # -- sections --------------------------------------------------------------------------
    def _fdm(self, workdir: Path) -> None:
        from sim.bench import fdm_us_per_uav_step

        out = self.doc.setdefault("fdm_us_per_uav_step", {})
        for n in self.plan.fdm_n:
            steps = max(100, self.plan.fdm_uav_steps // n)
            out[str(n)] = _median_of(self.plan.repeats,
                                     functools.partial(fdm_us_per_uav_step, n, steps))
            self.report("fdm", str(n), out[str(n)])

    def _jsbsim(self, workdir: Path) -> None:
        try:
            from sim.bench import jsbsim_us_per_step

            us = _median_of(self.plan.repeats,
                            lambda: jsbsim_us_per_step(JSBSIM_AIRCRAFT, self.plan.jsbsim_steps))
        except ImportError:
            self.doc["jsbsim_us_per_step"] = None
            note = ("jsbsim is not installed: no reference figure (pip install -e '.[bench]' "
                    "installs it)")
            self.doc["notes"].append(note)
            self.report("jsbsim", None, {"skipped": note})
            return
        self.doc["jsbsim_us_per_step"] = us
        self.doc["jsbsim"] = {"aircraft": JSBSIM_AIRCRAFT, "dt_s": 0.002,
                              "steps": self.plan.jsbsim_steps}
        self.report("jsbsim", None, us)

    def _rig(self, section: RigSection, mode: str, runs: tuple[tuple[int, float], ...],
             workdir: Path) -> None:
        out = self.doc.setdefault(section, {})
        for n, sim_s in runs:
            try:
                res = run_rig(RigSpec(n, mode, sim_s), workdir / section)
                entry = rig_entry(res, self.nproc)
            except (RigError, OSError, ValueError) as exc:
                self._error(section, str(n), exc)
                continue
            out[str(n)] = entry
            if mode == "lockstep":
                self.doc.setdefault("lockstep_rtf", {})[str(n)] = entry["rtf"]
                self.doc.setdefault("volume_kb_per_uav_s", {})[str(n)] = \
                    entry["volume"]["total_kb_per_uav_s"]
            self.report(section, str(n), entry)

    def _lockstep(self, workdir: Path) -> None:
        self._rig("lockstep", "lockstep", self.plan.lockstep, workdir)

    def _realtime(self, workdir: Path) -> None:
        self._rig("realtime", "realtime", self.plan.realtime, workdir)

    def _link(self, workdir: Path) -> None:
        from link.bench import bench_link

        try:
            res = bench_link(n_radios=self.plan.link_radios, duration_s=self.plan.link_s)
        except (RuntimeError, OSError, ValueError) as exc:
            self._error("link", str(self.plan.link_radios), exc)
            return
        delivered = res["frames_delivered_per_s"]
        if not isinstance(delivered, int | float):
            self._error("link", str(self.plan.link_radios),
                        RuntimeError(f"no delivery rate measured ({delivered!r})"))
            return
        self.doc["link_deliveries_per_s"] = float(delivered)
        self.doc["link"] = res
        self.report("link", str(self.plan.link_radios), res)

    def _obc_rss(self, workdir: Path) -> None:
        n = self.plan.rss_n
        try:
            res = run_rig(RigSpec(n, "realtime", self.plan.rss_s), workdir / "obc_rss")
        except (RigError, OSError, ValueError) as exc:
            self._error("obc_rss", str(n), exc)
            return
        rss = [v for k, v in res.rss_mb.items() if k.startswith("obc-")]
        hwm = [v for k, v in res.hwm_mb.items() if k.startswith("obc-")]
        if not rss:
            self._error("obc_rss", str(n), RigError("no OBC memory was read"))
            return
        self.doc["obc_rss_mb"] = max(rss)
        entry: ObcMemory = {"n": n, "mode": "realtime", "sim_s": self.plan.rss_s,
                            "rss_mb_max": max(rss), "rss_mb_mean": sum(rss) / len(rss),
                            "hwm_mb_max": max(hwm, default=0.0),
                            "sim_rss_mb": res.rss_mb.get("sim", 0.0),
                            "link_rss_mb": res.rss_mb.get("link", 0.0)}
        self.doc["obc_memory"] = entry
        self.report("obc_rss", str(n), entry)

    def _sweep(self, workdir: Path) -> None:
        from swarm.bench import sweep as bench_sweep

        p = self.plan
        try:
            res = bench_sweep.unicycle(p.sweep_runs, p.sweep_simulate_runs)
        except (RuntimeError, OSError, ValueError, subprocess.SubprocessError) as exc:
            self._error("sweep", None, exc)
        else:
            self.doc["sweep"] = res
            self.doc["sweep_unicycle_runs_per_s"] = res["sweep_unicycle_runs_per_s"]
            self.doc["simulate_runs_per_s"] = res["simulate_runs_per_s"]
            self.report("sweep", None, res)
        try:
            generic = bench_sweep.law(p.sweep_runs)
        except (RuntimeError, OSError, ValueError) as exc:
            self._error("sweep", "law", exc)
        else:
            self.doc["sweep_law"] = generic
            self.doc["sweep_law_runs_per_s"] = generic["sweep_law_runs_per_s"]
            self.report("sweep", "law", generic)
        try:
            found = bench_sweep.boundary(p.boundary_runs, p.boundary_steps)
        except (RuntimeError, OSError, ValueError) as exc:
            self._error("sweep", "boundary", exc)
        else:
            self.doc["sweep_boundary"] = found
            self.report("sweep", "boundary", found)
        try:
            rig = bench_sweep.rig(p.rig_sweep_runs, p.rig_sweep_s, p.rig_alone_s)
        except (RuntimeError, OSError, ValueError, subprocess.SubprocessError) as exc:
            self._error("sweep", "rig", exc)
            return
        self.doc["rig_sweep"] = rig
        self.report("sweep", "rig", rig)

    def _multihost(self, workdir: Path) -> None:
        from swarm.bench import multihost as bench_multihost
        from swarm.rig.netns import NamespacesUnavailable

        p = self.plan
        try:
            res = bench_multihost.measure(p.multihost_n, p.multihost_s, workdir / "multihost")
        except NamespacesUnavailable as exc:
            self.doc["multihost"] = {"skipped": str(exc)}
            self.report("multihost", None, {"skipped": f"cannot create network namespaces: "
                                                       f"{exc}"})
            return
        except (RigError, RuntimeError, OSError, ValueError,
                subprocess.SubprocessError) as exc:
            self._error("multihost", None, exc)
            return
        self.doc["multihost"] = res
        for n, entry in res["runs"].items():
            if "error" in entry:
                self.doc["errors"].append({"section": "multihost", "n": n,
                                           "error": entry["error"]})
            self.report("multihost", n, entry)
        if res["capacity"]:
            self.report("multihost", "fit", res["capacity"])

    # -- derived figures -------------------------------------------------------------------
    def _derived(self) -> None:
        fdm = self.doc.get("fdm_us_per_uav_step", {})
        jsb = self.doc.get("jsbsim_us_per_step")
        if fdm and jsb:
            self.doc["fdm_speedup_vs_jsbsim"] = {n: jsb / us for n, us in fdm.items()}
        lock = self.doc.get("lockstep", {})
        if len(lock) >= 2:
            xs = [float(n) for n in lock]
            ys = [e["wall_ms_per_frame"] for e in lock.values()]
            a, b = linear_fit(xs, ys)
            self.doc["lockstep_scaling"] = {
                "wall_ms_per_frame": dict(zip(lock, ys, strict=True)),
                "fit_fixed_ms_per_frame": a, "fit_ms_per_uav_per_frame": b,
                # N at which the fit reaches one frame period (20 ms at 50 Hz): RTF 1
                "fit_n_at_rtf_1": (1e3 / FRAME_RATE_HZ - a) / b if b > 0 else None,
            }
        self.doc["targets"] = targets(self.doc)
