"""Frozen settings for each stage, their defaults, and named tolerances.

Every tunable number lives here (no magic numbers in the stages). Each stage owns one dataclass;
scenario TOML files map onto them table by table (see :mod:`scoutgcs.app.scenario`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Occupancy thresholds (the usual occupancy-map values): occupied at p >= 0.65, free at p <= 0.20.
OCCUPIED_P = 0.65
FREE_P = 0.20

# The paper's parameters.
PAPER_SCOUT_HEIGHT_M = 35.0
PAPER_CLIMB_STEP_M = 1.0
PAPER_STEP_CELLS = math.sqrt(2.0)

# --- Flight-time objective and 3D decisions (scoutgcs.planning.decide3d) -----------------------
COSTS = ("time", "length")
"""``time`` (the default): the quickest flight, climbing over taller obstacles (or under an
overhang) when that beats the detour; ``length``: the band plan alone, the shortest path at the
scouting height (flying over only what sits below the band)."""
CLIMB_RATE_M_S = 2.5
"""Vertical speed up, as ArduPilot's WPNAV_SPEED_UP default (250 cm/s)."""
DESCENT_RATE_M_S = 1.5
"""Vertical speed down, as ArduPilot's WPNAV_SPEED_DN default (150 cm/s)."""
WPNAV_ACCEL_M_S2 = 2.5
"""Horizontal acceleration in waypoint navigation, as ArduPilot's WPNAV_ACCEL default (250 cm/s/s):
what a turn costs in the flight-time model (:mod:`scoutgcs.flight_time`)."""
LAND_SPEED_M_S = 0.5
"""Final descent speed of a landing, as ArduPilot's LAND_SPEED default (50 cm/s)."""
LAND_ALT_LOW_M = 10.0
"""Height above the ground below which a landing slows to ``LAND_SPEED_M_S`` (LAND_ALT_LOW)."""
OFF_HEIGHT_PENALTY_S_PER_M_S = 0.01
"""Cost of flying away from the scouting height: this many seconds per metre-second (|z - h| dt),
so 10 m above the scouting height for 100 s costs as much as 10 s more flight."""
DECIDE_MAX_LEVELS = 6
"""Band tops tried by the time objective besides the scouting height (distinct obstacle tops)."""
DECIDE_LEVEL_STEP_M = 5.0
"""Obstacle tops are grouped into levels this far apart (one plan per level)."""
TIME_BOUND_REL_TOL = 1e-9
"""A candidate whose cost bound comes within this share of the best cost so far is skipped: the
bound and the cost add up the same legs in another order, so they may differ by float noise."""
TIME_OBJECTIVE_GAP = 0.005
"""The time objective's optimality gap, as a MIP solver states one: a candidate that could save at
most this share of the best cost so far is not planned. Across a 20 km city at 10 m the band plan
runs 0.3 % over the straight line; every raised band would cost a full plan (47 s in all) to save
at most seconds of a 95-minute flight. The plan kept costs at most 1 / (1 - gap) x the optimum."""


MIN_AGL_HEIGHT_FRACTION = 2.0 / 3.0
"""The default ``--min-agl``: this share of the scouting height (35 m: 23.3 m). Below the height
the profile holds where it can, so that the climb limit has room to hold it over rising ground,
and high enough that a cliff edge or the top of a slope is never grazed."""


@dataclass(frozen=True)
class VehicleLimits:
    """What the vehicle and the airspace allow."""

    radius_m: float = 1.0
    """Vehicle radius plus safety margin: horizontal inflation of obstacles."""
    vertical_clearance_m: float = 5.0
    """Height kept above any overflown obstacle or the ground."""
    max_alt_m: float = 120.0
    """Ceiling above ground level."""
    min_alt_m: float = 0.0
    max_climb_m: float = PAPER_CLIMB_STEP_M
    """Largest altitude change per ``step_m`` of horizontal travel."""
    step_m: float = PAPER_STEP_CELLS
    """Horizontal distance over which ``max_climb_m`` applies."""
    min_agl_m: float | None = None
    """Hard floor of height above the ground model along every flown leg (``--min-agl``); None:
    :data:`MIN_AGL_HEIGHT_FRACTION` of the scouting height (:meth:`min_agl_floor_m`)."""

    @property
    def max_climb_slope(self) -> float:
        """Largest |dz/ds|, metres of altitude per metre of horizontal travel."""
        return self.max_climb_m / self.step_m

    def min_agl_floor_m(self, scout_height_m: float) -> float:
        """The height above the ground beneath that every flown leg keeps, for this height."""
        if self.min_agl_m is not None:
            return self.min_agl_m
        return MIN_AGL_HEIGHT_FRACTION * scout_height_m


@dataclass(frozen=True)
class PlannerSettings:
    """How the path is planned."""

    method: str = "default"
    """``default`` (global, provably collision-free) or ``seed`` (the paper's stepwise SQP)."""
    projection: str = "band"
    """``band``: obstacles below the flight band are overflown; ``all``: the paper's prism rule."""
    scout_height_m: float = PAPER_SCOUT_HEIGHT_M
    """The height the sensors want; the altitude QP holds it where the limits allow."""
    clearance_weight: float = 0.0
    """Preference for clearance from obstacles (0 = shortest path)."""
    altitude_tolerance_m: float = 0.05
    """Largest altitude error allowed when dropping breakpoints the autopilot does not need."""
    sample_spacing_m: float = 1.0
    """Horizontal spacing of altitude samples along the 2D path."""
    unknown_is_free: bool = False
    """Treat unknown cells (0.20 < p < 0.65) as free instead of occupied."""
    cost: str = "time"
    """``time`` or ``length`` (see ``COSTS``): what the plan minimises. ``time`` plans the band
    plan first and keeps it unless a climb over (or a pass under) is cheaper, at about the band
    plan's own planning time where nothing can beat it."""
    speed_m_s: float | None = None
    """Horizontal speed the flight-time objective assumes (None: ``MISSION_SPEED_M_S``, the
    mission's DO_CHANGE_SPEED)."""
    climb_rate_m_s: float = CLIMB_RATE_M_S
    descent_rate_m_s: float = DESCENT_RATE_M_S
    off_height_penalty_s_per_m_s: float = OFF_HEIGHT_PENALTY_S_PER_M_S
    band_top_m: float | None = None
    """Highest altitude the band projection lets the vehicle use (None: the scouting height, or
    the ceiling if lower); the time objective raises it to climb over taller obstacles."""


# Numerical tolerances.
QP_CONSTRAINT_TOL_M = 1e-6
VERIFY_SAMPLES_PER_CELL = 4


