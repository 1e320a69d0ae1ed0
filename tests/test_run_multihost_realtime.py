"""Thirty UAVs in realtime over three hosts (issue 18): a Dask scheduler and two workers, each in
a network namespace of its own (swarm/rig/netns.py), the sim and the radio network on hostA, the
thirty 6-DOF OBCs spread over hostA and hostB, two minutes of sim time at 1x.

Issue 18's target: p99 frame lateness under 2 ms and no missed frame. The whole cluster and rig
share this 2-core VM: 1.23-1.37 of the cores busy (OBCs 0.81-0.86, sim 0.14-0.15, the Dask
processes and the launcher 0.16, radio network 0.09). Seven runs with the hypervisor's steal at
0-2.6 % had p99 0.26-1.92 ms, max 1.2-12 ms and no missed frame. When the hypervisor takes
more than STEAL_MAX of the CPU during the run (steal time in /proc/stat, which no process of
ours can make up for) and the run misses the target, the rig cannot be judged: the test skips
and says so (runs at 2.7 %, 11.7 % and 14 % steal had p99 3.6, 18 and 158 ms and missed 11, 52
and 270 frames).

The scenario is `swarm bench`'s realtime one (swarm/bench/rig.py: Zagis at 15 m/s, equal rho,
random starts, radios on). About 2.5 minutes of wall time; marked slow.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import yaml
from cluster_util import hosts_or_skip

from swarm.bench.rig import RigSpec, scenario
from swarm.rig.netns import ROOT, start_cluster, worker_env
from swarm.runs.realtime import STEAL_MAX
from swarm.scenario.placement import host_of

N_UAVS = 30
SIM_S = 120.0
BASE_PORT = 21000  # fresh namespaces: nothing else binds there
P99_MAX_MS = 2.0


@pytest.mark.slow
def test_thirty_uavs_in_realtime_over_three_hosts_keep_the_frame_schedule(tmp_path: Path) -> None:
    path = tmp_path / "rt30.yaml"
    path.write_text(yaml.safe_dump(scenario(RigSpec(N_UAVS, "realtime", SIM_S), BASE_PORT)))
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB"])
    out = tmp_path / "run"
    try:
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        proc = hosts.run("sched", [sys.executable, "-m", "swarm.cli", "run", str(path),
                                   "--realtime", "--out", str(out), "--quiet", "--no-plots",
                                   "--scheduler", scheduler], timeout=600, cwd=ROOT, env=env)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    finally:
        hosts.__exit__(None, None, None)
    run = json.loads((out / "run.json").read_text())
    workers = {name: host_of(p["worker"]) for name, p in run["processes"].items()}
    a, b = hosts.address("hostA"), hosts.address("hostB")
    assert workers["sim"] == workers["link"] == a
    per_host = [sum(1 for i in range(1, N_UAVS + 1) if workers[f"obc-{i}"] == h) for h in (a, b)]
    assert per_host == [15, 15], per_host
    result = json.loads((out / "sim-result.json").read_text())
    counters, lateness = result["counters"], result["lateness_ms"]
    # over the run, from /proc/stat (one for every namespace): the launcher's measure
    steal = json.loads((out / "summary.json").read_text())["realtime"]["steal_share"] or 0.0
    frames = int(SIM_S * 50)
    print(f"{N_UAVS} UAVs over two hosts, realtime 1x: lateness p50 {lateness['p50']:.3f} ms, "
          f"p99 {lateness['p99']:.3f} ms, max {lateness['max']:.2f} ms; steal "
          f"{steal:.1%}; counters {counters}")
    within = counters["missed_frames"] == 0 and lateness["p99"] < P99_MAX_MS
    if not within and steal > STEAL_MAX:
        pytest.skip(f"the hypervisor took {steal:.1%} of the CPU during the run "
                    f"(steal): {counters['missed_frames']} frames missed, p99 "
                    f"{lateness['p99']:.2f} ms")
    assert counters["frames"] >= frames - 1 and counters["timeouts"] == 0, counters
    assert counters["missed_frames"] == 0, counters
    assert lateness["p99"] < P99_MAX_MS and lateness["max"] < 100.0, lateness
