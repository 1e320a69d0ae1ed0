"""Paparazzi's distributed circular formation (DCF) as a law: Garcia de Marina, Sun, Bronz &
Hattenberger, "Circular formation control of fixed-wing UAVs with constant speeds" (IROS 2017,
arXiv 1703.07736), flown through the circle's guiding vector field (:mod:`obc.laws.gvf`).

Every UAV circles the target, whose position the scenario gives it (as Paparazzi's circle centre
is a flight-plan waypoint), and spaces itself from its neighbours by changing the radius it
tracks: at a constant speed a larger circle has a lower phase rate. With theta_i = atan2(north -
c_n, east - c_e) its phase about the centre c (CCW from east), each update

    e_ij = wrap(theta_i - theta_j - s sigma*_ij)     for every neighbour j with a fresh phase
    u_i  = -s k sum_j e_ij,     r_i = r + u_i        (r_i < 1 m: a 60 m circle, Paparazzi's
                                                      safe mode)
    omega_i = the GVF course rate for the circle of radius r_i about c, direction s

and the UAV broadcasts theta_i as its payload. ``s = +1`` travels clockwise, ``-1``
counter-clockwise (Paparazzi's GVF convention, default +1). At the equilibrium every UAV is on
the radius r, ``theta_i - theta_j = s sigma*_ij (mod 2 pi)`` on every link and all turn at
V / r: a positive sigma*_ij puts UAV i sigma*_ij behind UAV j in the direction of travel,
whichever that direction is. The offsets of a cycle of links must add up to whole turns. Near
it the phase errors decay as ``e_dot = -(k V / r^2) B^T B e`` (B the links' incidence matrix);
|u_i| never exceeds k m pi with m neighbours heard (the tracked radius stays in r +- k m pi
unless the safe mode cuts in).

The neighbour table is parameters, one slot per neighbour (``DCF_NEIk_ID``, 0 = empty, and
``DCF_NEIk_SIG``, sigma*_ij in deg), up to Paparazzi's DCF_MAX_NEIGHBORS = 4; a link is set at
both ends with opposite offsets. A neighbour's phase counts while its broadcast is at most
``DCF_TIMEOUT`` ms old. Modes:

``pursuit``      at least one fresh neighbour phase: the formation law as designed.
``target-only``  none: the plain GVF circle of radius r (every link lost: the UAV still flies a
                 bounded circle, the paper's confinement).
``hold``         no target position, or ground speed under 1 m/s (no ground course to steer):
                 keep the last course rate.

Where this differs from Paparazzi's ``modules/multi/dcf/dcf.c`` (``docs/model.md``):

- The whole error is wrapped, as in Paparazzi's centralized ``circularFormation.py``; the
  on-board code wraps only theta_i - theta_j and then subtracts s sigma*_ij, so with large
  offsets an error can exceed pi, its correction takes the long way round and |u_i| reaches
  k sum (pi + |sigma*_ij|).
- Phases travel as floats; Paparazzi stores them (and the offsets) as int16 tenths of a degree.
- The table is OBC parameters, not the DCF_REG_TABLE uplink; a sysid in two slots counts twice.
- The law runs at ``DCF_RATE_HZ`` (10 Hz); Paparazzi runs it and the GVF at its fixed-wing
  navigation rate (NAVIGATION_FREQUENCY, 4 Hz by default). It broadcasts in every mode, at
  1000 / ``DCF_BROADTIME`` Hz (Paparazzi only in AUTO2; its module XML names the period
  BROAD_TIME but ``dcf.c`` reads DCF_BROADTIME, the name kept here).
- The age of a phase is the radio's age of the neighbour's broadcast; Paparazzi's is the time
  since it received it.
- ``GVF_S`` is an integer in [-1, 1] because a parameter has a range, not a set of values: 0
  flies as +1, Paparazzi's default direction.
- The lateral command is the course rate; the 6-DOF autopilot turns it into a bank with the
  crab-angle factor (:func:`obc.laws.base.bank_for_course_rate`), where Paparazzi's GVF uses
  ``-atan(omega V_g / (g cos pitch))``.

:func:`batch_update` is the same law over arrays of runs x UAVs for the sweeps; both paths run
the one formula (:func:`command`) over :mod:`obc.laws.ops`, so the OBC's path stays plain
:mod:`math` and numpy is imported only by the batch path.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from obc.laws.base import BatchInputs, LawBase, LawContext, LawInputs, LawOutput, Prediction
from obc.laws.gvf import circle_course_rate
from obc.laws.ops import SCALAR, Ops, array_ops, wrap_pi
from obc.params import ParamSpec
from wire.modes import HOLD, PURSUIT, TARGET_ONLY

MAX_NEIGHBOURS = 4  # Paparazzi's DCF_MAX_NEIGHBORS
MIN_RADIUS_M = 1.0  # below this tracked radius, Paparazzi's safe mode ...
FALLBACK_RADIUS_M = 60.0  # ... flies this circle instead
MIN_GROUND_SPEED_MPS = 1.0  # slower: no usable ground course, hold
RADIUS_NAME = "DCF_R"  # NAMED_VALUE_FLOAT: the tracked radius r_i, m
ERROR_NAME = "DCF_ERR"  # NAMED_VALUE_FLOAT: sum_j e_ij, deg
_CONSISTENT_RAD = 1e-6  # a cycle of offsets closing to within this is consistent


def neighbour_id_param(slot: int) -> str:
    """The MAVLink name of table slot `slot`'s (1..:data:`MAX_NEIGHBOURS`) neighbour sysid."""
    return f"DCF_NEI{slot}_ID"


