"""Sobol' indices through the sweep's own sampling and analysis: the Ishigami function, whose
indices are known in closed form, evaluated on the inputs the sweep's runs are given; and the
checks of a bad `analysis`."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from swarm.scenario.schema import ConfigError
from swarm.sweep import results
from swarm.sweep import spec as spec_mod

ROOT = Path(__file__).resolve().parents[1]
# Ishigami and Homma (1990), a = 7, b = 0.1: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2,
# V1 = (1 + b pi^4/5)^2 / 2, V2 = a^2/8, V13 = b^2 pi^8 (1/18 - 1/50), V3 = 0
A, B = 7.0, 0.1
V = A * A / 8 + B * math.pi**4 / 5 + B * B * math.pi**8 / 18 + 0.5
V1, V2, V13 = (1 + B * math.pi**4 / 5) ** 2 / 2, A * A / 8, B * B * math.pi**8 * (1 / 18 - 1 / 50)
S1 = {"agents.k": V1 / V, "agents.speed": V2 / V, "duration": 0.0}
ST = {"agents.k": (V1 + V13) / V, "agents.speed": V2 / V, "duration": V13 / V}
BOUNDS = {"agents.k": [0.05, 0.3], "agents.speed": [10.0, 20.0], "duration": [500.0, 1500.0]}
SWEEP = {"name": "ishigami", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
         "level": "unicycle", "seed": 3, "analysis": {"sensitivity": {"samples": 1024}},
         "vary": {p: {"uniform": b} for p, b in BOUNDS.items()}}


def ishigami(x: list[float]) -> float:
    return math.sin(x[0]) + A * math.sin(x[1]) ** 2 + B * x[2] ** 4 * math.sin(x[0])


def test_ishigami_indices_through_the_sweeps_sampling_and_analysis():
    spec = spec_mod.from_mapping(SWEEP)
    names = [i.name for i in spec.inputs()]
    assert names == ["agents.k", "agents.speed", "duration"] and spec.runs == 1024 * 5
    cell = spec.cells()[0]
    rows = {}
    for i in range(spec.runs):
        run = spec.run(cell, i)  # the values the run is flown with, mapped onto [-pi, pi]
        x = [-math.pi + 2 * math.pi * (run.draws[p] - BOUNDS[p][0]) / (BOUNDS[p][1] - BOUNDS[p][0])
             for p in names]
        assert run.scenario.agents.k == run.draws["agents.k"]
        rows[run.run_id] = {"run_id": run.run_id, "cell": cell.id, "index": i, "error": None,
                            "settled": True, "settling_time_s": 100.0,
                            "min_distance_m": ishigami(x)}
    found = results.sensitivity_stats(spec, rows)
    assert "no variance" in found["outputs"]["settled"]["note"]
    got = found["outputs"]["min_distance_m"]
    for name in names:
        s = got[name]
        assert abs(s["S1"] - S1[name]) <= max(0.04, s["S1_halfwidth"]), (name, s, S1[name])
        assert abs(s["ST"] - ST[name]) <= max(0.04, s["ST_halfwidth"]), (name, s, ST[name])
    # the same points every time: the sweep's seed fixes the Sobol' sequence's scrambling
    assert np.array_equal(spec.points, spec_mod.from_mapping(SWEEP).points)


def test_a_small_real_sensitivity_sweep_ranks_its_inputs(tmp_path):
    from swarm.sweep import engine

    data = {"name": "sens", "base": str(ROOT / "scenarios" / "paper-fig6-three.yaml"),
            "level": "unicycle", "seed": 1, "analysis": {"sensitivity": {"samples": 8}},
            "vary": {"agents.initial": {"random": {"half_width": [100, 400]}},
                     "agents.k": {"uniform": [0.1, 1.5]}}}
    spec = spec_mod.from_mapping(data)
    assert [i.name for i in spec.inputs()] == ["agents.initial.half_width",
                                               "agents.initial (starts)", "agents.k"]
    got = engine.execute(spec, tmp_path / "s", workers=2)
    assert len(got) == 8 * 5
    text = results.write(tmp_path / "s", spec, got)
    assert "Sensitivity of settling_time_s" in text
    assert (tmp_path / "s" / "sensitivity.png").stat().st_size > 0
    # Saltelli's rows: A, then A with input 1 from B, then A with input 2 from B, ...
    starts = [spec.run(spec.cells()[0], i).draws["agents.initial"]["random"] for i in range(3)]
    assert starts[1]["seed"] == starts[0]["seed"] != starts[2]["seed"]
    assert starts[2]["half_width"] == starts[0]["half_width"] != starts[1]["half_width"]


BAD = [
    ({"analysis": "sobol"}, "analysis"),
    ({"analysis": {"sensitivity": {"samples": 100}}}, "analysis.sensitivity.samples"),
    ({"analysis": {"sensitivity": {"sample": 64}}}, "analysis.sensitivity.sample"),
    ({"runs": 10}, "runs"),
    ({"vary": {"agents.k": [0.1, 0.2], "agents.speed": {"uniform": [10, 20]}}}, "analysis"),
    ({"vary": {"agents.k": {"choice": [0.1, 0.2]}}}, "vary.agents.k"),
    ({"vary": {}}, "analysis"),
]


@pytest.mark.parametrize(("change", "field"), BAD)
def test_a_bad_analysis_names_its_field(change, field):
    with pytest.raises(ConfigError) as err:
        spec_mod.from_mapping({**SWEEP, **change}, "bad.yaml")
    assert f"bad.yaml: {field}:" in str(err.value)


def test_a_bad_analysis_exits_2_with_one_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**SWEEP, "analysis": {"sensitivity": {"samples": 100}}}))
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "sweep", str(path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "analysis.sensitivity.samples: 100 is not allowed; expected a power of 2" in lines[0]
