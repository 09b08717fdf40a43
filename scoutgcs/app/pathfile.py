"""The path JSON (``-o path.json``): the local plan as an exchange file (schema in design.md).

``{"frame": "local_enu", "units": "m", "waypoints": [[x, y, z], ...], "start": [x, y, z],
"target": [x, y, z], "origin": {"lat_deg", "lon_deg", "alt_amsl_m"} | null, "metrics": {...}}``,
optionally with ``"home": [x, y, z]`` (the take-off point on the ground, in the same frame: the
mission's home; files without it take off from the first waypoint at the origin's altitude), with
``"map": {"source", "resolution_m", "ground"}`` (``ground``: the ``--ground`` DTM the plan used,
or null) and ``"settings": {"radius_m",
"vertical_clearance_m", "max_alt_m", "min_alt_m", "scout_height_m", "projection"}`` so that a
picture can be redrawn from the file alone (older files without them still load). A relative map
source is relative to the directory of the path file. Parsing is pure (``str`` in, value out) and
names the bad field; writing is atomic.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scoutgcs.atomic import write_text_atomic
from scoutgcs.config import LOCAL_MAX_ABS_M, PATH_MAX_WAYPOINTS, PlannerSettings, VehicleLimits
from scoutgcs.errors import ConfigError, MissionFormatError
from scoutgcs.inputs import loads_json, read_text_file
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.trajectory import FloatArray, frozen_array

__all__ = [
    "MapRef",
    "PathFile",
    "PathSettings",
    "dumps_path_json",
    "loads_path_json",
    "read_path_json",
    "write_path_json",
]

FRAME = "local_enu"
UNITS = "m"
Metric = float | int | str | bool | None


@dataclass(frozen=True)
class MapRef:
    """Where a plan's map came from: a file (relative to the path file) or a ``builtin:`` name."""

    source: str
    resolution_m: float
    ground: str | None = None
    """The ``--ground`` DTM the plan used (relative like ``source``), None if it used none."""
    ground_recorded: bool = True
    """False for path files written before ``ground`` was recorded: which ground they used is
    unknown, so a reader says so."""


_SETTINGS_FIELDS = (
    "radius_m",
    "vertical_clearance_m",
    "max_alt_m",
    "min_alt_m",
    "scout_height_m",
    "projection",
)


@dataclass(frozen=True)
class PathSettings:
    """The limits that shape a plan's picture: keep-out margin, floors, ceiling, scouting height."""

    radius_m: float
    vertical_clearance_m: float
    max_alt_m: float
    min_alt_m: float
    scout_height_m: float
    projection: str

    @classmethod
    def from_settings(cls, vehicle: VehicleLimits, planner: PlannerSettings) -> PathSettings:
        return cls(
            vehicle.radius_m,
            vehicle.vertical_clearance_m,
            vehicle.max_alt_m,
            vehicle.min_alt_m,
            planner.scout_height_m,
            planner.projection,
        )

    def vehicle(self) -> VehicleLimits:
        """Default vehicle limits with these fields set."""
        return VehicleLimits(
            radius_m=self.radius_m,
            vertical_clearance_m=self.vertical_clearance_m,
            max_alt_m=self.max_alt_m,
            min_alt_m=self.min_alt_m,
        )

    def planner(self) -> PlannerSettings:
        """Default planner settings with these fields set."""
        return PlannerSettings(scout_height_m=self.scout_height_m, projection=self.projection)


