"""The rig's processes on the workers of a Dask cluster (``swarm run --scheduler``).

The cluster only places and supervises; between the processes the rig's own protocol is
unchanged. Each process is started by a long-running task pinned to its worker
(:func:`serve`): it writes the process's configuration file into a directory of its own on
that host, starts ``python -m swarm.cli COMMAND --config FILE`` there, and streams back,
through one ``distributed.Queue`` of the run, what the process prints on stdout (READY, the
sim's status lines), as it comes. Every file the processes write (journals, logs, ground
truth, statistics, tuned parameters) goes through the same queue, in chunks of what is new
every :data:`SHIP_EVERY_S`, one message per worker for all the run's processes there
(:class:`WorkerShipper`, a worker plugin of the run). The launcher's side
(:class:`RemoteRig`, :class:`RemoteChild`) writes the chunks into the run directory and
hands the lines to the same supervisor that runs processes on this host. Signals go to a
task through a control queue of its own. The launcher renews a lease per worker; a worker
whose launcher fell silent for :data:`LEASE_S` stops the run's processes there, so nothing
outlives a lost launcher.

A task secedes from its worker's thread pool (``distributed.secede``): it waits on I/O, and
a worker runs any number of them whatever its ``--nthreads``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from swarm.errors import UsageError, UserError
from swarm.rig.spawner import Child, preexec_for
from swarm.scenario.placement import Placement

# Wall time between two shipments of a worker's files: what a dead host can lose. Each
# shipment is a message through the scheduler; at 0.2 s per process, 30 processes' shipments
# kept the scheduler, the workers and the launcher at 0.7 of a core (2-core machine, realtime
# 30 UAVs), at 1 s per process 0.37; hence one message per worker.
SHIP_EVERY_S = 1.0
MESSAGE_BYTES = 4 << 20  # file bytes in one message, at most (JSON documents go whole)
READ_S = 0.05  # after its stdout ended: how often a task looks whether its process exited
LEASE_S = 20.0  # a worker stops the run's processes when the launcher said nothing this long
BEAT_EVERY_S = 2.0  # the launcher renews each worker's lease, and looks for dead ones, this often
SKIP_DIRS = frozenset({"config", "radio"})  # the launcher's own copies; serial ports
OBEY_RETRY_S = 0.5  # a task whose control queue failed asks again this often
_END = "end"

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FileChunk:
    """New bytes of one file a process wrote: `data` at `offset` of `path` (relative,
    POSIX); `whole`: the file was replaced or rewritten, it starts again at `offset` 0."""

    path: str
    offset: int
    data: bytes
    whole: bool

    def to_wire(self) -> list[Any]:
        return [self.path, self.offset, self.data, self.whole]

    @classmethod
    def from_wire(cls, item: list[Any]) -> FileChunk:
        path, offset, data, whole = item
        return cls(str(path), int(offset), bytes(data), bool(whole))


class FileShipper:
    """What is new under a process's directory since the last :meth:`scan`.

    Files are shipped as appended to (journals, logs, truth.csv: what is new since the last
    scan), except JSON documents, which their writers replace whole (parameters, statistics):
    those are shipped whole when they changed. A file replaced by another (a new inode) or
    shorter than what was shipped starts again from 0. Temporary files (``*.tmp``), serial
    ports and the configuration directory are not shipped.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._state: dict[str, tuple[int, int, int]] = {}  # path: (inode, mtime ns, shipped)

    def scan(self, limit_bytes: int = MESSAGE_BYTES) -> list[FileChunk]:
        chunks: list[FileChunk] = []
        budget = limit_bytes
        for path in sorted(self._files()):
            rel = path.relative_to(self.root).as_posix()
            try:
                st = os.lstat(path)
            except FileNotFoundError:
                continue
            prev = self._state.get(rel)
            if rel.endswith(".json"):
                if prev is not None and prev == (st.st_ino, st.st_mtime_ns, st.st_size):
                    continue
                data = _read(path, 0, None)
                if data is None:
                    continue
                chunks.append(FileChunk(rel, 0, data, True))
                self._state[rel] = (st.st_ino, st.st_mtime_ns, len(data))
                continue
            whole = prev is None or prev[0] != st.st_ino or st.st_size < prev[2]
            shipped = prev[2] if prev is not None and not whole else 0
            if budget <= 0 or (st.st_size == shipped and not whole):
                continue
            data = _read(path, shipped, budget)
            if data is None:
                continue
            budget -= len(data)
            chunks.append(FileChunk(rel, shipped, data, whole))
            self._state[rel] = (st.st_ino, st.st_mtime_ns, shipped + len(data))
        return chunks

    def _files(self) -> list[Path]:
        found = []
        for top, dirs, names in os.walk(self.root):
            if Path(top) == self.root:
                dirs[:] = [d for d in dirs if d not in SKIP_DIRS]
            for name in names:
                path = Path(top) / name
                if name.endswith(".tmp"):
                    continue
                try:
                    if stat.S_ISREG(os.lstat(path).st_mode):
                        found.append(path)
                except FileNotFoundError:  # removed since the walk listed it: nothing to ship
                    continue
        return found

    def mark(self) -> dict[str, tuple[int, int, int]]:
        """What has been shipped, to :meth:`rewind` to when a shipment did not go."""
        return dict(self._state)

    def rewind(self, mark: dict[str, tuple[int, int, int]]) -> None:
        self._state = dict(mark)


