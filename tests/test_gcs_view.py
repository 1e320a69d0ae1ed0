"""The ground station's model of the swarm and its text screen, fed with OBC-made MAVLink."""

from __future__ import annotations

import math
import re

import pytest

from groundstation import view
from groundstation.swarmstate import Geometry, LinkLoad, SwarmState
from link.channel import RF_BITRATE_BPS
from obc import formation
from wire import fastmav, geo, modes
from wire.hil import OBC_COMPID, mavlink, new_mavlink

HOME = geo.GeoOrigin(47.397742, 8.545594, 488.0)
TARGET = (20.0, -10.0)


class Uav:
    """Makes the telemetry an OBC sends (same codec, so real sequence numbers)."""

    def __init__(self, sysid: int) -> None:
        self.codec = new_mavlink(sysid, OBC_COMPID)
        self.parser = new_mavlink(255, 190)

    def wire(self, msg: object) -> object:
        (out,) = self.parser.parse_buffer(fastmav.pack(msg, self.codec))
        return out

    def heartbeat(self, mode: int = modes.CUSTOM_MODE["pursuit"]) -> object:
        return self.wire(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 0, mode, 4, 3))

    def position(self, east: float, north: float, alt: float = 100.0) -> object:
        lat, lon, msl = geo.ned_to_geodetic(HOME, north, east, -alt)
        return self.wire(mavlink.MAVLink_global_position_int_message(
            0, round(lat * 1e7), round(lon * 1e7), round(msl * 1000), round(alt * 1000),
            0, 1500, 0, 9000))

    def param(self, name: str, value: float) -> object:
        return self.wire(mavlink.MAVLink_param_value_message(name.encode(), value, 9, 10, 0))


def circle_state(rho: list[float], k: float, speed: float, link: str = "udp",
                 rssi: float | None = None) -> tuple[SwarmState, formation.Equilibrium]:
    eq = formation.equilibrium(rho, 1, speed, k)
    state = SwarmState(Geometry(HOME, TARGET, speed), expected=len(rho))
    angle = 0.0
    for i, r in enumerate(rho, start=1):
        u = Uav(i)
        e = TARGET[0] + eq.radius_m * math.cos(angle)
        n = TARGET[1] + eq.radius_m * math.sin(angle)
        for msg in (u.heartbeat(), u.position(e, n), u.param("PUR_RHO", r),
                    u.param("PUR_K", k)):
            state.update(msg, link, 10.0, rssi)
        angle += eq.separations_rad[i - 1]
    return state, eq


def test_uavs_exist_from_heartbeats_only() -> None:
    state = SwarmState(Geometry(HOME, TARGET))
    u = Uav(2)
    state.update(u.position(0, 0), "udp", 1.0)
    assert state.uavs == {}  # telemetry before the heartbeat is not a vehicle yet
    state.update(u.heartbeat(), "udp", 2.0)
    gcs = new_mavlink(255, 190)
    parser = new_mavlink(1, 1)
    (hb,) = parser.parse_buffer(fastmav.pack(mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3), gcs))
    state.update(hb, "udp", 2.0)
    assert list(state.uavs) == [2]
    assert state.uavs[2].mode_name == "pursuit"


def test_positions_distances_and_separations_match_the_geometry() -> None:
    rho = [0.5, 0.5, 0.3, 0.5]
    state, eq = circle_state(rho, 0.2, 15.0)
    for u in state.sorted():
        assert state.distance_to_target_m(u) == pytest.approx(eq.radius_m, abs=0.05)
        assert state.separation_deg(u) == pytest.approx(eq.separations_deg[u.sysid - 1],
                                                        abs=0.05)
        assert state.neighbour_distance_m(u) == pytest.approx(eq.inter_agent_m[u.sysid - 1],
                                                              abs=0.05)
    predicted = state.predicted()
    assert predicted is not None and predicted.radius_m == pytest.approx(eq.radius_m)
    m = state.measured()
    assert m is not None and int(m.d) == 1


def test_loss_comes_from_sequence_gaps() -> None:
    state = SwarmState(Geometry(HOME, TARGET))
    u = Uav(1)
    state.update(u.heartbeat(), "radio", 0.0, -60.0)
    for i in range(40):
        msg = u.position(0, 0)
        if i % 4 != 3:  # every fourth packet is lost
            state.update(msg, "radio", 0.1 * i, -61.0)
    uav = state.uavs[1]
    q = uav.links["radio"]
    # 10 lost (positions 3, 7, ..., 39), but the last loss shows only with a later packet
    assert (q.received, q.lost) == (1 + 30, 9)
    assert uav.loss_fraction(4.0) == pytest.approx(q.lost / (q.lost + q.received))
    assert uav.rssi_dbm == -61.0


def test_link_load_counts_bytes_and_air_time() -> None:
    load = LinkLoad(air_overhead_bytes=33, bitrate_bps=RF_BITRATE_BPS, window_s=5.0)
    for i in range(50):  # 10 frames of 100 bytes per second for 5 s
        load.frame_on_air(i * 0.1, 100)
        load.serial_in(i * 0.1, 111)
    assert load.bytes_per_s(4.95) == pytest.approx(111 * 50 / 4.95, rel=1e-6)
    # 10 frames/s of (100 + 33) bytes at 250 kbps: 4.256 % of the channel
    assert load.occupancy(4.95) == pytest.approx(50 * 133 * 8 / 250e3 / 4.95, rel=1e-6)


def test_screen_shows_every_uav_row_the_picture_and_the_formation() -> None:
    rho = [0.5, 0.5, 0.3, 0.5]
    state, eq = circle_state(rho, 0.2, 15.0, link="radio", rssi=-55.0)
    lines = view.screen(state, 10.5, messages=["UAV 3: PUR_RHO = 0.3 confirmed"])
    text = "\n".join(lines)
    for i in range(1, 5):
        row = next(ln for ln in lines if re.match(rf"\s+{i}\s+pursuit\s", ln))
        cells = row.split()
        assert float(cells[7]) == pytest.approx(eq.radius_m, abs=0.1)  # tgt_m
        assert float(cells[8]) == pytest.approx(eq.separations_deg[i - 1], abs=0.1)
        assert float(cells[10]) == pytest.approx(rho[i - 1])  # rho
        assert cells[13] == "-55"  # rssi
        assert cells[-1] == "radio"
    picture = [ln for ln in lines if ln.startswith("|")]
    marks = "".join(picture)
    assert all(str(i) in marks for i in range(1, 5)) and "X" in marks and "." in marks
    assert f"predicted circle R = {eq.radius_m:.1f} m" in text
    predicted = next(ln for ln in lines if ln.startswith("predicted"))
    measured = next(ln for ln in lines if ln.startswith("measured"))
    assert [float(x) for x in predicted.split()[1:5]] == pytest.approx(eq.separations_deg,
                                                                        abs=0.01)
    assert [float(x) for x in measured.split()[1:5]] == pytest.approx(eq.separations_deg,
                                                                       abs=0.1)
    assert "UAV 3: PUR_RHO = 0.3 confirmed" in text


def test_screen_without_target_or_uavs_still_renders() -> None:
    state = SwarmState()
    lines = view.screen(state, 0.0)
    assert any("no UAV heard yet" in ln for ln in lines)
    u = Uav(1)
    state.update(u.heartbeat(), "udp", 0.0)
    state.update(u.position(5, 5), "udp", 0.0)
    lines = view.screen(state, 1.0)
    assert any(re.match(r"\s+1\s+pursuit", ln) for ln in lines)
