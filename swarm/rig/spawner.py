"""Where the rig's processes run: the :class:`Spawner` the launcher starts them through, and
:class:`Child`, one process as the launcher sees it.

The launcher's supervisor starts, signals and reads every process through these two, whether it
runs on this host (:class:`LocalSpawner`, a Popen child) or on a Dask worker
(:class:`swarm.rig.remote.RemoteRig`, its output coming through a queue); so the supervisor has one
code path for both, and this module, which imports neither, is what they share.

Every child runs in its own session (so a terminal's Ctrl-C reaches only the launcher, which
stops them in order) and is told by the kernel to die if its parent dies (PR_SET_PDEATHSIG),
so no process outlives a run.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import platform
import selectors
import signal
import struct
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Protocol

from swarm.rig.syscalls import sched_setattr_number

_PR_SET_PDEATHSIG = 1
BATCH_NICE = 10  # OBCs and the radio network yield to the sim (raising niceness needs no rights)
SIM_SLICE_NS = 100_000
AUTOGROUP = "/proc/self/autogroup"
_SYS_SCHED_SETATTR = sched_setattr_number(platform.machine())  # None: not set (syscalls.py)
_SCHED_ATTR_SIZE = 56


def die_with_parent() -> None:
    """In a child before exec: a session of its own, and SIGTERM when its parent dies."""
    os.setsid()
    with contextlib.suppress(OSError, AttributeError):  # before exec: no one to tell (no glibc)
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _die_with_parent_batch(group_nice: bool) -> None:
    """Also SCHED_BATCH and nice BATCH_NICE: a woken OBC or radio network does not preempt the
    sim mid-frame, and the sim gets a CPU as soon as it is runnable.

    The sim sends N datagrams per frame; with normal wake-up preemption each sendto hands
    the CPU to the OBC it woke, and the sim's frame, the rig's critical path, takes N context
    switches longer.

    Each child has its own session, so with the kernel's autogroups (on by default in desktop
    and server kernels) each is its own scheduling group, and a nice value only weighs against
    the other processes of its group: against the sim, the group's nice counts (sched(7)).
    With `group_nice` (realtime) the group is niced too, so that the sim takes a CPU from the
    OBCs as soon as a deadline wakes it; in lockstep it would preempt them at every answer
    instead, so not there. The figures: docs/performance.md.
    """
    die_with_parent()
    # Scheduling hints only (the run is correct without them), set before exec: not told.
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    with contextlib.suppress(OSError):
        os.nice(BATCH_NICE)
    if group_nice:
        with contextlib.suppress(OSError), open(AUTOGROUP, "w", encoding="ascii") as f:
            f.write(str(BATCH_NICE))  # a kernel without autogroups has no such file


def _die_with_parent_short_slice() -> None:
    """Also a short scheduler slice (EEVDF custom slice, Linux 6.12+: no rights needed; an
    older kernel ignores it), so that a wake-up preempts what runs instead of waiting for the
    end of its slice: the realtime sim sends each frame on time (docs/performance.md)."""
    die_with_parent()
    if _SYS_SCHED_SETATTR is None:
        return  # an architecture whose system-call number is not known: keep the default slice
    attr = struct.pack("<IIQiIQQQII", _SCHED_ATTR_SIZE, os.SCHED_OTHER, 0, 0, 0,
                       SIM_SLICE_NS, 0, 0, 0, 0)
    with contextlib.suppress(OSError, AttributeError):  # a hint, as in _die_with_parent_batch
        ctypes.CDLL("libc.so.6", use_errno=True).syscall(
            _SYS_SCHED_SETATTR, 0, ctypes.create_string_buffer(attr, len(attr)), 0)


def preexec_for(batch: bool, group_nice: bool, short_slice: bool) -> Callable[[], None]:
    """What a child runs before exec (see :class:`Child`'s fields)."""
    if batch:
        return functools.partial(_die_with_parent_batch, group_nice)
    return _die_with_parent_short_slice if short_slice else die_with_parent


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    log: IO[str] | None = None
    batch: bool = False
    group_nice: bool = False  # with batch: its autogroup niced too
    short_slice: bool = False
    buf: bytearray = field(default_factory=bytearray)
    eof: bool = False

    def start(self) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self.log = open(self.log_path, "a", encoding="utf-8")  # noqa: SIM115 (lives with the child)
        self.proc = subprocess.Popen(
            self.argv, stdout=subprocess.PIPE, stderr=self.log, stdin=subprocess.DEVNULL,
            bufsize=0,
            preexec_fn=self._preexec(),
            env=dict(os.environ, PYTHONUNBUFFERED="1"))

    def _preexec(self) -> Callable[[], None]:
        return preexec_for(self.batch, self.group_nice, self.short_slice)

    @property
    def pid(self) -> int | None:
        return None if self.proc is None else self.proc.pid

    @property
    def started(self) -> bool:
        return self.proc is not None

    @property
    def returncode(self) -> int | None:
        """The exit status once :meth:`alive` or :meth:`wait` saw it end; None before."""
        return None if self.proc is None else self.proc.returncode

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig: int) -> None:
        if self.proc is not None and self.alive():
            with contextlib.suppress(ProcessLookupError):  # it ended since alive()
                os.kill(self.proc.pid, sig)

    def wait(self, timeout: float) -> int | None:
        if self.proc is None:
            return None
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    # stdout is read with os.read into our own buffer: a buffered reader would hide lines
    # from select() once it had read ahead.
    def fileno(self) -> int:
        assert self.proc is not None and self.proc.stdout is not None
        return self.proc.stdout.fileno()

    def wait_readable(self, timeout_s: float) -> bool:
        sel = selectors.DefaultSelector()
        try:
            sel.register(self.fileno(), selectors.EVENT_READ)
            return bool(sel.select(timeout_s))
        finally:
            sel.close()

    def read_some(self) -> bool:
        """Read what is there; False at end of file."""
        try:
            data = os.read(self.fileno(), 65536)
        except BlockingIOError:
            return True
        except (OSError, ValueError):
            data = b""
        if not data:
            self.eof = True
            return False
        self.buf += data
        return True

    def next_line(self) -> str | None:
        at = self.buf.find(b"\n")
        if at < 0:
            if self.eof and self.buf:
                line, self.buf = bytes(self.buf), bytearray()
                return line.decode(errors="replace")
            return None
        line = bytes(self.buf[:at + 1])
        del self.buf[:at + 1]
        return line.decode(errors="replace")

    def drain_lines(self) -> list[str]:
        """Every complete line available now, without waiting."""
        lines = []
        while self.wait_readable(0) and self.read_some():
            pass
        while (line := self.next_line()) is not None:
            lines.append(line)
        return lines

    def close(self) -> None:
        if self.proc is not None and self.proc.stdout is not None:
            self.proc.stdout.close()
        if self.log is not None:
            self.log.close()
            self.log = None



