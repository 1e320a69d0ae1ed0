"""The launcher's system-call numbers: chosen per architecture, right on this machine."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from swarm.rig import spawner
from swarm.rig.syscalls import sched_setattr_number

# Linux: arch/x86/entry/syscalls/syscall_64.tbl (x86-64) and include/uapi/asm-generic/unistd.h
# (__NR_sched_setattr 274, used by aarch64 and riscv64).
KERNEL = {"x86_64": 314, "aarch64": 274, "riscv64": 274}


@pytest.mark.parametrize("machine", sorted(KERNEL))
def test_sched_setattr_number_per_architecture(machine: str) -> None:
    assert sched_setattr_number(machine) == KERNEL[machine]


@pytest.mark.parametrize("machine", ["armv7l", "i686", "ppc64le", "s390x", "mips64", ""])
def test_an_architecture_without_a_known_number_is_skipped(machine: str) -> None:
    # 32-bit ARM (380), i386 (351), POWER (355), s390 (345) have numbers of their own: no guess
    assert sched_setattr_number(machine) is None


def test_the_launcher_uses_this_machines_number() -> None:
    assert sched_setattr_number(platform.machine()) == spawner._SYS_SCHED_SETATTR


# In a child (it changes its own policy): sched_setattr by number sets SCHED_BATCH, which
# os.sched_getscheduler reads back, so the number is sched_setattr's on this kernel.
CHILD = """
import ctypes, os, struct, sys
number = int(sys.argv[1])
attr = struct.pack("<IIQiIQQQII", 56, os.SCHED_BATCH, 0, 0, 0, 0, 0, 0, 0, 0)
rc = ctypes.CDLL("libc.so.6", use_errno=True).syscall(
    number, 0, ctypes.create_string_buffer(attr, len(attr)), 0)
print(rc, ctypes.get_errno(), os.sched_getscheduler(0))
"""


def test_the_number_is_sched_setattr_on_this_machine() -> None:
    number = sched_setattr_number(platform.machine())
    if number is None:
        pytest.skip(f"no sched_setattr number for {platform.machine()}: the launcher skips it")
    proc = subprocess.run([sys.executable, "-c", CHILD, str(number)], capture_output=True,
                          text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    rc, errno, policy = (int(x) for x in proc.stdout.split())
    assert (rc, errno, policy) == (0, 0, os.SCHED_BATCH)