def neighbour_sigma_param(slot: int) -> str:
    """The MAVLink name of table slot `slot`'s desired angle sigma*_ij, deg."""
    return f"DCF_NEI{slot}_SIG"


SLOTS = range(1, MAX_NEIGHBOURS + 1)

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("DCF_GAIN_K", 10.0, "m/rad", 0.0, 200.0,
              "gain k: tracked radius change per rad of summed phase error (Paparazzi: 10)"),
    ParamSpec("DCF_RADIUS", 80.0, "m", 1.0, 2000.0,
              "radius r of the formation's circle about the target (Paparazzi: 80)"),
    ParamSpec("DCF_TIMEOUT", 1500.0, "ms", 0.0, 60000.0,
              "a neighbour's phase older than this is left out of the sum (Paparazzi: 1500)"),
    ParamSpec("DCF_BROADTIME", 200.0, "ms", 50.0, 10000.0,
              "period of the own phase's broadcast (Paparazzi: 200)"),
    ParamSpec("DCF_RATE_HZ", 10.0, "Hz", 0.1, 50.0,
              "update rate of the law (Paparazzi: its navigation rate, 4 Hz)"),
    ParamSpec("GVF_KE", 1.0, "", 0.0, 5.0,
              "GVF gain k_e: pull toward the circle (Paparazzi's GVF_ELLIPSE_KE: 1)"),
    ParamSpec("GVF_KN", 1.0, "1/s", 0.0, 5.0,
              "GVF gain k_n: course alignment with the field (Paparazzi's GVF_ELLIPSE_KN: 1)"),
    ParamSpec("GVF_S", 1.0, "", -1.0, 1.0,
              "direction of travel: 1 clockwise, -1 counter-clockwise (0 flies as 1)",
              integer=True),
    *(spec for slot in SLOTS for spec in (
        ParamSpec(neighbour_id_param(slot), 0.0, "", 0.0, 255.0,
                  f"sysid of neighbour {slot} whose phase this UAV reads (0 = none)",
                  integer=True),
        ParamSpec(neighbour_sigma_param(slot), 0.0, "deg", -360.0, 360.0,
                  f"desired angle sigma* to neighbour {slot}: theta_i - theta_j = s sigma*"))),
)


@dataclass(frozen=True, slots=True)
class Gains:
    """The law's parameters as the formula reads them (floats, or arrays of runs x UAVs)."""

    radius_m: Any
    gain_k: Any  # m/rad
    s: Any  # +1 clockwise, -1 counter-clockwise
    k_e: Any
    k_n: Any  # 1/s


@dataclass(frozen=True, slots=True)
class Held:
    """The last command and what it came from: what ``hold`` keeps flying and reporting."""

    course_rate_radps: float
    radius_m: float
    error_rad: float


Link = tuple[Any, Any, Any]  # (theta_j rad, used: bool, sigma*_ij rad)


