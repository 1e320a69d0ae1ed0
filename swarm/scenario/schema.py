"""A small typed reader for nested YAML mappings that names every bad field.

Scenario files (and the sections other tools read, such as a link configuration) are read
through :class:`Section`: each ``take_*`` call removes one key, checks its type and range, and
raises :class:`ConfigError` naming the file, the dotted field path, the bad value and what is
allowed. :meth:`Section.take_declared` reads a key as its dataclass field declares it
(:mod:`wire.settings`: type, default, unit, range), which is how the sections whose keys are
fields are read, and :meth:`Section.check_rules` applies the rules declared between them.
:meth:`Section.finish` rejects whatever keys are left, so a typo never passes
silently.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import yaml

from wire.settings import Declared, first_broken, interval

T = TypeVar("T")

MISSING = object()  # the value of a field that is not there
_MISSING = MISSING


@dataclass(eq=False)
class ConfigError(Exception):
    """One bad field: where it is, what it holds, what would have been allowed."""

    source: str
    path: str
    value: object
    allowed: str

    def __reduce__(self) -> tuple[type[ConfigError], tuple[str, str, object, str]]:
        # A worker process's error reaches the driver of a sweep pickled.
        return (ConfigError, (self.source, self.path, self.value, self.allowed))

    def __str__(self) -> str:
        shown = "(missing)" if self.value is _MISSING else repr(self.value)
        return f"{self.source}: {self.path}: {shown} is not allowed; expected {self.allowed}"


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, except that a key written twice in one mapping is an error
    (PyYAML keeps the last one silently, so a typo'd duplicate would pass unseen)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False
                       ) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise _DuplicateKey(key, key_node.start_mark.line + 1)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


class _DuplicateKey(Exception):
    def __init__(self, key: Any, line: int) -> None:
        self.key, self.line = key, line


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_mapping)


def load_yaml(text: str, source: str) -> object:
    """Parse YAML; every syntax error or duplicated key is a :class:`ConfigError`."""
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader)
    except _DuplicateKey as dup:
        raise ConfigError(source, str(dup.key), f"a second {dup.key!r} at line {dup.line}",
                          "each key once in a mapping") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(file)"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(source, where, problem, "valid YAML") from None


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class Section:
    """A mapping being read, with its path inside its source file."""

    def __init__(self, data: object, source: str, path: str = "") -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(source, path or "(top level)", data, "a mapping of keys to values")
        self._data = dict(data)
        self.source = source
        self.path = path

    # -- paths and errors -------------------------------------------------------------------
    def where(self, key: str | int) -> str:
        if isinstance(key, int):
            return f"{self.path}[{key}]"
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str | int, value: object, allowed: str) -> ConfigError:
        return ConfigError(self.source, self.where(key), value, allowed)

    def has(self, key: str) -> bool:
        return key in self._data

    def remaining(self) -> list[object]:
        """The keys not taken yet, in the file's order."""
        return list(self._data)

    def _take(self, key: str, default: object) -> object:
        if key in self._data:
            return self._data.pop(key)
        if default is _MISSING:
            raise self.error(key, _MISSING, "this required field")
        return default

    # -- scalars -----------------------------------------------------------------------------
    def take_float(
        self,
        key: str,
        default: float | None | object = _MISSING,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
    ) -> Any:
        value = self._take(key, default)
        if value is None and default is None:
            return None
        return check_float(
            value, self.source, self.where(key), lo=lo, hi=hi, lo_open=lo_open,
            hi_open=hi_open, unit=unit,
        )

    def take_int(
        self,
        key: str,
        default: int | None | object = _MISSING,
        *,
        lo: int | None = None,
        hi: int | None = None,
        unit: str = "",
    ) -> Any:
        value = self._take(key, default)
        if value is None and default is None:
            return None
        allowed = f"an integer in {interval(lo, hi)}" + (f" {unit}" if unit else "")
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(key, value, allowed)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(key, value, allowed)
        return value

    def take_bool(self, key: str, default: bool | object = _MISSING) -> Any:
        value = self._take(key, default)
        if not isinstance(value, bool):
            raise self.error(key, value, "true or false")
        return value

    def take_str(
        self,
        key: str,
        default: str | None | object = _MISSING,
        *,
        choices: Sequence[str] | None = None,
    ) -> Any:
        value = self._take(key, default)
        if value is None and default is None:
            return None
        if choices is not None:
            if value not in choices:
                raise self.error(key, value, "one of " + ", ".join(repr(c) for c in choices))
        elif not isinstance(value, str) or not value:
            raise self.error(key, value, "a non-empty string")
        return value

    # -- compound values -------------------------------------------------------------------
    def take_float_list(
        self,
        key: str,
        default: list[float] | None | object = _MISSING,
        *,
        length: int | None = None,
        min_length: int = 0,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
    ) -> Any:
        value = self._take(key, default)
        if value is None and default is None:
            return None
        where = self.where(key)
        return check_float_list(
            value, self.source, where, length=length, min_length=min_length, lo=lo, hi=hi,
            lo_open=lo_open, hi_open=hi_open, unit=unit,
        )

    def take_declared(self, decl: Declared, *, min_length: int = 0, hi: float | None = None,
                      default: object = MISSING) -> Any:
        """The value of a declared setting (:mod:`wire.settings`) at its key: its type, bounds,
        unit and default are the declaration's, so no reader restates them. A value outside
        the range of the OBC parameter it becomes says so. `min_length`: of a list of any
        length (``tuple[float, ...]``); `hi`: a tighter upper bound that depends on the rest of
        the file (a port base and the number of UAVs); `default`: instead of the declared one
        (None: "not given", for a value placed later)."""
        if hi is not None and (decl.setting.hi is None or hi < decl.setting.hi):
            decl = dataclasses.replace(decl, setting=dataclasses.replace(decl.setting, hi=hi))
        if default is not MISSING:
            decl = dataclasses.replace(decl, default=default)
        try:
            return self._take_declared(decl, min_length)
        except ConfigError as exc:
            note = decl.setting.note()
            if not note or exc.value is MISSING:
                raise
            raise ConfigError(exc.source, exc.path, exc.value, exc.allowed + note) from None

    def _take_declared(self, decl: Declared, min_length: int) -> Any:
        s, kind = decl.setting, decl.kind
        default = MISSING if decl.default is dataclasses.MISSING else decl.default
        if kind is bool:
            return self.take_bool(decl.key, default)
        if kind is str:
            if s.accepts is None:
                return self.take_str(decl.key, default, choices=s.options())
            value = self.take_str(decl.key, default)
            reason = s.accepts(value)
            if reason is not None:
                # without the note: take_declared adds it to every message
                raise self.error(decl.key, value, f"{decl.allowed(note=False)} ({reason})")
            return value
        if kind is int:
            return self.take_int(decl.key, default, lo=_whole(s.lo), hi=_whole(s.hi),
                                 unit=s.unit)
        if kind is float:
            return self.take_float(decl.key, default, **decl.bounds())
        args = typing.get_args(kind)
        if typing.get_origin(kind) is tuple and args and set(args) <= {float, ...}:
            listed = MISSING if default is MISSING else list(cast(tuple[float, ...], default))
            length = None if ... in args else len(args)
            values = self.take_float_list(decl.key, listed, length=length,
                                          min_length=min_length, **decl.bounds())
            check_elements(values, decl, self.source, self.where(decl.key))
            return tuple(values)
        raise TypeError(f"{decl.name}: a {kind} setting has its own reader")

    def take_section(self, key: str, *, required: bool = False) -> Section:
        """The sub-mapping at `key` (an empty one when absent and not required)."""
        value = self._take(key, _MISSING if required else {})
        if value is None:
            value = {}
        return Section(value, self.source, self.where(key))

    def take_raw(self, key: str, default: object = _MISSING) -> object:
        return self._take(key, default)

    def take_with(self, key: str, default: object, parse: Callable[[object, str], T]) -> T:
        """Apply `parse(value, path)` to the value at `key` (or to `default`)."""
        return parse(self._take(key, default), self.where(key))

    def check_rules(self, cls: type, values: Mapping[str, Any]) -> None:
        """The first of `cls`'s declared rules (:class:`wire.settings.Rule`) that `values`
        (the section's, by field name) break, as the error naming its key."""
        broken = first_broken(cls, values)
        if broken is not None:
            raise self.error(*broken)

    def finish(self) -> None:
        """Reject every key nobody asked for."""
        for key in self._data:
            raise ConfigError(self.source, self.where(key), self._data[key],
                              "no such field here (unknown key)")


