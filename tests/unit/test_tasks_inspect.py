"""The inspection planner's pieces: the building, the layers, the orbit rings and their flight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from scoutgcs.config import VehicleLimits
from scoutgcs.errors import ConfigError, InputError
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.tasks.camera import Camera
from scoutgcs.tasks.inspect import (
    InspectRequest,
    entry_points,
    find_building,
    orbit_flight,
    orbit_ring,
    plan_layers,
)
from scoutgcs.trajectory import GridSpec

V = VehicleLimits()


def _box_map(
    width: int, depth: int, roof: float, margin: int
) -> tuple[ObstacleMap, tuple[int, int]]:
    n_x, n_y = width + 2 * margin, depth + 2 * margin
    h = np.zeros((n_x, n_y))
    h[margin : margin + width, margin : margin + depth] = roof
    return ObstacleMap(GridSpec((n_x, n_y), 1.0, (0.0, 0.0)), h), (margin, margin)


@settings(max_examples=25, deadline=None)
@given(
    width=st.integers(4, 40),
    depth=st.integers(4, 40),
    roof=st.floats(3.0, 60.0),
    standoff=st.floats(4.0, 25.0),
)
def test_an_open_building_is_orbited_at_the_standoff_all_round_within_the_climb_limit(
    width: int, depth: int, roof: float, standoff: float
) -> None:
    m, corner = _box_map(width, depth, roof, int(standoff) + 12)
    centre = (corner[0] + width / 2, corner[1] + depth / 2)
    request = InspectRequest(start_m=(1.0, 1.0), building_m=centre, standoff_m=standoff)
    building = find_building(m, request)
    assert building.roof_m == pytest.approx(roof)
    assert building.footprint.area == pytest.approx(width * depth)
    layers = plan_layers(building, request, V)
    hs = np.asarray(layers.heights_m)
    assert hs[0] >= roof + request.roof_margin_m - 1e-9 or len(hs) == 1
    assert hs[-1] == pytest.approx(request.bottom_m)
    assert np.all(-np.diff(hs) <= layers.layer_spacing_m + 1e-9)
    rings = [orbit_ring(m, building, standoff, z, V, layers.layer_spacing_m) for z in hs]
    sag = standoff * (1 - math.cos(math.pi / 16))  # chords of the corner arcs
    for ring in rings:
        assert not ring.bent and not ring.climbs
        d = [building.footprint.distance(Point(c)) for c in ring.loop.coords]
        assert min(d) >= standoff - sag - 1e-6 and max(d) <= standoff + 1e-6
    (entry,) = entry_points(rings, request.start_m)
    pts, _, nominal = orbit_flight(rings, list(hs), entry, 35.0, 35.0, V.max_climb_slope)
    horiz = np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1)
    rise = np.abs(np.diff(pts[:, 2]))
    assert np.all(rise <= V.max_climb_slope * horiz + 1e-6)
    assert pts[-1, 2] == pytest.approx(35.0) and pts[0, 2] == pytest.approx(35.0)
    assert np.allclose(pts[:, 2], nominal)  # nothing to climb over
    # Every layer is flown at its height for at least one full loop's length.
    for z, ring in zip(hs, rings, strict=True):
        at = np.isclose(pts[:-1, 2], z) & np.isclose(pts[1:, 2], z)
        assert horiz[at].sum() >= ring.loop.length - (abs(35.0 - z) / V.max_climb_slope + 50)


def test_a_low_neighbour_is_climbed_over_and_a_tall_one_flown_around() -> None:
    m, _ = _box_map(20, 20, 25.0, 40)
    h = np.array(m.heightmap_m)
    h[70:76, 40:60] = 4.0  # a shed 10 m east of the east wall
    h[40:60, 70:76] = 30.0  # a block 10 m north of the north wall
    m = ObstacleMap(m.grid, h)
    request = InspectRequest(start_m=(1.0, 1.0), building_m=(50.0, 50.0), standoff_m=15.0)
    building = find_building(m, request)
    ring = orbit_ring(m, building, 15.0, 8.0, V, climb_over_m=6.0)
    assert ring.bent and ring.climbs
    ys = np.asarray(ring.loop.coords)[:, 1]
    assert ys.max() > 76 + V.radius_m  # around the block's far side
    lifted = np.isfinite(ring.floor_z_m)
    xs = np.asarray(ring.loop.coords)[lifted, 0]
    assert xs.min() > 60  # the climb is over the shed, east
    assert ring.floor_z_m[lifted].max() >= 4.0 + V.vertical_clearance_m


def test_the_standoff_comes_from_the_ground_sample_distance() -> None:
    camera = Camera(70.0, 55.0)
    r = InspectRequest(start_m=(0, 0), building_m=(1, 1), camera=camera, gsd_m=0.005)
    # 4000 pixels of 5 mm across the picture: 20 m wide at the wall.
    assert camera.footprint_m(r.standoff())[0] == pytest.approx(20.0)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"building_m": None}, "--building X,Y or --footprint"),
        ({"standoff_m": 10.0, "gsd_m": 0.01}, "one or the other"),
        ({"standoff_m": -1.0}, "--standoff -1.0"),
        ({"bottom_m": 0.0}, "--bottom 0.0"),
        ({"front_overlap": 1.0}, "front overlap"),
    ],
)
def test_inspect_requests_refuse_what_cannot_be_flown(
    kwargs: dict[str, object], words: str
) -> None:
    base: dict[str, object] = {"start_m": (0.0, 0.0), "building_m": (1.0, 1.0)}
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        InspectRequest(**{**base, **kwargs})  # type: ignore[arg-type]


def test_a_point_off_every_building_names_its_height() -> None:
    m, _ = _box_map(10, 10, 12.0, 20)
    with pytest.raises(InputError, match=r"no building there \(0.0 m high"):
        find_building(m, InspectRequest(start_m=(0, 0), building_m=(2.0, 2.0)))