def _read(path: Path, offset: int, limit: int | None) -> bytes | None:
    try:
        with open(path, "rb") as f:
            f.seek(offset)
            return f.read() if limit is None else f.read(limit)
    except FileNotFoundError:
        return None


class FileSink:
    """Writes shipped chunks into the run directory, refusing paths that leave it."""

    def __init__(self, root: Path) -> None:
        self.root = root

    def write(self, chunk: FileChunk, base: int = 0) -> None:
        """Apply `chunk`, `base` bytes into the local file (a log that earlier runs of the
        same process wrote the start of)."""
        rel = PurePosixPath(chunk.path)
        if rel.is_absolute() or ".." in rel.parts:
            raise ValueError(f"a shipped file outside the run directory: {chunk.path!r}")
        path = self.root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if chunk.whole and chunk.offset == 0 and path.suffix == ".json":
            tmp = path.with_name(f".{path.name}.ship.tmp")
            tmp.write_bytes(chunk.data)
            os.replace(tmp, path)  # readers see the old document or the new one
            return
        with open(path, "r+b" if path.exists() else "wb") as f:
            if chunk.whole:
                f.truncate(base + chunk.offset)
            f.seek(base + chunk.offset)
            f.write(chunk.data)


# -- the worker's side --------------------------------------------------------------------------

@dataclass(frozen=True)
class ProcessSpec:
    """One process to start on a worker: ``python -m swarm.cli ARGS`` in a new directory
    holding `files` (its configuration, restored parameters), stderr to `log`."""

    run_id: str
    name: str
    incarnation: int  # 0, then one more per restart
    args: tuple[str, ...]
    files: tuple[tuple[str, bytes], ...]
    log: str
    batch: bool = False
    group_nice: bool = False
    short_slice: bool = False
    control_stdin: bool = False  # a pipe on its stdin, written through the control queue

    @property
    def out_queue(self) -> str:
        return f"swarm-run-{self.run_id}-out"

    @property
    def control_queue(self) -> str:
        return f"swarm-run-{self.run_id}-{self.name}-{self.incarnation}-ctl"


