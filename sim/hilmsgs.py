"""Sensor samples of every UAV turned into the MAVLink HIL messages of :mod:`wire.hil`."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim.sensors import BaroSample, GpsSample, ImuSample, hil_gps_fields
from sim.truth import Truth
from wire import fastmav, hil
from wire.hil import mavlink


def hil_sensor(codec: Any, time_us: int, imu: ImuSample, mag_gauss: NDArray[np.float64],
               baro: BaroSample, diff_pressure_hpa: NDArray[np.float64]) -> list[bytes]:
    """One packed HIL_SENSOR per UAV."""
    acc = imu.accel_mps2.tolist()
    gyr = imu.gyro_rps.tolist()
    mag = mag_gauss.tolist()
    p_abs = baro.abs_pressure_hpa.tolist()
    p_alt = baro.pressure_alt_m.tolist()
    temp = baro.temperature_degc.tolist()
    dp = diff_pressure_hpa.tolist()
    return [fastmav.pack_hil_sensor(codec, time_us, *acc[i], *gyr[i], *mag[i], p_abs[i], dp[i],
                                    p_alt[i], temp[i], hil.FIELDS_ALL, 0)
            for i in range(len(acc))]


def hil_gps(fix: GpsSample) -> list[mavlink.MAVLink_hil_gps_message]:
    """One HIL_GPS per UAV; ``time_usec`` is the fix's time of validity (before its latency)."""
    f = {k: v.tolist() for k, v in hil_gps_fields(fix).items()}
    t = int(round(fix.t_s * 1e6))
    return [mavlink.MAVLink_hil_gps_message(
        t, 3, f["lat"][i], f["lon"][i], f["alt"][i], f["eph"][i], f["epv"][i], f["vel"][i],
        f["vn"][i], f["ve"][i], f["vd"][i], f["cog"][i] if f["vel"][i] >= 10 else 65535, 12,
        0, 0) for i in range(len(f["lat"]))]


def landing_target(time_us: int, bearing_cw_rad: float, depression_rad: float,
                   range_m: float) -> mavlink.MAVLink_landing_target_message:
    return mavlink.MAVLink_landing_target_message(
        time_us, 0, mavlink.MAV_FRAME_BODY_FRD, bearing_cw_rad, depression_rad, range_m,
        0.0, 0.0)


def target_bearings(truth: Truth, target_en_m: tuple[float, float] | list[float]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(bearing from the nose, clockwise, in [-pi, pi); depression; horizontal range)."""
    dn = target_en_m[1] - truth.north_m
    de = target_en_m[0] - truth.east_m
    los_compass = np.arctan2(de, dn)
    bearing = np.mod(los_compass - truth.yaw_rad + np.pi, 2 * np.pi) - np.pi
    rng = np.hypot(dn, de)
    depression = np.arctan2(-truth.down_m, np.maximum(rng, 1e-6))
    return bearing, depression, rng
