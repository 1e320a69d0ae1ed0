"""The out-of-tree law of examples/swarm-law-example, as a user would write, install and fly it.

Without installing: the law's field against Lawrence, Frew & Pisano's Cartesian form, its
feed-forward against a finite difference of the field along the motion, convergence onto the
standoff circle, and `swarm law check`'s verdict. Installed into this environment (and
uninstalled after): `swarm law list` names its entry point, the rig flies it, a ground station
tunes its radius live, and the run replays identically (marked slow).
"""

from __future__ import annotations

import importlib
import json
import math
import random
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from gcs_rig import SPEED_MPS, Rig, circle_scenario, gcs, param_events
from law_flight_util import fly

from obc import formation
from obc.laws.base import LawInputs, OwnState, TargetInfo
from swarm.laws import check as lawcheck
from swarm.runs.trajectory import read_truth

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "examples" / "swarm-law-example"
DIST = "swarm-law-example"
ENTRY_POINT = "lyapunov-standoff"
RHO = [0.5, 0.5, 0.5]  # the starts: the paper's equilibrium circle of these gains, d = 1
R0_M = formation.equilibrium(RHO, 1, SPEED_MPS, 0.2).radius_m  # 57.30 m
R1_M = 100.0  # the radius a ground station sets while it flies
T_SET_S, T_END_S = 20.0, 110.0  # sim time; realtime x10: 11 s of wall time


