"""One measured run of the whole rig for `swarm bench`: `swarm run` in a subprocess, watched
through /proc.

The run is a generated 6-DOF scenario (N Zagis at 15 m/s, equal rho, k = 0.1, random starts in
a square that grows with N, radios on, free UDP ports). Once the sim's loop is running (its
truth.csv has a data row) every process of the run (the launcher, the sim, the radio network and
each OBC, whose pids the launcher writes to endpoints.json) is sampled: CPU time from
``/proc/PID/stat``, resident memory and context switches from ``/proc/PID/status``, until the
sim exits. CPU shares are
taken over that window only: steady flight, not start-up nor the reports written at the end.
The sim's own numbers (real-time factor, lateness, counters) come from its sim-result.json.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import math
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from obc import journal
from swarm.rig.freeports import free_udp_block
from swarm.runs.summarydoc import RunInfo

CLK_TCK = os.sysconf("SC_CLK_TCK")
LAUNCHER = "launcher"
_PR_SET_PDEATHSIG = 1


def _term_with_parent() -> None:
    """The launcher is told SIGTERM if the benchmark dies, and then stops its processes."""
    # Before exec nothing can be reported; without it (no glibc) only a benchmark killed
    # outright leaves its launcher running: _stop ends it otherwise.
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


class RigError(RuntimeError):
    """A benchmark run that did not produce its numbers; the message says where to look."""


@dataclass(frozen=True)
class RigSpec:
    n: int
    mode: str  # "lockstep" or "realtime"
    sim_s: float  # simulated seconds flown
    speed: float = 1.0  # realtime: sim seconds per wall second
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode {self.mode!r}: 'lockstep' or 'realtime'")
        if self.n < 2 or self.sim_s <= 0 or self.speed <= 0:
            raise ValueError("need n >= 2, sim_s > 0 and speed > 0")


def start_half_width_m(n: int) -> float:
    """Half side of the square of random starts: the density stays moderate as N grows and the
    square (1.4 km across at N = 100) stays inside the radios' 1.5 km range."""
    return 100.0 + 40.0 * math.sqrt(n)


def scenario(spec: RigSpec, base_port: int) -> dict[str, Any]:
    """The scenario of a benchmark run, with its 2N + 2 UDP ports from `base_port` on."""
    n = spec.n
    return {
        "name": f"bench-{spec.mode}-n{n}",
        "model": "sixdof",
        "duration": spec.sim_s,
        "seed": spec.seed,
        "target": [0.0, 0.0],
        "agents": {"speed": 15.0, "k": 0.1, "rho": [0.5] * n,
                   "initial": {"random": {"seed": spec.seed + 1,
                                          "half_width": start_half_width_m(n)}}},
        "link": {},  # the XBee-PRO 802.15.4 defaults
        # sim, link feed, then the OBCs' HIL ports (base + 1 + i) and GCS ports (base + 1 + n + i)
        "ports": {"sim": base_port, "link_feed": base_port + 1, "obc_hil_base": base_port + 1,
                  "obc_gcs_base": base_port + 1 + n},
    }


# -- /proc -----------------------------------------------------------------------------------

