"""The on-board computer's deterministic core: messages and sim time in, messages out.

No sockets, no clock, no randomness: the core's only notion of time is the ``time_usec`` of
the sim's HIL_SENSOR frames, so the same inputs in the same order always give the same
outputs. The process wrapper (:mod:`obc.process`), the tests and ``swarm replay`` all drive it
through three entry points, one per input channel:

* :meth:`ObcCore.on_sim`   a UDP datagram from the flight-dynamics process,
* :meth:`ObcCore.on_radio` bytes read from the XBee serial port,
* :meth:`ObcCore.on_gcs`   a UDP datagram from a ground station,

each returning the ``(channel, bytes)`` outputs to send, in order; :meth:`ObcCore.on_input`
routes an input by its journal channel to one of them. Events worth journaling
(parameter changes, mode changes, counted drops) are collected in :attr:`ObcCore.events`.

Each HIL_SENSOR frame: the estimator takes the IMU sample; the control law
(:mod:`obc.laws`, the scenario's ``control.law``; the paper's cyclic pursuit by default) runs
when due (its rate parameter, PUR_RATE_HZ for the paper's law, on a schedule of whole sim-time
periods); the airframe's flight control turns the latest command into actuator outputs
(HIL_ACTUATOR_CONTROLS, one answer per frame); and the scheduled traffic goes out: the
own-state broadcast on the radio (RAD_BCAST_HZ, or the law's own rate) with the law's payload
(:mod:`wire.lawpayload`), heartbeats (1 Hz) and telemetry to the ground stations (TEL_UDP_HZ on
UDP, TEL_RADIO_HZ on the radio). A law that raises is not the OBC's end: the UAV holds the last
command (mode ``hold``), the error is journaled as a ``law-error`` event and sent to the ground
stations as a STATUSTEXT, and the law is asked again at its next update.

Ground stations (UDP and radio alike) get the parameter protocol (:mod:`obc.mavparams`), a
COMMAND_ACK for any command (none is implemented) and a NAK for any MAVLink FTP request
(:mod:`obc.ftp`: there is no file service, and saying so lets a ground station fall back to the
parameter protocol at once). HEARTBEAT.custom_mode is the law's mode as :mod:`wire.modes`
numbers it (ArduPlane's numbers, which ground stations show by name). With a signing key
(MAVLink 2 signing, :mod:`obc.signing`) parameter writes and commands count only in packets
signed with it and newer than the last one of their stream; unsigned, wrongly signed, replayed
and stale ones are refused (PARAM_VALUE with the value in force, or COMMAND_ACK DENIED, and a
STATUSTEXT saying why with the running count), counted in :attr:`ObcCore.dropped` as
``sign-<reason>`` and journaled as ``sign-refused`` events. Parameter reads stay open without a
signature (a signed read must still verify): telemetry is no secret, it is broadcast in clear
on the radio. What the OBC sends is not signed: its timestamps would have to come from sim
time, which runs ahead of the ground station's clock faster than real time and would drag
pymavlink-based clients' own timestamps along; and 13 more bytes per packet would cost the
radio budget.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from link.node import MavlinkOverXBee, MavlinkPacket, TxStatus, XBeeStream
from obc import ftp
from obc.config import ObcConfig
from obc.estimator import GpsFix
from obc.flight import FlightControl
from obc.journal import Channel
from obc.kinematic import KinematicFlight
from obc.laws import registry
from obc.laws.base import LawContext, LawInputs, LawOutput, Neighbour, OwnState, TargetInfo
from obc.mavparams import ParamService
from obc.navigation import NavState
from obc.neighbours import Broadcast, NeighbourTable
from obc.paramdefs import new_table
from obc.pursuit import paper_to_compass, wrap_2pi
from obc.signing import AUTHENTICATED, UNSIGNED, SignatureCheck, is_signed
from wire import fastmav, geo, hil, lawpayload, modes
from wire.hil import mavlink

Output = tuple[Channel, bytes]

HEARTBEAT_PERIOD_US = 1_000_000
_GLOBAL_POSITION_INT_ID = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
_HEARTBEAT_ID = mavlink.MAVLINK_MSG_ID_HEARTBEAT
_TUNNEL_ID = mavlink.MAVLINK_MSG_ID_TUNNEL
_NEIGHBOUR_STATE_IDS = frozenset({_GLOBAL_POSITION_INT_ID, _TUNNEL_ID})
# What a ground station may ask of the OBC (anything else on the GCS channels is ignored).
GCS_REQUESTS = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET",
                          "COMMAND_LONG", "COMMAND_INT", "FILE_TRANSFER_PROTOCOL"}) | AUTHENTICATED
BASE_MODE = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
             | mavlink.MAV_MODE_FLAG_HIL_ENABLED | mavlink.MAV_MODE_FLAG_AUTO_ENABLED
             | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED)


class _Every:
    """A schedule on whole multiples of a period in sim microseconds, shifted by a phase.

    The phase (a fraction of the period) staggers the UAVs' radio traffic: in lockstep every
    OBC sees the same instants, and broadcasts started together would all collide on air. The
    drift (ppm) is the OBC's own clock against sim time.
    """

    def __init__(self, phase_frac: float = 0.0, drift_ppm: float = 0.0) -> None:
        self._phase = phase_frac
        self._scale = 1e6 * (1.0 + drift_ppm * 1e-6)  # us of sim time per second of own clock
        self._next_us = 0
        self._period_us = 0
        self._offset_us = 0

    def due(self, time_us: int, rate_hz: float) -> bool:
        if rate_hz <= 0:
            return False
        period = int(round(self._scale / rate_hz))
        if period != self._period_us:
            self._period_us = period
            self._offset_us = int(self._phase * period)
            # the first slot at or after now
            self._next_us = -((self._offset_us - time_us) // period) * period + self._offset_us
        if time_us >= self._next_us:
            self._next_us = ((time_us - self._offset_us) // period + 1) * period + self._offset_us
            return True
        return False


@dataclass(frozen=True, slots=True)
class Sighting:
    """The vision sensor's last report of the target."""

    time_s: float
    bearing_rad: float  # paper convention: CCW from the direction of motion, [0, 2 pi)
    course_at_sighting_rad: float  # own course when it was taken
    range_m: float | None


