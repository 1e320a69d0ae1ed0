"""Helpers of the tests of a swarm spread over the network namespace hosts of
:mod:`swarm.netns` (`swarm run --scheduler`): the hosts' environment, the hosts or a skip,
the radio bytes a journal holds."""

from __future__ import annotations

import pytest

from obc import journal
from obc.journal import Channel, Kind
from swarm.netns import Hosts, NamespacesUnavailable


def radio_bytes(j: journal.Journal) -> bytes:
    """Every radio byte an OBC journaled reading."""
    return b"".join(r.payload for r in j.records
                    if r.kind == Kind.INPUT and r.channel == Channel.RADIO)


def hosts_or_skip(names: list[str]) -> Hosts:
    """The namespace hosts, entered (the caller exits them); the test skips with the reason
    when this machine cannot make them."""
    try:
        return Hosts(names).__enter__()
    except NamespacesUnavailable as exc:
        pytest.skip(f"cannot create network namespaces: {exc}")

