"""The ground station's screen as plain text: the table, the picture, the formation, the load.

Pure: every function takes the state and the time and returns lines; the terminal loop
(:mod:`groundstation.app`) only writes them (with ANSI cursor codes on a terminal), so a test
renders a screen without one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from groundstation.swarmstate import LinkLoad, SwarmState, UavState
from obc import formation

PICTURE_ROWS = 21
MESSAGE_LINES = 8
UAV_MARKS = "123456789abcdefghijklmnopqrstuvwxyz"
COLUMNS = (
    # header, width
    ("UAV", 3), ("mode", 11), ("east_m", 8), ("north_m", 8), ("alt_m", 6), ("as_m/s", 6),
    ("hdg", 4), ("tgt_m", 7), ("f_deg", 7), ("nbr_m", 7), ("rho", 6), ("k", 6),
    ("loss%", 5), ("rssi", 5), ("age_s", 5), ("link", 9),
)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) \
        else format(value, spec)


def table(state: SwarmState, now_s: float) -> list[str]:
    """One row per UAV heard, in system-id order, under a header."""
    head = " ".join(f"{h:>{w}}" for h, w in COLUMNS)
    lines = [head]
    for u in state.sorted():
        lines.append(row(state, u, now_s))
    if not state.uavs:
        lines.append("  (no UAV heard yet: waiting for heartbeats)")
    return lines


def row(state: SwarmState, u: UavState, now_s: float) -> str:
    loss = u.loss_fraction(now_s)
    cells = [
        str(u.sysid), u.mode_name, _fmt(u.east_m, ".1f"), _fmt(u.north_m, ".1f"),
        _fmt(u.alt_rel_m, ".1f"), _fmt(u.airspeed_mps, ".1f"), _fmt(u.heading_deg, "03.0f"),
        _fmt(state.distance_to_target_m(u), ".1f"), _fmt(state.separation_deg(u), ".1f"),
        _fmt(state.neighbour_distance_m(u), ".1f"), _fmt(u.rho, ".3f"), _fmt(u.k, ".3f"),
        _fmt(None if loss is None else 100 * loss, ".1f"), _fmt(u.rssi_dbm, ".0f"),
        _fmt(now_s - u.last_s, ".1f"), "+".join(sorted(u.links)) or "-",
    ]
    return " ".join(f"{c:>{w}}" for c, (_, w) in zip(cells, COLUMNS, strict=True))


def picture(state: SwarmState, radius_m: float | None, rows: int = PICTURE_ROWS) -> list[str]:
    """The swarm seen from above around the target (X), the predicted circle dotted.

    UAVs are marked by their system id (1..9, then a..z). A character cell is twice as tall
    as it is wide, so a column is half a row's metres.
    """
    rows = max(5, rows | 1)
    half = rows // 2
    cols = 4 * half + 1
    target = state.geometry.target_en_m
    placed = [(u.sysid, en) for u in state.sorted() if (en := u.en_m) is not None]
    if target is None:
        if not placed:
            return ["(no positions yet)"]
        target = (float(np.mean([en[0] for _, en in placed])),
                  float(np.mean([en[1] for _, en in placed])))
    extent = max([radius_m or 0.0] + [math.hypot(en[0] - target[0], en[1] - target[1])
                                      for _, en in placed])
    extent = max(extent * 1.15, 1.0)
    per_row = extent / half
    grid = [[" "] * cols for _ in range(rows)]

    def put(east: float, north: float, mark: str) -> None:
        c = half * 2 + round((east - target[0]) / per_row * 2)
        r = half - round((north - target[1]) / per_row)
        if 0 <= r < rows and 0 <= c < cols:
            grid[r][c] = mark

    if radius_m:
        for k in range(8 * cols):
            a = 2 * math.pi * k / (8 * cols)
            put(target[0] + radius_m * math.cos(a), target[1] + radius_m * math.sin(a), ".")
    put(target[0], target[1], "X")
    for sysid, en in placed:
        put(en[0], en[1], UAV_MARKS[(sysid - 1) % len(UAV_MARKS)])
    scale = f"north up; one row = {per_row:.1f} m"
    if radius_m:
        scale += f"; dots: predicted circle R = {radius_m:.1f} m"
    return ["+" + "-" * cols + "+"] + ["|" + "".join(r) + "|" for r in grid] + \
        ["+" + "-" * cols + "+", scale]


def formation_table(state: SwarmState, predicted: formation.Equilibrium | None) -> list[str]:
    """Predicted (paper's equilibrium of the gains in force) against measured, side by side."""
    n = state.size
    if n < 2:
        return []
    heads = [f"f{i + 1}{(i + 1) % n + 1}" for i in range(n)]
    w = 8
    lines = [f"{'formation':12}" + "".join(f"{h:>{w}}" for h in heads) + f"{'R_m':>{w}}"
             + f"{'d':>4}"]
    if predicted is not None:
        lines.append(f"{'predicted':12}" + "".join(f"{f:{w}.2f}" for f in
                                                  predicted.separations_deg)
                     + f"{predicted.radius_m:{w}.2f}{predicted.d:4d}")
    else:
        lines.append(f"{'predicted':12}  - (needs PUR_RHO, PUR_K of every UAV and a winding)")
    m = state.measured()
    if m is not None:
        seps = np.degrees(m.separations_rad)
        lines.append(f"{'measured':12}" + "".join(f"{f:{w}.2f}" for f in seps)
                     + f"{float(np.mean(m.radii_m)):{w}.2f}{int(m.d):4d}")
    else:
        lines.append(f"{'measured':12}  - (needs the position of every UAV and the target)")
    return lines


def load_line(load: LinkLoad | None, now_s: float, udp_bytes_per_s: float | None,
              udp_send_errors: int = 0) -> str:
    parts = []
    if load is not None:
        parts.append(f"radio: {load.bytes_per_s(now_s):6.0f} B/s in, channel busy "
                     f"~{100 * load.occupancy(now_s):4.1f} % of 250 kbps (frames heard + sent)")
    if udp_bytes_per_s is not None:
        parts.append(f"udp: {udp_bytes_per_s:6.0f} B/s in"
                     + (f", {udp_send_errors} sends refused" if udp_send_errors else ""))
    return "   ".join(parts)


def screen(state: SwarmState, now_s: float, *, load: LinkLoad | None = None,
           udp_bytes_per_s: float | None = None, udp_send_errors: int = 0,
           messages: Sequence[str] = (),
           title: str = "swarm gcs", prompt: str | None = "", height: int | None = None,
           message_lines: int = MESSAGE_LINES) -> list[str]:
    """The whole screen, top to bottom; with a `height` the picture shrinks to fit it."""
    predicted = state.predicted()
    head = [f"{title}   {len(state.uavs)} UAV(s)   "
            "commands: list|get|set UAV|all ..., formation SEP1,..., help, quit"]
    head += table(state, now_s)
    head.append("")
    tail = [""] + formation_table(state, predicted)
    line = load_line(load, now_s, udp_bytes_per_s, udp_send_errors)
    if line:
        tail.append(line)
    tail.append("")
    tail += list(messages)[-message_lines:]
    if prompt is not None:
        tail.append(f"> {prompt}")
    rows = PICTURE_ROWS
    if height is not None:
        rows = min(PICTURE_ROWS, height - len(head) - len(tail) - 3)  # frame and scale lines
    pic = picture(state, None if predicted is None else predicted.radius_m, rows) \
        if rows >= 5 else []
    return head + pic + tail
