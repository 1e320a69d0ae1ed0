"""Optional profiling of a process: set SWARM_PROFILE=DIR to get DIR/<name>-<pid>.pstats.

The profile's clock is wall time; with SWARM_PROFILE_CLOCK=cpu it is the thread's CPU time
(user and kernel), which a busy machine does not inflate: time spent preempted or waiting in
a poll counts for nothing, so the figures add up to what the process cost.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator


@contextlib.contextmanager
def maybe_profile(name: str) -> Iterator[None]:
    target = os.environ.get("SWARM_PROFILE")
    if not target:
        yield
        return
    import cProfile

    clock = os.environ.get("SWARM_PROFILE_CLOCK", "wall")
    if clock not in ("wall", "cpu"):
        raise SystemExit(f"SWARM_PROFILE_CLOCK={clock!r}: 'wall' or 'cpu'")
    prof = cProfile.Profile(time.thread_time) if clock == "cpu" else cProfile.Profile()
    prof.enable()
    try:
        yield
    finally:
        prof.disable()
        os.makedirs(target, exist_ok=True)
        prof.dump_stats(os.path.join(target, f"{name}-{os.getpid()}.pstats"))
