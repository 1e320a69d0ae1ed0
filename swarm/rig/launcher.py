"""`swarm run`: start the rig's processes, wire them, supervise them, report the run.

Order of start: the radio network (it creates the radios' serial ports), the OBCs (each binds
its ports and says READY), the sim last (it owns the clock). Order of stop: the sim, the OBCs,
the radio network. Every child runs in its own session (so a terminal's Ctrl-C reaches only the
launcher, which stops them in order) and is told by the kernel to die if the launcher dies
(PR_SET_PDEATHSIG), so no process outlives a run.

Supervision: an OBC that exits is restarted; one the sim reports absent (no lockstep answer)
for longer than `supervision.hang_timeout` is killed and restarted; at most
`supervision.max_restarts` times per UAV. Restarted OBCs restore their tuned parameters from
``params/`` and keep a new journal (``uav-N.rK.journal``). Everything is recorded in
``events.json`` and in summary.json's ``supervision`` block.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import json
import math
import os
import platform
import selectors
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from obc import formation, provenance
from obc.process import WRITE_FAILED
from swarm.errors import Interrupted, UsageError, UserError
from swarm.progress import ProgressLine
from swarm.rig.steal import StealMeter
from swarm.rig.syscalls import sched_setattr_number
from swarm.runlayout import RunLayout, config_files
from swarm.runs import rundir
from swarm.scenario.model import Scenario
from swarm.scenario.wiring import Resolved, RunOptions, gcs_node

if TYPE_CHECKING:
    from swarm.rig.remote import RemoteRig

START_TIMEOUT_S = 30.0
STOP_GRACE_S = 5.0
# A group stopping at once shares the cores: each process of it adds this to the group's grace
# (100 OBCs flushing their journals on two loaded cores took more than 5 s).
STOP_GRACE_PER_PROCESS_S = 0.25
MISSED_EVENT_EVERY_S = 5.0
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


def _write_atomically(path: Path, text: str) -> None:
    """A file readers never see half-written (they see the old one or the new one); OSError
    when it cannot be written (the old one stays)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(text + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):  # never written, or as gone: the error is raised
            tmp.unlink()
        raise


def check_ports_free(scn: Scenario) -> None:
    """Refuse a run whose UDP ports are taken, naming the scenario field."""
    for what, port in scn.ports.all_udp(scn.n).items():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind((scn.ports.host, port))
        except OSError as exc:
            raise UsageError(f"{scn.source}: {what}: port {port} on {scn.ports.host} cannot be "
                             f"used ({exc.strerror}); choose free ports (ports: section or "
                             "--port-offset)") from None
        finally:
            s.close()


@dataclass
class Child:
    name: str
    argv: list[str]
    log_path: Path
    proc: subprocess.Popen[bytes] | None = None
    log: IO[str] | None = None
    started_wall: float = 0.0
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
        self.started_wall = time.monotonic()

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
        if self.alive():
            with contextlib.suppress(ProcessLookupError):  # it ended since alive()
                os.kill(self.proc.pid, sig)  # type: ignore[union-attr]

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


def _read_line(child: Child, timeout_s: float) -> str | None:
    """One line of a child's stdout within `timeout_s`, None on timeout or exit."""
    deadline = time.monotonic() + timeout_s
    while True:
        line = child.next_line()
        if line is not None:
            return line
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not child.wait_readable(remaining):
            return None
        if not child.read_some():
            return child.next_line()