# --- Grid geometry and obstacle maps (scoutgcs.planning.geometry, scoutgcs.maps) ---
GEOMETRY_EPS_CELLS = 1e-9
"""A coordinate this close (in cells) to a grid line counts as on it: both neighbours touch."""
SEGMENT_BATCH_EVENTS = 2_000_000
"""About how many grid-line crossings segments_free handles per vectorised batch (bounds memory)."""
INFLATE_DILATION_MAX_CELLS = 12
"""Up to this radius (in cells) inflation is a row-wise dilation; beyond it a distance transform."""
CLEARANCE_SHIFT_MAX_OFFSETS = 48
"""A capped clearance field with at most this many cell offsets inside the cap is built from
shifted masks; larger caps use the distance transform."""
MESH_MARGIN_M = 10.0
"""A mesh map reaches this far beyond the mesh's bounds, as open ground, unless ``?margin=M`` or
``?extent=X0,Y0,X1,Y1`` says otherwise: a building standing alone gets ground to be flown round."""
MESH_RASTER_BATCH_PAIRS = 4_000_000
"""About how many (triangle, cell centre) pairs the mesh rasteriser tests per batch (memory)."""
MAX_MAP_CELLS = 400_000_000
"""The map size budget: most cells a map may have (``--max-cells`` raises it). Checked before
allocating, from headers and extents (:mod:`scoutgcs.maps.budget`)."""
MAX_CELLS_FLAG = "--max-cells"
"""The command-line option that raises the map size budget (named in every refusal)."""
MAP_BYTES_PER_CELL = 50
"""Peak memory a plan needs per map cell, measured (a 16 M-cell PNG: 27 bytes a cell to load, its
float64 probability and height layers; about 47 a cell at the peak of a plan, with the footprint,
the inflation and the grid search): what a refusal reports as the size it would take."""
DEFAULT_MAP_RESOLUTION_M = 1.0
"""Cell size for sources that carry none (.npy, .png, meshes, built-ins)."""
CITY_SIZE_M = 220.0
CITY_BLOCK_M = 40.0
CITY_STREET_M = 10.0
"""Streets stay wide open after inflating buildings by the vehicle radius (8 m left at r = 1 m)."""
CITY_ALLEY_M = 2.0
CITY_HEIGHT_RANGE_M = (6.0, 30.0)
"""Most buildings: below the 35 m scouting height with 5 m clearance, so band projection matters."""
CITY_TOWER_HEIGHT_RANGE_M = (70.0, 90.0)
CITY_TOWER_P = 0.06
CITY_EMPTY_LOT_P = 0.08
RANDOM_SIZE_M = 100.0
RANDOM_FILL = 0.25
"""The paper's random maps: about a quarter of the cells blocked."""
RANDOM_MAX_FILL = 0.9
"""Densest random map: beyond this there is hardly room for a path, and filling the last free
cells by random rectangles takes ever longer."""
RANDOM_MAX_RECTS = 20_000
"""Bound on rectangles drawn for one random map (about 700 reach the largest fill)."""
RANDOM_MIN_RECT_CELLS = 2
RANDOM_MAX_RECT_FRACTION = 0.12


# --- Georeferenced maps and terrain (scoutgcs.geodata) -------------------------------------------
GEO_WINDOW_MARGIN_M = 300.0
"""A windowed read covers the endpoints' bounding box plus this much on every side."""
GEO_LATTICE_CELLS = 16
"""Cell centres are projected exactly every this many cells and interpolated in between (the
map-projection distortion over 16 m is far below a millimetre)."""
GEO_MIN_OBSTACLE_M = 0.5
"""DSM minus DTM below this is ground (survey noise), not an obstacle."""
GEO_MAX_AREA_SIDE_M = 500_000.0
"""Longest side of a georeferenced map's local grid: one flat ENU frame (the tangent plane at
home) drops 20 km below the Earth's surface 500 km away; beyond that it is no map to fly by."""
GEO_MAX_MAP_CELLS = 60_000_000
"""Largest local grid a georeferenced map may be read into (about 1 GB of working arrays)."""
TERRAIN_ALTITUDE_TOLERANCE_M = 1.0
"""Over terrain, altitude breakpoints may be dropped where the flown line stays this close to the
QP profile (floors and ceilings still hold exactly): a 0.05 m tolerance would follow every bump
of the ground with a waypoint."""
BUILDING_LEVEL_HEIGHT_M = 3.0
"""Height of one storey: a footprint with ``building:levels`` = n stands n x 3 m tall."""
BUILDING_DEFAULT_HEIGHT_M = 10.0
"""Height of a footprint with neither ``height`` nor ``building:levels`` (a warning says so)."""
FOOTPRINT_MARGIN_M = 50.0
"""Footprints loaded whole are mapped with this much open ground around them."""
BUILDING_MAX_HEIGHT_M = 1000.0
"""A footprint height above this is refused as absurd (the tallest building stands 828 m)."""
FOOTPRINT_REPAIR_MAX_VERTICES = 1000
"""An invalid outline with more vertices than this is repaired as its convex hull (it covers the
whole outline: the safe reading) instead of by ``make_valid``, which takes minutes on a ring that
runs round the same nodes thousands of times."""
FEET_TO_M = 0.3048
"""One international foot, for heights given as ``150 ft`` or ``150'``."""
DSM_BELOW_DTM_TOLERANCE_M = 2.0
"""A DSM whose median lies more than this below its DTM is refused: the two use different
vertical datums (a surface never stands below the bare earth it covers)."""
LIDAR_NOISE_CLASSES = (7, 18)
"""ASPRS LAS classes of low noise (7) and high noise (18): dropped and counted, never obstacles."""
LIDAR_MAX_ABOVE_GROUND_M = 1000.0
"""A return higher than this above its ground is an outlier (birds, clouds, multipath), dropped
and counted: no structure is taller, and one such point would stretch every 3D column."""
LIDAR_GROUND_CLASS = 2
"""ASPRS LAS classification of ground points (the DTM is built from them)."""
LIDAR_MIN_GAP_M = 3.0
"""Space under an overhang (ground seen below the lowest return) must be this tall to be kept."""
LIDAR_FILL_MIN_NEIGHBOURS = 5
"""A LiDAR cell with no return but at least this many of its 8 neighbours with returns is a gap
in the sampling (filled from the tallest neighbour), not an unknown column of unbounded height."""
ROOF_MIN_HEIGHT_M = 2.0
"""A start or target standing on an obstacle taller than this is on a roof, not on the ground."""