def read_stat(pid: int) -> tuple[str, float, float] | None:
    """(state letter, user CPU s, system CPU s) of a process, None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return fields[0], int(fields[11]) / CLK_TCK, int(fields[12]) / CLK_TCK


def read_machine_busy_s() -> float:
    """CPU seconds all cores have spent busy since boot (user, nice, system, irq, softirq)."""
    with open("/proc/stat", encoding="ascii") as f:
        fields = f.readline().split()
    user, nice, system, _idle, _iowait, irq, softirq = (int(x) for x in fields[1:8])
    return (user + nice + system + irq + softirq) / CLK_TCK


STATUS_FIELDS = ("VmRSS", "VmHWM", "voluntary_ctxt_switches", "nonvoluntary_ctxt_switches")


def read_status(pid: int) -> dict[str, int] | None:
    """:data:`STATUS_FIELDS` of ``/proc/PID/status`` (memory in kB), None when it is gone."""
    out = {}
    try:
        with open(f"/proc/{pid}/status", encoding="ascii") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key in STATUS_FIELDS:
                    out[key] = int(value.split()[0])
    except (OSError, ValueError, IndexError):
        return None
    return out if len(out) == len(STATUS_FIELDS) else None


@dataclass
class Snapshot:
    t_s: float  # monotonic
    self_cpu_s: float  # this (benchmark) process
    machine_busy_s: float  # every process on the machine
    # (name, pid) -> cumulative counters: "cpu" and "sys" seconds, "vcsw" and "ivcsw"
    # (voluntary and involuntary context switches)
    counters: dict[tuple[str, int], dict[str, float]] = field(default_factory=dict)
    memory_kb: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> VmRSS, VmHWM
    sim_running: bool = False


def window_rates(snaps: list[Snapshot], counter: str) -> tuple[float, dict[str, float]]:
    """Wall seconds of the window from the first to the last snapshot, and per process name
    the rate of `counter` over it (for "cpu": the cores kept busy). A process restarted under
    the same name: its pids summed, each over the part of the window it lived."""
    if len(snaps) < 2:
        raise ValueError("a window needs two snapshots")
    wall = snaps[-1].t_s - snaps[0].t_s
    if wall <= 0:
        raise ValueError("snapshots out of order")
    first: dict[tuple[str, int], float] = {}
    last: dict[tuple[str, int], float] = {}
    for s in snaps:
        for key, values in s.counters.items():
            first.setdefault(key, values[counter])
            last[key] = values[counter]
    rates: dict[str, float] = {}
    for key, value in last.items():
        rates[key[0]] = rates.get(key[0], 0.0) + (value - first[key]) / wall
    return wall, rates


@dataclass
class RigResult:
    spec: RigSpec
    sim: dict[str, Any]  # sim-result.json
    startup_s: float  # launch to the sim's loop running
    run_wall_s: float  # launch to the launcher's exit
    window_s: float  # wall seconds over which the CPU shares were measured
    cores: dict[str, float]  # cores kept busy, by process name (launcher, sim, link, obc-i)
    system_cores: dict[str, float]  # the part of `cores` spent in the kernel
    switches_per_s: dict[str, float]  # context switches (voluntary + involuntary) per second
    bench_cores: float  # this benchmark process's own sampling over the window
    machine_cores: float  # cores busy on the whole machine over the window (others included)
    rss_mb: dict[str, float]  # highest VmRSS seen in the window, by process name
    hwm_mb: dict[str, float]  # VmHWM (peak resident) at the window's end, by process name
    tree_cpu_s: float  # CPU of the launcher and all its processes, start-up to exit
    restarts: dict[str, int]
    run_dir: Path


def _pids(run_dir: Path) -> dict[str, int]:
    try:
        doc = json.loads((run_dir / "endpoints.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {name: pid for name, pid in doc.get("pids", {}).items() if pid}


def _loop_running(run_dir: Path) -> bool:
    """The sim writes truth.csv's first data row (flushed within 0.2 s) on its first frame."""
    try:
        with open(run_dir / "truth.csv", "rb") as f:
            return f.read(4096).count(b"\n") >= 2
    except OSError:
        return False


def _tail(path: Path, lines: int = 2) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace").strip().splitlines()
    except OSError:
        return ""
    return " | ".join(text[-lines:])


def answer_cpu(run_dir: Path, n: int) -> dict[str, float | int] | None:
    """The OBCs' CPU per answer (their journals' exit events, :mod:`obc.answercost`): the
    mean over all answers, the highest OBC's p99, and the share outside the core's code."""
    costs = []
    for uav in range(1, n + 1):
        try:
            jr = journal.read(run_dir / "journal" / f"uav-{uav}.journal")
        except journal.JournalError:
            continue
        for _, ev in jr.events():
            cost = ev.get("answer_cpu") if ev.get("event") == "exit" else None
            if isinstance(cost, dict) and cost.get("answers") and cost.get("mean_us"):
                costs.append(cost)
    if not costs:
        return None
    answers = sum(c["answers"] for c in costs)
    mean = sum(c["mean_us"] * c["answers"] for c in costs) / answers
    core = sum(c["core_mean_us"] * c["answers"] for c in costs) / answers
    return {"obcs": len(costs), "answers": answers, "mean_us": mean,
            "p99_us": max(c["p99_us"] for c in costs), "core_mean_us": core,
            "core_p99_us": max(c["core_p99_us"] for c in costs),
            "outside_core_share": max(0.0, 1.0 - core / mean)}


