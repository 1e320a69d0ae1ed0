"""`swarm run`: start the rig's processes, wire them, supervise them, report the run.

Order of start: the radio network (it creates the radios' serial ports), the OBCs (each binds
its ports and says READY), the sim last (it owns the clock). Order of stop: the sim, the OBCs,
the radio network. The processes run on this host or on a Dask cluster's workers, whichever
:class:`~swarm.rig.spawner.Spawner` the run is given (:mod:`swarm.rig.cluster` gives the cluster's);
every one of them dies with its parent (swarm.rig.spawner), so no process outlives a run.

Supervision: an OBC that exits is restarted; one the sim reports absent (no lockstep answer)
for longer than `supervision.hang_timeout` is killed and restarted; at most
`supervision.max_restarts` times per UAV. Restarted OBCs restore their tuned parameters from
``params/`` and keep a new journal (``uav-N.rK.journal``). Everything is recorded in
``events.json`` and in summary.json's ``supervision`` block. What to do when is decided by
:class:`swarm.rig.supervision.SupervisionCore`; :class:`Supervisor` does the I/O it asks for.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import socket
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from obc import provenance
from obc.process import WRITE_FAILED
from swarm.errors import Interrupted, UsageError, UserError
from swarm.progress import ProgressLine
from swarm.rig.spawner import Child, LocalSpawner, Spawner
from swarm.rig.steal import StealMeter
from swarm.rig.supervision import Action, Exit, Record, Restart, Retire, Stop, SupervisionCore
from swarm.runlayout import RunLayout, config_files
from swarm.runs import rundir
from swarm.runs.summarydoc import RunInfo, Summary
from swarm.scenario.model import Scenario
from swarm.scenario.wiring import Resolved, RunOptions, gcs_node

START_TIMEOUT_S = 30.0
STOP_GRACE_S = 5.0
# A group stopping at once shares the cores: each process of it adds this to the group's grace
# (100 OBCs flushing their journals on two loaded cores took more than 5 s).
STOP_GRACE_PER_PROCESS_S = 0.25
POLL_S = 0.2  # how long the supervisor waits on the sim's output before it looks at the rest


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
    """The I/O of a run's supervision: starts and stops the processes through `spawner`, reads
    their output, writes the run's files, and carries out what `core` decides."""

    scn: Scenario
    layout: RunLayout
    opts: RunOptions
    spawner: Spawner = field(default_factory=LocalSpawner)
    resolved: Resolved | None = None  # what the processes were started with
    core: SupervisionCore = field(init=False)
    children: dict[str, Child] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    radios: dict[int, str] = field(default_factory=dict)
    interrupted: bool = False

    def __post_init__(self) -> None:
        self.core = SupervisionCore(self.scn.supervision, self.scn.n)

    def _write(self, path: Path, text: str) -> None:
        """Write one of the launcher's files; a failure (a full disk) stops the run."""
        try:
            _write_atomically(path, text)
        except OSError as exc:
            self.core.note_write_failed(f"cannot write {path}: {exc.strerror or exc}")

    # -- argv of each process ------------------------------------------------------------------
    def _child(self, name: str, command: str, *extra: str, batch: bool = False,
               group_nice: bool = False, short_slice: bool = False,
               restore: tuple[Path, ...] = ()) -> Child:
        """Process `name`: ``swarm COMMAND --config FILE EXTRA...`` with its resolved
        configuration file (see swarm.scenario.wiring), wherever the spawner runs it."""
        config = config_files(self.layout.config_dir, self.scn.n)[name]
        return self.spawner.child(name, command, config, extra, self.layout.log(name),
                                  batch=batch, group_nice=group_nice, short_slice=short_slice,
                                  restore=restore)

    def _obc_child(self, uav: int) -> Child:
        name = f"obc-{uav}"
        params = self.layout.params(uav)
        tuned = (params.relative_to(self.layout.root),) if params.exists() else ()
        return self._child(name, "obc", "--restart", str(self.core.restarts.get(name, 0)),
                           batch=True, group_nice=not self.opts.lockstep, restore=tuned)

    def _event(self, what: str, **fields: Any) -> None:
        self._record(self.core.record(what, **fields))

    def _record(self, rec: Record) -> None:
        self.events.append({"wall_s": round(time.time(), 3)} | rec.doc)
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

    def _await_ready(self, child: Child) -> None:
        line = _read_line(child, START_TIMEOUT_S)
        if line is None or line.strip() != "READY":
            raise UsageError(f"{child.name} did not start (see {child.log_path})")
        self._event("started", process=child.name, pid=child.pid, **self._where(child))

    def _where(self, child: Child) -> dict[str, str]:
        """The worker a process runs on, for its events (nothing when it runs here)."""
        worker = self.spawner.worker_of(child.name)
        return {} if worker is None else {"worker": worker}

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
        workers = {name: w for name in self.children
                   if (w := self.spawner.worker_of(name)) is not None}
        if workers:  # the pids are on these workers
            doc["workers"] = workers
        self._write(self.layout.root / "endpoints.json", json.dumps(doc, indent=2))

    # -- supervise -----------------------------------------------------------------------------
    def _carry_out(self, actions: Iterable[Action]) -> bool:
        """Do what the core decided, in order; True once it said stop."""
        stop = False
        for act in actions:
            if isinstance(act, Record):
                self._record(act)
            elif isinstance(act, Retire):
                self._retire(self.children[act.process])
            elif isinstance(act, Restart):
                self._restart(act)
            elif isinstance(act, Stop):
                stop = True
        return stop

    def _retire(self, old: Child) -> None:
        if old.alive():
            old.signal(signal.SIGKILL)
            old.wait(2.0)
        old.close()

    def _restart(self, act: Restart) -> None:
        if act.process == "link":
            try:
                self._start_link()
            except UsageError as exc:
                self._carry_out(self.core.on_restart_failed(act, str(exc)))
                return
            self._carry_out(self.core.on_restarted(act, pid=self.children["link"].pid))
        else:
            uav = int(act.process.split("-")[1])
            self._follow_worker(uav)
            child = self._obc_child(uav)
            self.children[act.process] = child
            try:
                child.start()
                self._await_ready(child)
            except UsageError as exc:
                self._carry_out(self.core.on_restart_failed(act, str(exc)))
                return
            self._carry_out(self.core.on_restarted(act, pid=child.pid, **self._where(child)))
        self.write_endpoints()

    def _follow_worker(self, uav: int) -> None:
        """An OBC whose worker left restarts on another (the spawner's relocate); its
        configuration then binds that host and the sim is told where it listens."""
        from obc.config import KIND as OBC_KIND
        from swarm.scenario.placement import host_of
        from wire import configfile

        worker = self.spawner.relocate(uav)
        if worker is None:
            return
        assert self.resolved is not None and self.resolved.hosts is not None
        hosts = self.resolved.hosts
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
            self.core.note_write_failed(
                f"cannot write the configuration of obc-{uav}: {exc.strerror or exc}")
            return
        self.spawner.tell_sim(f"obc {uav} {host} {ends.hil_bind[1]}")
        self._event("moved", process=f"obc-{uav}", worker=worker)

    def _on_sim_line(self, line: str) -> None:
        self._carry_out(self.core.on_sim_line(line, time.monotonic()))

    def _wait_s(self) -> float:
        """Until the next poll: sooner when an absent OBC's hang time-out comes first."""
        due = self.core.next_deadline_s()
        return POLL_S if due is None else min(POLL_S, max(0.0, due - time.monotonic()))

    def _exited_obcs(self) -> dict[str, Exit]:
        """The watched OBCs that ended, each with the file it said it could not write (a full
        disk: a restarted OBC could not journal either)."""
        exited = {}
        for uav in range(1, self.scn.n + 1):
            child = self.children[f"obc-{uav}"]
            if child.alive() or not self.core.watched(child.name):
                continue
            failed = [line.split(None, 1)[1].strip() for line in child.drain_lines()
                      if line.startswith(WRITE_FAILED + " ")]
            exited[child.name] = Exit(child.returncode, failed[0] if failed else None)
        return exited

    def supervise(self, progress: ProgressLine) -> None:
        sim = self.children["sim"]
        duration = self.opts.duration_s or self.scn.duration_s
        while True:
            if not sim.eof and sim.wait_readable(self._wait_s()):
                sim.read_some()
            for line in iter(sim.next_line, None):
                self._on_sim_line(line)
            if not sim.alive():
                for line in sim.drain_lines():
                    self._on_sim_line(line)
                self._carry_out(self.core.on_sim_exit(sim.returncode))
                return
            self._carry_out(self.core.on_obcs(time.monotonic(), self._exited_obcs()))
            if self._carry_out(self.core.stop_if_failed()):
                return
            link = self.children["link"]
            if not link.alive():
                self._carry_out(self.core.on_exit("link", Exit(link.returncode)))
            st = self.core.last_status
            absent = st.get("absent") or []
            progress.show(
                f"{self.scn.name}: t = {st.get('t', 0.0):7.1f} / {duration:g} s   "
                f"RTF {st.get('rtf', 0.0):5.1f}x   settled: "
                f"{'yes' if self.core.settled(self.scn.target_en_m) else 'no '}"
                + (f"   absent: {absent}" if absent else "")
                + (f"   frames missed: {st['missed']}" if st.get("missed") else ""))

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
                if child.name == "sim" and self.core.sim_result is None and child.started:
                    for line in child.drain_lines():
                        self._on_sim_line(line)
                child.close()


