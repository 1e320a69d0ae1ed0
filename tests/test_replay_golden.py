"""The golden run, tests/golden/sixdof-3: replayed with the current OBC code it must be identical.

A failure here means the on-board code now does something else with the same inputs than when
the golden run was recorded; the message names the first divergence (sim time, channel,
message, field, recorded and replayed value). If the change is deliberate, re-record with
``python -m swarm.rig.golden record`` and commit tests/golden/ (see swarm/rig/golden.py).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from sitl_util import produced

from obc import journal
from obc.config import ObcConfig
from obc.journal import Channel, Kind
from swarm.rig import golden
from swarm.runs import replay
from swarm.scenario import model as scenario
from swarm.scenario import wiring
from wire import fastmav

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden" / golden.GOLDEN_NAME
N_UAVS = 3
FRAMES = 1500  # 30 s at the default IMU rate of 50 Hz


def test_golden_run_replays_identically() -> None:
    results = replay.replay_run(GOLDEN)
    assert [r.name for r in results] == [f"uav-{u}" for u in range(1, N_UAVS + 1)]
    for r in results:
        assert r.status == replay.IDENTICAL, r.line()
        assert r.complete and r.stopped is None and r.unverified == 0, r.line()
        assert r.frames == FRAMES
        assert r.first_frame_s == 0.0 and r.last_frame_s == pytest.approx(29.98)
        # each UAV heard its neighbours' broadcasts (2 Hz each, 2 neighbours, 30 s)
        assert r.inputs["radio"] >= 100 and r.inputs["sim"] == FRAMES
        assert r.outputs > FRAMES  # one actuator answer per frame, plus radio and telemetry


def test_golden_run_exercises_the_on_board_code() -> None:
    """What the golden inputs make the OBC do: a replay that compares nothing proves nothing."""
    for uav in range(1, N_UAVS + 1):
        j = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal")
        assert j.header["config"]["model"] == "sixdof"
        events = [json.loads(r.payload) for r in j.records if r.kind == Kind.EVENT]
        modes = [e["mode"] for e in events if e["event"] == "mode"]
        assert modes == (["blind"] if uav == 3 else ["pursuit"])  # UAV 3 cannot see the target
        inputs = [r for r in j.records if r.kind == Kind.INPUT and r.channel == Channel.SIM]
        ids = {fastmav.message_id(p) for r in inputs for p in fastmav.packets(r.payload)}
        assert {107, 113} <= ids  # HIL_SENSOR, HIL_GPS
        assert (149 in ids) == (uav != 3)  # LANDING_TARGET: the target's bearing
        outputs = {r.channel for r in j.records if r.kind == Kind.OUTPUT}
        assert outputs == {Channel.SIM, Channel.RADIO, Channel.GCS}


def test_golden_run_is_small_and_of_the_current_scenario_and_wiring() -> None:
    """Recorded from swarm.rig.golden's scenario, with the OBC configuration the current wiring
    gives it (parameter defaults, designed autopilot gains): when that changes, the golden
    run no longer is what a run does now, and must be re-recorded."""
    size = sum(p.stat().st_size for p in GOLDEN.rglob("*") if p.is_file())
    assert size < 3e6
    wanted = golden.golden_scenario()
    kept = scenario.load(GOLDEN / "scenario.yaml")
    for part in ("name", "model", "duration_s", "seed", "target_en_m", "agents", "wind"):
        assert getattr(kept, part) == getattr(wanted, part), \
            f"swarm.rig.golden's scenario changed ({part}): re-record"
    scn = wiring.with_designed_autopilot(wanted)
    for uav in range(1, N_UAVS + 1):
        header = journal.read(GOLDEN / "journal" / f"uav-{uav}.journal").header
        # Decoded, so that a field added since with its default (the control law) reads as
        # what the run flew.
        wired = ObcConfig.from_dict(json.loads(json.dumps(
            wiring.obc_config(scn, uav, lockstep=True).to_dict())))
        assert ObcConfig.from_dict(header["config"]) == wired, \
            f"UAV {uav}: OBC configuration changed: re-record"
        assert header["params"] == {} and header["format"] == journal.HEADER_FORMAT


def test_swarm_replay_command_on_the_golden_run() -> None:
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "replay", str(GOLDEN)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == N_UAVS and proc.stderr == ""
    for uav, line in enumerate(lines, start=1):
        assert line.startswith(f"uav-{uav}: identical: ")
        assert f"{FRAMES} frames, sim time 0.000-29.980 s" in line


@pytest.mark.slow
def test_re_recording_gives_the_golden_outputs(tmp_path: Path) -> None:
    """About 15 s: `python -m swarm.rig.golden record` into a temporary directory, with the current
    code, gives the committed golden run's outputs, events and ground truth exactly.

    This is whole-run determinism of the 6-DOF lockstep rig (sim, radio network, OBCs). The
    journals' input records are not compared: which frame a radio frame is read on may still
    differ by one between recordings (see tests/test_replay_e2e.py).
    """
    out = tmp_path / "golden"
    proc = subprocess.run([sys.executable, "-m", "swarm.rig.golden", "record", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / "truth.csv").read_bytes() == (GOLDEN / "truth.csv").read_bytes()
    for uav in range(1, N_UAVS + 1):
        name = f"uav-{uav}.journal"
        fresh, kept = journal.read(out / "journal" / name), journal.read(GOLDEN / "journal" / name)
        # The configuration decoded (fields added since read as their defaults); the rest of
        # the header as recorded.
        assert ObcConfig.from_dict(fresh.header["config"]) == \
            ObcConfig.from_dict(kept.header["config"])
        assert {k: v for k, v in fresh.header.items() if k != "config"} == \
            {k: v for k, v in kept.header.items() if k != "config"}
        assert produced(fresh) == produced(kept), f"UAV {uav}: outputs or events differ"
