"""Test hosts as Linux network namespaces: one per host, veth pairs to a bridge in a namespace of
its own, addresses that exist only inside those namespaces. Everything is removed on exit.

    with Hosts(["sched", "w1", "w2"]) as hosts:
        hosts.address("w1")                    # "10.201.17.3"
        proc = hosts.popen("w1", [...])        # runs inside w1's namespace
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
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
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        for ns in reversed(self._made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        self._made.clear()