@dataclass
class Supervisor:
    scn: Scenario
    layout: RunLayout
    opts: RunOptions
    children: dict[str, Child] = field(default_factory=dict)
    restarts: dict[str, int] = field(default_factory=dict)  # by process name
    absent_since: dict[int, float] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    last_status: dict[str, Any] = field(default_factory=dict)
    sim_result: dict[str, Any] | None = None
    radios: dict[int, str] = field(default_factory=dict)
    history: list[tuple[float, list[list[float]]]] = field(default_factory=list)
    interrupted: bool = False
    write_failed: str | None = None  # the first file of the run that could not be written
    missed_reported: int = 0  # realtime frames sent late, as far as events.json says
    missed_reported_at: float = -math.inf  # monotonic s
    resolved: Resolved | None = None  # what the processes were started with
    remote: RemoteRig | None = None  # spread over a Dask cluster's workers (swarm.rig.remote)

    def _write(self, path: Path, text: str) -> None:
        """Write one of the launcher's files; a failure (a full disk) stops the run."""
        try:
            _write_atomically(path, text)
        except OSError as exc:
            self._failed(f"cannot write {path}: {exc.strerror or exc}")

    def _failed(self, what: str) -> None:
        if self.write_failed is None:
            self.write_failed = what

    # -- argv of each process ------------------------------------------------------------------
    def _swarm(self, *args: str) -> list[str]:
        return [sys.executable, "-m", "swarm.cli", *args]

    def _child(self, name: str, command: str, *extra: str, batch: bool = False,
               group_nice: bool = False, short_slice: bool = False) -> Child:
        """Process `name`: ``swarm COMMAND --config FILE EXTRA...`` with its resolved
        configuration file (see swarm.scenario.wiring), here or, spread over hosts, on its
        worker."""
        config = config_files(self.layout.config_dir, self.scn.n)[name]
        log = self.layout.log(name)
        if self.remote is not None:
            return self.remote.child(name, command, config, extra, log, batch=batch,
                                     group_nice=group_nice, short_slice=short_slice)
        return Child(name, self._swarm(command, "--config", str(config), *extra), log,
                     batch=batch, group_nice=group_nice, short_slice=short_slice)

    def _obc_child(self, uav: int) -> Child:
        name = f"obc-{uav}"
        params = self.layout.params(uav)
        if self.remote is not None and params.exists():  # tuned live: restored on its host
            self.remote.carry(name, params.relative_to(self.layout.root), params.read_bytes())
        return self._child(name, "obc", "--restart", str(self.restarts.get(name, 0)),
                           batch=True, group_nice=not self.opts.lockstep)

    def _event(self, what: str, **fields: Any) -> None:
        ev = {"wall_s": round(time.time(), 3), "sim_t": self.last_status.get("t"),
              "event": what, **fields}
        self.events.append(ev)
        self._write(self.layout.root / "events.json", json.dumps(self.events, indent=1))

    # -- start ---------------------------------------------------------------------------------
    def start(self) -> None:
        scn = self.scn
        self._start_link()
        for uav in range(1, scn.n + 1):
            child = self._obc_child(uav)
            self.children[child.name] = child
            child.start()
        for uav in range(1, scn.n + 1):
            self._await_ready(self.children[f"obc-{uav}"])
        # In realtime the sim must wake on time at each frame's deadline; in lockstep it would
        # only preempt the OBCs for each answer.
        sim = self._child("sim", "sim", short_slice=not self.opts.lockstep)
        self.children["sim"] = sim
        sim.start()
        # on a worker the pid comes a moment later, with the worker's first message
        deadline = time.monotonic() + START_TIMEOUT_S
        while sim.pid is None and sim.alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        self._event("started", process="sim", pid=sim.pid, **self._where(sim))
        self.write_endpoints()

    def _start_link(self) -> None:
        scn = self.scn
        # In realtime the radio network dates what each OBC writes by when it reads it: run
        # as the sim does (niced, it reads the ports in bunches, and the writes it read
        # together collide on air).
        link = self._child("link", "link", batch=self.opts.lockstep,
                           short_slice=not self.opts.lockstep)
        self.children["link"] = link
        link.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        radios: dict[int, str] = {}
        while len(radios) < scn.n + 1:
            line = _read_line(link, max(0.0, deadline - time.monotonic()))
            if line is None:
                raise UsageError(f"the radio network did not start (see {link.log_path})")
            parts = line.split()
            if len(parts) >= 4 and parts[0] == "radio":
                radios[int(parts[1])] = parts[3]
        if self.resolved is not None and self.resolved.hosts is not None:
            # the ports it printed are on its host; other hosts open them over TCP
            radios = {node: self.resolved.radio_url(node) for node in radios}
        self.radios = radios
        self._event("started", process="link", pid=link.pid, **self._where(link))

    def _restart_link(self, why: str) -> None:
        old = self.children["link"]
        old.close()
        count = self.restarts.get("link", 0)
        if not self.scn.supervision.restart or count >= self.scn.supervision.max_restarts:
            self._event("given-up", process="link", reason=why, restarts=count)
            return
        self.restarts["link"] = count + 1
        try:
            self._start_link()
        except UsageError as exc:
            self._event("restart-failed", process="link", reason=str(exc))
            return
        self._event("restarted", process="link", reason=why, restart=count + 1,
                    pid=self.children["link"].pid)
        self.write_endpoints()

    def _await_ready(self, child: Child) -> None:
        line = _read_line(child, START_TIMEOUT_S)
        if line is None or line.strip() != "READY":
            raise UsageError(f"{child.name} did not start (see {child.log_path})")
        self._event("started", process=child.name, pid=child.pid, **self._where(child))

    def _where(self, child: Child) -> dict[str, str]:
        """The worker a process runs on, for its events (nothing when all run here)."""
        return {} if self.remote is None else {"worker": self.remote.worker_of(child.name)}

    def write_endpoints(self) -> None:
        p = self.scn.ports
        hosts = None if self.resolved is None else self.resolved.hosts
        rig = p.host if hosts is None else hosts.rig
        doc: dict[str, Any] = {
            "uavs": [{"uav": i, "sysid": i, "compid": 1,
                      "gcs_udp": f"{p.host if hosts is None else hosts.obc(i)}:"
                                 f"{p.obc_gcs_base + i}",
                      "radio": self.radios.get(i)} for i in range(1, self.scn.n + 1)],
            "ground_station_radio": self.radios.get(gcs_node(self.scn)),
            "sim_udp": f"{rig}:{p.sim}",
            "link_feed_udp": f"{rig}:{p.link_feed}",
            "pids": {name: c.pid for name, c in self.children.items()},
        }
        if self.remote is not None:  # the pids are on these workers
            doc["workers"] = {name: self.remote.worker_of(name) for name in self.children}
        self._write(self.layout.root / "endpoints.json", json.dumps(doc, indent=2))

    # -- supervise -----------------------------------------------------------------------------
    def _restart_obc(self, uav: int, why: str) -> None:
        name = f"obc-{uav}"
        old = self.children[name]
        if old.alive():
            old.signal(signal.SIGKILL)
            old.wait(2.0)
        old.close()
        count = self.restarts.get(name, 0)
        if not self.scn.supervision.restart or count >= self.scn.supervision.max_restarts:
            self._event("given-up", process=name, reason=why, restarts=count)
            return
        self.restarts[name] = count + 1
        if self.remote is not None:
            self._follow_worker(uav)
        child = self._obc_child(uav)
        self.children[name] = child
        try:
            child.start()
            self._await_ready(child)
        except UsageError as exc:
            self._event("restart-failed", process=name, reason=str(exc))
            return
        self._event("restarted", process=name, reason=why, restart=count + 1, pid=child.pid,
                    **self._where(child))
        self.absent_since.pop(uav, None)
        self.write_endpoints()

    def _follow_worker(self, uav: int) -> None:
        """Spread over hosts: an OBC whose worker left the cluster restarts on another worker
        (swarm.rig.remote.RemoteRig.relocate); its configuration then binds that host and the sim
        is told where it listens."""
        from obc.config import KIND as OBC_KIND
        from swarm.rig.remote import RemoteChild
        from swarm.scenario.placement import host_of
        from wire import configfile

        assert self.remote is not None and self.resolved is not None
        hosts = self.resolved.hosts
        worker = self.remote.relocate(uav)
        if worker is None or hosts is None:
            return
        host = host_of(worker)
        old = self.resolved.obcs[uav - 1]
        ends = dataclasses.replace(old.endpoints, hil_bind=(host, old.endpoints.hil_bind[1]),
                                   gcs_bind=(host, old.endpoints.gcs_bind[1]))
        new = dataclasses.replace(old, endpoints=ends)
        self.resolved = dataclasses.replace(
            self.resolved,
            obcs=tuple(new if i == uav else c for i, c in enumerate(self.resolved.obcs, 1)),
            hosts=dataclasses.replace(hosts, obcs=tuple(
                host if i == uav else h for i, h in enumerate(hosts.obcs, 1))))
        try:
            configfile.write(config_files(self.layout.config_dir, self.scn.n)[f"obc-{uav}"],
                             OBC_KIND, new)
        except OSError as exc:
            self._failed(f"cannot write the configuration of obc-{uav}: {exc.strerror or exc}")
            return
        sim = self.children.get("sim")
        if isinstance(sim, RemoteChild):
            sim.send_line(f"obc {uav} {host} {ends.hil_bind[1]}")
        self._event("moved", process=f"obc-{uav}", worker=worker)

    def _on_sim_line(self, line: str) -> None:
        try:
            msg = json.loads(line)
        except ValueError:
            return
        if "result" in msg:
            self.sim_result = msg["result"]
            if isinstance(self.sim_result, dict):  # the last ones, not held back by the rate
                counters = self.sim_result.get("counters") or {}
                self._note_missed(counters.get("missed_frames"), now=math.inf)
            if isinstance(self.sim_result, dict) and self.sim_result.get("write_failed"):
                self._failed(str(self.sim_result["write_failed"]))
            return
        self.last_status = msg
        self._note_missed(msg.get("missed"))
        if "pos" in msg:
            self.history.append((msg["t"], msg["pos"]))
            if len(self.history) > 400:
                del self.history[:100]
        event = msg.get("event")
        if isinstance(event, dict):
            uav = event.get("uav")
            name = f"obc-{uav}" if uav is not None else str(event.get("process"))
            if event.get("event") == "timeout":
                if uav is not None:
                    self.absent_since.setdefault(uav, time.monotonic())
                self._event("absent", process=name, sim_t=event.get("t"))
            elif event.get("event") == "answering":
                self.absent_since.pop(uav, None)
                self._event("answering", process=name)

    def _note_missed(self, missed: Any, now: float | None = None) -> None:
        """Realtime frames the sim sent late become events (what a ground station shows),
        at most one per MISSED_EVENT_EVERY_S so a machine that cannot keep up does not
        rewrite events.json at the status rate."""
        if not isinstance(missed, int) or missed <= self.missed_reported:
            return
        now = time.monotonic() if now is None else now
        if now - self.missed_reported_at < MISSED_EVENT_EVERY_S:
            return
        self._event("missed-frames", process="sim", frames=missed - self.missed_reported,
                    total=missed)
        self.missed_reported, self.missed_reported_at = missed, now

    def settled_now(self) -> bool:
        """A quick live check: one radius and steady separations over the last ~30 s."""
        if len(self.history) < 2:
            return False
        t_last, pos_last = self.history[-1]
        old = [h for h in self.history if h[0] <= t_last - 30.0]
        if not old:
            return False
        _, pos_old = old[-1]
        tgt = self.scn.target_en_m
        a = np.asarray(pos_last)
        b = np.asarray(pos_old)
        m1 = formation.measure(a[:, 0], a[:, 1], tgt)
        m0 = formation.measure(b[:, 0], b[:, 1], tgt)
        r = m1.radii_m
        dsep = np.degrees(np.abs(np.angle(np.exp(1j * (m1.separations_rad
                                                        - m0.separations_rad)))))
        return bool(r.max() - r.min() < 0.02 * r.mean() and dsep.max() < 2.0 and m1.d >= 1)

    def supervise(self, progress: ProgressLine) -> None:
        sim = self.children["sim"]
        duration = self.opts.duration_s or self.scn.duration_s
        while True:
            if not sim.eof and sim.wait_readable(0.2):
                sim.read_some()
            for line in iter(sim.next_line, None):
                self._on_sim_line(line)
            if not sim.alive():
                for line in sim.drain_lines():
                    self._on_sim_line(line)
                code = sim.returncode
                if self.sim_result is None or code != 0:
                    self._event("exited", process="sim", code=code)
                return
            for uav in range(1, self.scn.n + 1):
                child = self.children[f"obc-{uav}"]
                if not child.alive() and uav not in self._given_up():
                    failed = [line.split(None, 1)[1].strip() for line in child.drain_lines()
                              if line.startswith(WRITE_FAILED + " ")]
                    if failed:  # a full disk: a restarted OBC could not journal either
                        self._failed(failed[0])
                    self._event("exited", process=child.name, code=child.returncode)
                    if not failed:
                        self._restart_obc(uav, "exited")
                elif uav in self.absent_since and time.monotonic() - self.absent_since[uav] \
                        > self.scn.supervision.hang_timeout_s and uav not in self._given_up():
                    self._restart_obc(uav, "hung")
            if self.write_failed is not None:
                self._event("write-failed", reason=self.write_failed)
                return
            link = self.children["link"]
            if not link.alive() and "link" not in self._given_up_names():
                self._event("exited", process="link", code=link.returncode)
                self._restart_link("exited")
            st = self.last_status
            absent = st.get("absent") or []
            progress.show(
                f"{self.scn.name}: t = {st.get('t', 0.0):7.1f} / {duration:g} s   "
                f"RTF {st.get('rtf', 0.0):5.1f}x   settled: "
                f"{'yes' if self.settled_now() else 'no '}"
                + (f"   absent: {absent}" if absent else "")
                + (f"   frames missed: {st['missed']}" if st.get("missed") else ""))

    def _given_up_names(self) -> set[str]:
        return {e["process"] for e in self.events if e["event"] == "given-up"}

    def _given_up(self) -> set[int]:
        return {int(name.split("-")[1]) for name in self._given_up_names()
                if name.startswith("obc-")}

    # -- stop ----------------------------------------------------------------------------------
    def stop_all(self) -> None:
        """SIGTERM in order (sim, OBCs, radio network), each group given time to exit."""
        groups = [["sim"], [f"obc-{i}" for i in range(1, self.scn.n + 1)], ["link"]]
        for group in groups:
            children = [self.children[name] for name in group if name in self.children]
            for child in children:
                child.signal(signal.SIGTERM)
            deadline = time.monotonic() + STOP_GRACE_S + STOP_GRACE_PER_PROCESS_S * len(children)
            for child in children:
                if child.wait(max(0.0, deadline - time.monotonic())) is None:
                    child.signal(signal.SIGKILL)
                    child.wait(2.0)
                if child.name == "sim" and self.sim_result is None and child.started:
                    for line in child.drain_lines():
                        self._on_sim_line(line)
                child.close()


