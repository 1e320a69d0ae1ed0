"""Settings of the sensor models (:mod:`sim.sensors`), apart so that reading a scenario does
not load the physics kernels. Defaults are Beard & McLain ch. 7 values where the book gives one.
Each field's unit, range and meaning is its declaration (:mod:`wire.settings`): the scenario's
``sensors:`` reader and ``sim.json`` check them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from wire.settings import setting


def _sigma(default: float, doc: str, unit: str) -> float:
    """A noise or bias level: a standard deviation, so never negative."""
    return setting(default, doc, unit=unit, lo=0.0)


@dataclass(frozen=True)
class ImuConfig:
    accel_noise_mps2: float = _sigma(0.0025 * 9.81, "accelerometer white noise (Beard ch. 7)",
                                     "m/s^2")
    accel_bias_mps2: float = _sigma(0.0, "std of the accelerometers' turn-on bias, per axis",
                                    "m/s^2")
    accel_bias_walk: float = _sigma(0.0, "random walk of the accelerometer bias",
                                    "m/s^2/sqrt(s)")
    gyro_noise_rps: float = _sigma(math.radians(0.13), "gyro white noise (Beard ch. 7)",
                                   "rad/s")
    gyro_bias_rps: float = _sigma(math.radians(0.5), "std of the gyros' turn-on bias, per axis",
                                  "rad/s")
    gyro_bias_walk: float = _sigma(0.0, "random walk of the gyro bias", "rad/s/sqrt(s)")


@dataclass(frozen=True)
class MagConfig:
    field_gauss: float = _sigma(0.5, "strength of the earth's field", "G")
    declination_deg: float = setting(0.0, "the field's declination, east of true north",
                                     unit="deg")
    inclination_deg: float = setting(
        60.0, "the field's inclination, positive down (northern hemisphere)", unit="deg")
    noise_gauss: float = _sigma(0.002, "magnetometer white noise", "G")


@dataclass(frozen=True)
class BaroConfig:
    noise_hpa: float = _sigma(0.1, "static pressure white noise (Beard ch. 7: 0.01 kPa)", "hPa")
    bias_hpa: float = _sigma(0.0, "std of the turn-on bias", "hPa")
    temperature_noise_degc: float = _sigma(0.0, "temperature white noise", "degC")


@dataclass(frozen=True)
class PitotConfig:
    noise_hpa: float = _sigma(0.02, "differential pressure white noise (Beard ch. 7: 0.002 kPa)",
                              "hPa")


@dataclass(frozen=True)
class GpsConfig:
    horizontal_sigma_m: float = _sigma(
        0.5, "stationary std of the Gauss-Markov horizontal position error", "m")
    vertical_sigma_m: float = _sigma(1.0, "stationary std of the vertical position error", "m")
    error_time_constant_s: float = setting(  # the error's correlation time divides
        1100.0, "time constant of the position error (Beard ch. 7: k_GPS = 1/1100 s^-1)",
        unit="s", lo=0.0, lo_open=True)
    velocity_noise_mps: float = _sigma(0.05, "velocity white noise", "m/s")
    latency_s: float = _sigma(0.1, "delay of every fix", "s")


@dataclass(frozen=True)
class SensorConfig:
    imu: ImuConfig = field(default_factory=ImuConfig)
    mag: MagConfig = field(default_factory=MagConfig)
    baro: BaroConfig = field(default_factory=BaroConfig)
    pitot: PitotConfig = field(default_factory=PitotConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    ideal: bool = setting(False, "no noise, no bias, no GPS error (latency stays)")
