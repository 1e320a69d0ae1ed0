"""The UDP ports of a run: a default layout that fits any number of UAVs, and the clash check.

A run of N UAVs binds, on ``ports.host``: the ground-station ports ``obc_gcs_base + i``
(i = 1..N; PX4 SITL's 14540 + i, kept for every N), the sim's one port, the radio network's feed
port and the HIL ports ``obc_hil_base + i``. The last three form one block: sim = B,
link_feed = B + 30, obc_hil_base = B + 40. By default B = 14560 (sim 14560, feed 14590, HIL
14601..), unless the ground-station ports or a port given explicitly reach into the block: then
it starts just past them (from 20 UAVs on, with the default ground-station base: B = 14541 + N).
A port given explicitly stays where it is; a clash between explicit ones is refused, naming
both ranges, the number of UAVs and the fix.

Pure functions of their arguments (no socket is opened here: whether the ports are free when a
run starts is the launcher's check).
"""

from __future__ import annotations

import dataclasses
import ipaddress
from dataclasses import dataclass

from sim.config import SimConfig
from wire import hil
from wire.address import MAX_PORT
from wire.settings import like, setting

FEED_OFFSET = hil.DEFAULT_LINK_FEED_PORT - hil.DEFAULT_SIM_PORT  # 30
HIL_OFFSET = hil.DEFAULT_OBC_HIL_BASE - hil.DEFAULT_SIM_PORT  # 40
FIELDS = ("sim", "link_feed", "obc_hil_base", "obc_gcs_base")


class PortError(ValueError):
    """A layout that cannot work: `field` (a `ports.` key) is the one to change."""

    def __init__(self, field: str, value: object, allowed: str) -> None:
        super().__init__(f"ports.{field}: {value!r}: expected {allowed}")
        self.field = field
        self.value = value
        self.allowed = allowed


@dataclass(frozen=True)
class PortBlock:
    """Consecutive ports one scenario field stands for."""

    field: str  # "sim", "link_feed", "obc_hil_base" or "obc_gcs_base"
    first: int
    count: int

    @property
    def last(self) -> int:
        return self.first + self.count - 1

    def overlaps(self, other: PortBlock) -> bool:
        return self.first <= other.last and other.first <= self.last

    def describe(self) -> str:
        if self.count == 1:
            return f"ports.{self.field} {self.first}"
        return f"ports.{self.field} + 1..{self.count} = {self.first}..{self.last}"


@dataclass(frozen=True)
class Ports:
    """The scenario's ``ports:`` section. The defaults are the layout of up to 19 UAVs; a port
    the scenario does not give is placed by :func:`layout`, whatever the number of UAVs."""

    host: str = setting(hil.DEFAULT_HOST, "the address every process binds (0.0.0.0: listen "
                        "on the network)")
    sim: int = like(SimConfig, "sim_port")  # the sim process's own settings
    obc_hil_base: int = like(SimConfig, "obc_hil_base")
    obc_gcs_base: int = setting(hil.DEFAULT_OBC_GCS_BASE, "UAV i serves ground stations on "
                                "base + i, as PX4 SITL does (base <= 65535 - N)", lo=1,
                                hi=MAX_PORT)
    link_feed: int = setting(hil.DEFAULT_LINK_FEED_PORT, "the radio network's feed from the sim",
                             lo=1, hi=MAX_PORT)
    gcs_out: tuple[str, int] | None = setting(
        None, "`HOST:PORT`: the OBCs also send telemetry there (QGC's 127.0.0.1:14550)",
        default_doc="null")

    def blocks(self, n: int) -> list[PortBlock]:
        """The ports a run of `n` UAVs binds, one block per scenario field."""
        return [PortBlock("sim", self.sim, 1), PortBlock("link_feed", self.link_feed, 1),
                PortBlock("obc_hil_base", self.obc_hil_base + 1, n),
                PortBlock("obc_gcs_base", self.obc_gcs_base + 1, n)]

    def all_udp(self, n: int) -> dict[str, int]:
        """Every UDP port a run of `n` UAVs binds, by what binds it."""
        ports = {"ports.sim": self.sim, "ports.link_feed": self.link_feed}
        for i in range(1, n + 1):
            ports[f"ports.obc_hil_base (UAV {i})"] = self.obc_hil_base + i
            ports[f"ports.obc_gcs_base (UAV {i})"] = self.obc_gcs_base + i
        return ports

    def span(self, n: int) -> tuple[int, int]:
        """(lowest, highest) port a run of `n` UAVs binds: runs side by side need disjoint
        spans (e.g. ``shifted(k * (hi - lo + 1))`` for run k)."""
        blocks = self.blocks(n)
        return min(b.first for b in blocks), max(b.last for b in blocks)

    def shifted(self, offset: int, n: int) -> Ports:
        """Every bound port moved by `offset` (``--port-offset``); ValueError if one would
        leave 1..65535."""
        lo, hi = self.span(n)
        if lo + offset < 1 or hi + offset > MAX_PORT:
            raise ValueError(f"the ports of {n} UAVs span {lo}..{hi}, so the offset must be "
                             f"in {1 - lo}..{MAX_PORT - hi}")
        return dataclasses.replace(
            self, sim=self.sim + offset, obc_hil_base=self.obc_hil_base + offset,
            obc_gcs_base=self.obc_gcs_base + offset, link_feed=self.link_feed + offset)


