"""Helpers for the sweep tests: a sweep directory's rows, without where and when they flew."""

from __future__ import annotations

from pathlib import Path

from swarm.sweep import rows
from swarm.sweep import spec as spec_mod


def read_rows(sweep_dir: Path) -> dict[str, dict]:
    spec = spec_mod.load(sweep_dir / "sweep.yaml")
    return rows.RowLog(sweep_dir / "runs.csv", rows.columns(spec.varied_paths)).read()


def intrinsic(table: dict[str, dict]) -> dict[str, dict]:
    """The rows without where and when they were flown."""
    return {rid: {c: v for c, v in r.items() if c not in rows.CIRCUMSTANTIAL}
            for rid, r in table.items()}
