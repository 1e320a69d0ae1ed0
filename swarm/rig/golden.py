"""The golden run: a small recorded 6-DOF swarm whose replay pins down the OBC's behaviour.

Re-record it (after a deliberate change of on-board behaviour, then commit the files)::

    python -m swarm.rig.golden record            # writes tests/golden/sixdof-3/ (about 10 s)
    python -m swarm.rig.golden record --out DIR  # somewhere else

It runs :data:`GOLDEN_SCENARIO` (3 zagi flying wings, 6-DOF model, 30 s of sim time, steady
wind, UAV 3 blind so that the blind rule runs too) with ``swarm run --lockstep`` on free
ports in a temporary directory, checks that the run was clean (finished, no OBC restarted,
no lockstep timeout), and keeps what replay needs and what shows the run:
``journal/uav-N.journal``, ``truth.csv``, ``scenario.yaml`` (the scenario as resolved,
designed autopilot gains included, with the default ports in place of the free ones it ran
on) and a README.md saying so. ``tests/test_replay_golden.py`` replays the journals with the
current code (``swarm replay tests/golden/sixdof-3``); any change of what the OBC does (its
outputs, events or drop counters for the same inputs) fails the suite until the golden run
is re-recorded.

Recording is deterministic in everything the replay compares: the scenario, seed and
lockstep fix the sim's sensor data and the OBCs' outputs, so a re-recording without a code
change gives the same outputs, events and ground truth. Until the radio network's lockstep
reads are exact (see tests/test_replay_e2e.py), the frame on which a radio transmission is
delivered (and its RSSI byte) may still differ by one between recordings, which changes the
journals' input records (never what the replay of each one checks).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

from swarm.rig.freeports import free_udp_block

GOLDEN_NAME = "sixdof-3"
GOLDEN_SCENARIO: dict[str, Any] = {
    "name": "golden-sixdof-3",
    "model": "sixdof",
    "duration": 30.0,
    "seed": 2015,
    "target": [0.0, 0.0],
    "agents": {
        "speed": 15.0,
        "k": 0.2,
        "rho": [0.9, 0.8, 0.7],
        # on a circle of 80 m, tangent, counter-clockwise (compass headings)
        "initial": [[80.0, 0.0, 0.0], [-40.0, 69.28, 240.0], [-40.0, -69.28, 120.0]],
        "sees_target": [1, 2],
        "airframe": "zagi",
    },
    "wind": {"steady": [1.5, -1.0, 0.0]},
    "link": {},  # the XBee-PRO 802.15.4 defaults
}
KEPT = ("truth.csv",)
README = """# The golden run

Recorded by `python -m swarm.rig.golden record` (see swarm/rig/golden.py); replayed by
tests/test_replay_golden.py (`swarm replay tests/golden/sixdof-3`). Do not edit these files:
re-record them, deliberately, when the OBC's behaviour changes, and commit them.
"""


def default_dir() -> Path:
    """tests/golden/sixdof-3 of the source tree this package runs from."""
    tests = Path(__file__).resolve().parents[2] / "tests"
    if not tests.is_dir():
        raise FileNotFoundError(f"{tests} does not exist (not a source checkout): give --out")
    return tests / "golden" / GOLDEN_NAME


def golden_scenario(ports: dict[str, int] | None = None) -> Any:
    """The golden scenario (on `ports`, else the default ones)."""
    from swarm.scenario import model as scenario

    data = json.loads(json.dumps(GOLDEN_SCENARIO))
    if ports:
        data["ports"] = ports
    return scenario.from_mapping(data, "swarm.rig.golden")


def scenario_text(scn: Any) -> str:
    """The golden scenario.yaml: `scn` resolved, with the default ports."""
    from swarm.scenario.model import Ports

    resolved = dataclasses.replace(scn, ports=Ports())
    return ("# the golden run's scenario as resolved; re-record: "
            "python -m swarm.rig.golden record\n"
            + yaml.safe_dump(resolved.to_dict(), sort_keys=False))


def record(out: Path) -> Path:
    """Run the golden scenario in lockstep and write its kept files to `out`."""
    from swarm.rig import launcher
    from swarm.scenario import model as scenario

    n = len(GOLDEN_SCENARIO["agents"]["rho"])
    base = free_udp_block(2 * n + 4)
    scn = golden_scenario({"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                           "obc_gcs_base": base + 3 + n})
    # kept when the run fails (its logs say why); removed once the files are copied
    tmp = Path(tempfile.mkdtemp(prefix="swarm-golden-"))
    run_dir = tmp / "run"
    summary = launcher.run(scn, run_dir, launcher.RunOptions(lockstep=True, quiet=True))
    sim = summary.get("sim", {})
    problems = []
    if not sim.get("done"):
        problems.append("the sim did not finish")
    if sim.get("counters", {}).get("timeouts"):
        problems.append(f"{sim['counters']['timeouts']} lockstep timeouts")
    if summary["supervision"]["restarts"]:
        problems.append(f"restarts {summary['supervision']['restarts']}")
    if problems:
        raise RuntimeError("the golden run was not clean: " + "; ".join(problems)
                           + f" (see {run_dir / 'logs'})")
    resolved = scenario.load(run_dir / "scenario.yaml")
    if out.exists():
        shutil.rmtree(out)
    (out / "journal").mkdir(parents=True)
    for uav in range(1, n + 1):
        shutil.copy2(run_dir / "journal" / f"uav-{uav}.journal", out / "journal")
    for name in KEPT:
        shutil.copy2(run_dir / name, out / name)
    (out / "scenario.yaml").write_text(scenario_text(resolved), encoding="utf-8")
    (out / "README.md").write_text(README, encoding="utf-8")
    shutil.rmtree(tmp)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m swarm.rig.golden",
                                     description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="action", required=True)
    rec = sub.add_parser("record", help="re-record the golden run")
    rec.add_argument("--out", type=Path, help="directory (default tests/golden/sixdof-3)")
    args = parser.parse_args(argv)
    from swarm.errors import UserError
    from swarm.scenario.schema import ConfigError

    try:
        out = args.out or default_dir()
        record(out)
    except (OSError, RuntimeError, UserError, ConfigError) as exc:
        print(f"swarm.rig.golden: {exc}", file=sys.stderr)
        return 1
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    print(f"recorded {out} ({size / 1e6:.2f} MB); replay: swarm replay {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
