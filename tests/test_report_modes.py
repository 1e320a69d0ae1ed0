"""Fallback-mode shares in the report, and what they and the analytic formation do to
"settled" (issue 16 items 1c, 1d)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from obc import formation
from obc.journal import Channel, JournalWriter, Kind
from swarm.runs import modes, report
from swarm.runs.trajectory import Trajectory

RHO = [0.1, 0.2, 0.5, 0.6, 0.4, 0.3, 0.8]  # the paper's Table I
V, K, D = 15.0, 0.1, 3
DURATION = 600.0


def _orbit(separations_rad, radius_m: float, duration_s: float = DURATION) -> Trajectory:
    """Agents rotating rigidly counter-clockwise on one circle around the origin."""
    t = np.arange(0.0, duration_s + 1e-9, 0.2)
    theta0 = np.concatenate([[0.0], np.cumsum(separations_rad)[:-1]])
    theta = theta0[None, :] + (V / radius_m) * t[:, None]
    east, north = radius_m * np.cos(theta), radius_m * np.sin(theta)
    course = np.degrees(-theta) % 360
    n = len(separations_rad)
    return Trajectory(t, east, north, np.full((len(t), n), 100.0), course,
                      np.full((len(t), n), V))


def _eq():
    return formation.equilibrium(RHO, D, V, K)


def _pursuit_after(t0: float = 1.0) -> modes.Timeline:
    return [(0.0, "init"), (t0, "pursuit")]


def test_shares_integrate_the_mode_timeline():
    tl = [(0.0, "init"), (1.0, "pursuit"), (101.0, "target-only"), (151.0, "pursuit")]
    share = modes.shares(tl, 0.0, 201.0)
    assert share == pytest.approx({"init": 1 / 201, "pursuit": 150 / 201,
                                   "target-only": 50 / 201}, abs=1e-6)
    assert modes.fallback(share) == pytest.approx(50 / 201, abs=1e-6)
    # a window sees only its own part
    assert modes.shares(tl, 120.0, 160.0) == pytest.approx({"target-only": 31 / 40,
                                                           "pursuit": 9 / 40}, abs=1e-6)


def test_an_equilibrium_run_in_pursuit_is_settled_with_zero_fallback():
    eq = _eq()
    s = report.summary("t", "unicycle", _orbit(eq.separations_rad, eq.radius_m), (0.0, 0.0),
                       RHO, K, V, DURATION, modes=[_pursuit_after()] * 7)
    m = s["measured"]
    assert m["settled"] and "unsettled_reason" not in m
    assert m["fallback_share"] == [0.0] * 7
    assert m["mode_share"][0]["pursuit"] == pytest.approx(1 - 1 / DURATION, abs=1e-6)
    assert "fallback %" in report.comparison_table(s)


def test_a_law_that_predicts_only_the_radius_gets_a_table_without_separations():
    eq = _eq()
    s = report.summary("t", "unicycle", _orbit(eq.separations_rad, eq.radius_m), (0.0, 0.0),
                       RHO, K, V, DURATION, modes=[_pursuit_after()] * 7)
    s["analytic"]["separations_deg"] = None  # what a law's Prediction(radius) gives
    del s["measured"]["separation_error_deg"]
    rows = {line.split()[0]: line.split()[1:] for line in
            report.comparison_table(s).splitlines()[2:5]}
    assert rows["analytic"] == [f"{eq.radius_m:.2f}"]
    assert len(rows["simulated"]) == 8 and abs(float(rows["error"][0])) < 1e-3


def test_a_uav_that_never_heard_its_neighbour_is_not_settled():
    eq = _eq()
    tl = [_pursuit_after()] * 7
    tl[4] = [(0.0, "init"), (1.0, "target-only")]  # UAV 5, from t = 1 s to the end
    s = report.summary("t", "unicycle", _orbit(eq.separations_rad, eq.radius_m), (0.0, 0.0),
                       RHO, K, V, DURATION, modes=tl)
    m = s["measured"]
    assert m["settled"] is False and m["settling_time_s"] is None
    assert "UAV 5 in target-only 100 %" in m["unsettled_reason"]
    assert m["fallback_share"][4] == pytest.approx(1 - 1 / DURATION, abs=1e-6)
    table = report.comparison_table(s)
    assert "settled: NO" in table and "99.8" in table.splitlines()[-1]


def test_blind_by_design_is_the_limited_information_formation_but_target_only_is_not():
    rho = [0.1, 1.0, 0.5, 0.6, 1.0, 0.3, 1.0]  # Fig. 5(b): agents 2, 5, 7 blind
    sees = (True, False, True, True, False, True, False)
    eq = formation.equilibrium(rho, D, V, K)
    traj = _orbit(eq.separations_rad, eq.radius_m)
    tl = [_pursuit_after() if s else [(0.0, "init"), (1.0, "blind")] for s in sees]
    m = report.summary("t", "unicycle", traj, (0.0, 0.0), rho, K, V, DURATION, modes=tl,
                       sees_target=sees)["measured"]
    assert m["settled"], m.get("unsettled_reason")
    assert m["fallback_share"][1] == pytest.approx(1 - 1 / DURATION, abs=1e-6)
    tl[1] = [(0.0, "init"), (1.0, "blind"), (580.0, "hold")]
    m = report.summary("t", "unicycle", traj, (0.0, 0.0), rho, K, V, DURATION, modes=tl,
                       sees_target=sees)["measured"]
    assert not m["settled"] and "UAV 2 in hold" in m["unsettled_reason"]
    # a UAV that should see the target but is blind is a fallback too
    tl = [_pursuit_after()] * 7
    tl[0] = [(0.0, "init"), (1.0, "blind")]
    m = report.summary("t", "unicycle", traj, (0.0, 0.0), rho, K, V, DURATION, modes=tl,
                       sees_target=(True,) * 7)["measured"]
    assert not m["settled"] and "UAV 1 in blind" in m["unsettled_reason"]


def test_a_steady_formation_off_the_analytic_one_is_not_settled():
    # the case: a rigid polygon on the target-only orbit, V / (k pi / 2) = 95.5 m,
    # d = 3 but separations unlike the analytic ones
    eq = _eq()
    seps = np.full(7, 3 * 2 * math.pi / 7)
    radius = V / (K * math.pi / 2)
    m = report.summary("t", "unicycle", _orbit(seps, radius), (0.0, 0.0), RHO, K, V, DURATION,
                       modes=[_pursuit_after()] * 7)["measured"]
    assert m["d"] == 3
    assert m["settled"] is False
    assert "off the analytic" in m["unsettled_reason"]
    assert max(m["separation_error_deg"]) > 2.0
    assert radius != pytest.approx(eq.radius_m, rel=0.02)


def test_mode_timelines_come_from_the_journals_with_restarts(tmp_path: Path):
    folder = tmp_path / "journal"
    folder.mkdir()

    def write(name: str, t0_us: int, events: list[tuple[int, str]]) -> None:
        w = JournalWriter(folder / name, {"format": 1})
        w.add(Kind.INPUT, Channel.SIM, t0_us, b"x")
        for t_us, mode in events:
            w.event(t_us, {"t": t_us * 1e-6, "event": "mode", "mode": mode, "previous": "?"})
        w.flush()
        w.close()

    write("uav-1.journal", 0, [(1_000_000, "pursuit")])
    write("uav-2.journal", 0, [(1_000_000, "pursuit"), (50_000_000, "target-only")])
    write("uav-2.r1.journal", 60_000_000, [(61_000_000, "pursuit")])
    tl = modes.from_journals(tmp_path, 2)
    assert tl is not None
    assert tl[1] == [(0.0, "init"), (1.0, "pursuit"), (50.0, "target-only"), (60.0, "init"),
                     (61.0, "pursuit")]
    share = modes.shares(tl[1], 0.0, 100.0)
    assert share == pytest.approx({"init": 0.02, "pursuit": 0.88, "target-only": 0.10})
    assert modes.from_journals(tmp_path, 3) is None  # UAV 3 has no journal: unknown
