"""Scenario TOML -> the settings each stage takes.

Tables: ``[map]`` (source, resolution, optional ``ground`` DTM and ``coords`` = "local" | "wgs84"),
``[start]`` / ``[target]`` (x, y[, z], or lat_deg, lon_deg[, z] with wgs84), optional ``[[via]]``
(x, y), ``[vehicle]`` (:class:`~scoutgcs.config.VehicleLimits` fields), ``[planner]``
(:class:`~scoutgcs.config.PlannerSettings` fields), optional ``[origin]`` (lat_deg, lon_deg,
alt_amsl_m), optional ``[mission]`` (:class:`~scoutgcs.config.MissionSettings` fields). Any other
table is kept as a raw dict in ``Scenario.tables``. Unknown keys in the known tables are errors: a
typo never passes silently.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.config import (
    LOCAL_MAX_ABS_M,
    SAMPLE_SPACING_MIN_M,
    MissionSettings,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError
from scoutgcs.inputs import loads_toml, read_text_file, show_number
from scoutgcs.maps.registry import resolve_map_source
from scoutgcs.mission.geo import GeoOrigin

__all__ = [
    "METHODS",
    "PROJECTIONS",
    "Point",
    "Scenario",
    "load_scenario",
    "loads_scenario",
    "validate_settings",
]

METHODS = ("default", "seed")
PROJECTIONS = ("band", "all")
Point = tuple[float, float, float | None]
"""x, y in local ENU metres and an optional z (None: the scouting height)."""

MAX_EXACT_INT = 2**53
"""Largest integer a scenario value may be: beyond it a float no longer holds it exactly."""

_KNOWN_TABLES = ("map", "start", "target", "via", "vehicle", "planner", "origin", "mission")


@dataclass(frozen=True)
class Scenario:
    """A planning scenario: where, from where to where, and with which limits and settings."""

    map_source: str
    """A map file (absolute, or relative to the working directory) or a ``builtin:`` name."""
    start: Point
    target: Point
    vehicle: VehicleLimits = field(default_factory=VehicleLimits)
    planner: PlannerSettings = field(default_factory=PlannerSettings)
    map_resolution_m: float | None = None
    via: tuple[tuple[float, float], ...] = ()
    origin: GeoOrigin | None = None
    mission: MissionSettings = field(default_factory=MissionSettings)
    tables: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Tables this module does not interpret, as parsed (for tools that extend a scenario)."""
    source: str = "<string>"
    coords: str = "local"
    """``wgs84``: start, target and via are (lat, lon) degrees ([map] coords)."""
    ground: str | None = None
    """A bare-earth DTM for a DSM map ([map] ground), resolved like the map source."""


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{where}: expected a number, got {show_number(value)}")
    if isinstance(value, int) and abs(value) > MAX_EXACT_INT:
        raise ConfigError(f"{where}: expected a number of sensible size, got {show_number(value)}")
    if not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if abs(value) > LOCAL_MAX_ABS_M:
        raise ConfigError(f"{where}: {value:g} is beyond +-{LOCAL_MAX_ABS_M:g}")
    return float(value)


def _table(doc: dict[str, Any], name: str, source: str) -> dict[str, Any] | None:
    raw = doc.get(name)
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: [{name}] must be a table, got {type(raw).__name__}")
    return raw


def _check_keys(raw: dict[str, Any], allowed: tuple[str, ...], where: str) -> None:
    for key in raw:
        if key not in allowed:
            raise ConfigError(
                f"{where}: unknown key {key!r} (expected one of {', '.join(allowed)})"
            )


def _terrain_keys(
    map_raw: dict[str, Any], source: str, base_dir: Path | None
) -> tuple[str, str | None]:
    """``coords`` (local or wgs84) and the ``ground`` DTM file of a [map] table."""
    coords = map_raw.get("coords", "local")
    if coords not in ("local", "wgs84"):
        raise ConfigError(f"{source}: [map] coords = {coords!r}, expected 'local' or 'wgs84'")
    ground = map_raw.get("ground")
    if ground is not None and (not isinstance(ground, str) or not ground):
        raise ConfigError(f"{source}: [map] ground: expected a GeoTIFF file name")
    return coords, None if ground is None else resolve_map_source(ground, base_dir)


