"""International Standard Atmosphere, troposphere (0-11 km): temperature, pressure, density.

The flight dynamics use one air density per UAV (the ISA density at the scenario altitude, or
the book's 1.2682 kg/m^3 for the reference trim); the barometer and thermometer models use these
formulas at the UAV's current altitude, and the pressure altitude reported to the autopilot is
their inverse, so estimator and simulator agree by construction.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

# an altitude or pressure: one number, or an array of them (one per UAV)
Values = float | NDArray[np.float64]

SEA_LEVEL_PRESSURE_PA = 101325.0
SEA_LEVEL_TEMPERATURE_K = 288.15
LAPSE_RATE_K_PER_M = 0.0065
GAS_CONSTANT_AIR = 287.05287  # J/(kg K)
STANDARD_GRAVITY = 9.80665  # the ISA's own g (not the dynamics' 9.81)
_EXPONENT = STANDARD_GRAVITY / (GAS_CONSTANT_AIR * LAPSE_RATE_K_PER_M)  # 5.25588
TROPOPAUSE_M = 11000.0


def temperature_k(alt_m: Values) -> NDArray[np.float64]:
    """ISA temperature (K) at geopotential altitude `alt_m` (float or array)."""
    return SEA_LEVEL_TEMPERATURE_K - LAPSE_RATE_K_PER_M * np.asarray(alt_m, dtype=np.float64)


def pressure_pa(alt_m: Values) -> NDArray[np.float64]:
    """ISA static pressure (Pa) at `alt_m`."""
    return SEA_LEVEL_PRESSURE_PA * (temperature_k(alt_m) / SEA_LEVEL_TEMPERATURE_K) ** _EXPONENT


def density_kgm3(alt_m: Values) -> NDArray[np.float64]:
    """ISA air density (kg/m^3) at `alt_m`."""
    return pressure_pa(alt_m) / (GAS_CONSTANT_AIR * temperature_k(alt_m))


def pressure_altitude_m(p_pa: Values) -> NDArray[np.float64]:
    """Altitude (m) at which the ISA pressure equals `p_pa`: inverse of :func:`pressure_pa`."""
    ratio = np.asarray(p_pa, dtype=np.float64) / SEA_LEVEL_PRESSURE_PA
    return (SEA_LEVEL_TEMPERATURE_K / LAPSE_RATE_K_PER_M) * (1.0 - ratio ** (1.0 / _EXPONENT))


def isa_density(alt_m: float) -> float:
    """Scalar ISA density with a range check (the dynamics' density for a scenario altitude)."""
    if not (-500.0 <= alt_m <= TROPOPAUSE_M):
        raise ValueError(f"altitude {alt_m} m outside the ISA troposphere model [-500, 11000] m")
    return float(density_kgm3(alt_m))
