"""Malformed scenario files, one per kind of error not already in tests/test_scenario.py: wrong
YAML types at each section, unknown airframe, bad ports, bad link section, bad signing key file,
non-finite and boolean numbers, files that are not YAML mappings. Each stops before anything
runs with one line naming the file, the field, the value and what is allowed (exit 2)."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from swarm import cli
from swarm.scenario import model as scenario
from swarm.scenario.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
BASE = {
    "name": "bad", "model": "unicycle", "duration": 10, "seed": 1,
    "agents": {"speed": 15.0, "k": 0.1, "rho": [0.2, 0.3, 0.4],
               "initial": [[0, 0, 0], [100, 0, 90], [0, 100, 180]]},
    "link": {},
}


def with_value(path: str, value: object) -> dict:
    data = copy.deepcopy(BASE)
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return data


# (field to set, value, field path named, words of the message)
BAD = [
    # a section of the wrong YAML type
    ("agents", [1, 2], "agents", "a mapping of keys to values"),
    ("sim", 5, "sim", "a mapping"),
    ("control", [1.0], "control", "a mapping"),
    ("link", "fast", "link", "a mapping"),
    ("ports", [14560], "ports", "a mapping"),
    ("supervision", "yes", "supervision", "a mapping"),
    ("signing", 3, "signing", "a mapping"),
    ("sensors", "noisy", "sensors", "a mapping"),
    ("sensors.imu", 0.1, "sensors.imu", "a mapping"),
    ("wind", [1, 0, 0], "wind", "a mapping"),
    ("autopilot", 1, "autopilot", "a mapping"),
    ("agents.range_schedule", 200, "agents.range_schedule", "a mapping"),
    # scalars of the wrong type
    ("name", 7, "name", "a non-empty string"),
    ("name", "", "name", "a non-empty string"),
    ("duration", True, "duration", "a number in (0, inf] s"),
    ("duration", float("inf"), "duration", "a number in (0, inf] s"),
    ("duration", float("nan"), "duration", "a number"),
    ("agents.speed", "15 m/s", "agents.speed", "a number in (0, 100] m/s"),
    ("agents.rho", [0.2, None, 0.4], "agents.rho[1]", "a number in [0.001, 1]"),
    ("sim.vision_ranging", "yes", "sim.vision_ranging", "true or false"),
    ("target", {"east": 0, "north": 0}, "target", "2 numbers"),
    # unknown airframe, other bad agent settings
    ("agents.airframe", "cessna172", "agents.airframe", "one of 'aerosonde', 'zagi'"),
    ("agents.altitude", -5, "agents.altitude", "[0, 10000] m"),
    # altitude layers: one per UAV (3 here), or {base, step} with every UAV in range
    ("agents.altitude", "high", "agents.altitude", "a list of one per UAV, or {base: B"),
    ("agents.altitude", [100, 110], "agents.altitude", "one altitude per UAV (3 numbers)"),
    ("agents.altitude", [100, -1, 120], "agents.altitude[1]", "a number in [0, 10000] m"),
    ("agents.altitude", [100, True, 120], "agents.altitude[1]", "a number in [0, 10000] m"),
    ("agents.altitude", {"base": 100}, "agents.altitude.step", "this required field"),
    ("agents.altitude", {"base": -1, "step": 10}, "agents.altitude.base",
     "a number in [0, 10000] m"),
    ("agents.altitude", {"base": 100, "step": "10 m"}, "agents.altitude.step", "a number"),
    ("agents.altitude", {"base": 100, "step": -60}, "agents.altitude",
     "UAV 3 would fly at -20 m"),
    ("agents.altitude", {"base": 9990, "step": 10}, "agents.altitude",
     "UAV 3 would fly at 10010 m"),
    ("agents.altitude", {"base": 100, "step": 10, "top": 200}, "agents.altitude.top",
     "unknown key"),
    ("agents.initial", [[0, 0, 400], [1, 1, 1], [2, 2, 2]], "agents.initial[0][2]",
     "a number in [-360, 360] deg (compass heading)"),
    # ports
    ("ports.sim", 0, "ports.sim", "an integer in [1, 65535]"),
    ("ports.sim", 70000, "ports.sim", "an integer in [1, 65535]"),
    ("ports.sim", "14560", "ports.sim", "an integer"),
    ("ports.obc_hil_base", 65534, "ports.obc_hil_base", "an integer in [1, 65532]"),
    ("ports.host", "", "ports.host", "a non-empty string"),
    # a port given explicitly that clashes with the ground-station ports 14541..14543
    ("ports.link_feed", 14543, "ports.link_feed",
     "a port clear of ports.obc_gcs_base + 1..3 = 14541..14543 with 3 UAVs; leave "
     "ports.link_feed out (the default layout fits any number of UAVs) or move it"),
    ("ports.obc_hil_base", 14538, "ports.obc_hil_base",
     "a base whose ports.obc_hil_base + 1..3 = 14539..14541 are clear of ports.obc_gcs_base"),
    ("ports.gcs_out", "localhost:14542", "ports.gcs_out",
     "it is in ports.obc_gcs_base + 1..3 = 14541..14543 with 3 UAVs"),
    ("ports.gcs_out", "127.0.0.1:0", "ports.gcs_out", "'host:port' with a port in 1..65535"),
    ("ports.gcs_out", 14550, "ports.gcs_out", "'host:port'"),
    ("ports.qgc", 14550, "ports.qgc", "unknown key"),
    # the link section
    ("link.api_mode", 3, "link.api_mode", "an integer in"),
    ("link.baud", "115200 bps", "link.baud", "an integer"),
    ("link.loss_probability", 1.5, "link.loss_probability", "a number in"),
    ("link.latency_s", -0.1, "link.latency_s", "a number in"),
    ("link.flow_control", 1, "link.flow_control", "true or false"),
    ("link.antenna", "dipole", "link.antenna", "unknown key"),
    ("link.positions", [0, 0, 2], "link.positions", "a mapping of node number"),
    ("link.positions", {9: [0, 0, 2]}, "link.positions.9", "a node number in [1, 4]"),
    ("link.positions", {4: [0, 0]}, "link.positions.4", "three numbers"),
    ("link.spike_rate_hz", 0.5, "link.spike_duration_s", None),  # allowed unless duration 0
    # signing (the key file itself: see the tests below)
    ("signing.key_file", 42, "signing.key_file", "a non-empty string"),
    ("signing.link_id", 300, "signing.link_id", "an integer in [0, 255]"),
    ("signing.passphrase", "x", "signing.passphrase", "unknown key"),
    # supervision, sensors, wind, autopilot
    ("supervision.hang_timeout", 0.1, "supervision.hang_timeout", "[0.5, 600] s"),
    ("supervision.restart", "always", "supervision.restart", "true or false"),
    ("sensors.ideal", "yes", "sensors.ideal", "true or false"),
    ("sensors.imu.gyro_noise_rps", -1.0, "sensors.imu.gyro_noise_rps", "[0, inf]"),
    ("sensors.gps.jamming", 1.0, "sensors.gps.jamming", "unknown key"),
    ("sensors.lidar", {}, "sensors.lidar", "unknown key"),
    ("wind.steady", [1.0, 2.0], "wind.steady", "exactly 3 numbers"),
    ("wind.steady", [60.0, 0.0, 0.0], "wind.steady[0]", "[-50, 50]"),
    ("wind.turbulence", "storm", "wind.turbulence", "one of"),
    ("autopilot.AP_RLL_KP", "high", "autopilot.AP_RLL_KP", "a number"),
    ("autopilot.AP_WARP", 9.0, "autopilot.AP_WARP", "unknown key"),
]


@pytest.mark.parametrize(("path", "value", "field", "words"),
                         [b for b in BAD if b[3] is not None],
                         ids=[f"{b[0]}={b[1]!r}"[:40] for b in BAD if b[3] is not None])
def test_bad_field_is_named_in_one_line(path: str, value: object, field: str,
                                        words: str) -> None:
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(with_value(path, value), "bad.yaml")
    text = str(info.value)
    assert info.value.path == field, text
    assert text.startswith(f"bad.yaml: {field}: ") and words in text and "\n" not in text


def test_a_spike_rate_needs_a_spike_duration() -> None:
    data = with_value("link.spike_rate_hz", 0.5)
    data["link"]["spike_duration_s"] = 0.0
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(data, "bad.yaml")
    assert info.value.path == "link.spike_duration_s"
    scenario.from_mapping(with_value("link.spike_rate_hz", 0.5))  # the default duration is 2 s


@pytest.mark.parametrize(("text", "field", "words"), [
    ("", "(top level)", "a mapping of keys to values"),
    ("- name: x\n- model: y\n", "(top level)", "a mapping"),
    ("just a line of text\n", "(top level)", "a mapping"),
    ("name: x\n\tmodel: unicycle\n", "line 2, column 1", "valid YAML"),
    ("name: [x\n", "line 2, column 1", "valid YAML"),
    ("name: x\nduration: .nan\n", "duration", "a number in (0, inf] s"),
    ("name: x\nduration: .inf\n", "duration", "a number in (0, inf] s"),
    ("name: x\nduration: 1e999\n", "duration", "a number in (0, inf] s"),
    ("name: x\nduration: !!python/object:os.system x\n", "line 2, column 11", "valid YAML"),
], ids=["empty", "list", "scalar", "tab", "unclosed", "nan", "inf", "overflow", "python-tag"])
def test_files_that_are_not_a_scenario_mapping(text: str, field: str, words: str) -> None:
    with pytest.raises(ConfigError) as info:
        scenario.loads(text, "bad.yaml")
    assert info.value.path == field and words in str(info.value)
    assert "\n" not in str(info.value)


def test_unreadable_files(tmp_path: Path) -> None:
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"name: \xff\xfe\x00x\n")
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    for path, words in ((binary, "a readable UTF-8 file"), (folder, "a readable UTF-8 file"),
                        (tmp_path / "missing.yaml", "an existing scenario file")):
        with pytest.raises(ConfigError) as info:
            scenario.load(path)
        assert words in str(info.value) and "\n" not in str(info.value)


def test_a_key_file_that_is_missing_or_a_directory(tmp_path: Path) -> None:
    for key in (tmp_path / "nope.key", tmp_path):
        with pytest.raises(ConfigError) as info:
            scenario.from_mapping(with_value("signing.key_file", str(key)), "bad.yaml")
        assert info.value.path == "signing.key_file"
        assert "a readable file holding the signing secret" in str(info.value)


def write(tmp: Path, data: dict) -> Path:
    path = tmp / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("content", [b"", b"\xff\xfe not text \x00"], ids=["empty", "binary"])
def test_swarm_run_with_an_unusable_key_file_stops_with_one_line(tmp_path: Path,
                                                                 content: bytes) -> None:
    """The file exists but holds no usable secret: the scenario is refused before anything
    starts, exit 2 with one line naming the field and the reason."""
    key = tmp_path / "swarm.key"
    key.write_bytes(content)
    data = with_value("signing.key_file", str(key))
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "run", str(write(tmp_path, data)),
                           "--out", str(out), "--quiet"], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "signing.key_file" in proc.stderr
    reason = "is empty" if not content else "cannot read the signing key"
    assert reason in proc.stderr
    assert not out.exists()


def test_the_cli_exits_2_before_anything_runs(tmp_path: Path, capsys) -> None:
    cases = [("agents.airframe", "cessna172"), ("ports.sim", 70000), ("link.api_mode", 3),
             ("signing.key_file", str(tmp_path / "none.key")), ("wind", [0, 0, 0])]
    for path, value in cases:
        out = tmp_path / "run"
        code = cli.main(["run", str(write(tmp_path, with_value(path, value))), "--out",
                         str(out), "--quiet"])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and path in err, err
        assert not out.exists()


def test_a_duplicated_key_is_an_error() -> None:
    text = yaml.safe_dump(BASE) + "duration: 20\n"
    try:
        scenario.loads(text, "bad.yaml")
    except ConfigError as exc:
        assert exc.path == "duration"
        return
    raise AssertionError("a duplicated key was accepted")


@pytest.mark.parametrize(("path", "value", "field", "words"), [
    # what the scenario's own range allows but the OBC's parameter table refuses
    ("agents.k", 3.0, "agents.k", "[0.0001, 2] 1/s (the OBC's PUR_K"),
    ("agents.rho", [0.2, 0.0005, 0.4], "agents.rho[1]", "[0.001, 1] (the OBC's PUR_RHO"),
])
def test_a_value_the_obc_would_refuse_is_refused_when_the_scenario_loads(
        path: str, value: object, field: str, words: str) -> None:
    from obc.paramdefs import param_specs

    spec = {s.name: s for s in param_specs("unicycle")}[words.split("OBC's ")[1]]
    assert not spec.lo <= (value if isinstance(value, float) else min(value)) <= spec.hi
    with pytest.raises(ConfigError) as info:
        scenario.from_mapping(with_value(path, value), "bad.yaml")
    text = str(info.value)
    assert info.value.path == field, text
    assert text.startswith(f"bad.yaml: {field}: ") and words in text and "\n" not in text


def test_swarm_run_exits_2_on_a_gain_the_obc_would_refuse(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    code = cli.main(["run", str(write(tmp_path, with_value("agents.k", 5.0))), "--out",
                     str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "agents.k" in err and "PUR_K" in err, err
    assert not out.exists()
