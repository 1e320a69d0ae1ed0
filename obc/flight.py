"""The seam between the OBC core and an airframe's flight control.

The core (:class:`obc.core.ObcCore`) feeds each HIL_SENSOR frame and GPS fix to one flight
control, reads back what it knows (navigation state, attitude, airspeed) and asks it for the
actuator outputs of the control law's command in force. Two stand behind it: the kinematic
airframe's (:class:`obc.kinematic.KinematicFlight`, the turn rate is the command) and the 6-DOF
airframe's (:class:`obc.fixedwing.FixedWingFlight`, estimator and autopilot). Each is a pure
object: time is an argument, nothing reads a clock.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from obc.estimator import GpsFix
from obc.laws.base import LawOutput
from obc.navigation import NavState
from wire.fastmav import HilSensor


@runtime_checkable
class FlightControl(Protocol):
    def on_imu(self, time_s: float, sensor: HilSensor) -> None:
        """Take one HIL_SENSOR frame (SI units as :mod:`wire.hil` sends them) at sim time s."""
        ...

    def on_gps(self, fix: GpsFix) -> None:
        """Take one GPS fix (``fix.t_s`` is its time of validity)."""
        ...

    def nav(self) -> NavState:
        """Position (m from home), course (rad, the paper's frame) and speeds now."""
        ...

    def crab_rad(self) -> float:
        """Course minus nose heading in rad: turns a bearing from the nose into one from the
        direction of motion."""
        ...

    def airspeed_mps(self) -> float:
        """Indicated airspeed in m/s, for telemetry."""
        ...

    def attitude(self) -> tuple[float, float]:
        """(roll, pitch) in rad, for telemetry."""
        ...

    def controls(self, time_s: float, command: LawOutput | None) -> list[float]:
        """The normalised actuator outputs (:mod:`wire.hil`'s channel map) of the control
        law's command in force at sim time s (None before the law's first update)."""
        ...
