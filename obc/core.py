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

Each HIL_SENSOR frame: the estimator takes the IMU sample; the pursuit law runs when due
(PUR_RATE_HZ, on a schedule of whole sim-time periods); the airframe's flight control turns the
latest command into actuator outputs (HIL_ACTUATOR_CONTROLS, one answer per frame); and the
scheduled traffic goes out: the own-state broadcast on the radio (RAD_BCAST_HZ), heartbeats
(1 Hz) and telemetry to the ground stations (TEL_UDP_HZ on UDP, TEL_RADIO_HZ on the radio).

Ground stations (UDP and radio alike) get the parameter protocol (:mod:`obc.mavparams`), a
COMMAND_ACK for any command (none is implemented) and a NAK for any MAVLink FTP request
(:mod:`obc.ftp`: there is no file service, and saying so lets a ground station fall back to the
parameter protocol at once). HEARTBEAT.custom_mode is the pursuit mode as :mod:`link.modes`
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
from typing import Any

from link import fastmav, geo, hil, modes
from link.hil import mavlink
from link.node import MavlinkOverXBee, MavlinkPacket, TxStatus, XBeeStream
from obc import ftp, guidance
from obc.config import ObcConfig
from obc.estimator import GpsFix
from obc.flight import FlightControl
from obc.guidance import Command, GuidanceParams, Sighting
from obc.journal import Channel
from obc.kinematic import KinematicFlight
from obc.mavparams import ParamService
from obc.navigation import NavState
from obc.neighbours import Broadcast, NeighbourTable
from obc.paramdefs import new_table
from obc.pursuit import paper_to_compass, wrap_2pi
from obc.signing import AUTHENTICATED, UNSIGNED, SignatureCheck, is_signed

Output = tuple[Channel, bytes]

HEARTBEAT_PERIOD_US = 1_000_000
_GLOBAL_POSITION_INT_ID = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
_HEARTBEAT_ID = mavlink.MAVLINK_MSG_ID_HEARTBEAT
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


class ObcCore:
    flight: FlightControl  # the airframe's: kinematic (turn rate) or 6-DOF (autopilot)

    def __init__(self, config: ObcConfig, param_values: Mapping[str, float] | None = None,
                 signing_key: bytes | None = None) -> None:
        self.config = config
        self.params = new_table(config.model, config.param_defaults, param_values)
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
        # Only the neighbour's broadcasts steer this UAV: the others' are checked, not decoded;
        # of heartbeats only a ground station's matter (where it listens on the radio), and
        # UAVs are systems 1..MAX_UAVS.
        neighbour = config.neighbour_sysid
        self.radio = MavlinkOverXBee(
            XBeeStream(config.radio_firmware, config.radio_api_mode),
            ignore=lambda sysid, msgid: (msgid == _GLOBAL_POSITION_INT_ID and sysid != neighbour)
            or (msgid == _HEARTBEAT_ID and 1 <= sysid <= hil.MAX_UAVS))
        self._param_service = ParamService(self.params, sysid, hil.OBC_COMPID)
        if config.model == "sixdof":
            from obc.fixedwing import FixedWingFlight

            self.flight = FixedWingFlight(config, self.params, self._home)
        else:
            self.flight = KinematicFlight(self._home)
        self.neighbours = NeighbourTable()
        self.time_us = 0
        self.frames = 0
        self.command: Command | None = None
        self.mode = modes.INIT
        self._sighting: Sighting | None = None
        slot = (sysid - 1) / config.n_uavs  # this UAV's share of each radio period
        self._pursuit_due = _Every()
        self._bcast_due = _Every(slot, config.clock_drift_ppm)
        self._hb_due = _Every(slot, config.clock_drift_ppm)
        self._tel_udp_due = _Every()
        self._tel_radio_due = _Every()
        self._radio_heartbeat_owed = False
        self._gcs_radio_addr: int | None = None  # 64-bit address the GCS radio talks from
        self.events: list[dict[str, Any]] = []
        self.dropped: dict[str, int] = {}

    # -- helpers -------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.time_us * 1e-6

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

    def _guidance_params(self) -> GuidanceParams:
        p = self.params
        return GuidanceParams(
            rho=p["PUR_RHO"], k=p["PUR_K"],
            omega_max_radps=p["PUR_OMEGA_MAX"] or None,
            near_m=p["PUR_NEAR_M"] or None,
            target_timeout_s=p["PUR_TGT_TMO"])

    def _frame(self, sensor: fastmav.HilSensor) -> list[Output]:
        # The sim's clock is the one clock: if it jumps (a restarted sim), the core follows.
        self.time_us = int(sensor.time_usec)
        self.frames += 1
        t = self.time_s
        self.flight.on_imu(t, sensor)
        nav = self.flight.nav()
        if nav.have_fix and self._pursuit_due.due(self.time_us, self.params["PUR_RATE_HZ"]):
            nbr = self.neighbours.estimate(self.config.neighbour_sysid, t,
                                           self.params["PUR_NBR_TMO"])
            self.command = guidance.update(nav, self._sighting, nbr, self._guidance_params(),
                                           self.command)
            if self.command.mode != self.mode:
                self._event("mode", mode=self.command.mode, previous=self.mode)
                self.mode = self.command.mode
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
        cmd = self.command
        return [
            mavlink.MAVLink_attitude_message(int(self.time_us // 1000) & 0xFFFFFFFF, roll, pitch,
                                             yaw, 0.0, 0.0, -nav.course_rate_radps),
            mavlink.MAVLink_vfr_hud_message(self.flight.airspeed_mps(), nav.ground_speed_mps,
                                            heading, 0, nav.alt_m, 0.0),
            mavlink.MAVLink_named_value_float_message(
                int(self.time_us // 1000) & 0xFFFFFFFF, hil.TELEMETRY_PHI_NAME,
                math.degrees(cmd.phi_rad) if cmd else 0.0),
            mavlink.MAVLink_named_value_float_message(
                int(self.time_us // 1000) & 0xFFFFFFFF, hil.TELEMETRY_RHO_USED_NAME,
                cmd.rho_used if cmd else self.params["PUR_RHO"]),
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
        if udp_msgs:
            out.append((Channel.GCS, b"".join(fastmav.pack(m, self._gcs_codec) for m in udp_msgs)))
        # Everything this UAV says on the radio goes out together, in its own slot of the
        # broadcast period, so that the UAVs' transmissions do not overlap on air.
        self._radio_heartbeat_owed |= hb_due
        if self._bcast_due.due(self.time_us, self.params["RAD_BCAST_HZ"]):
            radio_msgs: list[mavlink.MAVLink_message] = []
            if self._radio_heartbeat_owed:
                radio_msgs.append(self._heartbeat())
                self._radio_heartbeat_owed = False
            if nav.have_fix:
                radio_msgs.append(self._own_position(nav))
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