def layout(n: int, host: str = hil.DEFAULT_HOST, *, sim: int | None = None,
           link_feed: int | None = None, obc_hil_base: int | None = None,
           obc_gcs_base: int | None = None, gcs_out: tuple[str, int] | None = None) -> Ports:
    """The ports of a run of `n` UAVs: those given as given, the others by the default layout
    (see the module's docstring). PortError names the field to change when they clash."""
    given = {k: v for k, v in (("sim", sim), ("link_feed", link_feed),
                               ("obc_hil_base", obc_hil_base)) if v is not None}
    gcs_base = hil.DEFAULT_OBC_GCS_BASE if obc_gcs_base is None else obc_gcs_base
    start = hil.DEFAULT_SIM_PORT
    while True:
        ports = Ports(host, given.get("sim", start), given.get("obc_hil_base", start + HIL_OFFSET),
                      gcs_base, given.get("link_feed", start + FEED_OFFSET), gcs_out)
        blocks = ports.blocks(n)
        placed = [b for b in blocks if b.field not in given and b.field != "obc_gcs_base"]
        fixed = [b for b in blocks if b not in placed]
        # Start the default block again just past the highest fixed block any of it hits.
        past = [f.last + 1 for p in placed for f in fixed if p.overlaps(f)]
        if not past:
            break
        start = max(past)
    explicit = set(given) | ({"obc_gcs_base"} if obc_gcs_base is not None else set())
    check(ports, n, explicit)
    return ports


def check(ports: Ports, n: int, explicit: set[str] | frozenset[str] = frozenset(FIELDS)
          ) -> None:
    """PortError unless every port of `n` UAVs is in 1..65535, no two clash and gcs_out is not
    one of them; the field named is one of `explicit` when a clash involves one."""
    blocks = ports.blocks(n)
    for b in blocks:
        if b.last > MAX_PORT:
            raise PortError(b.field, getattr(ports, b.field),
                            f"ports up to {MAX_PORT}: {b.describe()} for {n} UAVs; choose a "
                            f"lower ports.{b.field} (or leave it out)")
    for i, a in enumerate(blocks):
        for b in blocks[i + 1:]:
            if a.overlaps(b):
                culprit, other = (b, a) if b.field in explicit or a.field not in explicit \
                    else (a, b)
                what = ("a port" if culprit.count == 1
                        else f"a base whose {culprit.describe()} are")
                raise PortError(
                    culprit.field, getattr(ports, culprit.field),
                    f"{what} clear of {other.describe()} with {n} UAVs; leave "
                    f"ports.{culprit.field} out (the default layout fits any number of UAVs) "
                    "or move it")
    if ports.gcs_out is not None and _same_host(ports.gcs_out[0], ports.host):
        for b in blocks:
            if b.first <= ports.gcs_out[1] <= b.last:
                address = f"{ports.gcs_out[0]}:{ports.gcs_out[1]}"
                raise PortError(
                    "gcs_out", address,
                    f"a ground station's address that the run does not bind itself: it is in "
                    f"{b.describe()} with {n} UAVs; let the ground station listen outside "
                    f"{b.first}..{b.last} or move ports.{b.field}")


def _same_host(a: str, b: str) -> bool:
    """Whether two host strings may name this machine's same address (so one port clashes)."""
    if a == b or "0.0.0.0" in (a, b):
        return True
    try:
        return ipaddress.ip_address(_loopback(a)).is_loopback and \
            ipaddress.ip_address(_loopback(b)).is_loopback
    except ValueError:
        return False


def _loopback(host: str) -> str:
    return "127.0.0.1" if host == "localhost" else host