def run_rig(spec: RigSpec, workdir: Path, *, sample_period_s: float | None = None,
            timeout_s: float | None = None, prefix: Sequence[str] = (),
            extra: Sequence[str] = (), base_port: int | None = None) -> RigResult:
    """Run `spec` with `swarm run` under `workdir`; return what was measured. Processes are
    sampled every `sample_period_s` (default 0.1 s up to 10 UAVs, 0.25 s above: the sampling
    costs about 20 us per process). `prefix` goes before the command (``ip netns exec NS``:
    it execs, so the pid is the launcher's), `extra` after its options (``--scheduler``);
    `base_port`: the scenario's first port (default: a free block here)."""
    if sample_period_s is None:
        sample_period_s = 0.1 if spec.n <= 10 else 0.25
    workdir.mkdir(parents=True, exist_ok=True)
    name = f"{spec.mode}-n{spec.n}"
    run_dir = workdir / name
    scn_path = workdir / f"{name}.yaml"
    if base_port is None:
        base_port = free_udp_block(2 * spec.n + 2)
    scn_path.write_text(yaml.safe_dump(scenario(spec, base_port), sort_keys=False),
                        encoding="utf-8")
    argv = [*prefix, sys.executable, "-m", "swarm.cli", "run", str(scn_path), f"--{spec.mode}",
            "--duration", repr(spec.sim_s), "--out", str(run_dir), "--quiet", *extra]
    if spec.mode == "realtime":
        argv += ["--speed", repr(spec.speed)]
    if timeout_s is None:
        # start-up (~0.2 s CPU per OBC), the flight (at least real time in realtime; lockstep
        # slower than 1/10 real time is a failure worth reporting), the reports at the end
        timeout_s = 120.0 + 2.0 * spec.n + 10.0 * spec.sim_s / spec.speed
    log_path = workdir / f"{name}.log"
    children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    with open(log_path, "w", encoding="utf-8") as log:
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, preexec_fn=_term_with_parent)
    snaps: list[Snapshot] = []
    rss: dict[str, int] = {}
    hwm: dict[str, int] = {}
    t_loop: float | None = None
    try:
        while proc.poll() is None:
            now = time.monotonic()
            if now - t0 > timeout_s:
                raise RigError(f"{name}: no result within {timeout_s:.0f} s (see {log_path})")
            if t_loop is None and _loop_running(run_dir):
                t_loop = now
            if t_loop is not None:
                snap = _sample(proc.pid, _pids(run_dir))
                if snap.sim_running:
                    snaps.append(snap)
                    for pname, (r, h) in snap.memory_kb.items():
                        rss[pname] = max(rss.get(pname, 0), r)
                        hwm[pname] = h
            time.sleep(sample_period_s)
    finally:
        _stop(proc)
    run_wall = time.monotonic() - t0
    children1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    tree_cpu = (children1.ru_utime - children0.ru_utime) + (children1.ru_stime
                                                              - children0.ru_stime)
    if proc.returncode != 0:
        raise RigError(f"{name}: swarm run exited with {proc.returncode}: {_tail(log_path)} "
                       f"(see {log_path})")
    try:
        sim = json.loads((run_dir / "sim-result.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RigError(f"{name}: no sim-result.json ({exc}); see {run_dir}") from None
    if t_loop is None or len(snaps) < 2:
        raise RigError(f"{name}: the flight was too short to sample (raise the duration)")
    wall, cores = window_rates(snaps, "cpu")
    system = window_rates(snaps, "sys")[1]
    vcsw, ivcsw = window_rates(snaps, "vcsw")[1], window_rates(snaps, "ivcsw")[1]
    switches = {k: vcsw[k] + ivcsw.get(k, 0.0) for k in vcsw}
    bench_cores = (snaps[-1].self_cpu_s - snaps[0].self_cpu_s) / wall
    machine_cores = (snaps[-1].machine_busy_s - snaps[0].machine_busy_s) / wall
    try:
        run_info: RunInfo = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
        restarts = {str(k): int(v) for k, v in run_info.get("restarts", {}).items()}
    except (OSError, ValueError):
        restarts = {}
    return RigResult(spec, sim, t_loop - t0, run_wall, wall, cores, system, switches,
                     bench_cores, machine_cores,
                     {k: v / 1024.0 for k, v in rss.items()},
                     {k: v / 1024.0 for k, v in hwm.items()}, tree_cpu, restarts, run_dir)


def _sample(launcher_pid: int, pids: dict[str, int]) -> Snapshot:
    own = resource.getrusage(resource.RUSAGE_SELF)
    snap = Snapshot(time.monotonic(), own.ru_utime + own.ru_stime, read_machine_busy_s())
    for pname, pid in [(LAUNCHER, launcher_pid), *pids.items()]:
        st = read_stat(pid)
        status = read_status(pid)
        if st is None or st[0] in "ZX" or status is None:
            continue
        snap.counters[(pname, pid)] = {
            "cpu": st[1] + st[2], "sys": st[2], "vcsw": status["voluntary_ctxt_switches"],
            "ivcsw": status["nonvoluntary_ctxt_switches"]}
        snap.memory_kb[pname] = (status["VmRSS"], status["VmHWM"])
        if pname == "sim":
            snap.sim_running = True
    return snap


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """A launcher still running (timeout, Ctrl-C): SIGTERM makes it stop its processes in
    order; its children die with it if it has to be killed."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):  # it ended since poll(): nothing to stop
        proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(60.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
