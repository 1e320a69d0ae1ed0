"""What the flight-dynamics process and the on-board computers agree on, written once.

Both sides import this module; neither copies a number from it.

MAVLink 2, ``common`` dialect (pymavlink's generated ``dialects.v20.common``). Each UAV i
(1-based) is MAVLink system i, component 1 (MAV_COMP_ID_AUTOPILOT1); the simulator is system
:data:`SIM_SYSID`.

sim -> OBC (one UDP datagram per frame, to the OBC's HIL port):
  * HIL_SENSOR every IMU frame (accel m/s^2, gyro rad/s, mag gauss, abs/diff pressure hPa,
    pressure altitude m, temperature degC); ``time_usec`` is the sim clock.
  * HIL_GPS at the GPS rate (degE7, mm MSL, cm/s, cdeg, fix 3).
  * LANDING_TARGET at the vision rate when the target is visible to that UAV: ``angle_x`` is
    the target's bearing from the nose, positive to the right (clockwise), in (-pi, pi];
    ``angle_y`` its depression below the horizon; ``frame`` MAV_FRAME_BODY_FRD; ``distance`` is
    the range in m when the vision sensor measures range, else 0.
  * in lockstep, NAMED_VALUE_INT ``RADIO_RX`` before HIL_SENSOR whenever it changes: the
    cumulative number of bytes the radio network has written to this UAV's radio port. The
    OBC reads its radio until it has that many bytes before it processes the frame, so radio
    traffic lands on the same frame in every run.
OBC -> sim (one datagram per frame, in answer to each HIL_SENSOR):
  * HIL_ACTUATOR_CONTROLS, ``time_usec`` echoing the frame it answers, ``mode`` =
    MAV_MODE_FLAG_SAFETY_ARMED | MAV_MODE_FLAG_HIL_ENABLED, ``flags`` bit 0 = lockstep.
    Channel map: see :data:`CH_AILERON` ... ; the kinematic airframe reads only
    :data:`CH_TURN_RATE`, the commanded turn rate divided by :data:`TURN_RATE_FULL_SCALE_RADPS`
    (positive = counter-clockwise seen from above, the paper's omega).
  * in lockstep, NAMED_VALUE_INT ``RADIO_TX`` before it: the cumulative number of bytes the
    OBC has written to its radio, which the sim forwards to the radio network.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mavlink

SIM_SYSID = 250
# UAV i is system i, so one MAVLink network holds UAVs 1..249: 250 is the sim, ids are one byte
# and 255 is the ground stations' (MAVProxy's, QGroundControl's, ours).
MAX_UAVS = SIM_SYSID - 1
MODELS = ("unicycle", "sixdof")  # the airframe models the rig flies (a scenario's `model:`)
SIM_COMPID = mavlink.MAV_COMP_ID_SYSTEM_CONTROL
OBC_COMPID = mavlink.MAV_COMP_ID_AUTOPILOT1

# HIL_ACTUATOR_CONTROLS.controls[] channel map (normalised -1..1, throttle 0..1).
CH_AILERON = 0
CH_ELEVATOR = 1
CH_RUDDER = 2
CH_THROTTLE = 3
CH_TURN_RATE = 0  # kinematic airframe only
N_CONTROLS = 16
TURN_RATE_FULL_SCALE_RADPS = 4.0

ACTUATOR_MODE = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_HIL_ENABLED
ACTUATOR_FLAG_LOCKSTEP = 1

# HIL_SENSOR.fields_updated groups (MAVLink HIL_SENSOR_UPDATED_FLAGS).
FIELDS_ACCEL = 0b111
FIELDS_GYRO = 0b111000
FIELDS_MAG = 0b111000000
FIELDS_BARO = 0b1101000000000  # abs pressure, pressure altitude, temperature
FIELDS_DIFF_PRESS = 0b10000000000
FIELDS_ALL = FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO | FIELDS_DIFF_PRESS

# OBC -> ground station: NAMED_VALUE_FLOAT names (char[10] on the wire).
TELEMETRY_PHI_NAME = b"PUR_PHI"  # the virtual-leader bearing phi_i, deg
TELEMETRY_RHO_USED_NAME = b"RHO_USED"  # the rho the last pursuit update used (1 when blind)

RADIO_RX_NAME = b"RADIO_RX"
RADIO_TX_NAME = b"RADIO_TX"
MSG_ID_NAMED_VALUE_INT = mavlink.MAVLINK_MSG_ID_NAMED_VALUE_INT

# Default UDP ports (a scenario's `ports:` section or the command line changes them; from 20
# UAVs on, swarm.scenario.ports moves the sim, feed and HIL ports past the ground-station ports).
DEFAULT_HOST = "127.0.0.1"
DEFAULT_SIM_PORT = 14560  # the sim's one socket, every OBC answers there
DEFAULT_OBC_HIL_BASE = 14600  # UAV i listens for sim traffic on base + i
DEFAULT_OBC_GCS_BASE = 14540  # UAV i serves ground stations on base + i (as PX4 SITL does)
DEFAULT_LINK_FEED_PORT = 14590  # the radio network's position/clock feed

MAVLINK2_MAGIC = 0xFD


def new_mavlink(sysid: int, compid: int) -> Any:
    """A MAVLink 2 codec with no file behind it (pack with ``msg.pack(codec)``)."""
    codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    codec.robust_parsing = True
    return codec


def first_message_id(datagram: bytes) -> int | None:
    """The message id of a datagram's first MAVLink 2 packet, without decoding it."""
    if len(datagram) < 10 or datagram[0] != MAVLINK2_MAGIC:
        return None
    return datagram[7] | (datagram[8] << 8) | (datagram[9] << 16)


def first_packet_length(datagram: bytes) -> int:
    """Length in bytes of a datagram's first MAVLink 2 packet (header + payload + crc + sig)."""
    signed = len(datagram) > 2 and datagram[2] & 0x01
    return 10 + datagram[1] + 2 + (13 if signed else 0)