def _geo_point_keys(raw: dict[str, Any], coords: str, where: str) -> dict[str, Any]:
    """With coords = "wgs84" a point is lat_deg, lon_deg (kept as x = lat, y = lon, the order of
    --start LAT,LON); local points are x, y."""
    geo = "lat_deg" in raw or "lon_deg" in raw
    if coords == "wgs84":
        if "x" in raw or "y" in raw or not ("lat_deg" in raw and "lon_deg" in raw):
            raise ConfigError(f"{where}: with [map] coords = 'wgs84' give lat_deg and lon_deg")
        out = {k: v for k, v in raw.items() if k not in ("lat_deg", "lon_deg")}
        return {"x": raw["lat_deg"], "y": raw["lon_deg"], **out}
    if geo:
        raise ConfigError(f"{where}: lat_deg/lon_deg need [map] coords = 'wgs84'")
    return raw


def _point(raw: dict[str, Any] | None, name: str, source: str, coords: str = "local") -> Point:
    where = f"{source}: [{name}]"
    if raw is None:
        raise ConfigError(f"{where} is missing (x, y[, z] in metres)")
    _check_keys(raw, ("x", "y", "z", "lat_deg", "lon_deg"), where)
    raw = _geo_point_keys(raw, coords, where)
    for key in ("x", "y"):
        if key not in raw:
            raise ConfigError(f"{where}: missing key {key!r}")
    x = _number(raw["x"], f"{where} x")
    y = _number(raw["y"], f"{where} y")
    z = _number(raw["z"], f"{where} z") if "z" in raw else None
    return (x, y, z)


def _settings(cls: type[Any], raw: dict[str, Any] | None, name: str, source: str) -> Any:
    """Build a settings dataclass from its table, checking each value against the field's type."""
    if raw is None:
        return cls()
    where = f"{source}: [{name}]"
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_keys(raw, tuple(fields), where)
    values: dict[str, Any] = {}
    for key, value in raw.items():
        kind = str(fields[key].type)
        if kind == "float" or (kind == "float | None" and value is not None):
            values[key] = _number(value, f"{where} {key}")
        elif kind.startswith("tuple[tuple[float"):
            if not isinstance(value, list) or not all(isinstance(v, list) for v in value):
                raise ConfigError(f"{where} {key}: expected a list of [x, y] or [x, y, z] points")
            values[key] = tuple(
                tuple(_number(c, f"{where} {key}[{i}]") for c in point)
                for i, point in enumerate(value)
            )
        elif kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(f"{where} {key}: expected true or false, got {value!r}")
            values[key] = value
        elif kind == "str":
            if not isinstance(value, str):
                raise ConfigError(f"{where} {key}: expected a string, got {value!r}")
            values[key] = value
        else:
            values[key] = value
    return cls(**values)


def validate_settings(vehicle: VehicleLimits, planner: PlannerSettings, where: str) -> None:
    """Raise :class:`ConfigError` for values no stage can use; ``where`` prefixes the message."""
    checks: list[tuple[str, float, bool, str]] = [
        ("vehicle radius_m", vehicle.radius_m, vehicle.radius_m >= 0, ">= 0"),
        (
            "vehicle vertical_clearance_m",
            vehicle.vertical_clearance_m,
            vehicle.vertical_clearance_m >= 0,
            ">= 0",
        ),
        ("vehicle max_alt_m", vehicle.max_alt_m, vehicle.max_alt_m > 0, "> 0"),
        ("vehicle min_alt_m", vehicle.min_alt_m, vehicle.min_alt_m >= 0, ">= 0"),
        ("vehicle max_climb_m", vehicle.max_climb_m, vehicle.max_climb_m > 0, "> 0"),
        ("vehicle step_m", vehicle.step_m, vehicle.step_m > 0, "> 0"),
        (
            "vehicle min_agl_m",
            vehicle.min_agl_floor_m(planner.scout_height_m),
            vehicle.min_agl_floor_m(planner.scout_height_m) >= 0,
            ">= 0",
        ),
        ("planner scout_height_m", planner.scout_height_m, planner.scout_height_m > 0, "> 0"),
        (
            "planner clearance_weight",
            planner.clearance_weight,
            planner.clearance_weight >= 0,
            ">= 0",
        ),
        (
            "planner altitude_tolerance_m",
            planner.altitude_tolerance_m,
            planner.altitude_tolerance_m >= 0,
            ">= 0",
        ),
        (
            "planner sample_spacing_m",
            planner.sample_spacing_m,
            planner.sample_spacing_m >= SAMPLE_SPACING_MIN_M,
            f">= {SAMPLE_SPACING_MIN_M:g} m",
        ),
    ]
    for name, value, ok, expected in checks:
        if not math.isfinite(value) or abs(value) > LOCAL_MAX_ABS_M:
            raise ConfigError(
                f"{where}: {name} = {value:g}, expected a finite number within "
                f"+-{LOCAL_MAX_ABS_M:g}"
            )
        if not ok:
            raise ConfigError(f"{where}: {name} = {value:g}, expected {expected}")
    # A floor the user gave must fit under the ceiling; the default one follows the scouting
    # height, whose own clash with the ceiling is named where the start altitude is checked.
    min_agl_m = vehicle.min_agl_floor_m(planner.scout_height_m)
    if vehicle.min_agl_m is not None and min_agl_m >= vehicle.max_alt_m:
        raise ConfigError(
            f"{where}: vehicle min_agl_m = {min_agl_m:g} (--min-agl), expected below the "
            f"ceiling max_alt_m = {vehicle.max_alt_m:g} (--max-alt)"
        )
    if planner.method not in METHODS:
        raise ConfigError(
            f"{where}: planner method {planner.method!r}, expected one of {', '.join(METHODS)}"
        )
    if planner.projection not in PROJECTIONS:
        raise ConfigError(
            f"{where}: planner projection {planner.projection!r}, "
            f"expected one of {', '.join(PROJECTIONS)}"
        )


