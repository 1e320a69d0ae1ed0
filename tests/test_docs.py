"""The documents stay true: the README and docs/ against the code they describe.

Commands and their options, scenario keys and defaults, the `link:` keys, the parameter table,
the results tables (against the formation theory and the saved benchmark document), the run
directory's files, the shipped scenarios and sweeps, and links. Also that the README stays a
short entry and no document reads like a lab notebook. Reads files and imports modules only:
nothing here runs the rig.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import pkgutil
import re
import typing
from pathlib import Path

import pytest
import yaml

import swarm.scenario
from link.config import LinkConfig
from obc import formation
from obc.autopilot import AUTOPILOT_PARAMS
from obc.laws import registry
from obc.paramdefs import OBC_PARAMS
from sim import sensor_config
from sim.config import WindSettings
from swarm.bench import report as bench_report
from swarm.cli import _command_names
from swarm.runs import rundir
from swarm.scenario import altitude_section
from swarm.scenario import model as scenario
from swarm.sweep import boundary, schedule, sensitivity
from swarm.sweep import spec as sweep_spec
from wire.settings import Declared, declared, rules

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README_MAX_LINES = 300
# every document: the users' and the contributors' guide (CONVENTIONS.md)
DOCUMENTS = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def _text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _section(text: str, heading: str) -> str:
    """The text under a Markdown heading, up to the next heading of the same or a higher level."""
    m = re.search(rf"^(#+) {re.escape(heading)}\s*$", text, re.M)
    assert m, f"no heading {heading!r}"
    level = len(m.group(1))
    end = re.compile(rf"^#{{1,{level}}} ", re.M).search(text, m.end())
    return text[m.end():end.start() if end else len(text)]


def _rows(text: str) -> list[list[str]]:
    """Cells of every body row of the Markdown tables in `text` (not headers, not rules)."""
    rows = []
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if not line.startswith("|") or re.fullmatch(r"\|[\s|:-]+\|", line):
            continue
        if i + 1 < len(lines) and re.fullmatch(r"\|[\s|:-]+\|", lines[i + 1]):
            continue  # a header row
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
    return rows


README = _text(ROOT / "README.md")


# -- the README ----------------------------------------------------------------------------

def test_readme_is_a_short_entry() -> None:
    lines = README.count("\n")
    assert lines < README_MAX_LINES, f"README.md has {lines} lines; reference goes to docs/"


def test_no_document_reads_like_a_lab_notebook() -> None:
    """Documents say what is true now: no dates, no A/B history, no 'earlier'."""
    banned = re.compile(r"\b20\d\d-\d\d-\d\d\b|\bA/B\b|\bearlier\b|tried and dropped|\bused to\b"
                        r"|\btoday\b|\blast session\b", re.I)
    found = [f"{p.name}:{n}: {line.strip()}" for p in DOCUMENTS
             for n, line in enumerate(_text(p).splitlines(), start=1) if banned.search(line)]
    assert found == []


def test_every_link_between_documents_resolves() -> None:
    def slug(heading: str) -> str:  # GitHub's anchors
        return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")

    broken = []
    for doc in DOCUMENTS:
        for target in re.findall(r"\]\(([^)\s]+)\)", _text(doc)):
            if re.match(r"[a-z]+:", target):
                continue  # http(s) and other schemes
            path, _, anchor = target.partition("#")
            file = (doc.parent / path).resolve() if path else doc
            if not file.exists():
                broken.append(f"{doc.name}: {target}")
            elif anchor and file.suffix == ".md":
                headings = re.findall(r"^#+ (.+)$", _text(file), re.M)
                if anchor not in {slug(h) for h in headings}:
                    broken.append(f"{doc.name}: {target} (no such heading)")
    assert broken == []


# -- commands and options ------------------------------------------------------------------

def _options(name: str) -> set[str]:
    """Every option string a sub-command (and its own sub-commands) accepts."""
    parser = argparse.ArgumentParser()
    importlib.import_module(f"swarm.commands.{name}").add_arguments(parser)
    found: set[str] = set()
    todo = [parser]
    while todo:
        p = todo.pop()
        for action in p._actions:
            found.update(action.option_strings)
            if isinstance(action, argparse._SubParsersAction):
                todo.extend(action._name_parser_map.values())
    return found


def _command_table() -> list[str]:
    return [cells[0] for cells in _rows(_section(README, "Command line"))]


def test_the_command_table_names_every_command_and_nothing_else() -> None:
    named = {m for cell in _command_table() for m in re.findall(r"`swarm ([a-z]+)", cell)}
    assert named == set(_command_names())


def _command_lines() -> list[tuple[str, str]]:
    """(document, command line) of every `swarm ...` in code and in code spans."""
    found = []
    for doc in DOCUMENTS:
        text = _text(doc)
        spans = re.findall(r"`(swarm [a-z][^`]*)`", text)
        blocks = re.findall(r"^```[^\n]*\n(?:.*?\n)??```|^(?: {4}[^\n]*\n)+", text, re.M | re.S)
        code = [m.group(1) for b in blocks for m in
                re.finditer(r"(?:^|\s)(swarm [a-z].*?)(?:\s+#.*)?$", b, re.M)]
        found += [(doc.name, line) for line in spans + code]
    return found


def test_every_documented_command_line_uses_real_commands_and_options() -> None:
    commands = set(_command_names())
    options = {name: _options(name) for name in commands}
    lines = _command_lines()
    assert len(lines) > 50  # the scan finds the documents' command lines
    wrong = []
    for doc, line in lines:
        name = re.match(r"[a-z]*", line.split()[1]).group(0)  # "swarm gcs," in a diagram
        if name not in commands:
            wrong.append(f"{doc}: {line} (no command {name!r})")
            continue
        for opt in re.findall(r"(?<![\w-])--[a-z][\w-]*", line):
            if opt not in options[name]:
                wrong.append(f"{doc}: {line} (swarm {name} has no {opt})")
    assert wrong == []


# -- parameters ------------------------------------------------------------------------------

def test_every_parameter_is_in_the_parameter_table_with_its_range_and_unit() -> None:
    text = _text(DOCS / "parameters.md")
    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| `([A-Z0-9_]+)` \|.*$", text, re.M)}
    specs = [*OBC_PARAMS, *AUTOPILOT_PARAMS]
    for law in registry.BUILTIN:
        specs += registry.load(law).params
    assert set(rows) == {s.name for s in specs}
    for s in specs:
        cells = [c.strip() for c in rows[s.name].strip("|").split("|")]
        assert cells[2] == (s.unit or "-") and cells[3] == f"{s.lo:g} .. {s.hi:g}", cells
        assert cells[4] == s.doc


# -- scenario files ------------------------------------------------------------------------

SCENARIOS_MD = _text(DOCS / "scenarios.md")
def _example() -> str:
    m = re.search(r"^```yaml\n(.*?)^```", SCENARIOS_MD, re.M | re.S)
    assert m
    return m.group(1)


def test_the_scenario_example_is_valid_and_shows_every_key() -> None:
    raw = yaml.safe_load(_example())
    shown = scenario.loads(_example(), "docs/scenarios.md").to_dict()
    free_form = {"sensors", "autopilot", "link"}  # documented field by field elsewhere
    assert set(raw) == set(shown)
    for key, value in shown.items():
        if isinstance(value, dict) and key not in free_form:
            assert set(raw[key]) == set(value), key


def test_the_scenario_example_shows_the_defaults() -> None:
    raw = yaml.safe_load(_example())
    shown = scenario.loads(_example(), "docs/scenarios.md").to_dict()
    bare = {"name": "x", "duration": 1, "agents": {k: raw["agents"][k]
                                                     for k in ("speed", "k", "rho", "initial")}}
    default = scenario.from_mapping(bare).to_dict()
    for key in ("sim", "control", "link", "ports", "supervision", "signing", "wind",
                "autopilot"):
        assert shown[key] == default[key], key
    # sensors: every value shown is its model's default
    sensors = dict(raw["sensors"])
    assert sensors.pop("ideal") is False
    configs = {"imu": sensor_config.ImuConfig, "mag": sensor_config.MagConfig,
               "baro": sensor_config.BaroConfig, "pitot": sensor_config.PitotConfig,
               "gps": sensor_config.GpsConfig}
    for model, values in sensors.items():
        for name, value in values.items():
            assert getattr(configs[model](), name) == value, f"sensors.{model}.{name}"


def _shown_default(decl: Declared) -> str:
    """A declared default as the tables write it."""
    value = decl.default
    if decl.setting.default_doc:
        return decl.setting.default_doc
    if value is dataclasses.MISSING:
        return "required"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return f"`{value}`"
    if isinstance(value, tuple):
        return "[" + ", ".join(_number(x) for x in value) + "]"
    return _number(value)  # type: ignore[arg-type]  # a number: the declarations' other kind


def _number(x: float) -> str:
    """Short where that is exact (1500, 0.002), in full where not (47.397742)."""
    return f"{x:g}" if float(f"{x:g}") == x else repr(x)


def _shown_range(decl: Declared) -> str:
    s = decl.setting
    if decl.elements:
        return decl.shape()
    options = s.options()
    if options is not None:
        return ", ".join(f"`{c}`" for c in options) + (f", or {s.others}" if s.others else "")
    return "-" if s.lo is None and s.hi is None else s.interval()


def _shown_meaning(decl: Declared) -> str:
    param = decl.setting.param
    return decl.setting.doc + (f" (`{param}`)" if param else "")


def _check_settings_table(rows: list[list[str]], *classes: type, prefix: str = "") -> None:
    """The rows (key, default, unit, range, meaning) are the declarations of `classes` (a
    section's fields, and the keys its reader takes beside them), one each, in the
    declarations' own words: a bound, unit or default changed in the code fails here."""
    decls = [d for cls in classes for d in declared(cls)]
    assert all(declared(cls) for cls in classes), classes  # something to compare
    table = {re.fullmatch(r"`(.+)`", cells[0]).group(1): cells for cells in rows}
    assert len(table) == len(rows), "a key listed twice"
    assert set(table) == {prefix + d.key for d in decls}, classes
    for d in decls:
        cells = table[prefix + d.key]
        want = [f"`{prefix}{d.key}`", _shown_default(d), d.setting.unit or "-",
                _shown_range(d), _shown_meaning(d)]
        assert cells == want, d.name


def test_the_link_table_is_the_declarations() -> None:
    rows = _rows(_section(SCENARIOS_MD, "The `link:` section (the radio network)"))
    _check_settings_table(rows, LinkConfig)
    vocabulary = scenario.link_to_dict(LinkConfig())  # and the section writes every key back
    assert set(vocabulary) == {d.key for d in declared(LinkConfig)}


@pytest.mark.parametrize(("heading", "cls"), [
    ("Top-level keys", scenario.Scenario), ("`agents:`", scenario.Agents),
    ("`agents.initial.random:`", scenario.RandomStarts),
    ("`agents.altitude:` as layers", altitude_section.Layers),
    ("`sim:`", scenario.SimSettings), ("`control:`", scenario.ControlSettings),
    ("`wind:`", (WindSettings, scenario.HorizontalWind)), ("`ports:`", scenario.Ports),
    ("`supervision:`", scenario.Supervision),
    ("`sensors:`", sensor_config.SensorConfig), ("`sensors.imu:`", sensor_config.ImuConfig),
    ("`sensors.mag:`", sensor_config.MagConfig), ("`sensors.baro:`", sensor_config.BaroConfig),
    ("`sensors.pitot:`", sensor_config.PitotConfig),
    ("`sensors.gps:`", sensor_config.GpsConfig),
    ("`signing:`", scenario.Signing),
])
def test_the_scenario_key_tables_are_the_declarations(heading: str,
                                                      cls: type | tuple[type, ...]) -> None:
    _check_settings_table(_rows(_section(SCENARIOS_MD, heading)),
                          *(cls if isinstance(cls, tuple) else (cls,)))


def _scenario_classes() -> set[type]:
    """The section classes, and every class of the scenario reader's modules (the keys a
    reader takes beside a section's fields are declared there)."""
    modules = [importlib.import_module(f"swarm.scenario.{m.name}")
               for m in pkgutil.iter_modules(swarm.scenario.__path__)]
    assert scenario in modules and altitude_section in modules
    sections = {*typing.get_type_hints(scenario.Scenario).values(), scenario.Scenario}
    sections |= {hint for c in set(sections) if dataclasses.is_dataclass(c)
                 for hint in typing.get_type_hints(c).values()}  # the sensor models
    sections |= {v for module in modules for v in vars(module).values()
                 if isinstance(v, type) and v.__module__ == module.__name__}
    return {c for c in sections if isinstance(c, type) and dataclasses.is_dataclass(c)}


SWEEPS_MD = _text(DOCS / "sweeps.md")
# the sweep file's declared classes: their tables' headings, their keys' prefixes in the rules
_SWEEP_TABLES = (("Plain keys", sweep_spec.SweepSpec, ""),
                 ("`runs: {until: ...}`", schedule.Until, "runs."),
                 ("`vary.PATH: {boundary: ...}`", boundary.Boundary, "vary.PATH.boundary."),
                 ("`analysis: {sensitivity: ...}`", sensitivity.Sensitivity,
                  "analysis.sensitivity."))


@pytest.mark.parametrize(("heading", "cls"), [(h, c) for h, c, _ in _SWEEP_TABLES])
def test_the_sweep_key_tables_are_the_declarations(heading: str, cls: type) -> None:
    _check_settings_table(_rows(_section(SWEEPS_MD, heading)), cls)


def test_the_sweep_rules_table_is_the_declared_rules() -> None:
    table = _rows(_section(SWEEPS_MD, "Rules between sweep keys"))
    want = [[f"`{prefix}{rule.key}`", rule.text] for _, cls, prefix in _SWEEP_TABLES
            for rule in rules(cls)]
    assert len(want) == 3 and table == want


def test_every_declared_section_has_its_table() -> None:
    """A section class that gains declarations gains a table: none is declared unseen."""
    shown = {scenario.Scenario, scenario.Agents, scenario.SimSettings,
             scenario.ControlSettings, WindSettings, scenario.Supervision, scenario.Signing,
             LinkConfig, scenario.Ports, scenario.RandomStarts, sensor_config.SensorConfig,
             sensor_config.ImuConfig, sensor_config.MagConfig, sensor_config.BaroConfig,
             sensor_config.PitotConfig, sensor_config.GpsConfig}
    shown |= {scenario.HorizontalWind, altitude_section.Layers}  # keys read beside a field
    declared_sections = {c for c in _scenario_classes() if declared(c)}
    # a list's elements (agents.initial's Start) are shown in the list's own row
    elements = {d.setting.elements for c in declared_sections for d in declared(c)}
    assert declared_sections - elements == shown


# the sections whose classes declare rules between keys, and their prefixes in a file
_RULED = ((scenario.Agents, "agents."), (scenario.SimSettings, "sim."),
          (scenario.HorizontalWind, "wind."), (scenario.Scenario, ""))


def _rule_rows() -> list[list[str]]:
    return [[f"`{prefix}{rule.key}`", rule.text] for cls, prefix in _RULED
            for rule in rules(cls)]


def test_the_rules_table_is_the_declared_rules() -> None:
    """Every rule between keys, in its declaration's words and order: a rule added, dropped or
    reworded in the code fails here."""
    table = _rows(_section(SCENARIOS_MD, "Rules between keys"))
    assert len(table) >= 6 and table == _rule_rows()
    with_rules = {c for c in _scenario_classes() if rules(c)}
    assert with_rules == {cls for cls, _ in _RULED}


def test_a_settings_table_that_differs_from_its_declaration_fails() -> None:
    rows = _rows(_section(SCENARIOS_MD, "The `link:` section (the radio network)"))
    for column, wrong in ((1, "1400"), (2, "km"), (3, "[0, 2]"), (4, "a range")):
        changed = [list(r) for r in rows]
        changed[3][column] = wrong
        with pytest.raises(AssertionError):
            _check_settings_table(changed, LinkConfig)
    with pytest.raises(AssertionError):
        _check_settings_table(rows[1:], LinkConfig)  # a declared key missing from the table


def test_the_shipped_scenarios_and_sweeps_are_all_documented() -> None:
    table = _rows(_section(SCENARIOS_MD, "Shipped scenarios"))
    listed = {re.fullmatch(r"`(.+)`", cells[0]).group(1) for cells in table}
    assert listed == {p.name for p in (ROOT / "scenarios").glob("*.yaml")}
    for sweep in (ROOT / "sweeps").glob("*.yaml"):
        assert f"`{sweep.stem}`" in README or f"`sweeps/{sweep.name}`" in README, sweep.name


# -- runs ------------------------------------------------------------------------------------

def test_the_run_directory_table_names_every_file_a_run_writes() -> None:
    rows = _rows(_section(_text(DOCS / "runs.md"), "Run directory"))
    listed = {name for cells in rows for name in re.findall(r"`([^`]+)`", cells[0])}
    files = {v for k, v in vars(rundir).items() if k.endswith(("_FILE", "_PLOT"))}
    assert len(files) >= 8  # summary, truth, plots, the launcher's and the sim's JSON files
    assert files <= listed, files - listed


# -- results ---------------------------------------------------------------------------------

def test_the_paper_table_agrees_with_the_formation_theory() -> None:
    rows = _rows(_section(README, "The paper, reproduced"))
    checked = 0
    name = d = None
    for cells in rows:
        if cells[0]:
            name, d = re.fullmatch(r"`(.+)`", cells[0]).group(1), int(cells[1])
        scn = scenario.load(ROOT / "scenarios" / f"{name}.yaml")
        eq = formation.equilibrium(list(scn.agents.rho), d, scn.agents.speed_mps, scn.agents.k)
        numbers = [float(c) for c in cells[3:] if c]
        # the paper prints two decimals, some truncated: 0.01 covers both
        assert numbers[:-1] == pytest.approx(eq.separations_deg, abs=0.011), (name, cells[2])
        assert numbers[-1] == pytest.approx(eq.radius_m, abs=0.011), (name, cells[2])
        checked += 1
    assert checked == 6


def _bench_tables() -> list[str]:
    doc = json.loads(_text(DOCS / "bench.json"))
    return [line for line in bench_report.markdown(doc).splitlines() if line.startswith("|")]


def test_the_performance_page_shows_the_saved_benchmark_document() -> None:
    page = _text(DOCS / "performance.md").splitlines()
    lines = _bench_tables()
    assert len(lines) > 20
    missing = [line for line in lines if line not in page]
    assert missing == []


def test_the_readme_speed_targets_are_the_benchmark_document() -> None:
    lines = _bench_tables()
    targets = lines[next(i for i, x in enumerate(lines) if x.startswith("| target")) + 2:]
    section = _section(README, "Speed").splitlines()
    assert targets and all(line in section for line in targets)


# -- dependencies ----------------------------------------------------------------------------

def test_every_dependency_is_in_the_readme_with_a_reason() -> None:
    text = _section(README, "Dependencies")
    meta = _text(ROOT / "pyproject.toml")
    names = re.findall(r'^\s+"([A-Za-z][\w.-]*)', meta, re.M)
    assert len(names) > 10
    missing = [n for n in names if n.lower() not in text.lower()]
    assert missing == []