# --- Planner core: altitude QP, seed method, verification ---------------------------------------
ALTITUDE_QP_EPS = (1e-3, 1e-5, 1e-7, 1e-10)
"""OSQP tolerances tried in turn (warm-started) until polishing makes the active set exact."""
ALTITUDE_QP_MAX_ITER = 200_000
ALTITUDE_QP_RHO = 3.0
ALTITUDE_QP_ALPHA = 1.8
"""OSQP step size and relaxation; measured fastest on 10,000-sample city profiles."""
ALTITUDE_MAX_SAMPLES = 500_000
"""Most altitude samples one profile may take (the QP's size); a finer spacing is refused, not
left to run for minutes."""
SAMPLE_SPACING_MIN_M = 0.1
"""Finest altitude sample spacing accepted: the floors are exact per leg, so finer buys nothing,
and the QP's iterations grow as the spacing shrinks (1 cm over 500 m: a minute; 1e-4 m: hours)."""
ALTITUDE_SPACING_SLACK = 1e-9
"""A leg within this fraction of a piece of a whole number of spacings is not cut once more."""
ALTITUDE_SNAP_M = 1e-9
"""QP altitudes this close to a bound or the scouting height are set exactly to it."""
GEOMETRY_TOL_M = 1e-9
"""Distances this close to the radius count as touching, not overlapping (inflation uses >=)."""
SEED_OCC_WEIGHT = 10.0
"""w2 of the seed method, fixed (the paper): five times the target term's largest pull per step,
so a step stops where the interpolated occupancy is about 0.2, inside a free cell."""
SEED_TARGET_WEIGHT_MIN = 0.01
SEED_TARGET_WEIGHT_MAX = 1.0
"""w1 grows from MIN far away to MAX at the target as 1 / (1 + distance in steps), clipped."""
SEED_STALL_STEPS = 25
"""The seed method is STUCK when its best distance to the target has not improved in this many
steps."""
SEED_STEP_BUDGET_FACTOR = 4.0
"""Step budget: this many times the straight-line distance in steps (plus the stall window)."""
SEED_VIA_SPACING_CELLS = 100.0
"""On large maps the seed method heads for intermediate points at most this many cells apart."""
SEED_REDUCE_TOL_CELLS = 0.5
"""A reached seed path is reduced to the waypoints a mission needs by Douglas-Peucker within this
many cells of the published stepwise path (every kept leg still checked free)."""
SEED_REDUCE_HALVINGS = 8
"""If a reduced leg crosses an inflated obstacle, the tolerance is halved up to this many times
before the reduction keeps only the exact repeats' removal."""
FLOOR_CHECK_SAMPLES_PER_CELL = 4
"""After breakpoint reduction the flown legs are checked against the ground model this many times
per cell; a leg that cuts under the floor gets back the breakpoint where it cuts deepest."""
FLOOR_REPAIR_MAX_ROUNDS = 64
"""Rounds of breakpoints added back; each round restores one per failing leg (every sample kept
holds the floor, so this bounds only pathological inputs, which are then refused)."""
TERRAIN_FRAME_SAMPLES_PER_CELL = 4
"""Terrain-frame legs are followed this many times per cell to measure their climb."""
TERRAIN_FRAME_MAX_ADDED_ITEMS = 2000
"""Most intermediate items the terrain frame may add to keep the climb limit; beyond it the plan is
refused naming the leg (ArduPilot stores about 700 items on small boards)."""
VERIFY_CLEARANCE_GROUPS = 32
"""Altitude groups for the clearance metric; more groups are merged conservatively."""
VERIFY_CLEARANCE_CHUNK = 512
"""Consecutive path samples that share one search window for the clearance metric."""
VERIFY_CLEARANCE_WINDOW_CELLS = 32
"""First search margin (cells) around a chunk; doubled until the nearest obstacle is inside it."""


# --- Output files (scoutgcs.atomic) ---------------------------------------------------------------
STALE_TEMP_AGE_S = 60.0
"""A temporary output file of ours this old was left by a killed run and is removed by the next
write beside it (no single write takes a minute)."""


# --- Untrusted input files (scoutgcs.inputs) -----------------------------------------------------
INPUT_FILE_MAX_BYTES = 32 * 2**20
"""Largest mission, path or scenario file read (32 MiB): a 65,535-item .plan as QGroundControl
indents it is about 26 MB; anything larger is refused before it is read."""
MAP_WHOLE_READ_MAX_BYTES = 128 * 2**20
"""Largest map file of a kind that is read whole before its size is known in cells (building
GeoJSON and OSM, meshes, Moving AI and ESRI ASCII grids): 128 MiB of GeoJSON already parses into
about 1.5 GB of Python objects. Rasters and point clouds are read in windows and are not bound by
it; a larger vector file is cut to the area first."""
MAP_WHOLE_READ_SUFFIXES = frozenset(
    {".geojson", ".osm", ".stl", ".obj", ".ply", ".off", ".glb", ".map", ".asc"}
)
INPUT_MAX_NESTING = 64
"""Deepest JSON nesting accepted (a .plan nests 6 levels, GeoJSON coordinates 5)."""
INPUT_MAX_INT_DIGITS = 40
PATH_MAX_WAYPOINTS = 100_000
"""Most waypoints a path JSON may hold (a planned path has tens; a mission at most 65,535 items)."""
LOCAL_MAX_ABS_M = 1e8
"""Largest local ENU coordinate or altitude read from a file (100,000 km, far beyond any map):
1e308 would overflow in the geodesy and the fence long before meaning anything."""
"""Longest integer literal accepted; int64 has 19 digits, and Python refuses over 4,300."""


# --- Missions, geofence and rally points (scoutgcs.mission: items, fence, formats) ----------------
MISSION_SPEED_M_S = 5.0
MISSION_ACCEPTANCE_RADIUS_M = 2.0
CAMERA_HFOV_DEG = 70.0
"""Horizontal field of view of a typical small scouting camera."""
CAMERA_OVERLAP = 0.7
"""Forward overlap between consecutive pictures (the usual photogrammetry figure)."""
FENCE_MARGIN_M = 2.0
RALLY_ALT_M = 30.0
SPEED_TYPE_GROUND = 1
"""DO_CHANGE_SPEED param1: 0 airspeed, 1 ground speed."""
THROTTLE_NO_CHANGE = -1.0
"""DO_CHANGE_SPEED param3: -1 keeps the throttle setting."""
TRIGGER_ONCE_NOW = 1.0
"""DO_SET_CAM_TRIGG_DIST param3: 1 = also take one picture as the item runs (where triggering
starts and where it stops), as QGroundControl writes it."""
WPL_MIN_DECIMALS = 8
"""Decimals written for lat/lon in QGC WPL files (1.1 mm); enough for degE7 to round-trip."""
GEOJSON_MATCH_TOL_DEG = 1e-7
"""Largest gap between a GeoJSON Point and its item's degE7 x/y before the reader refuses it."""

