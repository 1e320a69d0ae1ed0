"""The default port layout at every swarm size the rig takes, the MAVLink system-id limit, and
the one-line refusals of what cannot work (without starting a run: see test_rig_ports.py)."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from swarm.scenario import model as scenario
from swarm.scenario.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
# UAV i is MAVLink system i, the sim is system 250, and a system id is one byte
MAX_UAVS = 249


def swarm_data(n: int, **ports: object) -> dict:
    data = {"name": f"n{n}", "model": "unicycle", "duration": 10, "seed": 1,
            "agents": {"speed": 15.0, "k": 0.1, "rho": [0.5] * n,
                       "initial": {"random": {"seed": 1, "half_width": 300}}},
            "link": {}}
    if ports:
        data["ports"] = ports
    return data


def run_cli(tmp: Path, data: dict, *args: str) -> subprocess.CompletedProcess[str]:
    path = tmp / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args[:1], str(path), *args[1:]],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)


def test_default_layout_binds_distinct_ports_for_every_swarm_size_the_rig_takes() -> None:
    for n in range(2, MAX_UAVS + 1):  # a swarm has at least 2 agents
        ports = scenario.from_mapping(swarm_data(n)).ports
        bound = list(ports.all_udp(n).values())
        assert len(set(bound)) == len(bound) == 2 * n + 2, n
        assert all(1 <= p <= 65535 for p in bound)
        # PX4 SITL's 14540 + i for the ground-station ports, whatever the size
        assert [ports.obc_gcs_base + i for i in range(1, n + 1)] == \
            [14540 + i for i in range(1, n + 1)]
        assert (ports.obc_gcs_base, ports.obc_hil_base - ports.sim,
                ports.link_feed - ports.sim) == (14540, 40, 30)
        # up to 19 UAVs the sim, feed and HIL ports are the documented 14560, 14590, 14600;
        # from 20 on they start right after the last ground-station port
        assert ports.sim == (14560 if n <= 19 else 14540 + n + 1), n


def test_defaults_keep_clear_of_ports_given_explicitly() -> None:
    ports = scenario.from_mapping(swarm_data(7, link_feed=14600, obc_gcs_base=14555)).ports
    bound = list(ports.all_udp(7).values())
    assert len(set(bound)) == len(bound)
    assert (ports.link_feed, ports.obc_gcs_base) == (14600, 14555)  # kept as given
    # the sim block would hit the ground-station ports 14556..14562: it starts after them
    assert ports.sim == 14563


def test_scenario_file_of_a_run_reloads_to_the_same_ports() -> None:
    """The resolved scenario.yaml of a run names every port: `swarm configs` of it on another
    host resolves the same layout."""
    scn = scenario.from_mapping(swarm_data(60))
    again = scenario.from_mapping(copy.deepcopy(scn.to_dict()))
    assert again.ports == scn.ports


def test_swarm_larger_than_the_system_ids_is_refused_in_one_line(tmp_path: Path) -> None:
    for n in (MAX_UAVS + 1, 255, 300):
        proc = run_cli(tmp_path, swarm_data(n), "run", "--duration", "1", "--quiet",
                       "--out", str(tmp_path / "run"))
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and proc.stdout == ""
        assert lines[0].startswith(
            f"swarm run: {tmp_path / 's.yaml'}: agents.rho: '{n} agents' is not allowed; ")
        assert "at most 249 agents in the rig (UAV i is MAVLink system id i; 250 is the " \
            "flight-dynamics process" in lines[0]
        assert not (tmp_path / "run").exists()  # refused before anything was written


def test_each_rig_process_refuses_a_swarm_beyond_the_system_ids(tmp_path: Path) -> None:
    """With ports spread out so that only the system ids are wrong: by hand, a 250th OBC
    would be system 250, the flight-dynamics process's id (`swarm configs` writes the OBCs'
    files, so it refuses them)."""
    data = swarm_data(250, sim=20000, link_feed=20001, obc_hil_base=21000, obc_gcs_base=22000)
    for args in (("configs", "--out", str(tmp_path / "configs")),
                 ("sim", "--duration", "1", "--no-radio")):
        proc = run_cli(tmp_path, data, *args)
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        assert len(proc.stderr.strip().splitlines()) == 1
        assert "agents.rho: '250 agents' is not allowed; expected at most 249" in proc.stderr
    assert not (tmp_path / "configs").exists()


def test_249_uavs_are_the_largest_rig() -> None:
    scenario.from_mapping(swarm_data(MAX_UAVS)).require_system_ids()
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(swarm_data(MAX_UAVS + 1), "big.yaml").require_system_ids()
    assert info.value.path == "agents.rho"
    # the numerical experiment has no MAVLink: any size loads
    assert scenario.from_mapping(swarm_data(1000)).n == 1000


def test_a_port_offset_that_leaves_the_port_range_is_refused_in_one_line(
        tmp_path: Path) -> None:
    proc = run_cli(tmp_path, swarm_data(3), "run", "--port-offset", "60000", "--quiet",
                   "--out", str(tmp_path / "run"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == (
        "swarm run: --port-offset 60000: the ports of 3 UAVs span 14541..14603, so the offset "
        "must be in -14540..50932")
