"""Typed configuration files: what the launcher tells each process, as JSON, and back.

``swarm run`` (and ``swarm configs``) resolve a scenario once and write one file per process
(``config/sim.json``, ``config/obc-N.json``, ``config/link.json``); each process loads its file
with :func:`read` and nothing else. A file is ``{"format": FORMAT, "process": KIND, ...}`` with
the fields of one frozen dataclass: numbers, strings, booleans, null, lists for lists and
tuples, objects for nested dataclasses and ``dict[str, float]`` tables.

Decoding is checked field by field against the dataclass's type hints and, for a field declared
with :func:`wire.settings.setting`, against its declared range or choices, then against the
rules the class declares between its fields (``RULES``): an unknown or missing field, or a value
of the wrong type, out of range or breaking a rule, raises :class:`ConfigFileError` naming the
file, the dotted field, the value and what is allowed. Integers are accepted where a float is
expected (JSON writes ``1.0`` as ``1.0``, but a hand-edited file may say ``1``) and become
floats.

This module sits in ``wire/`` because every layer reads these files, the OBC on a companion
computer included; it imports only the standard library (and :mod:`wire.settings`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from wire import settings

FORMAT = "swarm-config/1"

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

T = TypeVar("T", bound="DataclassInstance")


class ConfigFileError(ValueError):
    """One bad field of a configuration file: the file, the dotted field, what is wrong."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        super().__init__(f"{source}: {field or '(top level)'}: {problem}")
        self.source = source
        self.field = field
        self.problem = problem


def bad_value(source: str, field: str, value: object, allowed: str) -> ConfigFileError:
    return ConfigFileError(source, field, f"{_show(value)} is not allowed; expected {allowed}")


def to_data(obj: Any) -> Any:
    """A dataclass (or list, tuple, dict of them) as JSON values; tuples become lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_data(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, list | tuple):
        return [to_data(x) for x in obj]
    if isinstance(obj, dict):
        return {str(k): to_data(v) for k, v in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(kind: str, obj: Any) -> str:
    """The text of a configuration file for process `kind` holding dataclass `obj`."""
    doc = {"format": FORMAT, "process": kind, **to_data(obj)}
    return json.dumps(doc, indent=2, sort_keys=False) + "\n"


def write(path: Path, kind: str, obj: Any) -> None:
    """Write `obj` as the configuration file of process `kind` (OSError if it cannot be)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(dumps(kind, obj), encoding="utf-8")
    tmp.replace(path)


def read(path: str | Path, kind: str, cls: type[T]) -> T:
    """Load process `kind`'s configuration file into `cls` (ConfigFileError when bad)."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ConfigFileError(source, "", f"cannot be read ({reason})") from None
    return loads(text, kind, cls, source)


def loads(text: str, kind: str, cls: type[T], source: str = "<string>") -> T:
    try:
        doc = json.loads(text)
    except ValueError as exc:
        raise ConfigFileError(source, "", f"is not JSON ({exc})") from None
    if not is_config_document(doc):
        found = doc.get("format") if isinstance(doc, dict) else doc
        raise bad_value(source, "format", found, f"{FORMAT!r}: a configuration file written "
                        "by `swarm run` or `swarm configs`")
    if doc.get("process") != kind:
        raise bad_value(source, "process", doc.get("process"),
                        f"{kind!r} (this is the configuration of another process)")
    body = {k: v for k, v in doc.items() if k not in ("format", "process")}
    own = getattr(cls, "from_dict", None)
    return own(body, source, "") if own is not None else decode(cls, body, source)


def is_config_document(doc: object) -> bool:
    """Whether `doc` (parsed JSON) is one of these files rather than some other mapping."""
    return isinstance(doc, dict) and doc.get("format") == FORMAT


def decode(cls: type[T], data: object, source: str, where: str = "") -> T:
    """`data` (JSON values) as an instance of dataclass `cls`, checked field by field.

    A nested dataclass with a ``from_dict(data, source, where)`` class method decodes itself
    (so that its own checks run wherever it is read).
    """
    if not isinstance(data, dict):
        raise bad_value(source, where, data, f"an object with the fields of {cls.__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigFileError(source, _join(where, unknown[0]),
                              f"unknown field; expected one of {', '.join(fields)}")
    hints = typing.get_type_hints(cls)
    declared = {d.name: d for d in settings.declared(cls)}
    values: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigFileError(source, _join(where, name), "missing")
            continue
        values[name] = _value(hints[name], data[name], source, _join(where, name))
        decl = declared.get(name)
        if decl is not None and decl.refuses(values[name]):
            raise bad_value(source, _join(where, name), data[name], decl.allowed())
    try:
        obj = cls(**values)
    except (ValueError, TypeError) as exc:  # the dataclass's own checks
        raise ConfigFileError(source, where, str(exc)) from None
    whole = {f.name: getattr(obj, f.name) for f in dataclasses.fields(cls)}  # defaults too
    broken = settings.first_broken(cls, whole)  # the rules between its fields
    if broken is not None:
        key, value, allowed = broken
        raise bad_value(source, _join(where, key), value, allowed)
    return obj


def _value(hint: Any, value: object, source: str, where: str) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for option in options:
            try:
                return _value(option, value, source, where)
            except ConfigFileError as exc:
                errors.append(exc)
        if len(errors) == 1:
            raise errors[0]
        raise bad_value(source, where, value, " or ".join(_describe(a) for a in args))
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        own = getattr(hint, "from_dict", None)
        if own is not None:
            return own(value, source, where)
        return decode(hint, value, source, where)
    if hint is bool:
        if not isinstance(value, bool):
            raise bad_value(source, where, value, "true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad_value(source, where, value, "an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise bad_value(source, where, value, "a number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise bad_value(source, where, value, "a string")
        return value
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise bad_value(source, where, value, _describe(hint))
        if origin is list:
            return [_value(args[0], x, source, f"{where}[{i}]") for i, x in enumerate(value)]
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], x, source, f"{where}[{i}]")
                         for i, x in enumerate(value))
        if len(value) != len(args):
            raise bad_value(source, where, value, _describe(hint))
        return tuple(_value(a, x, source, f"{where}[{i}]")
                     for i, (a, x) in enumerate(zip(args, value, strict=True)))
    if origin is dict:
        if not isinstance(value, dict):
            raise bad_value(source, where, value, _describe(hint))
        return {k: _value(args[1], v, source, _join(where, k)) for k, v in value.items()}
    raise TypeError(f"{where}: no decoder for {hint!r}")  # a field type this module lacks


def _describe(hint: Any) -> str:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if hint is type(None):
        return "null"
    if origin is list:
        return f"a list of {_describe(args[0])}"
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_describe(args[0])}"
        return f"[{', '.join(_describe(a) for a in args)}]"
    if origin is dict:
        return f"an object of {_describe(args[1])}"
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return f"an object with the fields of {hint.__name__}"
    return {bool: "true or false", int: "an integer", float: "a number", str: "a string"}.get(
        hint, str(hint))


def _join(where: str, name: str) -> str:
    return f"{where}.{name}" if where else name


def _show(value: object) -> str:
    text = json.dumps(value) if isinstance(value, str | int | float | bool | None) else repr(
        value)
    return text if len(text) <= 80 else text[:77] + "..."
