"""Read a scenario's ``link:`` section (or a ``swarm link --config`` file) into a LinkConfig.

Every key, its default and unit is in :mod:`link.config`; the ranges come from
``link.config.LIMITS``, so the reader and the dataclass cannot disagree. Errors are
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

from link.config import LIMITS, LinkConfig
from link.firmware import FIRMWARES
from swarm.scenario.schema import ConfigError, Section, load_yaml

_INTS = ("api_mode", "baud", "mac_retries", "csma_min_be", "serial_buffer_bytes", "seed")
_FLOATS = ("range_m", "tx_power_dbm", "sensitivity_dbm", "path_loss_exponent",
           "reference_loss_db", "reference_distance_m", "loss_probability", "latency_s",
           "jitter_s", "spike_rate_hz", "spike_duration_s", "cca_threshold_dbm", "sync_timeout_s",
           "clock_drift_ppm")
_PORTS = ("feed_port", "tcp_base_port")


def _lim(name: str) -> tuple[float | None, float | None, str]:
    return LIMITS[name]


def parse_link_section(data: object, source: str, path: str = "link", *,
                       nodes: int | None = None) -> LinkConfig:
    """The LinkConfig described by `data` (a mapping; None or absent = all defaults).

    With `nodes`, static positions must name radios 1..nodes.
    """
    sec = Section({} if data is None else data, source, path)
    defaults = LinkConfig()
    values: dict[str, object] = {}
    values["firmware"] = sec.take_str("firmware", defaults.firmware, choices=FIRMWARES)
    for name in _INTS:
        lo, hi, _ = _lim(name)
        values[name] = sec.take_int(name, getattr(defaults, name), lo=int(lo or 0),
                                    hi=None if hi is None else int(hi))
    for name in _FLOATS:
        lo, hi, unit = _lim(name)
        values[name] = sec.take_float(name, getattr(defaults, name), lo=lo, hi=hi, unit=unit,
                                      lo_open=name == "range_m")
    lo, hi, unit = _lim("host_jitter_s")
    values["host_jitter_s"] = sec.take_float("host_jitter_s", None, lo=lo, hi=hi, unit=unit)
    for name in _PORTS:
        lo, hi, _ = _lim(name)
        values[name] = sec.take_int(name, None, lo=int(lo or 0), hi=int(hi or 65535))
    values["flow_control"] = sec.take_bool("flow_control", defaults.flow_control)
    values["feed_host"] = sec.take_str("feed_host", defaults.feed_host)
    values["tcp_host"] = sec.take_str("tcp_host", defaults.tcp_host)
    if values["spike_rate_hz"] and not values["spike_duration_s"]:
        raise sec.error("spike_duration_s", values["spike_duration_s"],
                        "a positive duration in s when spike_rate_hz > 0")
    values["positions_m"] = _positions(sec, nodes)
    sec.finish()
    try:
        return LinkConfig(**values)  # type: ignore[arg-type]
    except ValueError as exc:  # a combination the field checks above could not see
        raise ConfigError(source, path, data, str(exc)) from None


def _positions(sec: Section, nodes: int | None) -> tuple[tuple[int, tuple[float, float, float]],
                                                         ...]:
    raw = sec.take_raw("positions", {})
    if raw is None:
        return ()
    where = sec.where("positions")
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
