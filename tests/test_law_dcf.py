"""Paparazzi's distributed circular formation (obc.laws.dcf) held to the paper's own claims.

Garcia de Marina, Sun, Bronz & Hattenberger, "Circular formation control of fixed-wing UAVs with
constant speeds" (IROS 2017): with every UAV on the guiding vector field of its circle, the
formation settles on the radius r with the desired phase differences and a common angular rate
V / r; near it the phase errors decay as e_dot = -(k V / r^2) B^T B e; with every link lost each
UAV flies its circle, and the tracked radius never leaves r +- k m pi. Flown here by unicycles at
V = 15 m/s (tests/law_flight_util.py) with the law updated at its rate, as the OBC runs it.
"""

from __future__ import annotations

import ast
import math
import random
import time
from pathlib import Path

import numpy as np
import pytest
from law_flight_util import fly

from obc.laws import dcf, gvf
from obc.laws.base import Law, LawContext, LawInputs, Neighbour, OwnState, TargetInfo
from obc.laws.ops import SCALAR, array_ops
from obc.params import PARAM_ID_MAX_LEN
from wire.modes import CUSTOM_MODE, HOLD, PURSUIT, TARGET_ONLY

LAW = dcf.DistributedCircularFormation()
DEFAULTS = {spec.name: spec.default for spec in LAW.params}
V = 15.0
R = DEFAULTS["DCF_RADIUS"]
K = DEFAULTS["DCF_GAIN_K"]
CENTRE = (200.0, -300.0)


def _params(**values: float) -> dict[str, float]:
    return DEFAULTS | values


def _table(base: dict[str, float], links: dict[int, float]) -> dict[str, float]:
    """`base` with the neighbour table {sysid: sigma* deg}."""
    p = dict(base)
    for slot, (j, sigma) in enumerate(links.items(), start=1):
        p[dcf.neighbour_id_param(slot)] = float(j)
        p[dcf.neighbour_sigma_param(slot)] = sigma
    return p


def _chain(sigma12: float, sigma23: float, **values: float) -> list[dict[str, float]]:
    """1 - 2 - 3, each link set at both ends (Paparazzi's dcfInitTables: +z* and -z*)."""
    base = _params(**values)
    return [_table(base, {2: sigma12}), _table(base, {1: -sigma12, 3: sigma23}),
            _table(base, {2: -sigma23})]


def _wrap(angle_rad: np.ndarray | float) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(angle_rad)))


def _on_circle(thetas: list[float], s: float, radius: float = R
               ) -> list[tuple[float, float, float]]:
    """UAVs on the circle at these phases, flying its tangent in direction s."""
    return [(CENTRE[0] + radius * math.cos(t), CENTRE[1] + radius * math.sin(t),
             t - s * math.pi / 2) for t in thetas]


def _inputs(own: OwnState, neighbours: tuple[Neighbour, ...] = (), sysid: int = 1,
            target: TargetInfo | None = None, time_s: float = 0.0) -> LawInputs:
    target = TargetInfo(east_m=CENTRE[0], north_m=CENTRE[1]) if target is None else target
    return LawInputs(time_s, sysid, 5, own, target, neighbours)


def _heard(sysid: int, phase: float | None, age_s: float = 0.1) -> Neighbour:
    return Neighbour(sysid, 0.0, 0.0, 100.0, 0.0, 0.0, age_s,
                     None if phase is None else (phase,), None if phase is None else age_s)


# -- (1) the guiding vector field alone --------------------------------------------------------

def test_on_the_circle_the_field_turns_at_the_ground_speed_over_the_radius() -> None:
    """The feed-forward term alone: on the circle, along its tangent, omega = -s V_g / r for any
    ground speed (so steady wind enters through the measured velocity)."""
    for s in (1.0, -1.0):
        for theta in (0.3, 2.0, -2.5):
            for speed in (9.0, 15.0, 21.0):
                dx, dy = R * math.cos(theta), R * math.sin(theta)
                omega = gvf.circle_course_rate(SCALAR, dx, dy, theta - s * math.pi / 2, speed,
                                               R, s, 1.0, 1.0)
                assert omega == pytest.approx(-s * speed / R, rel=1e-12)