class Spawner(Protocol):
    """Starts the rig's processes somewhere and says where; the supervisor needs nothing else
    to know about the hosts."""

    def child(self, name: str, command: str, config: Path, extra: Sequence[str], log: Path, *,
              batch: bool = False, group_nice: bool = False, short_slice: bool = False,
              restore: Sequence[Path] = ()) -> Child:
        """Process `name`, not started: ``swarm COMMAND --config CONFIG EXTRA...``, stderr to
        `log`; `restore`: files of the run directory (relative paths) it must find in its
        own directory (a restarted OBC's tuned parameters)."""
        ...

    def worker_of(self, name: str) -> str | None:
        """The worker process `name` runs on; None on this host."""
        ...

    def relocate(self, uav: int) -> str | None:
        """The worker UAV `uav`'s OBC restarts on when its own left; None: where it ran."""
        ...

    def tell_sim(self, line: str) -> None:
        """A control line on the sim's stdin (``obc UAV HOST PORT`` after a relocation)."""
        ...

    def close(self) -> None:
        """Release what the run held, once every process has stopped."""
        ...


class LocalSpawner:
    """Every process on this host, in the run directory: nothing moves, nothing is carried."""

    def child(self, name: str, command: str, config: Path, extra: Sequence[str], log: Path, *,
              batch: bool = False, group_nice: bool = False, short_slice: bool = False,
              restore: Sequence[Path] = ()) -> Child:
        # `restore` is in the run directory, where the process runs
        argv = [sys.executable, "-m", "swarm.cli", command, "--config", str(config), *extra]
        return Child(name, argv, log, batch=batch, group_nice=group_nice,
                     short_slice=short_slice)

    def worker_of(self, name: str) -> str | None:
        return None

    def relocate(self, uav: int) -> str | None:
        return None

    def tell_sim(self, line: str) -> None:
        raise RuntimeError("on one host no OBC moves: the sim takes no control lines")

    def close(self) -> None:
        """The children hold their own resources, released as each stops."""
