"""Wind: a steady NED wind plus Dryden turbulence in body axes (Beard & McLain sec. 4.4).

The Dryden gust spectra of MIL-F-8785C (book eq. 4.15-4.17) are realised as shaping filters

    H_u(s) = sigma_u sqrt(2 Va / (pi L_u)) / (s + Va / L_u)
    H_v(s) = sigma_v sqrt(3 Va / (pi L_v)) (s + Va / (sqrt(3) L_v)) / (s + Va / L_v)^2

(H_w like H_v), and discretised *exactly*: each filter state advances with its transition
matrix over the step and receives Gaussian noise whose covariance is the stationary covariance
minus what the transition carries over (Q = P - A P A^T). The gust standard deviations are thus
sigma_u, sigma_v, sigma_w at any step size, and the processes start stationary. (The common
published template drives the filters with unit-variance samples without the 1/sqrt(Ts) of
band-limited white noise: its gusts come out about sqrt(Ts/pi) of the intended size, ~2.5 % at
2 ms.) Va is the airspeed the gusts are seen at (one value per UAV, clipped to >= 1 m/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_SQRT3 = float(np.sqrt(3.0))


@dataclass(frozen=True)
class DrydenParams:
    L_u_m: float
    L_v_m: float
    L_w_m: float
    sigma_u_mps: float
    sigma_v_mps: float
    sigma_w_mps: float


# Beard & McLain (2012) Table 4.1 (from MIL-F-8785C): altitude 50 m ("low") and 600 m ("medium")
DRYDEN_LEVELS: dict[str, DrydenParams] = {
    "low_light": DrydenParams(200.0, 200.0, 50.0, 1.06, 1.06, 0.7),
    "low_moderate": DrydenParams(200.0, 200.0, 50.0, 2.12, 2.12, 1.4),
    "medium_light": DrydenParams(533.0, 533.0, 533.0, 1.5, 1.5, 1.5),
    "medium_moderate": DrydenParams(533.0, 533.0, 533.0, 3.0, 3.0, 3.0),
}


class DrydenGusts:
    """Body-axis Dryden gusts of `n` UAVs, one independent process per UAV and axis."""

    def __init__(self, params: DrydenParams, n: int, rng: np.random.Generator) -> None:
        for name in ("L_u_m", "L_v_m", "L_w_m"):
            if getattr(params, name) <= 0.0:
                raise ValueError(f"Dryden {name} must be > 0")
        self.params = params
        self._rng = rng
        self._L = np.array([params.L_u_m, params.L_v_m, params.L_w_m])
        self._sigma = np.array([params.sigma_u_mps, params.sigma_v_mps, params.sigma_w_mps])
        # unit-variance, uncorrelated filter states (stationary start): u has one, v and w two
        self._su = rng.standard_normal(n)
        self._s = rng.standard_normal((2, 2, n))  # [v|w][state 1|2]
        self.gust = self._output()

    def _output(self) -> NDArray[np.float64]:
        g = np.empty((self._su.shape[0], 3))
        g[:, 0] = self._sigma[0] * self._su
        # y = sigma (s1 + sqrt(3) s2) / 2 has variance sigma^2 for unit, uncorrelated s1, s2
        g[:, 1] = 0.5 * self._sigma[1] * (self._s[0, 0] + _SQRT3 * self._s[0, 1])
        g[:, 2] = 0.5 * self._sigma[2] * (self._s[1, 0] + _SQRT3 * self._s[1, 1])
        return g

    def step(self, dt_s: float, airspeed_mps: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """Advance by `dt_s` at airspeed(s) `airspeed_mps`; returns the (n, 3) gusts (m/s)."""
        if dt_s <= 0.0:
            raise ValueError(f"gust step {dt_s} s must be > 0")
        n = self._su.shape[0]
        va = np.maximum(np.broadcast_to(np.asarray(airspeed_mps, dtype=float), (n,)), 1.0)
        rng = self._rng
        # u: first-order Gauss-Markov
        a = np.exp(-va * dt_s / self._L[0])
        self._su = a * self._su + np.sqrt(-np.expm1(-2.0 * va * dt_s / self._L[0])) * (
            rng.standard_normal(n)
        )
        # v, w: double pole at b = Va/L, states scaled to unit stationary covariance, in which
        # the transition is e^-tau [[1+tau, tau], [-tau, 1-tau]] with tau = b dt
        for k, length in ((0, self._L[1]), (1, self._L[2])):
            tau = va * dt_s / length
            e1 = np.exp(-tau)
            e2 = e1 * e1
            one_minus_e2 = -np.expm1(-2.0 * tau)
            q11 = np.maximum(one_minus_e2 - e2 * (2.0 * tau + 2.0 * tau * tau), 0.0)
            q22 = one_minus_e2 + e2 * (2.0 * tau - 2.0 * tau * tau)
            q12 = 2.0 * tau * tau * e2
            l11 = np.sqrt(q11)
            l21 = np.divide(q12, l11, out=np.zeros_like(q12), where=l11 > 0.0)
            l22 = np.sqrt(np.maximum(q22 - l21 * l21, 0.0))
            s1, s2 = self._s[k, 0], self._s[k, 1]
            n1 = rng.standard_normal(n)
            n2 = rng.standard_normal(n)
            new1 = e1 * ((1.0 + tau) * s1 + tau * s2) + l11 * n1
            new2 = e1 * (-tau * s1 + (1.0 - tau) * s2) + l21 * n1 + l22 * n2
            self._s[k, 0] = new1
            self._s[k, 1] = new2
        self.gust = self._output()
        return self.gust


class Wind:
    """The kernel's (n, 6) wind array: steady NED wind, then body gusts (zero without gusts)."""

    def __init__(self, n: int, steady_ned_mps: ArrayLike = (0.0, 0.0, 0.0),
                 gusts: DrydenGusts | None = None):
        self.array = np.zeros((n, 6))
        self.array[:, 0:3] = np.asarray(steady_ned_mps, dtype=float)
        self.gusts = gusts
        if gusts is not None:
            self.array[:, 3:6] = gusts.gust

    def step(self, dt_s: float, airspeed_mps: float | NDArray[np.float64]) -> NDArray[np.float64]:
        if self.gusts is not None:
            self.array[:, 3:6] = self.gusts.step(dt_s, airspeed_mps)
        return self.array
