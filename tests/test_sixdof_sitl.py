"""The paper's 6-DOF check in the rig: Zagi flying wings, PID autopilots, lockstep SITL.

Daingade et al. fly the pursuit law on a 6-DOF MAV through a successive-loop-closure autopilot
(Sec. IV) and find the radius of the unicycle analysis; here each airframe is integrated by the
sim process and flown by its own OBC process through HIL_SENSOR / HIL_ACTUATOR_CONTROLS.
"""

from __future__ import annotations

import json

import pytest
from numpy.testing import assert_allclose
from sitl_util import assert_no_process_left, scenario_copy, swarm

from obc import formation

pytestmark = pytest.mark.slow

FIG6 = formation.equilibrium([0.9, 0.8, 0.7], 1, 15.0, 0.2)  # analytic: d = 1, R = 64.86 m
TABLE1_D3 = formation.equilibrium([0.1, 0.2, 0.5, 0.6, 0.4, 0.3, 0.8], 3, 15.0, 0.1)


def _run(tmp_path, name, duration, **changes):
    scn = scenario_copy(tmp_path, name, **changes)
    out = tmp_path / "run"
    proc = swarm("run", str(scn), "--out", str(out), "--quiet", "--no-plots", "--duration",
                 str(duration), timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert_no_process_left(out)
    s = json.loads((out / "summary.json").read_text())
    m = s["measured"]
    print(f"{name} {changes or ''}: d = {m['d']}, separations {m['separations_deg']} deg, "
          f"radius {m['radius_m']} m (std {m['radius_std_m']}), settled after "
          f"{m['settling_time_s']} s, RTF {s['sim']['rtf']:.1f}x")
    return s


def test_three_vehicle_case_settles_on_the_analytic_circle(tmp_path):
    s = _run(tmp_path, "paper-fig7-sixdof", 500)  # it settles after 100 s
    m = s["measured"]
    assert s["model"] == "sixdof" and m["settled"] and m["d"] == 1
    assert_allclose(m["radius_m"], [FIG6.radius_m] * 3, rtol=0.02)
    assert_allclose(m["separations_deg"], FIG6.separations_deg, atol=2.0)


def test_seven_vehicle_table1_case_settles(tmp_path):
    s = _run(tmp_path, "paper-table1-sixdof", 900)  # it settles after 713 s
    m = s["measured"]
    assert m["settled"] and m["d"] == 3
    assert_allclose(m["radius_m"], [TABLE1_D3.radius_m] * 7, rtol=0.02)
    assert_allclose(m["separations_deg"], TABLE1_D3.separations_deg, atol=2.0)


def test_formation_holds_in_light_turbulence(tmp_path):
    s = _run(tmp_path, "paper-fig7-sixdof", 1500, **{"wind.turbulence": "low_light"})
    m = s["measured"]
    print(f"light turbulence: separations {m['separations_deg']} deg, radius {m['radius_m']} m, "
          f"std {m['radius_std_m']} m / {m['separation_std_deg']} deg, "
          f"settled {m['settled']} after {m['settling_time_s']} s")
    # Dryden low-altitude light gusts are 1.06 m/s (7 % of the airspeed) correlated over
    # L / V = 13 s: the ground track wanders by metres between corrections, so the formation
    # breathes (std 5-7 m and 8-9 deg over the summary's window, measured) around the paper's
    # equilibrium, which its means keep, and it never loses its winding.
    assert m["d"] == 1
    assert_allclose(m["radius_m"], [FIG6.radius_m] * 3, rtol=0.06)
    assert_allclose(m["separations_deg"], FIG6.separations_deg, atol=5.0)
    assert max(m["radius_std_m"]) < 0.15 * FIG6.radius_m
    assert max(m["separation_std_deg"]) < 15.0


def test_compare_writes_a_table_two(tmp_path):
    scn = scenario_copy(tmp_path, "paper-fig6-three")
    out = tmp_path / "cmp"
    proc = swarm("compare", str(scn), "--out", str(out), "--duration", "300", timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "compare.json").read_text())
    models = [r["model"] for r in doc["rows"]]
    assert models[0].startswith("analytic (d = 1)")
    assert {"point-mass model (in process)", "unicycle, multi-process rig",
            "6-DOF + autopilot, multi-process rig"} <= set(models)
    for r in doc["rows"][1:]:
        if r["d"] == 1:
            assert r["radius_m"] == pytest.approx(FIG6.radius_m, rel=0.05)
    assert (out / "radius_compare.png").stat().st_size > 10_000
    assert "| model | d |" in (out / "compare.md").read_text()
    for sub in ("unicycle-rig", "sixdof-rig"):
        assert_no_process_left(out / sub)
