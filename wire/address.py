"""A UDP address as people write it: ``HOST:PORT`` (scenario files, the command line).

Every reader of such text uses :func:`parse_host_port`, so they accept and refuse the same
things. IPv6 literals keep their colons: the port is what follows the last one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wire import settings

MAX_PORT = 65535  # of UDP and TCP
ALLOWED = f"'host:port' with a port in 1..{MAX_PORT}"


@dataclass(frozen=True)
class Address:
    """The elements of a (host, port) pair of a configuration file (``elements=Address``):
    their declarations, which the file's reader checks."""

    host: str = field(metadata=settings.about("host name or address"))
    port: int = field(metadata=settings.about("UDP port", lo=1, hi=MAX_PORT))


class AddressError(ValueError):
    """Text that is not ``HOST:PORT``; the message names it and what is allowed."""


def parse_host_port(text: object, default_host: str | None = None) -> tuple[str, int]:
    """``(host, port)`` of ``"host:port"``.

    Parameters
    ----------
    text
        The address as written; anything else than a string is refused.
    default_host
        The host of ``":port"``; None: the host must be written.

    Returns
    -------
    tuple of (str, int)
        The host and the UDP port (1..65535).

    Raises
    ------
    AddressError
        With a one-line message naming the text and :data:`ALLOWED`.
    """
    if not isinstance(text, str):
        raise AddressError(f"{text!r}: expected {ALLOWED}")
    host, sep, port = text.rpartition(":")
    if not host and default_host is not None:
        host = default_host
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= MAX_PORT:
        raise AddressError(f"{text!r}: expected {ALLOWED}")
    return host, int(port)
