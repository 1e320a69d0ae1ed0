"""The closest approach of two UAVs over a run, in the plane and in 3-D.

The planar figure is the distance of the ground tracks (what a formation of one altitude would
collide at); the 3-D one adds the altitude difference, so that UAVs stacked in altitude layers
(``agents.altitude``) pass over each other rather than close. Both are minima over the recorded
samples (5 Hz by default), so an approach between two samples can be closer still.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypedDict

import numpy as np

from swarm.runs.trajectory import Trajectory


class Closest(TypedDict):
    """The four figures of one run, as summary.json's `measured` block and a sweep's runs.csv
    name them."""

    min_distance_m: float
    min_distance_time_s: float
    min_distance_3d_m: float
    min_distance_3d_time_s: float


CLOSEST_COLUMNS = tuple(Closest.__annotations__)


def closest_of(columns: Mapping[str, Any]) -> Closest:
    """One run's figures as floats, from :func:`closest_columns` of that run (0-d arrays) or
    of a batch's run (its elements)."""
    return {"min_distance_m": float(columns["min_distance_m"]),
            "min_distance_time_s": float(columns["min_distance_time_s"]),
            "min_distance_3d_m": float(columns["min_distance_3d_m"]),
            "min_distance_3d_time_s": float(columns["min_distance_3d_time_s"])}


def closest_approach(time_s: np.ndarray, east_m: np.ndarray, north_m: np.ndarray,
                     alt_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The smallest distance between any two UAVs over the samples (m), and when (s).

    `east_m`, `north_m` are (T, n) for one run or (T, runs, n) for many; the results are then
    arrays of shape () or (runs,). `alt_m`: the altitudes, of the same shape or one that
    broadcasts against it (one altitude per UAV: (n,) or (runs, n)), for the distance in 3-D;
    None: in the plane. The squared distance of every pair is folded into one running minimum
    per sample, and the sample of the smallest found once at the end.
    """
    n = east_m.shape[-1]
    nearest = np.full(east_m.shape[:-1], np.inf)  # (T, ...) over every pair
    for i in range(n):
        for j in range(i + 1, n):
            de = east_m[..., i] - east_m[..., j]
            dn = north_m[..., i] - north_m[..., j]
            de *= de
            dn *= dn
            de += dn
            if alt_m is not None:
                dh = alt_m[..., i] - alt_m[..., j]
                de += dh * dh
            np.minimum(nearest, de, out=nearest)
    by_run = np.moveaxis(nearest, 0, -1)  # (..., T)
    when = np.argmin(by_run, axis=-1)
    best = np.take_along_axis(by_run, np.expand_dims(when, -1), axis=-1)[..., 0]
    return np.sqrt(best), time_s[when] - time_s[0]


def closest_columns(time_s: np.ndarray, east_m: np.ndarray, north_m: np.ndarray,
                    alt_m: np.ndarray) -> dict[str, np.ndarray]:
    """:data:`CLOSEST_COLUMNS` of one run or many (shapes as :func:`closest_approach`); the
    3-D pass is skipped, its figures the planar ones, where every UAV flies at one altitude."""
    alt = np.asarray(alt_m, dtype=float)
    planar = closest_approach(time_s, east_m, north_m)
    layered = bool(np.ptp(alt, axis=-1).any())
    spatial = closest_approach(time_s, east_m, north_m, alt) if layered else planar
    return dict(zip(CLOSEST_COLUMNS, (*planar, *spatial), strict=True))


def trajectory_closest(traj: Trajectory) -> dict[str, np.ndarray]:
    """One run's :data:`CLOSEST_COLUMNS`, in 3-D from its recorded altitudes."""
    return closest_columns(traj.time_s, traj.east_m, traj.north_m, traj.alt_m)