MISSION_ENDS = ("land", "rtl")
MISSION_ALT_FRAMES = ("relative", "amsl", "terrain")
MISSION_AUTOPILOTS = ("ardupilot", "px4")


@dataclass(frozen=True)
class MissionSettings:
    """How a planned path becomes a MAVLink mission (:func:`scoutgcs.mission.expand_mission`)."""

    speed_m_s: float = MISSION_SPEED_M_S
    """Ground speed set by DO_CHANGE_SPEED after take-off."""
    camera: bool = True
    """Trigger the camera by distance along the scouting legs."""
    trigger_distance_m: float | None = None
    """Camera trigger spacing; None computes it from ``camera_hfov_deg`` and ``overlap``."""
    camera_hfov_deg: float = CAMERA_HFOV_DEG
    overlap: float = CAMERA_OVERLAP
    scout_height_m: float | None = None
    """Height for the footprint; None uses the lowest flight altitude (overlap holds everywhere)."""
    acceptance_radius_m: float = MISSION_ACCEPTANCE_RADIUS_M
    hold_s: float = 0.0
    end: str = "land"
    """``land`` at the target or ``rtl`` (return to launch)."""
    alt_frame: str = "relative"
    """``relative`` (MAV_FRAME_GLOBAL_RELATIVE_ALT, above home), ``amsl`` (MAV_FRAME_GLOBAL) or
    ``terrain`` (MAV_FRAME_GLOBAL_TERRAIN_ALT, above the ground beneath; needs a terrain map)."""
    autopilot: str = "ardupilot"
    """``ardupilot`` (seq 0 is the home placeholder) or ``px4``; also selects the item limits."""
    fence: bool = True
    """Add a geofence: the map boundary less ``fence_margin_m`` plus obstacles above the ceiling."""
    fence_margin_m: float = FENCE_MARGIN_M
    rally_points_m: tuple[tuple[float, ...], ...] = ()
    """Rally points as local (x, y[, z]) metres; z defaults to ``rally_alt_m`` above home."""
    rally_alt_m: float = RALLY_ALT_M

    def __post_init__(self) -> None:
        from scoutgcs.errors import ConfigError

        def positive(name: str, value: float, allow_zero: bool = False) -> None:
            ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
            if not ok:
                bound = ">= 0" if allow_zero else "> 0"
                raise ConfigError(f"mission {name} must be a finite number {bound}, got {value}")

        positive("speed_m_s", self.speed_m_s)
        positive("acceptance_radius_m", self.acceptance_radius_m, allow_zero=True)
        positive("hold_s", self.hold_s, allow_zero=True)
        positive("fence_margin_m", self.fence_margin_m, allow_zero=True)
        positive("rally_alt_m", self.rally_alt_m)
        if self.trigger_distance_m is not None:
            positive("trigger_distance_m", self.trigger_distance_m)
        if self.scout_height_m is not None:
            positive("scout_height_m", self.scout_height_m)
        if not (math.isfinite(self.camera_hfov_deg) and 0 < self.camera_hfov_deg < 180):
            raise ConfigError(
                f"mission camera_hfov_deg must be in (0, 180), got {self.camera_hfov_deg}"
            )
        if not (math.isfinite(self.overlap) and 0 <= self.overlap < 1):
            raise ConfigError(f"mission overlap must be in [0, 1), got {self.overlap}")
        for name, value, allowed in (
            ("end", self.end, MISSION_ENDS),
            ("alt_frame", self.alt_frame, MISSION_ALT_FRAMES),
            ("autopilot", self.autopilot, MISSION_AUTOPILOTS),
        ):
            if value not in allowed:
                raise ConfigError(f"mission {name} {value!r} is not one of {', '.join(allowed)}")
        for index, point in enumerate(self.rally_points_m):
            if len(point) not in (2, 3) or not all(math.isfinite(v) for v in point):
                raise ConfigError(
                    f"mission rally_points_m[{index}] {point!r}: expected finite (x, y[, z]) metres"
                )


# --- Scouting tasks: survey, many sites, sorties (scoutgcs.tasks, scoutgcs.fleet) ----------------
SURVEY_SIDE_OVERLAP = 0.6
"""Side overlap between neighbouring lanes' footprints (a common survey figure)."""
SURVEY_FRONT_OVERLAP = CAMERA_OVERLAP
CAMERA_VFOV_DEG = 55.0
"""Vertical (along-track) field of view of the default camera: 4:3 with the 70 deg HFOV."""
NAMED_CAMERAS_MM: dict[str, tuple[float, float, float]] = {
    "rx100": (13.2, 8.8, 10.4),
    "phantom4pro": (13.2, 8.8, 8.8),
    "a6000-20mm": (23.5, 15.6, 20.0),
}
"""Sensor width, sensor height and focal length in millimetres; the width lies across track."""
SURVEY_ANGLE_CANDIDATES = 12
"""--lane-angle auto tries this many directions over 180 deg (plus the area's own edges)."""
SURVEY_ANGLE_SHORTLIST = 4
"""... and lays lanes in full only for this many of them, those with the fewest rows."""
SURVEY_MIN_LANE_M = 1.0
"""Lane pieces shorter than this are dropped (their neighbours' footprints cover them)."""
SURVEY_SAMPLES_PER_CELL = 4
"""Lanes are cut around blocked cells by sampling the footprint this many times per cell."""
SURVEY_HOVER_S = 2.0
"""--capture hover: how long the vehicle holds at each capture point."""
SURVEY_FOOTPRINT_BATCH = 128
"""Pictures whose footprints are tested against the map cells together (bounds the memory)."""
SURVEY_STRAIGHT_TOL_M = 1e-6
"""A work run whose vertices lie this close to the line from its first to its last is straight
(its pictures are placed at once)."""
TASK_EDGE_MARGIN_M = FENCE_MARGIN_M + 1.0
"""Lanes and sites stay this far inside the map edge, so they are inside the geofence."""
TRANSIT_WINDOW_MIN_M = 60.0
TRANSIT_WINDOW_FACTOR = 0.5
"""A transit is planned on the map cut to its ends' bounding box plus the larger of MIN and
FACTOR x their distance (much faster on large maps); the whole map if that fails."""
TRANSIT_TIGHT_WINDOW_MIN_M = 20.0
TRANSIT_TIGHT_WINDOW_FACTOR = 0.25
"""With the exact default planner a transit is first planned in this tighter window; its length
L proves it shortest when the ellipse of paths no longer than L (foci at the ends) lies inside,
and otherwise bounds the window cut to that ellipse."""
SURVEY_MIN_LANE_SPACING_M = 1.0
"""Closest lanes a survey lays: finer needs a camera no drone flies (a 70 deg lens at 1.4 m)."""
SURVEY_MIN_TRIGGER_M = 0.5
"""Closest pictures along a lane: the floor of the trigger distance (below it a camera at 5 m/s
would need 10 pictures a second)."""
SURVEY_MAX_LANE_M = 600_000.0
"""Most lane metres one survey job lays (600 km: a 4 km x 4 km area at 35 m with the default
camera, about 30 s to plan); more is refused before the lanes are laid, which alone took minutes
for 4,000 km."""
SURVEY_MAX_ROWS = 5_000
"""Most lane rows across the area (each row is laid and cut around obstacles at every candidate
angle)."""
SURVEY_MAX_CAPTURES = 20_000
"""Most hover capture points in one survey job (each is a stop the route is planned through)."""
SITES_MAX = 300
"""Most sites one ``--visit`` job takes: one distance field per site, then an order over all
of them (about 12 s of CPU at 300 sites on an open 1 km map); refused at once beyond it."""
SIZING_FLIGHT_SHARE = 0.9
"""A flight whose straight-line length is over this share of what one altitude profile holds is
refused before it is planned: detours around obstacles and the samples at every vertex add up to
the rest (a 4 km city survey: 496 km in straight lines, 512,236 samples as flown)."""
MISSION_ITEMS_PER_LANE = 4
"""Fewest mission items a surveyed lane needs: its two waypoints and the camera on and off."""
MISSION_ITEMS_FIXED = 3
"""Items every task mission has besides its work: take-off, speed, land or return."""
SITES_EXACT_MAX = 10
"""Up to this many sites the best order is exact (Held-Karp); beyond it 2-opt and Or-opt."""
SITES_FIELD_CELLS = 40_000
"""Distance fields are computed on a grid pooled to about this many cells (conservatively
blocked), which keeps one Dijkstra per site fast on large maps."""
FLEET_ALT_SEPARATION_M = 10.0
"""Vehicle k of a fleet flies k times this much above the scouting height: own altitude band."""
SITES_LOCAL_ROUNDS = 200
"""Bound on improvement rounds of the site-order local search."""
SITES_KICKS = 25
"""Double-bridge restarts of the site-order local search (iterated local search)."""

