"""Sensor models of all UAVs of a run (vectorised over UAVs, seeded, with an "ideal" switch).

Each model is sampled by the caller at the rate it chooses (the sim process's configured IMU,
GPS, ... rates); the models only need the elapsed time where a process evolves (bias random
walk, GPS error). Truth comes from :mod:`sim.sixdof`: the state array and ``observe`` (specific
force, airspeed, NED velocity), so sensors and dynamics cannot disagree.

Units are those of HIL_SENSOR / HIL_GPS (see :func:`hil_gps_fields` for the integer encodings):
accelerometer m/s^2 (specific force, body axes), gyro rad/s, magnetometer gauss, pressures hPa,
pressure altitude m (ISA), temperature deg C; GPS latitude/longitude deg (degE7 on the wire),
altitude m MSL, velocities m/s, course rad.

Noise figures are standard deviations per sample (white, as in Beard & McLain ch. 7, whose
values are the defaults where the book gives one); biases are a constant turn-on bias drawn
once per UAV plus an optional random walk (density in units/sqrt(s)). The GPS position error is
the book's first-order Gauss-Markov process (eq. 7.x), here parametrised by its stationary
standard deviation and time constant and discretised exactly, so it does not depend on the fix
rate.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim import atmosphere
from sim import sixdof as sd
from sim.sensor_config import (  # noqa: F401  (re-exported: the models' settings)
    BaroConfig,
    GpsConfig,
    ImuConfig,
    MagConfig,
    PitotConfig,
    SensorConfig,
)
from wire.geo import GeoOrigin, ned_to_geodetic


@dataclass(frozen=True)
class ImuSample:
    accel_mps2: NDArray[np.float64]  # (N, 3)
    gyro_rps: NDArray[np.float64]  # (N, 3)


@dataclass(frozen=True)
class BaroSample:
    abs_pressure_hpa: NDArray[np.float64]  # (N,)
    pressure_alt_m: NDArray[np.float64]  # (N,) ISA pressure altitude
    temperature_degc: NDArray[np.float64]  # (N,)


@dataclass(frozen=True)
class GpsSample:
    t_s: float  # time of validity (measurement)
    lat_deg: NDArray[np.float64]  # (N,)
    lon_deg: NDArray[np.float64]
    alt_m: NDArray[np.float64]  # MSL
    vn_mps: NDArray[np.float64]
    ve_mps: NDArray[np.float64]
    vd_mps: NDArray[np.float64]
    ground_speed_mps: NDArray[np.float64]
    course_rad: NDArray[np.float64]  # [0, 2 pi)
    eph_m: float
    epv_m: float


def _noise(rng: np.random.Generator, sigma: float, shape: int | tuple[int, ...],
           ideal: bool) -> float | NDArray[np.float64]:
    if ideal or sigma == 0.0:
        return 0.0
    return sigma * rng.standard_normal(shape)


class Imu:
    def __init__(self, cfg: ImuConfig, n: int, rng: np.random.Generator, ideal: bool = False):
        self.cfg, self._rng, self._ideal = cfg, rng, ideal
        self.accel_bias = np.zeros((n, 3)) + _noise(rng, cfg.accel_bias_mps2, (n, 3), ideal)
        self.gyro_bias = np.zeros((n, 3)) + _noise(rng, cfg.gyro_bias_rps, (n, 3), ideal)

    def sample(self, state: NDArray[np.float64], obs: NDArray[np.float64],
               dt_s: float) -> ImuSample:
        """Accelerometer and gyro; `dt_s` (time since the last sample) drives the bias walk."""
        c, rng, ideal = self.cfg, self._rng, self._ideal
        n = state.shape[0]
        if not ideal and dt_s > 0.0:
            if c.accel_bias_walk > 0.0:
                self.accel_bias += c.accel_bias_walk * math.sqrt(dt_s) * rng.standard_normal((n, 3))
            if c.gyro_bias_walk > 0.0:
                self.gyro_bias += c.gyro_bias_walk * math.sqrt(dt_s) * rng.standard_normal((n, 3))
        accel = obs[:, sd.OBS_FX : sd.OBS_FZ + 1] + self.accel_bias
        gyro = state[:, sd.X_P : sd.X_R + 1] + self.gyro_bias
        return ImuSample(
            accel + _noise(rng, c.accel_noise_mps2, (n, 3), ideal),
            gyro + _noise(rng, c.gyro_noise_rps, (n, 3), ideal),
        )


class Magnetometer:
    def __init__(self, cfg: MagConfig, n: int, rng: np.random.Generator, ideal: bool = False):
        self.cfg, self._rng, self._ideal = cfg, rng, ideal
        inc, dec = math.radians(cfg.inclination_deg), math.radians(cfg.declination_deg)
        self.field_ned = cfg.field_gauss * np.array(
            [math.cos(inc) * math.cos(dec), math.cos(inc) * math.sin(dec), math.sin(inc)]
        )
        # the compiled kernel loaded now, not in the first frame
        sd.ned_to_body(np.zeros((1, sd.NSTATE)), self.field_ned)

    def sample(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, 3) field in body axes, gauss."""
        body = sd.ned_to_body(state, self.field_ned)
        return body + _noise(self._rng, self.cfg.noise_gauss, body.shape, self._ideal)


