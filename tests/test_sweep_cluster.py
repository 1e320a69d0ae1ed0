"""A rig-level sweep on a real multi-host Dask cluster: a scheduler and two workers, each in its
own network namespace, linked by veth pairs to a bridge. Both workers fly runs, and the rows equal
those of the same sweep on this machine's local cluster; a rig row reruns into a run directory
that reproduces it and replays identically."""

from __future__ import annotations

import json
import sys

import pytest
import yaml
from cluster_util import hosts_or_skip
from sweep_util import intrinsic, read_rows

from swarm.rig.netns import ROOT, start_cluster, worker_env

RIG = {
    "name": "rig-cluster",
    "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
    "level": "rig",
    "seed": 4,
    "runs": 2,
    "set": {"duration": 30},
    "vary": {"agents.initial": {"random": {"half_width": 200}},
             "link.loss_probability": [0.0, 0.3]},
}


def swarm_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "swarm.cli", *args]


@pytest.mark.slow
def test_rig_sweep_on_a_three_host_cluster_equals_the_local_sweep(tmp_path):
    sweep_file = tmp_path / "rig.yaml"
    sweep_file.write_text(yaml.safe_dump(RIG, sort_keys=False))
    env = worker_env()
    hosts = hosts_or_skip(["sched", "hostA", "hostB"])
    try:
        scheduler, _ = start_cluster(hosts, tmp_path, env)
        remote = tmp_path / "remote"
        proc = hosts.run("sched", swarm_cmd("sweep", str(sweep_file), "--out", str(remote),
                                            "--scheduler", scheduler, "--quiet"),
                         timeout=900, cwd=ROOT, env=env)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    finally:
        hosts.__exit__(None, None, None)
    got = read_rows(remote)
    workers = {r["worker"].rsplit(":", 1)[0] for r in got.values()}
    assert workers == {f"tcp://{hosts.address('hostA')}", f"tcp://{hosts.address('hostB')}"}
    assert all(r["error"] is None for r in got.values())
    assert len(list((remote / "summaries").glob("*.json"))) == 4

    import subprocess

    local = tmp_path / "local"
    proc = subprocess.run(swarm_cmd("sweep", str(sweep_file), "--out", str(local), "--quiet"),
                          capture_output=True, text=True, timeout=900, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr
    assert intrinsic(read_rows(local)) == intrinsic(got)  # lockstep: the host does not matter

    # A rig row becomes an ordinary run directory that reproduces it and replays identically.
    rid = "c01-00001"
    rerun = subprocess.run(swarm_cmd("sweep", "rerun", str(remote), rid, "--out",
                                     str(tmp_path / "rerun")), capture_output=True, text=True,
                           timeout=900, cwd=ROOT, env=env)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "reproduces the sweep's row" in rerun.stdout
    summary = json.loads((tmp_path / "rerun" / "summary.json").read_text())
    assert summary["measured"]["d"] == got[rid]["d"]
    for uav in (1, 2, 3):
        assert (tmp_path / "rerun" / "journal" / f"uav-{uav}.journal").stat().st_size > 0
    replay = subprocess.run(swarm_cmd("replay", str(tmp_path / "rerun")), capture_output=True,
                            text=True, timeout=600, cwd=ROOT, env=env)
    assert replay.returncode == 0, replay.stdout + replay.stderr
