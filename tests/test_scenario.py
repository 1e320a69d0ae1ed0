"""Scenario validation: every kind of bad input stops before anything runs, with exit code 2 and
one line naming the file, the field, the value and what is allowed."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from link.config import LinkConfig
from swarm import cli
from swarm.flight.simulate import simulate
from swarm.rig.freeports import free_udp_block
from swarm.scenario import model as scenario
from swarm.scenario.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))

BASE = {
    "name": "t",
    "model": "unicycle",
    "duration": 100,
    "seed": 1,
    "target": [0.0, 0.0],
    "agents": {
        "speed": 15.0,
        "k": 0.1,
        "rho": [0.2, 0.3, 0.4],
        "initial": [[0, 0, 0], [100, 0, 90], [0, 100, 180]],
        "sees_target": "all",
    },
}


def mutated(path: str, value: object) -> dict:
    data = copy.deepcopy(BASE)
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    if value is DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return data


DELETE = object()

# (field path to change, new value, field path named in the error, words of the message)
BAD = [
    ("colour", "red", "colour", "unknown key"),
    ("agents.wingspan", 2, "agents.wingspan", "unknown key"),
    ("model", "quadrotor", "model", "'unicycle', 'sixdof'"),
    ("duration", "long", "duration", "a number in (0, inf] s"),
    ("duration", -5, "duration", "(0, inf]"),
    ("seed", 1.5, "seed", "an integer"),
    ("target", [0.0], "target", "exactly 2 numbers"),
    ("agents.speed", 0, "agents.speed", "(0, 100] m/s"),
    ("agents.k", 0.0, "agents.k", "[0.0001, 2] 1/s (the OBC's PUR_K"),
    ("agents.k", -0.1, "agents.k", "[0.0001, 2]"),
    ("agents.rho", [0.2, 1.5, 0.4], "agents.rho[1]", "[0.001, 1]"),
    ("agents.rho", [0.0, 0.5, 0.4], "agents.rho[0]", "[0.001, 1]"),
    ("agents.rho", [0.5], "agents.rho", "at least 2"),
    ("agents.rho", "0.5", "agents.rho", "list of numbers"),
    ("agents.initial", [[0, 0, 0], [1, 1, 1]], "agents.initial", "exactly 3 initial states"),
    ("agents.initial", [[0, 0], [1, 1, 1], [2, 2, 2]], "agents.initial[0]", "exactly 3 numbers"),
    ("agents.initial", [[0, 0, 0], [1, "x", 1], [2, 2, 2]], "agents.initial[1][1]", "a number"),
    ("agents.initial", {"random": {"seed": 1}}, "agents.initial.random.half_width", "required"),
    ("agents.initial", {"random": {"seed": 1, "half_width": 10, "shape": "disc"}},
     "agents.initial.random.shape", "unknown key"),
    ("agents.initial", DELETE, "agents.initial", "per agent"),
    ("agents.sees_target", [1, 4], "agents.sees_target[1]", "1..3"),
    ("agents.sees_target", [], "agents.sees_target", "at least one"),
    ("agents.sees_target", "some", "agents.sees_target", "'all' or a list"),
    ("agents.omega_max", -1.0, "agents.omega_max", "(0, 10] rad/s"),
    ("agents", DELETE, "agents", "required"),
    ("name", DELETE, "name", "required"),
    ("sim", {"record_rate_hz": 3.0}, "sim.record_rate_hz", "whole multiple of the IMU period"),
    ("sim", {"imu_rate_hz": 300.0}, "sim.imu_rate_hz", "whole multiple of sim.step"),
    ("sim", {"gps_rate_hz": 7.0}, "sim.gps_rate_hz", "whole multiple of the IMU period"),
    ("ports", {"sim": 14601, "obc_hil_base": 14600}, "ports.obc_hil_base",
     "clear of ports.sim 14601 with 3 UAVs"),
    ("ports", {"gcs_out": "localhost"}, "ports.gcs_out", "host:port"),
    ("link", {"firmware": "zigbee"}, "link.firmware", "802.15.4"),
    ("link", {"range_m": -3}, "link.range_m", "a number in"),
    ("supervision", {"max_restarts": -1}, "supervision.max_restarts", "an integer in"),
    ("control", {"pursuit_rate_hz": 0.0}, "control.pursuit_rate_hz", "[0.1, 50] Hz"),
    ("placement", {"worker-a": [1, 4]}, "placement.worker-a[1]", "UAV numbers in 1..3"),
    ("placement", {"worker-a": [2, 2]}, "placement.worker-a[1]", "pinned to one worker"),
    ("placement", {"worker-a": [1], "worker-b": [1]}, "placement.worker-b[0]", "one worker"),
    ("placement", {"worker-a": []}, "placement.worker-a", "at least one"),
    ("placement", {"worker-a": "1,2"}, "placement.worker-a", "a list of UAV numbers"),
    ("placement", [1, 2], "placement", "a mapping"),
    ("sim", {"home": [89.5, 8.0, 400.0]}, "sim.home[0]",
     "89.5 is not allowed; expected a number in [-89, 89] deg (latitude)"),
    ("sim", {"home": [47.0, -180.5, 400.0]}, "sim.home[1]", "[-180, 180] deg (longitude)"),
    ("sim", {"home": [47.0, 8.0]}, "sim.home", "exactly 3 numbers"),
    ("agents.initial", [[0, 0, 0], [1, 1, 361], [2, 2, 2]], "agents.initial[1][2]",
     "361.0 is not allowed; expected a number in [-360, 360] deg (compass heading)"),
    ("control", {"law": "no-such-law"}, "control.law",
     "expected one of 'cyclic-pursuit', 'dcf', or package.module:Class (unknown control law"),
    ("control", {"pursuit_rate_hz": 3.0}, "control.pursuit_rate_hz",
     "3.0 is not allowed; expected a rate whose period is a whole multiple of the IMU period "
     "1/sim.imu_rate_hz = 0.02 s"),
    ("sim", {"vision_rate_hz": 100.0}, "sim.vision_rate_hz",
     "expected a rate at most 1/the IMU period 1/sim.imu_rate_hz = 50 Hz, whose period is a "
     "whole multiple of it"),
    ("wind", {"speed": 50.5}, "wind.speed", "expected a number in [0, 50] m/s"),
    ("wind", {"speed": 4, "from": 361}, "wind.from", "expected a number in [-360, 360] deg"),
    ("wind", {"from": 90}, "wind.from",
     "90.0 is not allowed; expected a direction together with wind.speed"),
    ("wind", {"speed": 4, "steady": [1, 0, 0]}, "wind.speed",
     "4.0 is not allowed; expected wind.speed and wind.from, or wind.steady's north and east, "
     "not both"),
]


@pytest.mark.parametrize(("path", "value", "field", "words"), BAD,
                         ids=[f"{b[0]}={'(deleted)' if b[1] is DELETE else repr(b[1])}"[:40]
                              for b in BAD])
def test_bad_field_is_named(path, value, field, words):
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(mutated(path, value), "bad.yaml")
    err = info.value
    assert err.path == field
    text = str(err)
    assert text.startswith(f"bad.yaml: {field}: ")
    assert words in text
    assert "\n" not in text


@pytest.mark.parametrize(("wind", "steady"), [
    ({"speed": 4}, (-4.0, 0.0, 0.0)),  # from the north (the declared default): moving south
    ({"speed": 4, "from": 90, "steady": [0, 0, 0.5]}, (0.0, -4.0, 0.5)),  # down is kept
    ({"speed": 2, "from": -135}, (math.sqrt(2), math.sqrt(2), 0.0)),
    ({"steady": [1, 2, 0]}, (1.0, 2.0, 0.0)),
])
def test_wind_speed_and_from_become_steady_north_and_east(wind, steady):
    got = scenario.from_mapping(mutated("wind", wind)).wind.steady_ned_mps
    assert got == pytest.approx(steady, abs=1e-12)


def test_placement_pins_uavs_by_worker_name_and_round_trips():
    data = mutated("placement", {"worker-a": [3, 1], 7: [2]})
    scn = scenario.from_mapping(data, "ok.yaml")
    assert scn.placement == {"worker-a": (3, 1), "7": (2,)}  # a numeric name as dask has it
    assert scenario.from_mapping(scn.to_dict()).placement == scn.placement
    assert scenario.from_mapping(BASE).placement == {}


def test_k_above_omega_max_bound():
    data = mutated("agents.omega_max", 0.5)
    data["agents"]["k"] = 0.1  # 0.1 > 0.5 / (2 pi) = 0.0796
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(data, "bad.yaml")
    assert str(info.value) == ("bad.yaml: agents.k: 0.1 is not allowed; expected a gain in "
                               "(0, 0.0795775] 1/s = (0, omega_max / (2 pi)] with omega_max = "
                               "0.5 rad/s")
    data["agents"]["k"] = 0.5 / (2 * math.pi)
    assert scenario.from_mapping(data).agents.k == pytest.approx(0.0796, abs=1e-4)


@pytest.mark.parametrize(("path", "value", "field", "words"), BAD[:6] + BAD[10:12] + BAD[-6:-5])
def test_cli_exits_2_with_one_line(tmp_path, capsys, path, value, field, words):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(mutated(path, value)))
    code = cli.main(["simulate", str(f), "--out", str(tmp_path / "run"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert str(f) in err and field in err and words in err
    assert not (tmp_path / "run").exists(), "nothing may run for a bad scenario"


def test_cli_subprocess_bad_yaml_and_missing_file(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nagents: [1, 2\n")
    for target, words in ((f, "valid YAML"), (tmp_path / "nope.yaml", "an existing scenario")):
        proc = subprocess.run([sys.executable, "-m", "swarm.cli", "simulate", str(target)],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0] and "Traceback" not in proc.stderr


def test_random_starts_are_reproducible_and_in_the_square():
    data = mutated("agents.initial", {"random": {"seed": 3, "half_width": 300}})
    data["target"] = [50.0, -20.0]
    a = scenario.from_mapping(data).initial_states()
    b = scenario.from_mapping(data).initial_states()
    assert (a == b).all()
    assert (abs(a[:, 0] - 50.0) <= 300).all() and (abs(a[:, 1] + 20.0) <= 300).all()
    assert ((a[:, 2] >= 0) & (a[:, 2] < 2 * math.pi)).all()


def test_explicit_headings_are_compass_degrees():
    s = scenario.from_mapping(BASE).initial_states()
    assert s[1, 2] == pytest.approx(math.pi / 2)  # 90 deg = east


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_every_shipped_scenario_loads_and_runs_briefly(path):
    scn = scenario.load(path)
    assert scn.name == path.stem
    traj = simulate(scn, duration_s=20.0)
    assert traj.time_s[-1] == pytest.approx(20.0)
    # Every agent flew at its speed for 20 s (the unicycle's speed is constant).
    step = (traj.east_m[1] - traj.east_m[0]) ** 2 + (traj.north_m[1] - traj.north_m[0]) ** 2
    dt = traj.time_s[1] - traj.time_s[0]
    assert (step <= (scn.agents.speed_mps * dt) ** 2 * (1 + 1e-9)).all()


@pytest.mark.parametrize("link", [None, {"range_m": 1200.0, "loss_probability": 0.05}],
                         ids=["no-link-section", "link-section"])
def test_rig_flies_the_default_radios_without_a_link_section_and_says_which(tmp_path, link):
    """`link:` is optional like every other section; summary.json names the radios flown."""
    data = copy.deepcopy(BASE)
    base = free_udp_block(2 * 3 + 8)
    data["ports"] = {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                     "obc_gcs_base": base + 6}
    if link is not None:
        data["link"] = link
    f = tmp_path / "radio.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "run", str(f), "--duration", "4",
                           "--out", str(out), "--quiet"], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    # independent of the code under test: the documented XBee-PRO 802.15.4 defaults
    expected = {**scenario.link_to_dict(LinkConfig()), **(link or {})}
    assert summary["link_settings"] == expected
    assert summary["link_settings"]["firmware"] == "802.15.4"
    assert summary["link_settings"]["range_m"] == (1500.0 if link is None else 1200.0)
    # the run's resolved scenario says the same, and the radios did carry the broadcasts
    resolved = yaml.safe_load((out / "scenario.yaml").read_text())
    assert resolved["link"] == expected
    assert summary["link"]["totals"]["rx_frames"] > 0


def test_rig_refuses_a_taken_port(tmp_path, capsys):
    import socket

    data = copy.deepcopy(BASE)
    data["link"] = {}
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        data["ports"] = {"sim": port}
        f = tmp_path / "taken.yaml"
        f.write_text(yaml.safe_dump(data))
        code = cli.main(["run", str(f), "--out", str(tmp_path / "run"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "ports.sim" in err and str(port) in err and "in use" in err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "run").exists()
