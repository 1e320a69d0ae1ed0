"""`swarm simulate` reproduces the paper's Table I and reports honestly when it does not settle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from swarm import cli
from swarm.flight.simulate import simulate
from swarm.runs.trajectory import read_truth
from swarm.scenario import model as scenario

ROOT = Path(__file__).resolve().parents[1]
# Daingade et al., ICC 2015, Table I: separations f12..f71 (deg) and radius (m).
TABLE1 = {
    "paper-table1-d3": (3, [110.09, 145.05, 166.02, 168.35, 162.52, 156.69, 171.26], 99.35),
    "paper-table1-d4": (4, [249.90, 214.95, 193.98, 191.65, 197.47, 203.30, 188.74], 91.92),
}


@pytest.mark.parametrize("name", sorted(TABLE1))
def test_simulate_matches_table1(tmp_path, capsys, name):
    out = tmp_path / "run"
    code = cli.main(["simulate", str(ROOT / "scenarios" / f"{name}.yaml"), "--out", str(out),
                     "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "analytic" in printed and "simulated" in printed and "error" in printed
    s = json.loads((out / "summary.json").read_text())
    d, seps, radius = TABLE1[name]
    assert s["scenario"] == name and s["model"] == "unicycle" and s["n"] == 7
    assert s["duration_s"] == 1500
    m = s["measured"]
    assert m["settled"] is True and m["d"] == d and s["analytic"]["d"] == d
    assert 0 < m["settling_time_s"] < 1500
    assert_allclose(m["separations_deg"], seps, atol=0.05)
    assert_allclose(m["radius_m"], [radius] * 7, atol=0.05)
    assert_allclose(s["analytic"]["radius_m"], radius, atol=0.01)
    assert s["gains"] == {"rho": [0.1, 0.2, 0.5, 0.6, 0.4, 0.3, 0.8], "k": 0.1,
                          "speed_mps": 15.0}
    for f in ("trajectory.png", "radius.png", "truth.csv", "scenario.yaml"):
        assert (out / f).stat().st_size > 0
    # The resolved scenario reloads to the same scenario, and truth.csv reads back.
    again = scenario.load(out / "scenario.yaml")
    assert again.agents == scenario.load(ROOT / "scenarios" / f"{name}.yaml").agents
    traj = read_truth(out / "truth.csv", 7)
    assert traj.time_s[-1] == pytest.approx(1500.0)


def test_limited_information_settles_with_d3():
    scn = scenario.load(ROOT / "scenarios" / "paper-fig5b-limited.yaml")
    from swarm.runs import report

    traj = simulate(scn)
    s = report.summary(scn.name, scn.model, traj, scn.target_en_m, list(scn.agents.rho),
                       scn.agents.k, scn.agents.speed_mps, scn.duration_s)
    assert s["measured"]["settled"] and s["measured"]["d"] == 3
    assert_allclose(s["measured"]["separations_deg"], s["analytic"]["separations_deg"],
                    atol=0.05)
    # Non-uniform: the blind agents (rho = 1) sit at different separations from the others.
    assert max(s["measured"]["separations_deg"]) - min(s["measured"]["separations_deg"]) > 50


def test_unsettled_run_says_so():
    # rho = [0.9 0.8 0.7], k = 0.2 from these starts bunches up and drifts away (NOTES.md).
    scn = scenario.from_mapping({
        "name": "fragile", "duration": 1500,
        "agents": {"speed": 15, "k": 0.2, "rho": [0.9, 0.8, 0.7],
                   "initial": {"random": {"seed": 1, "half_width": 300}}}})
    from swarm.runs import report

    traj = simulate(scn)
    s = report.summary(scn.name, scn.model, traj, scn.target_en_m, list(scn.agents.rho),
                       scn.agents.k, scn.agents.speed_mps, scn.duration_s)
    assert s["measured"]["settled"] is False
    assert s["measured"]["settling_time_s"] is None
    assert min(s["measured"]["radius_m"]) > 2 * 64.86  # far outside the predicted circle


def test_fig6_scenario_encircles_with_d1():
    scn = scenario.load(ROOT / "scenarios" / "paper-fig6-three.yaml")
    from swarm.runs import report

    traj = simulate(scn)
    s = report.summary(scn.name, scn.model, traj, scn.target_en_m, list(scn.agents.rho),
                       scn.agents.k, scn.agents.speed_mps, scn.duration_s)
    assert s["measured"]["settled"] and s["measured"]["d"] == 1
    assert_allclose(s["measured"]["radius_m"], [64.86] * 3, atol=0.05)
    assert_allclose(s["measured"]["separations_deg"], [127.23, 120.63, 112.15], atol=0.05)
