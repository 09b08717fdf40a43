"""A nadir camera: its ground footprint at a height, the lane spacing and the trigger distance."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scoutgcs.config import CAMERA_HFOV_DEG, CAMERA_VFOV_DEG, NAMED_CAMERAS_MM
from scoutgcs.errors import ConfigError
from scoutgcs.trajectory import FloatArray


@dataclass(frozen=True)
class Camera:
    """Fields of view of a camera looking straight down; ``hfov_deg`` lies across track."""

    hfov_deg: float = CAMERA_HFOV_DEG
    vfov_deg: float = CAMERA_VFOV_DEG

    def __post_init__(self) -> None:
        for name in ("hfov_deg", "vfov_deg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0 < value < 180):
                raise ConfigError(f"camera {name} must be in (0, 180) degrees, got {value}")

    @classmethod
    def named(cls, name: str) -> Camera:
        """A camera from the table in config (sensor and focal length in millimetres)."""
        try:
            width_mm, height_mm, focal_mm = NAMED_CAMERAS_MM[name.lower()]
        except KeyError:
            known = ", ".join(sorted(NAMED_CAMERAS_MM))
            raise ConfigError(f"camera {name!r} is not one of {known}") from None
        return cls(
            math.degrees(2 * math.atan(width_mm / (2 * focal_mm))),
            math.degrees(2 * math.atan(height_mm / (2 * focal_mm))),
        )

    def footprint_m(self, height_m: float) -> tuple[float, float]:
        """Ground footprint (across track, along track) in metres from ``height_m`` above ground."""
        return (
            2 * height_m * math.tan(math.radians(self.hfov_deg) / 2),
            2 * height_m * math.tan(math.radians(self.vfov_deg) / 2),
        )

    def footprints_m(self, heights_m: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`footprint_m` for an array of heights (across, along), in metres."""
        h = np.asarray(heights_m, dtype=np.float64)
        return (
            2 * h * math.tan(math.radians(self.hfov_deg) / 2),
            2 * h * math.tan(math.radians(self.vfov_deg) / 2),
        )


def check_overlap(value: float, name: str) -> float:
    """An overlap fraction in [0, 1) (1 would need lanes or pictures zero metres apart)."""
    if not (math.isfinite(value) and 0 <= value < 1):
        raise ConfigError(f"{name} must be a fraction in [0, 1), got {value}")
    return value


def lane_spacing_m(camera: Camera, height_m: float, side_overlap: float) -> float:
    """Distance between neighbouring lanes for ``side_overlap`` at ``height_m``."""
    return camera.footprint_m(height_m)[0] * (1 - check_overlap(side_overlap, "side overlap"))


def trigger_distance_m(camera: Camera, height_m: float, front_overlap: float) -> float:
    """Distance between pictures along a lane for ``front_overlap`` at ``height_m``."""
    return camera.footprint_m(height_m)[1] * (1 - check_overlap(front_overlap, "front overlap"))
