"""Map sources: every loader, the writer, the built-ins, and every kind of bad input."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy import ndimage

from scoutgcs.config import CITY_STREET_M, FREE_P, MESH_MARGIN_M, OCCUPIED_P
from scoutgcs.errors import MapError
from scoutgcs.maps import load_map, map_summary, save_npz
from scoutgcs.maps.builtin import city_block, random_grid
from scoutgcs.maps.grid import occupancy_map
from scoutgcs.maps.mesh import box_city_heightmap, box_city_mesh, export_mesh, mesh_to_map
from scoutgcs.planning.geometry import footprint, inflate
from scoutgcs.trajectory import GridSpec
from tests.strategies import height_columns

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"


def _npz(path: Path, **arrays: object) -> Path:
    np.savez(path, **arrays)  # type: ignore[arg-type]
    return path


# --- grid files -----------------------------------------------------------------------------------


@settings(max_examples=40)
@given(occ=height_columns(), z_res=st.sampled_from([0.5, 1.0, 3.0]))
def test_3d_grid_height_is_the_top_of_its_highest_solid_cell(occ: np.ndarray, z_res: float) -> None:
    m = occupancy_map(occ, 1.0, z_resolution_m=z_res)
    for ix in range(occ.shape[0]):
        for iy in range(occ.shape[1]):
            solid = [iz for iz in range(occ.shape[2]) if occ[ix, iy, iz] > FREE_P]
            expected = (max(solid) + 1) * z_res if solid else 0.0
            assert m.heightmap_m[ix, iy] == pytest.approx(expected)
    assert m.unknown is not None
    np.testing.assert_array_equal(m.unknown, (occ > FREE_P) & (occ < OCCUPIED_P))


def test_2d_occupancy_is_unbounded_where_occupied_or_unknown() -> None:
    occ = np.array([[0.0, 0.2, 0.3], [0.64, 0.65, 1.0]])
    m = occupancy_map(occ, 2.0)
    assert not m.has_heights
    np.testing.assert_array_equal(np.isinf(m.heightmap_m), [[0, 0, 1], [1, 1, 1]])
    np.testing.assert_array_equal(m.unknown, [[0, 0, 1], [1, 0, 0]])


def test_a_map_never_changes_when_the_callers_array_does() -> None:
    occ = np.zeros((3, 3))
    m = occupancy_map(occ, 1.0)
    occ[1, 1] = 1.0
    assert m.occupancy is not None and m.occupancy[1, 1] == 0.0
    assert not np.isinf(m.heightmap_m).any()
    with pytest.raises(ValueError):
        m.occupancy[0, 0] = 1.0  # type: ignore[index]


def test_a_png_map_holds_its_probabilities_once(tmp_path: Path) -> None:
    """The loader hands its fresh array over: the map shares it instead of copying it again."""
    path = tmp_path / "grey.png"
    Image.fromarray(np.array([[0, 128, 255]], dtype=np.uint8), "L").save(path)
    m = load_map(path)
    assert m.occupancy is not None
    np.testing.assert_allclose(m.occupancy[:, 0], [1.0, 1 - 128 / 255, 0.0])
    assert m.occupancy.base is None or not m.occupancy.base.flags.writeable
    again = occupancy_map(m.occupancy, 1.0)
    assert again.occupancy is m.occupancy


def test_layered_npz_fixture_reads_heights_origin_and_unknown() -> None:
    m = load_map(DATA / "layers.npz")
    assert m.grid.origin_m == (100.0, -50.0)
    assert m.z_resolution_m == 2.0
    assert m.heightmap_m[1, 1] == 6.0 and m.heightmap_m[2, 0] == 2.0
    assert m.heightmap_m[3, 2] == 10.0  # the unknown top layer counts as solid
    assert m.unknown is not None and bool(m.unknown[3, 2, 4])


def test_png_row_zero_is_the_north_edge_and_grey_is_unknown() -> None:
    m = load_map(str(DATA / "tiny.png"))
    assert m.shape == (6, 4)
    blocked = np.isinf(m.heightmap_m)
    assert {tuple(c) for c in np.argwhere(blocked).tolist()} == {(0, 3), (2, 2), (5, 0)}
    assert m.unknown is not None
    assert {tuple(c) for c in np.argwhere(m.unknown).tolist()} == {(5, 0)}


def test_png_resolution_can_be_chosen(tmp_path: Path) -> None:
    path = tmp_path / "wall.png"
    Image.fromarray(np.array([[0, 255, 255]], dtype=np.uint8), "L").save(path)
    m = load_map(path, resolution_m=0.5)
    assert m.grid.extent_m == (1.5, 0.5)
    assert bool(np.isinf(m.heightmap_m[0, 0]))


def test_npy_is_bare_occupancy_at_one_metre(tmp_path: Path) -> None:
    path = tmp_path / "grid.npy"
    np.save(path, np.eye(3, dtype=bool))
    m = load_map(path)
    assert m.resolution_m == 1.0 and not m.has_heights
    np.testing.assert_array_equal(np.isinf(m.heightmap_m), np.eye(3, dtype=bool))
    assert load_map(path, resolution_m=2.0).grid.extent_m == (6.0, 6.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda: occupancy_map(np.random.default_rng(1).random((5, 4, 3)), 0.5, z_resolution_m=2.0),
        lambda: occupancy_map(np.random.default_rng(2).random((5, 4)), 2.0, origin_m=(3.0, -4.0)),
        lambda: city_block(60.0, seed=3),
    ],
    ids=["3d", "2d", "heightmap"],
)
def test_save_npz_then_load_gives_the_same_map(tmp_path: Path, make: object) -> None:
    m = make()  # type: ignore[operator]
    path = tmp_path / "map.npz"
    save_npz(path, m)
    back = load_map(path)
    np.testing.assert_array_equal(back.heightmap_m, m.heightmap_m)
    assert back.grid == m.grid
    assert back.z_resolution_m == m.z_resolution_m
    assert back.has_heights == m.has_heights
    assert [p.name for p in tmp_path.iterdir()] == ["map.npz"]  # no temp file left behind


def test_save_npz_keeps_a_2d_map_without_occupancy_unbounded(tmp_path: Path) -> None:
    m = random_grid(20.0, seed=4)
    bare = type(m)(grid=m.grid, heightmap_m=m.heightmap_m, has_heights=False)
    save_npz(tmp_path / "r.npz", bare)
    np.testing.assert_array_equal(load_map(tmp_path / "r.npz").heightmap_m, m.heightmap_m)


def test_npz_stating_another_resolution_is_not_resampled(tmp_path: Path) -> None:
    path = _npz(tmp_path / "m.npz", heightmap_m=np.zeros((2, 2)), resolution_m=1.0)
    with pytest.raises(MapError, match=r"cannot be resampled to 2\.0 m"):
        load_map(path, resolution_m=2.0)


# --- bad input: one line naming the file and the problem ------------------------------------------


def _bad_files(tmp: Path) -> dict[str, tuple[Path, str]]:
    hm = np.zeros((3, 3))
    corrupt = tmp / "corrupt.npz"
    corrupt.write_bytes(b"this is not a zip archive")
    bad_png = tmp / "bad.png"
    bad_png.write_bytes(b"\x89PNG not really")
    npy_named_npz = tmp / "bare.npz"
    with npy_named_npz.open("wb") as fh:
        np.save(fh, np.zeros((3, 3)))
    folder = tmp / "folder.npz"
    folder.mkdir()
    return {
        "missing": (tmp / "nope.npz", "not found"),
        "suffix": (tmp / "map.xyz", "unknown map type '.xyz'"),
        "corrupt": (corrupt, "not a readable .npz"),
        "bad png": (bad_png, "not a readable image"),
        "npy named npz": (npy_named_npz, "not a zip archive"),
        "directory": (folder, "is a directory"),
        "1d": (_npz(tmp / "a.npz", occupancy=np.zeros(4), resolution_m=1.0), "got shape (4,)"),
        "4d": (_npz(tmp / "b.npz", occupancy=np.zeros((2, 2, 2, 2)), resolution_m=1.0), "3D"),
        "strings": (
            _npz(tmp / "c.npz", occupancy=np.array([["a", "b"]]), resolution_m=1.0),
            "dtype <U1",
        ),
        "nan": (
            _npz(tmp / "d.npz", occupancy=np.array([[np.nan, 0]]), resolution_m=1.0),
            "NaN or infinite",
        ),
        "inf height": (
            _npz(tmp / "e.npz", heightmap_m=np.array([[np.inf, 0]]), resolution_m=1.0),
            "NaN or infinite",
        ),
        "p > 1": (
            _npz(tmp / "f.npz", occupancy=np.array([[0.5, 1.5]]), resolution_m=1.0),
            "must lie in [0, 1]",
        ),
        "p < 0": (
            _npz(tmp / "g.npz", occupancy=np.array([[-0.1, 0]]), resolution_m=1.0),
            "must lie in [0, 1]",
        ),
        "zero res": (_npz(tmp / "h.npz", heightmap_m=hm, resolution_m=0.0), "positive"),
        "bad z res": (
            _npz(
                tmp / "i.npz", occupancy=np.zeros((2, 2, 2)), resolution_m=1.0, z_resolution_m=-1.0
            ),
            "z_resolution_m must be a positive",
        ),
        "no res": (_npz(tmp / "j.npz", heightmap_m=hm), "missing 'resolution_m'"),
        "both": (
            _npz(tmp / "k.npz", heightmap_m=hm, occupancy=hm, resolution_m=1.0),
            "exactly one of",
        ),
        "neither": (_npz(tmp / "l.npz", resolution_m=1.0), "exactly one of"),
        "extra key": (_npz(tmp / "m.npz", heightmap_m=hm, resolution_m=1.0, junk=hm), "junk"),
        "origin": (
            _npz(tmp / "n.npz", heightmap_m=hm, resolution_m=1.0, origin_m=np.zeros(3)),
            "origin_m must be two",
        ),
        "negative height": (
            _npz(tmp / "o.npz", heightmap_m=-np.ones((2, 2)), resolution_m=1.0),
            ">= 0 m",
        ),
        "empty array": (
            _npz(tmp / "p.npz", heightmap_m=np.zeros((0, 3)), resolution_m=1.0),
            "empty",
        ),
        "empty mesh": (DATA / "empty.obj", "empty"),
        "open mesh": (DATA / "open_box.stl", "not watertight"),
    }


BAD_FILE_CASES = [
    "missing", "suffix", "corrupt", "bad png", "npy named npz", "directory", "1d", "4d",
    "strings", "nan", "inf height", "p > 1",
    "p < 0", "zero res", "bad z res", "no res", "both", "neither", "extra key", "origin",
    "negative height", "empty array", "empty mesh", "open mesh",
]  # fmt: skip


@pytest.mark.parametrize("case", BAD_FILE_CASES)
def test_bad_map_file_is_one_line_map_error_naming_the_file(tmp_path: Path, case: str) -> None:
    path, problem = _bad_files(tmp_path)[case]
    with pytest.raises(MapError) as info:
        load_map(path)
    message = str(info.value)
    assert str(path) in message
    assert problem in message
    assert "\n" not in message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("source", "problem"),
    [
        ("builtin:nowhere", "unknown built-in map 'nowhere'"),
        ("builtin:city-block?colour=red", "unknown option 'colour'"),
        ("builtin:city-block?fill=0.3", "unknown option 'fill'"),
        ("builtin:city-block?size=big", "option size must be a number"),
        ("builtin:city-block?size=-5", "option size must be > 0"),
        ("builtin:random?fill=1.5", "option fill must be in (0, 0.9]"),
        ("builtin:random?seed=x", "option seed must be a whole number"),
        ("builtin:random?seed=-1", "option seed must be >= 0"),
        ("builtin:random?seed", "is not key=value"),
        ("builtin:random?seed=1&seed=2", "given twice"),
        ("builtin:random?size=0.5", "smaller than one cell"),
        ("builtin:random?resolution=nan", "option resolution must be > 0"),
    ],
)
def test_bad_builtin_spec_is_one_line_map_error(source: str, problem: str) -> None:
    with pytest.raises(MapError) as info:
        load_map(source)
    assert problem in str(info.value)
    assert source in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("resolution", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_requested_resolution_is_refused(resolution: float) -> None:
    with pytest.raises(MapError, match="resolution must be a positive"):
        load_map("builtin:random", resolution_m=resolution)


# --- meshes ---------------------------------------------------------------------------------------


def test_mesh_fixture_rasterises_two_buildings_on_the_ground() -> None:
    m = load_map(f"{DATA / 'two_buildings.obj'}?margin=0")
    assert m.grid == GridSpec((20, 10), 1.0, (0.0, 0.0))
    assert m.heightmap_m[3, 5] == pytest.approx(12.0)
    assert m.heightmap_m[12, 4] == pytest.approx(40.0)
    assert m.heightmap_m[8, 5] == 0.0 and m.heightmap_m[0, 0] == 0.0
    assert m.occupied_fraction == pytest.approx((4 * 6 + 8 * 4) / 200)


def test_mesh_heights_are_above_its_lowest_point_and_origin_is_its_corner() -> None:
    mesh = box_city_mesh(np.array([[0.0, 0.0, 4.0, 2.0, 10.0], [4.0, 0.0, 6.0, 2.0, 3.0]]))
    mesh.apply_translation((500.0, 200.0, 80.0))  # a site 80 m above sea level
    m = mesh_to_map(mesh, 1.0)
    assert m.grid.origin_m == (500.0, 200.0) and m.shape == (6, 2)
    np.testing.assert_allclose(m.heightmap_m[:, 0], [10, 10, 10, 10, 3, 3])


def test_mesh_roof_at_a_round_height_reads_exactly_that_height() -> None:
    # A 30 m roof at a site 487.3 m up: float noise must not make the band rule flip at 30 m.
    mesh = box_city_mesh(np.array([[3.0, 7.0, 41.0, 29.0, 30.0]]), ground_m=(0, 0, 50, 40))
    mesh.apply_translation((0.0, 0.0, 487.3))
    m = mesh_to_map(mesh, 1.0)
    roof = m.heightmap_m[m.heightmap_m > 0]
    assert roof.size > 0 and np.all(roof == 30.0)
    blocked = footprint(m, "band", band_top_m=35.0, vertical_clearance_m=5.0)
    assert not blocked.any()


def test_mesh_winding_does_not_change_the_map() -> None:
    mesh = box_city_mesh(np.array([[1.0, 1.0, 3.0, 4.0, 7.0]]), ground_m=(0, 0, 5, 5))
    before = mesh_to_map(mesh, 0.5).heightmap_m
    mesh.invert()
    np.testing.assert_allclose(mesh_to_map(mesh, 0.5).heightmap_m, before)


def _on_box_edge(boxes: np.ndarray, grid: GridSpec) -> np.ndarray:
    """Cells whose centre lies on the outline of some box (where point sampling is ambiguous)."""
    cx = grid.origin_m[0] + (np.arange(grid.shape[0]) + 0.5) * grid.resolution_m
    cy = grid.origin_m[1] + (np.arange(grid.shape[1]) + 0.5) * grid.resolution_m
    x, y = np.meshgrid(cx, cy, indexing="ij")
    edge = np.zeros(grid.shape, dtype=bool)
    for x0, y0, x1, y1, _ in boxes:
        inside = (x >= x0 - 1e-9) & (x <= x1 + 1e-9) & (y >= y0 - 1e-9) & (y <= y1 + 1e-9)
        on_x = np.isclose(x, x0) | np.isclose(x, x1)
        on_y = np.isclose(y, y0) | np.isclose(y, y1)
        edge |= inside & (on_x | on_y)
    return edge


BOXES = st.lists(
    st.tuples(
        st.integers(0, 30),
        st.integers(0, 30),
        st.integers(1, 12),
        st.integers(1, 12),
        st.integers(1, 90),
    ).map(lambda b: (b[0] / 2, b[1] / 2, b[0] / 2 + b[2] / 2, b[1] / 2 + b[3] / 2, float(b[4]))),
    min_size=1,
    max_size=6,
)


@settings(max_examples=15)
@given(boxes=BOXES)
def test_box_city_from_npz_and_from_obj_agree_except_on_building_edges(
    tmp_path_factory: pytest.TempPathFactory, boxes: list[tuple[float, ...]]
) -> None:
    # Both rasterisations sample heights at cell centres. A centre exactly on a box's outline is
    # inside the closed mesh (the rasteriser keeps edges) but outside the half-open box test, so
    # those cells, and only those, may differ.
    arr = np.array(boxes)
    tmp = tmp_path_factory.mktemp("city")
    grid = GridSpec((24, 24), 1.0)
    save_npz(tmp / "city.npz", type(city_block(10.0))(grid, box_city_heightmap(arr, grid)))
    export_mesh(box_city_mesh(arr, ground_m=(0.0, 0.0, 24.0, 24.0)), tmp / "city.obj")
    from_npz, from_obj = load_map(tmp / "city.npz"), load_map(f"{tmp / 'city.obj'}?margin=0")
    assert from_obj.grid == from_npz.grid
    differs = ~np.isclose(from_npz.heightmap_m, from_obj.heightmap_m, atol=1e-6)
    assert not np.any(differs & ~_on_box_edge(arr, grid))


def test_touching_and_coinciding_buildings_are_still_closed_solids(tmp_path: Path) -> None:
    boxes = np.array(
        [[0.0, 0.0, 2.0, 2.0, 5.0], [2.0, 0.0, 4.0, 2.0, 8.0], [0.0, 0.0, 2.0, 2.0, 5.0]]
    )
    export_mesh(box_city_mesh(boxes), tmp_path / "row.stl")
    m = load_map(f"{tmp_path / 'row.stl'}?margin=0")
    np.testing.assert_allclose(m.heightmap_m[:, 0], [5, 5, 8, 8])


def test_a_mesh_map_has_a_margin_of_ground_around_the_mesh_by_default() -> None:
    m = load_map(DATA / "two_buildings.obj")  # the mesh spans x 0..20, y 0..10
    margin = MESH_MARGIN_M
    assert m.grid == GridSpec((20 + 2 * int(margin), 10 + 2 * int(margin)), 1.0, (-margin, -margin))
    inner = load_map(f"{DATA / 'two_buildings.obj'}?margin=0")
    k = int(margin)
    np.testing.assert_array_equal(m.heightmap_m[k:-k, k:-k], inner.heightmap_m)
    assert not m.heightmap_m[:k].any() and not m.heightmap_m[:, -k:].any()  # open ground


@pytest.mark.parametrize(
    ("options", "grid"),
    [
        ("margin=2.5", GridSpec((25, 15), 1.0, (-2.5, -2.5))),
        ("extent=-5,-5,45,15", GridSpec((50, 20), 1.0, (-5.0, -5.0))),
        ("extent=5,0,15,10", GridSpec((10, 10), 1.0, (5.0, 0.0))),  # a crop of the mesh
    ],
)
def test_a_mesh_map_takes_its_margin_or_extent_from_the_options(
    options: str, grid: GridSpec
) -> None:
    m = load_map(f"{DATA / 'two_buildings.obj'}?{options}")
    assert m.grid == grid and m.source.endswith(f"two_buildings.obj?{options}")
    whole = load_map(f"{DATA / 'two_buildings.obj'}?margin=0")
    centre = np.array([[12.5, 4.5]])  # inside the 40 m building in every map above
    (ix, iy), (jx, jy) = m.grid.metres2cell(centre)[0], whole.grid.metres2cell(centre)[0]
    assert m.heightmap_m[ix, iy] == whole.heightmap_m[jx, jy] == pytest.approx(40.0)


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ("margin=-1", "margin '-1': expected metres >= 0"),
        ("extent=0,0,10", "expected X0,Y0,X1,Y1"),
        ("extent=10,0,0,10", "expected finite X0 < X1"),
        ("margin=1&extent=0,0,1,1", "not both"),
        ("size=3", "unknown mesh option 'size'"),
    ],
)
def test_bad_mesh_options_are_one_line_map_errors(options: str, needle: str) -> None:
    with pytest.raises(MapError, match=re.escape(needle)):
        load_map(f"{DATA / 'two_buildings.obj'}?{options}")


def test_options_after_a_grid_file_are_refused(tmp_path: Path) -> None:
    path = _npz(tmp_path / "g.npz", occupancy=np.zeros((3, 3)), resolution_m=1.0)
    with pytest.raises(MapError, match="read only for meshes"):
        load_map(f"{path}?margin=3")


@pytest.mark.parametrize("suffix", [".stl", ".ply", ".glb", ".off"])
def test_every_mesh_format_loads_the_same_heights(tmp_path: Path, suffix: str) -> None:
    reference = load_map(DATA / "two_buildings.obj")
    mesh = trimesh.load(DATA / "two_buildings.obj", force="mesh")
    export_mesh(mesh, tmp_path / f"city{suffix}")
    m = load_map(tmp_path / f"city{suffix}")
    np.testing.assert_allclose(m.heightmap_m, reference.heightmap_m, atol=1e-5)


# --- built-ins ------------------------------------------------------------------------------------


def test_city_block_is_deterministic_per_seed() -> None:
    a, b, c = load_map("builtin:city-block"), load_map("builtin:city-block"), city_block(seed=1)
    np.testing.assert_array_equal(a.heightmap_m, b.heightmap_m)
    assert not np.array_equal(a.heightmap_m, c.heightmap_m)
    assert a.shape == (220, 220) and a.has_heights


def test_city_block_has_mostly_low_buildings_and_a_few_towers() -> None:
    m = city_block(600.0, seed=2)
    heights = m.heightmap_m[m.heightmap_m > 0]
    assert np.mean(heights < 30.0) > 0.8
    assert np.any((heights >= 70.0) & (heights <= 90.0))
    # So the band projection overflies most of the city.
    assert footprint(m, "band").sum() < 0.3 * footprint(m, "all").sum()


@pytest.mark.parametrize("seed", [0, 5])
def test_city_block_streets_stay_connected_after_inflation(seed: int) -> None:
    m = city_block(300.0, seed=seed)
    free = ~inflate(footprint(m, "all"), m.resolution_m, 1.0)
    labels, _ = ndimage.label(free)
    street = np.zeros(m.shape, dtype=bool)
    edge = int(CITY_STREET_M / 2)
    street[:, edge] = street[edge, :] = True  # the street along the south and west edges
    street_labels = set(labels[street & free].tolist())
    assert len(street_labels) == 1
    assert street_labels != {0}
    # Every street crossing in the grid is in that one component.
    assert np.all(labels[edge::50, edge::50] == street_labels.pop())


def test_city_block_options_set_size_and_resolution() -> None:
    m = load_map("builtin:city-block?size=100&seed=3&resolution=2")
    assert m.shape == (50, 50) and m.resolution_m == 2.0
    assert load_map("builtin:city-block?size=100", resolution_m=0.5).shape == (200, 200)


def test_random_map_is_seeded_and_about_a_quarter_blocked() -> None:
    a = load_map("builtin:random?seed=7")
    b = load_map("builtin:random?seed=7")
    np.testing.assert_array_equal(a.heightmap_m, b.heightmap_m)
    assert not a.has_heights
    assert 0.25 <= a.occupied_fraction < 0.25 + 0.12**2 + 0.01
    assert load_map("builtin:random?seed=7&fill=0.1&size=50").occupied_fraction < 0.2


def test_map_summary_reports_unbounded_heights_of_2d_maps() -> None:
    summary = map_summary(load_map("builtin:random?size=30"))
    assert summary["kind"] == "2D" and summary["max_height_m"] is None
    assert summary["shape"] == [30, 30]


@given(
    st.text(st.characters(blacklist_characters="?\x00/", blacklist_categories=("Cs",)), min_size=1),
    st.dictionaries(
        st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8),
        st.text("0123456789.,-", max_size=12),
        max_size=4,
    ),
)
def test_options_after_a_map_name_split_off_and_parse_back(
    stem: str, options: dict[str, str]
) -> None:
    from scoutgcs.maps.registry import parse_options, split_options

    query = "&".join(f"{k}={v}" for k, v in options.items())
    name = f"no-such-dir-{stem}.obj"
    source = f"{name}?{query}" if query else name
    assert split_options(source) == (name, query)
    assert parse_options(query, source) == options
