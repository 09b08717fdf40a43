"""Mission file formats, one module per format, joined in a registry by file suffix.

Each format module is pure ``str <-> Mission``: ``dumps(mission, *, strict=False, options) -> str``
and ``loads(text, source_name, *, autopilot=None) -> Mission``, plus ``SUFFIXES``, ``LISTS`` (which
of the mission, fence and rally lists it holds) and ``HOLDS_FENCE``. A format written as bytes
(KMZ) sets ``BINARY`` and adds ``dumpb(mission, suffix, *, strict, options) -> bytes``.
:class:`~scoutgcs.mission.formats.options.WriteOptions` says which loader a file is for and what
survey area it shows. This module adds the file
edge: reading with one line per error, and atomic writing (a temporary file in the same
directory, then ``os.replace``).

Writing goes by suffix (``x.fence.txt`` and ``x.rally.txt`` before plain ``.txt``). Reading goes
by suffix too, except where the suffix does not say (``.txt``, which Mission Planner, MAVProxy and
ArduPilot's tests use for WPL, fence and rally files alike, or none): there the content decides.
What a reader changed or assumed is in ``mission.extras["notes"]`` (:func:`notes`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Protocol, cast

import numpy as np

from scoutgcs.atomic import write_atomically
from scoutgcs.atomic import write_text_atomic as _write_text_atomic
from scoutgcs.config import MissionSettings
from scoutgcs.errors import MissionFormatError
from scoutgcs.inputs import read_text_file
from scoutgcs.mission.formats import geojson, kml, mavproxy_text, qgc_plan, qgc_wpl
from scoutgcs.mission.formats.options import DEFAULT_OPTIONS, WriteOptions
from scoutgcs.mission.geo import GeoOrigin
from scoutgcs.mission.items import Autopilot, Mission, MissionItem, MissionType, expand_mission


class MissionFormat(Protocol):
    """What a format module provides."""

    SUFFIXES: tuple[str, ...]
    LISTS: tuple[MissionType, ...]
    HOLDS_FENCE: bool

    def dumps(
        self, mission: Mission, *, strict: bool = False, options: WriteOptions = ...
    ) -> str: ...

    def loads(
        self, text: str, source_name: str = ..., *, autopilot: Autopilot | None = None
    ) -> Mission: ...


_FORMATS: tuple[ModuleType | qgc_wpl.ListFile, ...] = (
    qgc_plan,
    qgc_wpl,
    geojson,
    kml,
    qgc_wpl.FENCE_FILE,
    qgc_wpl.RALLY_FILE,
)
REGISTRY: dict[str, MissionFormat] = {
    suffix: cast(MissionFormat, fmt) for fmt in _FORMATS for suffix in fmt.SUFFIXES
}
"""Suffix (lower case, with the dot; ``.fence.txt`` counts as one) -> format."""

BY_CONTENT_SUFFIXES = (".txt", *qgc_wpl.FENCE_FILE.SUFFIXES, *qgc_wpl.RALLY_FILE.SUFFIXES, "")
"""Suffixes that do not say what a file holds: read by content."""


def _suffix(path: str | os.PathLike[str]) -> str:
    name = Path(path).name.lower()
    for suffix in sorted(REGISTRY, key=len, reverse=True):
        if name.endswith(suffix) and len(name) > len(suffix):
            return suffix
    return Path(path).suffix.lower()


def format_for(path: str | os.PathLike[str]) -> MissionFormat:
    """The format for ``path``'s suffix; :class:`MissionFormatError` names the known ones."""
    suffix = _suffix(path)
    try:
        return REGISTRY[suffix]
    except KeyError:
        known = ", ".join(sorted(REGISTRY))
        raise MissionFormatError(
            f"{path}: unknown mission file suffix {suffix or '(none)'!r}; expected one of {known}"
        ) from None


Reader = Callable[[str, str, "Autopilot | None"], Mission]


def _read_plan(text: str, name: str, autopilot: Autopilot | None) -> Mission:
    return qgc_plan.loads(text, name, autopilot=autopilot)


def _read_wpl(text: str, name: str, autopilot: Autopilot | None) -> Mission:
    return qgc_wpl.loads(text, name, autopilot=autopilot)


def _read_geojson(text: str, name: str, autopilot: Autopilot | None) -> Mission:
    return geojson.loads(text, name, autopilot=autopilot)


def _read_fence_points(text: str, name: str, autopilot: Autopilot | None) -> Mission:
    return mavproxy_text.loads_fence(text, name)


def _read_rally_points(text: str, name: str, autopilot: Autopilot | None) -> Mission:
    return mavproxy_text.loads_rally(text, name)


def reader_for_content(text: str, source_name: str) -> Reader:
    """The reader for ``text`` by what it holds: a WPL header, a QGC plan or GeoJSON (JSON),
    MAVProxy's fence points (``lat lon`` lines) or rally lines (``RALLY ...``)."""
    head = text.lstrip("\ufeff \t\r\n")
    if head.startswith("QGC WPL"):
        return _read_wpl
    if head.startswith("{"):
        return _read_geojson if '"FeatureCollection"' in head[:4096] else _read_plan
    if mavproxy_text.looks_like_rally(text):
        return _read_rally_points
    if mavproxy_text.looks_like_fence(text):
        return _read_fence_points
    first = head.split("\n", 1)[0].strip()[:40]
    raise MissionFormatError(
        f"{source_name}: not a mission, fence or rally file (expected a 'QGC WPL 110' header, a "
        f"QGC plan or GeoJSON, MAVProxy fence points 'lat lon' or 'RALLY' lines), got {first!r}"
    )


