"""The map size budget: every source is refused from its header or extent, before allocating."""

from __future__ import annotations

import re
import resource
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hostile_inputs.maps import (
    npy_header_only,
    npz_bomb,
    npz_lying_header,
    png_header_bomb,
    wide_mesh_obj,
)
from scoutgcs.config import MAX_MAP_CELLS
from scoutgcs.errors import ConfigError, MapError
from scoutgcs.maps import load_map
from scoutgcs.maps.budget import check_map_cells, map_cell_budget, map_cells, max_map_cells

ONE_LINE_BUDGET = re.compile(
    r"= [\d,.e+]+ cells \(about .* GiB to plan over\), over the map budget of [\d,]+ cells; "
    r"raise it with --max-cells N"
)


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@pytest.mark.parametrize(
    ("source", "size"),
    [
        ("builtin:city-block?size=100000", "100,000 x 100,000"),
        ("builtin:random?size=20000&resolution=0.5", "40,000 x 40,000"),
        ("builtin:city-block?size=100&resolution=1e-6", "100,000,000 x 100,000,000"),
    ],
)
def test_builtin_maps_over_the_budget_are_refused_before_building(source: str, size: str) -> None:
    before = _peak_rss_mb()
    with pytest.raises(MapError, match=re.escape(size)) as info:
        load_map(source)
    assert ONE_LINE_BUDGET.search(str(info.value)) and "\n" not in str(info.value)
    assert _peak_rss_mb() - before < 50


def test_a_128_byte_npy_header_claiming_ten_billion_cells_is_refused(tmp_path: Path) -> None:
    path = npy_header_only(tmp_path / "huge.npy", (100_000, 100_000))
    assert path.stat().st_size == 128
    with pytest.raises(MapError, match=r"huge.npy: the array's header says the map would be "
                                       r"100,000 x 100,000 = 10,000,000,000 cells"):  # fmt: skip
        load_map(path)


def test_a_3d_npy_header_counts_every_layer(tmp_path: Path) -> None:
    path = npy_header_only(tmp_path / "tall.npy", (1000, 1000, 1000))
    with pytest.raises(MapError, match=r"1,000 x 1,000 x 1,000 = 1,000,000,000 cells"):
        load_map(path)


def test_a_zip_bomb_npz_is_refused_without_expanding_it(tmp_path: Path) -> None:
    path = npz_bomb(tmp_path / "bomb.npz", 4_000_000)
    assert path.stat().st_size < 100_000  # 32 MB of zeros inside
    before = _peak_rss_mb()
    with map_cell_budget(1_000_000), pytest.raises(MapError, match=r"array 'occupancy' would be"):
        load_map(path)
    assert _peak_rss_mb() - before < 20


def test_an_npz_member_header_claiming_more_than_the_budget_is_refused(tmp_path: Path) -> None:
    path = npz_lying_header(tmp_path / "lie.npz", (100_000, 100_000))
    with pytest.raises(MapError, match=r"lie.npz: array 'occupancy' would be 100,000 x 100,000"):
        load_map(path)


def test_a_65_byte_png_claiming_100000_squared_pixels_is_one_line(tmp_path: Path) -> None:
    path = png_header_bomb(tmp_path / "bomb.png", 100_000, 100_000)
    with pytest.raises(MapError, match=r"bomb.png: the image would be 100,000 x 100,000") as info:
        load_map(path)
    assert "\n" not in str(info.value)


def test_a_png_over_pillows_own_limit_but_inside_ours_is_read_by_our_budget(tmp_path: Path) -> None:
    # Pillow would raise DecompressionBombError above 179 M pixels; the header is what we judge.
    path = png_header_bomb(tmp_path / "wide.png", 200_000, 1000)
    with pytest.raises(MapError, match=r"not a readable image"):
        load_map(path)  # inside the budget: Pillow then finds the pixel data missing


def test_a_mesh_spanning_ten_thousand_km_is_refused_before_rasterising(tmp_path: Path) -> None:
    path = wide_mesh_obj(tmp_path / "wide.obj", 1e7)
    with pytest.raises(MapError, match=r"wide.obj: the rasterised mesh would be 10,000,0\d\d x"):
        load_map(path)
    with pytest.raises(MapError, match=r"1e\+13 x 1e\+13 = 1e\+26 cells"):
        load_map(path, resolution_m=1e-6)


def test_the_budget_can_be_raised_and_lowered_for_a_block(tmp_path: Path) -> None:
    path = tmp_path / "m.npy"
    np.save(path, np.zeros((40, 30)))
    with map_cell_budget(1199), pytest.raises(MapError, match="budget of 1,199 cells"):
        load_map(path)
    with map_cell_budget(1200):
        assert load_map(path).shape == (40, 30)
    assert max_map_cells() == MAX_MAP_CELLS
    with (
        pytest.raises(ConfigError, match="--max-cells must be a whole number >= 1"),
        map_cell_budget(0),
    ):
        pass


@given(st.lists(st.floats(0.0, 1e30) | st.integers(0, 10**12), min_size=1, max_size=3))
def test_check_passes_exactly_when_the_rounded_up_cells_fit(shape: list[float]) -> None:
    cells = 1
    for s in shape:
        cells *= min(2**63, max(1, int(np.ceil(s))))  # a side is capped, so it stays printable
    assert map_cells(shape) == cells
    with map_cell_budget(10**9):
        if cells <= 10**9:
            assert check_map_cells("x", shape) == cells
        else:
            with pytest.raises(MapError):
                check_map_cells("x", shape)


def test_a_lowered_budget_holds_for_georeferenced_maps_too(tmp_path: Path) -> None:
    from scoutgcs.geodata import GeoRequest, load_georeferenced
    from tests.geotiffs import ridge_terrain, write_tif

    dsm = write_tif(tmp_path / "dsm.tif", ridge_terrain().dsm_m)
    assert load_georeferenced(dsm, GeoRequest()).grid.shape  # inside the default budget
    with map_cell_budget(1000), pytest.raises(MapError, match="over the map budget of 1,000"):
        load_georeferenced(dsm, GeoRequest())
