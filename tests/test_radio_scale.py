"""The radio at swarm scale (issue 16 item 1): past 25 UAVs, no UAV is silenced by collisions.

Before, the UAVs whose broadcast slots fell in the same 20 ms frame as another's (25 frames per
0.5 s broadcast period) started their transmissions at the same instant, every period, and
collided every time: at N = 30, UAVs 5, 6, 11, 12, ... never heard their neighbour and flew the
target-only orbit while summary.json said "settled". Now the collisions are random and seeded
(the channel tests), the run warns at start when the schedule or the channel cannot carry the
swarm, with the rate that would (the plan and CLI tests), and at that rate 30 and 50 UAVs,
started on their analytic formation, stay on it in pursuit, in lockstep and in realtime (the
slow rig tests: short runs, from near equilibrium, checking mode shares and the formation).
"""

from __future__ import annotations

import json
import math
import random

import numpy as np
import pytest
import yaml

from link import frames as F
from link.capacity import plan
from link.config import LinkConfig
from link.network import Network
from obc import formation
from swarm.rig.freeports import free_udp_block
from swarm.runs.report import WINDOW_MIN_S
from tests.sitl_util import assert_no_process_left, scenario_copy, swarm

FRAME_S = 0.02
PERIOD_S = 0.5
# Sim time flown. At N = 30 (radius 134 m) the first seconds, when a UAV has not yet heard its
# neighbour, leave the radii 2.7 % out at 45 s and 1.4 % at 64 s: the run is longer than the
# summary's trailing window (swarm/runs/report.py) by them. At N = 50 (radius 302 m) a 45 s
# run, judged whole, has radii 297-308 m and separations within 1.3 deg of the analytic ones.
RUN_S = {30: WINDOW_MIN_S + 12.0, 50: 45.0}
# An OBC answer a frame late moves its broadcast into another UAV's frame. On this 2-core
# machine 50 realtime OBCs at full speed answer 1.1-3.5 % late when nothing else runs, enough
# collisions to break the formation in three of five runs; at half speed none is late and none
# collides. A busy loop taking 0.15 of a core makes it 13 % (42 frames missed) at full speed and
# d = 6 for 4: that is 50 on-board computers sharing two cores, not the radio. Whether a run
# kept up is the run's own verdict (summary.json's realtime block, swarm/runs/realtime.py).


def _two_senders_one_frame(seed: int, periods: int = 300) -> tuple[list[int], int]:
    """Radios 1 and 2 broadcast in the same frame of every period; radio 3 counts what it gets.
    (receptions from radio 1, from radio 2), and collisions counted by the channel."""
    positions = ((1, (0.0, 0.0, 0.0)), (2, (300.0, 0.0, 0.0)), (3, (0.0, 300.0, 0.0)))
    net = Network(LinkConfig(seed=seed, positions_m=positions), 3)
    payload = b"s" * 61  # GLOBAL_POSITION_INT + HEARTBEAT, as an OBC sends them
    frame = F.encode_frame(F.build_tx64(0, F.BROADCAST64, 0, payload), 1)
    parser = F.FrameParser(1)
    got = [0, 0]
    for k in range(periods):
        t = k * PERIOD_S
        for i in (0, 1):
            net.host_write(i, t, frame, frame=(t, FRAME_S, k))
        for _, r, data in net.run(t + PERIOD_S - 1e-6):
            if r == 2:
                for fr in parser.feed(data):
                    src = int.from_bytes(fr.data[1:9], "big") & 0xFF
                    got[src - 1] += 1
    return got, net.stats[0].lost_collision + net.stats[1].lost_collision


def test_broadcasts_sharing_a_frame_collide_at_random_not_every_time():
    got, collided = _two_senders_one_frame(seed=1)
    periods = 300
    # Each host's write lands at a uniform instant of the frame's first half (the default
    # window); the frames collide when they start within one frame's time on air (plus
    # serial time: both radios alike) of each other: P = 1 - (1 - a)^2, a = air / window.
    air_s = (61 + 33) * 8 / 250_000 + (8 + 12) * 16e-6
    a = air_s / (FRAME_S / 2)
    p = 1 - (1 - a) ** 2
    lost = 1 - np.array(got) / periods
    print(f"received {got} of {periods} each, {collided} collisions; expected loss {p:.3f}")
    sigma = math.sqrt(p * (1 - p) / periods)
    assert np.all(np.abs(lost - p) < 4 * sigma)
    # a collision loses both frames at radio 3 (and at the other sender, listening)
    assert got[0] == got[1] and collided >= 2 * periods - sum(got)


def test_the_collisions_are_seeded():
    assert _two_senders_one_frame(seed=4, periods=100) == _two_senders_one_frame(4, 100)
    assert _two_senders_one_frame(seed=4, periods=100) != _two_senders_one_frame(5, 100)