def run(scn: Scenario, out: Path, opts: RunOptions) -> Summary:
    """Run the whole rig on this host; returns summary.json's content."""
    from swarm.scenario.wiring import resolve

    scn = checked(scn)
    if scn.placement:
        print("swarm run: warning: placement: pins UAVs to the workers of a cluster "
              "(--scheduler); on one host every process runs here", file=sys.stderr, flush=True)
    resolved = resolve(scn, opts, out)  # the one place ports, gains and paths are decided
    check_ports_free(resolved.scenario)
    layout = prepare(out, scn, resolved)
    return supervised(Supervisor(resolved.scenario, layout, opts, resolved=resolved))


def checked(scn: Scenario) -> Scenario:
    """The scenario a run flies, wherever its processes run: refused before anything starts
    when it cannot fly, warned about when its radio plan will show in the report."""
    from swarm.scenario.wiring import radio_plan, with_designed_autopilot

    scn.require_system_ids()
    warning = radio_plan(scn).warning()
    if warning:  # said before anything starts: the run goes on, its report will show it
        print(f"swarm run: warning: {warning}", file=sys.stderr, flush=True)
    return with_designed_autopilot(scn)


def prepare(out: Path, scn: Scenario, resolved: Resolved) -> RunLayout:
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


def supervised(sup: Supervisor) -> Summary:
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
            sup.spawner.close()
            signal.signal(signal.SIGINT, previous)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
    wall = time.monotonic() - wall0
    return finish(sup, wall, steal.fraction)