@dataclass(frozen=True)
class PathFile:
    """A path file's content: waypoints (N, 3) in local ENU metres, start to target inclusive."""

    waypoints_m: FloatArray = field(repr=False)
    start_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    origin: GeoOrigin | None = None
    metrics: dict[str, Metric] = field(default_factory=dict)
    map: MapRef | None = None
    settings: PathSettings | None = None
    home_m: tuple[float, float, float] | None = None
    """The take-off point on the ground (local frame); None: the first waypoint, z = 0."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints_m", frozen_array(self.waypoints_m))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def dumps_path_json(data: PathFile) -> str:
    """The JSON text of ``data`` (non-finite metrics become null: JSON has no inf or NaN)."""
    metrics: dict[str, Metric] = {}
    for key, value in data.metrics.items():
        metrics[key] = _finite(float(value)) if isinstance(value, float) else value
    doc: dict[str, Any] = {
        "frame": FRAME,
        "units": UNITS,
        "waypoints": [[float(v) for v in row] for row in np.asarray(data.waypoints_m)],
        "start": [float(v) for v in data.start_m],
        "target": [float(v) for v in data.target_m],
        "origin": None
        if data.origin is None
        else {
            "lat_deg": data.origin.lat_deg,
            "lon_deg": data.origin.lon_deg,
            "alt_amsl_m": data.origin.alt_amsl_m,
        },
        "metrics": metrics,
    }
    if data.home_m is not None:
        doc["home"] = [float(v) for v in data.home_m]
    if data.map is not None:
        doc["map"] = {
            "source": data.map.source,
            "resolution_m": float(data.map.resolution_m),
            "ground": data.map.ground,
        }
    if data.settings is not None:
        doc["settings"] = {
            key: getattr(data.settings, key)
            if key == "projection"
            else float(getattr(data.settings, key))
            for key in _SETTINGS_FIELDS
        }
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


def _point(value: object, where: str) -> tuple[float, float, float]:
    numbers = (
        [float(v) for v in value if isinstance(v, int | float) and not isinstance(v, bool)]
        if isinstance(value, list)
        else []
    )
    if not isinstance(value, list) or len(value) != 3 or len(numbers) != 3:
        raise MissionFormatError(f"{where}: expected [x, y, z] of 3 finite numbers, got {value!r}")
    if not all(math.isfinite(v) for v in numbers):
        raise MissionFormatError(f"{where}: expected [x, y, z] of 3 finite numbers, got {value!r}")
    if max(abs(v) for v in numbers) > LOCAL_MAX_ABS_M:
        raise MissionFormatError(
            f"{where}: {value!r} is more than {LOCAL_MAX_ABS_M:g} m from the origin"
        )
    return (numbers[0], numbers[1], numbers[2])


def loads_path_json(text: str, source: str = "<string>") -> PathFile:
    """Parse a path JSON document; ``source`` names it in error messages."""
    try:
        doc = loads_json(text, error=MissionFormatError)
    except MissionFormatError as exc:
        raise MissionFormatError(f"{source}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise MissionFormatError(f"{source}: not JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(doc, dict):
        raise MissionFormatError(f"{source}: expected a JSON object, got {type(doc).__name__}")
    for key in ("frame", "units", "waypoints", "start", "target"):
        if key not in doc:
            raise MissionFormatError(f"{source}: missing field {key!r}")
    if doc["frame"] != FRAME:
        raise MissionFormatError(f"{source}: frame {doc['frame']!r}, expected {FRAME!r}")
    if doc["units"] != UNITS:
        raise MissionFormatError(f"{source}: units {doc['units']!r}, expected {UNITS!r}")
    raw = doc["waypoints"]
    if not isinstance(raw, list) or not raw:
        raise MissionFormatError(f"{source}: waypoints must be a non-empty list of [x, y, z]")
    if len(raw) > PATH_MAX_WAYPOINTS:
        raise MissionFormatError(
            f"{source}: {len(raw):,} waypoints; a path holds at most {PATH_MAX_WAYPOINTS:,}"
        )
    waypoints = np.array([_point(p, f"{source}: waypoints[{i}]") for i, p in enumerate(raw)])
    start = _point(doc["start"], f"{source}: start")
    target = _point(doc["target"], f"{source}: target")
    origin = None
    raw_origin = doc.get("origin")
    if raw_origin is not None:
        if not isinstance(raw_origin, dict):
            raise MissionFormatError(f"{source}: origin must be an object or null")
        extra = set(raw_origin) - {"lat_deg", "lon_deg", "alt_amsl_m"}
        if extra or not {"lat_deg", "lon_deg"} <= set(raw_origin):
            raise MissionFormatError(
                f"{source}: origin needs lat_deg, lon_deg[, alt_amsl_m], got {sorted(raw_origin)}"
            )
        try:
            origin = GeoOrigin(**raw_origin)
        except ConfigError as exc:
            raise MissionFormatError(f"{source}: {exc}") from exc
    home = None if doc.get("home") is None else _point(doc["home"], f"{source}: home")
    metrics = doc.get("metrics", {})
    if not isinstance(metrics, dict):
        raise MissionFormatError(f"{source}: metrics must be an object")
    for key, value in metrics.items():
        if isinstance(value, list | dict):
            raise MissionFormatError(f"{source}: metrics.{key} must be a number, string or null")
    return PathFile(
        waypoints,
        start,
        target,
        origin,
        dict(metrics),
        _map_ref(doc.get("map"), source),
        _path_settings(doc.get("settings"), source),
        home,
    )


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MissionFormatError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _map_ref(raw: object, source: str) -> MapRef | None:
    if raw is None:
        return None
    if not isinstance(raw, dict) or not (
        {"source", "resolution_m"} <= set(raw) <= {"source", "resolution_m", "ground"}
    ):
        got = sorted(raw) if isinstance(raw, dict) else type(raw).__name__
        raise MissionFormatError(
            f"{source}: map needs source and resolution_m (and optionally ground), got {got}"
        )
    src = raw["source"]
    if not isinstance(src, str) or not src:
        raise MissionFormatError(
            f"{source}: map.source: expected a file or builtin:NAME, got {src!r}"
        )
    res = _number(raw["resolution_m"], f"{source}: map.resolution_m")
    if res <= 0:
        raise MissionFormatError(f"{source}: map.resolution_m = {res:g}, expected > 0")
    ground = raw.get("ground")
    if ground is not None and (not isinstance(ground, str) or not ground):
        raise MissionFormatError(
            f"{source}: map.ground: expected a DTM file name or null, got {ground!r}"
        )
    return MapRef(src, res, ground, ground_recorded="ground" in raw)


def _path_settings(raw: object, source: str) -> PathSettings | None:
    from scoutgcs.app.scenario import validate_settings

    if raw is None:
        return None
    if not isinstance(raw, dict) or set(raw) != set(_SETTINGS_FIELDS):
        got = sorted(raw) if isinstance(raw, dict) else type(raw).__name__
        raise MissionFormatError(
            f"{source}: settings needs exactly {', '.join(_SETTINGS_FIELDS)}, got {got}"
        )
    projection = raw["projection"]
    if not isinstance(projection, str):
        raise MissionFormatError(f"{source}: settings.projection: expected a string")
    n = {k: _number(raw[k], f"{source}: settings.{k}") for k in _SETTINGS_FIELDS[:-1]}
    settings = PathSettings(
        radius_m=n["radius_m"],
        vertical_clearance_m=n["vertical_clearance_m"],
        max_alt_m=n["max_alt_m"],
        min_alt_m=n["min_alt_m"],
        scout_height_m=n["scout_height_m"],
        projection=projection,
    )
    try:
        validate_settings(settings.vehicle(), settings.planner(), f"{source}: settings")
    except ConfigError as exc:
        raise MissionFormatError(str(exc)) from None
    return settings


def write_path_json(path: str | os.PathLike[str], data: PathFile) -> None:
    """Write ``data`` atomically: a temporary file in the same directory, then ``os.replace``."""
    write_text_atomic(path, dumps_path_json(data), error=MissionFormatError)


def read_path_json(path: str | os.PathLike[str]) -> PathFile:
    """Read and validate a path JSON file; errors name the file and the field."""
    p = Path(path)
    text = read_text_file(p, error=MissionFormatError, what="path")
    return loads_path_json(text, str(p))