class WorkerShipper(WorkerPlugin):
    """A worker plugin of one run (``Client.register_plugin``), for all the run's processes
    on its worker. A thread ships, every SHIP_EVERY_S, what is new in their files, in one
    message; a task adds its process when it starts it and takes it back when it ended, to
    ship the rest itself before its exit status. Another thread holds the run's lease on this
    worker: when the launcher renewed it for none of LEASE_S, the processes get SIGTERM, and
    SIGKILL after one more."""

    def __init__(self, run_id: str) -> None:
        self.run_id = run_id
        self.name = shipper_name(run_id)

    def setup(self, worker: Any) -> None:
        from distributed import Queue

        self._out = Queue(f"swarm-run-{self.run_id}-out", client=worker.client)
        self._lease = Queue(lease_queue(self.run_id, worker.address), client=worker.client)
        self._lock = threading.Lock()  # held over a shipment: taking a process back waits
        self._procs: dict[tuple[str, int], tuple[FileShipper, subprocess.Popen[bytes]]] = {}
        self._renewed = time.monotonic()  # the lease's last renewal, or its first process's start
        self._stop = threading.Event()
        for loop in (self._ship, self._hold):
            threading.Thread(target=loop, name=f"{self.name}-{loop.__name__}",
                             daemon=True).start()

    def teardown(self, worker: Any) -> None:
        # no join: this runs on the worker's event loop, which the threads' queue calls need;
        # they see the event and end within a shipment or a lease
        self._stop.set()
        with self._lock:
            left = [proc for _, proc in self._procs.values() if proc.poll() is None]
        for proc in left:  # the run (or the worker) ended without them: nothing may outlive it
            with contextlib.suppress(ProcessLookupError):  # it ended meanwhile
                os.kill(proc.pid, signal.SIGKILL)

    def add(self, who: dict[str, Any], shipper: FileShipper,
            proc: subprocess.Popen[bytes]) -> None:
        with self._lock:
            if self._stop.is_set():
                raise RuntimeError(f"{who['name']}: the run's lease on this worker has ended")
            if not self._procs:
                self._renewed = time.monotonic()
            self._procs[(who["name"], who["inc"])] = (shipper, proc)

    def take_back(self, who: dict[str, Any]) -> FileShipper | None:
        with self._lock:
            got = self._procs.pop((who["name"], who["inc"]), None)
        return None if got is None else got[0]

    def _ship(self) -> None:
        while not self._stop.wait(SHIP_EVERY_S):
            with self._lock:
                try:
                    self._ship_once()
                except Exception as exc:  # a file it could not read: the next pass tries again
                    logger.warning("%s: a shipment failed: %s", self.name, exc)

    def _ship_once(self) -> None:
        batch = []
        marks = []
        budget = MESSAGE_BYTES  # for the whole message; what is left goes next time
        for (name, inc), (shipper, _) in self._procs.items():
            marks.append((shipper, shipper.mark()))
            files = shipper.scan(budget)
            budget -= sum(len(c.data) for c in files)
            if files:
                batch.append({"name": name, "inc": inc, "files": [c.to_wire() for c in files]})
        if not batch:
            return
        try:
            self._out.put({"batch": batch})
        except Exception:
            # not sent (no scheduler: the lease ends the processes): the next shipment
            # sends these bytes again, so no file has a hole
            for shipper, mark in marks:
                shipper.rewind(mark)
            raise

    def _hold(self) -> None:
        while not self._stop.is_set():
            started = time.monotonic()
            try:
                self._lease.get(timeout=LEASE_S)
                self._renewed = time.monotonic()
                continue
            except Exception:  # no renewal within the lease (TimeoutError), or no scheduler
                if self._stop.wait(max(0.0, LEASE_S - (time.monotonic() - started))):
                    return
            with self._lock:
                procs = [proc for _, proc in self._procs.values() if proc.poll() is None]
                silent_s = time.monotonic() - self._renewed
            if not procs and silent_s >= 3 * LEASE_S:
                self._stop.set()  # a lost launcher: the run is over on this worker
                return
            if not procs or silent_s < LEASE_S:
                continue
            sig = signal.SIGTERM if silent_s < 2 * LEASE_S else signal.SIGKILL
            for proc in procs:
                with contextlib.suppress(ProcessLookupError):  # it ended meanwhile
                    os.kill(proc.pid, sig)


def shipper_name(run_id: str) -> str:
    return f"swarm-run-{run_id}-ship"


def lease_queue(run_id: str, worker: str) -> str:
    return f"swarm-run-{run_id}-lease-{worker}"