# --- Vehicle link: connection, transfer timers, readback (scoutgcs.link) --------------------------
GCS_SYSID = 255
"""Our own MAVLink system id (the usual ground-station id)."""
GCS_COMPID = 190
"""MAV_COMP_ID_MISSIONPLANNER: the component id a GCS uses for mission transfers."""
AUTOPILOT_COMPID = 1
"""MAV_COMP_ID_AUTOPILOT1: where transfers are addressed when the vehicle's compid is unknown."""
LINK_HEARTBEAT_INTERVAL_S = 1.0
TERRAIN_GRIDS_EAST = 8
TERRAIN_GRIDS_NORTH = 7
"""A TERRAIN_REQUEST mask covers 8 x 7 grids (56 bits, row major from the south-west)."""
TERRAIN_GRID_POINTS = 4
"""Each grid (one TERRAIN_DATA) holds 4 x 4 heights, ``grid_spacing`` apart."""
TERRAIN_SERVE_IDLE_S = 1.5
"""After an upload, terrain requests are answered until the vehicle is quiet this long ..."""
TERRAIN_SERVE_MAX_S = 20.0
"""... or for at most this long."""
"""Our heartbeat rate while connected (MAVLink's customary 1 Hz)."""
LINK_SIGNING_KEY_BYTES = 32
LINK_COMMAND_TIMEOUT_S = 120.0
"""Default --timeout of upload/download/clear: the bound on the whole command."""
LINK_DISCOVERY_S = 0.4
"""How long to keep listening after the first autopilot heartbeat for a second one (every system
is asked for a heartbeat at once, so this covers a round trip; the watch continues all command)."""
LINK_WAIT_REPORT_S = 1.0
"""How often "waiting for a heartbeat" progress is reported while nothing answers."""
LINK_TWIN_REWINDS = 3
"""Backward jumps of one (sysid, compid)'s packet sequence that prove two senders share it (one
sender's counter only skips ahead on loss)."""
LINK_REORDER_TOLERANCE = 8
"""A backward jump of at most this many packets is reordering on the link, not a second sender."""
LINK_IDENTITY_WAIT_S = 0.5
"""How long a fleet member's AUTOPILOT_VERSION (its hardware uid) is awaited; stacks that send
none are told apart by their ids and resolved address."""
FLEET_MAX_VEHICLES = 100
"""Most vehicles one fleet upload takes (each holds a socket); larger fleets are refused."""
FLEET_MAX_PARALLEL = 16
"""Vehicles connected or uploaded at the same time; the rest wait for a free slot."""
GROUND_LEVEL_TOL_M = 2.0
"""A downloaded first waypoint this close to the home altitude is "on the ground" (a second home
left by another tool's import, scoutgcs.link.traps)."""
LINK_WRONG_TYPE_ANSWERS = 2
"""Answers for another list (mission_type) in one transfer before it fails naming them: one may
be a late duplicate of the previous transfer, a second means the vehicle mixes the lists up."""
RTT_WINDOW_SAMPLES = 16
"""Round-trip samples kept; the timeout follows their median, robust to vehicle-side retries."""
RTT_MARGIN_FACTOR = 1.25
RTT_VARIANCE_FACTOR = 4.0
"""Timeout = RTT_MARGIN_FACTOR x median RTT + this many median deviations (K of RFC 6298)."""
RTT_BACKOFF_FACTOR = 1.5
"""Each consecutive timeout without progress stretches the next one by this factor."""
DOWNLOAD_BACKOFF_MAX = 2
"""A download's item re-requests stretch their timeout at most this many times (x 2.25)."""
ARDUPILOT_ALT_STEPS_PER_M = 100
"""ArduPilot stores a mission altitude as a whole number of centimetres (AP_Mission.cpp); every
other field of MISSION_ITEM_INT (degE7 integers, float32 altitude and parameters) reads back
exactly, so nothing else has a tolerance."""
READBACK_YAW_TOL_DEG = 0.01
"""PX4 stores yaw in radians and wraps it; compare yaw modulo 360 degrees."""


