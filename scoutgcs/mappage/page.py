"""The map page: one self-contained, offline HTML file with the flights, the map and the profile.

Leaflet (vendored in ``assets/vendor/leaflet`` with its licence), the page's own script and style
and the data are all inlined, and the page's Content-Security-Policy forbids every fetch but data
URLs, so opening it loads nothing from anywhere unless ``tiles`` names an online base map. The
file is written atomically: a page is whole or not there.
"""

from __future__ import annotations

import base64
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from string import Template
from typing import Any

from scoutgcs.mappage.data import (
    PALETTE,
    ProfileLimits,
    Terrain,
    fence_json,
    flight_json,
    rally_json,
)
from scoutgcs.mission.items import Mission

CSP_OFFLINE = (
    "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'"
)
"""The page may use only what it carries: no network request of any kind."""


@dataclass(frozen=True)
class Raster:
    """An image drawn over the map between ``bounds`` ((south, west), (north, east)) degrees."""

    name: str
    png: bytes
    bounds: tuple[tuple[float, float], tuple[float, float]]
    opacity: float = 0.85


@dataclass(frozen=True)
class Area:
    """Polygons drawn as one layer (a survey area, covered or uncovered ground), rings in
    (lat, lon) degrees, the exterior first."""

    name: str
    polygons: tuple[tuple[tuple[tuple[float, float], ...], ...], ...]
    color: str = "#0277bd"
    fill: float = 0.08


@dataclass(frozen=True)
class Site:
    """A place the job visits, labelled as the summary numbers it."""

    label: str
    lat_deg: float
    lon_deg: float


@dataclass(frozen=True)
class PageFlight:
    """One mission on the page, with the name it is shown by (a file, a vehicle, a sortie)."""

    label: str
    mission: Mission


@dataclass(frozen=True)
class Page:
    """Everything one page shows."""

    title: str
    flights: tuple[PageFlight, ...]
    rasters: tuple[Raster, ...] = ()
    areas: tuple[Area, ...] = ()
    sites: tuple[Site, ...] = ()
    notes: tuple[str, ...] = ()
    terrain: Terrain | None = None
    limits: ProfileLimits | None = None
    tiles: str | None = None
    frames: str = "positions WGS84 degrees; altitudes in metres, in each item's own frame"
    extras: dict[str, Any] = field(default_factory=dict)


def _asset(name: str) -> str:
    return (
        resources.files("scoutgcs.mappage")
        .joinpath("assets")
        .joinpath(name)
        .read_text(encoding="utf-8")
    )


def _asset_bytes(name: str) -> bytes:
    return resources.files("scoutgcs.mappage").joinpath("assets").joinpath(name).read_bytes()


def _leaflet_css() -> str:
    """Leaflet's CSS with its layer-control icons inlined (the page fetches nothing)."""
    css = _asset("vendor/leaflet/leaflet.css")
    for image in ("layers.png", "layers-2x.png"):
        data = base64.b64encode(_asset_bytes(f"vendor/leaflet/images/{image}")).decode()
        css = css.replace(f"url(images/{image})", f"url(data:image/png;base64,{data})")
    return css


def _script_safe(text: str) -> str:
    """Text that cannot end the <script> element it is inlined in."""
    return text.replace("</", "<\\/")


def _html_text(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def page_data(page: Page) -> dict[str, Any]:
    """The page's data, as the script reads it (strict JSON: no NaN or infinity)."""
    flights = [
        flight_json(f.label, f.mission, PALETTE[i % len(PALETTE)], page.terrain, page.limits)
        for i, f in enumerate(page.flights)
    ]
    _share_color_range(flights)
    fences: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    rally: list[dict[str, Any]] = []
    seen_fences: list[Any] = []
    for f in page.flights:
        if f.mission.fence and f.mission.fence not in seen_fences:  # a fleet shares one fence
            seen_fences.append(f.mission.fence)
            polygons, round_ones = fence_json(f.mission)
            fences.extend(polygons)
            circles.extend(round_ones)
        rally.extend(r for r in rally_json(f.mission) if r not in rally)
    return {
        "title": page.title,
        "flights": flights,
        "fence": fences,
        "circles": circles,
        "rally": rally,
        "rasters": [
            {
                "name": r.name,
                "url": "data:image/png;base64," + base64.b64encode(r.png).decode(),
                "bounds": [list(r.bounds[0]), list(r.bounds[1])],
                "opacity": r.opacity,
            }
            for r in page.rasters
        ],
        "areas": [
            {
                "name": a.name,
                "color": a.color,
                "fill": a.fill,
                "polygons": [[[list(v) for v in ring] for ring in poly] for poly in a.polygons],
            }
            for a in page.areas
        ],
        "sites": [{"label": x.label, "lat": x.lat_deg, "lon": x.lon_deg} for x in page.sites],
        "tiles": page.tiles,
        **page.extras,
    }


def _share_color_range(flights: list[dict[str, Any]]) -> None:
    """One height scale for every flight on a page, so two vehicles' colours compare."""
    ranges = [f["color_range"] for f in flights if f["color_range"] is not None]
    if not ranges:
        return
    by = {f["color_by"] for f in flights if f["color_range"] is not None}
    shared = [min(r[0] for r in ranges), max(r[1] for r in ranges)]
    for f in flights:
        f["color_range"] = shared
        if len(by) > 1:  # some flights have ground under them and some not: colour by altitude
            f["color_by"] = "mixed"


def _check_finite(value: Any, where: str = "page data") -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where}: {value!r} is not a finite number")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(value, list | tuple):
        for v in value:
            _check_finite(v, where)


def render_page(page: Page) -> str:
    """The whole HTML text of ``page``."""
    data = page_data(page)
    _check_finite(data)
    csp = CSP_OFFLINE
    if page.tiles:
        csp = csp.replace("img-src data:", "img-src data: https: http:")
    notes = "".join(f"<div>{_html_text(n)}</div>" for n in page.notes)
    return Template(_asset("page.html")).substitute(
        CSP=csp,
        TITLE=_html_text(page.title),
        FRAMES=_html_text(page.frames),
        NOTES=notes,
        LEAFLET_CSS=_leaflet_css(),
        PAGE_CSS=_asset("page.css"),
        DATA=_script_safe(json.dumps(data, allow_nan=False, separators=(",", ":"))),
        LEAFLET_JS=_script_safe(_asset("vendor/leaflet/leaflet.js")),
        PAGE_JS=_script_safe(_asset("page.js")),
    )


def write_page(path: str | os.PathLike[str], page: Page) -> Path:
    """Write ``page`` to ``path`` atomically; returns the path written."""
    from scoutgcs.atomic import write_text_atomic

    out = Path(path)
    write_text_atomic(out, render_page(page))
    return out


def page_for_missions(title: str, missions: Sequence[tuple[str, Mission]], **options: Any) -> Page:
    """A page for missions given by label, as ``scoutgcs view`` and every ``-o x.html`` make."""
    return Page(title, tuple(PageFlight(label, m) for label, m in missions), **options)
