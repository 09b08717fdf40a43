"""Plan a building inspection: orbits around the facade in layers, the camera facing the wall.

Flow: the building (the connected obstacle under a point, or a given footprint) -> the standoff
(given, or from the ground sample distance) -> layer heights from the bottom to the roof plus a
margin, spaced for the side overlap on the facade -> per layer the orbit: the footprint offset by
the standoff, bent outward around every neighbour too tall to pass over at that height
(:func:`orbit_ring`) -> one 3D polyline: down ramps along the orbit of the lower layer, a full loop
per layer, a ramp back up (:func:`orbit_flight`). Entry and exit are joined by the planner in
:mod:`scoutgcs.app.inspect_job`; the whole flight is verified there.

The camera looks horizontally at the facade: each vertex turns the vehicle to face the nearest
facade point of the leg it starts (:func:`facing_deg`). :func:`facade_coverage` measures which
facade points the pictures see, per side.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import LineString, Point, Polygon, box
from shapely.geometry.polygon import orient

from scoutgcs.config import (
    INSPECT_ARC_SEGMENTS,
    INSPECT_BOTTOM_M,
    INSPECT_FACADE_SAMPLE_M,
    INSPECT_IMAGE_WIDTH_PX,
    INSPECT_KEEP_OUT_M,
    INSPECT_MAX_INCIDENCE_DEG,
    INSPECT_MIN_BUILDING_M,
    INSPECT_RAMP_SLOPE_FRACTION,
    INSPECT_ROOF_MARGIN_M,
    INSPECT_SIMPLIFY_M,
    INSPECT_STANDOFF_CLEARANCE_M,
    INSPECT_STANDOFF_M,
    INSPECT_WINDOW_M,
    SURVEY_FRONT_OVERLAP,
    SURVEY_SIDE_OVERLAP,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError, InputError, PlanningError
from scoutgcs.tasks.camera import Camera, check_overlap
from scoutgcs.trajectory import FloatArray, GridSpec
from scoutgcs.wording import position_text

if TYPE_CHECKING:
    from scoutgcs.maps.base import ObstacleMap

Point2 = tuple[float, float]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class InspectRequest:
    """What to inspect and how. ``building_m`` or ``footprint`` names the building."""

    start_m: Point2
    building_m: Point2 | None = None
    footprint: Polygon | None = None
    camera: Camera = field(default_factory=Camera)
    standoff_m: float | None = None
    gsd_m: float | None = None
    """Wanted ground sample distance on the facade (metres per pixel), sets the standoff."""
    image_width_px: int = INSPECT_IMAGE_WIDTH_PX
    bottom_m: float = INSPECT_BOTTOM_M
    """Lowest orbit, above the ground at the building."""
    roof_margin_m: float = INSPECT_ROOF_MARGIN_M
    front_overlap: float = SURVEY_FRONT_OVERLAP
    side_overlap: float = SURVEY_SIDE_OVERLAP
    roof: bool = False
    """Add a nadir pass over the roof at the scouting height."""

    def __post_init__(self) -> None:
        if (self.building_m is None) == (self.footprint is None):
            raise ConfigError("give the building as --building X,Y or --footprint FILE (one)")
        if self.standoff_m is not None and self.gsd_m is not None:
            raise ConfigError("--standoff and --gsd: give one or the other")
        for name in ("standoff_m", "gsd_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ConfigError(f"--{name[:-2]} {value}: expected a finite number > 0")
        if not (math.isfinite(self.bottom_m) and self.bottom_m > 0):
            raise ConfigError(f"--bottom {self.bottom_m}: expected a height > 0 m")
        check_overlap(self.front_overlap, "front overlap")
        check_overlap(self.side_overlap, "side overlap")

    def standoff(self) -> float:
        """The distance from the facade: given, from the GSD, or the default."""
        if self.standoff_m is not None:
            return self.standoff_m
        if self.gsd_m is not None:
            half = math.tan(math.radians(self.camera.hfov_deg) / 2)
            return self.gsd_m * self.image_width_px / (2 * half)
        return INSPECT_STANDOFF_M


@dataclass(frozen=True)
class Building:
    """The building inspected: its footprint (local metres), its cells, its roof and ground."""

    footprint: Polygon
    cells: BoolArray = field(repr=False)
    roof_m: float
    """Roof height above the ground at the building."""
    ground_z_m: float
    """Local z of the ground at the building (0 on flat maps)."""


def _cells_polygon(mask: BoolArray, grid: GridSpec) -> Polygon:
    """The outline of ``mask`` cells (their squares joined), without courtyards."""
    res = grid.resolution_m
    ox, oy = grid.origin_m
    ix, iy = np.nonzero(mask)
    boxes = shapely.box(ox + ix * res, oy + iy * res, ox + (ix + 1) * res, oy + (iy + 1) * res)
    joined = shapely.union_all(boxes)
    parts = [g for g in getattr(joined, "geoms", [joined]) if isinstance(g, Polygon)]
    largest = max(parts, key=lambda g: g.area)
    return Polygon(largest.exterior).simplify(0)


def find_building(m: ObstacleMap, request: InspectRequest) -> Building:
    """The building under ``request.building_m`` (connected tall cells) or inside the footprint."""
    from scipy import ndimage

    if not m.has_heights:
        raise InputError(f"map {m.source or ''}: a 2D map has no building heights to inspect")
    heights = np.asarray(m.heightmap_m, dtype=np.float64)
    tall = heights > INSPECT_MIN_BUILDING_M
    grid = m.grid
    if request.footprint is not None:
        fp = request.footprint
        if not (fp.is_valid and fp.area > 0):
            raise InputError("--footprint: not a simple polygon with an area")
        res = grid.resolution_m
        ix, iy = np.meshgrid(np.arange(grid.shape[0]), np.arange(grid.shape[1]), indexing="ij")
        cx = grid.origin_m[0] + (ix + 0.5) * res
        cy = grid.origin_m[1] + (iy + 0.5) * res
        cells = shapely.contains_xy(fp.buffer(res / 2), cx, cy) & tall
        if not cells.any():
            b = fp.bounds
            raise InputError(
                f"--footprint ({b[0]:.0f}, {b[1]:.0f})-({b[2]:.0f}, {b[3]:.0f}) m: no obstacle "
                f"taller than {INSPECT_MIN_BUILDING_M:g} m stands inside it"
            )
        footprint = orient(Polygon(fp.exterior))
    else:
        assert request.building_m is not None
        x, y = request.building_m
        cell = grid.metres2cell(np.array([[x, y]]))[0]
        inside = bool(grid.contains(np.array([[x, y]]))[0])
        if not inside or not tall[cell[0], cell[1]]:
            what = "outside the map" if not inside else f"{heights[cell[0], cell[1]]:.1f} m high"
            raise InputError(
                f"--building {position_text(x, y)}: no building there ({what}; a building is "
                f"taller than {INSPECT_MIN_BUILDING_M:g} m)"
            )
        labels, _ = ndimage.label(tall)
        cells = labels == labels[cell[0], cell[1]]
        footprint = orient(_cells_polygon(cells, grid))
    roof = float(heights[cells].max())
    if not math.isfinite(roof):
        raise InputError("the building has no height on this map (unbounded obstacle)")
    ground = float(m.ground[cells].max()) if m.has_terrain else 0.0
    return Building(footprint, cells, roof, ground)


@dataclass(frozen=True)
class Layers:
    """Orbit heights (above the building's ground, highest first) and the camera spacing."""

    heights_m: tuple[float, ...]
    standoff_m: float
    trigger_distance_m: float
    """Distance between pictures along an orbit (front overlap on the facade)."""
    layer_spacing_m: float
    """Largest allowed vertical distance between orbits (side overlap on the facade)."""
    picture_m: tuple[float, float]
    """Picture size on the facade at the standoff: (width along the orbit, height)."""


def plan_layers(building: Building, request: InspectRequest, vehicle: VehicleLimits) -> Layers:
    """Layer heights from the bottom to the roof plus its margin, at most a spacing apart."""
    standoff = request.standoff()
    least = vehicle.radius_m + INSPECT_STANDOFF_CLEARANCE_M
    if standoff < least:
        raise ConfigError(
            f"standoff {standoff:.1f} m is below the vehicle radius {vehicle.radius_m:g} m plus "
            f"the clearance {INSPECT_STANDOFF_CLEARANCE_M:g} m ({least:g} m)"
        )
    floor_m = max(vehicle.vertical_clearance_m, vehicle.min_alt_m)
    if request.bottom_m < floor_m:
        raise ConfigError(
            f"--bottom {request.bottom_m:g} m is below the ground clearance {floor_m:g} m"
        )
    width_m, height_m = request.camera.footprint_m(standoff)
    spacing = height_m * (1 - request.side_overlap)
    trigger = width_m * (1 - request.front_overlap)
    top = building.roof_m + request.roof_margin_m
    if top > vehicle.max_alt_m:
        raise PlanningError(
            f"the roof at {building.roof_m:.1f} m plus {request.roof_margin_m:g} m is above "
            f"the ceiling {vehicle.max_alt_m:g} m"
        )
    if top <= request.bottom_m:
        heights: tuple[float, ...] = (request.bottom_m,)
    else:
        n = math.ceil((top - request.bottom_m) / spacing - 1e-9) + 1
        heights = tuple(float(h) for h in np.linspace(top, request.bottom_m, n))
    return Layers(heights, standoff, trigger, spacing, (width_m, height_m))


@dataclass(frozen=True)
class Ring:
    """The orbit at one height: a closed counter-clockwise loop, and the least height along it.

    ``floor_z_m`` (per loop vertex) is where the orbit climbs over a low neighbour: the
    neighbour's top plus the vertical clearance, ramped down on both sides at the climb slope
    (-inf: nothing to climb over). ``bent``: tall neighbours bent the loop outward."""

    loop: LineString
    bent: bool
    floor_z_m: FloatArray = field(repr=False)

    @property
    def climbs(self) -> bool:
        return bool(np.isfinite(self.floor_z_m).any())

    def floor_at(self, s_m: FloatArray) -> FloatArray:
        """The least height at distances ``s_m`` along the loop (any number of laps)."""
        coords = np.asarray(self.loop.coords, dtype=np.float64)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(coords, axis=0), axis=1))])
        floor = np.where(np.isfinite(self.floor_z_m), self.floor_z_m, -1e9)
        out: FloatArray = np.interp(np.asarray(s_m) % cum[-1], cum, floor)
        return out


