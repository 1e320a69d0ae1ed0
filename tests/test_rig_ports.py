"""The rig at sizes the old fixed port layout could not serve: 20, 50 and 100 UAVs with the
default ports really start, fly and stop (`swarm run`, lockstep, unicycle, 4 s of sim time).

Marked slow: the 100-UAV run starts 100 OBC processes (about 20 s on an idle 2-vCPU machine,
a minute or more under load).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import socket
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from sitl_util import assert_no_process_left, swarm

from swarm.scenario import model as scenario
from swarm.scenario.ports import Ports
from wire import hil

pytestmark = pytest.mark.slow

SPEED_MPS = 15.0
DURATION_S = 4.0
FRAMES = int(DURATION_S * 50)  # the default IMU (lockstep frame) rate


def swarm_of(tmp: Path, n: int) -> Path:
    """N unicycles from random starts, no `ports:` section: the default layout."""
    data = {"name": f"ports-{n}", "model": "unicycle", "duration": 600, "seed": 2,
            "agents": {"speed": SPEED_MPS, "k": 0.1, "rho": [0.5] * n,
                       "initial": {"random": {"seed": n, "half_width": 400}}},
            "link": {}}
    path = tmp / f"ports-{n}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def free_offset(ports: Ports, n: int) -> int:
    """0 when every default port is free now; else the first whole 1000 that is (other runs
    on this machine may hold some of the defaults: the layout is what is tested, not them)."""
    lo, hi = ports.span(n)
    for offset in range(0, 65535 - hi, 1000):
        socks: list[socket.socket] = []
        try:
            for port in range(lo + offset, hi + offset + 1):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind((ports.host, port))
            return offset
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise AssertionError("no free block for the layout")


@pytest.mark.parametrize("n", [20, 50, 100])
def test_default_ports_fly_n_uavs(tmp_path: Path, n: int) -> None:
    path = swarm_of(tmp_path, n)
    ports = scenario.load(path).ports
    # PX4's convention kept for every UAV: UAV i serves ground stations on 14540 + i
    assert ports.obc_gcs_base == hil.DEFAULT_OBC_GCS_BASE
    offset = free_offset(ports, n)
    out = tmp_path / "run"
    proc = swarm("run", str(path), "--lockstep", "--duration", str(DURATION_S), "--quiet",
                 "--no-plots", "--port-offset", str(offset), "--out", str(out), timeout=400)
    try:
        assert proc.returncode == 0, proc.stdout + proc.stderr
        ends = json.loads((out / "endpoints.json").read_text())
        assert [u["gcs_udp"] for u in ends["uavs"]] == \
            [f"127.0.0.1:{14540 + offset + i}" for i in range(1, n + 1)]
        result = json.loads((out / "sim-result.json").read_text())
        counters = result["counters"]
        # every OBC answered every lockstep frame in time: all N were in the loop
        assert counters["frames"] == FRAMES
        assert counters["timeouts"] == 0 and counters["late_answers"] == 0
        run = json.loads((out / "run.json").read_text())
        assert {name: p["exit_code"] for name, p in run["processes"].items()} == \
            {name: 0 for name in run["processes"]}
        assert len(run["processes"]) == n + 2  # sim, radio network, N OBCs
        tracks: dict[int, list[tuple[float, float, float, float]]] = defaultdict(list)
        with open(out / "truth.csv", newline="") as f:
            for row in csv.DictReader(f):
                tracks[int(row["uav"])].append((float(row["time_s"]), float(row["east_m"]),
                                                float(row["north_m"]), float(row["course_deg"])))
        assert sorted(tracks) == list(range(1, n + 1))
        turned = 0
        for uav, track in tracks.items():
            assert track[-1][0] >= DURATION_S - 0.25, f"UAV {uav} stopped at {track[-1][0]} s"
            # each flies at its speed: path length = V * elapsed time (the sample spacing of
            # 0.2 s is short against a turn at k phi <= 0.63 rad/s: the chords lose < 0.1 %)
            length = sum(math.dist(a[1:3], b[1:3]) for a, b in itertools.pairwise(track))
            assert length == pytest.approx(SPEED_MPS * (track[-1][0] - track[0][0]), rel=0.01)
            course_change = abs((track[-1][3] - track[0][3] + 180.0) % 360.0 - 180.0)
            turned += course_change > 1.0
        # ...steered by its OBC: the pursuit law turns (almost) every UAV from a random start
        assert turned >= 0.9 * n, f"only {turned} of {n} UAVs turned"
    finally:
        if (out / "endpoints.json").exists():
            assert_no_process_left(out)
