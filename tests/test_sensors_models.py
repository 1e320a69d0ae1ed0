"""Sensor models: ideal sensors reproduce the truth exactly; noise and errors as configured."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim import atmosphere
from sim import sixdof as sd
from sim.airframe import load_airframe
from sim.sensors import (
    BaroConfig,
    GpsConfig,
    ImuConfig,
    MagConfig,
    PitotConfig,
    SensorConfig,
    SensorSuite,
    hil_gps_fields,
)
from wire.geo import GeoOrigin, geodetic_to_ned

HOME = GeoOrigin(12.99, 80.23, 35.0)


def _flight(n: int, seed: int = 0):
    """N UAVs in varied attitudes, speeds and altitudes, with their truth."""
    rng = np.random.default_rng(seed)
    af = load_airframe("zagi")
    params = sd.pack_params(af, 1.2, n)
    x = np.zeros((n, sd.NSTATE))
    x[:, sd.X_PN : sd.X_PD + 1] = rng.uniform(-500, 500, (n, 3)) - [0, 0, 600]
    x[:, sd.X_U] = rng.uniform(12, 18, n)
    x[:, sd.X_V : sd.X_W + 1] = rng.uniform(-1, 1, (n, 2))
    x[:, sd.X_E0 : sd.X_E3 + 1] = sd.quaternion_from_euler(
        rng.uniform(-0.5, 0.5, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n))
    x[:, sd.X_P : sd.X_R + 1] = rng.uniform(-0.5, 0.5, (n, 3))
    controls = np.tile([-0.2, 0.05, 0.0, 0.6], (n, 1))
    obs = sd.observe(x, controls, np.zeros((n, 6)), params)
    return x, obs, params


def test_ideal_sensors_reproduce_the_truth():
    x, obs, params = _flight(20)
    s = SensorSuite(SensorConfig(gps=GpsConfig(latency_s=0.0), ideal=True), 20, HOME,
                    np.random.default_rng(1))
    imu = s.imu.sample(x, obs, 0.02)
    np.testing.assert_array_equal(imu.accel_mps2, obs[:, sd.OBS_FX : sd.OBS_FZ + 1])
    np.testing.assert_array_equal(imu.gyro_rps, x[:, sd.X_P : sd.X_R + 1])
    # magnetometer: the configured Earth field, rotated into body axes
    mag = s.mag.sample(x)
    rot = sd.rotation_matrices(x[:, sd.X_E0 : sd.X_E3 + 1])
    field = np.einsum("nij,nj->ni", rot, mag)
    inc = math.radians(60.0)
    np.testing.assert_allclose(field, np.tile([0.5 * math.cos(inc), 0.0, 0.5 * math.sin(inc)],
                                              (20, 1)), atol=1e-12)
    baro = s.baro.sample(x)
    alt = HOME.alt_m - x[:, sd.X_PD]
    np.testing.assert_allclose(baro.pressure_alt_m, alt, atol=1e-8)
    np.testing.assert_allclose(baro.abs_pressure_hpa, atmosphere.pressure_pa(alt) / 100.0)
    np.testing.assert_allclose(baro.temperature_degc, 15.0 - 0.0065 * alt, atol=1e-9)
    dp = s.pitot.sample(obs, params)
    np.testing.assert_allclose(dp * 100.0, 0.5 * 1.2 * obs[:, sd.OBS_VA] ** 2, rtol=1e-12)
    s.gps.measure(3.0, x, obs)
    (fix,) = s.gps.due(3.0)
    north, east, down = geodetic_to_ned(HOME, fix.lat_deg, fix.lon_deg, fix.alt_m)
    np.testing.assert_allclose(np.c_[north, east, down], x[:, sd.X_PN : sd.X_PD + 1], atol=1e-6)
    np.testing.assert_array_equal(np.c_[fix.vn_mps, fix.ve_mps, fix.vd_mps],
                                  obs[:, sd.OBS_VN : sd.OBS_VD + 1])
    np.testing.assert_allclose(fix.course_rad, np.mod(np.arctan2(fix.ve_mps, fix.vn_mps),
                                                       2 * math.pi))


def test_noise_and_bias_std_match_the_configuration():
    """One sample of 20000 UAVs: the errors' std within 3 % (sampling error 0.5 %)."""
    n = 20000
    x, obs, params = _flight(n, seed=3)
    cfg = SensorConfig(
        imu=ImuConfig(accel_noise_mps2=0.05, accel_bias_mps2=0.1, gyro_noise_rps=0.002,
                      gyro_bias_rps=0.01),
        mag=MagConfig(noise_gauss=0.003), baro=BaroConfig(noise_hpa=0.12, bias_hpa=0.5),
        pitot=PitotConfig(noise_hpa=0.02),
        gps=GpsConfig(horizontal_sigma_m=2.0, vertical_sigma_m=3.0, velocity_noise_mps=0.1,
                      latency_s=0.0),
    )
    s = SensorSuite(cfg, n, HOME, np.random.default_rng(5))
    ideal = SensorSuite(SensorConfig(gps=GpsConfig(latency_s=0.0), ideal=True), n, HOME,
                        np.random.default_rng(5))

    def check(err, sigma):
        np.testing.assert_allclose(np.std(err, axis=0), sigma, rtol=0.03)

    imu, imu0 = s.imu.sample(x, obs, 0.02), ideal.imu.sample(x, obs, 0.02)
    check(s.imu.accel_bias, 0.1)
    check(s.imu.gyro_bias, 0.01)
    check(imu.accel_mps2 - imu0.accel_mps2 - s.imu.accel_bias, 0.05)
    check(imu.gyro_rps - imu0.gyro_rps - s.imu.gyro_bias, 0.002)
    check(s.mag.sample(x) - ideal.mag.sample(x), 0.003)
    b, b0 = s.baro.sample(x), ideal.baro.sample(x)
    check(b.abs_pressure_hpa - b0.abs_pressure_hpa - s.baro.bias_hpa, 0.12)
    check(s.baro.bias_hpa, 0.5)
    check(s.pitot.sample(obs, params) - ideal.pitot.sample(obs, params), 0.02)
    s.gps.measure(0.0, x, obs)
    ideal.gps.measure(0.0, x, obs)
    fix, fix0 = s.gps.due(0.0)[0], ideal.gps.due(0.0)[0]
    n_err, e_err, d_err = geodetic_to_ned(HOME, fix.lat_deg, fix.lon_deg, fix.alt_m)
    n0, e0, d0 = geodetic_to_ned(HOME, fix0.lat_deg, fix0.lon_deg, fix0.alt_m)
    check(np.c_[n_err - n0, e_err - e0], 2.0)
    check(d_err - d0, 3.0)
    check(fix.vn_mps - fix0.vn_mps, 0.1)