@dataclass(frozen=True)
class LinkSettings:
    """Timers and retries of the mission transfer (protocol.md A7, A12)."""

    initial_timeout_s: float = 0.5
    """Reply timeout before any round trip has been measured."""
    min_timeout_s: float = 0.05
    """Floor of the adaptive reply timeout (spurious resends are harmless, slow ones are not)."""
    max_timeout_s: float = 1.0
    """Ceiling of the adaptive timeout: below the vehicles' own re-request give-up times."""
    max_retries: int = 20
    """Consecutive timeouts without progress before a transfer gives up."""
    total_timeout_s: float = 120.0
    """Bound on one whole transfer (upload or download of one list)."""
    download_window: int = 4
    """Item requests kept outstanding while downloading from ArduPilot (others get 1)."""
    final_ack_retries: int = 5
    """Resends of the last item while waiting for the final ACK (it may simply have been lost).
    They are not backed off: MAVSDK's server never repeats a lost ACK, so five round trips of
    silence already make a stored list far likelier than five lost items, and a readback then
    settles it."""
    resend_window: int = 4
    """Most items one timeout resends: from the last one requested up to one past the furthest
    already sent, one further per timeout without progress. Lost requests in a row are then
    repaired in a few round trips; MAVSDK's server would not re-ask for them while our stray
    items keep restarting its timer."""
    upload_attempts: int = 4
    """Whole-upload attempts (cancel, then restart) after a retryable failure such as a lost ACK."""
    download_item_retries: int = 8
    """Re-requests without a new item before a download starts over (MAVSDK's server abandons a
    download after 5 repeated requests)."""
    download_attempts: int = 3
    """Whole-download attempts (from REQUEST_LIST again) after a retryable failure."""
    heartbeat_timeout_s: float = 5.0
    """How long to wait for the vehicle's first heartbeat (within the command's --timeout)."""
    home_wait_s: float = 1.0
    """How long to wait for HOME_POSITION after asking for it (only when a home is missing)."""
    busy_retries: int = 2
    """Upload restarts after the vehicle refused the count as busy (PX4 "IGN MISSION_COUNT")."""
    busy_wait_s: float = 5.5
    """Wait before such a restart: PX4 closes a stale transfer after 5 s of silence."""
    silent_retries: int = 5
    """Sends without any answer at all before a transfer gives up (a deaf or mis-keyed vehicle)."""
    silent_give_up_s: float = 3.0
    """...but never sooner than this after it started (a rebooting vehicle is back within it)."""

    def __post_init__(self) -> None:
        from scoutgcs.errors import ConfigError

        if not 0 < self.min_timeout_s <= self.initial_timeout_s <= self.max_timeout_s:
            raise ConfigError(
                "link timeouts: expected 0 < min_timeout_s <= initial_timeout_s <= max_timeout_s, "
                f"got {self.min_timeout_s}, {self.initial_timeout_s}, {self.max_timeout_s}"
            )
        for name in (
            "max_retries",
            "final_ack_retries",
            "resend_window",
            "download_window",
            "upload_attempts",
            "download_item_retries",
            "download_attempts",
            "silent_retries",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"link {name}: expected >= 1, got {getattr(self, name)}")
        for name in (
            "total_timeout_s",
            "heartbeat_timeout_s",
            "home_wait_s",
            "busy_wait_s",
            "silent_give_up_s",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"link {name}: expected > 0 s, got {getattr(self, name)}")


# --- Default 2D planner (scoutgcs.planning.path2d.default) ------------------------------------
DEFAULT_NEIGHBOURHOOD = "16"
"""Grid moves of the searches: "16" adds knight moves (metric within ~3 % of Euclidean)."""
DEFAULT_COARSE_TARGET_CELLS = 40_000
"""The coarse corridor search pools cells into blocks so that about this many blocks remain."""
DEFAULT_CORRIDOR_HALF_WIDTH_BLOCKS = 2
"""The fine search may stray this many blocks either side of the coarse path."""
DEFAULT_FINE_BLOCK_CELLS = 5
"""Block size (cells) of the last corridor level: the 1 km city's single level, measured good."""
DEFAULT_REFINE_RATIO = 4
"""Each nested corridor level uses blocks about this many times smaller than the one before."""
DEFAULT_SKIP_WINDOW = 8
"""The final fewest-vertex pass tries legs that skip up to this many vertices."""
DEFAULT_RELOCATE_RADIUS_CELLS = 4.0
"""A path vertex may slide onto a corner cell at most this far away per step of the refinement."""
DEFAULT_RELOCATE_MAX_ROUNDS = 30
"""Bound on refinement steps, per path vertex (each accepted step shortens the path)."""
DEFAULT_IMPROVE_TOL_M = 1e-9
"""A refinement step must lower the path cost by more than this to count."""
DEFAULT_CLEARANCE_DECAY_M = 5.0
"""Clearance preference: a metre costs 1 + w * exp(-clearance / this) (0 weight = shortest path)."""
REFERENCE_REGION_FACTOR = 1.03
"""Any-angle reference: 16-connected distances exceed Euclidean ones by at most this factor."""
REFERENCE_EDGE_BATCH = 4096
"""Any-angle reference: sight lines checked per segments_free call."""

