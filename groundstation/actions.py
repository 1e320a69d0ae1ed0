"""What a ground-station command does: the parameter operations it starts and its result text.

The interactive terminal and the one-shot ``swarm gcs list|get|set|formation`` share these,
so both say the same thing in the same words. An :class:`Action` is done when all its
operations are; it succeeded only if every one of them did (a UAV confirmed every value).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from groundstation import reshape
from groundstation.paramclient import FetchParams, GetParam, ParamOp, SetParam
from groundstation.swarmstate import SwarmState
from obc.laws import registry
from obc.paramdefs import param_specs
from obc.params import ParamSpec

ALL = "all"
COMPACT_WIDTH = 110


def known_specs() -> dict[str, ParamSpec]:
    """Every parameter an OBC may have (6-DOF included, every built-in law's), for units and
    meanings; an OBC flying another law lists its own, which a ground station learns from it."""
    specs: dict[str, ParamSpec] = {}
    for law in registry.BUILTIN:
        specs.update((s.name, s) for s in param_specs("sixdof", law=law))
    return specs


@dataclass
class Action:
    title: str
    ops: list[ParamOp]
    describe: Callable[[], list[str]]  # result lines, once every operation is done
    preface: list[str] = field(default_factory=list)  # lines worth showing at the start

    @property
    def done(self) -> bool:
        return all(op.done for op in self.ops)

    @property
    def errors(self) -> list[str]:
        return [op.error for op in self.ops if op.error is not None]

    @property
    def ok(self) -> bool:
        return self.done and not self.errors

    def result(self) -> list[str]:
        """What succeeded, then a line per failure."""
        return self.describe() + [f"{self.title}: FAILED: {e}" for e in self.errors]


def resolve_uavs(state: SwarmState, which: str) -> list[int]:
    """'all' or a system id -> system ids."""
    if which == ALL:
        if state.expected is not None:
            return list(range(1, state.expected + 1))
        return sorted(state.uavs)
    try:
        sysid = int(which)
    except ValueError:
        raise ValueError(f"UAV {which!r}: expected a system id or 'all'") from None
    if not 1 <= sysid <= 255:
        raise ValueError(f"UAV {sysid}: system ids are 1..255")
    if state.expected is not None and sysid > state.expected:
        raise ValueError(f"UAV {sysid}: the swarm has UAVs 1..{state.expected}")
    return [sysid]


def _value_text(name: str, value: float, specs: dict[str, ParamSpec]) -> str:
    spec = specs.get(name)
    unit = f" {spec.unit}" if spec is not None and spec.unit else ""
    return f"{value:.7g}{unit}"


def list_action(uavs: Sequence[int], *, compact: bool = False) -> Action:
    """Every parameter by index: one per line with unit and meaning, or (`compact`, for the
    terminal's message area) NAME=value wrapped into lines of COMPACT_WIDTH."""
    ops = [FetchParams(u) for u in uavs]
    specs = known_specs()

    def describe() -> list[str]:
        lines = []
        for op in ops:
            if not op.ok:
                continue
            names = [op.index[i] for i in sorted(op.index)]
            if compact:
                lines += textwrap.wrap(f"UAV {op.sysid} ({op.count}): " + "  ".join(
                    f"{n}={op.values[n]:.6g}" for n in names), COMPACT_WIDTH,
                    subsequent_indent="  ")
                continue
            lines.append(f"UAV {op.sysid}: {op.count} parameters")
            for name in names:
                spec = specs.get(name)
                doc = f"  {spec.doc}" if spec is not None else ""
                lines.append(f"  {name:16} {_value_text(name, op.values[name], specs):>16}{doc}")
        return lines

    return Action(f"list {','.join(map(str, uavs))}", list(ops), describe)


def get_action(uavs: Sequence[int], name: str) -> Action:
    name = name.upper()
    ops = [GetParam(u, name) for u in uavs]
    specs = known_specs()

    def describe() -> list[str]:
        return [f"UAV {op.sysid}: {name} = {_value_text(name, op.value, specs)}"
                for op in ops if op.ok and op.value is not None]

    return Action(f"get {name}", list(ops), describe)


def set_action(uavs: Sequence[int], name: str, value: float) -> Action:
    name = name.upper()
    ops = [SetParam(u, name, value) for u in uavs]
    specs = known_specs()

    def describe() -> list[str]:
        return [f"UAV {op.sysid}: {name} = {_value_text(name, op.echo, specs)} confirmed"
                for op in ops if op.ok and op.echo is not None]

    return Action(f"set {name}", list(ops), describe)


def formation_action(state: SwarmState, separations_deg: Sequence[float],
                     radius_m: float | None = None) -> Action:
    """Design the gains now (raises FormationError when it cannot) and push PUR_RHO."""
    p = reshape.plan(state, separations_deg, radius_m)
    ops = reshape.operations(p)
    n = len(p.design.rho)
    heads = "".join(f"{f'f{i + 1}{(i + 1) % n + 1}':>8}" for i in range(n))
    preface = [
        f"formation: keep R = {p.radius_kept_m:.2f} m ({p.radius_source}), k = "
        f"{p.design.k:.4g}, d = {p.design.d}, rho_eq {p.design.rho_eq:.4g}",
        f"{'':12}{heads}{'R_m':>8}",
        f"{'requested':12}" + "".join(f"{f:8.2f}" for f in p.requested_deg)
        + f"{p.radius_kept_m:8.2f}",
        f"{'predicted':12}" + "".join(f"{f:8.2f}" for f in p.predicted.separations_deg)
        + f"{p.predicted.radius_m:8.2f}",
        f"{'rho now':12}" + "".join(f"{r:8.3f}" for r in p.current_rho),
        f"{'rho new':12}" + "".join(f"{r:8.3f}" for r in p.design.rho),
    ]
    measured = state.measured()
    if measured is not None:
        preface.append(f"{'measured':12}" + "".join(
            f"{math.degrees(f):8.2f}" for f in measured.separations_rad)
            + f"{float(sum(measured.radii_m) / n):8.2f}")

    def describe() -> list[str]:
        done = [op for op in ops if op.ok]
        if not done:
            return []
        who = "every UAV" if len(done) == len(ops) else "only UAV " + ", ".join(
            str(op.sysid) for op in done)
        return [f"formation: {who} confirmed its new {'/'.join(sorted({op.name for op in done}))}"
                f" ({', '.join(f'{op.sysid}: {op.echo:.4f}' for op in done)})"]

    return Action("formation", list(ops), describe, preface)


def gain_requests(state: SwarmState, pending: set[tuple[int, str]]) -> list[GetParam]:
    """GetParam for PUR_RHO / PUR_K of UAVs whose values are not known (and not asked)."""
    ops: list[GetParam] = []
    for u in state.sorted():
        for name in ("PUR_RHO", "PUR_K"):
            if name not in u.params and (u.sysid, name) not in pending:
                pending.add((u.sysid, name))
                ops.append(GetParam(u.sysid, name))
    return ops