def test_gps_error_is_gauss_markov_at_any_fix_rate_and_fixes_are_late():
    """The position error keeps its stationary std whatever the fix interval, decorrelates
    with the configured time constant, and each fix is released `latency_s` after it was
    measured (it carries its time of validity)."""
    n = 5000
    x, obs, _ = _flight(n, seed=4)
    cfg = SensorConfig(gps=GpsConfig(horizontal_sigma_m=1.5, vertical_sigma_m=1.5,
                                     error_time_constant_s=20.0, velocity_noise_mps=0.0,
                                     latency_s=0.15))
    s = SensorSuite(cfg, n, HOME, np.random.default_rng(9))
    first = s.gps.error_ned.copy()
    t = 0.0
    for k in range(100):  # 20 s of 5 Hz fixes
        t = 0.2 * k
        s.gps.measure(t, x, obs)
        assert s.gps.due(t + 0.1) == []
        released = s.gps.due(t + 0.15)
        assert [f.t_s for f in released] == [t]
    np.testing.assert_allclose(s.gps.error_ned.std(axis=0), 1.5, rtol=0.04)
    corr = (first * s.gps.error_ned).mean() / 1.5**2
    assert corr == pytest.approx(math.exp(-t / 20.0), abs=0.04)


def test_hil_gps_integer_fields():
    x, obs, _ = _flight(4)
    s = SensorSuite(SensorConfig(gps=GpsConfig(latency_s=0.0), ideal=True), 4, HOME,
                    np.random.default_rng(0))
    s.gps.measure(0.0, x, obs)
    fix = s.gps.due(0.0)[0]
    f = hil_gps_fields(fix)
    np.testing.assert_array_equal(f["lat"], np.round(fix.lat_deg * 1e7))
    assert np.all(np.abs(f["alt"] / 1000.0 - fix.alt_m) <= 0.0005)
    assert np.all(np.abs(f["vn"] / 100.0 - fix.vn_mps) <= 0.005)
    assert np.all((f["cog"] >= 0) & (f["cog"] < 36000))
    np.testing.assert_allclose(np.radians(f["cog"] / 100.0), fix.course_rad, atol=1e-3)
