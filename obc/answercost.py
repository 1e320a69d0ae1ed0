"""What one answer to the sim costs the OBC process, in CPU microseconds.

An answer is the HIL_ACTUATOR_CONTROLS the OBC sends for a HIL_SENSOR frame. Its cost is the
process's CPU time (user and kernel, this thread) from the previous answer to this one: the
wake-up, the receives, the radio reads, the journal, the sends and the core's own work. The
core's share is the CPU spent inside :meth:`obc.core.ObcCore.on_input` in that interval; the
rest is the process wrapper's. The readings come from the caller (CLOCK_THREAD_CPUTIME_ID in
:mod:`obc.process`): this module only counts them, in a fixed histogram of whole
microseconds, so a long run costs no more memory than a short one.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass

MAX_US = 20_000  # an answer dearer than 20 ms lands in the last bin (counted, value clipped)


@dataclass
class CostHistogram:
    """Counts of whole-microsecond costs; mean from the exact sum, p99 from the bins."""

    bins: array[int]  # typecode "I"
    count: int = 0
    total_us: float = 0.0

    @classmethod
    def empty(cls) -> CostHistogram:
        return cls(array("I", bytes(4 * (MAX_US + 1))))

    def add(self, cost_us: float) -> None:
        self.bins[min(MAX_US, max(0, int(cost_us)))] += 1
        self.count += 1
        self.total_us += cost_us

    def mean_us(self) -> float | None:
        return self.total_us / self.count if self.count else None

    def quantile_us(self, q: float) -> float | None:
        """The smallest whole microsecond at or below which a share `q` of the costs lie."""
        if not self.count:
            return None
        rank = max(1, int(-(-q * self.count // 1)))  # ceil(q * count), at least the first
        seen = 0
        for us, n in enumerate(self.bins):
            seen += n
            if seen >= rank:
                return float(us)
        return float(MAX_US)


@dataclass
class AnswerCost:
    """Per-answer CPU of the whole process and of the core inside it."""

    process: CostHistogram
    core: CostHistogram
    _last_answer_ns: int | None = None
    _core_ns: int = 0

    @classmethod
    def empty(cls) -> AnswerCost:
        return cls(CostHistogram.empty(), CostHistogram.empty())

    def core_ran(self, cpu_ns: int) -> None:
        """The core took `cpu_ns` of CPU for one input since the last answer."""
        self._core_ns += cpu_ns

    def answered(self, now_cpu_ns: int) -> None:
        """An answer went out at this CPU reading. The first only starts the count: before it
        lie the process's start-up and the wait for the first frame, not an answer's work."""
        if self._last_answer_ns is not None:
            self.process.add((now_cpu_ns - self._last_answer_ns) / 1e3)
            self.core.add(self._core_ns / 1e3)
        self._last_answer_ns = now_cpu_ns
        self._core_ns = 0

    def to_dict(self) -> dict[str, float | int | None]:
        mean, core_mean = self.process.mean_us(), self.core.mean_us()
        outside = None
        if mean and core_mean is not None:
            outside = max(0.0, 1.0 - core_mean / mean)
        return {"answers": self.process.count, "mean_us": mean,
                "p99_us": self.process.quantile_us(0.99), "core_mean_us": core_mean,
                "core_p99_us": self.core.quantile_us(0.99), "outside_core_share": outside}
