"""The emulator process: `swarm link`, the lockstep feed, ports that close and reopen, TCP."""

from __future__ import annotations

import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from link import frames as F
from link.channel import CCA_S, TURNAROUND_S
from link.config import LinkConfig
from link.emulator import Emulator
from link.firmware import address64
from link.node import AtResponse, RxPacket, TxStatus, XBeeRadio
from wire import feed as fd

BYTE_S = 10 / 115200


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_lines(proc: subprocess.Popen[bytes], n: int, timeout: float = 10.0) -> list[str]:
    """The first n lines the process prints (unbuffered reads, so select sees everything)."""
    assert proc.stdout is not None
    fileno = proc.stdout.fileno()
    buf = b""
    deadline = time.monotonic() + timeout
    while buf.count(b"\n") < n:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fileno], [], [], left)[0]:
            raise AssertionError(f"swarm link printed only {buf!r}")
        chunk = os.read(fileno, 4096)
        if not chunk:
            err = proc.stderr.read() if proc.stderr else b""
            raise AssertionError(f"swarm link exited: {err!r}")
        buf += chunk
    return buf.decode().splitlines()[:n]


@contextmanager
def swarm_link(tmp_path: Path, n: int, *args: str) -> Iterator[tuple[subprocess.Popen[bytes],
                                                                      list[str]]]:
    cmd = [sys.executable, "-m", "swarm.cli", "link", "--nodes", str(n), "--dir",
           str(tmp_path / "radios"), *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
    try:
        yield proc, read_lines(proc, n)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


@contextmanager
def emulator(tmp_path: Path, n: int, **config: object) -> Iterator[Emulator]:
    emu = Emulator(LinkConfig(**config), n, tmp_path)  # type: ignore[arg-type]
    emu.start()
    thread = threading.Thread(target=emu.run, daemon=True)
    thread.start()
    try:
        yield emu
    finally:
        emu.stop()
        thread.join(5)
        emu.close()


def wait_events(radio: XBeeRadio, want: int, timeout: float = 3.0) -> list[object]:
    events: list[object] = []
    deadline = time.monotonic() + timeout
    while len(events) < want and time.monotonic() < deadline:
        select.select([radio], [], [], 0.05)
        events += radio.poll()
    return events


def test_cli_serves_radios_writes_stats_and_exits_cleanly(tmp_path: Path) -> None:
    stats = tmp_path / "stats.json"
    with swarm_link(tmp_path, 3, "--stats", str(stats)) as (proc, lines):
        paths = []
        for k, line in enumerate(lines, start=1):
            m = re.fullmatch(r"radio (\d+) ([0-9A-F]{16}) (\S+)", line)
            assert m is not None, line
            assert int(m.group(1)) == k and int(m.group(2), 16) == address64(k)
            path = Path(m.group(3))
            assert path == tmp_path / "radios" / f"radio-{k}" and path.is_symlink()
            assert os.readlink(path).startswith("/dev/pts/")
            paths.append(path)
        with XBeeRadio(str(paths[0])) as r1, XBeeRadio(str(paths[1])) as r2:
            fid = r1.send(b"over the air")
            assert r1.bytes_written == 4 + 11 + 12
            (st,) = wait_events(r1, 1)
            assert st == TxStatus(fid, 0, None, "802.15.4")
            (rx,) = wait_events(r2, 1)
            assert isinstance(rx, RxPacket) and rx.data == b"over the air"
            assert rx.source64 == address64(1) and rx.broadcast and rx.rssi_dbm is not None
            assert r2.bytes_read == 4 + 11 + 12 and r1.bytes_read == 7
            fid = r1.at("NP")
            assert wait_events(r1, 1) == [AtResponse(fid, "NP", 0, b"\x00\x64")]
        proc.send_signal(signal.SIGUSR1)
        deadline = time.monotonic() + 5
        while not stats.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert json.loads(stats.read_text())["totals"]["tx_requests"] == 1
        proc.send_signal(signal.SIGINT)
        assert proc.wait(5) == 0
        assert not any(p.exists() or p.is_symlink() for p in paths)
    doc = json.loads(stats.read_text())
    assert doc["totals"]["rx_frames"] == 2 and doc["totals"]["delivered"] == 2
    assert doc["radios"]["1"]["tx_status"] == {"0x00": 1}
    assert doc["radios"]["1"]["address64"] == "0013A20040000001"


@pytest.mark.parametrize(("content", "words"), [
    ("loss_probability: 2\n", ["loss_probability", "2", "[0, 1]"]),
    ("range: 100\n", ["range", "unknown key"]),
    ("positions: {9: [0, 0, 0]}\n", ["positions.9", "[1, 3]"]),
])
def test_bad_configuration_is_refused_with_one_line(tmp_path: Path, content: str,
                                                    words: list[str]) -> None:
    cfg = tmp_path / "link.yaml"
    cfg.write_text(content)
    res = subprocess.run([sys.executable, "-m", "swarm.cli", "link", "--nodes", "3", "--dir",
                          str(tmp_path / "r"), "--config", str(cfg)],
                         capture_output=True, text=True, timeout=30)
    assert res.returncode == 2
    assert res.stdout == ""
    err = res.stderr.strip()
    assert "\n" not in err and str(cfg) in err
    for w in words:
        assert w in err
    assert not (tmp_path / "r").exists()


def test_bad_arguments_are_refused(tmp_path: Path) -> None:
    base = [sys.executable, "-m", "swarm.cli", "link", "--dir", str(tmp_path / "r")]
    res = subprocess.run(base + ["--nodes", "0"], capture_output=True, text=True, timeout=30)
    assert res.returncode == 2 and "--nodes 0" in res.stderr
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    try:
        res = subprocess.run(base + ["--nodes", "2", "--feed-port", str(busy.getsockname()[1])],
                             capture_output=True, text=True, timeout=30)
    finally:
        busy.close()
    assert res.returncode == 2 and "cannot set up the radios" in res.stderr
    assert not list((tmp_path / "r").glob("radio-*"))


class Sim:
    """A stand-in for the simulator's side of the lockstep feed."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(5)
        self.addr = ("127.0.0.1", port)
        self.seq = 0

    def step(self, t_usec: int, tx: dict[int, int], positions: dict[int, tuple] | None = None,
             ) -> fd.FeedAck:
        positions = positions or {}
        nodes = tuple(fd.NodeState(n, *positions.get(n, (0.0, 0.0, 0.0)), tx_bytes=b)
                      for n, b in tx.items())
        self.sock.sendto(fd.encode_feed(fd.Feed(t_usec, self.seq, nodes, lockstep=True)),
                         self.addr)
        ack = fd.decode_ack(self.sock.recv(65536))
        assert (ack.seq, ack.time_usec) == (self.seq, t_usec)
        self.seq += 1
        return ack


def test_lockstep_feed_byte_handshake_and_delivery_times(tmp_path: Path) -> None:
    port = free_port(socket.SOCK_DGRAM)
    cfg = tmp_path / "link.yaml"
    cfg.write_text("sync_timeout_s: 0.3\n")
    stats = tmp_path / "stats.json"
    with swarm_link(tmp_path, 2, "--feed-port", str(port), "--config", str(cfg), "--stats",
                    str(stats)) as (proc, _), \
            XBeeRadio(str(tmp_path / "radios/radio-1")) as r1, \
            XBeeRadio(str(tmp_path / "radios/radio-2")) as r2:
        sim = Sim(port)
        ack = sim.step(0, {1: 0, 2: 0})
        assert ack.rx_bytes == ((1, 0), (2, 0))
        payload = b"0123456789"
        r1.send(payload)  # written while the OBC handled the feed of t = 0
        n_in = 4 + 11 + len(payload)
        assert r1.bytes_written == n_in
        air = (len(payload) + 33) * 8 / 250e3
        t_on_air_end = n_in * BYTE_S + CCA_S + TURNAROUND_S + air
        t_status = t_on_air_end + 7 * BYTE_S
        t_rx = t_on_air_end + n_in * BYTE_S  # the RX64 frame is as long as the TX64 one
        seen = {1: None, 2: None}
        for k in range(1, 12):
            t = k * 1000  # 1 ms steps
            ack = sim.step(t, {1: r1.bytes_written, 2: r2.bytes_written})
            counts = dict(ack.rx_bytes)
            for node, size in ((1, 7), (2, n_in)):
                if counts[node] and seen[node] is None:
                    seen[node] = t
                    assert counts[node] == size
            # what the ACK counts is already readable from the port
            for node, radio in ((1, r1), (2, r2)):
                while radio.bytes_read < counts[node]:
                    select.select([radio], [], [], 1.0)
                    radio.read()
                assert radio.bytes_read == counts[node]
        # each delivery lands at the first step at or after its due time
        assert seen[1] == pytest.approx(1000 * -(-t_status * 1e3 // 1))
        assert seen[2] == pytest.approx(1000 * -(-t_rx * 1e3 // 1))
        # (a node claiming bytes it never wrote costs one sync timeout: tests/test_link_lockstep.py)
        # positions from the feed: radio 2 moves 5 km away and stops hearing radio 1
        sim.step(21_000, {1: fd.TX_BYTES_UNKNOWN, 2: r2.bytes_written}, {2: (5000.0, 0.0, 0.0)})
        sim.step(50_000, {1: r1.bytes_written})  # moves take effect within 20 ms of sim time
        r1.send(b"too far")
        for k in range(51, 69):
            ack = sim.step(k * 1000, {1: r1.bytes_written})
        assert dict(ack.rx_bytes)[2] == r2.bytes_read  # nothing new for radio 2
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(5) == 0
    doc = json.loads(stats.read_text())
    assert doc["network"]["sync_timeouts"] == 0 and doc["network"]["lockstep_steps"] == 32
    assert doc["radios"]["1"]["lost"]["range"] == 1
    assert doc["clock"] == "lockstep"


def test_a_node_closing_and_reopening_its_port(tmp_path: Path) -> None:
    with emulator(tmp_path, 2):
        p1, p2 = str(tmp_path / "radio-1"), str(tmp_path / "radio-2")
        frame = F.encode_frame(F.build_tx64(1, F.BROADCAST64, 0, b"first"), 1)
        r1 = XBeeRadio(p1)
        r1.write(frame[:9])  # half a frame, then the node goes away
        r1.close()
        with XBeeRadio(p2) as r2:
            for k in range(3):
                with XBeeRadio(p1) as r1:
                    r1.send(f"again {k}".encode())
                    (st,) = wait_events(r1, 1)
                    assert isinstance(st, TxStatus) and st.ok
                events = wait_events(r2, 1)
                assert [e.data for e in events if isinstance(e, RxPacket)] == [
                    f"again {k}".encode()]
        # radio 2 closed: frames for it wait in the pty; a reopening node starts afresh
        with XBeeRadio(p1) as r1:
            r1.send(b"nobody listening")
            wait_events(r1, 1)
            time.sleep(0.05)  # until the emulator has written it to radio 2's pty
        with XBeeRadio(p2) as r2, XBeeRadio(p1) as r1:
            r1.send(b"fresh")
            events = wait_events(r2, 1)
            assert [e.data for e in events if isinstance(e, RxPacket)][-1] == b"fresh"


def test_tcp_endpoint_for_a_node_on_another_host(tmp_path: Path) -> None:
    base = free_port()
    with emulator(tmp_path, 2, tcp_base_port=base) as emu:
        assert [r.tcp_port for r in emu.radios] == [base, base + 1]
        with XBeeRadio(f"socket://127.0.0.1:{base}") as net_node, \
                XBeeRadio(str(tmp_path / "radio-2")) as local:
            net_node.send(b"from afar")
            (rx,) = [e for e in wait_events(local, 1) if isinstance(e, RxPacket)]
            assert rx.data == b"from afar" and rx.source64 == address64(1)
            local.send(b"back", address64(1))
            events = wait_events(net_node, 2)
            assert [e.data for e in events if isinstance(e, RxPacket)] == [b"back"]
            assert any(isinstance(e, TxStatus) and e.ok for e in events)
        emu.request_stats()  # what SIGUSR1 does, from another thread
        deadline = time.monotonic() + 5
        while not emu.stats_path.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        doc = json.loads(emu.stats_path.read_text())
        assert doc["radios"]["1"]["rx_frames"] == 1 and doc["radios"]["2"]["rx_frames"] == 1


def _first_frames_over_tcp(tmp_path: Path, *, early: bool) -> list[tuple[tuple[int, int], ...]]:
    """The ACKs of a lockstep radio network whose radio 1 is on another host (TCP) and writes
    a packet in answer to the first frame: before the network saw the first FEED (`early`, as
    an OBC on another host can) or after."""
    port, base = free_port(socket.SOCK_DGRAM), free_port()
    emu = Emulator(LinkConfig(feed_port=port, tcp_base_port=base), 2, tmp_path, lockstep=True)
    emu.start()
    thread = threading.Thread(target=emu.run, daemon=True)
    thread.start()
    try:
        with XBeeRadio(f"socket://127.0.0.1:{base}") as far, \
                XBeeRadio(str(tmp_path / "radio-2")) as near:
            sim = Sim(port)
            if early:
                far.send(b"first frame")
                time.sleep(0.2)  # in the network's socket long before the first FEED
            acks = [sim.step(0, {1: fd.TX_BYTES_UNKNOWN, 2: fd.TX_BYTES_UNKNOWN})]
            if not early:
                far.send(b"first frame")
            for k in range(1, 12):
                acks.append(sim.step(k * 1000, {1: far.bytes_written, 2: near.bytes_written}))
            events = wait_events(near, 1)
            assert [e.data for e in events if isinstance(e, RxPacket)] == [b"first frame"]
    finally:
        emu.stop()
        thread.join(5)
        emu.close()
    return [a.rx_bytes for a in acks]


def test_lockstep_over_tcp_does_not_depend_on_when_the_first_answer_came(tmp_path: Path) -> None:
    """What a radio writes before its OBC reported a count is read at the FEED that counts it,
    whether it reached the network before the first FEED or after (swarm run --scheduler:
    docs/multihost.md), so lockstep runs over hosts are the runs on one host."""
    late = _first_frames_over_tcp(tmp_path / "late", early=False)
    early = _first_frames_over_tcp(tmp_path / "early", early=True)
    assert early == late
    assert dict(late[-1])[2] > 0 and dict(late[0]) == {1: 0, 2: 0}  # delivered, not at once
