"""What a run directory holds on disk, per UAV-second of flight: the journals and the ground
truth grow with the run; the rest (plots, summary, JSON side files, logs) is about fixed."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def run_volume(run_dir: Path, n_uavs: int, sim_s: float) -> dict[str, Any]:
    """Bytes of the run directory by kind, and KB (1000 bytes) per UAV-second of sim time."""
    run_dir = Path(run_dir)
    journals = truth = tlogs = other = 0
    for path in run_dir.rglob("*"):
        if not path.is_file() or path.is_symlink():
            continue
        size = path.stat().st_size
        rel = path.relative_to(run_dir).parts
        if rel[0] == "journal":
            journals += size
        elif rel[0] == "tlog":
            tlogs += size
        elif rel == ("truth.csv",):
            truth += size
        else:
            other += size
    uav_s = max(1e-9, n_uavs * sim_s)
    total = journals + truth + tlogs + other
    return {"total_bytes": total, "journal_bytes": journals, "truth_bytes": truth,
            "tlog_bytes": tlogs, "other_bytes": other,
            "total_kb_per_uav_s": total / uav_s / 1e3,
            "journal_kb_per_uav_s": journals / uav_s / 1e3,
            "growing_kb_per_uav_s": (journals + truth + tlogs) / uav_s / 1e3}
