"""The share of CPU time the machine's host (a VM's hypervisor) took away over a stretch of
wall time: steal time, from /proc/stat, which no process of ours can see or make up for."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

PROC_STAT = Path("/proc/stat")
STEAL_FIELD = 7  # the "cpu" line: user nice system idle iowait irq softirq steal ...


def ticks(stat: Path = PROC_STAT) -> tuple[int, int] | None:
    """(steal, all) clock ticks of all CPUs since boot; None without a readable /proc/stat
    (not Linux)."""
    try:
        fields = stat.read_text(encoding="ascii").splitlines()[0].split()[1:]
        values = [int(v) for v in fields[:8]]  # guest time is counted in user already
    except (OSError, IndexError, ValueError):
        return None
    return (values[STEAL_FIELD], sum(values)) if len(values) == 8 else None


def share(start: tuple[int, int] | None, end: tuple[int, int] | None) -> float | None:
    """Steal over all CPU time between two readings of :func:`ticks` (None: unknown)."""
    if start is None or end is None or end[1] <= start[1]:
        return None
    return (end[0] - start[0]) / (end[1] - start[1])


@dataclass
class StealMeter:
    """``with StealMeter() as m: ...`` then ``m.fraction``: the steal share over the block
    (None when it cannot be read)."""

    fraction: float | None = None
    _start: tuple[int, int] | None = field(default=None, repr=False)

    def __enter__(self) -> StealMeter:
        self._start = ticks()
        return self

    def __exit__(self, *exc: object) -> None:
        self.fraction = share(self._start, ticks())
