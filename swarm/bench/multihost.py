"""The multi-host figures of `swarm bench` (section ``multihost``): one swarm spread over hosts.

Three hosts are network namespaces (:mod:`swarm.rig.netns`, root needed): a Dask scheduler and two
workers, hostA and hostB. Each run is `swarm run --lockstep --scheduler` of the benchmark's
generated 6-DOF scenario (:func:`swarm.bench.rig.scenario`), the sim and the radio network on
hostA and the OBCs over both, sampled through /proc as the one-host runs are
(:func:`swarm.bench.rig.run_rig`; the namespaces share the machine's pids). From the window of
steady flight:

* per host, the CPU each UAV's OBC costs per second of sim time, and what the host's processes
  cost in all (hostA also carries the sim and the radio network);
* the sim's and the radio network's CPU per frame;
* N up to 240: one rig is one MAVLink network, whose system ids are one byte (UAV i is system
  i, 250 the sim, 255 the ground stations), so 249 UAVs is the most one sim serves;
* how many UAVs one sim process and one radio network could serve, each on a core of its own,
  at 1x and at 10x real time: a straight line through the cost per frame against N, and the N
  at which it reaches the frame period (20 ms at 50 Hz) or a tenth of it.

On a 2-core machine every process shares the two cores, so the runs are slower than real time;
the costs per frame and per UAV are what carry over to a machine with more of them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from swarm.bench.rig import RigError, RigSpec, run_rig
from swarm.runs.summarydoc import RunInfo
from swarm.scenario.placement import host_of

FRAME_RATE_HZ = 50.0
HOSTS = ("sched", "hostA", "hostB")
# Below the ephemeral range (32768-60999 on Linux): the HIL port numbers are the radio network's
# TCP ports on its host too, where the worker's own connections take ephemeral ports.
BASE_PORT = 20000


def measure(ns: tuple[int, ...], sim_s: float, workdir: Path) -> dict[str, Any]:
    """Every N of `ns` spread over two worker hosts for `sim_s` of sim time, in lockstep.
    NamespacesUnavailable when this machine cannot make the hosts."""
    from swarm.rig.netns import Hosts, start_cluster, worker_env

    workdir.mkdir(parents=True, exist_ok=True)
    runs: dict[str, Any] = {}
    with Hosts(list(HOSTS)) as hosts:
        scheduler, _ = start_cluster(hosts, workdir, worker_env())
        prefix = ("ip", "netns", "exec", hosts.ns("sched"))
        for n in ns:
            try:
                res = run_rig(RigSpec(n, "lockstep", sim_s), workdir, prefix=prefix,
                              extra=("--scheduler", scheduler), base_port=BASE_PORT,
                              timeout_s=300.0 + 3.0 * n + 40.0 * sim_s)
            except RigError as exc:  # the other N still say something
                runs[str(n)] = {"n": n, "error": str(exc)}
                continue
            run: RunInfo = json.loads((res.run_dir / "run.json").read_text(encoding="utf-8"))
            where = {name: host_of(p["worker"]) for name, p in run["processes"].items()}
            runs[str(n)] = figures(n, res.sim, res.cores, where,
                                   {h: hosts.address(h) for h in HOSTS[1:]})
            runs[str(n)]["window_s"] = res.window_s
            runs[str(n)]["startup_s"] = res.startup_s
    return {"sim_s": sim_s, "runs": runs,
            "capacity": capacity({k: r for k, r in runs.items() if "error" not in r})}


def figures(n: int, sim: dict[str, Any], cores: dict[str, float], where: dict[str, str],
            addresses: dict[str, str]) -> dict[str, Any]:
    """What one spread run measured: `cores` by process name over the window, `where` each
    process's host address, `addresses` each host's name: address."""
    rtf = float(sim["rtf"])
    frames_per_s = rtf * FRAME_RATE_HZ  # frames a second of wall time
    hosts: dict[str, Any] = {}
    for name, address in addresses.items():
        mine = [p for p, a in where.items() if a == address]
        obcs = [p for p in mine if p.startswith("obc-")]
        obc_cores = sum(cores.get(p, 0.0) for p in obcs)
        hosts[name] = {
            "uavs": len(obcs),
            "processes": sorted(mine),
            "cores": sum(cores.get(p, 0.0) for p in mine),
            # CPU seconds per UAV per second of sim time
            "obc_cpu_s_per_uav_s": obc_cores / len(obcs) / rtf if obcs else None,
        }
    return {
        "n": n, "rtf": rtf, "frames": sim["counters"]["frames"],
        "timeouts": sim["counters"]["timeouts"],
        "sim_cpu_ms_per_frame": 1e3 * cores.get("sim", 0.0) / frames_per_s,
        "link_cpu_ms_per_frame": 1e3 * cores.get("link", 0.0) / frames_per_s,
        "hosts": hosts,
    }


def capacity(runs: dict[str, Any]) -> dict[str, Any]:
    """UAVs one sim process and one radio network serve at 1x and 10x, each on its own core:
    a least-squares line through cost per frame against N, solved for the frame period."""
    if len(runs) < 2:
        return {}
    n = np.array([r["n"] for r in runs.values()], dtype=float)
    period_ms = 1e3 / FRAME_RATE_HZ
    out: dict[str, Any] = {}
    for proc in ("sim", "link"):
        cost = np.array([r[f"{proc}_cpu_ms_per_frame"] for r in runs.values()])
        slope, intercept = np.polyfit(n, cost, 1)
        out[proc] = {"ms_per_frame_fixed": float(intercept), "ms_per_frame_per_uav": float(slope),
                     "uavs_at_1x": _reach(intercept, slope, period_ms),
                     "uavs_at_10x": _reach(intercept, slope, period_ms / 10.0)}
    return out


def _reach(intercept: float, slope: float, budget_ms: float) -> int | None:
    if slope <= 0:
        return None
    return max(0, int((budget_ms - intercept) / slope))