def gains(ops: Ops, value: Callable[[str], Any]) -> Gains:
    """The formula's gains from the parameters.

    Parameters
    ----------
    ops
        :data:`~obc.laws.ops.SCALAR` or :func:`~obc.laws.ops.array_ops`.
    value
        The value (float or array) of a parameter, by its name.

    Returns
    -------
    The gains, with GVF_S made +1 or -1.
    """
    return Gains(value("DCF_RADIUS"), value("DCF_GAIN_K"),
                 ops.where(value("GVF_S") < 0, -1.0, 1.0), value("GVF_KE"), value("GVF_KN"))


def command(ops: Ops, dx_m: Any, dy_m: Any, course_rad: Any, ground_speed_mps: Any,
            links: Sequence[Link], g: Gains, held_course_rate_radps: Any
            ) -> tuple[Any, Any, Any, Any]:
    """One update of the law, for one UAV or element-wise for arrays of them.

    Parameters
    ----------
    ops
        :data:`~obc.laws.ops.SCALAR` or :func:`~obc.laws.ops.array_ops`.
    dx_m, dy_m
        Position relative to the circle's centre, east and north, m.
    course_rad
        Ground course, CCW from east, rad.
    ground_speed_mps
        Ground speed, m/s.
    links
        Per neighbour slot: its phase theta_j (rad), whether it is used (fresh), the desired
        angle sigma*_ij (rad).
    g
        The gains.
    held_course_rate_radps
        The last command, flown again below :data:`MIN_GROUND_SPEED_MPS`.

    Returns
    -------
    (course rate rad/s CCW positive, own phase theta_i rad, tracked radius r_i m, sum of the
    used phase errors rad).
    """
    theta = ops.atan2(dy_m, dx_m)
    error = 0.0
    for theta_j, used, sigma in links:
        error = error + ops.where(used, wrap_pi(ops, theta - theta_j - g.s * sigma), 0.0)
    radius = g.radius_m - g.s * g.gain_k * error
    radius = ops.where(radius < MIN_RADIUS_M, FALLBACK_RADIUS_M, radius)
    omega = circle_course_rate(ops, dx_m, dy_m, course_rad, ground_speed_mps, radius, g.s,
                               g.k_e, g.k_n)
    omega = ops.where(ground_speed_mps < MIN_GROUND_SPEED_MPS, held_course_rate_radps, omega)
    return omega, theta, radius, error