def run(scn: Scenario, out: Path, opts: RunOptions) -> dict[str, Any]:
    """Run the whole rig; returns summary.json's content."""
    from swarm.scenario.wiring import radio_plan, resolve, with_designed_autopilot

    scn.require_system_ids()
    warning = radio_plan(scn).warning()
    if warning:  # said before anything starts: the run goes on, its report will show it
        print(f"swarm run: warning: {warning}", file=sys.stderr, flush=True)
    scn = with_designed_autopilot(scn)
    if opts.scheduler is not None:
        return _run_on_cluster(scn, out, opts)
    if scn.placement:
        print("swarm run: warning: placement: pins UAVs to the workers of a cluster "
              "(--scheduler); on one host every process runs here", file=sys.stderr, flush=True)
    resolved = resolve(scn, opts, out)  # the one place ports, gains and paths are decided
    check_ports_free(resolved.scenario)
    layout = _prepare(out, scn, resolved)
    return _supervised(Supervisor(resolved.scenario, layout, opts, resolved=resolved))


def _prepare(out: Path, scn: Scenario, resolved: Resolved) -> RunLayout:
    """The run directory, with every process's configuration file in it."""
    from swarm.scenario.wiring import write_configs

    try:
        out = rundir.prepare(out, scn)
        layout = RunLayout(out)
        layout.make()
        write_configs(resolved, layout.config_dir)
    except OSError as exc:
        raise UserError(f"cannot write {exc.filename or out}: {exc.strerror}") from None
    return layout


