"""The flight plan: the one value every job produces and every output reads.

A job (a route from A to B, a visit of many sites, a survey) ends in a :class:`FlightPlan`: its
vehicles, each with its sorties. A :class:`Sortie` holds where the vehicle stands at take-off
(:class:`Home`, on the ground model, AMSL), the flown 3D polyline in the plan's one local frame,
what to do at its vertices (:class:`VertexAction`), and its time under the one flight-time model
(:class:`~scoutgcs.flight_time.SortieTime`). Mission files, the path JSON, summaries, ``--json``,
pictures and errors are all derived from this value, so nothing downstream recomputes home,
frames or time. :func:`home_at` is the only place that puts home on the ground, and
:func:`sortie_time` the only place that times a sortie.

The local frame is the map's: ENU metres, z up from the frame's zero (the map's ground level; on a
georeferenced map the ground, AMSL, at its local origin). ``FlightPlan.origin`` places that frame
on Earth; each home is placed from it. How positions are shown to the user is the plan's
:class:`~scoutgcs.app.userframe.UserFrame`: the frame they typed them in.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.flight_time import FlightTimeModel, SortieTime
from scoutgcs.trajectory import FloatArray, frozen_array

if TYPE_CHECKING:
    from scoutgcs.app.userframe import UserFrame
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin

__all__ = [
    "FlightPlan",
    "Home",
    "Sortie",
    "VehicleFlight",
    "VertexAction",
    "home_at",
    "sortie_time",
    "time_model_for",
]

Metric = float | int | str | bool | None


@dataclass(frozen=True)
class VertexAction:
    """What the vehicle does on reaching a path vertex: hold there, then run commands."""

    hold_s: float = 0.0
    photo: bool = False
    camera_trigger_m: float | None = None
    """Start distance triggering with this spacing (0 stops it)."""
    yaw_deg: float | None = None
    """Turn to this heading (degrees clockwise from north) for the legs that follow."""
    gimbal_pitch_deg: float | None = None
    """Tilt the camera to this pitch (degrees, 0 level, -90 straight down)."""

    @property
    def active(self) -> bool:
        """Whether the vehicle does anything here."""
        return (
            self.hold_s > 0
            or self.photo
            or self.camera_trigger_m is not None
            or self.yaw_deg is not None
            or self.gimbal_pitch_deg is not None
        )


@dataclass(frozen=True)
class Home:
    """Where a sortie takes off: a point on the ground model (or a roof, when allowed)."""

    position_m: tuple[float, float, float]
    """x, y in the plan's local frame; z the local height of the ground (or roof) there."""
    geo: GeoOrigin | None
    """Its WGS84 position and AMSL altitude (None: the map is not placed on Earth)."""

    @property
    def xy_m(self) -> tuple[float, float]:
        return self.position_m[0], self.position_m[1]


def home_at(
    m: ObstacleMap | None,
    xy_m: tuple[float, float],
    origin: GeoOrigin | None,
    *,
    roof_m: float = 0.0,
) -> Home:
    """Home at ``xy_m``: on the map's ground there (plus ``roof_m`` on a roof), placed by
    ``origin`` (the geodetic position of local (0, 0, 0)).

    Its altitude is the origin's plus the local ground height, the same rule as every
    waypoint's AMSL altitude (local z is up from the origin's altitude).
    """
    from scoutgcs.mission.geo import GeoOrigin, enu2geodetic
    from scoutgcs.trajectory import bilinear_at_m

    x, y = float(xy_m[0]), float(xy_m[1])
    ground_m = 0.0
    if m is not None and m.has_terrain:  # the ground where the vehicle stands, between cells
        ground_m = float(bilinear_at_m(m.ground, m.grid, np.array([x, y])))
    z = ground_m + max(roof_m, 0.0)
    geo = None
    if origin is not None:
        lat, lon, _ = enu2geodetic(np.array([x, y, z]), origin)
        geo = GeoOrigin(float(lat), float(lon), origin.alt_amsl_m + z)
    return Home((x, y, z), geo)


def time_model_for(settings: PlannerSettings, mission: MissionSettings) -> FlightTimeModel:
    """The flight-time model of a vehicle flying at the mission's speed and the planner's rates."""
    return FlightTimeModel(
        cruise_speed_m_s=mission.speed_m_s,
        climb_rate_m_s=settings.climb_rate_m_s,
        descent_rate_m_s=settings.descent_rate_m_s,
    )