def test_the_schedule_gives_each_uav_a_frame_or_says_which_rate_would():
    def at(n, rate=2.0, **kw):
        return plan(n, LinkConfig(**kw), broadcast_rate_hz=rate, frame_rate_hz=50.0,
                    telemetry_rate_hz=0.5)

    assert at(25).fits and at(25).warning() is None and at(25).uavs_per_slot == 1
    # 26 and more at 2 Hz: 25 frames of 20 ms per 0.5 s period, some UAVs share one
    for n, fit in ((26, 1.9), (30, 1.65), (50, 1.0)):
        p = at(n)
        assert not p.fits and p.uavs_per_slot == 2 and p.max_rate_hz == fit
        assert p.warning().endswith(f"RAD_BCAST_HZ {fit:g} would fit")
        assert "share a frame" in p.warning()
        assert at(n, fit).fits and at(n, fit).slots_per_period >= n
    # the share a frame-sharing UAV loses: two writes uniform in half a frame, 3.3 ms on air
    air_s = (61 + 33) * 8 / 250_000 + (8 + 12) * 16e-6
    assert at(30).shared_frame_loss == pytest.approx(1 - (1 - air_s / (FRAME_S / 2)) ** 2,
                                                     abs=1e-3)
    # 100 UAVs: the air time itself is too much at 2 Hz
    big = at(100)
    assert big.air_share > 0.5 and "of the air time" in big.warning()
    assert at(100, big.max_rate_hz).fits


def test_digimesh_at_30_uavs_warns_with_the_rate_that_fits():
    p = plan(30, LinkConfig(firmware="digimesh"), broadcast_rate_hz=2.0, frame_rate_hz=50.0,
             telemetry_rate_hz=0.5)
    # four copies of every broadcast: 30 x 2 Hz x 4 x ~3.9 ms is more than the whole channel
    assert not p.fits and p.air_share > 1.0
    assert p.warning().startswith("the radio channel cannot carry 30 UAVs at RAD_BCAST_HZ 2")
    assert plan(30, LinkConfig(firmware="digimesh"), broadcast_rate_hz=p.max_rate_hz,
                frame_rate_hz=50.0, telemetry_rate_hz=0.5).fits


def _near_equilibrium(n: int, rho_range: tuple[float, float], speed: float = 15.0,
                      k: float = 0.1) -> tuple[list[float], int, list[list[float]]]:
    """Heterogeneous gains (seeded draws in `rho_range`) and starts on their analytic formation
    (the smallest feasible winding number, counter-clockwise orbit)."""
    rng = random.Random(16)
    rho = [round(rng.uniform(*rho_range), 3) for _ in range(n)]
    d = formation.feasible_windings(rho)[0]
    eq = formation.equilibrium(rho, d, speed, k)
    theta, starts = 0.0, []
    for f in eq.separations_rad:
        east, north = eq.radius_m * math.cos(theta), eq.radius_m * math.sin(theta)
        starts.append([round(east, 3), round(north, 3), round((-math.degrees(theta)) % 360, 3)])
        theta += f
    return rho, d, starts


# Gains whose formations keep neighbours apart (smallest separation 12 deg at N = 30, 4.8 deg
# at N = 50): with rho in [0.3, 0.9] the 50-UAV formation has d = 11 and neighbours 2 deg (4 m)
# apart, and it leaves its equilibrium in the rig even with a loss-free radio and ideal
# sensors (1 Hz pursuit on 1 Hz neighbour states): a limit of the formation, not the radio.
RHO_RANGE = {30: (0.3, 0.9), 50: (0.7, 0.95)}


def _scenario(tmp_path, n: int, duration: float, rate_hz: float, firmware: str = "802.15.4"):
    rho, d, starts = _near_equilibrium(n, RHO_RANGE[n])
    path = scenario_copy(tmp_path, "paper-table1-d3", **{
        "agents.rho": rho, "agents.initial": starts, "duration": duration,
        "link": {"firmware": firmware}, "control.broadcast_rate_hz": rate_hz})
    data = yaml.safe_load(path.read_text())
    base = free_udp_block(2 * n + 8)  # scenario_copy sized the ports for the 7 of the file
    data["ports"] = {"sim": base, "link_feed": base + 1, "obc_hil_base": base + 2,
                     "obc_gcs_base": base + 3 + n}
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path, d


