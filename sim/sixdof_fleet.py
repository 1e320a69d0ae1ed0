"""The 6-DOF airframes of a run: every UAV flown by its OBC's surface and throttle commands.

Starts trimmed in wings-level flight at the scenario's airspeed and altitude (trim of
:mod:`sim.trim`); HIL_ACTUATOR_CONTROLS channels (:mod:`link.hil`) map to deflections through
the airframe's limits (:func:`sim.sixdof.deflections`); wind (steady + Dryden gusts) advances
once per frame, held over the frame's RK4 steps like the controls.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from link import hil
from sim import sixdof as sd
from sim.airframe import Airframe
from sim.trim import trim
from sim.wind import DRYDEN_LEVELS, DrydenGusts, Wind


class SixdofFleet:
    def __init__(self, airframe: Airframe, east_m: np.ndarray, north_m: np.ndarray,
                 heading_compass_rad: np.ndarray, airspeed_mps: float, altitude_m: float,
                 air_density_kgm3: float, rng: np.random.Generator,
                 steady_wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 turbulence: str | None = None) -> None:
        n = len(east_m)
        self.airframe = airframe
        self.trim = trim(airframe, airspeed_mps, air_density_kgm3)
        self.params = sd.pack_params(airframe, air_density_kgm3, n)
        self.state = sd.initial_state(n, airspeed_mps, self.trim.alpha_rad, north_m=north_m,
                                      east_m=east_m, altitude_m=altitude_m,
                                      psi_rad=heading_compass_rad)
        self.controls = np.tile(self.trim.controls, (n, 1))  # kernel order: de da dr dt
        gusts = None if turbulence is None else DrydenGusts(DRYDEN_LEVELS[turbulence], n, rng)
        self.wind = Wind(n, steady_wind_ned_mps, gusts)
        self._obs = np.zeros((n, sd.NOBS))
        # The frame's answers, converted to deflections once for all (one numpy pass per frame
        # instead of one per UAV: the conversion is row by row, so the result is the same).
        self._normalised = np.zeros((n, 4))
        self._answered = np.zeros(n, dtype=bool)

    @property
    def n(self) -> int:
        return int(self.state.shape[0])

    def apply_controls(self, uav: int, controls: Sequence[float]) -> None:
        row = self._normalised[uav]
        row[0] = controls[hil.CH_ELEVATOR]
        row[1] = controls[hil.CH_AILERON]
        row[2] = controls[hil.CH_RUDDER]
        row[3] = controls[hil.CH_THROTTLE]
        self._answered[uav] = True

    def _commit_controls(self) -> None:
        if self._answered.any():
            rows = self._answered
            self.controls[rows] = sd.deflections(self.airframe, self._normalised[rows])
            rows[:] = False

    def warm_up(self) -> None:
        """Load the compiled kernels now (a few hundred ms), not in the first frame."""
        sd.step(self.state.copy(), self.controls, self.wind.array, self.params, 0.0, 1)
        sd.observe(self.state, self.controls, self.wind.array, self.params, out=self._obs)

    def observe(self) -> np.ndarray:
        self._commit_controls()
        return sd.observe(self.state, self.controls, self.wind.array, self.params, out=self._obs)

    def advance(self, dt_s: float, nsteps: int) -> None:
        self._commit_controls()
        self.wind.step(dt_s * nsteps, self._obs[:, sd.OBS_VA])
        sd.step(self.state, self.controls, self.wind.array, self.params, dt_s, nsteps)
