"""The OBC's live parameter table: every gain and limit the on-board code reads.

Each parameter is declared once as a :class:`ParamSpec` (MAVLink name of at most 16
characters, default, unit, allowed range, meaning). Control code reads values from a
:class:`ParamTable` at every step, never from module constants, so a value set over the MAVLink
parameter protocol takes effect at the next control step.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

PARAM_ID_MAX_LEN = 16  # MAVLink param_id is char[16]


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    unit: str
    lo: float
    hi: float
    doc: str
    integer: bool = False

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= PARAM_ID_MAX_LEN) or not self.name.isascii():
            raise ValueError(f"parameter name {self.name!r} must be 1..16 ASCII characters")
        if not (self.lo <= self.default <= self.hi):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.lo}, {self.hi}]")


class ParamRejected(ValueError):
    """A PARAM_SET that must not be applied; the message is the STATUSTEXT reason."""


class ParamTable:
    """Values by name, in declaration order (the MAVLink param_index)."""

    def __init__(self, specs: Iterable[ParamSpec]) -> None:
        self._specs: dict[str, ParamSpec] = {}
        for spec in specs:
            if spec.name in self._specs:
                raise ValueError(f"parameter {spec.name} declared twice")
            self._specs[spec.name] = spec
        self._values = {name: float(s.default) for name, s in self._specs.items()}
        self._view = MappingProxyType(self._values)
        self._names = list(self._specs)

    def __len__(self) -> int:
        return len(self._names)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def spec(self, name: str) -> ParamSpec:
        return self._specs[name]

    def specs(self) -> list[ParamSpec]:
        return [self._specs[n] for n in self._names]

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        return self._names[index]

    def check(self, name: str, value: float) -> float:
        """The value `name` would take, or :class:`ParamRejected` saying why not."""
        spec = self._specs.get(name)
        if spec is None:
            raise ParamRejected(f"{name}: unknown parameter")
        if not math.isfinite(value):
            raise ParamRejected(f"{name}: {value} is not a finite number")
        if not (spec.lo <= value <= spec.hi):
            raise ParamRejected(f"{name}: {value:g} outside [{spec.lo:g}, {spec.hi:g}] {spec.unit}")
        if spec.integer and value != round(value):
            raise ParamRejected(f"{name}: {value:g} is not an integer")
        return float(value)

    def set(self, name: str, value: float) -> float:
        """Apply a checked value; returns the stored value."""
        self._values[name] = self.check(name, value)
        return self._values[name]

    def values(self) -> dict[str, float]:
        return dict(self._values)

    def live(self) -> Mapping[str, float]:
        """The values as they stand, read-only and always current: for code that reads a
        value at every step and cannot afford a method call for it (the PID loops)."""
        return self._view


def read_values(path: Path) -> tuple[dict[str, float], list[str]]:
    """Parameter values persisted in a JSON file ``{"values": {name: number}}``.

    Returns what is usable and a list of problems (the file unreadable, an entry not a number);
    a damaged file never stops an OBC from starting, it starts from its scenario's values.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}, []
    except (OSError, ValueError) as exc:
        return {}, [f"{path}: unreadable ({exc})"]
    raw = data.get("values") if isinstance(data, dict) else None
    if not isinstance(raw, dict):
        return {}, [f"{path}: no 'values' mapping"]
    values: dict[str, float] = {}
    problems = []
    for name, value in raw.items():
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value):
            problems.append(f"{path}: {name}: {value!r} is not a finite number")
            continue
        values[str(name)] = float(value)
    return values, problems


def write_values(path: Path, values: dict[str, float]) -> None:
    """Atomically: a crash mid-write leaves the previous file, never half of one."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps({"values": values}, indent=1, sort_keys=True), encoding="utf-8")
    os.replace(tmp, path)
