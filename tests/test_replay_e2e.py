"""End-to-end replay of live multi-process lockstep runs, and determinism of whole runs.

About 40 s in all: two 20 s lockstep runs of the 3-UAV unicycle swarm (about 6 s each), and a
60 s signed run tuned from ground stations over UDP and over the radio (about 12 s).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from gcs_rig import Client, Rig, gcs, param_events
from sitl_util import assert_no_process_left, produced, scenario_copy, swarm

from link import frames as xbee
from obc import journal
from obc.journal import Channel, Kind
from swarm.runs import replay

DURATION_S = 20.0
FRAMES = 1000  # 20 s at 50 Hz


def run_once(tmp: Path, scenario: Path, name: str) -> Path:
    out = tmp / name
    proc = swarm("run", str(scenario), "--lockstep", "--duration", str(DURATION_S), "--out",
                 str(out), "--quiet", "--no-plots", timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert_no_process_left(out)
    proc = swarm("tlog", str(out), timeout=120)  # the tlogs, from the journals
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.fixture(scope="module")
def twin_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("twins")
    scenario = scenario_copy(tmp, "paper-fig6-three")
    return run_once(tmp, scenario, "a"), run_once(tmp, scenario, "b")


def test_a_live_lockstep_run_replays_identically(twin_runs: tuple[Path, Path]) -> None:
    run = twin_runs[0]
    proc = swarm("replay", str(run), timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 3
    for uav, line in enumerate(lines, start=1):
        assert line.startswith(f"uav-{uav}: identical: ")
        assert f"{FRAMES} frames, sim time 0.000-19.980 s" in line
        assert "stops early" not in line and "no exit record" not in line


# What differs between two lockstep runs of one scenario and seed, and why (paths in
# summary.json; the same keys in run.json, sim-result.json, link-stats.json, events.json):
VOLATILE = [
    r"wall_time_s", r"sim\.wall_s", r"sim\.rtf",  # wall-clock durations and speed
    r"processes\.[\w-]+\.pid", r"supervision\.events\[\d+\]\.(pid|wall_s)",  # pids, wall stamps
    r"link\.wall_time_s",
    r"(realtime\.)?steal_share",  # the CPU time the machine's host took over the run
    # how many reads an OBC's radio bytes took (the same bytes, compared below)
    r"journals\.uav-\d\.(records|detail)",
]


def differing_paths(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [p for k in sorted(set(a) | set(b))
                for p in differing_paths(a.get(k), b.get(k), f"{path}.{k}" if path else k)]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [p for i, (x, y) in enumerate(zip(a, b, strict=True))
                for p in differing_paths(x, y, f"{path}[{i}]")]
    return [] if a == b else [path]


def tlog(path: Path) -> list[tuple[int, bytes]]:
    """(time since the first record in us, packet) of each record of a tlog."""
    data = path.read_bytes()
    out, pos, t0 = [], 0, None
    while pos < len(data):
        stamp = int.from_bytes(data[pos:pos + 8], "big")
        length = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0)
        t0 = stamp if t0 is None else t0
        out.append((stamp - t0, data[pos + 8:pos + 8 + length]))
        pos += 8 + length
    return out


def test_two_lockstep_runs_of_one_scenario_are_the_same(twin_runs: tuple[Path, Path]) -> None:
    """Determinism of whole lockstep runs (same scenario, seed, ports, on this machine).

    Identical, byte for byte: truth.csv; every OBC journal's header, OUTPUT records and core
    EVENT records (so every actuator command, radio broadcast, telemetry packet and mode change,
    at the same sim time), and the drop counters of the exit records; every datagram the sim
    sent each OBC (sequence numbers, CRCs and RADIO_RX sync counts included) and the byte
    stream each OBC read from its radio (RSSI included: each transmission went on air at the
    same link time), in order; each tlog (written from the journals) but for a constant offset
    of its time stamps (wall-clock epoch at the run's start + sim time); summary.json and the
    other JSON files except for wall-clock durations and speeds (run wall_time_s, sim wall_s
    and rtf, the radio network's wall_time_s), the host's steal share, process ids, the
    wall-clock stamps of supervision events, how many reads the radio bytes took, and the OBCs'
    exit statistics (wall-clock-dependent counts such as radio sync timeouts).

    What makes radio delivery reproducible: in lockstep each OBC reads exactly the RADIO_RX
    count of its frame from its radio, and the radio network reads each OBC's port only when
    a FEED asks, up to that OBC's RADIO_TX count (link/lockstep.py), so a
    transmission is stamped with the frame it was written in whatever the scheduling.
    """
    a, b = twin_runs
    for run in twin_runs:
        result = json.loads((run / "sim-result.json").read_text())
        assert result["counters"]["timeouts"] == 0, f"{run}: lockstep timeouts (an OBC stalled)"
    assert (a / "truth.csv").read_bytes() == (b / "truth.csv").read_bytes()
    for name in ("summary.json", "run.json", "sim-result.json", "link-stats.json",
                 "events.json"):
        da, db = (json.loads((r / name).read_text()) for r in (a, b))
        prefix = {"summary.json": "", "run.json": "", "sim-result.json": "sim.",
                  "link-stats.json": "link.", "events.json": "supervision.events"}[name]
        diff = [prefix + p for p in differing_paths(da, db)]
        unexplained = [p for p in diff if not any(re.fullmatch(v, p) for v in VOLATILE)]
        assert unexplained == [], f"{name}: {unexplained}"
    for uav in (1, 2, 3):
        ja, jb = (journal.read(r / "journal" / f"uav-{uav}.journal") for r in (a, b))
        assert ja.header == jb.header
        assert produced(ja) == produced(jb), f"UAV {uav}: outputs or events differ"
        assert inputs(ja, Channel.SIM) == inputs(jb, Channel.SIM)
        ra, rb = (b"".join(inputs(j, Channel.RADIO)) for j in (ja, jb))
        assert len(xbee.FrameParser(1).feed(ra)) > DURATION_S and ra == rb  # 1 Hz broadcasts
        ta, tb = (tlog(r / "tlog" / f"uav-{uav}.tlog") for r in (a, b))
        assert len(ta) > 2 * FRAMES and ta == tb  # sensor frames, answers, GPS, ...


def inputs(j: journal.Journal, channel: Channel) -> list[bytes]:
    return [r.payload for r in j.records if r.kind == Kind.INPUT and r.channel == channel]


def test_ground_station_tuning_over_udp_and_radio_replays_identically(tmp_path: Path) -> None:
    """A signed swarm tuned live: a signed write over UDP, one over the ground station's radio
    and an unsigned (refused) one; the replay, with the key the scenario names, is identical,
    and the journals hold those writes (so the replay compared them)."""
    key_file = tmp_path / "swarm.key"
    key_file.write_text("e2e replay passphrase\n")
    scn = scenario_copy(tmp_path, "paper-fig6-three", duration=60,
                        **{"signing.key_file": str(key_file)})
    rig = Rig(scn, tmp_path / "run", "--lockstep")
    run = str(rig.out)
    try:
        ends = rig.wait_started()
        rig.wait_sim_time(3.0)
        udp = gcs("set", run, "--uav", "2", "PUR_K", "0.21")
        assert udp.returncode == 0, udp.stderr
        radio = gcs("set", run, "--uav", "3", "PUR_RHO", "0.75", "--via", "radio")
        assert radio.returncode == 0, radio.stderr
        plain = Client(ends["uavs"][0]["gcs_udp"])
        try:
            plain.hello()
            plain.set("PUR_RHO", 0.5)
            echo, text = plain.answer_to_set("PUR_RHO")
            assert echo.param_value == pytest.approx(0.9) and "refused: unsigned" in text
        finally:
            plain.close()
    finally:
        assert rig.stop(interrupt=False) == 0, rig.output
    changes = {uav: [(e["name"], e["via"]) for e in param_events(
        rig.out / "journal" / f"uav-{uav}.journal") if e["event"] == "param"]
        for uav in (1, 2, 3)}
    assert changes == {1: [], 2: [("PUR_K", "udp")], 3: [("PUR_RHO", "radio")]}
    refused = [e["reason"] for e in param_events(rig.out / "journal" / "uav-1.journal")
               if e["event"] == "sign-refused"]
    assert refused == ["unsigned"]
    results = replay.replay_run(rig.out)
    assert [r.status for r in results] == [replay.IDENTICAL] * 3, [r.line() for r in results]
    assert all(r.complete and r.frames == 3000 for r in results)
    assert results[1].inputs["gcs"] >= 1 and results[0].inputs["gcs"] >= 2
