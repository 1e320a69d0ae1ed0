"""Lockstep frames that overtook one another on the way to an OBC are put back in the sim's order
(obc/frameorder.py), and an OBC fed the swapped frames answers exactly as one fed them in order.

The frames are the sim's real datagrams: RADIO_RX count, GPS and HIL_SENSOR packed by the sim's
own code. The last test drives two OBC cores (one through FrameOrder with every second pair of
frames swapped, one in order) and compares every output byte.
"""

from __future__ import annotations

import pytest

from obc.config import ObcConfig, ObcProcessConfig
from obc.core import ObcCore
from obc.frameorder import WAIT_S, FrameOrder, frame_time_us
from obc.journal import Channel
from wire import fastmav, hil

PERIOD_US = 20_000  # the sim's 50 Hz IMU frames


def frame(t_us: int, extra: bytes = b"") -> bytes:
    """A sim datagram of frame time `t_us`: HIL_SENSOR last, as the sim sends it."""
    codec = hil.new_mavlink(hil.SIM_SYSID, 1)
    sensor = hil.mavlink.MAVLink_hil_sensor_message(
        t_us, 0.0, 0.0, -9.80665, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4, 1001.0, 0.1, 110.0, 20.0,
        0x1FFF, 0)
    return extra + sensor.pack(codec)


def times(datagrams: list[bytes]) -> list[int | None]:
    return [frame_time_us(d) for d in datagrams]


def test_the_frame_time_is_the_hil_sensor_s_and_other_datagrams_have_none() -> None:
    codec = hil.new_mavlink(hil.SIM_SYSID, 1)
    named = fastmav.pack_named_int(codec, 40, hil.RADIO_RX_NAME, 123)
    assert frame_time_us(frame(40_000, named)) == 40_000
    assert frame_time_us(named) is None
    assert frame_time_us(b"\x00garbage") is None


def test_in_order_frames_go_on_at_once() -> None:
    order = FrameOrder(PERIOD_US)
    for k in range(10):
        assert times(order.on_datagram(frame(k * PERIOD_US), now_s=k * 0.01)) == [k * PERIOD_US]
        assert order.held is None and order.deadline_s is None
    assert order.reordered == 0 and order.released_alone == 0


def test_a_frame_ahead_of_the_one_due_waits_for_it_then_both_go_in_order() -> None:
    order = FrameOrder(PERIOD_US)
    assert times(order.on_datagram(frame(0), 0.0)) == [0]
    assert order.on_datagram(frame(2 * PERIOD_US), 0.010) == []  # frame 2 overtook frame 1
    assert order.deadline_s == pytest.approx(0.010 + WAIT_S)
    assert order.on_time(0.010 + WAIT_S / 2) == []
    assert times(order.on_datagram(frame(PERIOD_US), 0.012)) == [PERIOD_US, 2 * PERIOD_US]
    assert order.reordered == 1 and order.held is None
    assert times(order.on_datagram(frame(3 * PERIOD_US), 0.02)) == [3 * PERIOD_US]


def test_the_first_two_frames_of_a_run_swapped() -> None:
    order = FrameOrder(PERIOD_US)
    assert order.on_datagram(frame(PERIOD_US), 0.0) == []
    assert times(order.on_datagram(frame(0), 0.001)) == [0, PERIOD_US]


def test_a_held_frame_whose_predecessor_was_lost_goes_on_alone_after_the_wait() -> None:
    order = FrameOrder(PERIOD_US, expected_us=5 * PERIOD_US)
    assert order.on_datagram(frame(6 * PERIOD_US), 1.0) == []
    assert order.on_time(1.0 + WAIT_S - 1e-6) == []
    assert times(order.on_time(1.0 + WAIT_S)) == [6 * PERIOD_US]
    assert order.released_alone == 1 and order.deadline_s is None
    assert times(order.on_datagram(frame(7 * PERIOD_US), 1.6)) == [7 * PERIOD_US]
    # the lost frame, arriving after all: taken as it comes (the core follows the sim's clock)
    assert times(order.on_datagram(frame(5 * PERIOD_US), 1.7)) == [5 * PERIOD_US]


def test_anything_else_while_a_frame_is_held_sends_both_on_in_sim_time_order() -> None:
    order = FrameOrder(PERIOD_US, expected_us=10 * PERIOD_US)
    assert order.on_datagram(frame(11 * PERIOD_US), 0.0) == []
    got = order.on_datagram(b"\x00not mavlink", 0.001)
    assert times(got) == [11 * PERIOD_US, None]
    assert order.on_datagram(frame(13 * PERIOD_US), 0.002) == []
    # a restarted sim: its clock starts again at 0, ahead of nothing that is held
    assert times(order.on_datagram(frame(0), 0.003)) == [0, 13 * PERIOD_US]
    assert order.expected_us == 14 * PERIOD_US


def test_a_frame_far_ahead_or_behind_is_not_held() -> None:
    order = FrameOrder(PERIOD_US, expected_us=10 * PERIOD_US)
    assert times(order.on_datagram(frame(15 * PERIOD_US), 0.0)) == [15 * PERIOD_US]
    assert times(order.on_datagram(frame(3 * PERIOD_US), 0.0)) == [3 * PERIOD_US]
    assert order.expected_us == 4 * PERIOD_US


def test_the_period_must_be_positive() -> None:
    with pytest.raises(ValueError, match="period_us"):
        FrameOrder(0)


def test_a_bad_period_in_an_obc_configuration_is_named() -> None:
    from wire.configfile import ConfigFileError

    good = ObcProcessConfig(ObcConfig(1, 3, lockstep=True), _endpoints(), lockstep_frame_us=20)
    data = {"config": good.config.to_dict(), "endpoints": {
        "sim": ["127.0.0.1", 9], "hil_bind": ["127.0.0.1", 10], "gcs_bind": ["127.0.0.1", 11]},
        "lockstep_frame_us": -5}
    with pytest.raises(ConfigFileError, match=r"lockstep_frame_us: -5 .*\[1, inf\] us, or null"):
        ObcProcessConfig.from_dict(data, "obc-1.json")


def _endpoints():  # type: ignore[no-untyped-def]
    from obc.config import ObcEndpoints

    return ObcEndpoints(sim=("127.0.0.1", 9), hil_bind=("127.0.0.1", 10),
                        gcs_bind=("127.0.0.1", 11))


def test_an_obc_fed_swapped_frames_through_frameorder_answers_as_one_fed_them_in_order() -> None:
    config = ObcConfig(1, 3, lockstep=True)
    in_order, reordered = ObcCore(config), ObcCore(config)
    frames = [frame(k * PERIOD_US) for k in range(200)]
    arrivals = list(frames)
    for k in range(1, 199, 4):  # frame k+1 overtakes frame k, every fourth pair
        arrivals[k], arrivals[k + 1] = arrivals[k + 1], arrivals[k]
    expected = [out for f in frames for out in in_order.on_input(Channel.SIM, f)]
    order = FrameOrder(PERIOD_US)
    got = [out for i, f in enumerate(arrivals) for d in order.on_datagram(f, i * 0.001)
           for out in reordered.on_input(Channel.SIM, d)]
    assert order.reordered == 50 and order.released_alone == 0
    assert len(expected) > 200 and got == expected
    # and without it the answers differ: the swapped frames go backwards in time
    raw = ObcCore(config)
    assert [out for f in arrivals for out in raw.on_input(Channel.SIM, f)] != expected
