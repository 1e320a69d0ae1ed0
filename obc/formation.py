"""Formation theory of the pursuit law: the equilibrium, its inverse, and its measurement.

Everything here is the paper's Sec. III (Daingade et al., ICC 2015, Theorem 1, eqs. 20-29) for
n agents with one speed V and one gain k:

    1/rho_eq = sum_j 1/rho_j                                             (eq. 25)
    f_i      = ((2 pi d - n pi) rho_eq + pi rho_i) / rho_i                (eq. 26)
    phi_eq   = (1 - n rho_eq) pi / 2 + rho_eq pi d                        (eq. 27)
    R        = V / (k phi_eq)                                             (eq. 28a)

f_i is the angular separation, seen from the target, from agent i to agent i+1 (counter-
clockwise, the direction the agents circle), and d (1..n-1) the number of times the polygon
winds around the target (sum f_i = 2 pi d). The inverse, rho_i = pi (2d - n) rho_eq /
(f_i - pi), reshapes the formation: R depends on the gains only through rho_eq, so keeping
rho_eq (and k) keeps the radius.

The reports, the ground station and the tests use this module; nothing else re-derives it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

TWO_PI = 2.0 * math.pi
_SUM_TOL_RAD = 1e-3  # 0.057 deg: admits separations rounded to 0.01 deg, as in Table I


class FormationError(ValueError):
    """A formation request that no choice of gains can satisfy; the message says why."""


def rho_eq(rho: Sequence[float]) -> float:
    """Eq. (25): the harmonic combination of the pursuit gains.

    Parameters
    ----------
    rho
        The agents' pursuit gains, each in (0, 1].

    Returns
    -------
    rho_eq = 1 / sum(1 / rho_i) (dimensionless).
    """
    return 1.0 / sum(1.0 / r for r in rho)


def phi_eq(rho_equiv: float, n: int, d: int) -> float:
    """Eq. (27): the virtual-leader bearing at equilibrium.

    Parameters
    ----------
    rho_equiv
        rho_eq of the gains (eq. 25).
    n
        Number of agents.
    d
        Winding number, 1..n-1.

    Returns
    -------
    phi_eq, rad.
    """
    return (1.0 - n * rho_equiv) * math.pi / 2.0 + rho_equiv * math.pi * d


@dataclass(frozen=True)
class Equilibrium:
    """The steady formation the paper predicts."""

    d: int
    rho_eq: float
    separations_rad: tuple[float, ...]  # f_i, agent i -> agent i+1
    phi_eq_rad: float
    radius_m: float
    inter_agent_m: tuple[float, ...]  # chord from agent i to agent i+1
    angular_rate_radps: float  # the polygon's rotation rate, V / R

    @property
    def feasible(self) -> bool:
        """True when every separation lies in (0, 2 pi) and the radius is positive."""
        return self.radius_m > 0 and all(0.0 < f < TWO_PI for f in self.separations_rad)

    @property
    def separations_deg(self) -> list[float]:
        return [math.degrees(f) for f in self.separations_rad]


def equilibrium(rho: Sequence[float], d: int, speed_mps: float, k: float) -> Equilibrium:
    """The equilibrium of Theorem 1 for winding number `d`.

    Parameters
    ----------
    rho
        Pursuit gains, one per agent, each in (0, 1].
    d
        Winding number, 1..n-1.
    speed_mps
        The agents' common speed V, m/s.
    k
        Controller gain, 1/s.

    Returns
    -------
    Equilibrium
        Separations (rad), phi_eq (rad), radius (m), chords (m) and rotation rate (rad/s);
        its ``feasible`` says whether the formation exists.

    Raises
    ------
    FormationError
        Fewer than 2 agents, `d` out of range or a gain outside (0, 1].
    """
    n = len(rho)
    if n < 2:
        raise FormationError(f"need at least 2 agents, got {n}")
    if not 1 <= d <= n - 1:
        raise FormationError(f"winding number d = {d} outside 1..{n - 1} for {n} agents")
    for i, r in enumerate(rho, start=1):
        if not 0.0 < r <= 1.0:
            raise FormationError(f"rho_{i} = {r} outside (0, 1]")
    req = rho_eq(rho)
    seps = tuple(((TWO_PI * d - n * math.pi) * req + math.pi * r) / r for r in rho)
    phi = phi_eq(req, n, d)
    radius = speed_mps / (k * phi) if phi > 0 else math.inf
    chords = tuple(2.0 * radius * abs(math.sin(f / 2.0)) for f in seps)
    return Equilibrium(d, req, seps, phi, radius, chords, speed_mps / radius)


def feasible_windings(rho: Sequence[float]) -> list[int]:
    """The winding numbers whose equilibrium exists for these gains.

    Parameters
    ----------
    rho
        Pursuit gains, one per agent, each in (0, 1].

    Returns
    -------
    The feasible d in 1..n-1, ascending (feasibility depends on the gains only).
    """
    n = len(rho)
    return [d for d in range(1, n) if equilibrium(rho, d, 1.0, 1.0).feasible]


@dataclass(frozen=True)
class Design:
    """Gains that realise a requested formation."""

    rho: tuple[float, ...]
    k: float
    d: int
    rho_eq: float
    radius_m: float
    speed_mps: float

    def as_dict(self) -> dict[str, object]:
        """The design as JSON-ready numbers (``swarm design --json``).

        Returns
        -------
        rho (list), k (1/s), d, radius_m (m), rho_eq and speed_mps (m/s).
        """
        return {"rho": list(self.rho), "k": self.k, "d": self.d, "radius_m": self.radius_m,
                "rho_eq": self.rho_eq, "speed_mps": self.speed_mps}


def winding_of(separations_rad: Sequence[float]) -> int:
    """d for a list of separations that must add up to a whole number of turns.

    Parameters
    ----------
    separations_rad
        Angular separations f_i seen from the target, rad.

    Returns
    -------
    The winding number d = sum(f_i) / 2 pi (>= 1).

    Raises
    ------
    FormationError
        The sum is not a positive multiple of 2 pi (within 1e-3 rad).
    """
    total = float(sum(separations_rad))
    d = round(total / TWO_PI)
    if d < 1 or abs(total - d * TWO_PI) > _SUM_TOL_RAD:
        raise FormationError(
            f"separations sum to {math.degrees(total):.4f} deg, which is not a positive "
            "multiple of 360 deg")
    return d


def max_rho_eq(separations_rad: Sequence[float]) -> float:
    """The largest rho_eq for which every rho_i stays <= 1 (checks the sign rules too).

    Parameters
    ----------
    separations_rad
        Requested separations f_i, rad, each in (0, 2 pi).

    Returns
    -------
    The bound on rho_eq (dimensionless).

    Raises
    ------
    FormationError
        No gains give these separations (and the message says which rule they break).
    """
    n = len(separations_rad)
    if n < 2:
        raise FormationError(f"need at least 2 separations, got {n}")
    d = winding_of(separations_rad)
    for i, f in enumerate(separations_rad, start=1):
        if not 0.0 < f < TWO_PI:
            raise FormationError(f"separation {i} = {math.degrees(f):.3f} deg outside (0, 360) deg")
    if 2 * d == n:
        if any(abs(f - math.pi) > 1e-9 for f in separations_rad):
            raise FormationError(
                f"d = {d} = n/2 allows only separations of 180 deg (any gains give them)")
        return 1.0 / n
    sign = 1 if 2 * d > n else -1
    for i, f in enumerate(separations_rad, start=1):
        if (f - math.pi) * sign <= 0:
            relation = "greater" if sign > 0 else "less"
            raise FormationError(
                f"separation {i} = {math.degrees(f):.3f} deg: with d = {d} and n = {n} every "
                f"separation must be {relation} than 180 deg")
    return min(abs(f - math.pi) for f in separations_rad) / (math.pi * abs(2 * d - n))


# The largest rho_i of the paper's Table I: with it agents keep weighing the target.
DEFAULT_RHO_MAX = 0.8


def design(
    separations_rad: Sequence[float],
    *,
    speed_mps: float,
    radius_m: float | None = None,
    k: float | None = None,
    rho_eq_value: float | None = None,
    rho_max: float = DEFAULT_RHO_MAX,
) -> Design:
    """Gains (rho_i, k) that give the requested separations.

    Give any two of `radius_m`, `k` and `rho_eq_value`; with only `radius_m`, rho_eq is chosen
    so that the largest rho_i equals `rho_max` (default :data:`DEFAULT_RHO_MAX`).

    Parameters
    ----------
    separations_rad
        Separations f_i from agent i to i+1, rad, summing to d * 2 pi.
    speed_mps
        The agents' speed V, m/s.
    radius_m
        Radius of the circle, m.
    k
        Controller gain, 1/s.
    rho_eq_value
        rho_eq to keep (eq. 25).
    rho_max
        Largest rho_i when rho_eq is free, in (0, 1].

    Returns
    -------
    Design
        The gains rho_i and k, d, rho_eq, the radius (m) and the speed (m/s).

    Raises
    ------
    FormationError
        An impossible or under- or over-determined request; the message says why.
    """
    if speed_mps <= 0:
        raise FormationError(f"speed {speed_mps} m/s must be positive")
    n = len(separations_rad)
    req_max = max_rho_eq(separations_rad)
    d = winding_of(separations_rad)
    given = sum(x is not None for x in (radius_m, k, rho_eq_value))
    if given == 0 or (given == 1 and radius_m is None):
        raise FormationError("give a radius, or two of radius, k and rho_eq")
    if given == 3:
        raise FormationError("give at most two of radius, k and rho_eq")
    if radius_m is not None and radius_m <= 0:
        raise FormationError(f"radius {radius_m} m must be positive")
    if k is not None and k <= 0:
        raise FormationError(f"k = {k} must be positive")

    if rho_eq_value is None:
        if radius_m is not None and k is not None:
            phi = speed_mps / (radius_m * k)
            if 2 * d == n:
                raise FormationError("with d = n/2 the radius does not depend on rho; set rho_eq")
            rho_eq_value = (phi - math.pi / 2.0) / (math.pi * (d - n / 2.0))
        else:
            if not 0.0 < rho_max <= 1.0:
                raise FormationError(f"rho_max = {rho_max} outside (0, 1]")
            rho_eq_value = rho_max * req_max
    if not 0.0 < rho_eq_value <= req_max * (1 + 1e-12):
        raise FormationError(
            f"rho_eq = {rho_eq_value:.6g} gives a pursuit gain outside (0, 1]; for these "
            f"separations rho_eq must lie in (0, {req_max:.6g}]")

    if 2 * d == n:
        rho = tuple(rho_eq_value * n for _ in separations_rad)
    else:
        rho = tuple(min(1.0, math.pi * (2 * d - n) * rho_eq_value / (f - math.pi))
                    for f in separations_rad)
    phi = phi_eq(rho_eq_value, n, d)
    if phi <= 0:
        raise FormationError(f"phi_eq = {phi:.4g} rad <= 0: no circle for rho_eq {rho_eq_value}")
    if k is None:
        k = speed_mps / (radius_m * phi)  # type: ignore[operator]  # no k: a radius (`given`)
    if radius_m is None:
        radius_m = speed_mps / (k * phi)
    return Design(rho, float(k), d, rho_eq_value, float(radius_m), speed_mps)


# -- measuring a formation ------------------------------------------------------------------

@dataclass(frozen=True)
class Measured:
    """A formation as it is: separations and radii from positions."""

    separations_rad: NDArray[np.float64]  # (..., n) agent i -> i+1, counter-clockwise, [0, 2 pi)
    radii_m: NDArray[np.float64]  # (..., n) distance of each agent to the target
    d: NDArray[np.int_] | int  # winding number: sum of separations / 2 pi


def measure(east_m: ArrayLike, north_m: ArrayLike, target_en: Sequence[float]) -> Measured:
    """Separations (seen from the target) and radii of a formation as it is.

    Parameters
    ----------
    east_m, north_m
        Agent positions, m: (n,) for one instant or (T, n) for a time series.
    target_en
        (east, north) of the target, m.

    Returns
    -------
    Measured
        Separations agent i -> i+1 (rad, [0, 2 pi)), radii (m) and winding number d.
    """
    de = np.asarray(east_m, dtype=float) - target_en[0]
    dn = np.asarray(north_m, dtype=float) - target_en[1]
    theta = np.arctan2(dn, de)
    seps = np.mod(np.roll(theta, -1, axis=-1) - theta, TWO_PI)
    seps = np.where(seps >= TWO_PI, 0.0, seps)
    d = np.rint(seps.sum(axis=-1) / TWO_PI).astype(int)
    return Measured(seps, np.hypot(de, dn), d if np.ndim(d) else int(d))