class Barometer:
    def __init__(
        self, cfg: BaroConfig, n: int, home_alt_m: float, rng: np.random.Generator,
        ideal: bool = False,
    ):
        self.cfg, self._rng, self._ideal = cfg, rng, ideal
        self.home_alt_m = home_alt_m
        self.bias_hpa = np.zeros(n) + _noise(rng, cfg.bias_hpa, (n,), ideal)

    def sample(self, state: NDArray[np.float64]) -> BaroSample:
        n = state.shape[0]
        alt = self.home_alt_m - state[:, sd.X_PD]
        p_hpa = atmosphere.pressure_pa(alt) / 100.0 + self.bias_hpa
        p_hpa = p_hpa + _noise(self._rng, self.cfg.noise_hpa, (n,), self._ideal)
        temp = atmosphere.temperature_k(alt) - 273.15
        temp = temp + _noise(self._rng, self.cfg.temperature_noise_degc, (n,), self._ideal)
        return BaroSample(p_hpa, atmosphere.pressure_altitude_m(p_hpa * 100.0), temp)


class Pitot:
    def __init__(self, cfg: PitotConfig, n: int, rng: np.random.Generator, ideal: bool = False):
        self.cfg, self._rng, self._ideal = cfg, rng, ideal

    def sample(self, obs: NDArray[np.float64], params: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,) differential pressure 0.5 rho Va^2 in hPa, rho the dynamics' air density."""
        q = 0.5 * params[:, sd.P_RHO] * obs[:, sd.OBS_VA] ** 2 / 100.0
        return q + _noise(self._rng, self.cfg.noise_hpa, q.shape, self._ideal)


class Gps:
    """Fixes measured with :meth:`measure` become available :attr:`GpsConfig.latency_s` later,
    from :meth:`due` (poll it at the frame rate so the latency is not rounded to the fix rate)."""

    def __init__(
        self, cfg: GpsConfig, n: int, home: GeoOrigin, rng: np.random.Generator,
        ideal: bool = False,
    ):
        self.cfg, self.home, self._rng, self._ideal = cfg, home, rng, ideal
        self._sigma = np.array([cfg.horizontal_sigma_m, cfg.horizontal_sigma_m,
                                cfg.vertical_sigma_m])
        self.error_ned = np.zeros((n, 3)) + _noise(rng, 1.0, (n, 3), ideal) * self._sigma
        self._t_last: float | None = None
        self._queue: deque[tuple[float, GpsSample]] = deque()

    def measure(self, t_s: float, state: NDArray[np.float64], obs: NDArray[np.float64]) -> None:
        c, rng = self.cfg, self._rng
        n = state.shape[0]
        if not self._ideal and self._t_last is not None and t_s > self._t_last:
            a = math.exp(-(t_s - self._t_last) / c.error_time_constant_s)
            self.error_ned = a * self.error_ned + math.sqrt(1.0 - a * a) * self._sigma * (
                rng.standard_normal((n, 3))
            )
        self._t_last = t_s
        pos = state[:, sd.X_PN : sd.X_PD + 1] + self.error_ned
        vel = obs[:, sd.OBS_VN : sd.OBS_VD + 1] + _noise(
            rng, c.velocity_noise_mps, (n, 3), self._ideal
        )
        lat, lon, alt = ned_to_geodetic(self.home, pos[:, 0], pos[:, 1], pos[:, 2])
        fix = GpsSample(
            t_s=t_s, lat_deg=lat, lon_deg=lon, alt_m=alt, vn_mps=vel[:, 0], ve_mps=vel[:, 1],
            vd_mps=vel[:, 2], ground_speed_mps=np.hypot(vel[:, 0], vel[:, 1]),
            course_rad=np.mod(np.arctan2(vel[:, 1], vel[:, 0]), 2.0 * math.pi),
            eph_m=c.horizontal_sigma_m, epv_m=c.vertical_sigma_m,
        )
        self._queue.append((t_s + c.latency_s, fix))

    def due(self, t_s: float) -> list[GpsSample]:
        """Fixes whose latency has elapsed by `t_s`, oldest first."""
        out = []
        while self._queue and self._queue[0][0] <= t_s + 1e-9:
            out.append(self._queue.popleft()[1])
        return out


def hil_gps_fields(fix: GpsSample) -> dict[str, NDArray[np.float64]]:
    """HIL_GPS integer encodings (per UAV arrays): lat/lon degE7, alt mm, velocities cm/s,
    course cdeg (0..35999), eph/epv the configured position sigmas x 100 (MAVLink calls the
    fields HDOP/VDOP x 100; PX4's simulator reads them as cm)."""
    n = fix.lat_deg.shape[0]
    return {
        "lat": np.round(fix.lat_deg * 1e7).astype(np.int64),
        "lon": np.round(fix.lon_deg * 1e7).astype(np.int64),
        "alt": np.round(fix.alt_m * 1000.0).astype(np.int64),
        "vel": np.round(fix.ground_speed_mps * 100.0).astype(np.int64),
        "vn": np.round(fix.vn_mps * 100.0).astype(np.int64),
        "ve": np.round(fix.ve_mps * 100.0).astype(np.int64),
        "vd": np.round(fix.vd_mps * 100.0).astype(np.int64),
        "cog": np.round(np.degrees(fix.course_rad) * 100.0).astype(np.int64) % 36000,
        "eph": np.full(n, round(fix.eph_m * 100.0), dtype=np.int64),
        "epv": np.full(n, round(fix.epv_m * 100.0), dtype=np.int64),
    }


class SensorSuite:
    """All sensors of `n` UAVs, from one configuration and one generator."""

    def __init__(self, cfg: SensorConfig, n: int, home: GeoOrigin, rng: np.random.Generator):
        ideal = cfg.ideal
        self.config = cfg
        self.imu = Imu(cfg.imu, n, rng, ideal)
        self.mag = Magnetometer(cfg.mag, n, rng, ideal)
        self.baro = Barometer(cfg.baro, n, home.alt_m, rng, ideal)
        self.pitot = Pitot(cfg.pitot, n, rng, ideal)
        self.gps = Gps(cfg.gps, n, home, rng, ideal)