@pytest.mark.parametrize("s", [1.0, -1.0])
@pytest.mark.parametrize(("rho0", "course_off"), [(15.0, 0.0), (50.0, 2.5), (400.0, 1.0),
                                                  (900.0, -2.0)])
def test_the_field_alone_converges_to_the_circle_in_the_direction_s(
        s: float, rho0: float, course_off: float) -> None:
    start = [(CENTRE[0] + rho0 * math.cos(1.0), CENTRE[1] + rho0 * math.sin(1.0), course_off)]
    flight = fly(LAW, [_params(GVF_S=s)], start, CENTRE, 150.0)
    assert {m for (m,) in flight.modes} == {TARGET_ONLY}
    last = flight.t_s > 130.0
    rho = flight.rho_m(CENTRE)[last, 0]
    assert np.abs(rho - R).max() < 0.05
    theta = np.unwrap(flight.theta_rad(CENTRE)[last, 0])
    rate = np.polyfit(flight.t_s[last], theta, 1)[0]
    assert rate == pytest.approx(-s * V / R, rel=1e-3)  # clockwise for s = +1


# -- (2) the equilibrium -----------------------------------------------------------------------

@pytest.mark.parametrize("s", [1.0, -1.0])
@pytest.mark.parametrize("seed", [1, 2])
def test_a_chain_settles_on_the_radius_with_the_desired_phases(s: float, seed: int) -> None:
    """From random starts: radius r, theta_i - theta_j = s sigma*_ij on each link, every UAV at
    the angular rate -s V / r, and the formation law.predicted() says."""
    sigma12, sigma23 = 100.0, -140.0
    params = _chain(sigma12, sigma23, GVF_S=s)
    rng = random.Random(seed)
    start = []
    for _ in range(3):
        rho, bearing = rng.uniform(40.0, 250.0), rng.uniform(-math.pi, math.pi)
        start.append((CENTRE[0] + rho * math.cos(bearing), CENTRE[1] + rho * math.sin(bearing),
                      rng.uniform(-math.pi, math.pi)))
    flight = fly(LAW, params, start, CENTRE, 600.0)
    last = flight.t_s > 550.0
    assert all(modes == (PURSUIT,) * 3 for modes in flight.modes[1:])  # heard from update 2
    assert np.abs(flight.rho_m(CENTRE)[last] - R).max() < 0.05
    theta = flight.theta_rad(CENTRE)[last]
    for (i, j), sigma in (((0, 1), sigma12), ((1, 2), sigma23)):
        err = _wrap(theta[:, i] - theta[:, j] - s * math.radians(sigma))
        assert np.degrees(np.abs(err)).max() < 0.05
    for i in range(3):
        rate = np.polyfit(flight.t_s[last], np.unwrap(theta[:, i]), 1)[0]
        assert rate == pytest.approx(-s * V / R, rel=1e-3)
    predicted = LAW.predicted(3, params)
    assert predicted is not None and predicted.radius_m == R
    measured = np.degrees(np.mod(np.roll(theta[-1], -1) - theta[-1], 2 * math.pi))
    assert _wrap(np.radians(measured - np.array(predicted.separations_deg))) == \
        pytest.approx(np.zeros(3), abs=1e-3)


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_a_ring_from_ring_params_settles_on_the_separations_asked_for(s: float) -> None:
    """Separations given CCW from UAV i to i + 1, as the summary's table reads them."""
    separations = [90.0, 120.0, 150.0]
    params = dcf.ring_params(3, separations, {"GVF_S": s})
    assert LAW.predicted(3, params).separations_deg == pytest.approx(separations)
    wanted = np.radians(np.cumsum([0.0] + separations[:-1]))
    rng = np.random.default_rng(3)
    start = _on_circle(list(wanted + rng.uniform(-0.4, 0.4, 3)), s, radius=120.0)
    flight = fly(LAW, params, start, CENTRE, 400.0)
    theta = flight.theta_rad(CENTRE)[-1]
    measured = np.degrees(np.mod(np.roll(theta, -1) - theta, 2 * math.pi))
    assert measured == pytest.approx(separations, abs=0.05)
    assert flight.rho_m(CENTRE)[-1] == pytest.approx([R] * 3, abs=0.05)