def _neighbour_cells(
    m: ObstacleMap, building: Building, z_m: float, vehicle: VehicleLimits, window: Polygon
) -> tuple[FloatArray, FloatArray]:
    """Cells near the orbit that reach within the vertical clearance of ``z_m`` (the building
    left out): their centres (K, 2) and their tops (local z)."""
    grid = m.grid
    res = grid.resolution_m
    x0, y0, x1, y1 = window.bounds
    lo = np.clip(grid.metres2cell(np.array([[x0, y0]]))[0], 0, np.array(grid.shape) - 1)
    hi = np.clip(grid.metres2cell(np.array([[x1, y1]]))[0] + 1, 0, np.array(grid.shape))
    own = np.asarray(m.heightmap_m, dtype=np.float64)[lo[0] : hi[0], lo[1] : hi[1]]
    tops = own + (m.ground[lo[0] : hi[0], lo[1] : hi[1]] if m.has_terrain else 0.0)
    near = (tops > z_m - vehicle.vertical_clearance_m) & (own > 0)
    near &= ~building.cells[lo[0] : hi[0], lo[1] : hi[1]]
    ix, iy = np.nonzero(near)
    centres = np.column_stack(
        [grid.origin_m[0] + (ix + lo[0] + 0.5) * res, grid.origin_m[1] + (iy + lo[1] + 0.5) * res]
    )
    return centres, tops[ix, iy]


