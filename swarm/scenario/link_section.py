"""Read a scenario's ``link:`` section (or a ``swarm link --config`` file) into a LinkConfig.

Every key, its default, unit, range and meaning is declared once, on the field of
:class:`link.config.LinkConfig` (:mod:`wire.settings`); this reader iterates the declarations,
so the reader and the dataclass cannot disagree. Errors are
:class:`~swarm.scenario.schema.ConfigError` naming file, field path, bad value and what is allowed.

``positions`` maps node numbers to ``[east_m, north_m, up_m]`` for radios the sim feed does not
move (the ground station's, typically)::

    link:
      firmware: 802.15.4
      range_m: 1200
      loss_probability: 0.05
      positions: {4: [0, -50, 2]}
"""

from __future__ import annotations

import math
from pathlib import Path

from link.config import LinkConfig
from swarm.scenario.schema import ConfigError, Section, load_yaml
from wire.settings import declared


def parse_link_section(data: object, source: str, path: str = "link", *,
                       nodes: int | None = None) -> LinkConfig:
    """The LinkConfig described by `data` (a mapping; None or absent = all defaults).

    With `nodes`, static positions must name radios 1..nodes.
    """
    sec = Section({} if data is None else data, source, path)
    values: dict[str, object] = {}
    for decl in declared(LinkConfig):
        if decl.name == "positions_m":  # the one compound value: node numbers to positions
            values[decl.name] = _positions(sec, decl.key, nodes)
        else:
            values[decl.name] = sec.take_declared(decl)
    if values["spike_rate_hz"] and not values["spike_duration_s"]:
        raise sec.error("spike_duration_s", values["spike_duration_s"],
                        "a positive duration in s when spike_rate_hz > 0")
    sec.finish()
    try:
        return LinkConfig(**values)  # type: ignore[arg-type]  # each read by its declared type
    except ValueError as exc:  # a combination the field checks above could not see
        raise ConfigError(source, path, data, str(exc)) from None


def _positions(sec: Section, key: str, nodes: int | None
               ) -> tuple[tuple[int, tuple[float, float, float]], ...]:
    raw = sec.take_raw(key, {})
    if raw is None:
        return ()
    where = sec.where(key)
    if not isinstance(raw, dict):
        raise ConfigError(sec.source, where, raw,
                          "a mapping of node number to [east_m, north_m, up_m]")
    out: list[tuple[int, tuple[float, float, float]]] = []
    hi = "N" if nodes is None else str(nodes)
    for key, value in raw.items():
        entry = f"{where}.{key}"
        if isinstance(key, bool) or not isinstance(key, int) or key < 1 or (
                nodes is not None and key > nodes):
            raise ConfigError(sec.source, entry, key, f"a node number in [1, {hi}]")
        ok = isinstance(value, list | tuple) and len(value) == 3 and all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in value)
        if not ok:
            raise ConfigError(sec.source, entry, value, "[east_m, north_m, up_m], three numbers")
        out.append((key, (float(value[0]), float(value[1]), float(value[2]))))
    return tuple(sorted(out))


def load_link_config(path: str | Path, *, nodes: int | None = None) -> LinkConfig:
    """Read a YAML file whose top level is a ``link:`` section's content."""
    p = Path(path)
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, "(file)", str(p), f"a readable file ({exc.strerror})") from None
    data = load_yaml(text, source)
    return parse_link_section(data, source, "", nodes=nodes)
