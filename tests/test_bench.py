"""`swarm bench`: the quick suite as a smoke test (every key present, numbers positive and
finite), and the pieces it is made of (port layout, CPU windows, /proc readers, targets)."""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from swarm.bench import suite as bench
from swarm.bench.rig import (
    RigSpec,
    Snapshot,
    read_stat,
    read_status,
    scenario,
    window_rates,
)
from swarm.rig.freeports import free_udp_block
from swarm.scenario.model import from_mapping

ROOT = Path(__file__).resolve().parents[1]
REQUIRED = ("fdm_us_per_uav_step", "jsbsim_us_per_step", "lockstep_rtf", "realtime",
            "link_deliveries_per_s", "obc_rss_mb", "volume_kb_per_uav_s",
            "sweep_unicycle_runs_per_s", "simulate_runs_per_s", "sweep_law_runs_per_s",
            "sweep_boundary", "rig_sweep")


def _numbers(value: object, path: str = "") -> list[tuple[str, float]]:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return []
    if isinstance(value, int | float):
        return [(path, float(value))]
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _numbers(v, f"{path}.{k}")]
    assert isinstance(value, list), f"{path}: {value!r}"
    return [p for i, v in enumerate(value) for p in _numbers(v, f"{path}[{i}]")]


def _positive(value: object, what: str) -> None:
    assert isinstance(value, int | float) and not isinstance(value, bool), what
    assert math.isfinite(value) and value > 0, f"{what} = {value}"


