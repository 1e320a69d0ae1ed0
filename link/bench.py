"""Benchmark of the link emulator: many radios broadcasting at once, in real time.

:func:`bench_link` starts the emulator in its own process (as ``swarm link`` would run it),
opens every radio's pty, and from this process writes one broadcast TX64 request of
``payload_bytes`` per radio every ``1 / rate_hz`` seconds (each radio at its own random phase),
draining everything the radios send back. It reports what the emulator's statistics say was
carried (frames delivered per second, loss by cause) and the emulator process's CPU share from
``/proc/<pid>/stat``. The default load, 100 radios x 2 Hz x 60 bytes, puts the 250 kbps channel
near saturation (200 frames/s x 2.98 ms of air time = 60 % busy).

In realtime the emulator can only timestamp a host's write when it reads it; writes that arrive
while its loop is busy are read together and start their CSMA almost at once, so the collision
loss measured here is above what the pure model gives for the same offered load (exact times,
as in lockstep runs).
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import random
import select
import signal
import tempfile
import time
import tty
from dataclasses import replace
from pathlib import Path

from link.config import LinkConfig
from link.emulator import serve
from link.firmware import personality
from link.node import XBeeStream


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])  # utime + stime (fields 14 and 15 of the line)
    return ticks / os.sysconf("SC_CLK_TCK")


def bench_link(n_radios: int = 100, rate_hz: float = 2.0, payload_bytes: int = 60,
               duration_s: float = 10.0, *, config: LinkConfig | None = None,
               status_frames: bool = True, seed: int = 0) -> dict[str, object]:
    """Run the load for `duration_s` of wall time; return the measured numbers."""
    config = config or LinkConfig()
    if payload_bytes > personality(config.firmware).max_payload:
        raise ValueError(f"payload_bytes {payload_bytes} exceeds the firmware's NP")
    config = replace(config, feed_port=None, tcp_base_port=None)
    rng = random.Random(seed)
    with tempfile.TemporaryDirectory(prefix="link-bench-") as tmp:
        stats_path = Path(tmp) / "stats.json"
        ctx = multiprocessing.get_context("spawn")
        proc = ctx.Process(target=serve, args=(config, n_radios, tmp, str(stats_path)),
                           daemon=True)
        proc.start()
        assert proc.pid is not None
        fds: list[int] = []
        try:
            paths = [Path(tmp) / f"radio-{k + 1}" for k in range(n_radios)]
            deadline = time.monotonic() + 60.0
            while not all(p.is_symlink() for p in paths):
                if time.monotonic() > deadline or not proc.is_alive():
                    raise RuntimeError("the emulator did not start")
                time.sleep(0.05)
            for p in paths:
                fd = os.open(p, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
                tty.setraw(fd)
                fds.append(fd)
            frames = []
            for _ in range(n_radios):
                payload = bytes(rng.randrange(256) for _ in range(payload_bytes))
                stream = XBeeStream(config.firmware, config.api_mode)
                frames.append([stream.transmit(payload, want_status=status_frames)
                               for _ in range(255)])
            period = 1.0 / rate_hz
            t_start = time.monotonic() + 0.2
            due = sorted((t_start + rng.random() * period, k) for k in range(n_radios))
            counts = [0] * n_radios
            received = 0
            written = 0
            cpu0 = _cpu_seconds(proc.pid)
            wall0 = time.monotonic()
            t_end = t_start + duration_s
            poller = select.poll()
            for fd in fds:
                poller.register(fd, select.POLLIN)
            while True:
                now = time.monotonic()
                if now >= t_end:
                    break
                while due and due[0][0] <= now:
                    t, k = due.pop(0)
                    data = frames[k][counts[k] % 255]
                    counts[k] += 1
                    # A full pty is a UART overrun: the frame is lost and not counted as
                    # written, which is what the benchmark measures.
                    with contextlib.suppress(BlockingIOError):
                        written += os.write(fds[k], data)
                    due.append((t + period, k))
                    due.sort()
                wait = max(0.0, min(due[0][0], t_end) - time.monotonic())
                for fd, _ in poller.poll(wait * 1000.0):
                    with contextlib.suppress(BlockingIOError):  # woken, nothing left to read
                        received += len(os.read(fd, 65536))
            wall = time.monotonic() - wall0
            cpu = _cpu_seconds(proc.pid) - cpu0
            os.kill(proc.pid, signal.SIGTERM)
            proc.join(30)
        finally:
            for fd in fds:
                with contextlib.suppress(OSError):  # measured already: a failure changes no number
                    os.close(fd)
            if proc.is_alive():
                proc.kill()
                proc.join()
        doc = json.loads(stats_path.read_text())
    totals = doc["totals"]
    net = doc["network"]
    sent = sum(counts)
    return {
        "n_radios": n_radios, "rate_hz": rate_hz, "payload_bytes": payload_bytes,
        "duration_s": round(wall, 3), "firmware": config.firmware, "baud": config.baud,
        "requests_written": sent, "bytes_written_by_hosts": written,
        "bytes_read_by_hosts": received,
        "tx_requests_per_s": round(totals["tx_requests"] / wall, 1),
        "frames_delivered_per_s": round(totals["rx_frames"] / wall, 1),
        # air time of every transmission / wall time (above 1: transmissions overlapped)
        "air_time_fraction": round(totals["airtime_s"] / wall, 3),
        "lost": totals["lost"], "cca_failures": totals["cca_failures"],
        "serial_overflow": totals["serial_overflow"], "di_overflow": totals["di_overflow"],
        "delivery_ratio": round(totals["delivered"] / max(1, totals["delivered"] + sum(
            totals["lost"].values())), 4),
        "emulator_cpu_fraction": round(cpu / wall, 3),
        "max_lag_s": round(net["max_lag_s"], 4),
        "late_step_fraction": round(net["late_steps"] / max(1, net["steps"]), 4),
    }
