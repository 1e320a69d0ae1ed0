"""What a page may ask, checked before anything acts on it.

Pure: :func:`parse` turns one WebSocket text message into a typed request or raises
:class:`ProtocolError` with one line naming the field, the value and what is allowed. A
malformed message changes nothing: the server answers ``{"type": "error", ...}`` and carries
on. Ranges of parameter values are not checked here: the OBC owns them and refuses with its
reason, which the page shows (as it would for any other ground station).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

MAX_MESSAGE_BYTES = 16_384
MAX_UAVS = 255
NAME_MAX_LEN = 16  # MAVLink param_id


class ProtocolError(ValueError):
    """A message the server will not act on; the text says why."""


@dataclass(frozen=True)
class SetRequest:
    uav: int | None  # None: every UAV
    name: str
    value: float


@dataclass(frozen=True)
class FormationRequest:
    separations_deg: tuple[float, ...]
    radius_m: float | None
    send: bool  # False: design and predict only


@dataclass(frozen=True)
class FetchRequest:
    uav: int | None  # None: every UAV


@dataclass(frozen=True)
class FrameRequest:
    t_s: float  # recording: the picture at this sim time


Request = SetRequest | FormationRequest | FetchRequest | FrameRequest

_FIELDS = {
    "set": {"uav", "name", "value"},
    "preview": {"separations", "radius_m"},
    "reshape": {"separations", "radius_m"},
    "fetch": {"uav"},
    "frame": {"t"},
}


def _number(doc: dict[str, Any], key: str) -> float:
    v = doc.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ProtocolError(f"{key}: {v!r} is not a finite number")
    return float(v)


def _uav(doc: dict[str, Any]) -> int | None:
    v = doc.get("uav")
    if v == "all":
        return None
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_UAVS:
        raise ProtocolError(f"uav: {v!r} is not a system id 1..{MAX_UAVS} or \"all\"")
    return v


def _separations(doc: dict[str, Any]) -> tuple[float, ...]:
    v = doc.get("separations")
    if isinstance(v, str):
        try:
            v = [float(x) for x in v.replace(" ", "").split(",") if x]
        except ValueError:
            raise ProtocolError(f"separations: {doc['separations']!r} is not comma-separated "
                                "degrees, e.g. 60,110,80,110") from None
    if not isinstance(v, list) or not 2 <= len(v) <= MAX_UAVS:
        raise ProtocolError(f"separations: {v!r} is not a list of 2..{MAX_UAVS} numbers (deg)")
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise ProtocolError(f"separations: {x!r} is not a finite number of degrees")
        out.append(float(x))
    return tuple(out)


def parse(text: str | bytes) -> Request:
    """One request from a page's message, or ProtocolError."""
    if len(text) > MAX_MESSAGE_BYTES:
        raise ProtocolError(f"message of {len(text)} bytes: at most {MAX_MESSAGE_BYTES}")
    try:
        doc = json.loads(text)
    except (ValueError, UnicodeDecodeError):
        raise ProtocolError("message is not JSON") from None
    if not isinstance(doc, dict):
        raise ProtocolError(f"message is a JSON {type(doc).__name__}, not an object")
    kind = doc.get("type")
    if kind not in _FIELDS:
        raise ProtocolError(f"type: {kind!r} is not one of {', '.join(sorted(_FIELDS))}")
    unknown = sorted(set(doc) - _FIELDS[kind] - {"type"})
    if unknown:
        raise ProtocolError(f"{kind}: unknown field {unknown[0]!r} (allowed: "
                            f"{', '.join(sorted(_FIELDS[kind]))})")
    if kind == "set":
        name = doc.get("name")
        if not isinstance(name, str) or not 0 < len(name) <= NAME_MAX_LEN \
                or not name.isascii() or not name.replace("_", "").isalnum():
            raise ProtocolError(f"name: {name!r} is not a parameter name (1..{NAME_MAX_LEN} "
                                "letters, digits, _)")
        return SetRequest(_uav(doc), name.upper(), _number(doc, "value"))
    if kind in ("preview", "reshape"):
        radius = None
        if doc.get("radius_m") is not None:
            radius = _number(doc, "radius_m")
            if radius <= 0:
                raise ProtocolError(f"radius_m: {radius:g} must be positive")
        return FormationRequest(_separations(doc), radius, send=kind == "reshape")
    if kind == "fetch":
        return FetchRequest(_uav(doc))
    return FrameRequest(_number(doc, "t"))
