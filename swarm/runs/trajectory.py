"""Ground-truth trajectories and their file, ``truth.csv``.

One row per UAV per sample (long format), so a run killed mid-write leaves a readable file up to
its last complete line and a partial last sample is simply dropped:

    time_s,uav,east_m,north_m,alt_m,course_deg,speed_mps
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TRUTH_COLUMNS = ("time_s", "uav", "east_m", "north_m", "alt_m", "course_deg", "speed_mps")
TRUTH_HEADER = ",".join(TRUTH_COLUMNS)


@dataclass(frozen=True)
class Trajectory:
    time_s: np.ndarray  # (T,)
    east_m: np.ndarray  # (T, n)
    north_m: np.ndarray  # (T, n)
    alt_m: np.ndarray  # (T, n)
    course_deg: np.ndarray  # (T, n) compass course, clockwise from north
    speed_mps: np.ndarray  # (T, n) ground speed

    @property
    def n(self) -> int:
        return int(self.east_m.shape[1])

    def __len__(self) -> int:
        return int(self.time_s.shape[0])


def truth_rows(time_s: float, east_m: np.ndarray, north_m: np.ndarray, alt_m: np.ndarray,
               course_rad: np.ndarray, speed_mps: np.ndarray) -> str:
    """CSV lines for one sample of every UAV (course in compass radians)."""
    course = np.degrees(np.mod(course_rad, 2.0 * math.pi))
    return "".join(
        f"{time_s:.3f},{i + 1},{east_m[i]:.4f},{north_m[i]:.4f},{alt_m[i]:.3f},"
        f"{course[i]:.4f},{speed_mps[i]:.4f}\n"
        for i in range(len(east_m))
    )


def write_truth(path: Path, traj: Trajectory) -> None:
    with open(path, "w", encoding="ascii") as f:
        f.write(TRUTH_HEADER + "\n")
        for t in range(len(traj)):
            f.write(truth_rows(float(traj.time_s[t]), traj.east_m[t], traj.north_m[t],
                               traj.alt_m[t], np.radians(traj.course_deg[t]),
                               traj.speed_mps[t]))


class TruthFileError(ValueError):
    """truth.csv is missing or holds no complete sample."""


def read_truth(path: Path, n: int) -> Trajectory:
    """Read truth.csv; malformed lines and an incomplete last sample are skipped."""
    try:
        lines = Path(path).read_text(encoding="ascii", errors="replace").splitlines()
    except OSError as exc:
        raise TruthFileError(f"{path}: cannot read ({exc.strerror})") from None
    if not lines or lines[0].strip() != TRUTH_HEADER:
        raise TruthFileError(f"{path}: not a truth file (first line should be {TRUTH_HEADER!r})")
    samples: dict[float, dict[int, list[float]]] = {}
    for line in lines[1:]:
        parts = line.split(",")
        if len(parts) != len(TRUTH_COLUMNS):
            continue
        try:
            values = [float(p) for p in parts]
        except ValueError:
            continue
        uav = int(values[1])
        if not 1 <= uav <= n or not all(math.isfinite(v) for v in values):
            continue
        samples.setdefault(values[0], {})[uav] = values[2:]
    times = sorted(t for t, rows in samples.items() if len(rows) == n)
    if not times:
        raise TruthFileError(f"{path}: no complete sample of all {n} UAVs")
    cube = np.array([[samples[t][u] for u in range(1, n + 1)] for t in times])  # (T, n, 5)
    return Trajectory(np.array(times), cube[:, :, 0], cube[:, :, 1], cube[:, :, 2],
                      cube[:, :, 3], cube[:, :, 4])