def _run_on_cluster(scn: Scenario, out: Path, opts: RunOptions) -> dict[str, Any]:
    """The rig on the workers of the Dask cluster at ``opts.scheduler`` (swarm.rig.remote):
    placed by swarm.scenario.placement, each process binding its worker's address; every process
    writes in a directory of its own host, shipped into `out` as it goes."""
    from swarm.rig import remote
    from swarm.scenario.placement import UnknownWorker, host_of, pins_by_address, place
    from swarm.scenario.wiring import HostAddresses, resolve

    assert opts.scheduler is not None
    if scn.signing.key_file is None:
        print("swarm run: warning: a swarm spread over hosts without a signing key: any host "
              "that reaches the OBCs can change their parameters (signing: in the scenario)",
              file=sys.stderr, flush=True)
    client = remote.connect(opts.scheduler)
    rig = None
    try:
        workers = remote.workers_of(client)
        if not workers:
            raise UserError(f"--scheduler {opts.scheduler}: the cluster has no workers")
        try:
            pinned = pins_by_address(scn.placement, remote.worker_names(client))
        except UnknownWorker as exc:
            raise UsageError(f"{scn.source}: placement.{exc.name}: no worker of that name in "
                             f"the cluster at {opts.scheduler} (it has "
                             f"{', '.join(exc.known) or 'none'})") from None
        placement = place(scn.n, workers, pinned)
        hosts = HostAddresses(host_of(placement.rig),
                              tuple(host_of(w) for w in placement.obcs))
        # every path relative: each process writes in its own directory on its host
        resolved = resolve(scn, opts, Path("."), hosts)
        layout = _prepare(out, scn, resolved)
        rig = remote.RemoteRig(client, placement, layout.root)
        sup = Supervisor(resolved.scenario, layout, opts, resolved=resolved, remote=rig)
        summary = _supervised(sup, after_stop=rig.close)
    finally:
        if rig is None:
            client.close()
    if rig.problem is not None:
        print(f"swarm run: warning: {rig.problem}", file=sys.stderr, flush=True)
    return summary


