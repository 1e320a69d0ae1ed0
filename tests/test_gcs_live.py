"""Live tuning of a swarm running in real time (x10): one UAV's gain, then a new formation.

A 4-UAV unicycle swarm (V = 15 m/s, k = 0.2, rho = 0.5 each) starts on its equilibrium
circle. `swarm gcs set --uav 3 PUR_RHO 0.3` must move it to the paper's equilibrium of the new
gains; `swarm gcs formation 60,110,80,110` must then reshape it to those separations while the
radius stays within 2 %. With k = 0.2 a change settles to ~1 deg in about 80 s of sim time
(an independent unicycle integration of this case: 0.7 deg after 70 s), so 250 s of sim time
(about 30 s of wall time) cover both. Marked slow.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from gcs_rig import SPEED_MPS, K, Rig, circle_scenario, gcs, param_events

from obc import formation
from swarm.runs.trajectory import read_truth

pytestmark = pytest.mark.slow

RHO0 = [0.5, 0.5, 0.5, 0.5]
RHO3 = 0.3
REQUESTED = [60.0, 110.0, 80.0, 110.0]
T_SET = 15.0  # s of sim time
SETTLE_S = 100.0
T_END = 250.0
SEP_TOL_DEG = 2.0


def window(traj: object, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean separations (deg) and per-agent radii (m) over sim time [t0, t1]."""
    sel = (traj.time_s >= t0) & (traj.time_s <= t1)  # type: ignore[attr-defined]
    m = formation.measure(traj.east_m[sel], traj.north_m[sel], (0.0, 0.0))  # type: ignore[attr-defined]
    seps = np.degrees(np.angle(np.mean(np.exp(1j * m.separations_rad), axis=0))) % 360.0
    return seps, m.radii_m.mean(axis=0)


def test_set_one_gain_then_reshape_keeping_the_radius(tmp_path: Path) -> None:
    scn = circle_scenario(tmp_path, RHO0, duration_s=T_END, name="gcs-live")
    rig = Rig(scn, tmp_path / "run", "--realtime", "--speed", "10")
    run = str(rig.out)
    try:
        rig.wait_started()
        rig.wait_sim_time(T_SET)
        setting = gcs("set", run, "--uav", "3", "PUR_RHO", str(RHO3))
        assert setting.returncode == 0, setting.stderr
        assert setting.stdout.strip() == f"UAV 3: PUR_RHO = {RHO3:g} confirmed"
        t_set = rig.sim_time()
        rig.wait_sim_time(t_set + SETTLE_S)
        reshaping = gcs("formation", run, ",".join(f"{f:g}" for f in REQUESTED))
        assert reshaping.returncode == 0, reshaping.stderr
        assert "every UAV confirmed its new PUR_RHO" in reshaping.stdout
        assert "requested" in reshaping.stdout and "predicted" in reshaping.stdout \
            and "measured" in reshaping.stdout
        assert rig.stop(interrupt=False) == 0, rig.output
    finally:
        rig.stop()

    # the UAV confirmed, and its journal has the change (the others' do not)
    journals = {i: param_events(rig.out / "journal" / f"uav-{i}.journal") for i in range(1, 5)}
    changes = {i: [e for e in ev if e["event"] == "param"] for i, ev in journals.items()}
    first3 = changes[3][0]
    assert (first3["name"], first3["old"], first3["via"]) == ("PUR_RHO", 0.5, "udp")
    assert first3["new"] == pytest.approx(RHO3)
    t_set = first3["t"]
    t_form = min(ev[-1]["t"] for ev in changes.values())
    assert all(len(changes[i]) == 1 for i in (1, 2, 4)) and len(changes[3]) == 2
    assert t_form > t_set + SETTLE_S - 5

    traj = read_truth(rig.out / "truth.csv", 4)
    # 1. after the set: the paper's equilibrium of the new gains
    rho1 = list(RHO0)
    rho1[2] = RHO3
    eq1 = formation.equilibrium(rho1, 1, SPEED_MPS, K)
    seps1, radii1 = window(traj, t_form - 10, t_form)
    assert seps1 == pytest.approx(eq1.separations_deg, abs=SEP_TOL_DEG)
    assert radii1 == pytest.approx([eq1.radius_m] * 4, rel=0.01)

    # 2. after `formation`: the requested separations, the radius kept within 2 %
    seps2, radii2 = window(traj, T_END - 10, T_END)
    assert seps2 == pytest.approx(REQUESTED, abs=SEP_TOL_DEG)
    assert abs(radii2.mean() - radii1.mean()) < 0.02 * radii1.mean()
    # the gains pushed are the inverse design at that radius and k (obc.formation)
    design = formation.design([math.radians(f) for f in REQUESTED], speed_mps=SPEED_MPS,
                              radius_m=eq1.radius_m, k=K)
    final_rho = [ev[-1]["new"] for _, ev in sorted(changes.items())]
    assert final_rho == pytest.approx(list(design.rho), rel=1e-6)

    # the run's report shows the tuned gains and predicts from them
    summary = json.loads((rig.out / "summary.json").read_text())
    assert summary["tuned"]["3"]["PUR_RHO"]["scenario"] == 0.5
    assert summary["tuned"]["3"]["PUR_RHO"]["final"] == pytest.approx(design.rho[2], rel=1e-6)
    assert summary["gains"]["rho"] == pytest.approx(list(design.rho), rel=1e-6)
    assert summary["analytic"]["separations_deg"] == pytest.approx(REQUESTED, abs=0.01)
