"""Flat-earth conversion between a local NED frame and WGS-84 latitude/longitude/altitude.

Both sides of the wire use this one module: the simulator turns its NED positions into the
latitudes and longitudes it puts in HIL_GPS, and the on-board computer turns them back. The
local frame is tangent at a home point; north and east distances map to latitude and longitude
through the meridional and prime-vertical radii of curvature at the home latitude, so the two
directions are exact inverses of each other (to rounding) at any distance, and accurate as a
map of the Earth to about 1e-4 relative error within a few kilometres of home.

The functions are plain arithmetic, so they take floats (the OBC, one UAV) or numpy arrays
(the simulator, all UAVs) alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypeVar

from wire import settings

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

# a coordinate: one float, or an array of them (one per UAV)
Coord = TypeVar("Coord", float, "NDArray[np.float64]")

WGS84_A_M = 6378137.0  # semi-major axis
WGS84_F = 1.0 / 298.257223563  # flattening
_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared


@dataclass(frozen=True)
class GeoOrigin:
    """The home point: origin of the local NED frame (down = -(altitude - alt_m))."""

    lat_deg: float = field(metadata=settings.about("latitude", unit="deg", lo=-89.0,
                                                   hi=89.0))
    lon_deg: float = field(metadata=settings.about("longitude", unit="deg", lo=-180.0,
                                                   hi=180.0))
    alt_m: float = settings.setting(0.0, "altitude above mean sea level", unit="m")
    # metres per radian of latitude / longitude at the home latitude (derived)
    _m_per_rad_lat: float = field(init=False, repr=False, compare=False)
    _m_per_rad_lon: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        settings.check(self)  # the flat-earth radii need a latitude short of a pole
        s = math.sin(math.radians(self.lat_deg))
        w = 1.0 - _E2 * s * s
        meridional = WGS84_A_M * (1.0 - _E2) / (w * math.sqrt(w))
        prime_vertical = WGS84_A_M / math.sqrt(w)
        object.__setattr__(self, "_m_per_rad_lat", meridional)
        object.__setattr__(
            self, "_m_per_rad_lon", prime_vertical * math.cos(math.radians(self.lat_deg))
        )


# The home point when a scenario names none: PX4 SITL's default home (PX4_HOME_LAT/LON/ALT),
# so that a ground station shows our swarm where it shows any SITL vehicle.
DEFAULT_HOME = GeoOrigin(47.397742, 8.545594, 488.0)


def ned_to_geodetic(origin: GeoOrigin, north_m: Coord, east_m: Coord,
                    down_m: Coord) -> tuple[Coord, Coord, Coord]:
    """(lat_deg, lon_deg, alt_m MSL) of a local NED position."""
    lat = origin.lat_deg + (north_m / origin._m_per_rad_lat) * (180.0 / math.pi)
    lon = origin.lon_deg + (east_m / origin._m_per_rad_lon) * (180.0 / math.pi)
    return lat, lon, origin.alt_m - down_m


def geodetic_to_ned(origin: GeoOrigin, lat_deg: Coord, lon_deg: Coord,
                    alt_m: Coord) -> tuple[Coord, Coord, Coord]:
    """(north_m, east_m, down_m) of a latitude/longitude/altitude (MSL): inverse of the above."""
    north = (lat_deg - origin.lat_deg) * (math.pi / 180.0) * origin._m_per_rad_lat
    east = (lon_deg - origin.lon_deg) * (math.pi / 180.0) * origin._m_per_rad_lon
    return north, east, origin.alt_m - alt_m
