"""Where a run's files go: one place for the names every process and report uses.

Light on purpose (standard library only): ``swarm obc`` on a companion computer imports it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class RunLayout:
    """Where a run's files go."""

    root: Path

    @property
    def radio_dir(self) -> Path:
        return self.root / "radio"

    def radio_path(self, node: int) -> Path:
        return self.radio_dir / f"radio-{node}"

    def journal(self, uav: int, restart: int = 0) -> Path:
        suffix = "" if restart == 0 else f".r{restart}"
        return self.root / "journal" / f"uav-{uav}{suffix}.journal"

    def params(self, uav: int) -> Path:
        return self.root / "params" / f"uav-{uav}.json"

    def log(self, name: str) -> Path:
        return self.root / "logs" / f"{name}.log"

    @property
    def link_stats(self) -> Path:
        return self.root / "link-stats.json"

    @property
    def config_dir(self) -> Path:
        """Each process's resolved configuration (see :mod:`swarm.scenario.wiring`)."""
        return self.root / "config"

    def make(self) -> None:
        for d in ("journal", "params", "logs", "radio"):
            (self.root / d).mkdir(parents=True, exist_ok=True)


def config_files(directory: Path, n: int) -> dict[str, Path]:
    """The configuration files of a run of `n` UAVs in `directory`, by process name."""
    files = {"sim": directory / "sim.json", "link": directory / "link.json"}
    files.update({f"obc-{uav}": directory / f"obc-{uav}.json" for uav in range(1, n + 1)})
    return files