def test_phases_heard_one_update_late_widen_the_circle_by_k_v_tau_links_over_n_r() -> None:
    """A phase heard tau late lags by V tau / r, so each link adds k V tau / r to u_i; the UAVs
    share one radius at the equilibrium, r + k V tau L / (n r) with L the links counted at both
    ends (the chain: L = 4)."""
    params = _chain(60.0, 60.0)
    flight = fly(LAW, params, _on_circle([0.0, -1.0, -2.0], 1.0), CENTRE, 400.0, delayed=True)
    tau = 1.0 / DEFAULTS["DCF_RATE_HZ"]
    shift = K * V * tau * 4 / (3 * R)
    assert flight.rho_m(CENTRE)[-1] == pytest.approx([R + shift] * 3, rel=1e-4, abs=0.01 * shift)


# -- (3) the exponential convergence of the phase errors ---------------------------------------

@pytest.mark.parametrize(("n", "ring", "gain", "mode", "lambda_min"), [
    (3, False, 10.0, [1.0, 0.0, -1.0], 1.0),  # chain 1-2-3: B^T B = [[2, -1], [-1, 2]]
    (4, True, 5.0, [1.0, 0.0, -1.0, 0.0], 2.0),  # ring of 4: Laplacian spectrum 0, 2, 2, 4
])
def test_the_phase_errors_decay_at_the_rate_of_the_linearised_dynamics(
        n: int, ring: bool, gain: float, mode: list[float], lambda_min: float) -> None:
    """Perturbed along the slowest mode, |e| decays as exp(-k V lambda_min t / r^2)."""
    separation = 360.0 / n if ring else 60.0
    edges = [(i, i % n + 1) for i in range(1, n + 1 if ring else n)]
    links: dict[int, dict[int, float]] = {i: {} for i in range(1, n + 1)}
    for i, j in edges:  # theta_i - theta_j = s sigma*_ij: UAV j leads i by `separation`
        links[i][j], links[j][i] = separation, -separation
    base = _params(DCF_GAIN_K=gain)
    params = [_table(base, links[i]) for i in range(1, n + 1)]
    s = 1.0
    delta = math.radians(8.0)
    theta0 = [-s * math.radians(separation) * i + delta * m for i, m in enumerate(mode)]
    flight = fly(LAW, params, _on_circle(theta0, s), CENTRE, 100.0)
    theta = flight.theta_rad(CENTRE)
    err = np.stack([_wrap(theta[:, i - 1] - theta[:, j - 1] - s * math.radians(separation))
                    for i, j in edges], axis=1)
    window = (flight.t_s > 15.0) & (flight.t_s < 90.0)
    rate = -np.polyfit(flight.t_s[window], np.log(np.linalg.norm(err[window], axis=1)), 1)[0]
    expected = gain * V * lambda_min / R**2
    assert rate == pytest.approx(expected, rel=0.15)


# -- (4) confinement -----------------------------------------------------------------------------

@pytest.mark.parametrize("loss", ["silent", "stale"])
def test_with_every_link_lost_each_uav_flies_the_circle(loss: str) -> None:
    params = dcf.ring_params(3, [120.0, 120.0, 120.0])
    age = 1.6  # past DCF_TIMEOUT = 1500 ms

    def hear(t: float, listener: int, speaker: int, payload: tuple[float, ...] | None
             ) -> tuple[tuple[float, ...] | None, float]:
        return (None, 0.0) if loss == "silent" else (payload, age)

    start = [(CENTRE[0] + 30.0, CENTRE[1], 0.0), (CENTRE[0] - 300.0, CENTRE[1], 1.0),
             (CENTRE[0], CENTRE[1] + 150.0, -2.0)]
    flight = fly(LAW, params, start, CENTRE, 120.0, hear=hear)
    assert all(modes == (TARGET_ONLY,) * 3 for modes in flight.modes)
    assert flight.rho_m(CENTRE)[-1] == pytest.approx([R] * 3, abs=0.05)


