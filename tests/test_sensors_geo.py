"""wire.geo: the one NED <-> latitude/longitude conversion both sides of the wire use."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wire.geo import GeoOrigin, geodetic_to_ned, ned_to_geodetic


def test_round_trip_is_exact_for_floats_and_arrays():
    home = GeoOrigin(47.397742, 8.545594, 488.0)
    rng = np.random.default_rng(0)
    ned = rng.uniform(-5000, 5000, (100, 3))
    lat, lon, alt = ned_to_geodetic(home, ned[:, 0], ned[:, 1], ned[:, 2])
    back = np.column_stack(geodetic_to_ned(home, lat, lon, alt))
    np.testing.assert_allclose(back, ned, atol=1e-6)
    n, e, d = geodetic_to_ned(home, *ned_to_geodetic(home, 120.5, -33.25, -80.0))
    assert (n, e, d) == pytest.approx((120.5, -33.25, -80.0), abs=1e-9)
    assert ned_to_geodetic(home, 0.0, 0.0, -12.0) == (home.lat_deg, home.lon_deg, 500.0)


def test_degree_lengths_match_wgs84():
    """Length of one degree at 45 deg latitude on WGS-84: 111132.95 m of latitude (meridian
    arc) and 78846.81 m of longitude (the standard tabulated values)."""
    home = GeoOrigin(45.0, 10.0)
    north, _, _ = geodetic_to_ned(home, 46.0, 10.0, 0.0)
    _, east, _ = geodetic_to_ned(home, 45.0, 11.0, 0.0)
    assert north == pytest.approx(111132.95, abs=2.0)  # local radius: ~1e-5 over a degree
    assert east == pytest.approx(78846.81, abs=0.5)
    # a small displacement at the equator: 1e-7 deg (the degE7 unit) is ~1.1 cm
    eq = GeoOrigin(0.0, 0.0)
    assert geodetic_to_ned(eq, 1e-7, 0.0, 0.0)[0] == pytest.approx(0.011057, rel=1e-3)
    assert math.isclose(geodetic_to_ned(eq, 0.0, 1e-7, 0.0)[1], 0.011132, rel_tol=1e-3)


def test_home_is_validated():
    with pytest.raises(ValueError, match=r"lat_deg: 91.0 .* \[-89, 89\] deg"):
        GeoOrigin(91.0, 0.0)
    with pytest.raises(ValueError, match=r"lon_deg: 200.0 .* \[-180, 180\] deg"):
        GeoOrigin(0.0, 200.0)
