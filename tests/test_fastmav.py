"""fastmav against pymavlink: the same bytes out, the same values back, corrupt packets refused."""

import pytest

from wire import fastmav
from wire.hil import mavlink


def _codecs():
    return mavlink.MAVLink(None, srcSystem=3, srcComponent=1), \
        mavlink.MAVLink(None, srcSystem=3, srcComponent=1)


def test_named_value_int_is_byte_identical_and_round_trips():
    ours, theirs = _codecs()
    for value in (0, 1, 123456, -5, 2**31 - 1, -(2**31)):
        packet = fastmav.pack_named_int(ours, 98765, b"RADIO_RX", value)
        assert packet == mavlink.MAVLink_named_value_int_message(98765, b"RADIO_RX",
                                                                 value).pack(theirs)
        theirs.seq = (theirs.seq + 1) & 0xFF
        assert fastmav.unpack_named_int(packet) == (b"RADIO_RX", value)
        msg = mavlink.MAVLink(None).decode(bytearray(packet))
        assert (msg.name, msg.value) == ("RADIO_RX", value)


def test_actuators_and_sensor_are_byte_identical():
    ours, theirs = _codecs()
    controls = [0.1 * k - 0.5 for k in range(16)]
    packet = fastmav.pack_actuators(ours, 1_000_000, controls, 1, 1)
    assert packet == mavlink.MAVLink_hil_actuator_controls_message(
        1_000_000, controls, 1, 1).pack(theirs)
    t, flags, got = fastmav.unpack_actuators(packet)
    assert (t, flags) == (1_000_000, 1) and got == pytest.approx(controls, abs=1e-6)
    theirs.seq = (theirs.seq + 1) & 0xFF
    values = (20_000, 0.1, -0.2, -9.8, 0.01, 0.02, 0.03, 0.2, 0.0, 0.4, 1000.0, 1.2, 100.0,
              15.0, 0x1FFF, 0)
    packet = fastmav.pack_hil_sensor(ours, *values)
    assert packet == mavlink.MAVLink_hil_sensor_message(*values).pack(theirs)
    assert fastmav.unpack_hil_sensor(packet).time_usec == 20_000


@pytest.mark.parametrize("at", [1, 5, 9, 12, -2, -1])
def test_a_changed_byte_is_refused(at):
    ours, _ = _codecs()
    packet = bytearray(fastmav.pack_named_int(ours, 1, b"RADIO_TX", 777))
    packet[at] ^= 0x40
    assert fastmav.unpack_named_int(bytes(packet)) is None