def finish(sup: Supervisor, wall_s: float, steal_share: float | None = None) -> Summary:
    """run.json and sim-result.json, then summary.json; `steal_share`: of this host's CPU
    time over the run (swarm.rig.steal), for the summary's realtime verdict."""
    out = sup.layout.root
    run_info: RunInfo = {
        "mode": "lockstep" if sup.opts.lockstep else f"realtime x{sup.opts.speed_factor:g}",
        "provenance": provenance.current().to_dict(),
        "steal_share": steal_share,
        "wall_time_s": wall_s,
        "processes": {name: {"pid": c.pid, "exit_code": c.returncode} | sup._where(c)
                      for name, c in sup.children.items()},
        "restarts": dict(sup.core.restarts),
        "interrupted": sup.interrupted,
    }
    if sup.core.write_failed is not None:
        run_info["write_failed"] = sup.core.write_failed
    sup._write(out / rundir.RUN_FILE, json.dumps(run_info, indent=2))
    if sup.core.sim_result is not None:
        sup._write(out / rundir.SIM_RESULT_FILE, json.dumps(sup.core.sim_result, indent=2))
    try:
        summary = rundir.summarize(out, sup.scn, plots=sup.opts.plots)
    except rundir.RunDirError as exc:
        if sup.core.write_failed is not None:
            raise _stopped(sup) from None
        if sup.interrupted:
            raise Interrupted(f"interrupted before the first ground-truth samples; every "
                              f"process stopped; logs in {out}") from None
        raise UsageError(f"{out}: {exc}") from None
    except rundir.RunDirWriteError as exc:
        sup.core.note_write_failed(str(exc))
    if sup.core.write_failed is not None:
        raise _stopped(sup)
    return summary


def _stopped(sup: Supervisor) -> UserError:
    """The one line of a run stopped by a file it could not write."""
    # the sim's own last time when it reported one: status lines are rate-limited, and the
    # sim flies on until it is told to stop after an OBC's journal failed first
    final = sup.core.sim_result.get("t") if isinstance(sup.core.sim_result, dict) else None
    t = final if isinstance(final, int | float) else sup.core.last_status.get("t")
    when = f" at sim time {t:.1f} s" if isinstance(t, int | float) else ""
    return UserError(f"{sup.core.write_failed}; the run stopped{when}; every file written "
                     f"before is readable (swarm report {sup.layout.root} works on what is there)")
