"""Altitude layers: ``agents.altitude`` per UAV (a list, or {base, step}) at every level, and the
closest approach of two UAVs in 3-D beside the planar one.

The bad spellings of the field are in tests/test_badinput_scenario.py.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from sitl_util import assert_no_process_left, scenario_copy, swarm

from groundstation import view
from groundstation.web.recording import Recording
from sim import sixdof as sd
from sim.airframe import load_airframe
from sim.atmosphere import isa_density
from sim.config import KIND as SIM_KIND
from sim.config import SimConfig
from sim.fleet import build_fleet
from sim.trim import trim
from swarm.flight import batch
from swarm.flight.simulate import simulate
from swarm.runs import recorded, rundir
from swarm.runs.closest import closest_approach, closest_columns
from swarm.runs.trajectory import read_truth, write_truth
from swarm.scenario import model as scenario
from swarm.scenario import wiring
from swarm.sweep import results
from swarm.sweep import rows as rows_mod
from swarm.sweep import spec as spec_mod
from wire import configfile

ROOT = Path(__file__).resolve().parents[1]
BASE = {
    "name": "layers", "model": "unicycle", "duration": 300, "seed": 1,
    "agents": {"speed": 15.0, "k": 0.2, "rho": [0.9, 0.8, 0.7],
               "initial": {"random": {"seed": 2, "half_width": 300}}},
}


def _scn(altitude: object = None, **top: object) -> scenario.Scenario:
    data = copy.deepcopy(BASE)
    if altitude is not None:
        data["agents"]["altitude"] = altitude
    data.update(top)
    return scenario.from_mapping(data, "layers.yaml")


# -- the scenario field ----------------------------------------------------------------------------

def test_one_number_a_list_or_layers_give_one_altitude_per_uav() -> None:
    assert _scn().agents.altitude_m == (100.0, 100.0, 100.0)
    assert _scn(120).agents.altitude_m == (120.0, 120.0, 120.0)
    assert _scn([100, 130, 115.5]).agents.altitude_m == (100.0, 130.0, 115.5)
    assert _scn({"base": 100, "step": 10}).agents.altitude_m == (100.0, 110.0, 120.0)
    assert _scn({"base": 150, "step": -25}).agents.altitude_m == (150.0, 125.0, 100.0)


@pytest.mark.parametrize(("given", "written"), [
    (120, 120.0), ([100, 130, 115.5], [100.0, 130.0, 115.5]),
    ({"base": 100, "step": 10}, [100.0, 110.0, 120.0])])
def test_the_resolved_scenario_says_the_altitudes_and_reads_back(given, written) -> None:
    scn = _scn(given)
    doc = scn.to_dict()
    assert doc["agents"]["altitude"] == written
    assert scenario.from_mapping(doc).agents == scn.agents


# -- every level: sim config, OBC config, autopilot design ----------------------------------------

def test_the_sim_and_each_obc_get_their_uavs_altitude() -> None:
    scn = _scn({"base": 100, "step": 10})
    cfg = wiring.sim_config(scn, lockstep=True)
    assert cfg.altitude_m == (100.0, 110.0, 120.0)
    assert SimConfig.from_dict(json.loads(json.dumps(configfile.to_data(cfg)))) == cfg
    assert [wiring.obc_config(scn, u, lockstep=True).cruise_alt_m for u in (1, 2, 3)] == [
        100.0, 110.0, 120.0]


def test_a_sim_config_written_with_one_altitude_still_reads() -> None:
    """A file of before the layers says `"altitude_m": 100.0`: every UAV at 100 m."""
    cfg = wiring.sim_config(_scn(), lockstep=True)
    doc = json.loads(configfile.dumps(SIM_KIND, cfg))
    doc["altitude_m"] = 100.0
    old = configfile.loads(json.dumps(doc), SIM_KIND, SimConfig, "sim.json")
    assert old == cfg and old.altitude_m == (100.0,) * 3
    doc["altitude_m"] = [100.0, 110.0]
    with pytest.raises(configfile.ConfigFileError) as info:
        configfile.loads(json.dumps(doc), SIM_KIND, SimConfig, "sim.json")
    assert info.value.field == "altitude_m" and "one entry per UAV (3)" in str(info.value)


@pytest.mark.parametrize("model", ["unicycle", "sixdof"])
def test_each_airframe_starts_at_its_altitude_in_its_own_air(model: str) -> None:
    scn = _scn({"base": 100, "step": 10}, model=model)
    cfg = wiring.sim_config(scn, lockstep=True)
    fleet = build_fleet(cfg, np.random.default_rng(0))
    np.testing.assert_array_equal(-fleet.state[:, sd.X_PD], [100.0, 110.0, 120.0])
    want = [isa_density(cfg.home_alt_m + h) for h in (100.0, 110.0, 120.0)]
    np.testing.assert_array_equal(fleet.params[:, sd.P_RHO], want)
    assert want[0] > want[1] > want[2]  # ISA: thinner air higher up
    if model == "sixdof":  # each trimmed in its own air: a higher angle of attack higher up
        zagi = load_airframe("zagi")
        for i, rho in enumerate(want):
            np.testing.assert_array_equal(fleet.controls[i], trim(zagi, 15.0, rho).controls)
        alpha = np.arctan2(fleet.state[:, sd.X_W], fleet.state[:, sd.X_U])
        assert alpha[0] < alpha[1] < alpha[2]


def test_one_autopilot_design_half_way_up_the_layers() -> None:
    """The gains of layers 90/100/110 m are those of one altitude of 100 m."""
    one = wiring.autopilot_defaults(_scn(100, model="sixdof"))
    layered = wiring.autopilot_defaults(_scn({"base": 90, "step": 10}, model="sixdof"))
    assert layered == one
    assert wiring.autopilot_defaults(_scn(120, model="sixdof")) != one


# -- the closest approach --------------------------------------------------------------------------

def _brute_force(t, e, n, h):
    """Every pair at every sample, by the definition (h None: in the plane)."""
    best = (math.inf, math.nan)
    for k, (i, j) in itertools.product(range(len(t)), itertools.combinations(range(e.shape[1]),
                                                                            2)):
        dz = 0.0 if h is None else h[k, i] - h[k, j]
        d = math.sqrt((e[k, i] - e[k, j]) ** 2 + (n[k, i] - n[k, j]) ** 2 + dz ** 2)
        if d < best[0]:
            best = (d, t[k] - t[0])
    return best


def test_closest_approach_in_the_plane_and_in_3d_is_the_definition() -> None:
    rng = np.random.default_rng(4)
    t = np.arange(40) * 0.2 + 3.0
    e, n = rng.uniform(-50, 50, (2, 40, 4))
    h = 100.0 + rng.uniform(0, 30, (40, 4))
    for alt in (None, h):
        m, s = closest_approach(t, e, n, alt)
        assert (float(m), float(s)) == pytest.approx(_brute_force(t, e, n, alt), rel=1e-12)


def test_constant_layers_give_the_hypotenuse_of_the_planar_approach() -> None:
    """Two UAVs at fixed altitudes dh apart: min_t sqrt(p(t)^2 + dh^2) = hypot(min_t p, dh)."""
    rng = np.random.default_rng(9)
    t = np.arange(100) * 0.2
    e, n = rng.uniform(-30, 30, (2, 100, 2))
    c = closest_columns(t, e, n, np.array([100.0, 110.0]))
    assert c["min_distance_3d_m"] == pytest.approx(math.hypot(c["min_distance_m"], 10.0))
    assert c["min_distance_3d_time_s"] == c["min_distance_time_s"]
    flat = closest_columns(t, e, n, np.array([100.0, 100.0]))
    assert flat["min_distance_3d_m"] == flat["min_distance_m"] == c["min_distance_m"]


def test_batched_runs_with_their_own_layers_equal_one_run_at_a_time() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(60) * 0.2
    e, n = rng.uniform(-40, 40, (2, 60, 5, 3))  # (T, runs, n)
    alt = 100.0 + 10.0 * rng.integers(0, 3, (5, 3))  # (runs, n): each run its own layers
    many = closest_columns(t, e, n, alt)
    for r in range(5):
        one = closest_columns(t, e[:, r], n[:, r], np.broadcast_to(alt[r], (60, 3)))
        for name, value in one.items():
            assert many[name][r] == value, (r, name)


# -- the unicycle level: simulate, summary, sweep row, ground stations -----------------------------

def test_simulate_flies_each_uav_at_its_layer_and_reports_both_approaches(tmp_path) -> None:
    scn = _scn({"base": 100, "step": 10})
    traj = simulate(scn)
    np.testing.assert_array_equal(traj.alt_m, np.broadcast_to([100.0, 110.0, 120.0],
                                                              traj.alt_m.shape))
    write_truth(tmp_path / rundir.TRUTH_FILE, traj)
    s = rundir.write_summary(tmp_path, scn, traj)
    m = json.loads((tmp_path / rundir.SUMMARY_FILE).read_text())["measured"]
    assert m == s["measured"]
    want_plane = _brute_force(traj.time_s, traj.east_m, traj.north_m, None)
    want_3d = _brute_force(traj.time_s, traj.east_m, traj.north_m, traj.alt_m)
    # truth.csv keeps 4 decimals of position: the file's figures are the recorded ones
    assert (m["min_distance_m"], m["min_distance_time_s"]) == pytest.approx(want_plane)
    assert (m["min_distance_3d_m"], m["min_distance_3d_time_s"]) == pytest.approx(want_3d)
    # never closer than the step, nor farther than the planar approach with the widest layers
    assert 10.0 <= m["min_distance_3d_m"] <= math.hypot(m["min_distance_m"], 20.0)
    assert m["min_distance_3d_m"] > m["min_distance_m"]
    # the planar formation is the one of a single altitude: layers do not move the ground tracks
    flat = simulate(_scn(100))
    np.testing.assert_array_equal(flat.east_m, traj.east_m)
    # the sweep's fast path gives the same row
    row = batch.rows([scn])[0]
    for name in ("min_distance_m", "min_distance_time_s", "min_distance_3d_m",
                 "min_distance_3d_time_s"):
        assert row[name] == pytest.approx(m[name], abs=1e-6), name

    # the ground stations show each UAV's altitude (the recorded run, as the web page plays it)
    rec = Recording(recorded.load(tmp_path, scn))
    doc = rec.frame(100.0)
    assert [u["alt_m"] for u in doc["uavs"]] == [100.0, 110.0, 120.0]
    lines = view.table(rec.state_at(rec.index_at(100.0)), 100.0)
    col = lines[0].split().index("alt_m")
    assert [float(line.split()[col]) for line in lines[1:]] == [100.0, 110.0, 120.0]


def test_one_altitude_gives_the_planar_figures_in_3d_too(tmp_path) -> None:
    scn = _scn(100)
    traj = simulate(scn, 120.0)
    s = rundir.write_summary(tmp_path, scn, traj)
    m = s["measured"]
    assert m["min_distance_3d_m"] == m["min_distance_m"]
    assert m["min_distance_3d_time_s"] == m["min_distance_time_s"]


# -- the 6-DOF rig ---------------------------------------------------------------------------------

@pytest.mark.slow
def test_sixdof_autopilots_hold_each_uavs_layer_in_the_rig(tmp_path) -> None:
    """3 Zagis at 100/110/120 m, 90 s through the OBCs' autopilots, formation flying: each
    within 3 m of its own layer after the first 30 s (a shared cruise altitude would have taken
    UAVs 2 and 3 down to 100 m by then: the altitude loop's time constant is a few s).

    The first 30 s are the starts' hard turns at the bank limit: UAV 1 sinks 11 m in its first
    one and climbs back by 25 s, as it does when all three fly at 100 m (measured: the same
    track within 0.02 m)."""
    path = scenario_copy(tmp_path, "paper-fig7-sixdof", **{"agents.altitude":
                                                           {"base": 100, "step": 10}})
    out = tmp_path / "run"
    proc = swarm("run", str(path), "--out", str(out), "--quiet", "--no-plots", "--duration", "90",
                 timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(out)
    traj = read_truth(out / rundir.TRUTH_FILE, 3)
    late = traj.time_s >= 30.0
    error = traj.alt_m[late] - np.array([100.0, 110.0, 120.0])
    print(f"altitude error after 30 s: max {np.abs(error).max(axis=0)} m, "
          f"mean {error.mean(axis=0)} m")
    assert np.abs(error).max() < 3.0
    m = json.loads((out / rundir.SUMMARY_FILE).read_text())["measured"]
    assert m["min_distance_3d_m"] >= m["min_distance_m"]
    dh = np.abs(traj.alt_m[:, :, None] - traj.alt_m[:, None, :])
    assert m["min_distance_3d_m"] >= dh[:, [0, 0, 1], [1, 2, 2]].min()


# -- sweeps recorded before the 3-D columns --------------------------------------------------------

def test_a_runs_csv_of_before_reads_and_is_upgraded_before_a_resume_appends(tmp_path) -> None:
    """sweeps/results/rig-sixdof-wind-loss was recorded without the 3-D columns: its rows read,
    as null there, and a resumed sweep rewrites the file with them before appending."""
    kept = ROOT / "sweeps" / "results" / "rig-sixdof-wind-loss"
    spec = spec_mod.load(kept / "sweep.yaml")
    path = tmp_path / "runs.csv"
    shutil.copy(kept / "runs.csv", path)
    cols = rows_mod.columns(spec.varied_paths)
    got = rows_mod.RowLog(path, cols).read()
    assert len(got) == 240 and all(r["min_distance_3d_m"] is None for r in got.values())
    old = next(csv.DictReader(io.StringIO((kept / "runs.csv").read_text(encoding="utf-8"))))
    assert got[old["run_id"]]["min_distance_m"] == json.loads(old["min_distance_m"])
    stats = results.cell_stats(spec, got)
    assert all(c["min_distance_3d_m"] is None and c["min_distance_m"] is not None
               for c in stats)
    log = rows_mod.RowLog(path, cols)
    log.read()
    fresh = dict(got[old["run_id"]], run_id="c99-00000", min_distance_3d_m=12.5,
                 min_distance_3d_time_s=4.0)
    log.append([fresh])
    assert path.read_text(encoding="utf-8").splitlines()[0] == ",".join(cols)
    again = rows_mod.RowLog(path, cols).read()
    assert len(again) == 241 and again["c99-00000"]["min_distance_3d_m"] == 12.5
    assert {k: v for k, v in again.items() if k != "c99-00000"} == got
