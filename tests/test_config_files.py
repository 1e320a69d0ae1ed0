"""Configuration resolved once: `swarm configs` / `swarm run` write each process's typed file,
the processes load it and nothing else, bad files are refused in one line, and an OBC
process stays light (no numba, scipy or matplotlib), whether the launcher or a person
started it, unicycle or 6-DOF.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import signal
import subprocess
import sys
import time
import types
import typing
from pathlib import Path

import pytest
import yaml
from sitl_util import ROOT, assert_no_process_left, scenario_copy, swarm

from link.config import NetworkConfig
from obc import journal
from obc.autopilot import AUTOPILOT_PARAMS
from obc.config import ObcConfig, ObcEndpoints, ObcProcessConfig
from sim.config import SimConfig
from swarm.commands import configs as configs_command
from swarm.rig import golden
from wire import configfile
from wire.settings import declared, rules

DOC = (ROOT / "docs" / "configs.md").read_text()
README = (ROOT / "README.md").read_text()
GOLDEN = ROOT / "tests" / "golden" / "sixdof-3"
HEAVY = re.compile(r"/(numba|llvmlite|scipy|scipy\.libs|matplotlib)/")
OBC_RSS_LIMIT_KB = 60_000  # docs/CONVENTIONS.md: an OBC process stays under 60 MB resident


def configs(tmp: Path, scenario: Path, *args: str) -> Path:
    out = tmp / "configs"
    proc = swarm("configs", str(scenario), "--out", str(out), *args, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


def test_obc_files_hold_the_configuration_the_golden_run_was_recorded_with(
        tmp_path: Path) -> None:
    """The golden journals were recorded by processes that each parsed the scenario and
    designed the autopilot themselves: the files `swarm configs` resolves once give the
    same OBC configuration (designed gains included), field for field."""
    scn = tmp_path / "golden.yaml"
    scn.write_text(yaml.safe_dump(golden.GOLDEN_SCENARIO))
    out = configs(tmp_path, scn, "--lockstep")
    for uav in (1, 2, 3):
        recorded = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal").header["config"]
        start = ObcProcessConfig.load(out / f"obc-{uav}.json")
        # decoded: fields added since (the control law) read as their defaults
        assert start.config == ObcConfig.from_dict(recorded)
        assert ObcConfig.from_dict(json.loads((out / f"obc-{uav}.json").read_text())["config"]) \
            == ObcConfig.from_dict(recorded)
    # the designed autopilot travels as numbers: every gain of the table is there
    assert {spec.name for spec in AUTOPILOT_PARAMS} <= set(start.config.param_defaults)


def test_the_port_offset_is_applied_once_and_addresses_stay_pairs(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    ports = yaml.safe_load(scn.read_text())["ports"]
    out = configs(tmp_path, scn, "--port-offset", "7", "--run-dir", str(tmp_path / "run"))
    sim = SimConfig.load(out / "sim.json")
    assert sim.sim_port == ports["sim"] + 7
    assert sim.obc_hil_base == ports["obc_hil_base"] + 7
    assert sim.link_feed == ("127.0.0.1", ports["link_feed"] + 7)
    link = NetworkConfig.load(out / "link.json")
    assert link.link.feed_port == ports["link_feed"] + 7 and link.nodes == 4
    assert link.radio_dir == str(tmp_path / "run" / "radio")
    for uav in (1, 2, 3):
        ends = ObcProcessConfig.load(out / f"obc-{uav}.json").endpoints
        assert ends.sim == ("127.0.0.1", ports["sim"] + 7)
        assert ends.hil_bind == ("127.0.0.1", ports["obc_hil_base"] + uav + 7)
        assert ends.gcs_bind == ("127.0.0.1", ports["obc_gcs_base"] + uav + 7)
        assert ends.radio == str(tmp_path / "run" / "radio" / f"radio-{uav}")


def test_wind_and_sensor_settings_arrive_typed(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig7-sixdof", **{
        "wind.steady": [2.0, -1.0, 0.5], "wind.turbulence": "low_light",
        "sensors.gps.latency_s": 0.2, "sensors.ideal": True})
    sim = SimConfig.load(configs(tmp_path, scn) / "sim.json")
    assert sim.wind.steady_ned_mps == (2.0, -1.0, 0.5)
    assert sim.wind.turbulence == "low_light"
    assert sim.sensors.ideal and sim.sensors.gps.latency_s == 0.2
    assert sim.sensors.imu.gyro_noise_rps == pytest.approx(0.13 * 3.141592653589793 / 180)


def _bad(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _one_line_refusal(*args: str) -> str:
    proc = swarm(*args, timeout=60)
    assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def test_bad_configuration_files_are_refused_naming_file_field_and_value(
        tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    out = configs(tmp_path, scn)
    obc = json.loads((out / "obc-2.json").read_text())

    def variant(name: str, change: object) -> Path:
        doc = json.loads(json.dumps(obc))
        change(doc)  # type: ignore[operator]
        return _bad(tmp_path / name, json.dumps(doc))

    cases = [
        (variant("a.json", lambda d: d["config"].update(sysid="two")),
         ["a.json", "config.sysid", '"two"', "an integer"]),
        (variant("b.json", lambda d: d["config"].update(sysid=9)),
         ["b.json", "config.sysid", "9", "1..3"]),
        # by hand, a 250th OBC would be system 250, the flight-dynamics process's id
        (variant("n.json", lambda d: d["config"].update(sysid=250, n_uavs=250)),
         ["n.json", "config.n_uavs", "250", "an integer in [1, 249] (the rig's MAVLink "
          "system ids)"]),
        (variant("c.json", lambda d: d["endpoints"].update(sim=["127.0.0.1"])),
         ["c.json", "endpoints.sim", "[a string, an integer]"]),
        (variant("i.json", lambda d: d["endpoints"].update(sim=["", 14560])),
         ["i.json", "endpoints.sim: ['', 14560] is not allowed", "[host, port in [1, 65535]]"]),
        (variant("d.json", lambda d: d["config"]["param_defaults"].update(PUR_K="fast")),
         ["d.json", "config.param_defaults.PUR_K", '"fast"', "a number"]),
        (variant("e.json", lambda d: d.update(wings=2)), ["e.json", "wings", "unknown field"]),
        (variant("f.json", lambda d: d.pop("endpoints")), ["f.json", "endpoints", "missing"]),
        (variant("g.json", lambda d: d.update(process="sim")), ["g.json", "process", '"sim"']),
        (_bad(tmp_path / "h.json", "{not json"), ["h.json", "is not JSON"]),
        (tmp_path / "missing.json", ["missing.json", "cannot be read"]),
    ]
    for path, words in cases:
        line = _one_line_refusal("obc", "--config", str(path))
        assert line.startswith("swarm obc: "), line
        for w in words:
            assert w in line, (w, line)
    sim = json.loads((out / "sim.json").read_text())
    sim["sensors"]["gps"]["latency_s"] = "late"
    line = _one_line_refusal("sim", "--config", str(_bad(tmp_path / "s.json", json.dumps(sim))))
    assert "s.json: sensors.gps.latency_s: \"late\" is not allowed; expected a number" in line
    sim = json.loads((out / "sim.json").read_text())
    sim["step_s"] = 0.5  # positive, but sim.step would refuse it: so does sim.json
    line = _one_line_refusal("sim", "--config", str(_bad(tmp_path / "r.json", json.dumps(sim))))
    assert "r.json: step_s: 0.5 is not allowed; expected a number in [0.0001, 0.1] s" in line
    sim = json.loads((out / "sim.json").read_text())
    sim["initial"] = sim["initial"][:2]
    line = _one_line_refusal("sim", "--config", str(_bad(tmp_path / "t.json", json.dumps(sim))))
    assert "t.json: initial:" in line and "one entry per UAV (3)" in line
    sim = json.loads((out / "sim.json").read_text())
    sim["n"] = 250
    line = _one_line_refusal("sim", "--config", str(_bad(tmp_path / "u.json", json.dumps(sim))))
    assert ("u.json: n: 250 is not allowed; expected an integer in [1, 249] (the rig's "
            "MAVLink system ids)") in line
    link = json.loads((out / "link.json").read_text())
    link["link"]["range_m"] = -5
    line = _one_line_refusal("link", "--config",
                             str(_bad(tmp_path / "l.json", json.dumps(link))))
    assert "l.json: link.range_m: -5 is not allowed; expected a number in (0, inf] m" in line
    link = json.loads((out / "link.json").read_text())
    link["nodes"] = 0
    line = _one_line_refusal("link", "--config",
                             str(_bad(tmp_path / "m.json", json.dumps(link))))
    assert "m.json: nodes: 0 is not allowed; expected an integer in [1, 1000]" in line
    assert "--nodes" in _one_line_refusal("link", "--config", str(out / "link.json"),
                                          "--nodes", "4")


def _sim_data(**changes: object) -> dict[str, object]:
    sim = SimConfig(n=2, model="unicycle", duration_s=10.0, initial=[[0, 0, 0], [5, 0, 0]],
                    speed_mps=15.0, altitude_m=(100.0, 100.0), target_en_m=[0.0, 0.0],
                    sees_target=[True, True])
    return {**configfile.to_data(sim), **changes}


def _obc_data(**changes: object) -> dict[str, object]:
    return {**ObcConfig(1, 2).to_dict(), **changes}


_REFUSED = [  # (the decoder, the data of a file p.json, its one line)
    (SimConfig.from_dict, _sim_data(model="quad"),
     "p.json: model: \"quad\" is not allowed; expected one of 'unicycle', 'sixdof'"),
    (SimConfig.from_dict, _sim_data(speed_mps=0),
     "p.json: speed_mps: 0 is not allowed; expected a number in (0, 100] m/s"),
    (SimConfig.from_dict, _sim_data(home_lat_deg=89.5),
     "p.json: home_lat_deg: 89.5 is not allowed; expected a number in [-89, 89] deg"),
    (SimConfig.from_dict, _sim_data(sim_port=65536),
     "p.json: sim_port: 65536 is not allowed; expected an integer in [1, 65535]"),
    (SimConfig.from_dict, _sim_data(first_frame_timeout_s=0),
     "p.json: first_frame_timeout_s: 0 is not allowed; expected a number in (0, inf] s"),
    (SimConfig.from_dict, _sim_data(status_rate_hz=0),
     "p.json: status_rate_hz: 0 is not allowed; expected a number in (0, inf] Hz"),
    (SimConfig.from_dict, _sim_data(seed=-1),
     "p.json: seed: -1 is not allowed; expected an integer in [0, inf]"),
    (SimConfig.from_dict, _sim_data(link_nodes=-1),
     "p.json: link_nodes: -1 is not allowed; expected an integer in [0, inf]"),
    (ObcConfig.from_dict, _obc_data(model="quad"),
     "p.json: model: \"quad\" is not allowed; expected one of 'unicycle', 'sixdof'"),
    (ObcConfig.from_dict, _obc_data(radio_firmware="zigbee"),
     "p.json: radio_firmware: \"zigbee\" is not allowed; expected one of '802.15.4', "
     "'digimesh'"),
    (ObcConfig.from_dict, _obc_data(radio_api_mode=3),
     "p.json: radio_api_mode: 3 is not allowed; expected an integer in [1, 2]"),
    (ObcConfig.from_dict, _obc_data(cruise_speed_mps=-1),
     "p.json: cruise_speed_mps: -1 is not allowed; expected a number in (0, inf] m/s"),
    (ObcConfig.from_dict, _obc_data(clock_drift_ppm=-1001),
     "p.json: clock_drift_ppm: -1001 is not allowed; expected a number in [-1000, 1000] ppm"),
    (ObcConfig.from_dict, _obc_data(home_lon_deg=181),
     "p.json: home_lon_deg: 181 is not allowed; expected a number in [-180, 180] deg"),
    (ObcConfig.from_dict, _obc_data(law="no-such-law"),
     "p.json: law: \"no-such-law\" is not allowed; expected one of 'cyclic-pursuit', 'dcf', "
     "or package.module:Class"),
    (ObcProcessConfig.from_dict, {"config": _obc_data(), "lockstep_frame_us": 0, "endpoints": {
        "sim": ["h", 1], "hil_bind": ["h", 2], "gcs_bind": ["h", 3]}},
     "p.json: lockstep_frame_us: 0 is not allowed; expected an integer in [1, inf] us, or "
     "null"),
    (ObcProcessConfig.from_dict, {"config": _obc_data(), "endpoints": {
        "sim": ["h", 1], "hil_bind": ["h", 2], "gcs_bind": ["h", 3], "radio_baud": 300}},
     "p.json: endpoints.radio_baud: 300 is not allowed; expected an integer in [1200, "
     "250000] baud"),
]


_ENDPOINTS = {"sim": ["h", 1], "hil_bind": ["h", 2], "gcs_bind": ["h", 3]}
_REFUSED += [  # a (host, port) pair's port, declared by wire.address.Address
    (ObcProcessConfig.from_dict, {"config": _obc_data(),
                                  "endpoints": {**_ENDPOINTS, "hil_bind": ["h", 70000]}},
     "p.json: endpoints.hil_bind: ['h', 70000] is not allowed; expected [host, port in "
     "[1, 65535]]"),
    (SimConfig.from_dict, _sim_data(link_feed=["h", 0]),
     "p.json: link_feed: ['h', 0] is not allowed; expected [host, port in [1, 65535]], or "
     "null"),
]
_REFUSED += [  # the rules between fields (RULES)
    (ObcConfig.from_dict, _obc_data(sysid=3),
     "p.json: sysid: 3 is not allowed; expected 1..2 (n_uavs)"),
    (ObcProcessConfig.from_dict, {"config": _obc_data(signing=True), "endpoints": _ENDPOINTS},
     "p.json: signing_key_file: null is not allowed; expected the signing key's file "
     "(config.signing is true)"),
    (SimConfig.from_dict, _sim_data(obc_hosts=["a"]),
     "p.json: obc_hosts: ['a'] is not allowed; expected one host per UAV (2), or none"),
    (SimConfig.from_dict, _sim_data(gps_rate_hz=7.0),
     "p.json: gps_rate_hz: 7.0 is not allowed; expected a rate whose period is a whole "
     "multiple of the frame 1/imu_rate_hz = 0.02 s"),
    (SimConfig.from_dict, _sim_data(imu_rate_hz=1000.0),
     "p.json: imu_rate_hz: 1000.0 is not allowed; expected a rate at most 1/step_s = 500 Hz, "
     "whose period is a whole multiple of it"),
    (SimConfig.from_dict, _sim_data(target_en_m=[0]),
     "p.json: target_en_m: [0.0] is not allowed; expected [east_m, north_m]"),
    (SimConfig.from_dict, _sim_data(initial=[[0, 0, 0], [0, 0]]),
     "p.json: initial: [[0.0, 0.0, 0.0], [0.0, 0.0]] is not allowed; expected [east_m, "
     "north_m, heading_rad] per UAV"),
]


@pytest.mark.parametrize(("decode", "data", "message"), _REFUSED,
                         ids=[f"{d.__qualname__}-{m.split(': ')[1]}" for d, _, m in _REFUSED])
def test_a_declared_field_out_of_range_is_refused_with_what_is_allowed(
        decode: object, data: dict[str, object], message: str) -> None:
    """Each process file's fields are held to their declarations (wire.settings), in one line
    naming the file, the field, the value and what is allowed."""
    with pytest.raises(configfile.ConfigFileError) as info:
        decode(data, "p.json")  # type: ignore[operator]
    assert str(info.value) == message


def test_the_reference_lists_the_rules_between_fields() -> None:
    """docs/configs.md's rules table is the RULES of the files' classes, in their words."""
    section = DOC[DOC.index("### Rules between fields"):]
    rows = re.findall(r"^\| `(\w+)` \| `([\w.]+)` \| (.+) \|$", section, flags=re.M)
    want = [(kind, prefix + rule.key, rule.text)
            for kind, cls, prefix in (("sim", SimConfig, ""), ("obc", ObcConfig, "config."),
                                      ("obc", ObcProcessConfig, ""))
            for rule in rules(cls)]
    assert len(want) == 12 and rows == want


def test_every_number_of_a_process_file_is_declared() -> None:
    """A number a process is told has its range declared, or is here with the reason why not:
    a field added without a declaration fails."""
    classes = (SimConfig, ObcConfig, ObcProcessConfig, ObcEndpoints, NetworkConfig)
    undeclared = set()
    for cls in classes:
        have = {d.name for d in declared(cls)}
        for name, hint in typing.get_type_hints(cls).items():
            optional = typing.get_origin(hint) is types.UnionType
            scalar = set(typing.get_args(hint)) - {type(None)} if optional else {hint}
            if scalar <= {int, float} and name not in have:
                undeclared.add(f"{cls.__name__}.{name}")
    # sysid: 1..n_uavs, checked by ObcConfig.from_dict; the target: anywhere in the frame
    assert undeclared == {"ObcConfig.sysid", "ObcConfig.target_east_m",
                          "ObcConfig.target_north_m"}


def test_configuration_round_trips_through_its_file(tmp_path: Path) -> None:
    scn = scenario_copy(tmp_path, "paper-table1-sixdof")
    out = configs(tmp_path, scn, "--realtime", "--speed", "2", "--duration", "12")
    sim = SimConfig.load(out / "sim.json")
    assert (sim.lockstep, sim.speed_factor, sim.duration_s, sim.model) == \
        (False, 2.0, 12.0, "sixdof")
    doc = json.loads((out / "sim.json").read_text())
    assert SimConfig.from_dict({k: v for k, v in doc.items()
                                if k not in ("format", "process")}) == sim
    start = ObcProcessConfig.load(out / "obc-1.json")
    assert ObcConfig.from_dict(start.config.to_dict()) == start.config
    assert not start.config.lockstep


def _heavy_libraries(pid: int) -> list[str]:
    maps = Path(f"/proc/{pid}/maps").read_text()
    return sorted({line.split()[-1] for line in maps.splitlines() if HEAVY.search(line)})


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for {pid}")


@pytest.mark.parametrize("name", ["paper-fig6-three", "paper-fig7-sixdof"])
def test_a_hand_started_obc_loads_no_simulator_library(tmp_path: Path, name: str) -> None:
    """`swarm obc --config FILE` as on a companion computer: READY, listening, and neither
    numba, scipy nor matplotlib in its address space (the 6-DOF gains are numbers in the
    file; nothing is trimmed or designed on board)."""
    out = configs(tmp_path, scenario_copy(tmp_path, name), "--run-dir", str(tmp_path / "run"))
    # its radio: the emulated network, started by hand from its own file
    link = subprocess.Popen([sys.executable, "-m", "swarm.cli", "link", "--config",
                             str(out / "link.json")], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    obc = None
    try:
        assert link.stdout is not None
        lines = [link.stdout.readline() for _ in range(4)]
        assert all(line.startswith("radio ") for line in lines), lines
        obc = subprocess.Popen([sys.executable, "-m", "swarm.cli", "obc", "--config",
                                str(out / "obc-1.json")], cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        assert obc.stdout is not None
        ready = obc.stdout.readline().strip()
        assert ready == "READY", obc.communicate(timeout=30)[1][-2000:]
        assert _heavy_libraries(obc.pid) == []
        assert _rss_kb(obc.pid) < OBC_RSS_LIMIT_KB
    finally:
        for p in (obc, link):
            if p is not None:
                p.send_signal(signal.SIGTERM)
                p.communicate(timeout=30)
    assert obc.returncode == 0 and link.returncode == 0
    assert (tmp_path / "run" / "journal" / "uav-1.journal").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-fig6-three", "paper-fig7-sixdof"])
def test_the_rig_starts_each_process_from_its_file_and_obcs_stay_light(
        tmp_path: Path, name: str) -> None:
    """About 30 s each: `swarm run` in lockstep; once the swarm has flown 3 s, every child's
    command line names only its configuration file, and every OBC, having processed sensor
    frames, has no numba, scipy or matplotlib library mapped."""
    scn = scenario_copy(tmp_path, name)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "swarm.cli", "run", str(scn), "--out",
                             str(out), "--quiet", "--duration", "600"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while _sim_time(out) < 3.0:
            assert proc.poll() is None, proc.communicate()[1][-2000:]
            assert time.monotonic() < deadline, "the run never reached 3 s"
            time.sleep(0.2)
        pids = json.loads((out / "endpoints.json").read_text())["pids"]
        assert set(pids) == {"sim", "link", "obc-1", "obc-2", "obc-3"}
        for proc_name, pid in pids.items():
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[:-1]
            at = argv.index(b"--config")
            assert argv[at - 1].decode() == proc_name.split("-")[0]
            assert Path(argv[at + 1].decode()) == out / "config" / f"{proc_name}.json"
            assert argv[at + 2:] in ([], [b"--restart", b"0"]), argv
            if proc_name.startswith("obc-"):
                assert _heavy_libraries(pid) == [], proc_name
                assert _rss_kb(pid) < OBC_RSS_LIMIT_KB, proc_name
        if name == "paper-fig7-sixdof":  # the check sees them where they are: the sim's kernels
            assert _heavy_libraries(pids["sim"]) != []
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    assert_no_process_left(out)


def _sim_time(out: Path) -> float:
    truth = out / "truth.csv"
    if not truth.exists():
        return 0.0
    lines = truth.read_text().splitlines()
    try:
        return float(lines[-2].split(",")[0]) if len(lines) > 2 else 0.0
    except ValueError:
        return 0.0


def test_the_reference_names_every_field_and_the_readme_every_option() -> None:
    """docs/configs.md stays true: the format, each process kind and every field of the
    OBC's and the radio network's files; the README's `swarm configs` row lists its options."""
    assert f'"format": "{configfile.FORMAT}"' in DOC
    for kind in ("sim", "obc", "link"):
        assert f'"{kind}"' in DOC
    for cls in (ObcProcessConfig, NetworkConfig):
        for f in dataclasses.fields(cls):
            assert f"`{f.name}`" in DOC, (cls.__name__, f.name)
    for f in ("sensors", "wind"):  # the sim's typed sub-configurations
        assert f"`{f}`" in DOC
    parser = argparse.ArgumentParser()
    configs_command.add_arguments(parser)
    row = next(line for line in README.splitlines() if line.startswith("| `swarm configs "))
    options = {o for a in parser._actions for o in a.option_strings} - {"-h", "--help"}
    usage = row[:row.index("` |")]  # the first cell (its `\|` are not cell breaks)
    assert options == set(re.findall(r"--[a-z-]+", usage)), row