def serve(spec: ProcessSpec) -> int:
    """A Dask task: run `spec`'s process on this worker until it exits; its exit status."""
    from distributed import Queue, get_worker, secede

    out = Queue(spec.out_queue)
    control = Queue(spec.control_queue)
    plugin = get_worker().plugins.get(shipper_name(spec.run_id))
    if not isinstance(plugin, WorkerShipper):  # the launcher registers it before any task
        raise RuntimeError(f"{spec.name}: this worker has no {shipper_name(spec.run_id)}")
    secede()
    work = Path(tempfile.mkdtemp(prefix=f"swarm-{spec.name}.{spec.incarnation}-"))
    who = {"name": spec.name, "inc": spec.incarnation}
    try:
        for rel, data in spec.files:
            (work / rel).parent.mkdir(parents=True, exist_ok=True)
            (work / rel).write_bytes(data)
        (work / spec.log).parent.mkdir(parents=True, exist_ok=True)
        with open(work / spec.log, "ab") as log:
            proc = subprocess.Popen(
                [sys.executable, "-m", "swarm.cli", *spec.args], cwd=work,
                stdout=subprocess.PIPE, stderr=log, bufsize=0,
                stdin=subprocess.PIPE if spec.control_stdin else subprocess.DEVNULL,
                preexec_fn=preexec_for(spec.batch, spec.group_nice, spec.short_slice),
                env=dict(os.environ, PYTHONUNBUFFERED="1"))
        out.put(who | {"pid": proc.pid})
        threading.Thread(target=_obey, args=(control, proc), daemon=True).start()
        try:
            code = _pump(proc, FileShipper(work), out, who, plugin)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            with contextlib.suppress(Exception):  # no scheduler left to tell: nothing to end
                control.put(_END)
        return code
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _pump(proc: subprocess.Popen[bytes], shipper: FileShipper, out: Any,
          who: dict[str, Any], plugin: WorkerShipper) -> int:
    """Pass stdout on as it comes until the process ended, its files meanwhile going with the
    worker's shipments; then ship what is left, and the exit status last."""
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    os.set_blocking(fd, False)
    plugin.add(who, shipper, proc)
    try:
        eof = False
        while not eof:
            stdout = b""
            if select.select([fd], [], [], None)[0]:
                with contextlib.suppress(BlockingIOError):  # select saw data another took
                    stdout = os.read(fd, 65536)
                    eof = not stdout
            if stdout:
                out.put(who | {"stdout": stdout, "files": []})
        while proc.poll() is None:  # stdout closed, the process still ending
            time.sleep(READ_S)
    finally:
        plugin.take_back(who)  # waits out a shipment under way: the rest comes after it
    while files := shipper.scan():
        out.put(who | {"stdout": b"", "files": [c.to_wire() for c in files]})
    out.put(who | {"exit": proc.returncode})
    return int(proc.returncode)


def _obey(control: Any, proc: subprocess.Popen[bytes]) -> None:
    """Apply the launcher's signals and stdin lines to the process, until its task ends it."""
    while True:
        try:
            msg = control.get(timeout=LEASE_S)
        except TimeoutError:
            continue
        except Exception:
            # the scheduler out of reach: try again while the process lives (its signals
            # wait in the queue); if it stays away, the worker's lease stops the process
            if proc.poll() is not None:
                return
            time.sleep(OBEY_RETRY_S)
            continue
        if msg == _END:
            return
        if isinstance(msg, int) and proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):  # it ended meanwhile: nothing to stop
                os.kill(proc.pid, msg)
        elif isinstance(msg, dict) and proc.stdin is not None and proc.poll() is None:
            with contextlib.suppress(OSError):  # it ended meanwhile
                proc.stdin.write(str(msg.get("stdin", "")).encode())
                proc.stdin.flush()


# -- the launcher's side ------------------------------------------------------------------------

@dataclass
class RemoteChild(Child):
    """A :class:`~swarm.rig.spawner.Child` whose process runs on a worker: its stdout arrives
    through the run's queue, signals leave through its own."""

    rig: RemoteRig | None = None
    worker: str = ""
    spec: ProcessSpec | None = None
    log_base: int = 0  # bytes of the local log before this run of the process
    remote_pid: int | None = None
    code: int | None = None
    future: Any = None
    control: Any = None  # its task's control queue
    _inbox: bytearray = field(default_factory=bytearray)
    _ended: threading.Event = field(default_factory=threading.Event)
    _cond: threading.Condition = field(default_factory=threading.Condition)

    def start(self) -> None:
        assert self.rig is not None and self.spec is not None
        self.log_base = self.log_path.stat().st_size if self.log_path.exists() else 0
        self.rig.submit(self)

    @property
    def pid(self) -> int | None:
        return self.remote_pid

    @property
    def started(self) -> bool:
        return self.future is not None

    @property
    def returncode(self) -> int | None:
        return self.code

    def alive(self) -> bool:
        return self.future is not None and not self._ended.is_set()

    def signal(self, sig: int) -> None:
        if self.alive() and self.rig is not None:
            self.rig.signal(self, sig)

    def wait(self, timeout: float) -> int | None:
        if self.future is None:
            return None
        self._ended.wait(timeout)
        return self.code

    def send_line(self, line: str) -> None:
        """A line on the process's stdin (its spec has ``control_stdin``)."""
        if self.alive() and self.control is not None:
            # A lost scheduler ends the run through the supervisor, which sees the task gone.
            with contextlib.suppress(Exception):
                self.control.put({"stdin": line + "\n"})

    def fileno(self) -> int:
        raise OSError("the process runs on another host; its output comes through a queue")

    def wait_readable(self, timeout_s: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: bool(self._inbox) or self._ended.is_set(), timeout_s)

    def read_some(self) -> bool:
        with self._cond:
            if self._inbox:
                self.buf += self._inbox
                self._inbox.clear()
                return True
            self.eof = self._ended.is_set()
            return not self.eof

    def close(self) -> None:
        """Nothing here holds the process's resources (its task does)."""

    # called by the rig's pump thread
    def delivered(self, stdout: bytes) -> None:
        with self._cond:
            self._inbox += stdout
            self._cond.notify_all()

    def ended(self, code: int | None) -> None:
        with self._cond:
            self.code = code
            self._ended.set()
            self._cond.notify_all()