def _whole(x: float | None) -> int | None:
    return None if x is None else int(x)


def check_float(
    value: object,
    source: str,
    where: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    # the message is built only for a refused value: reading a scenario checks many numbers
    x = float(value) if _is_number(value) else math.nan  # type: ignore[arg-type]  # a number
    below = lo is not None and (x < lo or (lo_open and x == lo))
    above = hi is not None and (x > hi or (hi_open and x == hi))
    if math.isfinite(x) and not below and not above:
        return x
    unit_s = f" {unit}" if unit else ""
    raise ConfigError(source, where, value,
                      f"a number in {interval(lo, hi, lo_open, hi_open)}{unit_s}")


def check_float_list(
    value: object,
    source: str,
    where: str,
    *,
    length: int | None = None,
    min_length: int = 0,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> list[float]:
    if not isinstance(value, list | tuple):
        wanted = f"{length} numbers" if length is not None else "a list of numbers"
        raise ConfigError(source, where, value, wanted)
    if length is not None and len(value) != length:
        raise ConfigError(source, where, value, f"a list of exactly {length} numbers")
    if len(value) < min_length:
        raise ConfigError(source, where, value, f"a list of at least {min_length} numbers")
    return [
        check_float(v, source, f"{where}[{i}]", lo=lo, hi=hi, lo_open=lo_open,
                    hi_open=hi_open, unit=unit)
        for i, v in enumerate(value)
    ]


def check_elements(values: Sequence[float], decl: Declared, source: str, where: str) -> None:
    """Each element of a fixed-length list within its own declared bounds (``decl.elements``:
    ``sim.home``'s latitude, an initial state's heading); the error names the element."""
    for i, (element, x) in enumerate(zip(decl.elements, values, strict=False)):
        if element.refuses(x):
            raise ConfigError(source, f"{where}[{i}]", x,
                              f"{element.allowed()} ({element.setting.doc})")
