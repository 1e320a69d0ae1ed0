"""Which worker of a Dask cluster runs which process of a swarm spread over hosts.

Pure: from the workers' addresses to a :class:`Placement`; :mod:`swarm.rig.remote` starts the
processes where it says. The sim and the radio network share one worker (the feed between
them is one datagram per frame each way, and every radio byte passes through the radio
network, so they belong together); the OBCs are spread evenly over every worker, round robin
by UAV, the rig's worker taking the last turn of each round (it carries the sim already, so
it never holds more OBCs than another). UAV i and its pursued neighbour i + 1 then run on
different hosts whenever there are two. With one worker, everything runs on it.

A scenario's ``placement:`` section pins UAVs to workers by name (:func:`pins_by_address`
turns the names into addresses); the unpinned UAVs then take the round robin's turns in UAV
order, as if the pinned ones were not there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from urllib.parse import urlsplit


@dataclass(frozen=True)
class Placement:
    """Dask worker addresses (``tcp://10.0.0.2:40123``) of a swarm's processes."""

    rig: str  # the sim and the radio network
    obcs: tuple[str, ...]  # UAV 1..N

    def obc(self, uav: int) -> str:
        return self.obcs[uav - 1]

    def workers(self) -> list[str]:
        """Every worker that runs something, the rig's first."""
        return [self.rig, *sorted(set(self.obcs) - {self.rig})]


def place(n_uavs: int, workers: Sequence[str], pinned: Mapping[int, str] | None = None
          ) -> Placement:
    """The sim and radio network on the first worker (by address), the OBCs round robin over
    the others and then the rig's worker; a UAV in `pinned` (UAV: worker address) on its
    worker instead."""
    if not workers:
        raise ValueError("the cluster has no workers")
    ordered = sorted(set(workers))
    pinned = pinned or {}
    stray = sorted(set(pinned.values()) - set(ordered))
    if stray:
        raise ValueError(f"UAVs pinned to {stray[0]}, not a worker of the cluster")
    turns = [*ordered[1:], ordered[0]]
    free = (uav for uav in range(1, n_uavs + 1) if uav not in pinned)
    spread = {uav: turns[k % len(turns)] for k, uav in enumerate(free)}
    return Placement(ordered[0], tuple(pinned.get(uav) or spread[uav]
                                       for uav in range(1, n_uavs + 1)))


class UnknownWorker(ValueError):
    """A scenario pins UAVs to a worker name the cluster does not have."""

    def __init__(self, name: str, known: Sequence[str]) -> None:
        self.name = name
        self.known = tuple(known)
        have = ", ".join(self.known) or "no workers"
        super().__init__(f"no worker named {name!r} in the cluster (it has {have})")


def pins_by_address(pins: Mapping[str, Sequence[int]], names: Mapping[str, str]
                    ) -> dict[int, str]:
    """UAV: worker address, from the scenario's pins (worker name: UAVs) and the cluster's
    workers (name: address); :class:`UnknownWorker` for a name the cluster lacks."""
    for name in pins:
        if name not in names:
            raise UnknownWorker(name, sorted(names))
    return {uav: names[name] for name, uavs in pins.items() for uav in uavs}


def host_of(worker: str) -> str:
    """The IP address (or host name) in a worker's address: what its processes bind."""
    host = urlsplit(worker if "://" in worker else f"tcp://{worker}").hostname
    if not host:
        raise ValueError(f"no host in the worker address {worker!r}")
    return host