def loads_scenario(text: str, source: str = "<string>", base_dir: Path | None = None) -> Scenario:
    """Parse a scenario from TOML text; relative map paths resolve against ``base_dir``."""
    try:
        doc = loads_toml(text, error=ConfigError)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    map_raw = _table(doc, "map", source)
    if map_raw is None:
        raise ConfigError(f"{source}: [map] is missing (source = a file or builtin:NAME)")
    _check_keys(map_raw, ("source", "resolution", "ground", "coords"), f"{source}: [map]")
    coords, ground = _terrain_keys(map_raw, source, base_dir)
    map_source = map_raw.get("source")
    if not isinstance(map_source, str) or not map_source:
        raise ConfigError(f"{source}: [map] source: expected a file or builtin:NAME")
    resolution = (
        _number(map_raw["resolution"], f"{source}: [map] resolution")
        if "resolution" in map_raw
        else None
    )
    if resolution is not None and resolution <= 0:
        raise ConfigError(f"{source}: [map] resolution = {resolution:g}, expected > 0")
    via_raw = doc.get("via", [])
    if not isinstance(via_raw, list) or not all(isinstance(v, dict) for v in via_raw):
        raise ConfigError(f"{source}: via must be an array of tables [[via]] with x, y")
    via: list[tuple[float, float]] = []
    for i, item in enumerate(via_raw):
        where = f"{source}: [[via]] {i}"
        _check_keys(item, ("x", "y", "lat_deg", "lon_deg"), where)
        item = _geo_point_keys(item, coords, where)
        if "x" not in item or "y" not in item:
            raise ConfigError(f"{where}: needs x and y")
        via.append((_number(item["x"], f"{where} x"), _number(item["y"], f"{where} y")))
    vehicle = _settings(VehicleLimits, _table(doc, "vehicle", source), "vehicle", source)
    planner = _settings(PlannerSettings, _table(doc, "planner", source), "planner", source)
    validate_settings(vehicle, planner, source)
    origin = None
    origin_raw = _table(doc, "origin", source)
    if origin_raw is not None:
        where = f"{source}: [origin]"
        _check_keys(origin_raw, ("lat_deg", "lon_deg", "alt_amsl_m"), where)
        if "lat_deg" not in origin_raw or "lon_deg" not in origin_raw:
            raise ConfigError(f"{where}: needs lat_deg and lon_deg")
        try:
            origin = GeoOrigin(**origin_raw)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from exc
    mission = _settings(MissionSettings, _table(doc, "mission", source), "mission", source)
    tables = {k: v for k, v in doc.items() if k not in _KNOWN_TABLES and isinstance(v, dict)}
    stray = [k for k, v in doc.items() if k not in _KNOWN_TABLES and not isinstance(v, dict)]
    if stray:
        raise ConfigError(f"{source}: top-level key {stray[0]!r} is not in a table")
    return Scenario(
        map_source=resolve_map_source(map_source, base_dir),
        start=_point(_table(doc, "start", source), "start", source, coords),
        target=_point(_table(doc, "target", source), "target", source, coords),
        vehicle=vehicle,
        planner=planner,
        map_resolution_m=resolution,
        via=tuple(via),
        origin=origin,
        mission=mission,
        tables=tables,
        source=source,
        coords=coords,
        ground=ground,
    )


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read a scenario TOML file; errors name the file, the table and the key."""
    p = Path(path)
    text = read_text_file(p, error=ConfigError, what="scenario")
    return loads_scenario(text, str(p), p.resolve().parent)
