"""PID loop with live gains: trapezoidal integrator, derivative on the measurement, saturation
and integrator clamping (Beard & McLain ch. 6 structure, mavsim's ``PIDControl``).

Gains and limits are *names* in a :class:`~obc.params.ParamTable`, read at every call, so a
value set over the MAVLink parameter protocol acts at the next step. A fixed number may be given
instead of a name (e.g. a limit that is not a parameter).

    u = offset + kp*e + ki*integral(e) - kd*dy/dt,   e = ref - y,   u saturated to [lo, hi]

The derivative acts on the measurement (no kick on a reference step): either a measured rate
(:meth:`PID.update_with_rate`, e.g. a gyro) or a dirty derivative of y with time constant
``tau_s`` (:meth:`PID.update`). Anti-windup by clamping: the integrator does not move in a step
whose output is saturated in the direction the error would push it further.
"""

from __future__ import annotations

from obc.params import ParamTable

Gain = str | float


def _split(g: Gain | None) -> tuple[str, float]:
    """(name, 0.0) of a gain that is a parameter name, ("", g) of a number (0.0 for None)."""
    if isinstance(g, str):
        return g, 0.0
    return "", 0.0 if g is None else g


class PID:
    def __init__(
        self,
        table: ParamTable,
        kp: Gain,
        ki: Gain = 0.0,
        kd: Gain = 0.0,
        lo: Gain = float("-inf"),
        hi: Gain = float("inf"),
        limit: Gain | None = None,
        tau_s: float = 0.05,
    ) -> None:
        """`limit` (a name or number) saturates symmetrically to [-limit, limit] instead of
        [lo, hi]; `tau_s` is the dirty-derivative time constant of :meth:`update`."""
        for g in (kp, ki, kd, lo, hi, limit):
            if isinstance(g, str) and g not in table:
                raise KeyError(f"PID gain {g!r} is not a parameter of the table")
        self._live = table.live()
        # each gain as a name (read from the table at each step) and a number (used otherwise)
        self._kp_name, self._kp = _split(kp)
        self._ki_name, self._ki = _split(ki)
        self._kd_name, self._kd = _split(kd)
        self._lo_name, self._lo = _split(lo)
        self._hi_name, self._hi = _split(hi)
        self._limit_name, self._limit_value = _split(limit)
        self._limit = limit
        # which gains are names (read from the table at each step) and which are numbers
        self._named = tuple(isinstance(g, str) for g in (kp, ki, kd, lo, hi, limit))
        self._tau = tau_s
        self.reset()

    def reset(self) -> None:
        self.integrator = 0.0
        self._e_prev = 0.0
        self._y_prev: float | None = None
        self._ydot = 0.0

    def update(self, ref: float, y: float, dt: float, offset: float = 0.0) -> float:
        """One step with the derivative of `y` estimated by a band-limited differentiator."""
        if self._y_prev is None or dt <= 0.0:
            self._ydot = 0.0
        else:
            a = (2.0 * self._tau - dt) / (2.0 * self._tau + dt)
            self._ydot = a * self._ydot + (2.0 / (2.0 * self._tau + dt)) * (y - self._y_prev)
        self._y_prev = y
        return self.update_with_rate(ref, y, self._ydot, dt, offset)

    def update_with_rate(
        self, ref: float, y: float, ydot: float, dt: float, offset: float = 0.0
    ) -> float:
        """One step with a measured rate `ydot` of the measurement."""
        e = ref - y
        live = self._live
        n_kp, n_ki, n_kd, n_lo, n_hi, n_limit = self._named
        kp = live[self._kp_name] if n_kp else self._kp
        ki = live[self._ki_name] if n_ki else self._ki
        kd = live[self._kd_name] if n_kd else self._kd
        if self._limit is None:
            lo = live[self._lo_name] if n_lo else self._lo
            hi = live[self._hi_name] if n_hi else self._hi
        else:
            hi = live[self._limit_name] if n_limit else self._limit_value
            lo = -hi
        candidate = self.integrator + 0.5 * dt * (e + self._e_prev) if dt > 0.0 else self.integrator
        self._e_prev = e
        u = offset + kp * e + ki * candidate - kd * ydot
        if u > hi:
            # integrate only if doing so moves the output back towards the range
            if ki * (candidate - self.integrator) < 0.0:
                self.integrator = candidate
            return hi
        if u < lo:
            if ki * (candidate - self.integrator) > 0.0:
                self.integrator = candidate
            return lo
        self.integrator = candidate
        return u
