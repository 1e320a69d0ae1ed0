"""``runs.csv``: one row per finished run, appended durably as runs finish.

Each row is written as one line and flushed to disk (``fsync``) before the sweep counts the run
done, so a crash, a Ctrl-C or a lost scheduler loses no finished run; a line torn by a kill is
dropped on reading (and cut off before the next append). Values are JSON (numbers, true/false,
lists; an empty field is null), so other tools read them with any CSV reader and ``json.loads``.
At the end of a sweep the file is rewritten sorted by run id, so an interrupted and resumed
sweep ends with the same file order as an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NotRequired, TypedDict, cast

from swarm.flight.metrics import METRIC_COLUMNS, Metrics


class RunKey(TypedDict):
    """The columns that say which run a row is (:func:`swarm.sweep.tasks.key_row`). A row also
    has a column per varied path of the sweep (after `seed`), named by the sweep file: a
    TypedDict cannot name them, so they are read by column (:func:`encode`)."""

    run_id: str
    cell: str
    index: int
    seed: int
    initial: list[list[float]] | None  # per UAV (east m, north m, heading deg); None: unknown


class RunMetrics(RunKey, Metrics):
    """A run's key and formation columns, before where and when it was flown is added (what
    `swarm sweep rerun` compares)."""

    realtime_held: NotRequired[bool | None]  # a rig run's: summary.json's realtime verdict


class Row(RunKey):
    """A row of runs.csv: which run, its formation columns (:class:`Metrics`) and where and
    when it was flown (:data:`META_COLUMNS`). The columns are typed as a flown run has them: a
    failed run's row (`error` set) has its formation columns, `wall_s` and `worker` null, so
    readers take the flown rows (``not r.get("error")``); those of :data:`ADDED_COLUMNS` are
    null in an older row too."""

    d: int
    settled: bool
    settling_time_s: float | None
    sep_error_deg: float | None
    radius_error_m: float | None
    radius_m: float
    analytic_radius_m: float | None
    min_distance_m: float
    min_distance_time_s: float
    min_distance_3d_m: float | None
    min_distance_3d_time_s: float | None
    fallback_share: float | None
    end_centre_east_m: float | None
    end_centre_north_m: float | None
    wall_s: float
    worker: str
    version: str | None
    realtime_held: NotRequired[bool | None]  # a rig run's; absent from a fast-path run's row
    error: str | None


def by_column(values: dict[str, Any]) -> Row:
    """A row put together by column name: one read from runs.csv (its header checked against
    the sweep's columns), or a failed run's (null but for its key, version and error)."""
    return cast(Row, values)


KEY_COLUMNS = ("run_id", "cell", "index", "seed")
# `version`: the swarm-hils that flew the row (obc/provenance.py); `realtime_held`: rig level,
# summary.json's realtime verdict (null in lockstep)
META_COLUMNS = ("wall_s", "worker", "version", "realtime_held", "error")
# Columns that depend on where and when a run was flown, not on the run itself.
CIRCUMSTANTIAL = ("wall_s", "worker", "version", "realtime_held")
# Metric columns added since sweeps were first recorded: null in an older row, which
# `swarm sweep rerun` does not count as a difference.
ADDED_COLUMNS = ("min_distance_3d_m", "min_distance_3d_time_s", "end_centre_east_m",
                 "end_centre_north_m")
_TEXT_COLUMNS = ("run_id", "cell", "worker", "version", "error")


def columns(varied_paths: Sequence[str]) -> list[str]:
    return [*KEY_COLUMNS, *varied_paths, "initial", *METRIC_COLUMNS, *META_COLUMNS]


def encode(row: Mapping[str, object], cols: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        [_encode_value(c, row.get(c)) for c in cols])
    return buf.getvalue()


def _encode_value(col: str, value: object) -> str:
    if value is None:
        return ""
    if col in _TEXT_COLUMNS:
        return str(value)
    return json.dumps(value)


def _decode_value(col: str, text: str) -> Any:
    if text == "":
        return None
    if col in _TEXT_COLUMNS:
        return text
    return json.loads(text)


class RowLog:
    """The rows of one sweep directory."""

    def __init__(self, path: Path, cols: Sequence[str]) -> None:
        self.path = path
        self.cols = list(cols)
        self.older = False  # the file has fewer columns (written before some were added)

    def read(self, strict: bool = True) -> dict[str, Row]:
        """Every complete row, by run id (a torn last line is cut off the file). A file of
        an older version, some columns missing, reads with them null (:attr:`older`); not
        strict, a file with other columns too is read by its own header."""
        if not self.path.exists():
            return {}
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            with open(self.path, "r+b") as f:
                f.truncate(end)
            data = data[:end]
        lines = data.decode("utf-8").splitlines()
        if not lines:
            return {}
        header = next(csv.reader([lines[0]]))
        if "run_id" not in header or (strict and not set(header) <= set(self.cols)):
            raise ValueError(f"{self.path}: its columns are not this sweep's "
                             f"({', '.join(header)})")
        self.older = header != self.cols
        out: dict[str, Row] = {}
        for values in csv.reader(lines[1:]):
            if len(values) != len(header):
                continue
            try:
                row = {c: _decode_value(c, v) for c, v in zip(header, values, strict=True)}
            except ValueError:
                continue
            out[row["run_id"]] = by_column({**dict.fromkeys(self.cols), **row})
        return out

    def append(self, rows: Iterable[Row]) -> None:
        if self.older:  # the columns added since, null in the old rows, first
            self.rewrite_sorted(self.read())
        new = not self.path.exists() or self.path.stat().st_size == 0
        text = "".join(encode(r, self.cols) for r in rows)
        with open(self.path, "a", encoding="utf-8") as f:
            if new:
                f.write(",".join(self.cols) + "\n")
            f.write(text)
            f.flush()
            os.fsync(f.fileno())

    def rewrite_sorted(self, rows: Mapping[str, Row]) -> None:
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(",".join(self.cols) + "\n")
            for rid in sorted(rows):
                f.write(encode(rows[rid], self.cols))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.path)
        self.older = False