def test_a_phase_counts_until_it_is_older_than_the_timeout() -> None:
    own = OwnState(CENTRE[0] + R, CENTRE[1], 100.0, -math.pi / 2, V, 0.0)
    p = _table(_params(DCF_TIMEOUT=1500.0), {2: 30.0})
    fresh, _ = LAW.update(_inputs(own, (_heard(2, 1.0, age_s=1.5),)), p, None)
    stale, _ = LAW.update(_inputs(own, (_heard(2, 1.0, age_s=1.501),)), p, None)
    assert (fresh.mode, stale.mode) == (PURSUIT, TARGET_ONLY)
    assert dict(stale.telemetry)[dcf.RADIUS_NAME] == R
    assert dict(fresh.telemetry)[dcf.RADIUS_NAME] != R


def test_the_tracked_radius_stays_within_r_plus_minus_k_m_pi() -> None:
    """Adversarial neighbours (any phases, large offsets, four of them) move r_i by at most
    k m pi, and the bound is reached. Wrapping only theta_i - theta_j, as Paparazzi's on-board
    code does, would reach k sum (pi + |sigma*|) with these offsets. A tracked radius under
    1 m flies Paparazzi's 60 m safe-mode circle instead."""
    rng = random.Random(7)
    sigmas = {2: 170.0, 3: -170.0, 4: 150.0, 5: -120.0}
    m = len(sigmas)
    gain = 5.0  # r - k m pi = 17 m: the safe mode stays out of it
    bound = gain * m * math.pi
    radii = []
    for _ in range(2000):
        s = rng.choice((1.0, -1.0))
        p = _table(_params(GVF_S=s, DCF_GAIN_K=gain), sigmas)
        own = OwnState(CENTRE[0] + rng.uniform(-300, 300), CENTRE[1] + rng.uniform(-300, 300),
                       100.0, rng.uniform(-math.pi, math.pi), V, 0.0)
        theta_i = math.atan2(own.north_m - CENTRE[1], own.east_m - CENTRE[0])
        worst = rng.random() < 0.5  # every error just short of +pi or -pi
        sign = rng.choice((1.0, -1.0))
        heard = tuple(_heard(j, theta_i - s * math.radians(sig) - sign * (math.pi - 1e-6))
                      if worst else _heard(j, rng.uniform(-10.0, 10.0))
                      for j, sig in sigmas.items())
        out, _ = LAW.update(_inputs(own, heard), p, None)
        assert out.mode == PURSUIT
        radii.append(dict(out.telemetry)[dcf.RADIUS_NAME])
    assert max(radii) <= R + bound + 1e-9 and min(radii) >= R - bound - 1e-9
    assert max(radii) > R + 0.999 * bound and min(radii) < R - 0.999 * bound
    own = OwnState(CENTRE[0] + R, CENTRE[1], 100.0, -math.pi / 2, V, 0.0)  # theta_i = 0
    outward = tuple(_heard(j, 3.0) for j in sigmas)  # each e = -3 rad: r + 12 k
    inward = tuple(_heard(j, -3.0) for j in sigmas)  # each e = +3 rad: r - 12 k < 1 m
    p = _table(_params(), {j: 0.0 for j in sigmas})
    radius = {h: dict(LAW.update(_inputs(own, h), p, None)[0].telemetry)[dcf.RADIUS_NAME]
              for h in (outward, inward)}
    assert radius == {outward: pytest.approx(R + 12.0 * K), inward: 60.0}


