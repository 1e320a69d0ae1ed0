"""The airframes of a run as the sim drives them: the seam between the frame loop and a model.

Two models stand behind it, :class:`sim.kinematic_fleet.KinematicFleet` (the paper's
unicycles, flown by a commanded turn rate) and :class:`sim.sixdof_fleet.SixdofFleet` (6-DOF
airframes flown by surfaces and throttle). Both present the 6-DOF state and observation
layouts of :mod:`sim.sixdof`, so the sensors, the radio feed and the ground truth do not care
which one flies.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from sim import atmosphere
from sim.config import SimConfig
from sim.kinematic_fleet import KinematicFleet


@runtime_checkable
class Fleet(Protocol):
    """Every airframe of a run, vectorised over the UAVs (index 0..n-1)."""

    state: NDArray[np.float64]  # (n, sd.NSTATE): pn pe pd (m), u v w (m/s), e0..e3, p q r (rad/s)
    params: NDArray[np.float64]  # (n, sd.NPARAM): what the sensor models read (air density, ...)

    @property
    def n(self) -> int:
        """Number of UAVs."""
        ...

    def apply_controls(self, uav: int, controls: Sequence[float]) -> bool:
        """Take `uav`'s HIL_ACTUATOR_CONTROLS channels (:mod:`wire.hil`), acting from the next
        :meth:`advance`; False, and the previous command kept, when a channel the model flies
        by is not a finite number."""
        ...

    def advance(self, dt_s: float, nsteps: int) -> None:
        """Integrate `nsteps` steps of `dt_s` seconds, the commands held."""
        ...

    def observe(self) -> NDArray[np.float64]:
        """(n, sd.NOBS): specific force (m/s^2), air data, NED velocity (m/s) now."""
        ...

    def warm_up(self) -> None:
        """Load the compiled kernels now, not in the first frame."""
        ...


def build_fleet(cfg: SimConfig, rng: np.random.Generator) -> Fleet:
    """The airframes of `cfg` at their initial positions and altitudes, each in the ISA air of
    its own altitude; `rng` draws the turbulence."""
    init = np.asarray(cfg.initial, dtype=float)
    altitude_m = np.asarray(cfg.altitude_m, dtype=float)
    air_density_kgm3 = np.array([atmosphere.isa_density(cfg.home_alt_m + h)
                                 for h in cfg.altitude_m])
    if cfg.model == "sixdof":
        from sim.airframe import load_airframe
        from sim.sixdof_fleet import SixdofFleet

        return SixdofFleet(load_airframe(cfg.airframe or "zagi"), init[:, 0], init[:, 1],
                           init[:, 2], cfg.speed_mps, altitude_m, air_density_kgm3, rng,
                           cfg.wind.steady_ned_mps, cfg.wind.turbulence)
    return KinematicFleet(init[:, 0], init[:, 1], init[:, 2], np.full(cfg.n, cfg.speed_mps),
                          altitude_m, air_density_kgm3)