def _supervised(sup: Supervisor, after_stop: Callable[[], None] | None = None
                ) -> dict[str, Any]:
    """Start, supervise and stop the rig (Ctrl-C and SIGTERM stop it in order); summary."""
    opts = sup.opts
    progress = ProgressLine(enabled=False if opts.quiet else None)
    previous = signal.getsignal(signal.SIGINT)

    def on_interrupt(signum: int, frame: Any) -> None:
        sup.interrupted = True
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_interrupt)
    signal.signal(signal.SIGTERM, on_interrupt)
    wall0 = time.monotonic()
    with StealMeter() as steal:
        try:
            sup.start()
            sup.supervise(progress)
        except KeyboardInterrupt:
            sup._event("interrupted")
        finally:
            progress.done()
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            sup.stop_all()
            if after_stop is not None:
                after_stop()
            signal.signal(signal.SIGINT, previous)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    wall = time.monotonic() - wall0
    return finish(sup, wall, steal.fraction)


def finish(sup: Supervisor, wall_s: float, steal_share: float | None = None) -> dict[str, Any]:
    """run.json and sim-result.json, then summary.json; `steal_share`: of this host's CPU
    time over the run (swarm.rig.steal), for the summary's realtime verdict."""
    out = sup.layout.root
    run_info = {
        "mode": "lockstep" if sup.opts.lockstep else f"realtime x{sup.opts.speed_factor:g}",
        "provenance": provenance.current().to_dict(),
        "steal_share": steal_share,
        "wall_time_s": wall_s,
        "processes": {name: {"pid": c.pid, "exit_code": c.returncode}
                      | ({} if sup.remote is None else {"worker": sup.remote.worker_of(name)})
                      for name, c in sup.children.items()},
        "restarts": dict(sup.restarts),
        "interrupted": sup.interrupted,
    }
    if sup.write_failed is not None:
        run_info["write_failed"] = sup.write_failed
    sup._write(out / rundir.RUN_FILE, json.dumps(run_info, indent=2))
    if sup.sim_result is not None:
        sup._write(out / rundir.SIM_RESULT_FILE, json.dumps(sup.sim_result, indent=2))
    try:
        summary = rundir.summarize(out, sup.scn)
    except rundir.RunDirError as exc:
        if sup.write_failed is not None:
            raise _stopped(sup) from None
        if sup.interrupted:
            raise Interrupted(f"interrupted before the first ground-truth samples; every "
                              f"process stopped; logs in {out}") from None
        raise UsageError(f"{out}: {exc}") from None
    except rundir.RunDirWriteError as exc:
        sup._failed(str(exc))
    if sup.write_failed is not None:
        raise _stopped(sup)
    return summary


def _stopped(sup: Supervisor) -> UserError:
    """The one line of a run stopped by a file it could not write."""
    # the sim's own last time when it reported one: status lines are rate-limited, and the
    # sim flies on until it is told to stop after an OBC's journal failed first
    final = sup.sim_result.get("t") if isinstance(sup.sim_result, dict) else None
    t = final if isinstance(final, int | float) else sup.last_status.get("t")
    when = f" at sim time {t:.1f} s" if isinstance(t, int | float) else ""
    return UserError(f"{sup.write_failed}; the run stopped{when}; every file written before "
                     f"is readable (swarm report {sup.layout.root} works on what is there)")