def test_a_uav_fed_random_phases_stays_near_the_annulus_of_the_bound() -> None:
    """Closed loop with one adversarial neighbour: the UAV's distance from the centre stays in
    r +- k pi (plus the field's tracking lag)."""
    rng = random.Random(11)
    params = [_table(_params(), {2: 0.0}), _params()]

    def hear(t: float, listener: int, speaker: int, payload: tuple[float, ...] | None
             ) -> tuple[tuple[float, ...] | None, float]:
        return (rng.uniform(-math.pi, math.pi),), 0.0

    flight = fly(LAW, params, _on_circle([0.0, 2.0], 1.0), CENTRE, 300.0, hear=hear)
    rho = flight.rho_m(CENTRE)[:, 0]
    assert rho.min() > R - K * math.pi - 2.0 and rho.max() < R + K * math.pi + 2.0
    assert rho.max() - rho.min() > 10.0  # the neighbour did push it around


# -- modes and hold ------------------------------------------------------------------------------

def test_without_the_target_position_or_a_ground_course_it_holds_the_last_command() -> None:
    p = _table(_params(), {2: 30.0})
    own = OwnState(CENTRE[0] + 150.0, CENTRE[1] + 20.0, 100.0, 0.7, V, 0.0)
    flown, state = LAW.update(_inputs(own, (_heard(2, 0.4),)), p, None)
    assert flown.mode == PURSUIT and flown.course_rate_radps != 0.0
    blind, state2 = LAW.update(_inputs(own, target=TargetInfo(bearing_rad=0.1)), p, state)
    assert (blind.mode, blind.course_rate_radps, blind.payload) == \
        (HOLD, flown.course_rate_radps, None)
    assert blind.telemetry == flown.telemetry and state2 == state
    slow = OwnState(own.east_m, own.north_m, 100.0, 0.7, 0.5, 0.0)
    parked, _ = LAW.update(_inputs(slow, (_heard(2, 0.4),)), p, state)
    assert (parked.mode, parked.course_rate_radps) == (HOLD, flown.course_rate_radps)
    assert parked.payload == flown.payload  # still tells the neighbours where it is
    first, _ = LAW.update(_inputs(own, target=TargetInfo()), p, LAW.initial_state(
        LawContext(1, 5)))
    assert (first.mode, first.course_rate_radps) == (HOLD, 0.0)


def test_it_listens_to_its_table_and_broadcasts_its_phase_every_broadtime() -> None:
    p = _table(_params(), {3: 10.0, 1: 0.0, 5: -20.0})
    assert LAW.listens_to(LawContext(1, 5), p) == frozenset({3, 5})
    assert LAW.listens_to(LawContext(2, 5), _params()) == frozenset()
    assert LAW.broadcast_rate_hz(_params()) == pytest.approx(5.0)  # Paparazzi's 200 ms
    own = OwnState(CENTRE[0] - 10.0, CENTRE[1] + 10.0, 100.0, 0.0, V, 0.0)
    out, _ = LAW.update(_inputs(own), p, None)
    assert out.payload == pytest.approx((3 * math.pi / 4,))
    assert out.bearing_rad is None


def test_gvf_s_zero_flies_as_clockwise() -> None:
    own = OwnState(CENTRE[0] + 120.0, CENTRE[1], 100.0, 1.0, V, 0.0)
    zero, _ = LAW.update(_inputs(own), _params(GVF_S=0.0), None)
    clockwise, _ = LAW.update(_inputs(own), _params(GVF_S=1.0), None)
    assert zero == clockwise


# -- predicted formation -------------------------------------------------------------------------

