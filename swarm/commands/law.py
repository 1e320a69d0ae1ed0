"""The control laws the OBC can fly: list them, with their parameters.

``swarm law list`` names every law a scenario can select with ``control.law`` (the built-ins and
the entry points of group ``swarm_hils.laws`` of the installed packages) and where it comes
from; ``swarm law params NAME`` prints a law's OBC parameters (name, default, unit, range,
meaning), as ``docs/parameters.md`` does for the built-ins. ``swarm law check NAME`` runs the
conformance checks of :mod:`swarm.laws.check` on it: one line per check, exit 0 if all pass, 1 if
any fails, 2 (one line) if the law cannot be loaded or a ``--param NAME=VALUE`` is not one its
OBC would accept.
"""

from __future__ import annotations

import argparse

from obc.laws import registry
from obc.laws.base import Law, LawError
from obc.params import ParamRejected
from swarm.errors import UsageError
from swarm.laws import check as lawcheck


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    sub.add_parser("list", help="the laws installed, one a line")
    q = sub.add_parser("params", help="one law's OBC parameters")
    q.add_argument("name", help="a law's name, or package.module:Class")
    c = sub.add_parser("check", help="the conformance checks every law must pass")
    c.add_argument("name", help="a law's name, or package.module:Class")
    c.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="check at this value instead of the default (repeatable)")


def run(args: argparse.Namespace) -> int:
    if args.action == "list":
        for name, where in sorted(registry.installed().items()):
            try:
                summary = registry.load(name).summary
            except LawError as exc:
                summary = f"(cannot be loaded: {exc})"
            print(f"{name:16} {where:48} {summary}")
        return 0
    try:
        law = registry.load(args.name)
    except LawError as exc:
        raise UsageError(str(exc)) from None
    if args.action == "check":
        results = lawcheck.run(law, _values(args.param, law))
        for r in results:
            print(f"{'pass' if r.passed else 'FAIL'}  {r.check:14} {r.detail}")
        return 0 if all(r.passed for r in results) else 1
    print(f"{law.name}: {law.summary}; updates at {law.rate_param}")
    for s in law.params:
        print(f"  {s.name:16} {s.default:>10g} {s.unit or '-':>8}  {s.lo:g} .. {s.hi:g}  {s.doc}")
    return 0


def _values(given: list[str], law: Law) -> dict[str, float]:
    """The --param NAME=VALUE pairs, each a value the OBC would accept."""
    values: dict[str, float] = {}
    for item in given:
        name, _, text = item.partition("=")
        try:
            values[name] = float(text)
        except ValueError:
            raise UsageError(f"--param {item!r}: NAME=VALUE with a number for VALUE") from None
    try:
        lawcheck.table(law, values)
    except ParamRejected as exc:
        raise UsageError(f"--param {exc}") from None
    return values
