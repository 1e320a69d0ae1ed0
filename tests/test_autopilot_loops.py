"""The autopilot flying the 6-DOF airframes in the in-process closed loop.

Step responses are flown with the true state fed to the autopilot (they test the loop design,
not the estimator); cruise and the coordinated turn are flown through the sensor models and
the estimator with the default noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from closed_loop import ClosedLoop, ClosedLoopConfig

from obc.autopilot import Autopilot, Command
from obc.estimator import Estimate
from sim.airframe import load_airframe

AIRFRAMES = [("zagi", 15.0), ("aerosonde", 25.0)]
STEP_AT = 1.0


def _fly(name, va, seconds, command, use_estimator=False, k=0.2, **cfg):
    af = load_airframe(name)
    loop = ClosedLoop(ClosedLoopConfig(af, airspeed_mps=va, use_estimator=use_estimator,
                                       pursuit_k=k, **cfg))
    return loop, loop.run(seconds, guidance=lambda t, e, x: [command(t)])


def _metrics(t, y, y0, y1):
    """10-90 % rise time, overshoot (% of the step) and the final error."""
    after = t >= STEP_AT
    t, y = t[after], y[after]
    frac = (y - y0) / (y1 - y0)
    rise = t[np.argmax(frac >= 0.9)] - t[np.argmax(frac >= 0.1)] if frac.max() >= 0.9 else math.inf
    return rise, max(0.0, frac.max() - 1.0) * 100.0, abs(y[-1] - y1)


# bounds: (rise s, overshoot %, final error) per airframe
ROLL = {"zagi": (0.5, 15.0, 0.3), "aerosonde": (0.25, 12.0, 0.3)}
ALTITUDE = {"zagi": (6.0, 12.0, 0.1), "aerosonde": (4.0, 12.0, 0.1)}
AIRSPEED = {"zagi": (2.5, 8.0, 0.05), "aerosonde": (2.0, 8.0, 0.05)}


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_roll_step(name, va):
    """Roll 0 -> 20 deg (course law bypassed): the PID of the designed wn_phi (8 and 20 rad/s)."""
    target = math.radians(20.0)
    _, tr = _fly(name, va, 10.0, lambda t: Command(va, 100.0, roll_rad=target * (t >= STEP_AT)))
    phi = np.degrees(tr.euler[0][:, 0])
    rise, overshoot, err = _metrics(tr.t_s, phi, 0.0, 20.0)
    max_rise, max_os, max_err = ROLL[name]
    assert rise <= max_rise and overshoot <= max_os and err <= max_err, (rise, overshoot, err)


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_pitch_step(name, va):
    """Pitch +5 deg (altitude loop bypassed): the short-period loop takes the pitch to its DC
    gain K of the step within 0.3 s (the PD pitch loop is type 0), then the flight path turns
    and alpha returns to trim, so the pitch reaches the command without overshoot."""
    loop = ClosedLoop(ClosedLoopConfig(load_airframe(name), airspeed_mps=va,
                                       use_estimator=False))
    th0 = loop.trim.theta_rad
    step = math.radians(5.0)
    tr = loop.run(7.0, guidance=lambda t, e, x: [
        Command(va, 100.0, pitch_rad=th0 + step * (t >= STEP_AT))])
    theta = np.degrees(tr.euler[1][:, 0] - th0)
    fast = theta[np.argmin(np.abs(tr.t_s - (STEP_AT + 0.3)))]
    assert fast >= 0.8 * loop.gains.pitch_dc_gain * 5.0
    rise, overshoot, err = _metrics(tr.t_s, theta, 0.0, 5.0)
    assert rise <= 2.5 and overshoot <= 5.0 and err <= 0.3, (rise, overshoot, err)


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_altitude_step(name, va):
    """+10 m: climb at the pitch limit, then the PI inside the altitude hold zone."""
    _, tr = _fly(name, va, 40.0, lambda t: Command(va, 110.0 if t >= STEP_AT else 100.0))
    rise, overshoot, err = _metrics(tr.t_s, tr.altitude_m[:, 0], 100.0, 110.0)
    max_rise, max_os, max_err = ALTITUDE[name]
    assert rise <= max_rise and overshoot <= max_os and err <= max_err, (rise, overshoot, err)
    assert np.abs(tr.airspeed_mps[:, 0] - va).max() < 1.0


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_airspeed_step(name, va):
    """+2 m/s on the throttle PI (wn 1 rad/s, zeta 1), altitude held."""
    _, tr = _fly(name, va, 30.0, lambda t: Command(va + 2.0 * (t >= STEP_AT), 100.0))
    rise, overshoot, err = _metrics(tr.t_s, tr.airspeed_mps[:, 0], va, va + 2.0)
    max_rise, max_os, max_err = AIRSPEED[name]
    assert rise <= max_rise and overshoot <= max_os and err <= max_err, (rise, overshoot, err)
    assert np.abs(tr.altitude_m[:, 0] - 100.0).max() < 1.5


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_course_step(name, va):
    """Course hold with the paper's law, k = 0.2: chi_dot = k chi_e, a first-order response of
    time constant 1/k (rise 2.2/k = 11 s), no overshoot, no steady error."""
    target = math.radians(30.0)
    _, tr = _fly(name, va, 50.0, lambda t: Command(va, 100.0, course_rad=target * (t >= STEP_AT)))
    chi = np.degrees(np.unwrap(tr.course_rad[:, 0]))
    rise, overshoot, err = _metrics(tr.t_s, chi, 0.0, 30.0)
    assert rise == pytest.approx(2.2 / 0.2, rel=0.15)
    assert overshoot <= 2.0 and err <= 0.2, (rise, overshoot, err)


@pytest.mark.parametrize(("name", "va"), AIRFRAMES)
def test_wings_level_cruise_through_the_estimator(name, va):
    """60 s of calm-air cruise with the default sensor noise and biases, the autopilot fed by
    the estimator: altitude within 2 m, airspeed within 0.5 m/s of the command."""
    for seed in (0, 1):
        _, tr = _fly(name, va, 60.0, lambda t: Command(va, 100.0), use_estimator=True, seed=seed)
        assert np.abs(tr.altitude_m[:, 0] - 100.0).max() < 2.0
        assert np.abs(tr.airspeed_mps[:, 0] - va).max() < 0.5


@pytest.mark.parametrize("k", [0.1, 0.2])
def test_constant_bearing_turn_has_turn_rate_k_phi(k):
    """The paper's design intent HKp = V k / g: holding the virtual-leader bearing phi_i gives a
    steady course rate k phi_i (Zagi, 15 m/s, through sensors and estimator)."""
    phi_i = 1.2
    _, tr = _fly("zagi", 15.0, 60.0, lambda t: Command(15.0, 100.0, bearing_rad=phi_i),
                 use_estimator=True, k=k)
    chi = np.unwrap(tr.course_rad[:, 0])
    late = tr.t_s >= 40.0
    rate = np.polyfit(tr.t_s[late], chi[late], 1)[0]
    assert rate == pytest.approx(k * phi_i, rel=0.015)
    assert np.abs(tr.altitude_m[late, 0] - 100.0).max() < 2.0


def test_hkd_lowers_the_steady_turn_rate_as_predicted():
    """With the paper's HKd > 0 the steady turn satisfies chi_dot = k phi_i - (g/V) HKd chi_dot,
    i.e. chi_dot = k phi_i / (1 + g HKd / V)."""
    loop = ClosedLoop(ClosedLoopConfig(load_airframe("zagi"), use_estimator=False, pursuit_k=0.2))
    loop.tables[0].set("AP_HKD", 0.3)
    tr = loop.run(50.0, guidance=lambda t, e, x: [Command(15.0, 100.0, bearing_rad=1.0)])
    chi = np.unwrap(tr.course_rad[:, 0])
    late = tr.t_s >= 30.0
    rate = np.polyfit(tr.t_s[late], chi[late], 1)[0]
    assert rate == pytest.approx(0.2 / (1.0 + 9.81 * 0.3 / 15.0), rel=0.01)


def _estimate(**kw):
    base = dict(t_s=0.0, phi=0.0, theta=0.1, psi=0.0, p=0.0, q=0.0, r=0.0, va=15.0, h=100.0,
                chi=0.0, chi_dot=0.0, vg=15.0, pn=0.0, pe=0.0, gps_ok=True)
    base.update(kw)
    return Estimate(**base)


def test_outputs_saturate_and_gains_are_live():
    loop = ClosedLoop(ClosedLoopConfig(load_airframe("aerosonde"), airspeed_mps=25.0))
    table = loop.tables[0]
    ap = Autopilot(table)
    wild = _estimate(phi=-1.5, theta=-0.8, p=3.0, q=-2.0, r=1.0, va=5.0, h=-50.0)
    for t in np.arange(0.0, 5.0, 0.02):
        u = ap.update(float(t), wild, Command(40.0, 500.0, course_rad=3.0))
        assert -1.0 <= u.aileron <= 1.0 and -1.0 <= u.elevator <= 1.0
        assert -1.0 <= u.rudder <= 1.0 and 0.0 <= u.throttle <= 1.0
    assert abs(ap.phi_c) <= table["AP_RLL_MAX"] + 1e-12
    assert abs(ap.theta_c) <= table["AP_PTCH_MAX"] + 1e-12
    assert u.throttle == table["AP_THR_MAX"]
    # a gain set over the parameter protocol acts at the next step
    calm = Autopilot(table)
    level = _estimate(theta=loop.trim.theta_rad, va=25.0)
    cmd = Command(25.0, 100.0, roll_rad=0.1)
    a1 = calm.update(0.0, level, cmd).aileron
    table.set("AP_RLL_KP", 2.0 * table["AP_RLL_KP"])
    assert calm.update(0.02, level, cmd).aileron == pytest.approx(2.0 * a1, rel=0.05)
    with pytest.raises(KeyError, match="AP_"):
        Autopilot(type(table)([s for s in table.specs() if s.name != "AP_RLL_KP"]))


def test_light_turbulence_through_the_estimator():
    """Dryden low-altitude light turbulence (sigma_u 1.06 m/s, sigma_w 0.7 m/s), 3 Zagis in
    a constant-bearing turn through sensors and estimator: altitude within 5 m, airspeed
    within 2 m/s, mean turn rate within 5 % of k phi_i (the gusts move each UAV's rate over a
    40 s window by up to ~10 %)."""
    loop = ClosedLoop(ClosedLoopConfig(load_airframe("zagi"), n=3, turbulence="low_light",
                                       seed=3, pursuit_k=0.1))
    tr = loop.run(60.0, guidance=lambda t, e, x: [Command(15.0, 100.0, bearing_rad=1.0)] * 3)
    assert np.abs(tr.altitude_m - 100.0).max() < 5.0
    assert np.abs(tr.airspeed_mps - 15.0).max() < 2.0
    chi = np.unwrap(tr.course_rad, axis=0)
    late = tr.t_s >= 20.0
    rates = [np.polyfit(tr.t_s[late], chi[late, i], 1)[0] for i in range(3)]
    assert np.mean(rates) == pytest.approx(0.1, rel=0.05)
