"""Plan pictures are real, non-empty PNGs that show the paths in their colours."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from PIL import Image

from scoutgcs.app.render import AltitudeProfile, PlanPicture, draw_plan, render_plan
from scoutgcs.errors import InputError
from scoutgcs.trajectory import GridSpec


def _picture(paths: dict[str, np.ndarray] | None = None) -> PlanPicture:
    heights = np.zeros((60, 40))
    heights[20:30, 10:30] = 25.0
    heights[40:45, 5:10] = np.inf  # an unbounded 2D obstacle must still be drawable
    default = np.array([[2.0, 2.0, 35.0], [35.0, 35.0, 36.0], [58.0, 38.0, 35.0]])
    seed = np.array([[2.0, 2.0, 35.0], [58.0, 38.0, 35.0]])
    distance = np.linspace(0.0, 70.0, 71)
    return PlanPicture(
        grid=GridSpec((60, 40), 1.0),
        heightmap_m=heights,
        inflated=np.pad(heights > 0, 0),
        paths={"default": default, "seed": seed} if paths is None else paths,
        start_m=(2.0, 2.0, 35.0),
        target_m=(58.0, 38.0, 35.0),
        profile=AltitudeProfile(distance, np.full(71, 5.0), 120.0, 35.0),
        title="unit test",
    )


def _has_colour(img: Image.Image, rgb: tuple[int, int, int], tol: int = 40) -> bool:
    pixels = np.asarray(img.convert("RGB"), dtype=np.int32)
    return bool((np.abs(pixels - np.array(rgb)).max(axis=2) < tol).sum() > 50)


def test_render_writes_a_png_showing_both_paths(tmp_path):
    out = render_plan(_picture(), tmp_path / "plan.png")
    img = Image.open(out)
    assert img.format == "PNG"
    assert img.size[0] > 1000 and img.size[1] > 600
    assert _has_colour(img, (0xD6, 0x27, 0x28))  # default path red
    assert _has_colour(img, (0x1F, 0x77, 0xB4))  # seed path blue


def test_render_without_seed_path_has_no_seed_colour(tmp_path):
    pic = _picture()
    only_default = _picture({"default": pic.paths["default"]})
    img = Image.open(render_plan(only_default, tmp_path / "plan.png"))
    assert not _has_colour(img, (0x1F, 0x77, 0xB4), tol=20)


def test_render_refuses_a_non_png_name_and_writes_nothing(tmp_path):
    with pytest.raises(InputError, match="png"):
        render_plan(_picture(), tmp_path / "plan.jpg")
    assert list(tmp_path.iterdir()) == []


def test_render_refuses_a_picture_without_paths(tmp_path):
    with pytest.raises(InputError, match="no path"):
        render_plan(_picture({}), tmp_path / "plan.png")


# --- what each view shows (read from the figure, not from pixels) -------------------------------


@pytest.fixture
def figure_of() -> Iterator[Callable[[PlanPicture], Any]]:
    import matplotlib.pyplot as plt

    drawn: list[Any] = []

    def draw(pic: PlanPicture) -> Any:
        fig = draw_plan(pic)
        fig.canvas.draw()  # lay out, so that bounding boxes are final
        drawn.append(fig)
        return fig

    yield draw
    for fig in drawn:
        plt.close(fig)


def _views(fig: Any) -> tuple[Any, Any, Any]:
    plain = [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.name != "3d"]
    (three_d,) = [ax for ax in fig.axes if ax.name == "3d"]
    top = [ax for ax in plain if ax.get_title() == "Map from above"]
    profile = [ax for ax in plain if ax.get_title() == "Altitude profile"]
    return top[0], three_d, profile[0]


def _legend_texts(ax: Any) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _wall_picture() -> PlanPicture:
    heights = np.zeros((60, 40))
    heights[20:30, 10:30] = np.inf  # a 2D map: walls only
    path = np.array([[2.0, 2.0, 35.0], [40.0, 5.0, 35.0], [58.0, 38.0, 35.0]])
    return PlanPicture(
        grid=GridSpec((60, 40), 1.0),
        heightmap_m=heights,
        inflated=heights > 0,
        paths={"default": path},
        start_m=(2.0, 2.0, 35.0),
        target_m=(58.0, 38.0, 35.0),
        profile=AltitudeProfile(np.linspace(0, 70, 71), np.full(71, 5.0), 120.0, 35.0),
    )


def test_a_2d_map_is_drawn_as_walls_without_a_height_bar_or_towers(figure_of: Any) -> None:
    fig = figure_of(_wall_picture())
    top, three_d, _ = _views(fig)
    assert not [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert "wall (2D map: unbounded height)" in _legend_texts(top)
    # No surface stands up from the ground: the walls lie on it as their footprint.
    kinds = [type(c).__name__ for c in three_d.collections]
    assert "Poly3DCollection" not in kinds and "QuadContourSet3D" in kinds


def test_a_height_map_keeps_its_height_bar(figure_of: Any) -> None:
    fig = figure_of(_picture())
    assert [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    _, three_d, _ = _views(fig)
    assert "Poly3DCollection" in [type(c).__name__ for c in three_d.collections]


def test_legends_sit_outside_the_map_and_the_profile(figure_of: Any) -> None:
    fig = figure_of(_picture())
    top, _, profile = _views(fig)
    renderer = fig.canvas.get_renderer()
    for ax in (top, profile):
        legend_box = ax.get_legend().get_window_extent(renderer)
        assert not legend_box.overlaps(ax.get_window_extent(renderer)), ax.get_title()


def test_start_target_and_via_markers_are_never_clipped_at_the_map_edge(figure_of: Any) -> None:
    pic = dataclasses.replace(_picture(), start_m=(0.0, 0.0, 35.0), via_m=((30.0, 39.9),))
    top, _, _ = _views(figure_of(pic))
    markers = {line.get_label(): line for line in top.get_lines()}
    for label in ("start", "target", "via point"):
        assert markers[label].get_clip_on() is False, label
    assert markers["via point"].get_xydata().tolist() == [[30.0, 39.9]]


def test_the_geofence_is_drawn_on_the_map(figure_of: Any) -> None:
    boundary = np.array([[2.0, 2.0], [58.0, 2.0], [58.0, 38.0], [2.0, 38.0]])
    exclusion = np.array([[20.0, 10.0], [30.0, 10.0], [30.0, 30.0], [20.0, 30.0]])
    pic = dataclasses.replace(
        _picture(), fence_boundary_m=boundary, fence_exclusions_m=(exclusion,)
    )
    top, _, _ = _views(figure_of(pic))
    lines = {line.get_label(): line.get_xydata() for line in top.get_lines()}
    ring = lines["geofence (stay inside)"]
    assert ring.tolist() == [*boundary.tolist(), boundary[0].tolist()]
    assert "geofence exclusion" in lines


def test_the_profile_shows_the_take_off_climb_and_the_landing(figure_of: Any) -> None:
    _, _, profile = _views(figure_of(_picture({"default": _picture().paths["default"]})))
    verticals = [
        line.get_xydata()
        for line in profile.get_lines()
        if len(line.get_xydata()) == 2 and line.get_xydata()[0, 0] == line.get_xydata()[1, 0]
    ]
    starts = sorted(tuple(v[:, 1]) for v in verticals)
    assert (0.0, 35.0) in starts and (35.0, 0.0) in starts  # up from the ground, down to it


def test_the_3d_view_has_a_ground_track_under_each_path(figure_of: Any) -> None:
    pic = _picture()
    _, three_d, _ = _views(figure_of(pic))
    tracks = [line for line in three_d.get_lines() if np.allclose(line.get_data_3d()[2], 0.0)]
    drawn_xy = [np.column_stack(line.get_data_3d()[:2]).tolist() for line in tracks]
    for path in pic.paths.values():
        assert path[:, :2].tolist() in drawn_xy


# --- pictures that tell the truth over terrain, and task pictures --------------------------------


def _terrain_picture() -> PlanPicture:
    ground = np.tile(np.linspace(0.0, 60.0, 60)[:, None], (1, 40))  # rises 60 m to the east
    heights = np.zeros((60, 40))
    heights[45:50, 15:25] = 20.0  # a 20 m building high on the slope
    path = np.array([[2.0, 20.0, 35.0], [30.0, 20.0, 70.0], [58.0, 20.0, 100.0]])
    distance = np.linspace(0.0, 56.0, 57)
    return PlanPicture(
        grid=GridSpec((60, 40), 1.0),
        heightmap_m=heights,
        inflated=heights > 0,
        paths={"default": path},
        start_m=(2.0, 20.0, 35.0),
        target_m=(58.0, 20.0, 100.0),
        profile=AltitudeProfile(distance, np.full(57, 5.0), 120.0, 35.0),
        ground_m=ground,
    )


def test_the_3d_view_stands_the_buildings_on_the_terrain_and_the_track_on_the_ground(
    figure_of: Any,
) -> None:
    pic = _terrain_picture()
    _, three_d, _ = _views(figure_of(pic))
    (surface,) = [c for c in three_d.collections if type(c).__name__ == "Poly3DCollection"]
    z = np.concatenate([np.asarray(face)[:, 2] for face in surface._faces])
    # The roof stands on the slope (about 46-49 m of ground plus 20 m), not on a flat plane.
    assert np.nanmax(z) > 60.0 and np.nanmin(z) < 5.0
    track = next(line for line in three_d.get_lines() if line.get_linestyle() == ":")
    x, _, zt = track.get_data_3d()
    assert np.allclose(zt, np.interp(x, np.arange(60) + 0.5, pic.ground_m[:, 0]), atol=1.0)


def test_obstacle_colours_are_apart_from_the_hillshade_greys(figure_of: Any) -> None:
    fig = figure_of(_terrain_picture())
    (bar,) = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    cmap = bar.collections[0].cmap if bar.collections else bar.images[0].cmap
    rgb = np.asarray([cmap(t)[:3] for t in np.linspace(0.0, 1.0, 9)])
    assert (rgb.max(axis=1) - rgb.min(axis=1)).min() > 0.2  # no grey anywhere on the scale


def _task(sites_visited: list[int], work: bool) -> Any:
    from scoutgcs.app.render_tasks import TaskFlightPicture, TaskPicture

    sites = np.array([[10.0, 10.0], [50.0, 10.0], [30.0, 35.0]])
    order = sites[sites_visited]
    path = np.column_stack([np.vstack([[2.0, 2.0], order, [2.0, 2.0]]), np.full(5, 35.0)])
    flight = TaskFlightPicture(
        "vehicle 1",
        path,
        (work,) * 4,
        order,
        tuple(str(i + 1) for i in sites_visited),
    )
    ground = np.tile(np.linspace(0.0, 30.0, 60)[:, None], (1, 40))
    return TaskPicture(
        grid=GridSpec((60, 40), 1.0),
        heightmap_m=np.zeros((60, 40)),
        too_tall=None,
        flights=(flight,),
        launches_m=((2.0, 2.0),),
        ground_m=ground,
    )


def test_task_sites_are_numbered_as_the_summary_numbers_them_and_titles_say_what_is_drawn() -> None:
    import matplotlib.pyplot as plt

    from scoutgcs.app.render_tasks import draw_task

    fig = draw_task(_task([2, 0, 1], work=False))
    try:
        top, profile = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        numbers = [t.get_text() for t in top.texts]
        assert numbers == ["3", "1", "2"]  # visiting order, each with its input number
        assert "camera on" not in top.get_title() and "sites numbered" in top.get_title()
        assert profile.get_title() == "Altitude profile"
        assert any(c.get_label() == "ground" for c in profile.collections)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        assert (
            not top.get_legend()
            .get_window_extent(renderer)
            .overlaps(top.get_window_extent(renderer))
        )
    finally:
        plt.close(fig)
    fig = draw_task(_task([0, 1, 2], work=True))
    try:
        top = next(ax for ax in fig.axes if ax.get_label() != "<colorbar>")
        assert "solid: camera on" in top.get_title()
    finally:
        plt.close(fig)