@pytest.mark.slow  # ~35 s: every section of the suite, tiny
def test_quick_json_has_every_key_with_positive_finite_numbers(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "swarm.cli", "bench", "--quick", "--json",
                           "--out", str(out)], capture_output=True, text=True, timeout=600,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads(proc.stdout)  # stdout holds the JSON object and nothing else
    assert json.loads(out.read_text()) == doc
    for key in REQUIRED:
        assert key in doc, key
    assert doc["quick"] is True and doc["errors"] == []
    assert sorted(int(n) for n in doc["fdm_us_per_uav_step"]) == [1, 7, 30, 100]
    for n, us in doc["fdm_us_per_uav_step"].items():
        _positive(us, f"fdm N={n}")
    try:
        import jsbsim  # noqa: F401
    except ImportError:
        assert doc["jsbsim_us_per_step"] is None and doc["notes"]
    else:
        _positive(doc["jsbsim_us_per_step"], "jsbsim_us_per_step")
    # the plan says which N quick mode measured, and those are the ones reported
    assert [str(n) for n, _ in doc["plan"]["lockstep"]] == list(doc["lockstep_rtf"])
    assert [str(n) for n, _ in doc["plan"]["realtime"]] == list(doc["realtime"])
    for n, rtf in doc["lockstep_rtf"].items():
        _positive(rtf, f"lockstep_rtf N={n}")
        assert doc["lockstep"][n]["frames"] == round(doc["lockstep"][n]["sim_s"] * 50)
        # every OBC answered every frame but its first; the thread clock's CPU per answer
        # and /proc's CPU per frame are two measures of one cost
        a = doc["lockstep"][n]["obc_answer_cpu"]
        assert a["obcs"] == int(n) and a["answers"] == int(n) * (doc["lockstep"][n]["frames"] - 1)
        assert 0 < a["core_mean_us"] < a["mean_us"] <= a["p99_us"] and \
            0 < a["outside_core_share"] < 1
        per_frame_us = 1e3 * doc["lockstep"][n]["cpu_ms_per_frame"]["obc_mean"]
        assert 0.5 < a["mean_us"] / per_frame_us < 2.0, (a, per_frame_us)
    assert list(doc["volume_kb_per_uav_s"]) == list(doc["lockstep_rtf"])
    for n, kb in doc["volume_kb_per_uav_s"].items():
        v = doc["lockstep"][n]["volume"]
        # the parts add up, journals are there, nothing stored twice (no tlogs by default)
        assert v["total_bytes"] == v["journal_bytes"] + v["truth_bytes"] + v["tlog_bytes"] + \
            v["other_bytes"] and v["journal_bytes"] > 0 and v["tlog_bytes"] == 0
        assert kb == pytest.approx(v["total_bytes"] / (int(n) * doc["lockstep"][n]["sim_s"])
                                   / 1e3)
        _positive(kb, f"volume N={n}")
    for n, e in doc["realtime"].items():
        for k in ("p50_ms", "p99_ms", "cpu_share", "cpu_cores"):
            _positive(e[k], f"realtime N={n} {k}")
        assert e["p50_ms"] <= e["p99_ms"] <= e["max_ms"]
        assert isinstance(e["missed_frames"], int) and e["missed_frames"] >= 0
        # the run's processes cannot keep more cores busy than the machine has
        assert e["cpu_cores"] <= doc["machine"]["nproc"] + 0.2
    _positive(doc["link_deliveries_per_s"], "link_deliveries_per_s")
    _positive(doc["obc_rss_mb"], "obc_rss_mb")
    assert doc["obc_rss_mb"] < 1000
    sweep = doc["sweep"]
    assert sweep["runs"] == doc["plan"]["sweep_runs"] == 12
    for k in ("sweep_unicycle_runs_per_s", "simulate_runs_per_s", "simulate_fn_runs_per_s",
              "process_pool_runs_per_s", "speedup_vs_simulate"):
        _positive(sweep[k], f"sweep {k}")
    assert doc["sweep_unicycle_runs_per_s"] == sweep["sweep_unicycle_runs_per_s"]
    rig = doc["rig_sweep"]
    assert rig["runs"] == 2 and 0 < rig["cpu_share"] <= 1.0
    _positive(rig["alone_wall_s"], "rig alone_wall_s")
    for path, x in _numbers(doc):
        assert math.isfinite(x), path

    # the saved document renders again without measuring: table, Markdown, plot
    shown = subprocess.run([sys.executable, "-m", "swarm.cli", "bench", "--from", str(out),
                            "--markdown", "--plot", str(tmp_path)], capture_output=True,
                           text=True, timeout=60, cwd=ROOT)
    assert shown.returncode == 0, shown.stderr[-2000:]
    assert f"{doc['lockstep_rtf']['3']:.2f}x" in shown.stdout
    assert "| 6-DOF RK4" in shown.stdout
    assert "| lockstep N | run directory, KB per UAV-second |" in shown.stdout
    assert "| OBC CPU per answer | N | mean us |" in shown.stdout
    assert (tmp_path / "bench-scaling.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_generated_scenario_is_valid_and_uses_exactly_its_port_block() -> None:
    n = 30
    base = free_udp_block(2 * n + 2)
    scn = from_mapping(scenario(RigSpec(n, "lockstep", 20.0), base))
    assert scn.n == n and scn.model == "sixdof" and scn.duration_s == 20.0
    assert set(scn.agents.rho) == {0.5} and scn.agents.k == 0.1
    assert sorted(scn.ports.all_udp(n).values()) == list(range(base, base + 2 * n + 2))
    # random starts inside the square, which fits in the radios' range
    init = scn.initial_states()
    half = scn.agents.initial.half_width_m
    assert abs(init[:, :2]).max() <= half and 2 * math.sqrt(2) * half < scn.link.range_m


def test_window_cores_sums_a_restarted_process_over_the_part_it_lived() -> None:
    def snap(t: float, sim: float, obc_pid: int, obc: float) -> Snapshot:
        return Snapshot(t, 0.0, 0.0, {("sim", 1): {"cpu": sim}, ("obc-1", obc_pid): {"cpu": obc}})

    # obc-1 restarted as pid 3 between the second and the third snapshot
    snaps = [snap(10.0, 5.0, 2, 1.0), snap(11.0, 5.8, 2, 1.2), snap(12.0, 6.6, 3, 0.5),
             snap(14.0, 8.2, 3, 0.9)]
    wall, cores = window_rates(snaps, "cpu")
    assert wall == 4.0
    assert cores["sim"] == pytest.approx((8.2 - 5.0) / 4.0)
    assert cores["obc-1"] == pytest.approx(((1.2 - 1.0) + (0.9 - 0.5)) / 4.0)
    with pytest.raises(ValueError):
        window_rates(snaps[:1], "cpu")


def test_proc_readers_agree_with_the_kernel_accounting_of_this_process() -> None:
    x = 0
    for i in range(3_000_000):  # some CPU time to read
        x += i
    state, user_s, system_s = read_stat(os.getpid())
    times = os.times()
    assert state == "R"
    assert user_s == pytest.approx(times.user, abs=0.05)
    assert system_s == pytest.approx(times.system, abs=0.05)
    status = read_status(os.getpid())
    usage = resource.getrusage(resource.RUSAGE_SELF)
    # /proc/PID/status counts switches of the main thread alone; earlier tests may have left
    # threads running, so the switches compare with the calling (main) thread's rusage
    leader = resource.getrusage(resource.RUSAGE_THREAD)
    assert 0 < status["VmRSS"] <= status["VmHWM"]
    assert status["VmHWM"] == pytest.approx(usage.ru_maxrss, rel=0.05)
    assert status["voluntary_ctxt_switches"] == pytest.approx(leader.ru_nvcsw, abs=5)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    assert read_stat(dead.pid) is None and read_status(dead.pid) is None


def test_full_plan_covers_the_issue_and_quick_stays_tiny() -> None:
    full = bench.make_plan(quick=False)
    assert full.fdm_n == (1, 7, 30, 100)
    assert [n for n, _ in full.lockstep] == [3, 7, 30, 100]
    assert dict(full.realtime) == {7: 60.0, 30: 60.0, 50: 300.0, 100: 60.0}  # the 5-min hold
    assert full.link_radios == 100
    quick = bench.make_plan(quick=True)
    assert sum(s for _, s in quick.realtime) + quick.rss_s <= 10  # wall seconds
    assert [n for n, _ in quick.lockstep] == [3]
    assert all(s <= 30 for _, s in quick.lockstep)  # sim seconds: about a second at 30x
    one = bench.make_plan(quick=False, ns=[100, 1], duration_s=5.0)
    assert one.fdm_n == (1, 100) and one.lockstep == ((100, 5.0),)  # N = 1 is no rig
    with pytest.raises(ValueError):
        bench.make_plan(quick=True, duration_s=0.0)


def test_targets_are_judged_on_the_issue_thresholds() -> None:
    doc = {"fdm_us_per_uav_step": {"100": 5.0}, "jsbsim_us_per_step": 16.0,
           "lockstep_rtf": {"7": 25.0, "100": 0.8},
           "realtime": {"50": {"sim_s": 300.0, "p99_ms": 1.5, "missed_frames": 3}},
           "obc_rss_mb": 59.0}
    judged = bench.targets(doc)
    # FDM 3.2x < 4x; lockstep 25x at 7, 0.8x at 100; p99 1.5 ms but 3 missed frames; 59 MB
    assert [t["met"] for t in judged] == [False, True, False, True, False, True]
    assert judged[0]["measured"] == pytest.approx(3.2)
    doc["realtime"]["50"].update(sim_s=60.0, missed_frames=0)  # a shorter hold proves nothing
    assert not any(t["met"] for t in bench.targets(doc) if "N=50" in t["target"])


def test_linear_fit_recovers_a_line() -> None:
    a, b = bench.linear_fit([3.0, 7.0, 30.0, 100.0], [1.0 + 0.25 * x for x in (3, 7, 30, 100)])
    assert (a, b) == (pytest.approx(1.0), pytest.approx(0.25))


def test_update_replaces_what_it_measures_and_keeps_the_rest() -> None:
    base = {"machine": bench.machine(), "quick": True, "plan": {}, "notes": [],
            "lockstep_rtf": {"3": 12.0}, "lockstep": {},
            "errors": [{"section": "fdm", "n": "1", "error": "boom"},
                       {"section": "lockstep", "n": "3", "error": "kept"}]}
    heard = []
    suite = bench.Suite(bench.make_plan(quick=True, ns=[1]), lambda *a: heard.append(a),
                        base=base)
    doc = suite.run(["fdm"])
    assert doc["fdm_us_per_uav_step"]["1"] > 0 and heard[0][:2] == ("fdm", "1")
    assert doc["lockstep_rtf"] == {"3": 12.0}
    assert doc["errors"] == [{"section": "lockstep", "n": "3", "error": "kept"}]
    assert doc["updates"][-1]["measured"] == {"fdm": ["1"]}
    with pytest.raises(ValueError):
        bench.Suite(bench.make_plan(quick=False), lambda *a: None, base=doc)
