"""One building footprint, its height from its tags, and the reader's account of what it did.

Shared by the GeoJSON and OSM readers: every footprint either becomes a :class:`Building`, is
repaired (and counted with its reason), or is dropped (counted with its reason). A height that is
there but cannot be a building's is refused, naming the feature: read as the default it would
hide a 45 m wall behind 10 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from scoutgcs.config import (
    BUILDING_DEFAULT_HEIGHT_M,
    BUILDING_LEVEL_HEIGHT_M,
    BUILDING_MAX_HEIGHT_M,
    FOOTPRINT_REPAIR_MAX_VERTICES,
)
from scoutgcs.errors import MapError
from scoutgcs.geodata.lengths import LengthError, parse_count, parse_length_m

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["Building", "Tally", "building_height", "polygonal"]

_NAMES_SHOWN = 3
"""Features named per reason in the reader's summary line (the rest are counted)."""


@dataclass(frozen=True)
class Building:
    """One footprint in WGS84 (shapely geometry, x = lon, y = lat) and its height above ground."""

    footprint: BaseGeometry
    height_m: float
    defaulted: bool
    """True when the source gave neither a height nor a level count."""
    name: str = ""
    """How the source names it (``way 123``, ``feature 4``), for messages."""


@dataclass
class Tally:
    """What a reader repaired and dropped, by reason, with the features it concerns."""

    repaired: dict[str, list[str]] = field(default_factory=dict)
    dropped: dict[str, list[str]] = field(default_factory=dict)
    ignored: int = 0
    """Features that are not building polygons at all (points, lines, other tags)."""

    def repair(self, reason: str, name: str) -> None:
        self.repaired.setdefault(reason, []).append(name)

    def drop(self, reason: str, name: str) -> None:
        self.dropped.setdefault(reason, []).append(name)

    @staticmethod
    def _detail(by_reason: dict[str, list[str]]) -> str:
        parts = []
        for reason, names in by_reason.items():
            shown = ", ".join(names[:_NAMES_SHOWN])
            more = f" and {len(names) - _NAMES_SHOWN} more" if len(names) > _NAMES_SHOWN else ""
            parts.append(f"{len(names)} {reason}: {shown}{more}")
        return f" ({'; '.join(parts)})" if parts else ""

    def summary(self, buildings: int) -> str:
        """``1,204 buildings, 3 repaired (...), 0 dropped``: the reader's one line."""
        repaired = sum(len(v) for v in self.repaired.values())
        dropped = sum(len(v) for v in self.dropped.values())
        n = self.ignored
        ignored = f"; {n:,} feature{'s' * (n != 1)} that are not buildings ignored" * bool(n)
        return (
            f"read {buildings:,} building{'s' * (buildings != 1)}, "
            f"{repaired:,} repaired{self._detail(self.repaired)}, "
            f"{dropped:,} dropped{self._detail(self.dropped)}{ignored}"
        )


def _tag(tags: dict[str, Any], key: str) -> object:
    """The value of ``key``, matched without regard to case (``Height``, ``HEIGHT``)."""
    if key in tags:
        return tags[key]
    folded = {str(k).lower(): v for k, v in tags.items()}
    return folded.get(key)


def building_height(tags: dict[str, Any], name: str) -> tuple[float, bool]:
    """(height in metres, defaulted) from ``height`` or ``building:levels``; MapError naming
    ``name`` when a value is given but is not a building's height."""
    for key, parse, factor in (
        ("height", parse_length_m, 1.0),
        ("building:levels", parse_count, BUILDING_LEVEL_HEIGHT_M),
    ):
        raw = _tag(tags, key)
        try:
            value = parse(raw)
        except LengthError as exc:
            expected = "metres (12, '12 m', '40 ft', '10;12')" if factor == 1.0 else "a number"
            raise MapError(f"{name}: {key} {raw!r}: {exc}; expected {expected}") from None
        if value is None:
            continue
        height_m = value * factor
        if height_m <= 0.0:
            raise MapError(f"{name}: {key} {raw!r} is not above zero: not a building's height")
        if height_m > BUILDING_MAX_HEIGHT_M:
            raise MapError(
                f"{name}: {key} {raw!r} is {height_m:g} m, over {BUILDING_MAX_HEIGHT_M:g} m: "
                "not a building's height"
            )
        return height_m, False
    return BUILDING_DEFAULT_HEIGHT_M, True


def _revisits_a_vertex(geom: BaseGeometry) -> bool:
    """A ring that passes a vertex twice is invalid; found in O(n log n), where GEOS' own
    validity check takes seconds on a ring that runs round the same nodes thousands of times."""
    import numpy as np
    import shapely

    for ring in shapely.get_rings(geom):
        coords = shapely.get_coordinates(ring)[:-1]
        if len(np.unique(coords, axis=0)) < len(coords):
            return True
    return False


def polygonal(geom: BaseGeometry, name: str, tally: Tally) -> BaseGeometry | None:
    """``geom`` as a valid polygon or multipolygon: a self-intersecting outline is made valid
    (shapely ``make_valid``, counted as repaired); None when no area is left (counted dropped)."""
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if geom.is_empty:
        tally.drop("with an empty outline", name)
        return None
    big = shapely.get_num_coordinates(geom) > FOOTPRINT_REPAIR_MAX_VERTICES
    if (big and _revisits_a_vertex(geom)) or not geom.is_valid:
        if big:
            geom = geom.convex_hull
            tally.repair("invalid outlines of many vertices taken as their convex hull", name)
        else:
            fixed = shapely.make_valid(geom)
            parts = [p for p in shapely.get_parts(fixed) if isinstance(p, Polygon | MultiPolygon)]
            geom = shapely.unary_union(parts) if parts else shapely.Polygon()
            tally.repair("invalid (self-intersecting) outlines made valid", name)
        if geom.is_empty or geom.area <= 0.0:
            tally.drop("with an outline of no area", name)
            return None
    if geom.area <= 0.0:
        tally.drop("with an outline of no area", name)
        return None
    return geom