# --- Exact any-angle search (scoutgcs.planning.path2d.visgraph) -------------------------------
EXACT_CORNER_OFFSET_M = 1e-3
"""Bends sit this far from the obstacle corner they wrap (diagonally, in free space): the infimum
touches the corner, which the supercover rule forbids; the excess is <= this x total turning."""
EXACT_MAX_CANDIDATES = 2_000_000
"""The exact search gives up (the grid planner's path stands) above this many corners in reach: a
memory guard only (a 1000^2 field of scattered cells has about 260,000 in reach)."""
EXACT_BULK_MAX_WORK = 500_000_000
"""Most corner-offset slots the bulk exact search may visit in its rings (about 25 ns each): the
1000^2 field of scattered cells needs 270 M, where sight is short and corners close fast. On a
regular street grid long open streets keep nearly every corner open out to the last ring (a 20 km
city at 10 m: 1.2 G); past the budget the search keeps the best path it has proved, the tube
pass's or the grid planner's, and says it is not the proven optimum."""
EXACT_ASTAR_MAX_CANDIDATES = 200_000
"""Up to this many corners in reach the compiled A* of visgraph runs (a street map of 2048^2 cells
has about 76,000); above it the taut graph is built in bulk."""
EXACT_DIRECT_MAX_CORNERS = 2_000
"""On maps with at most this many corners the default planner asks the compiled A* for each leg
straight away (2-3 ms on a 32^2 Moving AI map against 5 ms through the grid stages); on larger
maps the grid path's bound pays (a 2048^2 street grid: 1.1 s against 6.3 s a query)."""
EXACT_RING_RADIUS_CELLS = 16
"""The compiled A* looks for a corner's neighbours ring by ring out to this radius, collecting the
directions nearby squares hide; a corner that still sees out past it reads the blocks of
vertices that reach into a direction it may still see (16: measured against 8 and 24)."""
EXACT_SHADOW_SECTORS = 512
"""Direction sectors of the hidden-direction record: finer sectors close sooner at long range but
cost more per square (512 measured 1.5-2 x faster than 2048 and 256 on street and dense maps)."""
EXACT_BLOCK_CELLS = 16
"""Past the rings a corner takes the candidates of the blocks of this many vertices a side that
reach into a direction it may still see, and whose f via it may be within the frontier's batch."""
EXACT_MAP_CACHE_SIZE = 4
"""Maps whose corner index the exact search keeps (most recently used first): the legs of one
site, survey or campaign share one map."""
EXACT_GUIDE_TUBE_CELLS = 10
"""The bulk search first solves among the corners this close to the grid planner's path, whose
length then bounds the full search (its ellipse holds about half the corners)."""
EXACT_BULK_RADII = (3, 6, 10, 16, 24, 32, 48, 64, 128)
"""Box radii (cells) at which the bulk graph tries to prove that a corner sees nothing farther;
corners open beyond the last check every candidate with marched sight lines."""
EXACT_BULK_SECTORS = 64
"""Direction sectors of the bulk graph's sight certificates: a ring of farther corners is paired
only in the sectors a nearer box leaves open (finer sectors, fewer pairs, more bookkeeping)."""
EXACT_BULK_STENCIL_RADIUS = 16
"""Rings of the bulk graph up to this radius keep every pair stencil between calls (a few MB);
farther rings build the stencils of the pairs they meet."""
EXACT_BULK_CHUNK_ELEMENTS = 2_000_000
"""Array elements per vectorised chunk of the bulk graph's certificates and pairs (memory bound)."""
EXACT_TOL_M = 1e-9
"""Length comparisons of the exact search (relaxation, the ellipse bound, straight-vertex drops)."""
CORNER_GRAPH_MAX_CELLS = 1_100_000
"""Maps of at most this many cells (a 1 km city at 1 m) may get the per-map taut visibility graph
(scoutgcs.planning.path2d.corner_graph) and answer each query in one compiled call; larger maps
keep the general exact search (its per-cell lists would cost memory for every cell)."""
CORNER_GRAPH_MAX_CORNERS = 60_000
"""...and at most this many convex corners (a 256^2 map of scattered cells has 28,000; building
its graph takes several seconds); larger maps keep the general exact search."""
CORNER_GRAPH_EAGER_CORNERS = 4_000
"""Maps with at most this many corners (and CORNER_GRAPH_EAGER_CELLS cells) build their graph at
the first query (well under a second); larger ones wait for their CORNER_GRAPH_LAZY_QUERIES-th."""
CORNER_GRAPH_EAGER_CELLS = 300_000
"""...and at most this many cells: on a 1 km city at 1 m (1M cells, 288 corners) the graph takes
0.8 s, open streets sending every corner's search past its rings, against 50 ms for one query."""
CORNER_GRAPH_LAZY_QUERIES = 4
"""The query on one map that builds its graph when the map has more than
CORNER_GRAPH_EAGER_CORNERS corners or CORNER_GRAPH_EAGER_CELLS cells: one-off queries keep the
general search's small set-up, the legs of a site, survey or campaign win the build back many
times over."""
CORNER_GRAPH_MAX_CELL_ENTRIES = 20_000_000
"""Most (free cell, corner it may see) pairs the per-map graph keeps (12 bytes each while built,
4 after), so that a query's start reads its candidates instead of scanning for them."""
CORNER_GRAPH_MAX_FAR = 256
"""A query's start reads the per-cell lists while at most this many corners see out past the
rings (each is checked by every start); above it the start scans for its neighbours."""
CORNER_GRAPH_RING_RADIUS_CELLS = 32
"""The per-map graph finds each corner's neighbours ring by ring out to this radius; corners still
seeing out past it read the blocks of vertices beyond, and are checked by every query's start."""
CORNER_GRAPH_SECTORS = 128
"""Direction sectors of the per-map graph's hidden-direction record (its rings rarely pass 16
cells, where a square spans several 128ths of a turn)."""
CORNER_GRAPH_MAX_EDGES = 6_000_000
"""Most taut edges the per-map graph may hold (4 bytes each): long open sight lines on a
street map give each corner hundreds; past it the map keeps the general exact search."""
FLEET_LAUNCH_SPACING_M = 10.0
"""A fleet's take-off and landing points spread automatically around --start lie at least this
far apart, so that no two vehicles climb out of or land on the same spot."""


# --- Preflight check of mission files (scoutgcs.check) ----------------------------------------
CHECK_SAMPLE_SPACING_CELLS = 0.25
"""The flown line is sampled at most this many map cells apart (a quarter cell: an obstacle is
missed only where the line passes within an eighth of a cell of the vehicle's radius)."""
CHECK_MAX_SAMPLE_SPACING_M = 2.0
"""Sample spacing with no map, or over a map coarser than this allows (fence, fleet, figures)."""
CHECK_CHUNK_ELEMENTS = 1_000_000
"""Sample x neighbour-cell pairs evaluated per chunk of the flown line: one windowed raster read
each, so memory stays bounded on any flight length."""
CHECK_RADIUS_TOL_M = 0.02
"""An obstacle counts as within the vehicle radius when it is closer than the radius less this:
mission files round positions to 1e-7 degrees (about 1.1 cm), so a leg planned at exactly the
radius may come back a centimetre closer."""
CHECK_CHUNK_SAMPLES = 4096
"""At most this many consecutive samples per chunk (about a thousand cells of flight at the
sample spacing), so that even a diagonal stretch reads a window of about a square kilometre."""
CHECK_CHUNK_JUMP_CELLS = 64.0
"""A chunk also ends where consecutive points lie farther apart than this many cells."""
CHECK_HOME_GROUND_TOL_M = 1.0
"""A mission's home may differ this much from the ground (or the roof) beneath it."""
CHECK_CLIMB_ANGLE_TOL_DEG = 0.5
"""Climb and descent angles within this much of the limit pass (the planner keeps altitude
breakpoints to a few centimetres, which tilts a short leg by a fraction of a degree)."""
CHECK_TERRAIN_WINDOW_M = 10.0
"""The climb a terrain-following leg demands is measured over this much horizontal travel: an
autopilot does not chase bumps shorter than this (a DTM's cell-to-cell noise), while a cliff is
steeper over it than any climb limit."""
CHECK_TOUCHDOWN_CLEARANCE_M = 0.5
"""Take-off and landing are checked for obstacles from this height above the touchdown surface
(the surface the vehicle stands on is not an obstacle to it)."""
CHECK_RTL_ALT_ARDUPILOT_M = 15.0
"""Least return altitude above home of an ArduPilot RTL (RTL_ALT default, 1500 cm)."""
CHECK_RTL_ALT_PX4_M = 60.0
"""Least return altitude above home of a PX4 RTL (RTL_RETURN_ALT default)."""
CHECK_FLEET_MIN_HOME_DISTANCE_M = 5.0
"""Two vehicles of a fleet must take off at least this far apart."""
CHECK_FLEET_HORIZONTAL_SEPARATION_M = 10.0
"""Two vehicles closer than this horizontally ..."""
CHECK_FLEET_VERTICAL_SEPARATION_M = 5.0
"""... and this vertically (less than the fleet's altitude bands, FLEET_ALT_SEPARATION_M) ..."""
CHECK_FLEET_TIME_WINDOW_S = 10.0
"""... within this many seconds of each other (all sorties launch together) are a conflict."""
CHECK_FLEET_SAMPLE_SPACING_M = 2.0
"""The fleet check compares the flown lines at points this far apart."""


