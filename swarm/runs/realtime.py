"""Whether a realtime run held real time: the verdict from the sim's counts and the CPU time
the machine's host took away (steal), a pure function of them.

A run did not hold real time when more than :data:`MISSED_MAX` of its frames went out more
than a frame period late (the sim itself fell behind), or more than :data:`LATE_MAX` of the
OBCs' answers came after the frame they were due for (the OBCs fell behind: each late answer
acts a frame later than in lockstep and moves that UAV's radio broadcast into another UAV's
frame), or the host took more than :data:`STEAL_MAX` of the CPU (no process of the run can
see or make up for that). The figures behind each bound are in docs/runs.md (Real time held).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from swarm.runs.summarydoc import Realtime

# Of the frames. Realtime runs that kept up missed none of 3000-15 000, at N = 100 one of 3000
# (0.03 %, an isolated stall); the 30-UAV run at 2.7 % steal missed 11 of 6000 (0.18 %), and
# 50 UAVs at 1x, whose formation broke, up to 6 of 3750 (0.16 %).
MISSED_MAX = 0.001
# Of the OBCs' answers (frames x UAVs). 50 UAVs at 1x, whose formation broke in three of five
# runs, had 1.1-3.5 % late; 30 UAVs over two hosts that kept the frame schedule 0.002-0.49 %;
# 50 UAVs at half speed none.
LATE_MAX = 0.005
# Of all CPU time: seven 30-UAV runs at 0-2.6 % steal kept the schedule, runs at 2.7 % and
# more did not (tests/test_run_multihost_realtime.py).
STEAL_MAX = 0.02
LOCKSTEP = "lockstep"
ADVICE = ("fly it at a lower --speed, with fewer UAVs per host, or spread over more hosts "
          "(--scheduler)")


@dataclass(frozen=True)
class Verdict:
    """summary.json's ``realtime`` block. ``held`` is None when the question does not arise
    (lockstep) or cannot be answered (no counts)."""

    held: bool | None
    missed_frames: int | None
    late_answer_share: float | None
    steal_share: float | None
    reason: str

    def to_dict(self) -> Realtime:
        return {"held": self.held, "missed_frames": self.missed_frames,
                "late_answer_share": self.late_answer_share, "steal_share": self.steal_share,
                "reason": self.reason}


def judge(lockstep: bool, counters: dict[str, Any] | None, n_uavs: int,
          steal_share: float | None) -> Verdict:
    """The verdict on a run from the sim's counters (``frames``, ``missed_frames``,
    ``late_answers``), its number of UAVs and the steal share over the run (None: unknown)."""
    if not isinstance(counters, dict) or not counters.get("frames"):
        return Verdict(None, None, None, steal_share,
                       LOCKSTEP if lockstep else "no sim counters (the run ended before "
                       "the launcher wrote them)")
    frames = int(counters["frames"])
    missed = int(counters.get("missed_frames", 0))
    late = int(counters.get("late_answers", 0)) / max(1, n_uavs * frames)
    if lockstep:
        return Verdict(None, missed, late, steal_share, LOCKSTEP)
    over = []
    if missed > MISSED_MAX * frames:
        over.append(f"{missed} of {frames} frames went out more than a frame period late "
                    f"(more than {MISSED_MAX:.1%})")
    if late > LATE_MAX:
        over.append(f"{late:.2%} of the OBCs' answers came a frame late "
                    f"(more than {LATE_MAX:.1%})")
    if steal_share is not None and steal_share > STEAL_MAX:
        over.append(f"the machine's host took {steal_share:.1%} of the CPU (steal, more "
                    f"than {STEAL_MAX:.0%})")
    if over:
        return Verdict(False, missed, late, steal_share, "; ".join(over))
    steal = "unknown" if steal_share is None else f"{steal_share:.1%}"
    return Verdict(True, missed, late, steal_share,
                   f"{missed} of {frames} frames missed, {late:.2%} of answers late, "
                   f"steal {steal}: within the bounds")
