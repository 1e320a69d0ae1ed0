"""Blocks of consecutive free UDP ports, for runs that must not collide with others."""

from __future__ import annotations

import errno
import socket


def free_udp_block(count: int, host: str = "127.0.0.1") -> int:
    """A base port such that base .. base + count - 1 are free for UDP now (best effort: the
    ports are released again before the caller binds them)."""
    for _ in range(200):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind((host, 0))
            base = s.getsockname()[1]
        if base + count >= 65000:
            continue
        socks = []
        try:
            for p in range(base, base + count):
                t = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(t)
                t.bind((host, p))
            return base
        except OSError:
            continue
        finally:
            for t in socks:
                t.close()
    raise OSError(errno.EADDRINUSE, f"no block of {count} free UDP ports on {host}")
