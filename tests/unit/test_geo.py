"""geo: the local frame's anchor and the ENU <-> WGS84 conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.errors import ConfigError, InputError
from scoutgcs.mission.geo import GeoOrigin, enu2geodetic, geodetic2enu, parse_origin
from tests.strategies import enu_points, geo_origins

WGS84_A_M = 6378137.0


@given(geo_origins(), enu_points(10_000.0))
def test_enu_to_wgs84_and_back_is_within_a_millimetre_out_to_10_km(origin, point):
    lat, lon, alt = enu2geodetic(point, origin)
    back = geodetic2enu(lat, lon, alt, origin)
    assert np.linalg.norm(back - np.asarray(point)) <= 1e-3


@given(geo_origins(), st.lists(enu_points(), min_size=1, max_size=6))
def test_array_call_equals_scalar_loop(origin, points):
    lat, lon, alt = enu2geodetic(np.array(points), origin)
    for i, p in enumerate(points):
        s_lat, s_lon, s_alt = enu2geodetic(p, origin)
        assert (lat[i], lon[i]) == pytest.approx((s_lat, s_lon), abs=1e-12)  # degrees: ~0.1 um
        # Altitude in metres: array and scalar paths differ by a few ULPs of a km-scale value.
        assert alt[i] == pytest.approx(s_alt, abs=1e-9)
    back = geodetic2enu(lat, lon, alt, origin)
    for i in range(len(points)):
        assert np.allclose(back[i], geodetic2enu(lat[i], lon[i], alt[i], origin), atol=1e-9)


def test_scalar_point_gives_floats():
    lat, lon, alt = enu2geodetic((10.0, 20.0, 30.0), GeoOrigin(47.0, 8.0, 400.0))
    assert all(type(v) is float for v in (lat, lon, alt))


def test_shape_is_preserved():
    points = np.zeros((2, 5, 3))
    lat, lon, alt = enu2geodetic(points, GeoOrigin(0.0, 0.0, 0.0))
    assert lat.shape == lon.shape == alt.shape == (2, 5)
    assert geodetic2enu(lat, lon, alt, GeoOrigin(0.0, 0.0, 0.0)).shape == (2, 5, 3)


def test_origin_is_local_zero():
    origin = GeoOrigin(-33.9, 151.2, 25.0)
    assert enu2geodetic((0.0, 0.0, 0.0), origin) == pytest.approx((-33.9, 151.2, 25.0))
    assert np.allclose(geodetic2enu(-33.9, 151.2, 25.0, origin), 0.0, atol=1e-9)


def test_east_offset_at_the_equator_matches_the_ellipsoid_arc():
    # 1e-3 deg of longitude on the equator is an arc of a * pi / 180e3 on the WGS84 ellipsoid.
    enu = geodetic2enu(0.0, 1e-3, 0.0, GeoOrigin(0.0, 0.0, 0.0))
    assert enu[0] == pytest.approx(WGS84_A_M * math.pi / 180e3, abs=1e-3)
    assert abs(enu[1]) < 1e-6


def test_north_is_positive_latitude_and_up_is_altitude():
    lat, lon, alt = enu2geodetic((0.0, 1000.0, 50.0), GeoOrigin(10.0, 20.0, 100.0))
    assert lat > 10.0
    assert lon == pytest.approx(20.0, abs=1e-9)
    assert alt == pytest.approx(150.0, abs=0.2)


@pytest.mark.parametrize(
    ("lat", "lon", "alt", "word"),
    [
        (90.5, 0.0, 0.0, "latitude"),
        (0.0, -180.01, 0.0, "longitude"),
        (math.nan, 0.0, 0.0, "lat_deg"),
        (0.0, 0.0, math.inf, "alt_amsl_m"),
    ],
)
def test_origin_out_of_range_raises_config_error_naming_the_field(lat, lon, alt, word):
    with pytest.raises(ConfigError, match=word):
        GeoOrigin(lat, lon, alt)


def test_parse_origin_reads_lat_lon_alt():
    assert parse_origin(" 47.5, 8.25 ,410") == GeoOrigin(47.5, 8.25, 410.0)
    assert parse_origin("47.5,8.25") == GeoOrigin(47.5, 8.25, 0.0)


@pytest.mark.parametrize("text", ["abc", "47.5", "47.5,8,1,2", "47.5,,3", "91,0,0", "1,2,x"])
def test_parse_origin_rejects_bad_text_naming_the_value(text):
    with pytest.raises(ConfigError) as info:
        parse_origin(text)
    assert repr(text) in str(info.value)
    assert isinstance(info.value, InputError)
    assert "\n" not in str(info.value)
