"""KML and KMZ drawings of a mission, as QGroundControl's ``saveToKml`` makes them (Google Earth).

The document has QGC's parts (``KMLPlanDomDocument``): a "Flight Path" line at absolute altitude
that goes straight up from home to the take-off altitude, and an "Items" folder with one extruded
point per located item. It adds what QGC leaves out: the geofence polygons and circles, the rally
points and, when the writer is given one, the survey area with its holes. Relative altitudes are
made absolute with the planned home's altitude; terrain-frame items and a mission without a home
are drawn relative to the ground. A KMZ is the same document zipped as ``doc.kml``.

A drawing cannot be read back as a mission (it drops the parameters): read the ``.plan``.
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Sequence
from typing import TYPE_CHECKING

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.fence import fence_shapes
from scoutgcs.mission.formats.options import DEFAULT_OPTIONS, TransectArea, WriteOptions
from scoutgcs.mission.items import (
    ABSOLUTE_FRAMES,
    TERRAIN_FRAMES,
    Autopilot,
    MavCmd,
    Mission,
    MissionItem,
    MissionType,
)

if TYPE_CHECKING:
    from fastkml import Placemark
    from fastkml.geometry import Point
    from fastkml.styles import StyleUrl

SUFFIXES = (".kml", ".kmz")
HOLDS_FENCE = True
LISTS = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
BINARY = True
"""Written as bytes (:func:`dumpb`); a KMZ is a zip archive."""

DOCUMENT_NAME = "scoutgcs Plan KML"
KMZ_DOCUMENT = "doc.kml"
CIRCLE_VERTICES = 72
LINE_WIDTH_PX = 4.0
# KML colours are aabbggrr.
FLIGHT_COLOR = "ff00ffff"
SURVEY_COLOR = "7f00ff00"
FENCE_INCLUSION_COLOR = "ff00aa00"
FENCE_EXCLUSION_COLOR = "660000ff"
RALLY_COLOR = "ffff9900"
RALLY_LABEL_SCALE = 1.2


def _command_name(command: int) -> str:
    try:
        return MavCmd(command).name
    except ValueError:
        return f"command {command}"


def _absolute_m(item: MissionItem, mission: Mission) -> float | None:
    """The item's altitude AMSL, or None where only the height above ground is known."""
    if item.frame in ABSOLUTE_FRAMES:
        return float(item.z)
    if item.frame in TERRAIN_FRAMES or math.isnan(mission.home_alt_amsl_m):
        return None
    return float(item.z) + mission.home_alt_amsl_m


def _flight(
    mission: Mission,
) -> tuple[
    list[tuple[float, float, float]], bool, list[tuple[MissionItem, tuple[float, float, float]]]
]:
    """(lon, lat, alt) of the flight path, whether its altitudes are absolute, and each item drawn
    as a point with its coordinate. The take-off rises straight up from home, as QGC draws it;
    a point that repeats the one before it is drawn once."""
    items = list(mission.items)
    if mission.autopilot == Autopilot.ARDUPILOT and items:
        items = items[1:]  # the home placeholder: drawn as the home
    located = [it for it in items if it.located]
    absolute = all(_absolute_m(it, mission) is not None for it in located)

    def alt(item: MissionItem) -> float:
        value = _absolute_m(item, mission) if absolute else None
        if value is not None:
            return value
        if item.frame in ABSOLUTE_FRAMES and not math.isnan(mission.home_alt_amsl_m):
            return float(item.z) - mission.home_alt_amsl_m
        return float(item.z)

    coords: list[tuple[float, float, float]] = []

    def add(point: tuple[float, float, float]) -> None:
        if not coords or coords[-1] != point:
            coords.append(point)

    if mission.has_home:
        ground = mission.home_alt_amsl_m if absolute else 0.0
        add((mission.home_lon_deg, mission.home_lat_deg, ground))
    drawn = []
    for item in located:
        point = (item.lon_deg, item.lat_deg, alt(item))
        if item.command == MavCmd.NAV_TAKEOFF and mission.has_home:
            add((mission.home_lon_deg, mission.home_lat_deg, point[2]))
        add(point)
        drawn.append((item, point))
    return coords, absolute, drawn