class RemoteRig:
    """A run's processes on the workers of a Dask cluster (the launcher's
    :class:`~swarm.rig.spawner.Spawner` there): placement, start, signals, and the pump that
    writes what they ship into the run directory."""

    def __init__(self, client: Any, placement: Placement, root: Path) -> None:
        from distributed import Queue

        self.client = client
        self.placement = placement
        self._obc_workers = dict(enumerate(placement.obcs, start=1))  # UAV: worker, as moved
        self.run_id = uuid.uuid4().hex[:12]
        self.sink = FileSink(root)
        self.root = root
        self._out = Queue(f"swarm-run-{self.run_id}-out", client=client)
        client.register_plugin(WorkerShipper(self.run_id))
        self._children: dict[tuple[str, int], RemoteChild] = {}
        self._incarnations: dict[str, int] = {}
        self._lock = threading.Lock()
        self._done_seen: dict[str, float] = {}  # by process: when its task was seen done
        self._leases: dict[str, Any] = {}  # by worker: its lease queue
        self._stop = threading.Event()
        self.problem: str | None = None  # what stopped the pump, if anything did
        self._thread = threading.Thread(target=self._pump, name="swarm-remote", daemon=True)
        self._thread.start()

    def worker_of(self, name: str) -> str:
        """The worker process `name` runs on (every process of the rig has one)."""
        if name in ("sim", "link"):
            return self.placement.rig
        return self._obc_workers[int(name.split("-")[1])]

    def relocate(self, uav: int) -> str | None:
        """When UAV `uav`'s worker has left the cluster: the live worker with the fewest OBCs
        (the rig's last) becomes its worker, returned; None when its worker is still there."""
        live = set(self.client.nthreads())
        if self._obc_workers[uav] in live or not live:
            return None
        load = {w: sum(1 for x in self._obc_workers.values() if x == w) for w in live}
        new = min(sorted(live), key=lambda w: (load[w], w == self.placement.rig))
        self._obc_workers[uav] = new
        return new

    def child(self, name: str, command: str, config: Path, extra: Sequence[str], log: Path, *,
              batch: bool = False, group_nice: bool = False, short_slice: bool = False,
              restore: Sequence[Path] = ()) -> RemoteChild:
        inc = self._incarnations.get(name, -1) + 1
        self._incarnations[name] = inc
        rel_config = f"config/{config.name}"
        # the process's directory is on its worker: what it must find there goes with it
        files = ((rel_config, config.read_bytes()),
                 *((rel.as_posix(), (self.root / rel).read_bytes()) for rel in restore))
        stdin = name == "sim"  # where the launcher says an OBC moved
        args = (command, "--config", rel_config, *extra, *(["--control-stdin"] if stdin else []))
        spec = ProcessSpec(self.run_id, name, inc, args, files, f"logs/{log.name}", batch,
                           group_nice, short_slice, control_stdin=stdin)
        return RemoteChild(name, [command, *extra], log, batch=batch, group_nice=group_nice,
                           short_slice=short_slice, rig=self, worker=self.worker_of(name),
                           spec=spec)

    def submit(self, child: RemoteChild) -> None:
        from distributed import Queue

        spec = child.spec
        assert spec is not None
        if child.worker not in set(self.client.nthreads()):
            raise UsageError(f"{spec.name}: its worker {child.worker} left the cluster and no "
                             "other is there")
        child.control = Queue(spec.control_queue, client=self.client)
        with self._lock:
            self._children[(spec.name, spec.incarnation)] = child
            self._done_seen.pop(spec.name, None)
        child.future = self.client.submit(
            serve, spec, workers=[child.worker], allow_other_workers=False, pure=False,
            key=f"swarm-run-{self.run_id}-{spec.name}-{spec.incarnation}")

    def signal(self, child: RemoteChild, sig: int) -> None:
        with contextlib.suppress(Exception):  # a lost scheduler: the lease stops it
            child.control.put(int(sig))

    def tell_sim(self, line: str) -> None:
        """Through the sim's control queue onto the stdin its spec gave it (:meth:`child`)."""
        with self._lock:
            sim = self._children.get(("sim", self._incarnations.get("sim", 0)))
        if sim is not None:
            sim.send_line(line)

    def _pump(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            try:
                try:
                    messages = [self._out.get(timeout=0.2)]
                except TimeoutError:
                    messages = []
                if messages:  # and whatever else is waiting, in one round trip
                    messages += self._out.get(batch=True)
            except Exception as exc:  # the scheduler went away
                self.problem = f"lost the Dask scheduler: {exc}"
                self._end_all(None)
                return
            for msg in messages:
                self._on_message(msg)
            if time.monotonic() >= next_beat:
                self._beat()
                next_beat = time.monotonic() + BEAT_EVERY_S

    def _on_message(self, msg: dict[str, Any]) -> None:
        for one in msg.get("batch") or []:
            self._on_message(one)
        name, inc = msg.get("name"), msg.get("inc")  # a batch's envelope names no child
        with self._lock:
            child = self._children.get((name, inc)) \
                if isinstance(name, str) and isinstance(inc, int) else None
        if child is None:
            return
        if "pid" in msg:
            child.remote_pid = int(msg["pid"])
        own_log = child.spec.log if child.spec is not None else None
        for item in msg.get("files") or []:
            chunk = FileChunk.from_wire(item)
            try:
                self.sink.write(chunk, child.log_base if chunk.path == own_log else 0)
            except (OSError, ValueError) as exc:
                self.problem = f"cannot write {chunk.path} shipped by {child.name}: {exc}"
        if msg.get("stdout"):
            child.delivered(bytes(msg["stdout"]))
        if "exit" in msg:
            child.ended(msg["exit"])

    def _beat(self) -> None:
        """Renew the lease of every worker with a running process of the run. A process whose
        task ended without its exit message (it raised before the process started) or whose
        worker left the cluster counts as exited, with no status."""
        with self._lock:
            running = [c for c in self._children.values() if c.alive()]
        if not running:
            return
        try:
            workers = set(self.client.nthreads())
        except Exception:  # the scheduler is going: the pump's next get says so
            return
        now = time.monotonic()
        renew = set()
        for child in running:
            fut = child.future
            if fut is not None and fut.done():
                # its exit message, put before the task returned, is given time to arrive
                if now - self._done_seen.setdefault(child.name, now) > 2 * BEAT_EVERY_S:
                    child.ended(None)
                continue
            if child.worker not in workers:
                child.ended(None)
                continue
            renew.add(child.worker)
        for worker in sorted(renew):
            with contextlib.suppress(Exception):  # a lost scheduler: the pump's next get says so
                self._lease_of(worker).put(0)

    def _lease_of(self, worker: str) -> Any:
        from distributed import Queue

        if worker not in self._leases:
            self._leases[worker] = Queue(lease_queue(self.run_id, worker), client=self.client)
        return self._leases[worker]

    def _end_all(self, code: int | None) -> None:
        with self._lock:
            children = list(self._children.values())
        for child in children:
            if child.alive():
                child.ended(code)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        with self._lock:
            queues = [self._out, *self._leases.values(),
                      *(c.control for c in self._children.values() if c.control is not None)]
        with contextlib.suppress(Exception):  # closing: a scheduler already gone keeps nothing
            self.client.unregister_worker_plugin(shipper_name(self.run_id))
        with contextlib.suppress(Exception):  # closing: a scheduler already gone keeps nothing
            for queue in queues:  # released on the scheduler
                queue.close()
            self.client.close()


def connect(scheduler: str) -> Any:
    """A ``distributed.Client`` of the cluster at `scheduler`; UserError when unreachable."""
    from distributed import Client

    try:
        return Client(scheduler, timeout="20s")
    except OSError as exc:
        raise UserError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                        f"({exc})") from None


def workers_of(client: Any) -> list[str]:
    """The addresses of the cluster's workers."""
    return sorted(client.nthreads())


def worker_names(client: Any) -> dict[str, str]:
    """Each worker's name (``dask worker --name``; its address when it has none): address."""
    workers = client.scheduler_info(n_workers=-1)["workers"]
    return {str(info.get("name", addr)): addr for addr, info in workers.items()}
