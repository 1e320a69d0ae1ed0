"""Linux system-call numbers the launcher calls through libc's ``syscall()``.

``sched_setattr(2)`` (the sim's short scheduler slice) has no wrapper in Python's ``os``, so it
is called by number, and the number depends on the architecture: 314 on x86-64
(``arch/x86/entry/syscalls/syscall_64.tbl``), 274 where the kernel uses the generic table
``include/uapi/asm-generic/unistd.h`` (aarch64, the usual companion computer, and riscv64).
On any other architecture the launcher skips the call by design: the short slice only trims
the realtime sim's wake-up latency, nothing depends on it.
"""

from __future__ import annotations

SCHED_SETATTR: dict[str, int] = {"x86_64": 314, "aarch64": 274, "arm64": 274, "riscv64": 274}


def sched_setattr_number(machine: str) -> int | None:
    """The ``sched_setattr`` number for ``platform.machine()``; None where it is not known."""
    return SCHED_SETATTR.get(machine.lower())
