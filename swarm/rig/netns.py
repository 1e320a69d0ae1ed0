"""Hosts as Linux network namespaces, for the multi-host tests and `swarm bench`'s multihost
section: one namespace per host, veth pairs to a bridge in a namespace of its own, addresses
that exist only inside those namespaces (root needed). Everything is removed on exit.
:func:`start_cluster` starts a Dask scheduler and workers in them.

    with Hosts(["sched", "w1", "w2"]) as hosts:
        hosts.address("w1")                    # "10.201.17.3"
        proc = hosts.popen("w1", [...])        # runs inside w1's namespace
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any


class NamespacesUnavailable(RuntimeError):
    """This machine cannot create network namespaces here (the reason is the message)."""


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if proc.returncode != 0:
        raise NamespacesUnavailable(f"ip {' '.join(args)}: {proc.stderr.strip()}")


class Hosts:
    """Named hosts on one /24; host k (1-based, in the order given) has address .k+1."""

    def __init__(self, names: Sequence[str], subnet: int | None = None) -> None:
        tag = os.getpid() % 10000
        self.prefix = f"sw{tag}"
        self.subnet = f"10.201.{subnet if subnet is not None else tag % 250}"
        self.names = list(names)
        self.switch = f"{self.prefix}-sw"
        self._procs: list[subprocess.Popen[Any]] = []
        self._made: list[str] = []

    def ns(self, name: str) -> str:
        return f"{self.prefix}-{name}"

    def address(self, name: str) -> str:
        return f"{self.subnet}.{self.names.index(name) + 2}"

    def __enter__(self) -> Hosts:
        if os.geteuid() != 0:
            raise NamespacesUnavailable("network namespaces need root")
        try:
            self._add(self.switch)
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            for i, name in enumerate(self.names):
                ns = self.ns(name)
                self._add(ns)
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("link", "add", f"{self.prefix}h{i}", "netns", ns, "type", "veth", "peer",
                    "name", f"{self.prefix}p{i}", "netns", self.switch)
                _ip("-n", ns, "link", "set", f"{self.prefix}h{i}", "name", "eth0")
                _ip("-n", ns, "addr", "add", f"{self.address(name)}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                _ip("-n", self.switch, "link", "set", f"{self.prefix}p{i}", "master", "br0")
                _ip("-n", self.switch, "link", "set", f"{self.prefix}p{i}", "up")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _add(self, ns: str) -> None:
        _ip("netns", "add", ns)
        self._made.append(ns)

    def popen(self, name: str, cmd: Sequence[str], log: Path | None = None,
              **kw: Any) -> subprocess.Popen[Any]:
        """Start `cmd` inside host `name` (in a session of its own, killed on exit)."""
        out: IO[Any] | int | None = kw.pop("stdout", None)
        if log is not None:
            out = open(log, "w")  # noqa: SIM115 (closed with the process)
        proc = subprocess.Popen(["ip", "netns", "exec", self.ns(name), *cmd], stdout=out,
                                stderr=kw.pop("stderr", subprocess.STDOUT if log else None),
                                start_new_session=True, **kw)
        self._procs.append(proc)
        return proc

    def run(self, name: str, cmd: Sequence[str], timeout: float, **kw: Any
            ) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["ip", "netns", "exec", self.ns(name), *cmd], capture_output=True,
                              text=True, timeout=timeout, **kw)

    def __exit__(self, *exc: object) -> None:
        for proc in self._procs:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):  # it exited since poll()
                    os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        for ns in reversed(self._made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        self._made.clear()


PORT = 8786  # the Dask scheduler's
ROOT = Path(__file__).resolve().parents[2]  # the workers start here: the package imports


def worker_env() -> dict[str, str]:
    """The environment of a namespace host's scheduler and workers: no plot windows, and no
    statistical profiler (it samples every task's stack; docs/sweeps.md)."""
    return dict(os.environ, MPLBACKEND="Agg", DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False")


def start_cluster(hosts: Hosts, tmp: Path, env: dict[str, str],
                  workers: Sequence[str] = ("hostA", "hostB")
                  ) -> tuple[str, dict[str, subprocess.Popen[bytes]]]:
    """A scheduler on host ``sched`` and a worker named after each host of `workers`: the
    scheduler's address and each worker's process (its own process group)."""
    dask = str(Path(sys.executable).parent / "dask")
    sched = hosts.address("sched")
    hosts.popen("sched", [dask, "scheduler", "--host", sched, "--port", str(PORT),
                          "--no-dashboard"], log=tmp / "scheduler.log", env=env)
    procs = {}
    for name in workers:
        # each host's own temporary directory, where its processes write
        (tmp / f"{name}-tmp").mkdir()
        host_env = dict(env, TMPDIR=str(tmp / f"{name}-tmp"))
        # one thread each: the rig's tasks secede from the pool, any number run at once
        procs[name] = hosts.popen(name, [dask, "worker", f"tcp://{sched}:{PORT}", "--host",
                                         hosts.address(name), "--nworkers", "1",
                                         "--nthreads", "1", "--no-dashboard", "--name", name],
                                  log=tmp / f"{name}.log", env=host_env, cwd=ROOT)
    wait_for_workers(hosts, sched, len(workers))
    return f"tcp://{sched}:{PORT}", procs


def wait_for_workers(hosts: Hosts, sched: str, count: int, timeout_s: float = 120) -> None:
    probe = ("import sys, distributed; c = distributed.Client(sys.argv[1], timeout=10); "
             "print(len(c.nthreads())); c.close()")
    deadline = time.monotonic() + timeout_s
    seen = ""
    while time.monotonic() < deadline:
        proc = hosts.run("sched", [sys.executable, "-c", probe, f"tcp://{sched}:{PORT}"],
                         timeout=60)
        seen = proc.stdout.strip() or proc.stderr.strip()[-300:]
        if proc.returncode == 0 and int(seen.splitlines()[-1]) >= count:
            return
        time.sleep(0.5)
    raise RuntimeError(f"the workers never joined the scheduler: {seen}")