def _grown(centres: FloatArray, res: float, vehicle: VehicleLimits) -> list[Polygon]:
    """The cells' squares joined and inflated by the radius and the keep-out margin."""
    half = res / 2
    boxes = shapely.box(
        centres[:, 0] - half, centres[:, 1] - half, centres[:, 0] + half, centres[:, 1] + half
    )
    grown = shapely.union_all(boxes).buffer(vehicle.radius_m + INSPECT_KEEP_OUT_M, quad_segs=4)
    return list(getattr(grown, "geoms", [grown]))


def orbit_ring(
    m: ObstacleMap,
    building: Building,
    standoff_m: float,
    z_m: float,
    vehicle: VehicleLimits,
    climb_over_m: float = 0.0,
    above_ground_m: float = 0.0,
) -> Ring:
    """The orbit at local height ``z_m``: the footprint offset by the standoff. A neighbour the
    orbit would pass within its clearance of is climbed over when that takes at most
    ``climb_over_m`` more height, else the loop grows outward around it (it then stands inside).
    Over rising ground the orbit keeps ``above_ground_m`` (and the clearance) over the highest
    ground within the radius."""
    base = building.footprint.buffer(standoff_m, quad_segs=INSPECT_ARC_SEGMENTS)
    window = base.buffer(INSPECT_WINDOW_M)
    centres, tops = _neighbour_cells(m, building, z_m, vehicle, window)
    low = tops + vehicle.vertical_clearance_m + INSPECT_KEEP_OUT_M - z_m <= climb_over_m
    region = base
    bent = False
    if (~low).any():
        parts = _grown(centres[~low], m.grid.resolution_m, vehicle)
        changed = True
        while changed:  # neighbours that touch the grown loop join it too
            changed = False
            for part in list(parts):
                if region.intersects(part):
                    region = region.union(part)
                    parts.remove(part)
                    changed = bent = True
    if not isinstance(region, Polygon):
        region = max(getattr(region, "geoms", []), key=lambda g: g.area)
    outline = Polygon(region.exterior)
    if bent:
        outline = outline.simplify(INSPECT_SIMPLIFY_M)
    loop = orient(outline).exterior
    x0, y0, x1, y1 = m.grid.bounds_m
    if not box(x0, y0, x1, y1).buffer(-vehicle.radius_m).contains(loop):
        raise PlanningError(
            f"the orbit at {z_m:.1f} m around the building leaves the map "
            f"({x0:g}..{x1:g}, {y0:g}..{y1:g}) m: a smaller --standoff or a larger map"
        )
    line = LineString(loop.coords)
    if low.any() or m.has_terrain:
        line, floor = _climb_floor(line, centres[low], tops[low], m, z_m, vehicle, above_ground_m)
    else:
        floor = np.full(len(line.coords), -np.inf)
    return Ring(line, bent, floor)