def sortie_time(
    model: FlightTimeModel,
    points_m: FloatArray,
    home: Home,
    ground_end_m: float,
    *,
    end: str,
    hold_s: float,
) -> SortieTime:
    """The time of a sortie from take-off at ``home`` along ``points_m`` to its landing.

    ``end`` is the mission's: ``land`` descends at the last vertex (onto ``ground_end_m``, the
    local ground height there); ``rtl`` first flies back over home at the last altitude (a
    sortie that ends over home adds nothing) and lands on home.
    """
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    landing_on_m = ground_end_m
    if end == "rtl":
        back = np.array([home.position_m[0], home.position_m[1], pts[-1, 2]])
        if float(np.linalg.norm(pts[-1, :2] - back[:2])) > 0:
            pts = np.vstack([pts, back])
        landing_on_m = home.position_m[2]
    return model.sortie(
        pts,
        takeoff_climb_m=float(pts[0, 2] - home.position_m[2]),
        landing_descent_m=float(pts[-1, 2] - landing_on_m),
        hold_s=hold_s,
    )


@dataclass(frozen=True)
class Sortie:
    """One mission's worth of a job: take-off at home, the flown polyline, actions, its time."""

    vehicle: int
    """Vehicle index, from 0."""
    number: int
    """Sortie index of that vehicle, from 0."""
    home: Home
    points_m: FloatArray = field(repr=False)
    """The flown polyline (N, 3) in the plan's local frame, take-off vertex first."""
    work_leg: tuple[bool, ...]
    """Per leg: True where the job does its work (survey lanes), False on transits."""
    actions: Mapping[int, VertexAction]
    """By vertex index (0 = the take-off vertex)."""
    time: SortieTime
    metrics: dict[str, Metric] = field(default_factory=dict)
    sites: tuple[int, ...] = ()
    """Sites (0-based, as given) in visiting order, for a site visit."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "points_m", frozen_array(self.points_m))

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points_m, axis=0), axis=1).sum())

    @property
    def hold_s(self) -> float:
        return float(sum(a.hold_s for a in self.actions.values()))


@dataclass(frozen=True)
class VehicleFlight:
    """One vehicle of a plan: where it launches, its altitude band, its sorties in order."""

    vehicle: int
    launch_m: tuple[float, float]
    scout_height_m: float
    sorties: tuple[Sortie, ...]


@dataclass(frozen=True)
class FlightPlan:
    """What a job decided: every vehicle's sorties, in one local frame, with the settings that
    shaped them. Outputs read it; none of them plans, places or times anything again."""

    job: str
    """``route``, ``sites``, ``survey``, ``inspect`` or ``corridor``."""
    map: ObstacleMap | None
    origin: GeoOrigin | None
    """The geodetic position of local (0, 0, 0); None: the plan is not placed on Earth."""
    frame: UserFrame
    vehicles: tuple[VehicleFlight, ...]
    vehicle_limits: VehicleLimits
    settings: PlannerSettings
    mission: MissionSettings
    time_model: FlightTimeModel
    launch_spacing_m: float | None = None
    """The distance the launch points were spread apart (None: given, or one vehicle)."""
    sites_m: tuple[tuple[float, float], ...] = ()
    """A site visit's sites as given (local frame); ``Sortie.sites`` index them."""
    metrics: dict[str, Metric] = field(default_factory=dict)

    @property
    def sorties(self) -> tuple[Sortie, ...]:
        return tuple(s for v in self.vehicles for s in v.sorties)

    @property
    def several(self) -> bool:
        """True when the plan flies as more than one mission (its files get suffixes)."""
        return len(self.sorties) > 1

    def sorties_of(self, vehicle: int) -> int:
        return len(self.vehicles[vehicle].sorties)

    def suffix(self, sortie: Sortie) -> str:
        """Put before each output's extension: ``-v2`` per vehicle, ``-3`` per sortie."""
        return (f"-v{sortie.vehicle + 1}" if len(self.vehicles) > 1 else "") + (
            f"-{sortie.number + 1}" if self.sorties_of(sortie.vehicle) > 1 else ""
        )

    def label(self, sortie: Sortie) -> str:
        """``vehicle 1`` or ``vehicle 1 sortie 2``, for pictures and summaries."""
        return f"vehicle {sortie.vehicle + 1}" + (
            f" sortie {sortie.number + 1}" if self.sorties_of(sortie.vehicle) > 1 else ""
        )
