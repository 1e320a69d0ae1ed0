"""Which worker of a Dask cluster runs which process of a swarm spread over hosts.

Pure: from the workers' addresses to a :class:`Placement`; :mod:`swarm.remote` starts the
processes where it says. The sim and the radio network share one worker (the feed between
them is one datagram per frame each way, and every radio byte passes through the radio
network, so they belong together); the OBCs are spread evenly over every worker, round robin
by UAV, the rig's worker taking the last turn of each round (it carries the sim already, so
it never holds more OBCs than another). UAV i and its pursued neighbour i + 1 then run on
different hosts whenever there are two. With one worker, everything runs on it.
"""

from __future__ import annotations

from collections.abc import Sequence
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


def place(n_uavs: int, workers: Sequence[str]) -> Placement:
    """The sim and radio network on the first worker (by address), the OBCs round robin over
    the others and then the rig's worker."""
    if not workers:
        raise ValueError("the cluster has no workers")
    ordered = sorted(set(workers))
    turns = [*ordered[1:], ordered[0]]
    return Placement(ordered[0], tuple(turns[(uav - 1) % len(turns)]
                                       for uav in range(1, n_uavs + 1)))


def host_of(worker: str) -> str:
    """The IP address (or host name) in a worker's address: what its processes bind."""
    host = urlsplit(worker if "://" in worker else f"tcp://{worker}").hostname
    if not host:
        raise ValueError(f"no host in the worker address {worker!r}")
    return host