def _ground_floor(
    m: ObstacleMap, points_m: FloatArray, reach_m: float, above_m: float
) -> FloatArray:
    """The least local z over the highest ground cell within ``reach_m`` of each point."""
    grid = m.grid
    highest = np.full(len(points_m), -np.inf)
    for dx in (-reach_m, 0.0, reach_m):
        for dy in (-reach_m, 0.0, reach_m):
            cells = grid.metres2cell(points_m + np.array([dx, dy]))
            ix = np.clip(cells[:, 0], 0, grid.shape[0] - 1)
            iy = np.clip(cells[:, 1], 0, grid.shape[1] - 1)
            highest = np.maximum(highest, m.ground[ix, iy])
    floor: FloatArray = highest + above_m + INSPECT_KEEP_OUT_M
    return floor


def _climb_floor(
    loop: LineString,
    centres: FloatArray,
    tops: FloatArray,
    m: ObstacleMap,
    z_m: float,
    vehicle: VehicleLimits,
    above_ground_m: float,
) -> tuple[LineString, FloatArray]:
    """The loop with a vertex every metre where it climbs, and its least height per vertex."""
    res = m.grid.resolution_m
    dense = np.asarray(shapely.segmentize(loop, 1.0).coords, dtype=np.float64)
    reach = vehicle.radius_m + INSPECT_KEEP_OUT_M
    dx = np.maximum(np.abs(dense[:, None, 0] - centres[None, :, 0]) - res / 2, 0.0)
    dy = np.maximum(np.abs(dense[:, None, 1] - centres[None, :, 1]) - res / 2, 0.0)
    within = np.hypot(dx, dy) <= reach
    need = np.where(
        within, tops[None, :] + vehicle.vertical_clearance_m + INSPECT_KEEP_OUT_M, -np.inf
    )
    floor = need.max(axis=1) if len(centres) else np.full(len(dense), -np.inf)
    if m.has_terrain:
        clear_m = max(vehicle.vertical_clearance_m, vehicle.min_alt_m, above_ground_m)
        floor = np.maximum(floor, _ground_floor(m, dense, reach, clear_m))
    step = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    slope = vehicle.max_climb_slope * INSPECT_RAMP_SLOPE_FRACTION
    n = len(dense)
    for _ in range(2):  # twice round the closed loop, both ways: ramps across the seam
        for i in range(1, n):
            floor[i] = max(floor[i], floor[i - 1] - slope * step[i - 1])
        floor[0] = floor[-1] = max(floor[0], floor[-1])
        for i in range(n - 2, -1, -1):
            floor[i] = max(floor[i], floor[i + 1] - slope * step[i])
        floor[0] = floor[-1] = max(floor[0], floor[-1])
    # Keep the loop's own vertices and the dense ones where the lifted profile bends (between
    # them it is straight: a plateau over the neighbour, a ramp at the slope either side).
    original = {(round(float(x), 9), round(float(y), 9)) for x, y in loop.coords}
    lifted = floor > z_m - 1e-9
    z = np.maximum(floor, z_m)
    s = np.concatenate([[0.0], np.cumsum(step)])
    bend = np.zeros(n, dtype=bool)
    if n > 2:
        slope_ab = np.diff(z) / np.maximum(np.diff(s), 1e-12)
        bend[1:-1] = np.abs(np.diff(slope_ab)) > 1e-6
    keep = bend | np.array([(round(float(x), 9), round(float(y), 9)) in original for x, y in dense])
    keep[0] = keep[-1] = True
    floor = np.where(lifted, floor, -np.inf)
    return LineString(dense[keep]), floor[keep]