def _scale_run(tmp_path, n: int, mode: list[str], duration: float, rate_hz: float) -> dict:
    path, d = _scenario(tmp_path, n, duration, rate_hz)
    out = tmp_path / "run"
    r = swarm("run", str(path), *mode, "--out", str(out), "--quiet", "--no-plots", timeout=1500)
    assert r.returncode == 0, r.stderr
    assert "cannot carry" not in r.stderr  # the rate fits: each UAV has a frame of its own
    assert_no_process_left(out)
    s = json.loads((out / "summary.json").read_text())
    m = s["measured"]
    lost = s["link"]["totals"]["lost"]
    print(f"N = {n} {mode}: d = {m['d']} (analytic {d}), settled {m['settled']} "
          f"({m.get('unsettled_reason')}), worst fallback {max(m['fallback_share']):.4f}, "
          f"separation error max {max(m['separation_error_deg']):.3f} deg, radius "
          f"{min(m['radius_m']):.2f}-{max(m['radius_m']):.2f} m (analytic "
          f"{s['analytic']['radius_m']:.2f}), lost {lost}, delivered "
          f"{s['link']['totals'].get('delivered')}, RTF {s['sim']['rtf']:.2f}, missed frames "
          f"{s['sim']['counters'].get('missed_frames')}, lateness {s['sim'].get('lateness_ms')}")
    rt = s["realtime"]
    machine = (f"{rt['missed_frames']} frames missed, {rt['late_answer_share']:.1%} of OBC "
               f"answers late, steal {rt['steal_share']}")
    print(machine)
    wrong = []
    if m["d"] != d:
        wrong.append(f"d = {m['d']}, analytic {d}")
    # Every UAV in pursuit from its first pursuit steps on: at t = 1 s a UAV may not have
    # heard its neighbour yet (its first broadcast came after), so allow one step of fallback.
    wrong += [f"UAV {i} modes {share}" for i, share in enumerate(m["mode_share"], start=1)
              if share.get("pursuit", 0.0) < 1.0 - 2.5 / duration]
    if max(m["fallback_share"]) > 1.5 / duration:
        wrong.append(f"fallback share {max(m['fallback_share'])}")
    # No fallback in the summary's trailing window. A run shorter than the window is judged
    # whole, first seconds included, by the two shares above.
    if duration > WINDOW_MIN_S and "UAV" in (m.get("unsettled_reason") or ""):
        wrong.append(m["unsettled_reason"])
    # the formation is the analytic one within the usual bounds (the run is too short to
    # call settled at these radii: one orbit of a 300 m circle takes 126 s)
    if max(m["separation_error_deg"]) >= 2.0:
        wrong.append(f"separation error {max(m['separation_error_deg'])} deg")
    if not np.allclose(m["radius_m"], s["analytic"]["radius_m"], rtol=0.02):
        wrong.append(f"radii {m['radius_m']}, analytic {s['analytic']['radius_m']}")
    if wrong and rt["held"] is False:
        # a realtime rig that did not keep up, or a machine whose host took its time, says
        # nothing about the radio (the OBCs' writes bunch up whenever the rig falls behind)
        pytest.skip(f"the machine did not keep up in realtime: {machine}: {wrong[0]}")
    assert wrong == [], machine
    return s


@pytest.mark.slow
def test_30_uavs_in_lockstep_at_the_rate_that_fits_hold_their_formation(tmp_path):
    s = _scale_run(tmp_path, 30, ["--lockstep"], RUN_S[30], 1.65)
    assert s["link"]["totals"]["lost"]["collision"] == 0  # a frame each: nobody meets on air


@pytest.mark.slow
def test_50_uavs_in_lockstep_at_the_rate_that_fits_hold_their_formation(tmp_path):
    s = _scale_run(tmp_path, 50, ["--lockstep"], RUN_S[50], 1.0)
    assert s["link"]["totals"]["lost"]["collision"] == 0


@pytest.mark.slow
def test_30_uavs_in_realtime_at_the_rate_that_fits_hold_their_formation(tmp_path):
    _scale_run(tmp_path, 30, ["--realtime", "--speed", "2"], RUN_S[30], 1.65)


@pytest.mark.slow
def test_50_uavs_in_realtime_at_the_rate_that_fits_hold_their_formation(tmp_path):
    # half speed: fifty OBC processes on two cores answer on time (see swarm/runs/realtime.py)
    _scale_run(tmp_path, 50, ["--realtime", "--speed", "0.5"], RUN_S[50], 1.0)


@pytest.mark.parametrize("firmware, fits", [("802.15.4", 1.65), ("digimesh", 0.45)])
def test_swarm_run_warns_at_start_when_the_channel_cannot_carry_30_uavs(tmp_path, firmware,
                                                                       fits):
    path, _ = _scenario(tmp_path, 30, 2.0, 2.0, firmware)
    out = tmp_path / "run"
    r = swarm("run", str(path), "--out", str(out), "--quiet", "--no-plots", timeout=600)
    assert r.returncode == 0, r.stderr
    first = r.stderr.splitlines()[0]
    assert first.startswith("swarm run: warning: the radio channel cannot carry 30 UAVs at "
                            f"RAD_BCAST_HZ 2 ({firmware})")
    assert first.endswith(f"RAD_BCAST_HZ {fits:g} would fit")
    s = json.loads((out / "summary.json").read_text())
    assert s["radio_plan"]["fits"] is False and s["radio_plan"]["max_rate_hz"] == fits
    assert_no_process_left(out)
