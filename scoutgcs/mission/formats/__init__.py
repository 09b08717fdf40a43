"""Mission file formats, one module per format, joined in a registry by file suffix.

Each format module is pure ``str <-> Mission``: ``dumps(mission, *, strict=False) -> str`` and
``loads(text, source_name, *, autopilot=None) -> Mission``, plus ``SUFFIXES`` and ``HOLDS_FENCE``
(whether it can carry the fence and rally lists). This module adds the file edge: reading with one
line per error, and atomic writing (a temporary file in the same directory, then ``os.replace``).
"""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType
from typing import Protocol, cast

import numpy as np

from scoutgcs.atomic import write_text_atomic as _write_text_atomic
from scoutgcs.config import MissionSettings
from scoutgcs.errors import MissionFormatError
from scoutgcs.inputs import read_text_file
from scoutgcs.mission.formats import geojson, qgc_plan, qgc_wpl
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import Autopilot, Mission, MissionItem, expand_mission


class MissionFormat(Protocol):
    """What a format module provides."""

    SUFFIXES: tuple[str, ...]
    HOLDS_FENCE: bool

    def dumps(self, mission: Mission, *, strict: bool = False) -> str: ...

    def loads(
        self, text: str, source_name: str = ..., *, autopilot: Autopilot | None = None
    ) -> Mission: ...


_MODULES: tuple[ModuleType, ...] = (qgc_plan, qgc_wpl, geojson)
REGISTRY: dict[str, MissionFormat] = {
    suffix: cast(MissionFormat, module) for module in _MODULES for suffix in module.SUFFIXES
}
"""Suffix (lower case, with the dot) -> format module."""


def format_for(path: str | os.PathLike[str]) -> MissionFormat:
    """The format module for ``path``'s suffix; :class:`MissionFormatError` names the known ones."""
    suffix = Path(path).suffix.lower()
    try:
        return REGISTRY[suffix]
    except KeyError:
        known = ", ".join(sorted(REGISTRY))
        raise MissionFormatError(
            f"{path}: unknown mission file suffix {suffix or '(none)'!r}; expected one of {known}"
        ) from None


def read_mission(path: str | os.PathLike[str], *, autopilot: Autopilot | None = None) -> Mission:
    """Read a mission file by its suffix (``autopilot`` only matters for ``.waypoints``).

    A file with no items at all is refused: there is nothing to convert or fly (clearing a vehicle
    is ``scoutgcs clear``).
    """
    fmt = format_for(path)
    text = read_text_file(path, error=MissionFormatError, what="mission")
    mission = fmt.loads(text, str(path), autopilot=autopilot)
    if not (mission.items or mission.fence or mission.rally):
        raise MissionFormatError(f"{path}: the file holds no mission, fence or rally items")
    return mission


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` so that ``path`` is either untouched or complete, never half-written."""
    _write_text_atomic(path, text, error=MissionFormatError)


def write_mission(path: str | os.PathLike[str], mission: Mission, *, strict: bool = False) -> None:
    """Write ``mission`` in the format of ``path``'s suffix, atomically.

    With ``strict``, a format that cannot hold the fence or rally list refuses instead of
    leaving them out.
    """
    fmt = format_for(path)
    try:
        text = fmt.dumps(mission, strict=strict)
    except MissionFormatError as exc:
        raise MissionFormatError(f"{path}: {exc}") from None
    write_text_atomic(path, text)


def dropped_lists(path: str | os.PathLike[str], mission: Mission) -> tuple[str, ...]:
    """Names of the lists (``fence``, ``rally``) that writing ``mission`` to ``path`` leaves out."""
    if format_for(path).HOLDS_FENCE:
        return ()
    return tuple(
        name for name, items in (("fence", mission.fence), ("rally", mission.rally)) if items
    )


def mission_from_path(
    points_enu: object,
    origin: GeoOrigin,
    settings: MissionSettings,
    *,
    fence: tuple[MissionItem, ...] = (),
    rally: tuple[MissionItem, ...] = (),
) -> Mission:
    """The seam for path files: an (N, 3) local ENU array or a Path3D -> the expanded Mission."""
    pts = np.asarray(getattr(points_enu, "points_m", points_enu), dtype=np.float64)
    return expand_mission(pts, origin, settings, fence=fence, rally=rally)


__all__ = [
    "REGISTRY",
    "MissionFormat",
    "dropped_lists",
    "format_for",
    "mission_from_path",
    "read_mission",
    "write_mission",
    "write_text_atomic",
]