def test_the_predicted_formation_follows_the_table() -> None:
    chain = _chain(100.0, -140.0)
    assert LAW.predicted(3, chain).separations_deg == pytest.approx([260.0, 140.0, 320.0])
    assert LAW.predicted(3, _chain(100.0, -140.0, GVF_S=-1.0)).separations_deg == \
        pytest.approx([100.0, 220.0, 40.0])
    ring = dcf.ring_params(4, [80.0, 100.0, 90.0, 90.0], {"DCF_RADIUS": 150.0})
    assert LAW.predicted(4, ring).radius_m == 150.0
    broken = [dict(p) for p in ring]
    broken[3][dcf.neighbour_sigma_param(1)] += 5.0  # the ring's offsets no longer close
    assert LAW.predicted(4, broken) is None
    assert LAW.predicted(4, ring[:3] + [ring[3] | {"DCF_RADIUS": 90.0}]) is None
    assert LAW.predicted(3, _params()).separations_deg is None  # no links: radius only
    assert LAW.predicted(3, _params()).radius_m == R


# -- (5) purity ----------------------------------------------------------------------------------

def test_the_same_inputs_give_the_same_outputs_and_no_clock_is_read(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def no_clock(*_: object) -> float:
        raise AssertionError("the law read the clock")

    for name in ("time", "monotonic", "perf_counter", "time_ns", "monotonic_ns"):
        monkeypatch.setattr(time, name, no_clock)
    p = _table(_params(), {2: 30.0, 3: -45.0})
    own = OwnState(CENTRE[0] + 90.0, CENTRE[1] - 40.0, 100.0, -1.2, V, 0.05)
    heard = (_heard(2, 0.3), _heard(3, -2.0, age_s=0.4))
    first = LAW.update(_inputs(own, heard, time_s=10.0), p, None)
    again = LAW.update(_inputs(own, heard, time_s=10.0), p, None)
    later = dcf.DistributedCircularFormation().update(_inputs(own, heard, time_s=999.0), p, None)
    assert first == again == later  # time-invariant: only the ages say how old data is


def test_the_scalar_path_does_not_import_numpy() -> None:
    for module in ("dcf", "gvf", "ops"):
        tree = ast.parse((Path(dcf.__file__).parent / f"{module}.py").read_text())
        top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
        names = {a.name for n in top for a in n.names} | \
            {n.module for n in top if isinstance(n, ast.ImportFrom)}
        assert not any(str(name).startswith("numpy") for name in names), module


# -- the batch path ----------------------------------------------------------------------------

def test_the_batch_update_equals_the_law_on_every_uav() -> None:
    rng = np.random.default_rng(5)
    runs, n = 40, 5
    east = rng.uniform(-400, 400, (runs, n))
    north = rng.uniform(-400, 400, (runs, n))
    course = rng.uniform(-4, 4, (runs, n))
    speed = rng.uniform(0.0, 25.0, (runs, n))  # some under 1 m/s: hold
    centre = rng.uniform(-100, 100, (runs, 2))
    phases = rng.uniform(-math.pi, math.pi, (runs, n))
    phases[rng.random((runs, n)) < 0.2] = np.nan  # not heard yet
    held = rng.uniform(-0.3, 0.3, (runs, n))
    table_ids = rng.integers(0, n + 2, (runs, n, 4))  # 0, self, beyond n: not used
    table_sig = rng.uniform(-360, 360, (runs, n, 4))
    params = {name: np.full((runs, n), value) for name, value in DEFAULTS.items()}
    params["GVF_S"] = rng.choice([-1.0, 0.0, 1.0], (runs, n))
    params["DCF_GAIN_K"] = rng.uniform(0, 30, (runs, n))
    params["DCF_RADIUS"] = rng.uniform(20, 200, (runs, n))
    params["GVF_KE"] = rng.uniform(0, 5, n)  # one value per UAV, every run
    for slot in dcf.SLOTS:
        params[dcf.neighbour_id_param(slot)] = table_ids[..., slot - 1].astype(float)
        params[dcf.neighbour_sigma_param(slot)] = table_sig[..., slot - 1]
    omega, theta = dcf.batch_update(east, north, course, speed, centre, phases, params, held)
    assert omega.shape == theta.shape == (runs, n)
    modes = set()
    for r in range(runs):
        target = TargetInfo(east_m=centre[r, 0], north_m=centre[r, 1])
        heard = tuple(Neighbour(j + 1, 0.0, 0.0, 100.0, 0.0, 0.0, 0.1,
                                None if np.isnan(phases[r, j]) else (phases[r, j],), 0.1)
                      for j in range(n))
        for i in range(n):
            p = {name: float(np.broadcast_to(v, (runs, n))[r, i]) for name, v in params.items()}
            own = OwnState(east[r, i], north[r, i], 100.0, course[r, i], speed[r, i], 0.0)
            inputs = LawInputs(0.0, i + 1, n, own, target,
                               tuple(nb for nb in heard if nb.sysid != i + 1))
            out, _ = LAW.update(inputs, p, dcf.Held(held[r, i], 0.0, 0.0))
            modes.add(out.mode)
            assert omega[r, i] == pytest.approx(out.course_rate_radps, abs=1e-12, rel=1e-12)
            assert theta[r, i] == pytest.approx(out.payload[0], abs=1e-12)
    assert modes == {PURSUIT, TARGET_ONLY, HOLD}  # every branch compared


def test_the_field_is_one_formula_for_floats_and_arrays() -> None:
    rng = np.random.default_rng(9)
    args = [rng.uniform(-300, 300, 50), rng.uniform(-300, 300, 50), rng.uniform(-4, 4, 50),
            rng.uniform(5, 25, 50), rng.uniform(10, 200, 50), rng.choice([-1.0, 1.0], 50),
            rng.uniform(0, 5, 50), rng.uniform(0, 5, 50)]
    arrays = gvf.circle_course_rate(array_ops(), *args)
    floats = [gvf.circle_course_rate(SCALAR, *(float(a[i]) for a in args)) for i in range(50)]
    assert arrays == pytest.approx(floats, rel=1e-12, abs=1e-15)


# -- (6) declaration -----------------------------------------------------------------------------

def test_the_parameters_are_declared_well() -> None:
    assert isinstance(LAW, Law)
    names = [spec.name for spec in LAW.params]
    assert len(names) == len(set(names)) == 8 + 2 * dcf.MAX_NEIGHBOURS
    for spec in LAW.params:
        assert 0 < len(spec.name) <= PARAM_ID_MAX_LEN and spec.name.isascii()
        assert spec.lo <= spec.default <= spec.hi and spec.doc
    assert LAW.rate_param in names and DEFAULTS[LAW.rate_param] == 10.0
    assert LAW.needs_target_position
    # Paparazzi's defaults: dcf.c (DCF_GAIN_K, DCF_RADIUS, DCF_TIMEOUT ms, DCF_BROADTIME ms),
    # gvf_ellipse.c (GVF_ELLIPSE_KE, _KN) and gvf.c's gvf_init (s = 1)
    assert {n: DEFAULTS[n] for n in ("DCF_GAIN_K", "DCF_RADIUS", "DCF_TIMEOUT", "DCF_BROADTIME",
                                     "GVF_KE", "GVF_KN", "GVF_S")} == {
        "DCF_GAIN_K": 10.0, "DCF_RADIUS": 80.0, "DCF_TIMEOUT": 1500.0, "DCF_BROADTIME": 200.0,
        "GVF_KE": 1.0, "GVF_KN": 1.0, "GVF_S": 1.0}
    integers = {spec.name for spec in LAW.params if spec.integer}
    assert integers == {"GVF_S"} | {dcf.neighbour_id_param(k) for k in dcf.SLOTS}
    telemetry = LAW.idle_telemetry(DEFAULTS)
    own = OwnState(CENTRE[0] + 50.0, CENTRE[1], 100.0, 0.0, V, 0.0)
    out, _ = LAW.update(_inputs(own), DEFAULTS, None)
    assert [name for name, _ in telemetry] == [name for name, _ in out.telemetry]
    assert all(len(name) <= 10 for name, _ in telemetry)
    assert out.mode in CUSTOM_MODE and HOLD in CUSTOM_MODE
