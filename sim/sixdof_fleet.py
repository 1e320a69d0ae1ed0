"""The 6-DOF airframes of a run: every UAV flown by its OBC's surface and throttle commands.

Starts trimmed in wings-level flight at the scenario's airspeed and each UAV's altitude (trim of
:mod:`sim.trim`); HIL_ACTUATOR_CONTROLS channels (:mod:`wire.hil`) map to deflections through
the airframe's limits (:func:`sim.sixdof.deflections`); wind (steady + Dryden gusts) advances
once per frame, held over the frame's RK4 steps like the controls.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sim import sixdof as sd
from sim.airframe import Airframe
from sim.trim import trim
from sim.wind import DRYDEN_LEVELS, DrydenGusts, Wind
from wire import hil


class SixdofFleet:
    def __init__(self, airframe: Airframe, east_m: NDArray[np.float64],
                 north_m: NDArray[np.float64], heading_compass_rad: NDArray[np.float64],
                 airspeed_mps: float, altitude_m: NDArray[np.float64],
                 air_density_kgm3: NDArray[np.float64], rng: np.random.Generator,
                 steady_wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 turbulence: str | None = None) -> None:
        """`altitude_m` (above home) and `air_density_kgm3`: one per UAV, or one for all;
        the UAVs of one density start in one trim, solved once."""
        n = len(east_m)
        self.airframe = airframe
        density = np.broadcast_to(np.asarray(air_density_kgm3, dtype=float), (n,))
        alt = np.broadcast_to(np.asarray(altitude_m, dtype=float), (n,))
        self.params = np.zeros((n, sd.NPARAM))
        self.state = np.zeros((n, sd.NSTATE))
        self.controls = np.zeros((n, 4))  # kernel order: de da dr dt
        for rho in dict.fromkeys(density.tolist()):
            rows = density == rho
            level = trim(airframe, airspeed_mps, rho)
            self.params[rows] = sd.pack_params(airframe, rho, int(rows.sum()))
            self.state[rows] = sd.initial_state(
                int(rows.sum()), airspeed_mps, level.alpha_rad, north_m=north_m[rows],
                east_m=east_m[rows], altitude_m=alt[rows], psi_rad=heading_compass_rad[rows])
            self.controls[rows] = level.controls
        gusts = None if turbulence is None else DrydenGusts(DRYDEN_LEVELS[turbulence], n, rng)
        self.wind = Wind(n, steady_wind_ned_mps, gusts)
        self._obs = np.zeros((n, sd.NOBS))
        # The frame's answers, converted to deflections once for all (one kernel call per
        # frame instead of one per UAV: the conversion is row by row, so the result is the same).
        self._normalised = np.zeros((n, 4))
        self._limits = sd.deflection_limits(airframe)
        self._answered = np.zeros(n, dtype=bool)

    @property
    def n(self) -> int:
        return int(self.state.shape[0])

    def apply_controls(self, uav: int, controls: Sequence[float]) -> bool:
        """Take `uav`'s answer (acts from the next advance); False, and the previous command
        kept, when a channel it flies by is not a finite number."""
        e, a, r, t = (controls[hil.CH_ELEVATOR], controls[hil.CH_AILERON],
                      controls[hil.CH_RUDDER], controls[hil.CH_THROTTLE])
        if not (math.isfinite(e) and math.isfinite(a) and math.isfinite(r)
                and math.isfinite(t)):
            return False
        row = self._normalised[uav]
        row[0] = e
        row[1] = a
        row[2] = r
        row[3] = t
        self._answered[uav] = True
        return True

    def _commit_controls(self) -> None:
        if self._answered.any():
            sd.deflect_rows(self._normalised, self._answered, self._limits, self.controls)
            self._answered[:] = False

    def warm_up(self) -> None:
        """Load the compiled kernels now (a few hundred ms), not in the first frame."""
        sd.step(self.state.copy(), self.controls, self.wind.array, self.params, 0.0, 1)
        sd.observe(self.state, self.controls, self.wind.array, self.params, out=self._obs)
        sd.deflect_rows(self._normalised, np.zeros(self.n, dtype=np.bool_), self._limits,
                        self.controls.copy())

    def observe(self) -> NDArray[np.float64]:
        self._commit_controls()
        return sd.observe(self.state, self.controls, self.wind.array, self.params, out=self._obs)

    def advance(self, dt_s: float, nsteps: int) -> None:
        self._commit_controls()
        self.wind.step(dt_s * nsteps, self._obs[:, sd.OBS_VA])
        sd.step(self.state, self.controls, self.wind.array, self.params, dt_s, nsteps)
