"""The control-law interface: what a law is told each update, what it answers, what it declares.

A law is a pure object: :meth:`Law.update` takes one frozen :class:`LawInputs`, the parameter
values in force and the law's own state, and returns a :class:`LawOutput` and the next state.
It reads no clock, opens no file or socket and keeps nothing between calls except through the
state it returns, so the OBC core, ``swarm simulate``, the sweeps and ``swarm replay`` all fly
the same law object and get the same commands from the same inputs.

Conventions (``docs/laws.md``): the local frame is east/north metres around the OBC's home;
angles are counter-clockwise from east, rad (the paper's frame: :mod:`obc.pursuit`); a
bearing is counter-clockwise from the direction of motion (the ground course), [0, 2 pi).

The lateral command is a **course rate** ``course_rate_radps``, counter-clockwise positive: the
rate at which the ground course should turn. The kinematic airframe turns at it; the 6-DOF
autopilot flies it as the bank of a coordinated turn, ``tan(bank) = V_g chi_dot / (g cos(chi -
psi))`` (:func:`bank_for_course_rate`). A law may instead give ``bearing_rad``, a course error
``chi_c = chi + bearing`` for the autopilot's course loop (the paper's Sec. IV: the
virtual-leader bearing); the kinematic airframe then still flies ``course_rate_radps``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

from obc.params import ParamSpec

GRAVITY_MPS2 = 9.80665
PAYLOAD_MAX_VALUES = 15  # floats a law may broadcast per message (docs/wire.md, TUNNEL)


@dataclass(frozen=True, slots=True)
class OwnState:
    """The UAV's own navigation estimate at the update."""

    east_m: float
    north_m: float
    alt_m: float  # above home
    course_rad: float  # direction of the ground velocity, CCW from east
    ground_speed_mps: float
    course_rate_radps: float  # CCW positive
    heading_rad: float | None = None  # the nose, CCW from east, where the estimator has it
    airspeed_mps: float | None = None
    wind_en_mps: tuple[float, float] | None = None  # (east, north), where estimated


@dataclass(frozen=True, slots=True)
class TargetInfo:
    """The target as this UAV may know it: a bearing from the vision sensor, its range where
    the sensor ranges, or its position where the scenario gives it to the UAV."""

    bearing_rad: float | None = None  # from the course, turned to the update's time
    bearing_age_s: float | None = None  # how old the sighting is
    range_m: float | None = None
    east_m: float | None = None
    north_m: float | None = None

    @property
    def position(self) -> tuple[float, float] | None:
        if self.east_m is None or self.north_m is None:
            return None
        return self.east_m, self.north_m


@dataclass(frozen=True, slots=True)
class Neighbour:
    """Another UAV as heard on the radio: its last broadcast, extrapolated to the update."""

    sysid: int
    east_m: float
    north_m: float
    alt_m: float
    v_east_mps: float
    v_north_mps: float
    age_s: float  # since the state it broadcast
    payload: tuple[float, ...] | None = None  # the law's own broadcast, if it sent one
    payload_age_s: float | None = None


@dataclass(frozen=True, slots=True)
class LawInputs:
    time_s: float  # sim time of the update
    sysid: int  # this UAV (1..n_uavs)
    n_uavs: int
    own: OwnState
    target: TargetInfo
    neighbours: tuple[Neighbour, ...]  # every UAV heard, in sysid order

    def neighbour(self, sysid: int) -> Neighbour | None:
        for nb in self.neighbours:
            if nb.sysid == sysid:
                return nb
        return None


@dataclass(frozen=True, slots=True)
class LawOutput:
    mode: str  # one of wire.modes.CUSTOM_MODE (reported in HEARTBEAT.custom_mode)
    course_rate_radps: float  # the lateral command, CCW positive
    bearing_rad: float | None = None  # instead, a course error for the 6-DOF course loop
    airspeed_mps: float | None = None  # set points; None: the scenario's cruise values
    altitude_m: float | None = None  # above home
    payload: tuple[float, ...] | None = None  # broadcast to the neighbours with the own state
    telemetry: tuple[tuple[str, float], ...] = ()  # NAMED_VALUE_FLOAT to the ground stations


@dataclass(frozen=True, slots=True)
class Prediction:
    """The formation a law expects to settle into, for the summary's analytic column."""

    radius_m: float
    separations_deg: tuple[float, ...] | None = None  # phase from UAV i to i + 1, CCW


