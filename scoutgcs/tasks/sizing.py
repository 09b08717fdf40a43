"""How big a task is before any of it is planned, and a one-line refusal when it is too big.

Every number here comes from the request alone (the area, the camera, the height, the count of
sites, the fleet and endurance flags), in microseconds, so that a job that would run for minutes
or fail at the end (a 10 km square laid at 20 m spacing, 2,000 sites, a picture every 0.36 mm) is
refused at once with a message naming the flag that changes it. Estimates of work (lane metres,
rows, capture points) are from the area's geometry. Mission items are counted on the laid lanes
(before any is flown) as a lower bound (a lane needs at least its two waypoints and the camera on
and off), so a job refused for its item count would have failed the autopilot's limit after
planning too.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from shapely.geometry import Polygon, box

from scoutgcs.config import (
    ALTITUDE_MAX_SAMPLES,
    MISSION_ITEMS_FIXED,
    MISSION_ITEMS_PER_LANE,
    SITES_MAX,
    SIZING_FLIGHT_SHARE,
    SURVEY_MAX_CAPTURES,
    SURVEY_MAX_LANE_M,
    SURVEY_MAX_ROWS,
    SURVEY_MIN_LANE_SPACING_M,
    SURVEY_MIN_TRIGGER_M,
    TASK_EDGE_MARGIN_M,
)
from scoutgcs.errors import ConfigError
from scoutgcs.trajectory import GridSpec

CAMERA_FLAGS = "--height, --hfov/--vfov or --camera"


@dataclass(frozen=True)
class SurveySize:
    """A survey's size from its request: what laying and flying it will take."""

    area_m2: float
    """The area's part inside the map less its edge margin."""
    spacing_m: float
    trigger_m: float
    rows: int
    """Lane rows across the area's narrowest width, an estimate: a row wholly inside obstacles
    lays no lane, a row cut around them lays several."""
    lane_m: float
    """Lane metres: the area over the spacing."""
    captures: int
    """Pictures along all lanes (hover capture stops for each)."""


def survey_size(area: Polygon, grid: GridSpec, spacing_m: float, trigger_m: float) -> SurveySize:
    """The size of laying lanes ``spacing_m`` apart over ``area`` (clipped to the map less the
    edge margin lanes keep)."""
    x0, y0, x1, y1 = grid.bounds_m
    margin_m = TASK_EDGE_MARGIN_M
    inside = area.intersection(box(x0 + margin_m, y0 + margin_m, x1 - margin_m, y1 - margin_m))
    area_m2 = float(inside.area)
    if area_m2 <= 0 or spacing_m <= 0 or trigger_m <= 0:
        return SurveySize(area_m2, spacing_m, trigger_m, 0, 0.0, 0)
    rectangle = inside.minimum_rotated_rectangle
    corners = list(rectangle.exterior.coords)[:3] if rectangle.geom_type == "Polygon" else []
    sides = [math.dist(a, b) for a, b in itertools.pairwise(corners)]
    width_m = min(sides) if sides else 0.0
    lane_m = area_m2 / spacing_m
    return SurveySize(
        area_m2,
        spacing_m,
        trigger_m,
        rows=max(1, math.floor(width_m / spacing_m)),
        lane_m=lane_m,
        captures=math.ceil(min(lane_m / trigger_m, 1e18)),
    )


