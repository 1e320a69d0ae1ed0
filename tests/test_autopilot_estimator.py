"""obc.estimator fed by the simulator's sensor models in open-loop flight."""

from __future__ import annotations

import math

import numpy as np
import pytest

from obc.estimator import Estimator, EstimatorConfig, GpsFix
from sim import sixdof as sd
from sim.airframe import load_airframe
from sim.atmosphere import isa_density
from sim.sensors import GpsConfig, ImuConfig, SensorConfig, SensorSuite
from sim.trim import trim
from wire.fastmav import HilSensor
from wire.geo import GeoOrigin, geodetic_to_ned

HOME = GeoOrigin(12.99, 80.23, 20.0)
RHO = isa_density(120.0)


def _fly(seconds, sensors: SensorConfig, turn_radius=math.inf, gps_every=10, seed=0):
    """Trimmed Zagi (fixed controls), 50 Hz frames: yields (t, state, estimate)."""
    af = load_airframe("zagi")
    t_trim = trim(af, 15.0, RHO, turn_radius_m=turn_radius)
    params = sd.pack_params(af, RHO)
    x = t_trim.state[None].copy()
    x[0, sd.X_PD] = -100.0
    u = t_trim.controls[None].copy()
    wind = np.zeros((1, 6))
    suite = SensorSuite(sensors, 1, HOME, np.random.default_rng(seed))
    est = Estimator(EstimatorConfig(home=HOME))
    for k in range(round(seconds * 50)):
        t = k * 0.02
        obs = sd.observe(x, u, wind, params)
        imu = suite.imu.sample(x, obs, 0.02)
        baro = suite.baro.sample(x)
        if k % gps_every == 0:
            suite.gps.measure(t, x, obs)
        for f in suite.gps.due(t):
            est.update_gps(GpsFix(f.t_s, f.lat_deg[0], f.lon_deg[0], f.alt_m[0], f.vn_mps[0],
                                  f.ve_mps[0], f.vd_mps[0]))
        e = est.update(t, HilSensor(
            round(t * 1e6), *imu.accel_mps2[0], *imu.gyro_rps[0], *suite.mag.sample(x)[0],
            baro.abs_pressure_hpa[0], suite.pitot.sample(obs, params)[0],
            baro.pressure_alt_m[0], baro.temperature_degc[0], 0, 0))
        yield t, x[0].copy(), obs[0].copy(), e
        sd.step(x, u, wind, params, 0.002, 10)


def _truth(x, obs):
    phi, theta, psi = sd.euler_from_quaternion(x[sd.X_E0 : sd.X_E3 + 1])
    return dict(phi=phi, theta=theta, psi=psi, h=-x[sd.X_PD], va=obs[sd.OBS_VA],
                chi=math.atan2(obs[sd.OBS_VE], obs[sd.OBS_VN]), pn=x[sd.X_PN], pe=x[sd.X_PE])


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_ideal_sensors_level_flight_estimate_is_the_truth():
    ideal = SensorConfig(gps=GpsConfig(latency_s=0.0), ideal=True)
    for _, x, obs, e in _fly(5.0, ideal):
        tr = _truth(x, obs)
        assert e.phi == pytest.approx(tr["phi"], abs=1e-6)
        assert e.theta == pytest.approx(tr["theta"], abs=1e-6)
        assert _wrap(e.psi - tr["psi"]) == pytest.approx(0.0, abs=1e-6)
        assert e.h == pytest.approx(tr["h"], abs=1e-3)
        assert e.va == pytest.approx(tr["va"], abs=1e-3)
        assert _wrap(e.chi - tr["chi"]) == pytest.approx(0.0, abs=1e-6)
        assert e.pn == pytest.approx(tr["pn"], abs=1e-3)
        assert e.gps_ok


