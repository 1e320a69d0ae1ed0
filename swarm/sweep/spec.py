"""Sweep files: many runs of one base scenario, over a grid of values and per-run draws.

A sweep file names a base scenario (a path relative to the sweep file, or an inline mapping),
the level that flies each run, a seed, the number of runs per cell and the axes::

    name: table1-basin
    base: ../scenarios/paper-table1-d3.yaml
    level: unicycle          # or rig
    seed: 1
    runs: 1000               # per cell, or {until: {p_settled_halfwidth: 0.03}, min, max, step}
    set: {duration: 1500}    # optional: dotted paths fixed for every run
    vary:                    # dotted scenario paths
      agents.initial: {random: {half_width: 300}}   # a draw per run
      link.loss_probability: [0, 0.1, 0.3]          # a grid axis: one cell per value
    cells:                   # optional: explicit cells, crossed with the grid
      - {agents.sees_target: all}
      - {agents.sees_target: [1, 3, 4, 6], agents.rho: [0.1, 1, 0.5, 0.6, 1, 0.3, 1]}

A list is a grid axis; a mapping with one key is a draw: ``{random: {half_width: W}}`` (random
starts, ``agents.initial`` only), ``{uniform: [lo, hi]}`` (one value, or one per element when the
field is a list such as ``agents.rho``) or ``{choice: [a, b, ...]}``. ``agents.n`` sets the number
of agents (``agents.rho`` must then be drawn, so that it has n entries). A mapping
``{boundary: {lo, hi, p_settled, steps}}`` is an axis searched for the value at which P(settled)
crosses a level (:mod:`swarm.sweep.boundary`); ``runs: {until: ...}`` adds runs per cell until
P(settled) is precise enough (:mod:`swarm.sweep.schedule`); ``analysis: sensitivity`` makes the
draws the inputs of Sobol' indices (:mod:`swarm.sweep.sensitivity`).

Every run is keyed by (cell, index). Its seeds come from ``numpy.random.SeedSequence`` of the
sweep seed, the cell's key (a CRC of its fixed values, so adding a cell elsewhere changes no other
cell's runs) and the index: the scenario's noise seed, the random starts, every draw and, at
level rig, the radio channel's seed (``link.seed``: losses, collisions and write jitter differ
from run to run, unless the file sets or varies it). A run's scenario therefore never depends on
which worker flies it or when.

The whole file is checked before anything runs: every cell's scenario is built and validated,
with each draw at its extremes, so a bad value is reported at once with the file, the field, the
value and what is allowed (:class:`swarm.scenario.schema.ConfigError`).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import json
import os
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from swarm.scenario import model as scenario_mod
from swarm.scenario.model import RandomStarts, Scenario
from swarm.scenario.schema import MISSING, ConfigError, Section, load_yaml
from swarm.sweep import boundary as boundary_mod
from swarm.sweep import schedule
from swarm.sweep import sensitivity as sensitivity_mod
from swarm.sweep.boundary import Boundary
from swarm.sweep.rows import Row
from swarm.sweep.schedule import Until
from swarm.sweep.sensitivity import Sensitivity
from wire import hil
from wire.settings import about, declared, setting

LEVELS = ("unicycle", "rig")
DRAW_KINDS = ("random", "uniform", "choice")
KEEP = ("rows", "all")

# What the in-process unicycle model (`swarm simulate`) reads; a unicycle-level sweep over
# anything else would report the same runs under different labels.
UNICYCLE_PATHS = (
    "duration", "target", "agents.speed", "agents.k", "agents.rho", "agents.initial",
    "agents.sees_target", "agents.omega_max", "agents.range_schedule", "agents.n", "sim.step",
    "sim.record_rate_hz", "sim.vision_range", "control.pursuit_rate_hz", "control.law",
    "control.params", "wind.steady", "wind.speed", "wind.from", "agents.altitude",
)
# Fields the sweep owns for rig runs: each run takes free ports of its own.
RIG_OWNED_PREFIXES = ("ports",)
LINK_SEED_DOMAIN = 1  # tells the radio's seed of a run from its scenario seed
INLINE_BASE = "(inline)"


@dataclass(frozen=True)
class Draw:
    """A value drawn for every run: ``kind`` is one of DRAW_KINDS."""

    path: str
    kind: str
    spec: Any  # random: {"half_width": W}; uniform: (lo, hi); choice: list of values


@dataclass(frozen=True)
class Cell:
    """One combination of fixed values (grid axes and an entry of ``cells``)."""

    id: str  # "c00", "c01", ... in grid order
    values: tuple[tuple[str, Any], ...]  # (dotted path, value)
    key: int  # CRC-32 of the canonical JSON of `values`: part of every run's seed

    def label(self) -> str:
        return ", ".join(f"{p} = {json.dumps(v)}" for p, v in self.values) or "(base)"


@dataclass(frozen=True)
class RunSpec:
    """One run: its cell, its index, its derived seed and its scenario."""

    cell: Cell
    index: int
    seed: int
    scenario: Scenario
    mapping: dict[str, Any]  # the scenario file's mapping (what `swarm run` is given)
    draws: dict[str, Any]  # path -> the value drawn for this run

    @property
    def run_id(self) -> str:
        return run_id(self.cell.id, self.index)


def run_id(cell_id: str, index: int) -> str:
    return f"{cell_id}-{index:05d}"


@dataclass(frozen=True)
class SweepSpec:
    """A sweep file, read. Its plain keys are declared here (:mod:`wire.settings`: what
    :func:`from_mapping` takes and docs/sweeps.md shows); the others have their own readers."""

    name: str = field(metadata=about("the sweep's name (progress lines and plots show it)"))
    source: str  # the sweep file (or "<memory>")
    base: dict[str, Any]  # the base scenario's mapping, as written
    base_source: str  # the base scenario file relative to the sweep file, or "(inline)"
    level: str = field(metadata=about(
        "what flies each run: unicycle (the in-process model) or rig (the full stack)",
        choices=LEVELS, file_default="unicycle"))
    seed: int = field(metadata=about("every run's seeds derive from it", lo=0,
                                     file_default=0))
    runs: int  # per cell (with `until`, the most a cell may have)
    fixed: tuple[tuple[str, Any], ...]  # `set:`
    grid: tuple[tuple[str, tuple[Any, ...]], ...]  # list axes, in file order
    explicit_cells: tuple[tuple[tuple[str, Any], ...], ...]  # `cells:`
    draws: tuple[Draw, ...]
    keep: str = setting("rows", "rig level: rows (and summaries) or all (run directories too)",
                        choices=KEEP)
    until: Until | None = None  # add runs per cell until P(settled) is precise enough
    boundary: Boundary | None = None  # an axis searched for P(settled)'s crossing of a level
    sensitivity: Sensitivity | None = None  # the draws as the inputs of Sobol' indices

    # -- cells and runs ---------------------------------------------------------------------
    def axes(self) -> list[tuple[str, tuple[Any, ...]]]:
        """The grid axes and, last, the boundary axis with every value it may probe."""
        extra = [(self.boundary.path, self.boundary.values())] if self.boundary else []
        return list(self.grid) + extra

    def cells(self) -> list[Cell]:
        grids = [[(path, v) for v in values] for path, values in self.axes()]
        explicit = list(self.explicit_cells) or [()]
        out: list[Cell] = []
        for combo in itertools.product(*grids):
            for extra in explicit:
                values = tuple(combo) + tuple(extra)
                out.append(Cell(f"c{len(out):02d}", values, _crc(values)))
        return out

    @property
    def varied_paths(self) -> list[str]:
        """The paths that differ between runs: grid axes, cell entries and draws."""
        paths: list[str] = [p for p, _ in self.axes()]
        for cell in self.explicit_cells:
            paths += [p for p, _ in cell if p not in paths]
        paths += [d.path for d in self.draws if d.path not in paths]
        return paths

    def inputs(self) -> list[sensitivity_mod.Input]:
        """The inputs of a sensitivity analysis: every uniform draw (each element of a list
        field) and random starts (their drawn half width, and the starts themselves)."""
        mapping = copy.deepcopy(self.base)
        for path, value in self.fixed:
            _set_path(mapping, path, value, self.source)
        out = []
        for d in self.draws:
            if d.kind == "uniform":
                shape = _uniform_like(mapping, d.path, 0.0)
                lo, hi = d.spec
                out += ([sensitivity_mod.Input(f"{d.path}[{i + 1}]", d.path, "element", lo, hi,
                                               i, len(shape)) for i in range(len(shape))]
                        if isinstance(shape, list)
                        else [sensitivity_mod.Input(d.path, d.path, "scalar", lo, hi)])
            elif d.kind == "random":
                half = d.spec["half_width"]
                if isinstance(half, list):
                    out.append(sensitivity_mod.Input(f"{d.path}.half_width", d.path,
                                                     "half_width", half[0], half[1]))
                out.append(sensitivity_mod.Input(
                    f"{d.path} (starts)", d.path, "starts", 0.0, 1.0,
                    half_width=None if isinstance(half, list) else half))
        return out

    @functools.cached_property
    def points(self) -> np.ndarray:
        """Row i: run i's inputs, when the sweep is a sensitivity analysis."""
        assert self.sensitivity is not None
        return sensitivity_mod.sample(self.sensitivity, self.inputs(), self.seed)

    def total_runs(self) -> int:
        """Every run the sweep may fly (with `until`, each cell at its most)."""
        return len(self.cells()) * self.runs

    def needed(self, rows: Mapping[str, Row]) -> dict[str, int]:
        """The runs each cell needs, given the rows so far (:mod:`swarm.sweep.schedule`); with
        a boundary axis, only the cells its searches have asked for."""
        counts = schedule.targets([c.id for c in self.cells()], self.runs, self.until, rows)
        if self.boundary is None:
            return counts
        out = dict.fromkeys(counts, 0)
        for _, search, probes in self.searches(rows, counts):
            for j in search.probes:
                out[probes[j].id] = counts[probes[j].id]
        return out

    def searches(self, rows: Mapping[str, Row], counts: dict[str, int] | None = None
                 ) -> list[tuple[str, boundary_mod.Search, dict[int, Cell]]]:
        """Each boundary search (one per combination of the other axes' values): its label,
        where bisection stands given the rows, and its cells by grid index."""
        b = self.boundary
        if b is None:
            return []
        counts = counts or schedule.targets([c.id for c in self.cells()], self.runs,
                                            self.until, rows)
        groups: dict[str, dict[int, Cell]] = {}
        values = b.values()
        for cell in self.cells():
            others = tuple((p, v) for p, v in cell.values if p != b.path)
            label = ", ".join(f"{p} = {json.dumps(v)}" for p, v in others) or "(base)"
            groups.setdefault(label, {})[values.index(dict(cell.values)[b.path])] = cell
        by_cell: dict[str, list[Row]] = {}
        for r in rows.values():
            by_cell.setdefault(r["cell"], []).append(r)

        def p_at(probes: dict[int, Cell], j: int) -> float | None:
            cell = probes[j]
            mine = by_cell.get(cell.id, [])
            if not set(range(counts[cell.id])) <= {int(r["index"]) for r in mine}:
                return None
            flown = [r for r in mine if not r.get("error") and r["index"] < counts[cell.id]]
            return sum(bool(r["settled"]) for r in flown) / len(flown) if flown else 0.0

        return [(label, boundary_mod.bisect(b, functools.partial(p_at, probes)), probes)
                for label, probes in groups.items()]

    def _sequence(self, cell: Cell, index: int) -> np.random.SeedSequence:
        return np.random.SeedSequence([self.seed, cell.key, index])

    def seed_of(self, cell_id: str, index: int) -> int:
        """The scenario seed of run (cell, index)."""
        cell = next(c for c in self.cells() if c.id == cell_id)
        return int(self._sequence(cell, index).generate_state(1)[0])

    def run(self, cell: Cell, index: int) -> RunSpec:
        seq = self._sequence(cell, index)
        seed = int(seq.generate_state(1)[0])
        rng = np.random.default_rng(seq)
        mapping = copy.deepcopy(self.base)
        mapping["seed"] = seed
        for path, value in self.fixed + cell.values:
            _set_path(mapping, path, value, self.source)
        drawn = {}
        assigned = (sensitivity_mod.assign(self.inputs(), self.points[index])
                    if self.sensitivity else {})
        for d in self.draws:  # one at a time: a drawn agents.n shapes the rho drawn after it
            drawn[d.path] = assigned[d.path] if self.sensitivity else _draw(d, rng, mapping)
            _set_path(mapping, d.path, drawn[d.path], self.source)
        if self.level == "rig" and "link.seed" not in self.varied_paths + [
                path for path, _ in self.fixed]:
            # the radio channel's own generator (losses, collisions, jitter): one per run too
            link_seq = np.random.SeedSequence([self.seed, cell.key, index, LINK_SEED_DOMAIN])
            _set_path(mapping, "link.seed", int(link_seq.generate_state(1)[0]), self.source)
        _apply_n(mapping)
        where = f"{self.source} (cell {cell.id}: {cell.label()}; run {index})"
        scn = _build(mapping, where)
        return RunSpec(cell, index, seed, scn, mapping, drawn)

    def runs_of(self, cell: Cell) -> list[RunSpec]:
        return [self.run(cell, i) for i in range(self.runs)]

    def find(self, rid: str) -> RunSpec:
        """The run of a run id such as ``c03-00017``."""
        cell_id, _, idx = rid.partition("-")
        cells = {c.id: c for c in self.cells()}
        if cell_id not in cells or not idx.isdigit() or not 0 <= int(idx) < self.runs:
            raise KeyError(rid)
        return self.run(cells[cell_id], int(idx))

    def to_dict(self) -> dict[str, Any]:
        """The sweep as resolved: the base scenario inline, every axis and cell spelled out."""
        vary: dict[str, Any] = {p: list(v) for p, v in self.grid}
        for d in self.draws:
            vary[d.path] = {d.kind: list(d.spec) if d.kind != "random" else dict(d.spec)}
        out: dict[str, Any] = {"name": self.name, "level": self.level, "seed": self.seed,
                               "runs": self.until.to_dict() if self.until else self.runs,
                               "keep": self.keep, "base": self.base,
                               "base_source": self.base_source}
        if self.fixed:
            out["set"] = dict(self.fixed)
        if self.boundary:
            vary[self.boundary.path] = self.boundary.to_dict()
        out["vary"] = vary
        if self.explicit_cells:
            out["cells"] = [dict(c) for c in self.explicit_cells]
        if self.sensitivity:
            del out["runs"]  # the analysis' samples set it
            out["analysis"] = self.sensitivity.to_dict()
        return out


