"""Sweep files: cells, derived seeds and draws; every bad file stops before anything runs with one
line naming the file, the field, the value and what is allowed (exit 2, no traceback)."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarm import cli
from swarm.scenario.schema import ConfigError
from swarm.sweep import spec as spec_mod

ROOT = Path(__file__).resolve().parents[1]
BASE = {
    "name": "basin",
    "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
    "level": "unicycle",
    "seed": 3,
    "runs": 4,
    "vary": {"agents.initial": {"random": {"half_width": 300}}, "agents.k": [0.1, 0.2]},
}


def sweep(**changes: object) -> dict:
    data = copy.deepcopy(BASE)
    for key, value in changes.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    return data


def test_cells_are_the_grid_crossed_with_explicit_cells_and_seeds_are_keyed_by_cell():
    s = spec_mod.from_mapping(sweep(vary={"agents.k": [0.1, 0.2], "agents.speed": [12, 15]},
                                    cells=[{"agents.sees_target": "all"},
                                           {"agents.sees_target": [1, 3]}]))
    cells = s.cells()
    assert [c.id for c in cells] == [f"c{i:02d}" for i in range(8)]
    assert dict(cells[5].values) == {"agents.k": 0.2, "agents.speed": 12,
                                     "agents.sees_target": [1, 3]}
    run = s.run(cells[5], 2)
    assert run.scenario.agents.k == 0.2 and run.scenario.agents.speed_mps == 12
    assert run.scenario.agents.sees_target == (True, False, True)
    # The seed of a run depends on its cell's values and index, not on the cell's place: a
    # sweep with the axes written in another order flies the same runs.
    other = spec_mod.from_mapping(sweep(vary={"agents.speed": [15, 12], "agents.k": [0.2, 0.1]},
                                        cells=[{"agents.sees_target": [1, 3]},
                                               {"agents.sees_target": "all"}]))
    twin = next(c for c in other.cells() if dict(c.values) == dict(cells[5].values))
    assert other.run(twin, 2).seed == run.seed
    assert len({s.run(c, i).seed for c in cells for i in range(4)}) == 32


def test_draws_are_per_run_reproducible_and_within_bounds():
    s = spec_mod.from_mapping(sweep(vary={"agents.initial": {"random": {"half_width": 250}},
                                          "agents.rho": {"uniform": [0.05, 0.95]},
                                          "agents.n": [3, 5]}, runs=20))
    for cell in s.cells():
        n = dict(cell.values)["agents.n"]
        runs = s.runs_of(cell)
        rhos = np.array([r.scenario.agents.rho for r in runs])
        assert rhos.shape == (20, n) and rhos.min() >= 0.05 and rhos.max() <= 0.95
        starts = np.array([r.scenario.initial_states() for r in runs])
        assert np.abs(starts[:, :, :2]).max() <= 250
        assert len({tuple(r.scenario.agents.rho) for r in runs}) == 20
        again = s.run(cell, 7)
        assert again.scenario.to_dict() == runs[7].scenario.to_dict() and again.seed == runs[7].seed


def test_resolved_sweep_reloads_to_the_same_runs(tmp_path):
    s = spec_mod.from_mapping(sweep(), "x.yaml", ROOT)
    spec_mod.write_resolved(s, tmp_path / "sweep.yaml")
    again = spec_mod.load(tmp_path / "sweep.yaml")
    assert again.to_dict() == s.to_dict()
    assert again.find("c01-00003").scenario.to_dict() == s.find("c01-00003").scenario.to_dict()


# (change to the sweep file, field named in the message, words of the message)
BAD = [
    ({"vary": {"agents.rhoo": [0.1, 0.2]}}, "agents.rhoo", "unknown key"),
    ({"vary": {"agents.k": []}}, "vary.agents.k", "a non-empty list"),
    ({"vary": {"agents.k": "fast"}}, "vary.agents.k", "a non-empty list of values"),
    ({"vary": {"agents.k": [0.1, -0.2]}}, "agents.k", "a number in [0.0001, 2]"),
    ({"vary": {"agents.rho": {"uniform": [0.05, 1.5]}}}, "agents.rho[0]", "[0.001, 1]"),
    ({"vary": {"agents.rho": {"uniform": [0.5]}}}, "vary.agents.rho.uniform", "[lo, hi]"),
    ({"vary": {"agents.k": {"random": {"half_width": 3}}}}, "vary.agents.k",
     "only for agents.initial"),
    ({"vary": {"link.loss_probability": [0, 0.1]}}, "vary.link.loss_probability",
     "need level: rig"),
    ({"vary": {"agents.n": [3, 5]}}, "vary.agents.n", "drawn agents.rho"),
    ({"vary": {"agents.k.x": [1]}}, "agents.k.x", "a path into a mapping"),
    ({"runs": 0}, "runs", "an integer in [1, inf]"),
    ({"level": "hardware"}, "level", "one of 'unicycle', 'rig'"),
    ({"seed": -1}, "seed", "-1 is not allowed; expected an integer in [0, inf]"),
    ({"keep": "some"}, "keep", "'some' is not allowed; expected one of 'rows', 'all'"),
    ({"name": ""}, "name", "'' is not allowed; expected a non-empty string"),
    # random starts' half width: agents.initial.random's declaration, or a range of such
    ({"vary": {"agents.initial": {"random": {"half_width": 0}}}},
     "vary.agents.initial.random.half_width", "0 is not allowed; expected a number in (0, inf] m"),
    ({"vary": {"agents.initial": {"random": {"half_width": [0, 300]}}}},
     "vary.agents.initial.random.half_width[0]", "expected a number in (0, inf] m"),
    # the rules between keys (wire.settings.Rule), in their declarations' words
    ({"runs": {"until": {"p_settled_halfwidth": 0.1}, "min": 10, "max": 5}}, "runs.max",
     "5 is not allowed; expected an integer in [10, inf]"),
    ({"vary": {"agents.k": {"boundary": {"lo": 0.2, "hi": 0.1, "p_settled": 0.5}}}},
     "vary.agents.k.boundary.hi", "0.1 is not allowed; expected a number above lo = 0.2"),
    ({"analysis": {"sensitivity": {"samples": 100}}}, "analysis.sensitivity.samples",
     "100 is not allowed; expected a power of 2 (Sobol' points keep their balance only in "
     "powers of 2)"),
    ({"base": "nowhere.yaml"}, "base", "a readable scenario file"),
    ({"base": None}, "base", "this required field"),
    ({"cells": [{"agents.k": 0.1}, {"agents.k": 0.1}]}, "cells[1]", "different from the"),
    ({"frobnicate": 1}, "frobnicate", "unknown key"),
]


@pytest.mark.parametrize(("change", "field", "words"), BAD)
def test_bad_sweep_files_name_the_field(change, field, words):
    with pytest.raises(ConfigError) as err:
        spec_mod.from_mapping(sweep(**change), "bad.yaml", ROOT)
    text = str(err.value)
    assert f"{field}:" in text and words in text, text


def test_a_rig_sweep_may_not_vary_ports():
    with pytest.raises(ConfigError, match="ports.sim"):
        spec_mod.from_mapping(sweep(level="rig", vary={"ports.sim": [15000, 16000]}))


def test_bad_sweep_file_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(sweep(vary={"agents.rho": {"uniform": [0.05, 1.5]}})))
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "sweep", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith(f"swarm sweep: {path} (cell c00")
    assert "agents.rho[0]: 1.5 is not allowed; expected a number in [0.001, 1]" in lines[0]
    assert not (tmp_path / "out").exists()  # nothing ran, nothing was written


def test_a_cell_that_would_be_invalid_is_reported_before_any_run(tmp_path, capsys):
    path = tmp_path / "cells.yaml"
    path.write_text(yaml.safe_dump(sweep(vary={"agents.k": [0.1, 0.2]},
                                         cells=[{"agents.sees_target": "all"},
                                                {"agents.sees_target": [1, 9]}])))
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cell c01" in err and "agents.sees_target[1]: 9 is not allowed" in err
    assert not (tmp_path / "out").exists()


def test_at_level_rig_each_run_has_a_radio_seed_of_its_own_unless_the_file_sets_it():
    """The channel's losses, collisions and write jitter come from `link.seed`: a radio-loss
    sweep whose runs all shared one would fly one loss pattern from every start."""
    s = spec_mod.from_mapping(sweep(level="rig", vary={"link.loss_probability": [0.0, 0.5]},
                                    runs=5))
    cells = s.cells()
    seeds = [s.run(c, i).scenario.link.seed for c in cells for i in range(5)]
    assert len(set(seeds)) == 10
    assert s.run(cells[1], 3).scenario.link.seed == seeds[8]  # reproducible
    assert all(s.run(c, i).scenario.link.seed != s.run(c, i).seed
               for c in cells for i in range(5))
    fixed = spec_mod.from_mapping(sweep(level="rig", set={"link.seed": 42},
                                        vary={"link.loss_probability": [0.5]}))
    assert {r.scenario.link.seed for r in fixed.runs_of(fixed.cells()[0])} == {42}
    unicycle = spec_mod.from_mapping(sweep())
    assert {r.scenario.link.seed for r in unicycle.runs_of(unicycle.cells()[0])} == {0}


def test_the_base_scenario_is_named_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "scn").mkdir()
    (tmp_path / "sweeps").mkdir()
    (tmp_path / "scn" / "base.yaml").write_text(
        (ROOT / "scenarios" / "paper-fig6-three.yaml").read_text())
    path = tmp_path / "sweeps" / "x.yaml"
    path.write_text(yaml.safe_dump(sweep(base="../scn/base.yaml")))
    s = spec_mod.load(path)
    assert s.base_source == "../scn/base.yaml"
    spec_mod.write_resolved(s, tmp_path / "sweep.yaml")
    text = (tmp_path / "sweep.yaml").read_text()
    assert str(tmp_path) not in text and "base_source: ../scn/base.yaml" in text
    assert spec_mod.load(tmp_path / "sweep.yaml").to_dict() == s.to_dict()


def test_shipped_results_name_no_folder_of_the_machine_that_ran_them():
    for d in (ROOT / "sweeps" / "results").iterdir():
        for name in ("summary.md", "sweep.yaml", "cells.json"):
            text = (d / name).read_text()
            assert "/work/" not in text and "/home/" not in text and "/tmp/" not in text, (
                d.name, name)
        assert spec_mod.load(d / "sweep.yaml").base_source.startswith("../scenarios/")