class DistributedCircularFormation(LawBase):
    name: ClassVar[str] = "dcf"
    summary: ClassVar[str] = ("Paparazzi's distributed circular formation: a GVF circle about "
                              "the target, its radius r + u set from the neighbours' phases")
    params: ClassVar[tuple[ParamSpec, ...]] = PARAMS
    rate_param: ClassVar[str] = "DCF_RATE_HZ"
    needs_target_position: ClassVar[bool] = True

    def listens_to(self, ctx: LawContext, params: Mapping[str, float]) -> frozenset[int]:
        return frozenset(ids for ids in _table_ids(params) if ids != ctx.sysid)

    def idle_telemetry(self, params: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
        return ((RADIUS_NAME, params["DCF_RADIUS"]), (ERROR_NAME, 0.0))

    def broadcast_rate_hz(self, params: Mapping[str, float]) -> float:
        return 1000.0 / params["DCF_BROADTIME"]

    def update(self, inputs: LawInputs, params: Mapping[str, float], state: Held | None
               ) -> tuple[LawOutput, Held]:
        held = state if state is not None else Held(0.0, params["DCF_RADIUS"], 0.0)
        centre = inputs.target.position
        if centre is None:
            return _output(HOLD, held, None), held
        own = inputs.own
        links = list(_fresh_links(inputs, params))
        omega, theta, radius, error = command(
            SCALAR, own.east_m - centre[0], own.north_m - centre[1], own.course_rad,
            own.ground_speed_mps, links, gains(SCALAR, params.__getitem__), held.course_rate_radps)
        if own.ground_speed_mps < MIN_GROUND_SPEED_MPS:
            mode = HOLD
        else:
            mode = PURSUIT if links else TARGET_ONLY
        held = Held(omega, radius, error)
        return _output(mode, held, (theta,)), held

    def update_batch(self, inputs: BatchInputs, params: Mapping[str, Any], state: Any
                     ) -> tuple[Any, Any, Any]:
        """:meth:`update` for every UAV of many runs (:func:`batch_update`); the payloads
        are the phases, the state the course rates held."""
        import numpy as np

        if inputs.target_en_m is None:
            raise ValueError("DCF needs the target's position (the scenario gives it)")
        phases = np.full(inputs.east_m.shape, np.nan) if inputs.payload is None \
            else inputs.payload[..., 0]
        phases = np.where(inputs.payload_age_s * 1e3 <= params["DCF_TIMEOUT"], phases, np.nan)
        omega, theta = batch_update(inputs.east_m, inputs.north_m, inputs.course_rad,
                                    inputs.ground_speed_mps, inputs.target_en_m, phases, params,
                                    0.0 if state is None else state)
        return omega, theta[..., None], omega

    def predicted(self, n_uavs: int, params: Mapping[str, float] | list[Mapping[str, float]]
                  ) -> Prediction | None:
        per_uav = list(params) if isinstance(params, list) else [params] * n_uavs
        radii = {p["DCF_RADIUS"] for p in per_uav}
        directions = {-1.0 if p["GVF_S"] < 0 else 1.0 for p in per_uav}
        if len(per_uav) != n_uavs or len(radii) != 1 or len(directions) != 1:
            return None  # no common circle: no rigid formation to predict
        (radius,), (s,) = radii, directions
        phases = _equilibrium_phases(per_uav, s)
        if phases is None:
            return None
        if n_uavs < 2 or len(phases) < n_uavs:
            return Prediction(radius)
        return Prediction(radius, tuple(
            math.degrees((phases[i % n_uavs + 1] - phases[i]) % (2.0 * math.pi))
            for i in range(1, n_uavs + 1)))


def batch_update(east_m: Any, north_m: Any, course_rad: Any, ground_speed_mps: Any,
                 centre_en_m: Any, phases_rad: Any, params: Mapping[str, Any],
                 held_course_rate_radps: Any = 0.0) -> tuple[Any, Any]:
    """The law for every UAV of many runs at once (the sweeps' path), equal to
    :meth:`DistributedCircularFormation.update` on each.

    Parameters
    ----------
    east_m, north_m
        Own positions, arrays (runs, n), m.
    course_rad
        Ground courses, CCW from east, (runs, n), rad.
    ground_speed_mps
        Ground speeds, (runs, n), m/s.
    centre_en_m
        The target's position in each run, (runs, 2), east and north, m.
    phases_rad
        Every UAV's phase from the previous update, (runs, n), rad: the payloads the
        neighbours read, all fresh; NaN for a UAV not heard yet.
    params
        Every parameter of :data:`PARAMS` by name, each broadcastable to (runs, n) (a number,
        a value per UAV of shape (n,), or one per UAV and run); the table is its
        ``DCF_NEIk_ID`` / ``DCF_NEIk_SIG`` slots (``table[..., k - 1]`` of a (runs, n, 4) one).
    held_course_rate_radps
        The last course rates, broadcastable to (runs, n), flown again below 1 m/s.

    Returns
    -------
    (course rates rad/s CCW positive, the new phases rad), both (runs, n).
    """
    import numpy as np

    ops = array_ops()
    east = np.asarray(east_m, dtype=float)
    n_uavs = east.shape[1]

    def value(name: str) -> Any:  # numpy's broadcasting does the rest (faster than views)
        return np.asarray(params[name], dtype=float)

    centre = np.asarray(centre_en_m, dtype=float)
    phases = np.asarray(phases_rad, dtype=float)
    own_ids = np.arange(1, n_uavs + 1)
    links = []
    for slot in SLOTS:
        ids = np.broadcast_to(np.rint(value(neighbour_id_param(slot))).astype(np.int64),
                              east.shape)
        theta_j = np.take_along_axis(phases, np.clip(ids - 1, 0, n_uavs - 1), axis=1)
        used = (ids >= 1) & (ids <= n_uavs) & (ids != own_ids) & np.isfinite(theta_j)
        if not used.any():
            continue  # an empty slot everywhere adds nothing: skip its trigonometry
        links.append((np.where(used, theta_j, 0.0), used,
                      np.radians(value(neighbour_sigma_param(slot)))))
    omega, theta, _, _ = command(
        ops, east - centre[:, 0:1], np.asarray(north_m, dtype=float) - centre[:, 1:2],
        np.asarray(course_rad, dtype=float), np.asarray(ground_speed_mps, dtype=float), links,
        gains(ops, value), np.asarray(held_course_rate_radps, dtype=float))
    return omega, theta


def ring_params(n_uavs: int, separations_deg: Sequence[float],
                base: Mapping[str, float] | None = None) -> list[dict[str, float]]:
    """Per-UAV parameters for a ring: UAV i linked to i - 1 and i + 1 so that the phase from
    UAV i to UAV i + 1 (CCW) settles at ``separations_deg[i - 1]`` (the convention of
    :class:`~obc.laws.base.Prediction`), whatever the direction GVF_S.

    Parameters
    ----------
    n_uavs
        Number of UAVs, at least 2 (two UAVs: one link).
    separations_deg
        n_uavs separations, deg, adding up to whole turns.
    base
        Other parameter values every UAV gets (GVF_S among them); the defaults otherwise.

    Returns
    -------
    One mapping of every parameter per UAV, UAV 1 first.
    """
    common = {spec.name: spec.default for spec in PARAMS} | dict(base or {})
    s = -1.0 if common["GVF_S"] < 0 else 1.0
    per_uav = []
    for i in range(1, n_uavs + 1):
        ahead, behind = i % n_uavs + 1, (i - 2) % n_uavs + 1
        # theta_i - theta_j = s sigma*_ij, and theta_(i+1) - theta_i = f_i
        links = {ahead: -separations_deg[i - 1] * s, behind: separations_deg[behind - 1] * s}
        p = dict(common)
        for slot, (j, sigma) in enumerate(sorted(links.items()), start=1):
            p[neighbour_id_param(slot)] = float(j)
            p[neighbour_sigma_param(slot)] = _wrap_deg(sigma)
        per_uav.append(p)
    return per_uav


def _wrap_deg(angle_deg: float) -> float:
    return (angle_deg + 180.0) % 360.0 - 180.0


def _table_ids(params: Mapping[str, float]) -> Iterator[int]:
    for slot in SLOTS:
        sysid = round(params[neighbour_id_param(slot)])
        if sysid != 0:
            yield sysid


def _fresh_links(inputs: LawInputs, params: Mapping[str, float]) -> Iterator[Link]:
    timeout_ms = params["DCF_TIMEOUT"]
    for slot in SLOTS:
        sysid = round(params[neighbour_id_param(slot)])
        if sysid == 0 or sysid == inputs.sysid:
            continue
        nb = inputs.neighbour(sysid)
        if nb is None or not nb.payload or nb.payload_age_s is None \
                or nb.payload_age_s * 1000.0 > timeout_ms or not math.isfinite(nb.payload[0]):
            continue
        yield nb.payload[0], True, math.radians(params[neighbour_sigma_param(slot)])


def _equilibrium_phases(per_uav: list[Mapping[str, float]], s: float
                        ) -> dict[int, float] | None:
    """Each UAV's phase at the equilibrium relative to UAV 1's (rad), for the UAVs linked to
    it; None if the offsets around a cycle of links do not close."""
    n = len(per_uav)
    edges: dict[int, list[tuple[int, float]]] = {i: [] for i in range(1, n + 1)}
    for i, p in enumerate(per_uav, start=1):
        for slot in SLOTS:
            j = round(p[neighbour_id_param(slot)])
            if 1 <= j <= n and j != i:
                offset = s * math.radians(p[neighbour_sigma_param(slot)])  # theta_i - theta_j
                edges[i].append((j, -offset))
                edges[j].append((i, offset))
    phases = {1: 0.0}
    todo = deque([1])
    while todo:
        i = todo.popleft()
        for j, step in edges[i]:
            theta_j = phases[i] + step
            if j not in phases:
                phases[j] = theta_j
                todo.append(j)
            elif abs(math.remainder(phases[j] - theta_j, 2.0 * math.pi)) > _CONSISTENT_RAD:
                return None
    return phases


def _output(mode: str, held: Held, payload: tuple[float, ...] | None) -> LawOutput:
    return LawOutput(mode, held.course_rate_radps, payload=payload,
                     telemetry=((RADIUS_NAME, held.radius_m),
                                (ERROR_NAME, math.degrees(held.error_rad))))