def _ring(vertices_deg: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """A closed (lon, lat) ring from open (lat, lon) vertices."""
    ring = [(lon, lat) for lat, lon in vertices_deg]
    return [*ring, ring[0]]


def _circle(center_deg: tuple[float, float], radius_m: float) -> list[tuple[float, float]]:
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    azimuths = [360.0 * k / CIRCLE_VERTICES for k in range(CIRCLE_VERTICES)]
    lat, lon = center_deg
    lons, lats, _ = geod.fwd(
        [lon] * len(azimuths), [lat] * len(azimuths), azimuths, [radius_m] * len(azimuths)
    )
    ring = list(zip(lons, lats, strict=True))
    return [*ring, ring[0]]


def document(mission: Mission, options: WriteOptions = DEFAULT_OPTIONS) -> str:
    """The KML text: flight path, items, fence, rally points and the survey area."""
    from fastkml import KML, Document, Folder, Placemark
    from fastkml.enums import AltitudeMode
    from fastkml.geometry import LineString, Point, Polygon
    from fastkml.styles import LabelStyle, LineStyle, PolyStyle, Style, StyleUrl
    from pygeoif import geometry as geo

    absolute_mode = AltitudeMode.absolute
    ground_mode = AltitudeMode.relative_to_ground
    styles = [
        Style(id="flightPath", styles=[LineStyle(color=FLIGHT_COLOR, width=LINE_WIDTH_PX)]),
        Style(
            id="surveyArea",
            styles=[LineStyle(color=SURVEY_COLOR, width=2.0), PolyStyle(color=SURVEY_COLOR)],
        ),
        Style(
            id="fenceInclusion",
            styles=[
                LineStyle(color=FENCE_INCLUSION_COLOR, width=3.0),
                PolyStyle(color=FENCE_INCLUSION_COLOR, fill=False),
            ],
        ),
        Style(
            id="fenceExclusion",
            styles=[
                LineStyle(color=FENCE_EXCLUSION_COLOR, width=2.0),
                PolyStyle(color=FENCE_EXCLUSION_COLOR),
            ],
        ),
        Style(id="rallyPoint", styles=[LabelStyle(color=RALLY_COLOR, scale=RALLY_LABEL_SCALE)]),
    ]

    def url(name: str) -> StyleUrl:
        return StyleUrl(url=f"#{name}")

    features: list[Folder | Placemark] = []
    coords, absolute, located = _flight(mission)
    mode = absolute_mode if absolute else ground_mode
    if len(coords) >= 2:
        features.append(
            Placemark(
                name="Flight Path",
                visibility=True,
                style_url=url("flightPath"),
                kml_geometry=LineString(
                    geometry=geo.LineString(coords),
                    extrude=True,
                    tessellate=True,
                    altitude_mode=mode,
                ),
            )
        )
    points: list[Placemark] = []
    if mission.has_home:
        home_alt = mission.home_alt_amsl_m if absolute else 0.0
        points.append(
            Placemark(
                name="Home",
                description=f"Planned home: {mission.home_alt_amsl_m:.2f} m AMSL",
                kml_geometry=Point(
                    geometry=geo.Point(mission.home_lon_deg, mission.home_lat_deg, home_alt),
                    altitude_mode=mode,
                ),
            )
        )
    for item, (lon, lat, alt) in located:
        label = "" if item.command == MavCmd.NAV_WAYPOINT else f" {_command_name(item.command)}"
        points.append(
            Placemark(
                name=f"{item.seq}{label}",
                description=(
                    f"Index: {item.seq}\n{_command_name(item.command)}\nframe {item.frame}, "
                    f"altitude {item.z:.2f} m\nLat: {lat:.7f}\nLon: {lon:.7f}"
                ),
                kml_geometry=Point(
                    geometry=geo.Point(lon, lat, alt), extrude=True, altitude_mode=mode
                ),
            )
        )
    if points:
        features.append(Folder(name="Items", features=points))
    fence: list[Placemark] = []
    shapes = fence_shapes(mission.fence)
    for number, polygon in enumerate(shapes.polygons):
        kind = "Inclusion" if polygon.inclusion else "Exclusion"
        fence.append(
            Placemark(
                name=f"Fence {kind.lower()} polygon {number + 1}",
                style_url=url(f"fence{kind}"),
                kml_geometry=Polygon(
                    geometry=geo.Polygon(_ring(polygon.vertices_deg)),
                    tessellate=True,
                    altitude_mode=AltitudeMode.clamp_to_ground,
                ),
            )
        )
    for number, circle in enumerate(shapes.circles):
        kind = "Inclusion" if circle.inclusion else "Exclusion"
        fence.append(
            Placemark(
                name=f"Fence {kind.lower()} circle {number + 1} ({circle.radius_m:g} m)",
                style_url=url(f"fence{kind}"),
                kml_geometry=Polygon(
                    geometry=geo.Polygon(_circle(circle.center_deg, circle.radius_m)),
                    tessellate=True,
                    altitude_mode=AltitudeMode.clamp_to_ground,
                ),
            )
        )
    if shapes.return_point is not None:
        lat, lon, alt = shapes.return_point
        fence.append(
            Placemark(
                name="Fence return point",
                kml_geometry=Point(geometry=geo.Point(lon, lat), altitude_mode=ground_mode),
            )
        )
    if fence:
        features.append(Folder(name="Geofence", features=fence))
    rally = [
        Placemark(
            name=f"Rally point {i + 1}",
            style_url=url("rallyPoint"),
            kml_geometry=_rally_point(item, mission),
        )
        for i, item in enumerate(mission.rally)
    ]
    if rally:
        features.append(Folder(name="Rally points", features=rally))
    if options.area is not None:
        parts = options.area.polygons()
        for k, part in enumerate(parts):
            which = f" (polygon {k + 1} of {len(parts)})" if len(parts) > 1 else ""
            features.append(_area_placemark(part, url("surveyArea"), which))
    doc = Document(name=DOCUMENT_NAME, styles=styles, features=features)
    text: str = KML(features=[doc]).to_string(prettyprint=True)
    return text


def _rally_point(item: MissionItem, mission: Mission) -> Point:
    from fastkml.enums import AltitudeMode
    from fastkml.geometry import Point
    from pygeoif import geometry as geo

    amsl = _absolute_m(item, mission)
    if amsl is None:
        return Point(
            geometry=geo.Point(item.lon_deg, item.lat_deg, float(item.z)),
            extrude=True,
            altitude_mode=AltitudeMode.relative_to_ground,
        )
    return Point(
        geometry=geo.Point(item.lon_deg, item.lat_deg, amsl),
        extrude=True,
        altitude_mode=AltitudeMode.absolute,
    )


def _area_placemark(area: TransectArea, style_url: StyleUrl, which: str = "") -> Placemark:
    from fastkml import Placemark
    from fastkml.enums import AltitudeMode
    from fastkml.geometry import Polygon
    from pygeoif import geometry as geo

    shell = _ring(area.outline_deg)
    holes = [_ring(h) for h in area.holes_deg]
    return Placemark(
        name=f"Survey area{which}",
        description=(
            f"Lanes at {area.angle_deg:.1f} deg, {area.spacing_m:.1f} m apart; pictures every "
            f"{area.trigger_distance_m:.1f} m at {area.distance_to_surface_m:.1f} m"
        ),
        style_url=style_url,
        kml_geometry=Polygon(
            geometry=geo.Polygon(shell, holes),
            tessellate=True,
            altitude_mode=AltitudeMode.clamp_to_ground,
        ),
    )


def dumps(
    mission: Mission, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
) -> str:
    """The KML text (``strict`` is unused: KML holds every list)."""
    return document(mission, options)


def dumpb(
    mission: Mission, suffix: str, *, strict: bool = False, options: WriteOptions = DEFAULT_OPTIONS
) -> bytes:
    """The file's bytes: KML text, or for ``.kmz`` that text zipped as ``doc.kml``."""
    text = document(mission, options).encode("utf-8")
    if suffix != ".kmz":
        return text
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(KMZ_DOCUMENT, text)
    return buffer.getvalue()


def loads(
    text: str, source_name: str = "<string>", *, autopilot: Autopilot | None = None
) -> Mission:
    """Refused: a KML drawing holds no mission parameters."""
    raise MissionFormatError(
        f"{source_name}: a KML/KMZ file is a drawing of a mission, not a mission (it has no "
        "item parameters); read the .plan, .waypoints or .geojson written beside it. Areas, "
        "sites and routes in KML are read by --area, --visit and --route"
    )