# --- Pictures and the map page (scoutgcs.app.render, render_tasks, scoutgcs.mappage) -----------
OBSTACLE_COLOUR_RAMP = ("#ffeda0", "#feb24c", "#f03b20", "#bd0026", "#5a0014")
"""Obstacle heights, low to high: warm colours, apart from the terrain's grey hillshade and
from the flight's colours, so a 15 m building never reads as a hill."""

# --- Building inspection and corridor scans (scoutgcs.tasks.inspect, scoutgcs.tasks.corridor) ---
INSPECT_MIN_BUILDING_M = 2.0
"""A column taller than this above the ground is part of a building (--building X,Y)."""
INSPECT_BOTTOM_M = 6.0
"""Default lowest orbit, metres above the ground at the building (above the 5 m clearance)."""
INSPECT_ROOF_MARGIN_M = 2.0
"""The highest orbit flies this far above the roof, so the roof edge is imaged."""
INSPECT_STANDOFF_M = 15.0
"""Default distance from the facade when neither --standoff nor --gsd is given."""
INSPECT_STANDOFF_CLEARANCE_M = 2.0
"""A standoff must exceed the vehicle radius by at least this much."""
INSPECT_IMAGE_WIDTH_PX = 4000
"""Default picture width in pixels, for --gsd (the ground sample distance across the image)."""
INSPECT_ARC_SEGMENTS = 4
"""Orbit corners are arcs of this many legs per quarter turn (the standoff holds to 2 %)."""
INSPECT_SIMPLIFY_M = 0.25
"""An orbit bent around neighbours drops vertices that move it less than this (well inside the
keep-out margin), so its mission stays short."""
INSPECT_KEEP_OUT_M = 0.5
"""A neighbour is kept this far beyond the vehicle radius when the orbit bends around it."""
INSPECT_RAMP_SLOPE_FRACTION = 0.9
"""Climbs between orbits use this share of the vehicle's steepest climb slope."""
INSPECT_FACADE_SAMPLE_M = 0.5
"""The facade is sampled this finely (along and up) to measure what the pictures see."""
INSPECT_WINDOW_M = 60.0
"""Neighbours are looked for this far beyond the orbit."""
INSPECT_MAX_INCIDENCE_DEG = 45.0
"""A facade point counts as imaged only by pictures looking at its wall at most this far off
square (steeper views smear the facade)."""
CORRIDOR_PIECE_M = 250.0
"""Corridor lanes are cut into pieces at most this long: the units sorties and vehicles share (a
2 km lane need not fit one sortie)."""
INSPECT_EXIT_ROUNDS = 6
"""Rounds to settle where the climb out of the orbits ends over uneven ground."""

FLIGHT_TIME_VERTICAL_LEG_M = 1e-3
"""A leg shorter than this horizontally is a vertical move to the flight-time model (no turn at
its ends): a climb straight up, placed in a local frame whose up axis leans away from its origin,
moves a few mm in x, y, far below a mission file's position resolution (1e-7 deg, about 1 cm)."""

# --- Region-scale campaigns on Dask (scoutgcs.campaign) ---
CAMPAIGN_BLOCK_FILL = 0.8
"""A block is sized so its estimated sortie (take-off, its own transit from its launch site and
back, lanes, landing) uses this fraction of --max-flight-time: turns, detours and the transit's
climbs only show once it is planned, and a block that still overflows becomes two sorties, never
a longer one."""
CAMPAIGN_MIN_BLOCK_M = 30.0
"""The smallest block side: below it a sortie would be mostly take-off and transit."""
CAMPAIGN_WINDOW_MARGIN_M = 60.0
"""A block's task reads the DSM/DTM over the box around the block (never its launch spot),
widened by this much: the entry point and the ways between lanes may leave the block a little."""
CAMPAIGN_TRANSIT_STEP_M = 50.0
"""The transit's legs: the DSM is read in one small window per leg, and each vertex flies above
the highest surface of the legs beside it."""
CAMPAIGN_TRANSIT_CLEARANCE_M = 10.0
"""The transit flies at least this far above the highest surface within the radius of each leg
(over open ground it keeps its band's height above the ground, like the survey)."""
CAMPAIGN_LAUNCH_OBSTACLE_M = 1.0
"""A take-off spot is free ground when the DSM stands at most this far above the DTM at it and
around it at the vehicle radius."""
CAMPAIGN_TRANSIT_SLOPE_SHARE = 0.8
"""The transit climbs and descends at most this share of the vehicle's climb limit."""
CAMPAIGN_TRANSIT_TOL_M = 0.5
"""Added to the vehicle radius around the transit line when its highest surface is read."""
CAMPAIGN_FIT_ROUNDS = 3
"""A block's survey is planned again at most this many times with less endurance when a composed
sortie (transit out, survey, transit back) comes out over --max-flight-time."""
CAMPAIGN_FIT_MARGIN_S = 5.0
"""Taken off the survey's endurance, beyond the overshoot, when it is planned again."""
CAMPAIGN_TURNAROUND_S = 300.0
"""Time on the ground between two sorties of one vehicle (land, swap the battery, take off)."""
CAMPAIGN_RETRIES = 2
"""Dask re-runs a block this many times after an unexpected failure or a lost worker."""
CAMPAIGN_CONNECT_TIMEOUT_S = 5.0
"""How long to wait for a ``--scheduler tcp://HOST:PORT`` to answer."""
CAMPAIGN_PREFLIGHT_TIMEOUT_S = 30.0
"""How long the pre-flight task (import scoutgcs, open the rasters) may take on every worker."""
CAMPAIGN_TILE_RESOLUTION_TOL = 1e-6
"""Tiles of one mosaic must agree on pixel size to this relative tolerance."""
CAMPAIGN_HOLD_STEP_S = 60.0
"""A sortie that would meet another vehicle waits this much longer on the ground, per round."""
CAMPAIGN_DECONFLICT_ROUNDS = 60
"""At most this many rounds of holds; what still meets after them is reported as a conflict."""
