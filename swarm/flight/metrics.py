"""What a sweep keeps of one run: the row of ``runs.csv``.

The formation figures come from :func:`swarm.runs.report.analyse` (the same analysis as every
``summary.json``); the closest approach of two UAVs, in the plane and in 3-D
(:mod:`swarm.runs.closest`), the share of time in a fallback mode and where the formation's centre
ended (the mean position of every UAV over the summary's trailing window: a circle's centre once
it has turned through whole orbits, and the drift in wind) come from the trajectory.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypedDict

import numpy as np

from swarm.runs.closest import closest_of, trajectory_closest
from swarm.runs.summarydoc import Analysis
from swarm.runs.trajectory import Trajectory


class Metrics(TypedDict):
    """The formation columns of a row, in runs.csv's order."""

    d: int
    settled: bool
    settling_time_s: float | None
    sep_error_deg: float | None
    radius_error_m: float | None
    radius_m: float
    analytic_radius_m: float | None
    min_distance_m: float  # the four of swarm.runs.closest.Closest
    min_distance_time_s: float
    min_distance_3d_m: float
    min_distance_3d_time_s: float
    fallback_share: float | None
    end_centre_east_m: float
    end_centre_north_m: float


METRIC_COLUMNS = tuple(Metrics.__annotations__)


def end_centre(traj: Trajectory) -> tuple[float, float]:
    """The mean position of every UAV over the analysis' trailing window (east, north m)."""
    from swarm.runs.report import WINDOW_FRAC, WINDOW_MIN_S

    t = traj.time_s
    window = max(WINDOW_MIN_S, WINDOW_FRAC * float(t[-1] - t[0]))
    last = t >= t[-1] - window
    return float(traj.east_m[last].mean()), float(traj.north_m[last].mean())


def metrics(summary: Analysis, closest: Mapping[str, Any],
            fallback_share: float | None, centre: tuple[float, float]) -> Metrics:
    """The row's formation columns from a summary's `analytic` and `measured` blocks, the
    run's closest approach (:func:`swarm.runs.closest.closest_columns`) and its end centre."""
    meas = summary["measured"]
    ana = summary.get("analytic")
    sep_err = meas.get("separation_error_deg")
    rad_err = meas.get("radius_error_m")
    return {
        "d": int(meas["d"]),
        "settled": bool(meas["settled"]),
        "settling_time_s": meas["settling_time_s"],
        "sep_error_deg": None if sep_err is None else float(max(sep_err)),
        "radius_error_m": None if rad_err is None else float(max(abs(x) for x in rad_err)),
        "radius_m": float(np.mean(meas["radius_m"])),
        "analytic_radius_m": None if ana is None else float(ana["radius_m"]),
        **closest_of(closest),
        "fallback_share": fallback_share,
        "end_centre_east_m": centre[0],
        "end_centre_north_m": centre[1],
    }


def unicycle_metrics(traj: Trajectory, analysis: Analysis,
                     closest: Mapping[str, Any] | None = None) -> Metrics:
    """The row of a unicycle-level run (the fast path and `swarm simulate` alike); `closest`
    when already computed for a batch of runs."""
    if closest is None:
        closest = trajectory_closest(traj)
    return metrics(analysis, closest, fallback_share_of(analysis), end_centre(traj))


def fallback_share_of(summary: Analysis) -> float | None:
    """The share of UAV-time in a fallback mode, from a summary's per-UAV shares (a rig run's
    from its journals; the in-process model's by design: blind without the target)."""
    shares = summary["measured"].get("fallback_share")
    if not isinstance(shares, list) or not shares:
        return None
    return float(np.mean([float(x) for x in shares]))