@dataclass(frozen=True, slots=True)
class BatchInputs:
    """What :meth:`Law.update_batch` is told: many runs of a swarm at the unicycle level, every
    array (runs, n) unless noted, ideal sensors (true positions, nothing late but payloads)."""

    time_s: float
    east_m: Any  # every UAV's position: its own and, for the others, what it hears
    north_m: Any
    course_rad: Any  # CCW from east
    ground_speed_mps: Any
    target_bearing_rad: Any  # from the course; NaN where the UAV does not see the target
    target_range_m: Any | None  # where the sensor ranges
    target_en_m: Any | None  # (runs, 2), where the scenario gives the UAVs the target
    payload: Any | None  # (runs, n, values): each UAV's last payload, NaN before its first
    payload_age_s: float  # how old those payloads are (one update period)


@dataclass(frozen=True, slots=True)
class LawContext:
    """Who the law flies for: fixed for a flight."""

    sysid: int
    n_uavs: int


class LawError(ValueError):
    """A law that cannot be loaded or is declared wrongly; the message says which and why."""


@runtime_checkable
class Law(Protocol):
    """What the OBC needs of a control law (``docs/laws.md`` is the guide)."""

    name: ClassVar[str]  # the name a scenario selects it by
    summary: ClassVar[str]  # one line for `swarm law list`
    params: ClassVar[tuple[ParamSpec, ...]]  # its OBC parameters, in param_index order
    rate_param: ClassVar[str]  # the one of its parameters that is its update rate, Hz
    needs_target_position: ClassVar[bool]  # the scenario must give the UAVs the target

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int] | None:
        """The UAVs whose broadcasts this law reads (None: all); the others are not decoded."""
        ...

    def initial_state(self, ctx: LawContext) -> Any:
        """The law's state before its first update."""
        ...

    def update(self, inputs: LawInputs, params: Mapping[str, float], state: Any
               ) -> tuple[LawOutput, Any]:
        """One update: the command and the next state."""
        ...

    def idle_telemetry(self, params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        """What the law's telemetry reads before its first update."""
        ...

    def broadcast_rate_hz(self, params: Mapping[str, float]) -> float | None:
        """How often the UAV broadcasts its state and payload (None: ``RAD_BCAST_HZ``)."""
        ...

    def predicted(self, n_uavs: int, params: Mapping[str, float] | list[Mapping[str, float]]
                  ) -> Prediction | None:
        """The formation the law settles into with these parameters, or None if it cannot say.
        A list holds each UAV's parameters."""
        ...

    # Optional, for sweeps: the same law over numpy arrays of many runs at once,
    #     update_batch(inputs: BatchInputs, params: {name: array (runs, n)}, state)
    #         -> (course rates (runs, n), payloads (runs, n, values) or None, state)
    # equal to update() of each UAV of each run (swarm.flight.laws flies it; without it, the
    # sweeps call update() UAV by UAV).


class LawBase:
    """Defaults for the optional parts of :class:`Law`; a law subclasses it and overrides."""

    needs_target_position: ClassVar[bool] = False

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int] | None:
        return None

    def initial_state(self, ctx: LawContext) -> Any:
        return None

    def idle_telemetry(self, params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        return ()

    def broadcast_rate_hz(self, params: Mapping[str, float]) -> float | None:
        return None

    def predicted(self, n_uavs: int, params: Mapping[str, float] | list[Mapping[str, float]]
                  ) -> Prediction | None:
        return None


def bank_for_course_rate(course_rate_radps: float, ground_speed_mps: float,
                         crab_rad: float = 0.0) -> float:
    """The bank (rad, positive = right wing down = a clockwise turn) of a level coordinated turn
    that turns the ground course at `course_rate_radps` (CCW positive): tan(bank) =
    -V_g chi_dot / (g cos(chi - psi)); `crab_rad` is chi - psi."""
    return math.atan(-ground_speed_mps * course_rate_radps / (GRAVITY_MPS2 * math.cos(crab_rad)))


def course_rate_for_bank(bank_rad: float, ground_speed_mps: float, crab_rad: float = 0.0
                         ) -> float:
    """The inverse of :func:`bank_for_course_rate` (CCW positive, rad/s)."""
    if ground_speed_mps <= 0.0:
        return 0.0
    return -math.tan(bank_rad) * GRAVITY_MPS2 * math.cos(crab_rad) / ground_speed_mps
