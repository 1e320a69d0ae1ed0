"""A Dask scheduler and workers in the network namespaces of :mod:`netns`, for the tests of a
swarm spread over hosts (`swarm run --scheduler`)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from obc import journal
from obc.journal import Channel, Kind
from swarm.netns import Hosts, NamespacesUnavailable

ROOT = Path(__file__).resolve().parents[1]


def cluster_env() -> dict[str, str]:
    return dict(os.environ, MPLBACKEND="Agg", DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED="False")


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

