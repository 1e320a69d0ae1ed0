"""What the machine under the tests did while they ran: the share of CPU time the hypervisor
took away (steal, from /proc/stat), which no process of ours can see or make up for."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

STEAL_FIELD = 7  # /proc/stat "cpu" line: user nice system idle iowait irq softirq steal ...
# Of all CPU time over a realtime run: with more stolen, the host and not the rig rules it
# (tests/test_run_multihost_realtime.py gives the runs this bound comes from).
STEAL_MAX = 0.02


def _ticks() -> tuple[int, int]:
    """(steal, all) clock ticks of all CPUs since boot."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    values = [int(v) for v in fields[:8]]  # guest time is counted in user already
    return values[STEAL_FIELD], sum(values)


@dataclass
class StealMeter:
    """`with StealMeter() as m: ...` then `m.fraction`: steal / all CPU time over the block."""

    fraction: float = 0.0
    _start: tuple[int, int] = field(default=(0, 0), repr=False)

    def __enter__(self) -> StealMeter:
        self._start = _ticks()
        return self

    def __exit__(self, *exc: object) -> None:
        steal, total = _ticks()
        elapsed = total - self._start[1]
        self.fraction = (steal - self._start[0]) / elapsed if elapsed > 0 else 0.0
