"""One declaration per setting: a configuration dataclass field's unit, bounds and meaning.

Otherwise a setting is described in several places (the dataclass field, the scenario reader's
``take_*`` call with its bounds, a list of ranges beside the class, the documents' tables) that
drift apart. Here it is written once, as the field's metadata::

    range_m: float = setting(1500.0, "hard range limit", unit="m", lo=0.0, lo_open=True)

and everything else reads it: the dataclass's own check (:func:`check`), the scenario reader
(``swarm.scenario.schema.Section.take_declared``), the process configuration files
(:mod:`wire.configfile`) and the documentation tests. So a bound, a unit or a file key cannot
differ between the places that use it. A condition between two settings (one rate's period a
whole number of another's) is a :class:`Rule`, declared once on the class beside them.

This module is in ``wire/``, the ground floor, because every layer declares settings; it imports
only the standard library.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeGuard, TypeVar

T = TypeVar("T")

METADATA_KEY = "setting"  # the key of a field's metadata that holds its Setting


@dataclass(frozen=True)
class Setting:
    """What a setting means and which values it takes (None bounds: unbounded)."""

    doc: str  # its meaning, one phrase (the documents' tables show it verbatim)
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # lo itself is refused
    hi_open: bool = False
    choices: tuple[str, ...] | None = None  # a string setting takes one of these
    key: str | None = None  # its key in a scenario file, when that is not the field's name
    default_doc: str = ""  # the default in words, when it is not a plain value ("origin")
    param: str = ""  # the OBC parameter the value becomes (its range and meaning are its own)
    reason: str = ""  # why the range is what it is, which messages say after it
    # A fixed-length list whose elements differ (sim.home: latitude, longitude, altitude): the
    # class whose declared fields are its elements, in order, each with its own bounds.
    elements: type[Any] | None = None
    # Choices known only when a file is read (the airframes shipped): computed then.
    choices_from: Callable[[], tuple[str, ...]] | None = None
    # A string setting that also takes values no list holds (a law's package.module:Class):
    # those values in words, and the check of every value (why it is refused; None: taken).
    others: str = ""
    accepts: Callable[[str], str | None] | None = None
    # The default as a file writes it, for a field the reader resolves and the dataclass holds
    # without one (sees_target's "all": one flag per agent, true). None: it has none.
    file_default: object = None

    def options(self) -> tuple[str, ...] | None:
        """The choices of a string setting, declared or computed now (None: any string)."""
        return self.choices if self.choices_from is None else self.choices_from()

    def note(self) -> str:
        """What an error message adds after the range: where the range comes from."""
        if self.param:
            return f" (the OBC's {self.param}: {self.doc})"
        return f" ({self.reason})" if self.reason else ""

    def interval(self) -> str:
        """The allowed range as written in messages and tables: ``(0, 1]``, ``[0, inf]``."""
        return interval(self.lo, self.hi, self.lo_open, self.hi_open)

    def admits(self, x: float) -> bool:
        """Whether the number `x` is within the bounds."""
        if not math.isfinite(x):
            return False
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            return False
        return self.hi is None or not (x > self.hi or (self.hi_open and x == self.hi))


@dataclass(frozen=True)
class Rule:
    """A condition between settings, declared once beside them: a section class lists its rules
    as ``RULES``; the documents show `text`, the reader applies `broken`."""

    key: str  # the key an error names, in the section's vocabulary (dotted below it)
    text: str  # the rule in the documents' words
    # the section's values by field name -> None, or (the value the error names, what would be
    # allowed: the message's end)
    broken: Callable[[Mapping[str, Any]], tuple[object, str] | None]


def rules(cls: type[Any]) -> tuple[Rule, ...]:
    """The rules section class `cls` declares (``RULES``; none: ())."""
    found: tuple[Rule, ...] = getattr(cls, "RULES", ())
    return found


def first_broken(cls: type[Any], values: Mapping[str, Any]
                 ) -> tuple[str, object, str] | None:
    """The first of `cls`'s rules that `values` (by field name) break, as (its key, the value
    the error names, what would be allowed); None when they keep every one."""
    for rule in rules(cls):
        broken = rule.broken(values)
        if broken is not None:
            return (rule.key, *broken)
    return None


def interval(lo: float | None, hi: float | None, lo_open: bool = False,
             hi_open: bool = False) -> str:
    """A range as text; integers are written whole (a seed's 2**63 - 1 is not 9.22337e+18)."""
    def show(x: float | None, none: str) -> str:
        if x is None:
            return none
        return str(x) if isinstance(x, int) else f"{x:g}"

    return (f"{'(' if lo_open else '['}{show(lo, '-inf')}, "
            f"{show(hi, 'inf')}{')' if hi_open else ']'}")


def about(doc: str, *, unit: str = "", lo: float | None = None, hi: float | None = None,
          lo_open: bool = False, hi_open: bool = False, choices: tuple[str, ...] | None = None,
          key: str | None = None, default_doc: str = "", param: str = "", reason: str = "",
          elements: type[Any] | None = None,
          choices_from: Callable[[], tuple[str, ...]] | None = None, others: str = "",
          accepts: Callable[[str], str | None] | None = None,
          file_default: object = None) -> Mapping[str, Setting]:
    """The metadata of a declared field (for ``field(default_factory=..., metadata=...)``, or
    ``field(metadata=...)`` for a field without a default)."""
    return {METADATA_KEY: Setting(doc, unit, lo, hi, lo_open, hi_open, choices, key,
                                   default_doc, param, reason, elements, choices_from, others,
                                   accepts, file_default)}


def setting(default: T, doc: str, *, unit: str = "", lo: float | None = None,
            hi: float | None = None, lo_open: bool = False, hi_open: bool = False,
            choices: tuple[str, ...] | None = None, key: str | None = None,
            default_doc: str = "", param: str = "", reason: str = "",
            elements: type[Any] | None = None,
            choices_from: Callable[[], tuple[str, ...]] | None = None, others: str = "",
            accepts: Callable[[str], str | None] | None = None) -> T:
    """A dataclass field with `default` and its declaration (see :class:`Setting`)."""
    meta = about(doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                 choices=choices, key=key, default_doc=default_doc, param=param, reason=reason,
                 elements=elements, choices_from=choices_from, others=others,
                 accepts=accepts)
    return dataclasses.field(default=default, metadata=meta)


def like(cls: type[Any], name: str, *, key: str | None = None,
         default: object = dataclasses.MISSING) -> Any:
    """A field declared as field `name` of dataclass `cls` is (same default, unit, range and
    meaning), for a class that holds the same setting under its own name: the scenario's
    ``sim.step`` and the sim process's ``step_s`` are one setting, declared once.
    `key`: the new field's key in a file (None: its own name); `default`: the new field's,
    where `cls` has none (a process's home latitude, of the home point's required one)."""
    original = _field(cls, name)
    own = original.default if default is dataclasses.MISSING else default
    return dataclasses.field(default=own, metadata=about_like(cls, name, key=key))


def about_like(cls: type[Any], name: str, *, key: str | None = None) -> Mapping[str, Setting]:
    """As :func:`like`, the metadata only: for ``field(metadata=...)`` of a field that has no
    default (so that type checkers see none either: the scenario's ``agents.speed``)."""
    setting_ = _field(cls, name).metadata[METADATA_KEY]
    return {METADATA_KEY: dataclasses.replace(setting_, key=key)}


def _field(cls: type[Any], name: str) -> dataclasses.Field[Any]:
    for f in dataclasses.fields(cls):
        if f.name == name and METADATA_KEY in f.metadata:
            return f
    raise KeyError(f"{cls.__name__}.{name} is not a declared setting")


@dataclass(frozen=True)
class Declared:
    """One declared field of a class, resolved: what the readers iterate."""

    name: str  # the dataclass field
    key: str  # its key in a scenario file
    hint: Any  # its resolved type hint
    default: object  # the field's, else its file_default; dataclasses.MISSING: neither
    setting: Setting

    @functools.cached_property
    def optional(self) -> bool:
        """Whether null is a value of the field (``float | None``)."""
        return type(None) in typing.get_args(self.hint)

    @functools.cached_property
    def kind(self) -> Any:
        """The field's type without ``| None``."""
        if typing.get_origin(self.hint) in (typing.Union, types.UnionType):
            others = [a for a in typing.get_args(self.hint) if a is not type(None)]
            return others[0] if len(others) == 1 else self.hint
        return self.hint

    @functools.cached_property
    def elements(self) -> tuple[Declared, ...]:
        """The declarations of a fixed-length list's elements (none: the list's own bounds
        hold for each element)."""
        cls = self.setting.elements
        return () if cls is None else declared(cls)

    def shape(self) -> str:
        """The elements as messages and tables write them: ``[lat_deg in [-89, 89], lon_deg
        in [-180, 180], alt_m]`` (an element's unit is in its name)."""
        def one(e: Declared) -> str:
            bounded = e.setting.lo is not None or e.setting.hi is not None
            return e.name + (f" in {e.setting.interval()}" if bounded else "")

        return "[" + ", ".join(one(e) for e in self.elements) + "]"

    def bounds(self) -> dict[str, Any]:
        """The bounds and unit as keyword arguments of the scenario reader's ``take_*``."""
        s = self.setting
        return {"lo": s.lo, "hi": s.hi, "lo_open": s.lo_open, "hi_open": s.hi_open,
                "unit": s.unit}

    def allowed(self, *, note: bool = True) -> str:
        """What the field takes, in the words of the error messages; `note`: with where the
        range comes from (:meth:`Setting.note`)."""
        s = self.setting
        kind = self.kind
        options = s.options()
        if options is not None:
            text = "one of " + ", ".join(repr(c) for c in options) + (
                f", or {s.others}" if s.others else "")
        elif self.elements:
            text = self.shape()
        elif kind is bool:
            text = "true or false"
        elif kind is int:
            text = f"an integer in {s.interval()}" + (f" {s.unit}" if s.unit else "")
        elif kind is float:
            text = f"a number in {s.interval()}" + (f" {s.unit}" if s.unit else "")
        elif kind is str:
            text = "a non-empty string"
        elif typing.get_origin(kind) is tuple and set(typing.get_args(kind)) <= {float, ...}:
            text = f"a list of numbers, each in {s.interval()}" + (f" {s.unit}" if s.unit
                                                                   else "")
        else:  # a compound value (positions): its reader says what it takes
            text = f"a value of type {kind}"
        return text + (", or null" if self.optional else "") + (s.note() if note else "")

    def refuses(self, value: object) -> bool:
        """Whether `value` (of the field's type) is outside what the declaration allows."""
        if value is None:
            return not self.optional
        s, kind = self.setting, self.kind
        if kind is bool:
            return not isinstance(value, bool)
        if kind is str:
            if not isinstance(value, str) or not value:
                return True
            if s.accepts is not None:  # it checks every value, one of the choices too
                return s.accepts(value) is not None
            options = s.options()
            return options is not None and value not in options
        if kind in (int, float):
            return not _is_number(value) or not s.admits(float(value))
        if isinstance(value, tuple) and self.elements:
            return len(value) != len(self.elements) or any(
                e.refuses(x) for e, x in zip(self.elements, value, strict=False))
        if isinstance(value, tuple) and (s.lo is not None or s.hi is not None):
            return not all(_is_number(x) and s.admits(float(x)) for x in value)
        return False


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def declared(cls: type[Any]) -> tuple[Declared, ...]:
    """The declared fields of dataclass `cls`, in field order."""
    return _declared(cls)  # type: ignore[arg-type]  # a class is hashable; type[Any] is not


@functools.cache  # resolving the type hints is most of a scenario's load time otherwise
def _declared(cls: type[Any]) -> tuple[Declared, ...]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        s = f.metadata.get(METADATA_KEY)
        if s is None:
            continue
        default: object = f.default
        if default is dataclasses.MISSING and f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        if default is dataclasses.MISSING and s.file_default is not None:
            default = s.file_default
        out.append(Declared(f.name, s.key or f.name, hints[f.name], default, s))
    return tuple(out)


def check(obj: Any) -> None:
    """ValueError naming the first declared field of dataclass instance `obj` whose value its
    declaration refuses: a configuration built in code is held to the same bounds as a file."""
    for d in declared(type(obj)):
        value = getattr(obj, d.name)
        if d.refuses(value):
            raise ValueError(f"{d.name}: {value!r} is not allowed; expected {d.allowed()}")
