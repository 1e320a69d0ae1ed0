"""Helpers for the ground-station tests that run a swarm: scenarios, a running rig, a client."""

from __future__ import annotations

import contextlib
import json
import math
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml
from sitl_util import ROOT, assert_no_process_left

from obc import formation, journal
from swarm.rig.freeports import free_udp_block
from wire import fastmav
from wire.hil import mavlink, new_mavlink

SPEED_MPS = 15.0
K = 0.2


def circle_scenario(tmp: Path, rho: list[float], *, duration_s: float, name: str = "gcs-circle",
                    **extra: Any) -> Path:
    """A unicycle swarm starting on the paper's equilibrium of `rho` (d = 1): it is settled
    from the first second, so a gain change shows its own transient and nothing else."""
    n = len(rho)
    eq = formation.equilibrium(rho, 1, SPEED_MPS, K)
    initial, angle = [], 0.0
    for f in eq.separations_rad:
        # heading tangent to the circle, counter-clockwise: compass = -angle
        initial.append([round(eq.radius_m * math.cos(angle), 3),
                        round(eq.radius_m * math.sin(angle), 3),
                        round(-math.degrees(angle) % 360.0, 3)])
        angle += f
    base = free_udp_block(2 * n + 8)
    data: dict[str, Any] = {
        "name": name, "model": "unicycle", "duration": duration_s, "seed": 3,
        "target": [0.0, 0.0],
        "agents": {"speed": SPEED_MPS, "k": K, "rho": rho, "initial": initial,
                   "sees_target": "all"},
        "link": {},
        "ports": {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                  "obc_gcs_base": base + 3 + n},
    }
    data.update(extra)
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def gcs(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarm.cli", "gcs", *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


class Rig:
    """`swarm run` in the background; stop() interrupts it (or waits for its end)."""

    def __init__(self, scenario: Path, out: Path, *mode: str) -> None:
        self.out = out
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "swarm.cli", "run", str(scenario), *mode, "--out", str(out),
             "--quiet", "--no-plots"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        self.output = ""

    def wait_started(self, timeout_s: float = 60.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        ends = self.out / "endpoints.json"
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"swarm run exited early: {self.proc.communicate()}")
            if ends.exists():
                with contextlib.suppress(ValueError):
                    doc = json.loads(ends.read_text())
                    if doc["pids"].get("sim"):
                        return doc
            time.sleep(0.1)
        raise AssertionError("the swarm did not start")

    def sim_time(self) -> float:
        """The last time in truth.csv (the sim flushes it every 0.2 s)."""
        try:
            with open(self.out / "truth.csv", "rb") as f:
                f.seek(0, 2)
                f.seek(max(0, f.tell() - 400))
                lines = f.read().decode().splitlines()
        except OSError:
            return 0.0
        for line in reversed(lines[1:]):
            with contextlib.suppress(ValueError, IndexError):
                return float(line.split(",")[0])
        return 0.0

    def wait_sim_time(self, t_s: float, timeout_s: float = 120.0) -> None:
        deadline = time.monotonic() + timeout_s
        while self.sim_time() < t_s:
            assert self.proc.poll() is None, "the run ended"
            assert time.monotonic() < deadline, f"sim time {t_s} s not reached"
            time.sleep(0.05)

    def stop(self, interrupt: bool = True, timeout_s: float = 120.0) -> int:
        if self.proc.poll() is None and interrupt:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.output = out + err
        if (self.out / "endpoints.json").exists():
            assert_no_process_left(self.out)
        return self.proc.returncode


@contextlib.contextmanager
def running(scenario: Path, out: Path, *mode: str) -> Iterator[Rig]:
    rig = Rig(scenario, out, *mode)
    try:
        rig.wait_started()
        yield rig
    finally:
        rig.stop()


class Client:
    """A bare pymavlink client on one OBC's ground-station port (MAVLink 2)."""

    def __init__(self, address: str, *, key: bytes | None = None, link_id: int = 1,
                 sysid: int = 255, compid: int = 190, bind_host: str = "127.0.0.1") -> None:
        host, _, port = address.rpartition(":")
        self.addr = (host, int(port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((bind_host, 0))  # another host's OBC: an address that reaches it
        self.sock.settimeout(0.2)
        self.codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        if key is not None:
            self.codec.signing.secret_key = key
            self.codec.signing.link_id = link_id
            self.codec.signing.sign_outgoing = True
            self.codec.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        self.parser = new_mavlink(sysid, compid)

    def pack(self, msg: Any) -> bytes:
        return fastmav.pack(msg, self.codec)

    def send_bytes(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def send(self, msg: Any) -> bytes:
        data = self.pack(msg)
        self.send_bytes(data)
        return data

    def receive(self, timeout_s: float, until: Any = None) -> list[Any]:
        """Messages for `timeout_s`, or up to the datagram in which `until(msg)` is true."""
        out: list[Any] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            msgs = self.parser.parse_buffer(data) or []
            out.extend(msgs)
            if until is not None and any(until(m) for m in msgs):
                return out
        return out

    def hello(self) -> None:
        """Become a peer of the OBC and wait for its heartbeat."""
        self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS,
                                                    mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3))
        assert self.wait_for(lambda m: m.get_type() == "HEARTBEAT", 5.0) is not None, \
            "no heartbeat from the OBC"

    def wait_for(self, match: Any, timeout_s: float) -> Any:
        """The first message for which `match(msg)` is true, or None after `timeout_s`."""
        return next((m for m in self.receive(timeout_s, match) if match(m)), None)

    def set(self, name: str, value: float, param_type: int = 9) -> bytes:
        return self.send(mavlink.MAVLink_param_set_message(0, 0, name.encode(), value,
                                                           param_type))

    def answer_to_set(self, name: str, timeout_s: float = 3.0) -> tuple[Any, str | None]:
        """(PARAM_VALUE of `name` or None, the STATUSTEXT's text or None) answering a
        PARAM_SET: the OBC sends both in one datagram (the STATUSTEXT only with a refusal;
        longer than 50 characters it comes in chunks of one id, the last one shorter)."""
        def answer(m: Any) -> bool:
            return (m.get_type() == "PARAM_VALUE" and m.param_id == name) or \
                (m.get_type() == "STATUSTEXT" and len(m.text) < 50)

        msgs = self.receive(timeout_s, answer)
        value = next((m for m in msgs if answer(m) and m.get_type() == "PARAM_VALUE"), None)
        texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
        return value, "".join(texts) if texts else None

    def close(self) -> None:
        self.sock.close()


def param_events(path: Path) -> list[dict[str, Any]]:
    """The parameter events (changes and refusals) of a journal, in order."""
    j = journal.read(path)
    out = []
    for r in j.records:
        if r.kind == journal.Kind.EVENT:
            ev = json.loads(r.payload)
            if ev.get("event") in ("param", "param-refused", "sign-refused", "exit"):
                out.append(ev)
    return out