def notes(mission: Mission) -> list[str]:
    """What the reader changed or assumed (current flags, home, dropped fields), one per line."""
    found = mission.extras.get("notes", [])
    return [str(n) for n in found] if isinstance(found, list) else []


def read_text(path: str | os.PathLike[str]) -> str:
    """The file's text, or one line saying why it cannot be read (size limit included)."""
    return read_text_file(path, error=MissionFormatError, what="mission")


def read_mission(path: str | os.PathLike[str], *, autopilot: Autopilot | None = None) -> Mission:
    """Read a mission, fence or rally file by its suffix, or by content where the suffix does not
    say (``autopilot`` only matters for WPL files, which do not name theirs).

    A file with no items at all is refused: there is nothing to convert or fly (clearing a vehicle
    is ``scoutgcs clear``).
    """
    suffix = _suffix(path)
    if getattr(REGISTRY.get(suffix), "BINARY", False):
        return REGISTRY[suffix].loads("", str(path), autopilot=autopilot)
    text = read_text(path)
    if suffix in BY_CONTENT_SUFFIXES:
        reader = reader_for_content(text, str(path))
    else:
        fmt = format_for(path)

        def reader(text: str, name: str, ap: Autopilot | None) -> Mission:
            return fmt.loads(text, name, autopilot=ap)

    mission = reader(text, str(path), autopilot)
    if not (mission.items or mission.fence or mission.rally):
        raise MissionFormatError(f"{path}: the file holds no mission, fence or rally items")
    return mission


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` so that ``path`` is either untouched or complete, never half-written."""
    _write_text_atomic(path, text, error=MissionFormatError)


def render_mission(
    path: str | os.PathLike[str],
    mission: Mission,
    *,
    strict: bool = False,
    options: WriteOptions = DEFAULT_OPTIONS,
) -> str | bytes:
    """The file's content for ``path``'s suffix: text, or bytes for a binary format (KMZ)."""
    fmt = format_for(path)
    try:
        if getattr(fmt, "BINARY", False):
            data: bytes = fmt.dumpb(  # type: ignore[attr-defined]
                mission, _suffix(path), strict=strict, options=options
            )
            return data
        return fmt.dumps(mission, strict=strict, options=options)
    except MissionFormatError as exc:
        raise MissionFormatError(f"{path}: {exc}") from None


def write_rendered(path: str | os.PathLike[str], content: str | bytes) -> None:
    """Write what :func:`render_mission` made, atomically."""
    if isinstance(content, str):
        write_text_atomic(path, content)
        return

    def write(tmp: Path) -> None:
        tmp.write_bytes(content)

    write_atomically(path, write, error=MissionFormatError)


def write_mission(
    path: str | os.PathLike[str],
    mission: Mission,
    *,
    strict: bool = False,
    options: WriteOptions = DEFAULT_OPTIONS,
) -> None:
    """Write ``mission`` in the format of ``path``'s suffix, atomically.

    With ``strict``, a format that cannot hold the fence or rally list refuses instead of
    leaving them out. ``options`` names the loader a file is for (``--for``) and the survey area
    (``--qgc-survey``, KML).
    """
    write_rendered(path, render_mission(path, mission, strict=strict, options=options))


def loader_notes(
    path: str | os.PathLike[str], mission: Mission, options: WriteOptions = DEFAULT_OPTIONS
) -> list[str]:
    """What the summary should say about a file written for some loaders only (a PX4
    ``.waypoints``)."""
    fmt = format_for(path)
    out: list[str] = []
    note = None
    if fmt is REGISTRY[qgc_wpl.SUFFIXES[0]] and mission.items:
        note = qgc_wpl.loader_note(mission, options)
    elif fmt is REGISTRY[qgc_plan.SUFFIXES[0]] and mission.items:
        note = qgc_plan.loader_note(mission, options)
    if note:
        out.append(f"{path}: {note}")
    return out


def dropped_lists(path: str | os.PathLike[str], mission: Mission) -> tuple[str, ...]:
    """Names of the lists (``mission``, ``fence``, ``rally``) that writing ``mission`` to
    ``path`` leaves out."""
    fmt = format_for(path)
    wpl = fmt is REGISTRY[qgc_wpl.SUFFIXES[0]]
    held = qgc_wpl.lists_written(mission) if wpl else fmt.LISTS
    return tuple(
        kind.name.lower()
        for kind in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
        if kind not in held and mission.items_of(kind)
    )


def lists_in_file(path: str | os.PathLike[str], mission: Mission) -> tuple[MissionType, ...]:
    """The lists a file speaks for: all three for a .plan or .geojson (an empty one means
    "empty"), else the one list it holds. Upload sends these, download and clear use the same
    rule, so download -> upload never loses a list."""
    fmt = format_for(path)
    if len(fmt.LISTS) > 1:
        return fmt.LISTS
    held = tuple(
        kind
        for kind in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
        if mission.items_of(kind)
    )
    return held or fmt.LISTS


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
    "WriteOptions",
    "dropped_lists",
    "format_for",
    "lists_in_file",
    "loader_notes",
    "mission_from_path",
    "notes",
    "read_mission",
    "read_text",
    "reader_for_content",
    "render_mission",
    "write_mission",
    "write_rendered",
    "write_text_atomic",
]