def check_survey_size(size: SurveySize, *, hover: bool) -> None:
    """Refuse a survey whose lanes or pictures are closer than the floors, or whose work is over
    the job budget, before a lane is laid."""
    if size.spacing_m < SURVEY_MIN_LANE_SPACING_M:
        raise ConfigError(
            f"survey: lanes {size.spacing_m:.3g} m apart; at least {SURVEY_MIN_LANE_SPACING_M:g} m "
            f"expected: raise {CAMERA_FLAGS}, or lower --side-overlap"
        )
    if size.trigger_m < SURVEY_MIN_TRIGGER_M:
        raise ConfigError(
            f"survey: a picture every {size.trigger_m:.3g} m; at least {SURVEY_MIN_TRIGGER_M:g} m "
            f"apart expected: raise {CAMERA_FLAGS}, or lower --front-overlap"
        )
    where = (
        f"{size.area_m2 / 1e6:.3g} km² at {size.spacing_m:.3g} m spacing"
        f" ({size.rows:,} rows, about {size.lane_m / 1000:,.0f} km of lanes)"
    )
    remedy = "survey a smaller --area, or fly higher (--height) or wider (--hfov, --camera)"
    if size.lane_m > SURVEY_MAX_LANE_M:
        raise ConfigError(
            f"survey: {where}; at most {SURVEY_MAX_LANE_M / 1000:,.0f} km in one job: {remedy}"
        )
    if size.rows > SURVEY_MAX_ROWS:
        raise ConfigError(f"survey: {where}; at most {SURVEY_MAX_ROWS:,} rows: {remedy}")
    if hover and size.captures > SURVEY_MAX_CAPTURES:
        raise ConfigError(
            f"survey --capture hover: about {size.captures:,} capture stops over {where}; at most "
            f"{SURVEY_MAX_CAPTURES:,}: use --capture distance, raise --height, or lower "
            "--front-overlap"
        )


def check_survey_items(
    lanes: int, *, vehicles: int, split: bool, item_limit: int | None, autopilot: str
) -> None:
    """Refuse a survey whose missions cannot fit the autopilot's item list: each of ``vehicles``
    flies one mission unless ``split`` (an endurance limit makes sorties), and each of the laid
    ``lanes`` needs at least ``MISSION_ITEMS_PER_LANE`` items."""
    if item_limit is None or split or lanes == 0:
        return
    items = MISSION_ITEMS_PER_LANE * math.ceil(lanes / vehicles) + MISSION_ITEMS_FIXED
    if items > item_limit:
        raise ConfigError(
            f"survey: at least {items:,} mission items for a vehicle ({lanes:,} lanes over "
            f"{vehicles} vehicle{'s' if vehicles > 1 else ''}); the {autopilot} limit is "
            f"{item_limit:,}: split it into sorties with --max-flight-time or --max-distance, "
            "or share it with --vehicles"
        )


def check_flight_length(
    work_m: float, *, vehicles: int, split: bool, sample_spacing_m: float, what: str
) -> None:
    """Refuse a job whose one flight per vehicle is longer than one altitude profile may be
    (``ALTITUDE_MAX_SAMPLES`` samples): the vehicle that flies the most flies at least
    ``work_m / vehicles`` (straight lines), and is refused over ``SIZING_FLIGHT_SHARE`` of the
    profile; sorties (``split``) keep each flight short."""
    if split:
        return
    flight_m = work_m / vehicles
    most_m = ALTITUDE_MAX_SAMPLES * sample_spacing_m
    if flight_m > SIZING_FLIGHT_SHARE * most_m:
        raise ConfigError(
            f"{what}: {flight_m / 1000:,.0f} km in one flight in straight lines, more as flown; "
            f"one altitude profile holds {most_m / 1000:,.0f} km (refused over "
            f"{SIZING_FLIGHT_SHARE * most_m / 1000:,.0f} km): split it into sorties with "
            "--max-flight-time or --max-distance, or share it with --vehicles"
        )


def check_sites_size(
    sites: int,
    *,
    items_per_site: int,
    vehicles: int,
    split: bool,
    item_limit: int | None,
    autopilot: str,
) -> None:
    """Refuse a ``--visit`` job over the site budget, or one whose missions cannot fit the
    autopilot's item list (one waypoint per site, plus its photo), before any distance field."""
    if sites > SITES_MAX:
        raise ConfigError(
            f"--visit: {sites:,} sites; at most {SITES_MAX:,} in one job: give fewer --visit "
            "sites (plan the rest as another job)"
        )
    if item_limit is None or split:
        return
    items = items_per_site * math.ceil(sites / vehicles) + MISSION_ITEMS_FIXED
    if items > item_limit:
        raise ConfigError(
            f"--visit: at least {items:,} mission items for a vehicle ({sites:,} sites over "
            f"{vehicles} vehicle{'s' if vehicles > 1 else ''}); the {autopilot} limit is "
            f"{item_limit:,}: split it into sorties with --max-flight-time or --max-distance, "
            "or share it with --vehicles"
        )
