"""Control laws as plug-ins in the rig: DCF flown by the OBC processes, a law that raises in
flight, and the scenario's control.law / control.params refused when wrong."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from obc import journal
from swarm.rig.freeports import free_udp_block
from swarm.scenario import model as scenario
from swarm.scenario.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
DCF = ROOT / "scenarios" / "dcf-fig6-three.yaml"
DCF_SIXDOF = ROOT / "scenarios" / "dcf-fig7-sixdof.yaml"
FIG6 = ROOT / "scenarios" / "paper-fig6-three.yaml"


def _with_free_ports(src: Path, dst: Path, **top: object) -> Path:
    """`src` with ports of its own (other tests fly at the same time) and `top` keys replaced."""
    scn = yaml.safe_load(src.read_text())
    scn.update(top)
    n = len(scn["agents"]["rho"])
    base = free_udp_block(2 * n + 8)
    scn["ports"] = {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                    "obc_gcs_base": base + 3 + n}
    dst.write_text(yaml.safe_dump(scn))
    return dst


def _swarm(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), str(ROOT)]))
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, env=env)


@pytest.mark.slow
@pytest.mark.parametrize(("scenario_file", "duration"), [(DCF, "400"), (DCF_SIXDOF, "600")],
                         ids=["unicycle", "sixdof"])
def test_dcf_flown_by_the_obcs_settles_into_its_predicted_formation(
        tmp_path: Path, scenario_file: Path, duration: str) -> None:
    """Three OBC processes flying DCF over the emulated radio (phases in TUNNEL payloads)
    settle on the circle and phases the law predicts, and the run replays identically: the
    kinematic airframe turning at the course rate, and the 6-DOF Zagi flying it as a bank
    through its autopilot (settled after 163 s, R 65.31 m, within 0.54 deg, measured)."""
    out = tmp_path / "dcf"
    path = _with_free_ports(scenario_file, tmp_path / scenario_file.name)
    proc = _swarm("run", str(path), "--lockstep", "--duration", duration, "--out",
                  str(out), "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["law"]["name"] == "dcf" and s["analytic"]["law"] == "dcf"
    assert s["analytic"]["radius_m"] == pytest.approx(64.86)
    m = s["measured"]
    assert m["settled"] and m["d"] == 1
    # the phases arrive up to a broadcast period late: the circle widens by a few tenths of a
    # metre (docs/model.md, DCF), the phases stay within 2 deg of sigma*
    assert max(abs(e) for e in m["radius_error_m"]) < 1.0
    assert max(m["separation_error_deg"]) < 2.0
    assert all(share["pursuit"] > 0.95 for share in m["mode_share"])
    replay = _swarm("replay", str(out))
    assert replay.returncode == 0, replay.stdout + replay.stderr


@pytest.mark.slow
def test_a_law_that_raises_holds_its_last_command_and_is_recorded(tmp_path: Path) -> None:
    """A user's law raising mid-flight does not stop its OBC: the UAV holds (mode hold), the
    error is journaled once, lands in events.json, and replay reproduces it."""
    path = _with_free_ports(FIG6, tmp_path / "raising.yaml",
                            control={"law": "raising_law:RaisingLaw"})
    out = tmp_path / "run"
    proc = _swarm("run", str(path), "--lockstep", "--duration", "80", "--out", str(out),
                  "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for uav in (1, 2, 3):
        jr = journal.read(out / "journal" / f"uav-{uav}.journal")
        events = [ev for _, ev in jr.events()]
        errors = [ev for ev in events if ev["event"] == "law-error"]
        assert len(errors) == 1 and errors[0]["t"] == pytest.approx(40.0, abs=1.0)
        assert "ZeroDivisionError: a bug at t = 4" in errors[0]["error"]
        last_mode = [ev for ev in events if ev["event"] == "mode"][-1]
        assert last_mode["mode"] == "hold" and last_mode["t"] == errors[0]["t"]
    logged = json.loads((out / "events.json").read_text())
    assert sorted(e["uav"] for e in logged if e["event"] == "law-error") == [1, 2, 3]
    replay = _swarm("replay", str(out))
    assert replay.returncode == 0, replay.stdout + replay.stderr


def _with_control(control: dict[str, object]) -> str:
    scn = yaml.safe_load(FIG6.read_text())
    scn["control"] = control
    return yaml.safe_dump(scn)


@pytest.mark.parametrize(("control", "field", "says"), [
    ({"law": "no-such-law"}, "control.law", "cyclic-pursuit, dcf"),
    ({"law": "dcf", "params": {"DCF_RADIUS": 5000}}, "control.params.DCF_RADIUS", "[1, 2000] m"),
    ({"law": "dcf", "params": {"PUR_RHO": 0.5}}, "control.params.PUR_RHO", "DCF_GAIN_K"),
    ({"law": "dcf", "params": {"DCF_NEI1_ID": [2, 3]}}, "control.params.DCF_NEI1_ID",
     "a list of 3"),
    ({"params": {"PUR_K": 3.0}}, "control.params.PUR_K", "[0.0001, 2] 1/s"),
])
def test_a_bad_law_or_parameter_is_refused_naming_the_field(control: dict[str, object],
                                                            field: str, says: str) -> None:
    with pytest.raises(ConfigError) as err:
        scenario.loads(_with_control(control), "bad.yaml")
    assert err.value.path == field and says in str(err.value)


def test_the_cli_exits_2_with_one_line_for_an_unknown_law(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(_with_control({"law": "no-such-law"}))
    proc = _swarm("configs", str(path), "--out", str(tmp_path / "cfg"), timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "control.law" in lines[0] and "'no-such-law'" in lines[0]
