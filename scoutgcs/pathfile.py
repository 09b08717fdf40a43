"""The path JSON (``-o path.json``): the local plan as an exchange file (schema in design.md).

``{"frame": "local_enu", "units": "m", "waypoints": [[x, y, z], ...], "start": [x, y, z],
"target": [x, y, z], "origin": {"lat_deg", "lon_deg", "alt_amsl_m"} | null, "metrics": {...}}``.
Parsing is pure (``str`` in, value out) and names the bad field; writing is atomic.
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
from scoutgcs.errors import ConfigError, MissionFormatError
from scoutgcs.geo import GeoOrigin
from scoutgcs.trajectory import FloatArray, frozen_array

__all__ = ["PathFile", "dumps_path_json", "loads_path_json", "read_path_json", "write_path_json"]

FRAME = "local_enu"
UNITS = "m"
Metric = float | int | str | bool | None


@dataclass(frozen=True)
class PathFile:
    """A path file's content: waypoints (N, 3) in local ENU metres, start to target inclusive."""

    waypoints_m: FloatArray = field(repr=False)
    start_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    origin: GeoOrigin | None = None
    metrics: dict[str, Metric] = field(default_factory=dict)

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
    return (numbers[0], numbers[1], numbers[2])


def loads_path_json(text: str, source: str = "<string>") -> PathFile:
    """Parse a path JSON document; ``source`` names it in error messages."""
    try:
        doc = json.loads(text)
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
    metrics = doc.get("metrics", {})
    if not isinstance(metrics, dict):
        raise MissionFormatError(f"{source}: metrics must be an object")
    for key, value in metrics.items():
        if isinstance(value, list | dict):
            raise MissionFormatError(f"{source}: metrics.{key} must be a number, string or null")
    return PathFile(waypoints, start, target, origin, dict(metrics))


def write_path_json(path: str | os.PathLike[str], data: PathFile) -> None:
    """Write ``data`` atomically: a temporary file in the same directory, then ``os.replace``."""
    write_text_atomic(path, dumps_path_json(data), error=MissionFormatError)


def read_path_json(path: str | os.PathLike[str]) -> PathFile:
    """Read and validate a path JSON file; errors name the file and the field."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise MissionFormatError(f"{p}: cannot read ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise MissionFormatError(f"{p}: not UTF-8 text") from exc
    return loads_path_json(text, str(p))
