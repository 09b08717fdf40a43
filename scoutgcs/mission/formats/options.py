"""What a writer may be told beyond the mission itself: the loader a file is for, and the survey
area a ``.plan`` ComplexItem or a KML drawing shows.

Every field has a default that writes the file the way scoutgcs always has, so ``export`` and
callers that know nothing of these options write the same files as before.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from scoutgcs.errors import ConfigError

LOADERS = ("qgc", "mavproxy", "mp")
"""``--for`` values: QGroundControl, MAVProxy (with pymavlink and MAVSDK, which read alike), and
Mission Planner."""

HOME_LINE_LOADERS = frozenset({"qgc", "mp"})
"""Loaders that take line 0 of a QGC WPL 110 file as the home whatever it holds (QGC
``MissionController::_loadTextMissionFile``, Mission Planner); the others keep it as an item."""


@dataclass(frozen=True)
class TransectArea:
    """A transect-style job's area and the camera numbers QGC's CameraCalc keeps.

    ``outline_deg`` is the outer ring as (lat_deg, lon_deg), open (first vertex not repeated);
    ``holes_deg`` the rings inside it. ``distance_to_surface_m`` is the scouting height.
    """

    outline_deg: tuple[tuple[float, float], ...]
    holes_deg: tuple[tuple[tuple[float, float], ...], ...] = ()
    angle_deg: float = 0.0
    spacing_m: float = 0.0
    trigger_distance_m: float = 0.0
    distance_to_surface_m: float = 0.0
    kind: str = "survey"
    """QGC's complexItemType: ``survey`` (``CorridorScan`` reuses the writer later)."""

    def __post_init__(self) -> None:
        if len(self.outline_deg) < 3:
            raise ConfigError(
                f"survey area: {len(self.outline_deg)} vertices, a polygon needs at least 3"
            )


@dataclass(frozen=True)
class WriteOptions:
    """How to write a mission file; the defaults write what scoutgcs always wrote."""

    loader: str | None = None
    """``--for``: the tool a ``.waypoints`` file is for where their rules differ (line 0 of a PX4
    file); None: the default for the autopilot (:func:`scoutgcs.mission.formats.qgc_wpl.dumps`)."""
    area: TransectArea | None = None
    """The survey area: drawn in KML, and written as a QGC ComplexItem with ``qgc_complex``."""
    qgc_complex: bool = False
    """``--qgc-survey``: write the survey as a QGC ``survey`` ComplexItem in a ``.plan``."""

    def __post_init__(self) -> None:
        if self.loader is not None and self.loader not in LOADERS:
            raise ConfigError(f"--for {self.loader!r} is not one of {', '.join(LOADERS)}")
        if self.qgc_complex and self.area is None:
            raise ConfigError("--qgc-survey needs a survey area (scoutgcs survey --area ...)")


DEFAULT_OPTIONS = WriteOptions()


def qgc_grid_angle_deg(lane_angle_deg: float) -> float:
    """QGC's survey ``angle`` (lane bearing, degrees clockwise from north, 0..180) for lanes at
    ``lane_angle_deg`` (counter-clockwise from east, as the survey planner lays them)."""
    return (90.0 - lane_angle_deg) % 180.0


def transect_area_from_local(
    area_m: object,
    origin: object,
    *,
    lane_angle_deg: float,
    spacing_m: float,
    trigger_distance_m: float,
    distance_to_surface_m: float,
) -> TransectArea:
    """The :class:`TransectArea` of a local-metre shapely (Multi)Polygon: its largest part's
    outer ring and holes, in degrees (a QGC survey is one polygon)."""
    import numpy as np

    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    assert isinstance(origin, GeoOrigin)
    parts = list(getattr(area_m, "geoms", [area_m]))
    polygon = max(parts, key=lambda p: float(p.area))

    def ring_deg(ring: Any) -> tuple[tuple[float, float], ...]:
        xy = np.asarray(ring.coords, dtype=np.float64)[:-1, :2]
        lat, lon, _ = enu2geodetic(np.column_stack([xy, np.zeros(len(xy))]), origin)
        return tuple(
            (float(a), float(b))
            for a, b in zip(np.atleast_1d(lat), np.atleast_1d(lon), strict=True)
        )

    return TransectArea(
        outline_deg=ring_deg(polygon.exterior),
        holes_deg=tuple(ring_deg(r) for r in polygon.interiors),
        angle_deg=qgc_grid_angle_deg(lane_angle_deg),
        spacing_m=spacing_m,
        trigger_distance_m=trigger_distance_m,
        distance_to_surface_m=distance_to_surface_m,
    )