class ObcCore:
    flight: FlightControl  # the airframe's: kinematic (turn rate) or 6-DOF (autopilot)

    def __init__(self, config: ObcConfig, param_values: Mapping[str, float] | None = None,
                 signing_key: bytes | None = None) -> None:
        self.config = config
        self.law = registry.load(config.law)
        self._law_ctx = LawContext(config.sysid, config.n_uavs)
        self._law_state = self.law.initial_state(self._law_ctx)
        self._law_error: str | None = None
        self.params = new_table(config.model, config.param_defaults, param_values, config.law)
        # what the law reads: the Mapping its methods take, the table's values as they stand
        self._law_params = self.params.live()
        self._home = geo.GeoOrigin(config.home_lat_deg, config.home_lon_deg, config.home_alt_m)
        sysid = config.sysid
        self._sim_codec = hil.new_mavlink(sysid, hil.OBC_COMPID)
        self._gcs_codec = hil.new_mavlink(sysid, hil.OBC_COMPID)
        self._radio_codec = hil.new_mavlink(sysid, hil.OBC_COMPID)
        self._sim_parser = hil.new_mavlink(sysid, hil.OBC_COMPID)
        # Ground-station writes need a signature when the configuration says so or a key was
        # given; a required key that is missing refuses every write (fails closed). The check
        # starts at the OBC's start time (signing_epoch_us: us since 2015-01-01, from the
        # config, so replay is deterministic); it never reads a clock.
        self._signature_check: SignatureCheck | None = None
        if config.signing or signing_key is not None:
            self._signature_check = SignatureCheck(signing_key, config.signing_epoch_us // 10)
        self._sign_refused = 0
        # Only the broadcasts the law reads steer this UAV (the paper's law: UAV i + 1's): the
        # others' are checked, not decoded; of heartbeats only a ground station's matter (where
        # it listens on the radio), and UAVs are systems 1..MAX_UAVS.
        self._listening = self.law.listens_to(self._law_ctx, self._law_params)
        self.radio = MavlinkOverXBee(
            XBeeStream(config.radio_firmware, config.radio_api_mode), ignore=self._ignored)
        self._param_service = ParamService(self.params, sysid, hil.OBC_COMPID)
        if config.model == "sixdof":
            from obc.fixedwing import FixedWingFlight

            self.flight = FixedWingFlight(config, self.params, self._home)
        else:
            self.flight = KinematicFlight(self._home)
        self.neighbours = NeighbourTable()
        self.time_us = 0
        self.frames = 0
        self.command: LawOutput | None = None
        self.mode = modes.INIT
        self._sighting: Sighting | None = None
        self._target_en_m = None if config.target_east_m is None or config.target_north_m is None \
            else (config.target_east_m, config.target_north_m)
        slot = (sysid - 1) / config.n_uavs  # this UAV's share of each radio period
        self._law_due = _Every()
        self._bcast_due = _Every(slot, config.clock_drift_ppm)
        self._hb_due = _Every(slot, config.clock_drift_ppm)
        self._tel_udp_due = _Every()
        self._tel_radio_due = _Every()
        self._radio_heartbeat_owed = False
        self._gcs_radio_addr: int | None = None  # 64-bit address the GCS radio talks from
        self.events: list[dict[str, Any]] = []
        self.dropped: dict[str, int] = {}
        self._law_status_owed: str | None = None  # a law error the ground stations are owed

    # -- helpers -------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.time_us * 1e-6

    def _ignored(self, sysid: int, msgid: int) -> bool:
        if msgid in _NEIGHBOUR_STATE_IDS:
            return self._listening is not None and sysid not in self._listening
        return msgid == _HEARTBEAT_ID and 1 <= sysid <= hil.MAX_UAVS

    def _drop(self, why: str) -> None:
        self.dropped[why] = self.dropped.get(why, 0) + 1

    def _event(self, what: str, **fields: Any) -> None:
        self.events.append({"t": self.time_s, "event": what, **fields})

    def take_events(self) -> list[dict[str, Any]]:
        ev, self.events = self.events, []
        return ev

    def _to_local(self, lat_e7: int, lon_e7: int, alt_mm: int) -> tuple[float, float, float]:
        """(east_m, north_m, up_m above home) of a MAVLink position."""
        north, east, down = geo.geodetic_to_ned(self._home, lat_e7 * 1e-7, lon_e7 * 1e-7,
                                                alt_mm * 1e-3)
        return east, north, -down

    def on_input(self, channel: Channel, data: bytes) -> list[Output]:
        """One input by its journal channel: what the process and ``swarm replay`` both feed."""
        if channel == Channel.SIM:
            return self.on_sim(data)
        if channel == Channel.RADIO:
            return self.on_radio(data)
        if channel == Channel.GCS:
            return self.on_gcs(data)
        raise ValueError(f"journal channel {channel.name} carries no input")

    # -- sim channel ---------------------------------------------------------------------------
    def on_sim(self, datagram: bytes) -> list[Output]:
        out: list[Output] = []
        used = 0
        for pkt in fastmav.packets(datagram):
            used += len(pkt)
            mid = fastmav.message_id(pkt)
            if mid == fastmav.HIL_SENSOR.msgid:
                sensor = fastmav.unpack_hil_sensor(pkt)
                if sensor is None:
                    self._drop("sim-bad-packet")
                else:
                    out.extend(self._frame(sensor))
                continue
            if mid == hil.MSG_ID_NAMED_VALUE_INT:
                continue  # the wrapper's radio sync count
            try:
                msg = self._sim_parser.decode(bytearray(pkt))
            except mavlink.MAVError:
                self._drop("sim-bad-packet")
                continue
            kind = msg.get_type()
            if kind == "HIL_GPS":
                self._on_gps(msg)
            elif kind == "LANDING_TARGET":
                self._on_target(msg)
            else:
                self._drop("sim-unexpected-message")
        if used < len(datagram):
            self._drop("sim-garbage-bytes")
        return out

    def _on_gps(self, msg: mavlink.MAVLink_hil_gps_message) -> None:
        if msg.fix_type < 3:
            return
        # time_usec is the fix's time of validity; the flight code propagates it to now.
        self.flight.on_gps(GpsFix(msg.time_usec * 1e-6, msg.lat * 1e-7, msg.lon * 1e-7,
                                  msg.alt * 1e-3, msg.vn * 0.01, msg.ve * 0.01, msg.vd * 0.01))

    def _on_target(self, msg: mavlink.MAVLink_landing_target_message) -> None:
        course = self.flight.nav().course_rad
        # angle_x is clockwise from the nose; the paper's bearing is counter-clockwise and from
        # the direction of motion, which differs from the nose by the crab (sideslip, wind).
        bearing = wrap_2pi(-float(msg.angle_x) + self.flight.crab_rad())
        self._sighting = Sighting(msg.time_usec * 1e-6, bearing, course,
                                  float(msg.distance) if msg.distance > 0 else None)

    def _law_inputs(self, nav: NavState, t: float) -> LawInputs:
        crab = self.flight.crab_rad()
        airspeed = self.flight.airspeed_mps()
        own = OwnState(nav.east_m, nav.north_m, nav.alt_m, nav.course_rad, nav.ground_speed_mps,
                       nav.course_rate_radps, wrap_2pi(nav.course_rad + crab),
                       airspeed if airspeed > 0.0 else None)
        s = self._sighting
        bearing = age = range_m = None
        if s is not None:
            # The sighting is up to a vision period old: turn it by how far the UAV has turned
            # since.
            bearing = wrap_2pi(s.bearing_rad - (nav.course_rad - s.course_at_sighting_rad))
            age = t - s.time_s
            range_m = s.range_m
        tgt = self._target_en_m
        target = TargetInfo(bearing, age, range_m, None if tgt is None else tgt[0],
                            None if tgt is None else tgt[1])
        neighbours = []
        for b in self.neighbours.all():
            nb_age = t - b.stamp_s
            east, north = self.neighbours.extrapolated(b, nb_age)
            payload = self.neighbours.payload(b.sysid)
            neighbours.append(Neighbour(
                b.sysid, east, north, b.alt_m, b.v_east_mps, b.v_north_mps, nb_age,
                None if payload is None else payload[1],
                None if payload is None else t - payload[0]))
        return LawInputs(t, self.config.sysid, self.config.n_uavs, own, target,
                         tuple(neighbours))

    def _run_law(self, nav: NavState, t: float) -> None:
        inputs = self._law_inputs(nav, t)
        try:
            command, state = self.law.update(inputs, self._law_params, self._law_state)
            if command.mode not in modes.CUSTOM_MODE:
                raise ValueError(f"mode {command.mode!r} is not one of "
                                 f"{', '.join(modes.CUSTOM_MODE)}")
            if command.payload is not None and len(command.payload) > lawpayload.MAX_VALUES:
                raise ValueError(f"payload of {len(command.payload)} values (at most "
                                 f"{lawpayload.MAX_VALUES})")
        except Exception as exc:  # noqa: BLE001 - a user's law must not take the OBC down
            self._on_law_error(exc)
            last = self.command
            self.command = LawOutput(modes.HOLD, 0.0 if last is None else last.course_rate_radps,
                                     None if last is None else last.bearing_rad,
                                     telemetry=() if last is None else last.telemetry)
        else:
            self._law_state = state
            self._law_error = None
            self.command = command
        self._listening = self.law.listens_to(self._law_ctx, self._law_params)
        if self.command.mode != self.mode:
            self._event("mode", mode=self.command.mode, previous=self.mode)
            self.mode = self.command.mode

    def _on_law_error(self, exc: Exception) -> None:
        text = f"{type(exc).__name__}: {exc}"
        self._drop("law-error")
        if self._law_error is None:  # once when it starts failing, not at every update
            self._law_error = text
            self._event("law-error", law=self.config.law, error=text)
            self._law_status_owed = f"law {self.config.law} failed, holding: {text}"

    def _frame(self, sensor: fastmav.HilSensor) -> list[Output]:
        # The sim's clock is the one clock: if it jumps (a restarted sim), the core follows.
        self.time_us = int(sensor.time_usec)
        self.frames += 1
        t = self.time_s
        self.flight.on_imu(t, sensor)
        nav = self.flight.nav()
        if nav.have_fix and self._law_due.due(self.time_us, self.params[self.law.rate_param]):
            self._run_law(nav, t)
        controls = self.flight.controls(t, self.command)
        flags = hil.ACTUATOR_FLAG_LOCKSTEP if self.config.lockstep else 0
        out: list[Output] = [(Channel.SIM, fastmav.pack_actuators(
            self._sim_codec, self.time_us, controls, hil.ACTUATOR_MODE, flags))]
        out.extend(self._scheduled(nav))
        return out

    # -- scheduled traffic -----------------------------------------------------------------------
    def _own_position(self, nav: NavState) -> mavlink.MAVLink_global_position_int_message:
        lat, lon, alt = geo.ned_to_geodetic(self._home, nav.north_m, nav.east_m,
                                            -nav.alt_m)
        v_e = nav.ground_speed_mps * math.cos(nav.course_rad)
        v_n = nav.ground_speed_mps * math.sin(nav.course_rad)
        hdg = int(round(math.degrees(paper_to_compass(nav.course_rad)) * 100)) % 36000
        return mavlink.MAVLink_global_position_int_message(
            int(self.time_us // 1000) & 0xFFFFFFFF, int(round(lat * 1e7)),
            int(round(lon * 1e7)), int(round(alt * 1000)),
            int(round((alt - self.config.home_alt_m) * 1000)),
            int(round(v_n * 100)), int(round(v_e * 100)), 0, hdg)

    def _heartbeat(self) -> mavlink.MAVLink_heartbeat_message:
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, BASE_MODE,
            modes.CUSTOM_MODE[self.mode], mavlink.MAV_STATE_ACTIVE, 3)

    def _telemetry(self, nav: NavState) -> list[mavlink.MAVLink_message]:
        roll, pitch = self.flight.attitude()
        yaw = paper_to_compass(nav.course_rad)
        yaw = yaw - 2 * math.pi if yaw > math.pi else yaw
        heading = int(round(math.degrees(paper_to_compass(nav.course_rad)))) % 360
        named = self.law.idle_telemetry(self._law_params) if self.command is None \
            else self.command.telemetry
        stamp_ms = int(self.time_us // 1000) & 0xFFFFFFFF
        return [
            mavlink.MAVLink_attitude_message(int(self.time_us // 1000) & 0xFFFFFFFF, roll, pitch,
                                             yaw, 0.0, 0.0, -nav.course_rate_radps),
            mavlink.MAVLink_vfr_hud_message(self.flight.airspeed_mps(), nav.ground_speed_mps,
                                            heading, 0, nav.alt_m, 0.0),
            *(mavlink.MAVLink_named_value_float_message(stamp_ms, name.encode(), value)
              for name, value in named),
        ]

    def _scheduled(self, nav: NavState) -> list[Output]:
        out: list[Output] = []
        udp_msgs: list[mavlink.MAVLink_message] = []
        hb_due = self._hb_due.due(self.time_us, 1e6 / HEARTBEAT_PERIOD_US)
        if hb_due:
            udp_msgs.append(self._heartbeat())
        if nav.have_fix and self._tel_udp_due.due(self.time_us, self.params["TEL_UDP_HZ"]):
            udp_msgs.append(self._own_position(nav))
            udp_msgs.extend(self._telemetry(nav))
        if self._law_status_owed is not None:
            udp_msgs.extend(self._param_service.status_text(self._law_status_owed))
            self._law_status_owed = None
        if udp_msgs:
            out.append((Channel.GCS, b"".join(fastmav.pack(m, self._gcs_codec) for m in udp_msgs)))
        # Everything this UAV says on the radio goes out together, in its own slot of the
        # broadcast period, so that the UAVs' transmissions do not overlap on air.
        self._radio_heartbeat_owed |= hb_due
        bcast_hz = self.law.broadcast_rate_hz(self._law_params) or self.params["RAD_BCAST_HZ"]
        if self._bcast_due.due(self.time_us, bcast_hz):
            radio_msgs: list[mavlink.MAVLink_message] = []
            if self._radio_heartbeat_owed:
                radio_msgs.append(self._heartbeat())
                self._radio_heartbeat_owed = False
            if nav.have_fix:
                radio_msgs.append(self._own_position(nav))
                payload = None if self.command is None else self.command.payload
                if payload is not None:
                    radio_msgs.append(lawpayload.message(int(self.time_us // 1000), payload))
                if self._tel_radio_due.due(self.time_us, self.params["TEL_RADIO_HZ"]):
                    radio_msgs.extend(self._telemetry(nav)[:2])
            if radio_msgs:
                packets = b"".join(fastmav.pack(m, self._radio_codec) for m in radio_msgs)
                # Broadcasts are never acknowledged: frame id 0 asks for no transmit status.
                out.append((Channel.RADIO, self.radio.send(packets, None, want_status=False)))
        return out

    # -- radio channel -----------------------------------------------------------------------
    def on_radio(self, data: bytes) -> list[Output]:
        out: list[Output] = []
        before = dict(self.radio.errors)
        for ev in self.radio.feed(data):
            if isinstance(ev, MavlinkPacket):
                out.extend(self._on_radio_message(ev.message, ev.source64, ev.rssi_dbm))
            elif isinstance(ev, TxStatus) and not ev.ok:
                self._drop(f"radio-tx-{ev.description}")
        for why, count in self.radio.errors.items():
            if count != before.get(why, 0):
                self._drop(f"radio-{why}")
        for why, count in self.radio.stream.errors.items():
            self.dropped[f"radio-frame-{why}"] = count
        return out

    def _on_radio_message(self, msg: mavlink.MAVLink_message, source64: int | None,
                          rssi_dbm: float | None
                          ) -> list[Output]:
        kind = msg.get_type()
        src = msg.get_srcSystem()
        if kind == "GLOBAL_POSITION_INT" and src != self.config.sysid:
            east, north, alt = self._to_local(msg.lat, msg.lon, msg.alt)
            self.neighbours.update(Broadcast(src, msg.time_boot_ms * 1e-3, east, north, alt,
                                             msg.vy * 0.01,
                                             msg.vx * 0.01, self.time_s, rssi_dbm))
            return []
        if kind == "TUNNEL" and src != self.config.sysid:
            decoded = lawpayload.decode(msg)
            if decoded is None:
                self._drop("radio-bad-law-payload")
            else:
                self.neighbours.update_payload(src, *decoded)
            return []
        if kind == "HEARTBEAT" and msg.type == mavlink.MAV_TYPE_GCS:
            self._gcs_radio_addr = source64
            return []
        replies = self._handle_gcs_message(msg, "radio")
        if not replies:
            return []
        packets = b"".join(fastmav.pack(m, self._radio_codec) for m in replies)
        return [(Channel.RADIO, self.radio.send(packets, source64))]

    # -- ground-station channel ------------------------------------------------------------------
    def on_gcs(self, datagram: bytes) -> list[Output]:
        # A UDP datagram holds whole packets: a fresh parser for each, so the tail of a broken
        # datagram cannot swallow the packets of the next one.
        parser = hil.new_mavlink(self.config.sysid, hil.OBC_COMPID)
        try:
            msgs = parser.parse_buffer(datagram) or []
        except mavlink.MAVError:
            self._drop("gcs-bad-packet")
            return []
        replies: list[mavlink.MAVLink_message] = []
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self._drop("gcs-bad-packet")
                continue
            replies.extend(self._handle_gcs_message(msg, "udp"))
        if not replies:
            return []
        return [(Channel.GCS, b"".join(fastmav.pack(m, self._gcs_codec) for m in replies))]

    def _handle_gcs_message(self, msg: mavlink.MAVLink_message, via: str
                            ) -> list[mavlink.MAVLink_message]:
        kind = msg.get_type()
        if kind not in GCS_REQUESTS or not self._addressed_to_us(msg):
            return []
        if self._signature_check is not None:
            refused = self._signature_refusal(msg, kind)
            if refused is not None:
                return self._refuse_unauthenticated(msg, kind, refused, via)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            # No command is implemented; saying so stops a ground station's retries.
            return [mavlink.MAVLink_command_ack_message(
                msg.command, mavlink.MAV_RESULT_UNSUPPORTED, 0, 0, msg.get_srcSystem(),
                msg.get_srcComponent())]
        if kind == "FILE_TRANSFER_PROTOCOL":
            nak = ftp.reply(msg)
            return [] if nak is None else [nak]
        reply = self._param_service.handle(msg)
        if reply is None:
            return []
        if reply.change is not None:
            c = reply.change
            self._event("param", name=c.name, old=c.old, new=c.new, via=via)
        if reply.refused is not None:
            self._event("param-refused", reason=reply.refused, via=via)
        return reply.messages

    def _addressed_to_us(self, msg: mavlink.MAVLink_message) -> bool:
        system = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        return system in (0, self.config.sysid) and component in (0, hil.OBC_COMPID)

    def _signature_refusal(self, msg: mavlink.MAVLink_message, kind: str) -> str | None:
        """Why a packet must not be acted on under signing, or None.

        Signed packets are checked whatever they carry (a bad or replayed signature is never
        used); unsigned ones pass only when they read (parameter requests): telemetry is not
        secret, it is broadcast in clear on the radio anyway, and this lets QGroundControl or
        MAVProxy without the key watch and read parameters.
        """
        assert self._signature_check is not None
        packet = msg.get_msgbuf()
        if is_signed(packet):
            return self._signature_check.check(packet)
        return UNSIGNED if kind in AUTHENTICATED else None

    def _refuse_unauthenticated(self, msg: mavlink.MAVLink_message, kind: str, reason: str,
                                via: str) -> list[mavlink.MAVLink_message]:
        self._sign_refused += 1
        self._drop(f"sign-{reason}")
        self._event("sign-refused", reason=reason, message=kind, via=via,
                    source=f"{msg.get_srcSystem()}/{msg.get_srcComponent()}")
        text = f"{kind} refused: {reason} ({self._sign_refused})"
        if kind == "PARAM_SET":
            return self._param_service.refuse_set(msg, text)
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            return [mavlink.MAVLink_command_ack_message(
                msg.command, mavlink.MAV_RESULT_DENIED, 0, 0, msg.get_srcSystem(),
                msg.get_srcComponent()), *self._param_service.status_text(text)]
        return []  # a read with a bad signature, or a write we do not serve: dropped
