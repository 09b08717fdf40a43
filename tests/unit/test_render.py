"""Plan pictures are real, non-empty PNGs that show the paths in their colours."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from scoutgcs.app.render import AltitudeProfile, PlanPicture, render_plan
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
