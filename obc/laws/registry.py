"""Finding a control law by the name a scenario gives it.

A name is one of three things, tried in this order:

* a built-in law (:data:`BUILTIN`);
* an entry point in the group ``swarm_hils.laws`` of any installed package
  (``name = "pkg.mod:Class"``
  under ``[project.entry-points."swarm_hils.laws"]`` in its ``pyproject.toml``);
* ``package.module:Class``, imported as it is.

:func:`load` returns a fresh instance and checks its declarations (:func:`check_declared`),
so a law that declares a parameter twice or a rate that is not one of its parameters is
refused when it is selected, not in flight.
"""

from __future__ import annotations

import importlib
from importlib import metadata

from obc.laws.base import Law, LawError
from obc.laws.cyclic_pursuit import CyclicPursuit
from obc.params import ParamSpec

ENTRY_POINT_GROUP = "swarm_hils.laws"
DEFAULT = CyclicPursuit.name
# name: "module:Class" of the laws that ship with swarm-hils (imported only when selected)
BUILTIN: dict[str, str] = {
    CyclicPursuit.name: "obc.laws.cyclic_pursuit:CyclicPursuit",
    "dcf": "obc.laws.dcf:DistributedCircularFormation",
}


def installed() -> dict[str, str]:
    """Every law that can be selected by a plain name: name -> ``module:Class``."""
    found = dict(BUILTIN)
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        found.setdefault(ep.name, ep.value)
    return found


def target(name: str) -> str:
    """The ``module:Class`` that `name` selects, or :class:`LawError` listing what exists."""
    if name in BUILTIN:  # without reading every installed package's entry points
        return BUILTIN[name]
    laws = installed()
    if name in laws:
        return laws[name]
    if ":" in name:
        return name
    raise LawError(f"unknown control law {name!r}: one of {', '.join(sorted(laws))}, or "
                   "package.module:Class")


def names() -> tuple[str, ...]:
    """The laws a plain name selects, sorted: the choices a configuration lists."""
    return tuple(sorted(installed()))


def refusal(name: str) -> str | None:
    """Why `name` selects no law that loads (None: it does); a built-in name passes only if
    its module imports, so that a configuration is refused before a process starts."""
    try:
        load(name)
    except LawError as exc:
        return str(exc)
    return None


def load(name: str) -> Law:
    """A fresh instance of the law `name` (:class:`LawError` saying why it cannot be)."""
    where = target(name)
    module_name, _, attr = where.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - a user's module may fail in any way on import
        raise LawError(f"control law {name!r}: cannot import {module_name} "
                       f"({type(exc).__name__}: {exc})") from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise LawError(f"control law {name!r}: {module_name} has no {attr}")
    try:
        law: Law = cls()  # checked just below
    except Exception as exc:  # noqa: BLE001 - nor may its constructor
        raise LawError(f"control law {name!r}: {where}() raised {type(exc).__name__}: "
                       f"{exc}") from None
    check_declared(law, name)
    return law


def check_declared(law: object, name: str) -> None:
    """That `law` has what :class:`obc.laws.base.Law` asks, declared consistently."""
    missing = [a for a in ("name", "summary", "params", "rate_param", "needs_target_position",
                           "update", "listens_to", "initial_state", "idle_telemetry",
                           "broadcast_rate_hz", "predicted") if not hasattr(law, a)]
    if missing:
        raise LawError(f"control law {name!r}: missing {', '.join(missing)} (subclass "
                       "obc.laws.base.LawBase)")
    params = law.params  # type: ignore[attr-defined]  # hasattr checked above
    if not all(isinstance(p, ParamSpec) for p in params):
        raise LawError(f"control law {name!r}: params must be obc.params.ParamSpec")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise LawError(f"control law {name!r}: a parameter is declared twice in {names}")
    rate_param = law.rate_param  # type: ignore[attr-defined]  # hasattr checked above
    if rate_param not in names:
        raise LawError(f"control law {name!r}: rate_param "
                       f"{rate_param!r} is not one of its parameters")