@pytest.fixture
def standoff(monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    monkeypatch.syspath_prepend(str(PACKAGE))
    return importlib.import_module("swarm_law_example.standoff")


def _defaults(law: object) -> dict[str, float]:
    return {s.name: s.default for s in law.params}  # type: ignore[attr-defined]


def test_the_field_is_lawrences_and_the_feed_forward_its_turn_along_the_motion(
        standoff: ModuleType) -> None:
    rng = random.Random(4)
    for _ in range(200):
        rd, r, theta = rng.uniform(30, 300), rng.uniform(2, 1500), rng.uniform(-math.pi, math.pi)
        x, y, chi, v = r * math.cos(theta), r * math.sin(theta), rng.uniform(0, 6.28), 15.0
        for s in (1.0, -1.0):
            # Lawrence et al.'s field (counter-clockwise; clockwise: the tangential part negated)
            scale = -v / (r * (r * r + rd * rd))
            vr = scale * (x * (r * r - rd * rd)), scale * (y * (r * r - rd * rd))
            vt = scale * (y * 2 * r * rd), scale * (-x * 2 * r * rd)
            field = math.atan2(vr[1] + s * vt[1], vr[0] + s * vt[0])
            _, error = standoff.course_rate(x, y, chi, v, rd, s, 0.0)
            assert math.remainder(chi + error - field, 2 * math.pi) == pytest.approx(0, abs=1e-9)

            # with k = 0 the command is d(chi_d)/dt along the ground velocity (central difference)
            h = 1e-4
            ahead = standoff.course_rate(x + v * h * math.cos(chi), y + v * h * math.sin(chi),
                                         chi, v, rd, s, 0.0)[1]
            behind = standoff.course_rate(x - v * h * math.cos(chi), y - v * h * math.sin(chi),
                                          chi, v, rd, s, 0.0)[1]
            omega, _ = standoff.course_rate(x, y, chi, v, rd, s, 0.0)
            assert omega == pytest.approx(math.remainder(ahead - behind, 2 * math.pi) / (2 * h),
                                          rel=1e-5, abs=1e-7)


@pytest.mark.parametrize(("clockwise", "sign"), [(0.0, 1.0), (1.0, -1.0)])
def test_every_start_converges_onto_the_standoff_circle(standoff: ModuleType, clockwise: float,
                                                        sign: float) -> None:
    law = standoff.LyapunovStandoff()
    params = _defaults(law) | {"EX_CW": clockwise}
    rng = np.random.default_rng(9)
    start = [(rng.uniform(-600, 600), rng.uniform(-600, 600), rng.uniform(0, 2 * np.pi))
             for _ in range(6)]
    centre = (30.0, -40.0)
    flight = fly(law, [params] * 6, start, centre, 300.0)
    rho = flight.rho_m(centre)
    assert rho[-100:] == pytest.approx(params["EX_RADIUS"], abs=1e-3)
    theta = np.unwrap(flight.theta_rad(centre), axis=0)
    rate = (theta[-1] - theta[-101]) / (flight.t_s[-1] - flight.t_s[-101])
    assert rate == pytest.approx(sign * SPEED_MPS / params["EX_RADIUS"], rel=1e-6)
    assert {m for step in flight.modes for m in step} == {"pursuit"}


def test_in_steady_wind_the_circle_stays_fixed_to_the_ground(standoff: ModuleType) -> None:
    """A course-rate unicycle in 5 m/s of wind (a third of its 15 m/s airspeed): the ground
    speed swings 10-20 m/s round the orbit, the circle does not move (the field's convergence
    needs only the direction of the ground velocity, and its feed-forward uses the speed)."""
    law = standoff.LyapunovStandoff()
    params = _defaults(law)
    airspeed, wind = 15.0, (3.0, -4.0)
    dt, every = 0.01, 10  # the law at 10 Hz, its command held between updates
    east, north, course, omega, state = 400.0, -250.0, 2.0, 0.0, law.initial_state(None)
    ranges = []
    for step in range(40000):
        cross = wind[1] * math.cos(course) - wind[0] * math.sin(course)
        along = wind[0] * math.cos(course) + wind[1] * math.sin(course)
        speed = along + math.sqrt(airspeed**2 - cross**2)  # ground speed along the course
        if step % every == 0:
            own = OwnState(east, north, 100.0, course, speed, omega)
            inputs = LawInputs(step * dt, 1, 1, own, TargetInfo(east_m=0.0, north_m=0.0), ())
            out, state = law.update(inputs, params, state)
            omega = out.course_rate_radps
        east += speed * math.cos(course) * dt
        north += speed * math.sin(course) * dt
        course += omega * dt
        ranges.append(math.hypot(east, north))
    last = np.array(ranges[-6000:])  # the last 60 s, more than one orbit
    assert np.abs(last - params["EX_RADIUS"]).max() < 0.5


def test_the_example_and_the_template_pass_the_conformance_checks(
        standoff: ModuleType, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    template = importlib.import_module("law_template")
    for law in (standoff.LyapunovStandoff(), template.TemplateLaw()):
        failed = [r for r in lawcheck.run(law) if not r.passed]
        assert failed == []


def _swarm(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


def _pip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pip", *args, "--disable-pip-version-check"],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_installed_it_is_listed_flown_tuned_live_and_replayed(tmp_path: Path) -> None:
    if _pip("show", DIST).returncode == 0:
        pytest.skip(f"{DIST} is installed already: this test installs and removes it itself")
    # a copy, so the build's egg-info and build/ stay out of the source tree
    src = shutil.copytree(PACKAGE, tmp_path / "src",
                          ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "build"))
    installed = _pip("install", "--no-deps", "-q", str(src))
    assert installed.returncode == 0, installed.stdout + installed.stderr
    try:
        listed = _swarm("law", "list")
        assert listed.returncode == 0, listed.stderr
        (line,) = [x for x in listed.stdout.splitlines() if x.split()[0] == ENTRY_POINT]
        assert "swarm_law_example.standoff:LyapunovStandoff" in line
        checked = _swarm("law", "check", ENTRY_POINT)
        assert checked.returncode == 0, checked.stdout
        _fly_tune_replay(tmp_path)
    finally:
        removed = _pip("uninstall", "-y", "-q", DIST)
        assert removed.returncode == 0, removed.stdout + removed.stderr
    assert ENTRY_POINT not in _swarm("law", "list").stdout


def _fly_tune_replay(tmp_path: Path) -> None:
    scn = circle_scenario(tmp_path, RHO, duration_s=T_END_S, name="standoff",
                          control={"law": ENTRY_POINT, "params": {"EX_RADIUS": round(R0_M, 3)}})
    rig = Rig(scn, tmp_path / "run", "--realtime", "--speed", "10")
    try:
        rig.wait_started()
        rig.wait_sim_time(T_SET_S)
        setting = gcs("set", str(rig.out), "EX_RADIUS", f"{R1_M:g}", "--uav", "all")
        assert setting.returncode == 0, setting.stdout + setting.stderr
        assert rig.stop(interrupt=False) == 0, rig.output
    finally:
        rig.stop()

    t_set = []
    for uav in (1, 2, 3):
        (change,) = [e for e in param_events(rig.out / "journal" / f"uav-{uav}.journal")
                     if e["event"] == "param"]
        assert (change["name"], change["via"]) == ("EX_RADIUS", "udp")
        assert (change["old"], change["new"]) == (pytest.approx(R0_M, abs=1e-3), R1_M)
        t_set.append(change["t"])
    traj = read_truth(rig.out / "truth.csv", 3)
    rho = np.hypot(traj.east_m, traj.north_m)  # the target is at the origin
    before = (traj.time_s > 5.0) & (traj.time_s < min(t_set))
    after = traj.time_s > T_END_S - 15.0
    # on the starting circle until the set (it starts there), on the new one at the end; the
    # OBCs steer by their GPS and dead-reckoning estimate: within 1.3 m either side in this run
    assert np.abs(rho[before] - R0_M).max() < 2.0
    assert np.abs(rho[after] - R1_M).max() < 2.0
    summary = json.loads((rig.out / "summary.json").read_text())
    assert summary["law"]["name"] == ENTRY_POINT
    # the report predicts from the radius in force at the end, and says it was tuned
    assert summary["analytic"]["radius_m"] == R1_M
    assert all(summary["tuned"][str(uav)]["EX_RADIUS"]["final"] == R1_M for uav in (1, 2, 3))

    replay = _swarm("replay", str(rig.out))
    assert replay.returncode == 0, replay.stdout + replay.stderr
