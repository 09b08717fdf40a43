"""Settings built from ``plan``'s flags, shared by ``plan``, ``plan --visit`` and ``survey``."""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any

from scoutgcs.config import LOCAL_MAX_ABS_M, MissionSettings
from scoutgcs.errors import ConfigError


def parse_flag_point(
    text: str, flag: str, dims: tuple[int, ...] = (2, 3), coords: str = "local"
) -> tuple[float, ...]:
    """X,Y[,Z] metres (or LAT,LON[,H] with --coords wgs84) from a flag's text, checked."""
    parts = [s.strip() for s in text.split(",")]
    names = {2: "X,Y", 3: "X,Y,Z"} if coords == "local" else {2: "LAT,LON", 3: "LAT,LON,H"}
    shape = " or ".join(names[d] for d in dims)
    unit = "in metres" if coords == "local" else "(degrees; H in metres above ground)"
    try:
        values = tuple(float(s) for s in parts)
    except ValueError:
        raise ConfigError(f"{flag} {text!r}: expected {shape} {unit}") from None
    if len(values) not in dims or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{flag} {text!r}: expected {shape} {unit} (finite numbers)")
    if not all(abs(v) <= LOCAL_MAX_ABS_M for v in values):
        raise ConfigError(
            f"{flag} {text!r}: expected {shape} {unit} within {LOCAL_MAX_ABS_M:g} of the origin"
        )
    return values


def map_origin(m: Any, origin: Any, from_flag: bool) -> Any:
    """A georeferenced map brings its own origin (home = the start on the ground)."""
    from scoutgcs.mission.geo import GeoOrigin

    if m.geo is None:
        return origin
    if from_flag:
        raise ConfigError(
            f"--origin is not used with the georeferenced map {m.source}: home is the start on "
            "the ground, placed by the map"
        )
    return GeoOrigin(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)


def mission_settings_from_flags(args: argparse.Namespace, base: MissionSettings) -> MissionSettings:
    """The scenario's [mission] settings with the command-line flags on top."""
    rally = tuple(parse_flag_point(r, "--rally") for r in args.rally)
    changes = {
        k: v
        for k, v in {
            "autopilot": args.autopilot,
            "speed_m_s": args.speed,
            "trigger_distance_m": args.trigger_distance,
            "overlap": args.overlap,
            "camera_hfov_deg": args.camera_fov,
            "camera": False if args.no_camera else None,
            "acceptance_radius_m": args.acceptance_radius,
            "end": args.end,
            "alt_frame": args.alt_frame,
            "fence": args.fence,
            "fence_margin_m": args.fence_margin,
            "rally_points_m": rally or None,
            "scout_height_m": args.height,
        }.items()
        if v is not None
    }
    return dataclasses.replace(base, **changes)