def test_course_is_propagated_between_1_hz_fixes_with_the_paper_heading_rate():
    """In a steady 65 m turn (0.23 rad/s), with fixes only once per second (the paper's
    rate), the course estimate stays within 0.1 deg of the truth: holding the last fix would
    be up to 13 deg off just before the next one."""
    ideal = SensorConfig(gps=GpsConfig(latency_s=0.0), ideal=True)
    worst = 0.0
    held_worst = 0.0
    last_fix_chi = None
    for k, (_, x, obs, e) in enumerate(_fly(10.0, ideal, turn_radius=65.0, gps_every=50)):
        chi = _truth(x, obs)["chi"]
        if k % 50 == 0:
            last_fix_chi = chi
        worst = max(worst, abs(_wrap(e.chi - chi)))
        held_worst = max(held_worst, abs(_wrap(last_fix_chi - chi)))
        phi, theta, _ = sd.euler_from_quaternion(x[sd.X_E0 : sd.X_E3 + 1])
        psi_dot = (x[sd.X_Q] * math.sin(phi) + x[sd.X_R] * math.cos(phi)) / math.cos(theta)
        assert e.chi_dot == pytest.approx(psi_dot, rel=0.02)
        assert psi_dot == pytest.approx(15.0 / 65.0, rel=0.1)  # the trimmed 65 m turn
    assert math.degrees(worst) < 0.1
    assert math.degrees(held_worst) > 10.0


def test_gyro_bias_is_estimated_and_noise_is_filtered():
    """Default sensors (book noise figures, 0.5 deg/s turn-on gyro biases): once the biases
    are learnt (after 40 s) roll and pitch are within 0.5 deg, altitude within 0.5 m and
    airspeed within 0.2 m/s (RMS over the following 20 s)."""
    cfg = SensorConfig()
    errors = []
    est = None
    for t, x, obs, e in _fly(60.0, cfg, seed=3):
        if t >= 40.0:
            tr = _truth(x, obs)
            errors.append([e.phi - tr["phi"], e.theta - tr["theta"], e.h - tr["h"],
                           e.va - tr["va"]])
        est = e
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert math.degrees(rms[0]) < 0.5 and math.degrees(rms[1]) < 0.5
    assert rms[2] < 0.5 and rms[3] < 0.2
    assert est is not None


def test_bias_estimate_converges_to_the_true_bias():
    cfg = SensorConfig(imu=ImuConfig(accel_noise_mps2=0.0, gyro_noise_rps=0.0,
                                     gyro_bias_rps=math.radians(1.0)))
    *_, (_, x, _, e) = _fly(90.0, cfg, seed=5)
    # the estimator's corrected rates equal the true rates once the bias is learnt
    np.testing.assert_allclose([e.p, e.q, e.r], x[sd.X_P : sd.X_R + 1], atol=math.radians(0.1))


def test_estimator_is_deterministic():
    frames = [(0.02 * k, HilSensor(20_000 * k, 0.1, -0.05, -9.7, 0.01, 0.02, -0.01, 0.25, 0.0,
                                   0.43, 1000.0 + 0.01 * k, 1.3, 110.0, 14.0, 0, 0))
              for k in range(50)]
    fix = GpsFix(0.1, HOME.lat_deg + 1e-4, HOME.lon_deg, 130.0, 14.0, 3.0, 0.0)
    outs = []
    for _ in range(2):
        est = Estimator(EstimatorConfig(home=HOME))
        run = []
        for k, f in enumerate(frames):
            if k == 10:
                est.update_gps(fix)
            run.append(est.update(*f))
        outs.append(run)
    assert outs[0] == outs[1]
    assert outs[0][-1].gps_ok and not outs[0][5].gps_ok
    # position extrapolated from the fix with its velocity
    north = geodetic_to_ned(HOME, fix.lat_deg, fix.lon_deg, fix.alt_m)[0]
    assert outs[0][-1].pn == pytest.approx(north + 14.0 * (frames[-1][0] - 0.1), abs=1e-9)