# -- reading ---------------------------------------------------------------------------------

def load(path: str | Path) -> SweepSpec:
    p = Path(path)
    source = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(source, "(file)", source, "an existing sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "(file)", source, f"a readable UTF-8 file ({exc})") from None
    return from_mapping(load_yaml(text, source), source, p.resolve().parent)


def from_mapping(data: object, source: str = "<memory>", folder: Path | None = None
                 ) -> SweepSpec:
    """Read and check a sweep; every cell is validated before this returns."""
    top = Section(data, source)
    decl = {d.name: d for d in declared(SweepSpec)}
    name = top.take_declared(decl["name"])
    base_raw = top.take_raw("base")
    base, base_source = _base(base_raw, source, folder)
    # A resolved sweep.yaml carries its base inline and says where it came from.
    base_source = top.take_str("base_source", base_source)
    level = top.take_declared(decl["level"])
    seed = top.take_declared(decl["seed"])
    runs_raw = top.take_raw("runs", None)
    sens = sensitivity_mod.parse(top.take_raw("analysis", None), source)
    if sens and runs_raw is not None:
        raise ConfigError(source, "runs", runs_raw, "no runs with analysis: sensitivity (its "
                          "samples N set the runs, N (inputs + 2))")
    runs, until = schedule.parse_runs(1 if runs_raw is None else runs_raw, source)
    keep = top.take_declared(decl["keep"])
    fixed = tuple(_path_values(top.take_raw("set", None), source, "set"))
    vary_raw = top.take_raw("vary", None)
    cells_raw = top.take_raw("cells", None)
    top.take_raw("provenance", None)  # a resolved sweep.yaml says what started it (engine.py)
    top.finish()

    grid: list[tuple[str, tuple[Any, ...]]] = []
    draws: list[Draw] = []
    searched: list[Boundary] = []
    for path, value in _path_values(vary_raw, source, "vary"):
        where = f"vary.{path}"
        if isinstance(value, dict) and list(value) == ["boundary"]:
            if searched:
                raise ConfigError(source, where, value, "one boundary axis per sweep (vary."
                                  f"{searched[0].path} is one already)")
            searched.append(boundary_mod.parse(path, value["boundary"], source, where))
        elif isinstance(value, list):
            if not value:
                raise ConfigError(source, where, value, "a non-empty list of values (a grid "
                                  "axis) or a draw {random: ...}, {uniform: [lo, hi]}, "
                                  "{choice: [...]}")
            grid.append((path, tuple(value)))
        elif isinstance(value, dict) and len(value) == 1 and next(iter(value)) in DRAW_KINDS:
            draws.append(_parse_draw(path, value, source, where))
        else:
            raise ConfigError(source, where, value, "a non-empty list of values (a grid axis), "
                              "a draw {random: {half_width: W}}, {uniform: [lo, hi]}, "
                              "{choice: [...]}, or {boundary: {lo, hi, p_settled, steps}}")
    explicit = _explicit_cells(cells_raw, source)
    draws.sort(key=lambda d: d.path)  # the draws' order fixes each run's random stream
    spec = SweepSpec(name, source, base, base_source, level, seed, runs, fixed, tuple(grid),
                     explicit, tuple(draws), keep, until, searched[0] if searched else None,
                     sens)
    if sens:
        _check_sensitivity(spec)
        spec = dataclasses.replace(spec, runs=sensitivity_mod.runs(sens, spec.inputs()))
    _check(spec)
    return spec


def _check_sensitivity(spec: SweepSpec) -> None:
    """One cell, only continuous draws, at least one of them."""
    varied = [p for p, _ in spec.axes()] + [p for c in spec.explicit_cells for p, _ in c]
    if varied:
        raise ConfigError(spec.source, "analysis", "sensitivity",
                          f"a sweep of one cell (no grid axis, cells or boundary: {varied[0]})")
    for d in spec.draws:
        if d.kind == "choice":
            raise ConfigError(spec.source, f"vary.{d.path}", {"choice": list(d.spec)},
                              "with analysis: sensitivity, continuous draws only ({uniform: "
                              "[lo, hi]} or {random: ...})")
    if not spec.inputs():
        raise ConfigError(spec.source, "analysis", "sensitivity",
                          "a sweep that draws its inputs ({uniform: [lo, hi]} or random starts)")


def _base(value: object, source: str, folder: Path | None) -> tuple[dict[str, Any], str]:
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute() and folder is not None:
            path = folder / path
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(source, "base", value,
                              f"a readable scenario file ({exc.strerror}: {path})") from None
        data = load_yaml(text, str(path))
        if not isinstance(data, dict):
            raise ConfigError(str(path), "(top level)", data, "a scenario mapping")
        _anchor_key_file(data, path.parent)
        # named relative to the sweep file: a results directory names no folder of this machine
        named = value if folder is None else os.path.relpath(path, folder)
        return data, Path(named).as_posix()
    if isinstance(value, dict):
        base = copy.deepcopy(value)
        _anchor_key_file(base, folder or Path.cwd())
        return base, INLINE_BASE
    raise ConfigError(source, "base", MISSING if value is MISSING else value,
                      "a scenario file path (relative to the sweep file) or an inline scenario "
                      "mapping")


def _path_values(value: object, source: str, where: str) -> list[tuple[str, Any]]:
    if value is None:
        return []
    if not isinstance(value, dict):
        raise ConfigError(source, where, value, "a mapping of dotted scenario paths to values")
    out = []
    for key, v in value.items():
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise ConfigError(source, f"{where}.{key}", key,
                              "a dotted scenario path such as agents.k or link.loss_probability")
        out.append((key, v))
    return out


def _parse_draw(path: str, value: dict[str, Any], source: str, where: str) -> Draw:
    kind, arg = next(iter(value.items()))
    if kind == "random":
        if path != "agents.initial":
            raise ConfigError(source, where, value,
                              "{random: ...} only for agents.initial (random starts); use "
                              "{uniform: [lo, hi]} or {choice: [...]} for other fields")
        sec = Section(arg, source, f"{where}.random")
        # the random starts' own half width (RandomStarts declares it), or a range of them
        (decl,) = (d for d in declared(RandomStarts) if d.name == "half_width_m")
        if isinstance(arg, dict) and isinstance(arg.get(decl.key), list):
            pair = sec.take_float_list(decl.key, length=2, **decl.bounds())
            if not pair[0] < pair[1]:
                raise ConfigError(source, sec.where(decl.key), pair,
                                  f"a number, or [lo, hi] with lo < hi ({decl.setting.unit})")
            half: float | list[float] = pair
        else:
            half = sec.take_declared(decl)
        sec.finish()
        return Draw(path, kind, {"half_width": half})
    if kind == "uniform":
        ok = (isinstance(arg, list) and len(arg) == 2
              and all(isinstance(x, int | float) and not isinstance(x, bool) for x in arg)
              and arg[0] < arg[1])
        if not ok:
            raise ConfigError(source, f"{where}.uniform", arg, "[lo, hi], two numbers, lo < hi")
        return Draw(path, kind, (float(arg[0]), float(arg[1])))
    if not isinstance(arg, list) or not arg:
        raise ConfigError(source, f"{where}.choice", arg, "a non-empty list of values")
    return Draw(path, kind, tuple(arg))


def _explicit_cells(value: object, source: str) -> tuple[tuple[tuple[str, Any], ...], ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not value:
        raise ConfigError(source, "cells", value,
                          "a non-empty list of mappings of dotted scenario paths to values")
    out = []
    seen = set()
    for i, entry in enumerate(value):
        pairs = tuple(_path_values(entry, source, f"cells[{i}]"))
        canon = json.dumps(pairs, sort_keys=True)
        if canon in seen:
            raise ConfigError(source, f"cells[{i}]", entry, "a cell different from the others")
        seen.add(canon)
        out.append(pairs)
    return tuple(out)


# -- checking ----------------------------------------------------------------------------------

def _check(spec: SweepSpec) -> None:
    """Every path allowed at the level, every cell's scenario valid at each draw's extremes."""
    paths = ([("set", p) for p, _ in spec.fixed] + [("vary", p) for p, _ in spec.axes()]
             + [("vary", d.path) for d in spec.draws]
             + [(f"cells[{i}]", p) for i, c in enumerate(spec.explicit_cells) for p, _ in c])
    grid_paths = {p for p, _ in spec.axes()} | {p for c in spec.explicit_cells for p, _ in c}
    if spec.boundary and spec.boundary.path in (
            {p for p, _ in spec.grid} | {p for c in spec.explicit_cells for p, _ in c}):
        raise ConfigError(spec.source, f"vary.{spec.boundary.path}", spec.boundary.to_dict(),
                          "a boundary axis that no grid axis or cell also sets")
    for d in spec.draws:
        if d.path in grid_paths:
            raise ConfigError(spec.source, f"vary.{d.path}", d.spec,
                              "a path that is either drawn or a grid axis, not both")
    varies_n = "agents.n" in grid_paths or any(d.path == "agents.n" for d in spec.draws)
    if varies_n and not any(d.path == "agents.rho" and d.kind == "uniform" for d in spec.draws):
        raise ConfigError(spec.source, "vary.agents.n", "agents.n",
                          "agents.n together with a drawn agents.rho ({uniform: [lo, hi]}), "
                          "so that every run has one rho per agent")
    level_needs_model = {"unicycle": ("unicycle",), "rig": hil.MODELS}[spec.level]
    for cell in spec.cells():
        for variant in _extreme_variants(spec):
            mapping = copy.deepcopy(spec.base)
            for path, value in spec.fixed + cell.values:
                _set_path(mapping, path, value, spec.source)
            rng = np.random.default_rng(0)
            for d in spec.draws:
                value = variant.get(d.path, MISSING)
                if value is MISSING:
                    value = _draw(d, rng, mapping)
                elif d.kind == "uniform":
                    value = _uniform_like(mapping, d.path, value)
                _set_path(mapping, d.path, value, spec.source)
            _apply_n(mapping)
            shown = "; ".join(f"{p} = {json.dumps(v)}" for p, v in variant.items())
            where = f"{spec.source} (cell {cell.id}: {cell.label()}" + (
                f"; drawn {shown})" if shown else ")")
            scn = _build(mapping, where)
            if scn.model not in level_needs_model:
                raise ConfigError(where, "model", scn.model,
                                  f"a model flown at level {spec.level!r} "
                                  f"({', '.join(level_needs_model)})")
    for where, path in paths:  # after the cells: an unknown path is named as such first
        _check_level(spec, f"{where}.{path}", path)


def _check_level(spec: SweepSpec, where: str, path: str) -> None:
    if spec.level == "unicycle" and path not in UNICYCLE_PATHS and path != "seed":
        raise ConfigError(spec.source, where, path,
                          "a path the unicycle level models (" + ", ".join(UNICYCLE_PATHS)
                          + "); radio, gusts, sensors and autopilot need level: rig")
    if spec.level == "rig" and path.split(".")[0] in RIG_OWNED_PREFIXES:
        raise ConfigError(spec.source, where, path,
                          "a scenario path other than ports.* (each rig run of a sweep takes "
                          "free ports of its own)")


def _extreme_variants(spec: SweepSpec) -> list[dict[str, Any]]:
    """Draw values to validate: each uniform draw at lo and at hi, each choice in turn."""
    variants: list[dict[str, Any]] = [{}]
    for d in spec.draws:
        if d.kind == "uniform":
            variants += [{d.path: d.spec[0]}, {d.path: d.spec[1]}]
        elif d.kind == "choice":
            variants += [{d.path: v} for v in d.spec]
    return variants


def _build(mapping: dict[str, Any], where: str) -> Scenario:
    return scenario_mod.from_mapping(copy.deepcopy(mapping), where)


def _anchor_key_file(base: dict[str, Any], folder: Path) -> None:
    """A relative signing key file resolves from the base scenario's folder, as it would when
    that file is run by itself: made absolute once, so the resolved sweep.yaml keeps it."""
    signing = base.get("signing")
    if isinstance(signing, dict) and isinstance(signing.get("key_file"), str):
        key = Path(signing["key_file"])
        if not key.is_absolute():
            signing["key_file"] = str(folder.resolve() / key)


# -- paths and draws ---------------------------------------------------------------------------

def _set_path(mapping: dict[str, Any], path: str, value: Any, source: str) -> None:
    node = mapping
    parts = path.split(".")
    for i, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(source, path, value,
                              f"a path into a mapping ({'.'.join(parts[:i + 1])} holds "
                              f"{child!r}, not a section)")
        node = child
    node[parts[-1]] = copy.deepcopy(value)


def get_path(mapping: dict[str, Any], path: str) -> Any:
    node: Any = mapping
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return MISSING
        node = node[part]
    return node


def _n_of(mapping: dict[str, Any]) -> int | None:
    agents = mapping.get("agents")
    if not isinstance(agents, dict):
        return None
    if isinstance(agents.get("n"), int):
        return int(agents["n"])
    rho = agents.get("rho")
    return len(rho) if isinstance(rho, list) else None


def _uniform_like(mapping: dict[str, Any], path: str, x: float) -> Any:
    """`x` shaped as the field: a list of n (or of the field's length) or a number."""
    if path == "agents.rho":
        return [x] * (_n_of(mapping) or 2)
    current = get_path(mapping, path)
    if isinstance(current, list):
        return [x] * len(current)
    return x


def _draw(d: Draw, rng: np.random.Generator, mapping: dict[str, Any]) -> Any:
    if d.kind == "random":
        seed = int(rng.integers(0, 2**31 - 1))
        half = d.spec["half_width"]
        return {"random": {"seed": seed, "half_width": float(rng.uniform(*half))
                           if isinstance(half, list) else half}}
    if d.kind == "choice":
        return copy.deepcopy(d.spec[int(rng.integers(0, len(d.spec)))])
    lo, hi = d.spec
    shape = _uniform_like(mapping, d.path, 0.0)
    if isinstance(shape, list):
        return [float(v) for v in rng.uniform(lo, hi, size=len(shape))]
    return float(rng.uniform(lo, hi))


def _apply_n(mapping: dict[str, Any]) -> None:
    """``agents.n`` is the sweep's, not the scenario's: the drawn rho carries it."""
    agents = mapping.get("agents")
    if isinstance(agents, dict):
        agents.pop("n", None)


def _crc(values: tuple[tuple[str, Any], ...]) -> int:
    """The cell's key: its values whatever order the file wrote the axes in."""
    canon = sorted(values, key=lambda pv: pv[0])
    return zlib.crc32(json.dumps(canon, sort_keys=True, default=str).encode())


def write_resolved(spec: SweepSpec, path: Path, provenance: dict[str, Any] | None = None
                   ) -> None:
    """sweep.yaml; with `provenance`, what started the sweep (read apart, by the engine)."""
    extra = {} if provenance is None else {"provenance": provenance}
    path.write_text(f"# the sweep as resolved from {Path(spec.source).name}; base_source is "
                    "relative to it\n"
                    + yaml.safe_dump(spec.to_dict() | extra, sort_keys=False), encoding="utf-8")
