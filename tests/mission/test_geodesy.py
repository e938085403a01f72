"""Local ENU <-> WGS84: exact round trips, the degE7 step, agreement with pymap3d."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.geodesy import LocalFrame, enu_to_geodetic, geodetic_to_enu, quantize_e7
from mission.items import DEG_E7, deg_to_e7, e7_to_deg
from tests.mission.support import int32s

origins_lat = st.floats(-80.0, 80.0)
origins_lon = st.floats(-180.0, 180.0)
offsets_m = st.floats(-50_000.0, 50_000.0)


@settings(max_examples=200, deadline=None)
@given(origins_lat, origins_lon, offsets_m, offsets_m, st.floats(-100.0, 3000.0))
def test_enu_wgs84_enu_round_trip_under_1cm_over_50km(
    lat0: float, lon0: float, east_m: float, north_m: float, ref_m: float
) -> None:
    lat, lon = enu_to_geodetic(east_m, north_m, lat0, lon0, ref_m)
    east2, north2 = geodetic_to_enu(lat, lon, lat0, lon0, ref_m)
    assert float(np.hypot(east2 - east_m, north2 - north_m)) < 1e-6
    # Through the degE7 integers a mission item carries: still under 1 cm.
    lat_e7, lon_e7 = quantize_e7(lat, lon)
    east3, north3 = geodetic_to_enu(lat_e7 / DEG_E7, lon_e7 / DEG_E7, lat0, lon0, ref_m)
    assert float(np.hypot(east3 - east_m, north3 - north_m)) < 0.01


@settings(max_examples=100, deadline=None)
@given(origins_lat, origins_lon, st.floats(-0.4, 0.4), st.floats(-0.4, 0.4))
def test_wgs84_enu_wgs84_round_trip(lat0: float, lon0: float, dlat: float, dlon: float) -> None:
    lat, lon = lat0 + dlat, ((lon0 + dlon + 180.0) % 360.0) - 180.0
    frame = LocalFrame(lat0, lon0)
    lat2, lon2 = frame.to_geodetic(*frame.to_local(lat, lon))
    assert abs(float(lat2) - lat) < 1e-10
    assert abs(((float(lon2) - lon + 180.0) % 360.0) - 180.0) < 1e-10


def test_vectorised_shapes_and_agreement_with_pymap3d() -> None:
    rng = np.random.default_rng(7)
    east = rng.uniform(-20_000, 20_000, size=(4, 5))
    north = rng.uniform(-20_000, 20_000, size=(4, 5))
    lat, lon = enu_to_geodetic(east, north, -35.36, 149.16, 500.0)
    assert lat.shape == lon.shape == (4, 5)
    # By definition: the point at the reference height has these east/north components.
    e, n, _u = pymap3d.geodetic2enu(lat, lon, np.full(lat.shape, 500.0), -35.36, 149.16, 500.0)
    np.testing.assert_allclose(e, east, atol=1e-6)
    np.testing.assert_allclose(n, north, atol=1e-6)


def test_one_km_north_at_the_equator() -> None:
    lat, lon = enu_to_geodetic(0.0, 1000.0, 0.0, 10.0)
    assert float(lon) == pytest.approx(10.0, abs=1e-12)
    assert float(lat) == pytest.approx(1000.0 / 110_574.3, rel=1e-4)  # meridian degree at 0 deg


def test_origin_maps_to_itself() -> None:
    lat, lon = LocalFrame(47.39, 8.54).to_geodetic(0.0, 0.0)
    assert (float(lat), float(lon)) == pytest.approx((47.39, 8.54), abs=1e-12)


@pytest.mark.parametrize(("lat", "lon"), [(90.0, 0.0), (-95.0, 0.0), (0.0, 181.0)])
def test_local_frame_refuses_bad_origins(lat: float, lon: float) -> None:
    with pytest.raises(ValueError, match="origin"):
        LocalFrame(lat, lon)


@settings(max_examples=300, deadline=None)
@given(int32s)
def test_deg_e7_round_trip(value: int) -> None:
    assert deg_to_e7(e7_to_deg(value)) == value


@settings(max_examples=300, deadline=None)
@given(st.floats(-180.0, 180.0))
def test_deg_e7_encoding_rounds_to_nearest(degrees: float) -> None:
    value = deg_to_e7(degrees)
    assert abs(e7_to_deg(value) - degrees) <= 0.5e-7 + 1e-15
    lat_e7, _ = quantize_e7(degrees, 0.0)
    assert int(lat_e7) == value