def entry_points(
    rings: Sequence[Ring], start_m: Point2, count: int = 1, sample_m: float = 1.0
) -> list[Point2]:
    """Where ``count`` vehicles enter and leave the orbits: points on every ring where no
    neighbour bends or lifts them; the first nearest ``start_m``, each next one as far as can be
    from those before (vehicles sharing the layers orbit apart, not on top of each other)."""
    first = rings[0].loop
    n = max(8, int(first.length / sample_m))
    candidates = []
    for i in range(n):
        p = first.interpolate(i * first.length / n)
        on_all = all(r.loop.distance(p) < 1e-6 for r in rings)
        if on_all and all(r.floor_at(np.array([r.loop.project(p)]))[0] < -1e8 for r in rings):
            candidates.append((float(p.x), float(p.y)))
    if not candidates:
        raise PlanningError(
            "the orbits share no point to enter and leave them by (neighbours bend every side): "
            "a larger --standoff"
        )
    chosen = [min(candidates, key=lambda c: math.dist(c, start_m))]
    while len(chosen) < count:
        chosen.append(max(candidates, key=lambda c: min(math.dist(c, q) for q in chosen)))
    return chosen


def _walk(loop: LineString, start: Point2, length_m: float) -> tuple[FloatArray, FloatArray]:
    """Points (x, y) and their distance from the start, walking ``length_m`` counter-clockwise
    along the closed ``loop`` from ``start`` (through every vertex on the way)."""
    coords = np.asarray(loop.coords, dtype=np.float64)
    seg = np.linalg.norm(np.diff(coords, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    perimeter = float(cum[-1])
    s0 = float(loop.project(Point(start)))
    laps = math.floor((s0 + length_m) / perimeter) + 1
    marks = np.concatenate([cum[:-1] + k * perimeter for k in range(laps + 1)])
    inner = marks[(marks > s0 + 1e-9) & (marks < s0 + length_m - 1e-9)]
    s = np.concatenate([[s0], inner, [s0 + length_m]])
    xy = np.array([loop.interpolate(float(v % perimeter)).coords[0] for v in s])
    xy[0] = start
    return xy, s - s0


def orbit_flight(
    rings: Sequence[Ring],
    heights_z_m: Sequence[float],
    entry_m: Point2,
    entry_z_m: float,
    exit_z_m: float,
    climb_slope: float,
) -> tuple[FloatArray, int, FloatArray]:
    """The 3D polyline from ``entry_m`` at ``entry_z_m`` down through every orbit (local z,
    highest first, ring i at height i) and back up to ``exit_z_m`` along the lowest orbit.

    A descent to the next orbit ramps along that (lower) orbit, then the loop closes at its height
    back at the entry point. A climb ramps along the orbit of the lower height. Where a ring climbs
    over a low neighbour the flight keeps above its floor. Returns the points, the index of the
    vertex where the last loop ends (the final climb begins), and each vertex's orbit height
    before any climb (where the camera should look).
    """
    slope = climb_slope * INSPECT_RAMP_SLOPE_FRACTION
    pts: list[FloatArray] = [np.array([[entry_m[0], entry_m[1], entry_z_m]])]
    nominal: list[FloatArray] = [np.array([entry_z_m])]
    z_prev = entry_z_m

    def leg(ring: Ring, length_m: float, z_of_s: object) -> None:
        xy, s = _walk(ring.loop, entry_m, length_m)
        z_nom = np.asarray(z_of_s(s))  # type: ignore[operator]
        lifted = np.maximum(z_nom, ring.floor_at(ring.loop.project(Point(entry_m)) + s))
        pts.append(np.column_stack([xy, lifted])[1:])
        nominal.append(z_nom[1:])

    for k, (ring, z) in enumerate(zip(rings, heights_z_m, strict=True)):
        used = rings[-1] if (z > z_prev and k == 0) else ring  # a climb ramps on the ring below
        ramp_m = abs(z - z_prev) / slope
        laps = max(1, math.ceil(ramp_m / used.loop.length - 1e-9))
        zp = z_prev
        leg(
            used,
            laps * used.loop.length,
            lambda s, zp=zp, z=z, ramp_m=ramp_m: np.where(
                s < ramp_m, zp + (z - zp) * np.minimum(s / max(ramp_m, 1e-9), 1.0), z
            ),
        )
        z_prev = z
    last_loop_end = sum(len(p) for p in pts) - 1
    ramp_m = abs(exit_z_m - z_prev) / slope
    if ramp_m > 0:
        zp = z_prev
        leg(rings[-1], ramp_m, lambda s, zp=zp: zp + (exit_z_m - zp) * s / ramp_m)
    return np.vstack(pts), last_loop_end, np.concatenate(nominal)


def facing_deg(points_m: FloatArray, footprint: Polygon) -> list[float]:
    """Per leg, the heading (degrees clockwise from north) from its midpoint to the nearest
    facade point: the camera faces the wall square on."""
    ring = footprint.exterior
    out: list[float] = []
    for a, b in itertools.pairwise(points_m):
        mid = Point((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        q = ring.interpolate(ring.project(mid))
        dx, dy = q.x - mid.x, q.y - mid.y
        out.append(math.degrees(math.atan2(dx, dy)) % 360.0)
    return out


@dataclass(frozen=True)
class Photo:
    """A picture: where (local x, y, z), heading (deg from north, clockwise), pitch (deg, up +)."""

    position_m: tuple[float, float, float]
    heading_deg: float
    pitch_deg: float


@dataclass(frozen=True)
class FacadeCoverage:
    """Per facade side: its area and the share seen in enough pictures for the front overlap."""

    sides: tuple[dict[str, object], ...]
    area_m2: float
    covered_m2: float

    @property
    def fraction(self) -> float:
        return self.covered_m2 / self.area_m2 if self.area_m2 > 0 else 1.0

    def as_dict(self) -> dict[str, object]:
        return {
            "area_m2": self.area_m2,
            "covered_m2": self.covered_m2,
            "coverage": self.fraction,
            "sides": [dict(s) for s in self.sides],
        }


def pictures_needed(front_overlap: float) -> int:
    """How many pictures of one orbit see each facade point at the front overlap."""
    return max(1, math.floor(1 / (1 - front_overlap) + 1e-9))


def facade_coverage(
    photos: Sequence[Photo],
    building: Building,
    m: ObstacleMap,
    camera: Camera,
    front_overlap: float,
    max_range_m: float,
    standoff_m: float,
) -> FacadeCoverage:
    """Which facade points (every :data:`INSPECT_FACADE_SAMPLE_M`, ground to roof) are seen by
    at least :func:`pictures_needed` pictures: in the field of view, in front of the wall at most
    :data:`INSPECT_MAX_INCIDENCE_DEG` off square, within ``max_range_m``, the line of sight clear
    of every other obstacle. A side not fully seen says why when a neighbour stands closer to it
    than ``standoff_m``."""
    need = pictures_needed(front_overlap)
    cos_incidence = math.cos(math.radians(INSPECT_MAX_INCIDENCE_DEG))
    coords = np.asarray(building.footprint.exterior.coords, dtype=np.float64)
    pos = np.array([p.position_m for p in photos], dtype=np.float64).reshape(-1, 3)
    heading = np.radians([p.heading_deg for p in photos])
    pitch = np.radians([p.pitch_deg for p in photos])
    look = np.column_stack(
        [np.sin(heading) * np.cos(pitch), np.cos(heading) * np.cos(pitch), np.sin(pitch)]
    )
    half_h = math.radians(camera.hfov_deg) / 2
    half_v = math.radians(camera.vfov_deg) / 2
    heights = np.asarray(m.heightmap_m, dtype=np.float64)
    if m.has_terrain:
        heights = heights + m.ground
    other = np.where(building.cells, -np.inf, heights)
    sides: list[dict[str, object]] = []
    total = covered = 0.0
    step = INSPECT_FACADE_SAMPLE_M
    zs = building.ground_z_m + np.arange(step / 2, building.roof_m, step)
    for i, (a, b) in enumerate(itertools.pairwise(coords)):
        length = float(np.linalg.norm(b - a))
        if length < 1e-9:
            continue
        u = (b - a) / length
        normal = np.array([u[1], -u[0]])  # outward for a counter-clockwise ring
        ts = np.arange(step / 2, length, step)
        base = a + ts[:, None] * u
        q = np.column_stack([np.repeat(base, len(zs), axis=0), np.tile(zs, len(base))])  # (n, 3)
        seen = np.zeros(len(q), dtype=np.int32)
        for k in range(len(pos)):
            v = pos[k] - q
            dist = np.linalg.norm(v, axis=1)
            front = v[:, :2] @ normal > 0
            d = -v / np.maximum(dist, 1e-9)[:, None]  # from the camera to the point
            along = d @ look[k]
            square_on = (v[:, :2] @ normal) / np.maximum(dist, 1e-9)  # cos of the incidence
            ok = front & (dist <= max_range_m) & (along > 0) & (square_on >= cos_incidence)
            if not ok.any():
                continue
            yaw_off = np.arctan2(d[:, 0], d[:, 1]) - heading[k]
            yaw_off = (yaw_off + np.pi) % (2 * np.pi) - np.pi
            elev_off = np.arcsin(np.clip(d[:, 2], -1, 1)) - pitch[k]
            ok &= (np.abs(yaw_off) <= half_h) & (np.abs(elev_off) <= half_v)
            idx = np.flatnonzero(ok)
            if len(idx):
                idx = idx[_clear_sight(pos[k], q[idx], other, m.grid)]
                seen[idx] += 1
        side_area = length * building.roof_m
        good = float((seen >= need).mean()) if len(seen) else 0.0
        why = ""
        if good < 1.0:
            gap = _nearest_other_m(a, b, other > building.ground_z_m + INSPECT_MIN_BUILDING_M, m)
            why = (
                f"a neighbour {gap:.1f} m from this side, closer than the standoff "
                f"{standoff_m:g} m: the orbit bends around it and the view is blocked or oblique"
                if gap < standoff_m
                else "out of the pictures' reach (below the lowest or above the highest orbit)"
            )
        sides.append(
            {
                "side": i,
                "from_m": (float(a[0]), float(a[1])),
                "to_m": (float(b[0]), float(b[1])),
                "area_m2": side_area,
                "coverage": good,
                "not_covered": why,
            }
        )
        total += side_area
        covered += side_area * good
    return FacadeCoverage(tuple(sides), total, covered)


def _nearest_other_m(a: FloatArray, b: FloatArray, others: BoolArray, m: ObstacleMap) -> float:
    """Horizontal distance from the wall a-b to the nearest cell of ``others``."""
    grid = m.grid
    side = LineString([a, b])
    window = side.buffer(INSPECT_WINDOW_M)
    x0, y0, x1, y1 = window.bounds
    lo = np.clip(grid.metres2cell(np.array([[x0, y0]]))[0], 0, np.array(grid.shape) - 1)
    hi = np.clip(grid.metres2cell(np.array([[x1, y1]]))[0] + 1, 0, np.array(grid.shape))
    ix, iy = np.nonzero(others[lo[0] : hi[0], lo[1] : hi[1]])
    if not len(ix):
        return math.inf
    res = grid.resolution_m
    ox, oy = grid.origin_m
    boxes = shapely.box(
        ox + (ix + lo[0]) * res,
        oy + (iy + lo[1]) * res,
        ox + (ix + lo[0] + 1) * res,
        oy + (iy + lo[1] + 1) * res,
    )
    return float(np.min(shapely.distance(side, boxes)))


def _clear_sight(
    eye_m: FloatArray, targets_m: FloatArray, tops: FloatArray, grid: GridSpec
) -> NDArray[np.bool_]:
    """Whether each target is visible from ``eye_m``: no column on the way reaches the line."""
    n = max(2, int(np.max(np.linalg.norm(targets_m - eye_m, axis=1)) / (grid.resolution_m / 2)))
    t = np.linspace(0.0, 1.0, n)[1:-1]
    line = eye_m[None, None, :] + t[None, :, None] * (targets_m[:, None, :] - eye_m[None, None, :])
    cells = grid.metres2cell(line[..., :2].reshape(-1, 2))
    cx = np.clip(cells[:, 0], 0, grid.shape[0] - 1)
    cy = np.clip(cells[:, 1], 0, grid.shape[1] - 1)
    blocked = (tops[cx, cy] >= line[..., 2].reshape(-1)).reshape(line.shape[:2])
    visible: NDArray[np.bool_] = np.logical_not(np.any(blocked, axis=1))
    return visible
