"""What a writer may be told beyond the mission itself: the loader a file is for, and the survey
area a ``.plan`` ComplexItem or a KML drawing shows.

Every field has a default that writes the file the way scoutgcs always has, so ``export`` and
callers that know nothing of these options write the same files as before.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from scoutgcs.errors import ConfigError

LOADERS = ("qgc", "mavproxy", "mp")
"""``--for`` values: QGroundControl, MAVProxy (with pymavlink and MAVSDK, which read alike), and
Mission Planner."""

HOME_LINE_LOADERS = frozenset({"qgc", "mp"})
"""Loaders that take line 0 of a QGC WPL 110 file as the home whatever it holds (QGC
``MissionController::_loadTextMissionFile``, Mission Planner); the others keep it as an item."""


Ring = tuple[tuple[float, float], ...]
"""A ring as (lat_deg, lon_deg) vertices, open (the first vertex not repeated)."""


@dataclass(frozen=True)
class TransectArea:
    """A transect-style job's area and the camera numbers QGC's CameraCalc keeps.

    ``outline_deg`` is the outer ring of the area's first polygon, ``holes_deg`` the rings
    inside it; a multi-polygon area lists its other polygons, in the order it holds them, in
    ``more_polygons_deg``. ``distance_to_surface_m`` is the scouting height.
    """

    outline_deg: Ring
    holes_deg: tuple[Ring, ...] = ()
    angle_deg: float = 0.0
    spacing_m: float = 0.0
    trigger_distance_m: float = 0.0
    distance_to_surface_m: float = 0.0
    kind: str = "survey"
    """QGC's complexItemType: ``survey`` (``CorridorScan`` reuses the writer later)."""
    more_polygons_deg: tuple[tuple[Ring, tuple[Ring, ...]], ...] = ()
    """The area's other polygons as (outline, holes)."""
    source: str = "survey area"
    """Where the area came from (``area FILE``), for messages."""

    def __post_init__(self) -> None:
        for outline, _holes in ((self.outline_deg, ()), *self.more_polygons_deg):
            if len(outline) < 3:
                raise ConfigError(
                    f"{self.source}: {len(outline)} vertices, a polygon needs at least 3"
                )

    def polygons(self) -> tuple[TransectArea, ...]:
        """Each polygon as an area of its own with the same camera numbers (a QGC survey holds
        one polygon)."""
        rings = ((self.outline_deg, self.holes_deg), *self.more_polygons_deg)
        return tuple(
            dataclasses.replace(self, outline_deg=outline, holes_deg=holes, more_polygons_deg=())
            for outline, holes in rings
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
    source: str = "survey area",
) -> TransectArea:
    """The :class:`TransectArea` of a local-metre shapely (Multi)Polygon: every part's outer
    ring and holes, in degrees, in the order the area holds them."""
    import numpy as np

    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic

    assert isinstance(origin, GeoOrigin)
    parts = list(getattr(area_m, "geoms", [area_m]))

    def ring_deg(ring: Any) -> tuple[tuple[float, float], ...]:
        xy = np.asarray(ring.coords, dtype=np.float64)[:-1, :2]
        lat, lon, _ = enu2geodetic(np.column_stack([xy, np.zeros(len(xy))]), origin)
        return tuple(
            (float(a), float(b))
            for a, b in zip(np.atleast_1d(lat), np.atleast_1d(lon), strict=True)
        )

    rings = [(ring_deg(p.exterior), tuple(ring_deg(r) for r in p.interiors)) for p in parts]
    return TransectArea(
        outline_deg=rings[0][0],
        holes_deg=rings[0][1],
        angle_deg=qgc_grid_angle_deg(lane_angle_deg),
        spacing_m=spacing_m,
        trigger_distance_m=trigger_distance_m,
        distance_to_surface_m=distance_to_surface_m,
        more_polygons_deg=tuple(rings[1:]),
        source=source,
    )
