"""`swarm law check`: the conformance checks pass on every law that ships, and each check fails
on the law broken the way it looks for (tests/broken_laws.py), and on no other check."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import broken_laws
import pytest

from obc.laws import dcf, registry
from swarm.laws import check as lawcheck

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
EXAMPLES = ROOT / "examples"


def _failing(law: object) -> dict[str, str]:
    return {r.check: r.detail for r in lawcheck.run(law) if not r.passed}  # type: ignore[arg-type]


@pytest.mark.parametrize("name", sorted(registry.BUILTIN))
def test_every_builtin_law_passes_every_check(name: str) -> None:
    results = lawcheck.run(registry.load(name))
    assert [r.check for r in results] == [c for c, _ in lawcheck.CHECKS]
    assert _failing(registry.load(name)) == {}


@pytest.mark.parametrize(("law", "checks", "says"), [
    (broken_laws.ReadsTheClock, ["no-clock-io"], "calls time.monotonic"),
    (broken_laws.ReadsTheClockByName, ["no-clock-io"], "calls time.perf_counter"),
    # every check that asks the same thing twice sees it: the repeat, the flight flown again,
    # stale data against none
    (broken_laws.DiffersRunToRun, ["deterministic", "replay", "degraded"], "differently"),
    (broken_laws.NanWithoutData, ["degraded"], "nothing heard (initial): course_rate_radps = nan"),
    (broken_laws.ClashingName, ["params"], "RAD_BCAST_HZ is one of the OBC's parameters"),
    (broken_laws.LowerCaseName, ["params"], "'pur_extra': a name is 1..16 of A-Z"),
    (broken_laws.TooFast, ["rate"], "PUR_RATE_HZ: [0.1, 200] Hz"),
    (broken_laws.ChangesItsState, ["deterministic"], "changed by a later call"),
    (broken_laws.Unbounded, ["bounded"], "rad/s beyond 2 for UAV"),
    (broken_laws.UnknownMode, ["outputs"], "mode 'loiter' is not one of"),
    (broken_laws.BigPayload, ["outputs"], "payload of 16 values (at most 15)"),
    (broken_laws.TrustsStaleData, ["degraded"], "data 3600 s old"),
], ids=lambda v: v.__name__ if isinstance(v, type) else "")
def test_a_broken_law_fails_the_check_for_its_flaw_and_only_it(law: type, checks: list[str],
                                                               says: str) -> None:
    failing = _failing(law())
    assert set(failing) == set(checks), failing
    assert says in failing[checks[0]], failing


def test_dcf_with_a_neighbour_table_passes_flying_its_formation_law() -> None:
    """At the defaults DCF's table is empty (it never reads a phase); with UAV 1's table of a
    ring it flies `pursuit` on the neighbours' payloads, and still passes."""
    values = {k: v for k, v in dcf.ring_params(3, [120.0, 120.0, 120.0])[0].items()
              if k.startswith("DCF_NEI")}
    results = {r.check: r for r in lawcheck.run(registry.load("dcf"), values)}
    assert all(r.passed for r in results.values()), results
    assert "pursuit" in results["outputs"].detail
    assert "pursuit" not in {r.check: r for r in lawcheck.run(registry.load("dcf"))}[
        "outputs"].detail


def test_the_clock_is_given_back_after_the_check() -> None:
    before = time.monotonic
    _failing(broken_laws.ReadsTheClock())
    assert time.monotonic is before and time.monotonic() > 0.0


def _check(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS), str(EXAMPLES), str(ROOT)]))
    return subprocess.run([sys.executable, "-m", "swarm.cli", "law", "check", *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)


def test_the_command_prints_a_line_per_check_and_exits_by_the_verdict() -> None:
    good = _check("law_template:TemplateLaw")  # the template a user copies passes
    assert good.returncode == 0, good.stdout + good.stderr
    lines = good.stdout.splitlines()
    assert [line.split()[:2] for line in lines] == [["pass", c] for c, _ in lawcheck.CHECKS]
    bad = _check("broken_laws:ReadsTheClock")
    assert bad.returncode == 1
    (fail,) = [line for line in bad.stdout.splitlines() if line.startswith("FAIL")]
    assert fail.split()[1] == "no-clock-io" and "time.monotonic" in fail


@pytest.mark.parametrize(("args", "says"), [
    (["no-such-law"], "unknown control law 'no-such-law'"),
    (["unloadable_law:Anything"], "ValueError: parameter name 'PUR_A_NAME_TOO_LONG'"),
    (["dcf", "--param", "DCF_RADIUS=5000"], "--param DCF_RADIUS: 5000 outside [1, 2000] m"),
    (["dcf", "--param", "PUR_RHO=0.5"], "--param PUR_RHO: unknown parameter"),
    (["dcf", "--param", "DCF_RADIUS"], "--param 'DCF_RADIUS': NAME=VALUE"),
])
def test_a_law_that_cannot_be_loaded_or_set_exits_2_with_one_line(args: list[str],
                                                                  says: str) -> None:
    proc = _check(*args)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], proc.stderr
