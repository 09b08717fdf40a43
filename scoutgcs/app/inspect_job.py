"""An inspection job: orbits around a building in layers, entered and left by the planner.

The orbits come from :mod:`scoutgcs.tasks.inspect`; the flight to the entry point and back (and
the roof pass, lanes over the roof at the scouting height) from
:func:`scoutgcs.tasks.route.join_stops`.
The whole polyline, transits and orbits together, is verified once against the map; the orbits
may fly below the scouting height's floor, down to ``--bottom``. Layers are the units shared over
vehicles and cut into sorties.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.app.flightplan import (
    FlightPlan,
    Sortie,
    VehicleFlight,
    VertexAction,
)
from scoutgcs.app.job_options import JobOptions
from scoutgcs.app.sorties import flown_sortie, share_and_split
from scoutgcs.config import (
    CHECK_FLEET_TIME_WINDOW_S,
    INSPECT_EXIT_ROUNDS,
    QP_CONSTRAINT_TOL_M,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import PlanningError, VerificationError
from scoutgcs.tasks.camera import Camera
from scoutgcs.tasks.inspect import (
    Building,
    FacadeCoverage,
    InspectRequest,
    Layers,
    Photo,
    Ring,
    entry_points,
    facade_coverage,
    facing_deg,
    find_building,
    orbit_flight,
    orbit_ring,
    plan_layers,
)
from scoutgcs.trajectory import FloatArray, Path3D

if TYPE_CHECKING:
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.flight_time import FlightTimeModel
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin

ROOF_PITCH_DEG = -90.0
"""The gimbal looks straight down over the roof."""


@dataclass(frozen=True)
class InspectJob:
    building: Building
    layers: Layers
    rings: tuple[Ring, ...]
    entry_m: tuple[float, float]
    plan: FlightPlan
    coverage: FacadeCoverage
    plan_time_s: float


def plan_inspect_job(m: ObstacleMap, request: InspectRequest, options: JobOptions) -> InspectJob:
    """Find the building, lay the layers and orbits, and fly them from the launch points."""
    from scoutgcs.wording import positions_shown_by

    vehicle, settings, mission = options.vehicle, options.settings, options.mission
    origin, endurance = options.origin, options.endurance
    with positions_shown_by(options.shown_in.show):
        t0 = time.perf_counter()
        building = find_building(m, request)
        layers = plan_layers(building, request, vehicle)
        z_of = [building.ground_z_m + h for h in layers.heights_m]
        rings = tuple(
            orbit_ring(
                m, building, layers.standoff_m, z, vehicle, layers.layer_spacing_m, request.bottom_m
            )
            for z in z_of
        )
        model = options.time_model()
        launches, spacing_m = options.launch_points(m, request.start_m)
        loops = [r.loop.length for r in rings]
        entries = entry_points(rings, request.start_m, len(launches))
        entry = entries[0]

        def cost_m(i: int, j: int) -> float:
            return 2 * math.dist(request.start_m, entry) + sum(loops[i:j])

        def plan(
            i: int, j: int, own: PlannerSettings, _last: bool, v: int, launch: tuple[float, float]
        ) -> Sortie:
            pts, work, actions, metrics = _fly_layers(
                m,
                building,
                layers,
                rings[i:j],
                z_of[i:j],
                entries[v],
                launch,
                request,
                vehicle=vehicle,
                settings=own,
                with_roof=request.roof and i == 0,
            )
            return flown_sortie(
                m,
                pts,
                work,
                actions,
                vehicle=v,
                launch_m=launch,
                origin=origin,
                model=model,
                end=mission.end,
                metrics=metrics,
            )

        flights = share_and_split(
            len(rings),
            launches,
            settings,
            endurance,
            model,
            cost_m=cost_m,
            hold_estimate_s=lambda i, j: 0.0,
            plan=plan,
            unit_name=lambda k: f"orbit {k + 1} at {layers.heights_m[k]:.1f} m",
        )
        flights = _start_orbits_together(m, flights, model, origin, mission.end)
        for f in flights:
            first = f.sorties[0]
            if not endurance.fits(first):
                raise PlanningError(
                    f"vehicle {f.vehicle + 1}: holding {first.hold_s:.0f} s to keep clear of "
                    f"the other vehicles' orbits, its first sortie needs "
                    f"{first.time.total_s:.0f} s, over the endurance: fewer --vehicles or a "
                    "longer --max-flight-time"
                )
        flight_plan = options.flight_plan("inspect", m, flights, model, spacing_m)
        photos = [p for s in flight_plan.sorties for p in sortie_photos(s.points_m, s.actions)]
        coverage = facade_coverage(
            photos,
            building,
            m,
            request.camera,
            request.front_overlap,
            2 * layers.standoff_m,
            layers.standoff_m,
        )
        return InspectJob(
            building, layers, rings, entry, flight_plan, coverage, time.perf_counter() - t0
        )


def _start_orbits_together(
    m: ObstacleMap,
    flights: tuple[VehicleFlight, ...],
    model: FlightTimeModel,
    origin: GeoOrigin | None,
    end: str,
) -> tuple[VehicleFlight, ...]:
    """Vehicles sharing the orbits (vehicle 1 the highest block of layers, the next ones below)
    are kept apart in time where their heights cross.

    Each enters at its own point spread around the building; the first sorties hold at their
    entry (in their own altitude bands) until the last vehicle arrives, so they orbit that far
    apart while each descends to its layers. A vehicle then holds at the end of its lowest orbit
    (below every vehicle above it) until those have climbed out, before it climbs through their
    heights. Later sorties of a vehicle are not timed against the others.
    """
    import dataclasses

    if len(flights) < 2:
        return flights
    firsts = [f.sorties[0] for f in flights]

    def at_s(s: Sortie, actions: Mapping[int, VertexAction], k: int) -> float:
        """When the sortie reaches vertex k: take-off, legs, turns and the holds before k."""
        climb = float(s.points_m[0, 2] - s.home.position_m[2])
        t = model.sortie(s.points_m[: k + 1], takeoff_climb_m=climb, landing_descent_m=None)
        return t.total_s + sum(a.hold_s for j, a in actions.items() if j < k)

    def vertex(s: Sortie, name: str) -> int:
        return int(s.metrics[name])  # type: ignore[arg-type]

    actions = [dict(s.actions) for s in firsts]
    arrive = [
        at_s(s, a, vertex(s, "orbit_entry_vertex")) for s, a in zip(firsts, actions, strict=True)
    ]
    for s, a, t in zip(firsts, actions, arrive, strict=True):
        k = vertex(s, "orbit_entry_vertex")
        a[k] = dataclasses.replace(a[k], hold_s=round(max(arrive) - t, 1))
    for v in range(1, len(firsts)):
        s, a = firsts[v], actions[v]
        k = vertex(s, "orbit_end_vertex")
        above_out = max(
            at_s(firsts[u], actions[u], vertex(firsts[u], "orbit_exit_vertex")) for u in range(v)
        )
        wait = above_out + CHECK_FLEET_TIME_WINDOW_S - at_s(s, a, k)
        if wait > 0:
            a[k] = dataclasses.replace(a[k], hold_s=round(a[k].hold_s + wait, 1))
    out = []
    for f, s, a in zip(flights, firsts, actions, strict=True):
        held = flown_sortie(
            m,
            s.points_m,
            s.work_leg,
            a,
            vehicle=s.vehicle,
            launch_m=s.home.xy_m,
            origin=origin,
            model=model,
            end=end,
            metrics=s.metrics,
        )
        out.append(dataclasses.replace(f, sorties=(held, *f.sorties[1:])))
    return tuple(out)


def _roof_stops(
    building: Building, request: InspectRequest, settings: PlannerSettings
) -> tuple[list[tuple[float, float]], float]:
    """Lanes over the roof at the scouting height (back and forth), and their trigger distance."""
    from scoutgcs.errors import ConfigError
    from scoutgcs.tasks.camera import lane_spacing_m, trigger_distance_m

    above_m = settings.scout_height_m - building.roof_m
    if above_m <= 0:
        raise ConfigError(
            f"--roof: the roof at {building.roof_m:.1f} m is not below --height "
            f"{settings.scout_height_m:g} m"
        )
    spacing = lane_spacing_m(request.camera, above_m, request.side_overlap)
    trigger = trigger_distance_m(request.camera, above_m, request.front_overlap)
    rect = np.asarray(building.footprint.minimum_rotated_rectangle.exterior.coords)
    corner = rect[0]
    e1, e3 = rect[1] - corner, rect[3] - corner  # the two edges that leave the corner
    along, across = (e1, e3) if np.linalg.norm(e1) >= np.linalg.norm(e3) else (e3, e1)
    width = float(np.linalg.norm(across))
    n = max(1, math.ceil(width / spacing - 1e-9))
    unit_across = across / width
    stops: list[tuple[float, float]] = []
    for k in range(n):
        off = corner + unit_across * (width * (k + 0.5) / n)
        a, b = off, off + along
        if k % 2:
            a, b = b, a
        stops.extend([(float(a[0]), float(a[1])), (float(b[0]), float(b[1]))])
    return stops, trigger


def _fly_layers(
    m: ObstacleMap,
    building: Building,
    layers: Layers,
    rings: Sequence[Ring],
    z_of: Sequence[float],
    entry: tuple[float, float],
    launch: tuple[float, float],
    request: InspectRequest,
    *,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    with_roof: bool,
) -> tuple[FloatArray, tuple[bool, ...], dict[int, VertexAction], dict[str, float | int | str]]:
    """One sortie: to the entry point (over the roof first), the orbits, and back; verified."""
    from scoutgcs.planning.verify import verify_path
    from scoutgcs.tasks.route import join_stops

    t0 = time.perf_counter()
    stops: list[tuple[float, float]] = [launch]
    work: list[bool] = []
    labels = ["start"]
    roof_trigger = 0.0
    if with_roof:
        roof, roof_trigger = _roof_stops(building, request, settings)
        for k in range(0, len(roof), 2):
            stops.extend(roof[k : k + 2])
            work.extend([False, True])
            labels.extend([f"roof lane {k // 2 + 1} start", f"roof lane {k // 2 + 1} end"])
    stops.append(entry)
    work.append(False)
    labels.append("orbit entry")
    into = join_stops(m, stops, work=work, vehicle=vehicle, settings=settings, labels=labels)
    z_entry = float(into.path3d.points_m[-1, 2])
    # The way back starts at the scouting height over the ground where the last climb ends,
    # which depends on how far that climb goes: a few rounds settle it.
    z_exit = z_entry
    for _ in range(INSPECT_EXIT_ROUNDS):
        orbit, last_loop, nominal_z = orbit_flight(
            rings, z_of, entry, z_entry, z_exit, vehicle.max_climb_slope
        )
        exit_at = (float(orbit[-1, 0]), float(orbit[-1, 1]))
        ground_m = float(m.ground_at_m(np.array([exit_at]))[0]) if m.has_terrain else 0.0
        wanted = settings.scout_height_m + ground_m
        if abs(wanted - float(orbit[-1, 2])) <= QP_CONSTRAINT_TOL_M:
            break
        z_exit = wanted
    else:
        raise PlanningError(
            f"the last climb out of the orbits ends {float(orbit[-1, 2]) - wanted:+.1f} m off "
            "the scouting height over the ground there: a larger --standoff or --bottom"
        )
    back = join_stops(
        m,
        [exit_at, launch],
        work=[False],
        vehicle=vehicle,
        settings=settings,
        labels=["orbit exit", "start (return)"],
    )
    pts = np.vstack([into.path3d.points_m, orbit[1:], back.path3d.points_m[1:]])
    n_in = len(into.path3d.points_m) - 1  # vertex index of the entry point
    floor_m = min(vehicle.min_agl_floor_m(settings.scout_height_m), request.bottom_m)
    report = verify_path(Path3D(pts), m, vehicle, min_agl_m=floor_m - QP_CONSTRAINT_TOL_M)
    if not report.ok:
        raise VerificationError(f"inspection flight fails the final map check: {report.failure}")
    orbit_end = n_in + last_loop
    work_leg = (
        *(w for w in into.work_leg),
        *([True] * last_loop),
        *([False] * (len(pts) - 1 - orbit_end)),
    )
    actions: dict[int, VertexAction] = {}
    if with_roof:
        from scoutgcs.app.missions import lane_actions

        for k, a in lane_actions(into.work_leg, roof_trigger).items():
            pitch = ROOF_PITCH_DEG if a.camera_trigger_m else None
            actions[k] = VertexAction(camera_trigger_m=a.camera_trigger_m, gimbal_pitch_deg=pitch)
    headings = facing_deg(pts[n_in : orbit_end + 1], building.footprint)
    last_yaw = last_pitch = math.inf
    for j, heading in enumerate(headings):
        k = n_in + j
        # Lifted over a low neighbour, the camera tilts down to the orbit's own height; a low
        # orbit tilts further, down to the foot of the wall (see ``ground_tilt_deg``).
        pitch = -math.degrees(math.atan2(orbit[j, 2] - nominal_z[j], layers.standoff_m))
        pitch -= ground_tilt_deg(
            float(nominal_z[j]) - building.ground_z_m, layers, request.camera, request.side_overlap
        )
        pitch = round(pitch, 1) + 0.0
        yaw = round(heading, 1)
        actions[k] = VertexAction(
            camera_trigger_m=layers.trigger_distance_m if j == 0 else None,
            yaw_deg=None if yaw == last_yaw else yaw,
            gimbal_pitch_deg=None if pitch == last_pitch else pitch,
        )
        last_yaw, last_pitch = yaw, pitch
    actions[orbit_end] = VertexAction(camera_trigger_m=0.0)
    metrics: dict[str, float | int | str] = {
        "orbit_count": len(rings),
        "orbit_entry_vertex": n_in,
        "orbit_end_vertex": orbit_end,
        "orbit_exit_vertex": n_in + len(orbit) - 1,
        "length_m": float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()),
        "min_clearance_m": report.min_clearance_m,
        "waypoint_count": len(pts),
        "scout_height_m": settings.scout_height_m,
        "route_time_s": time.perf_counter() - t0,
    }
    return pts, tuple(work_leg), actions, metrics


def ground_tilt_deg(height_m: float, layers: Layers, camera: Camera, side_overlap: float) -> float:
    """How far an orbit at ``height_m`` above the building's ground tilts the camera down so
    that the foot of the wall is seen by as many orbits as the side overlap asks of any other
    facade point: the orbits above the lowest, up to that count, tilt until the bottom of their
    view reaches the ground (the lowest orbit sees it level, or tilts as well)."""
    orbits = max(1, math.floor(1 / (1 - side_overlap) + 1e-9))
    lowest = sorted(layers.heights_m)[: min(orbits, len(layers.heights_m))]
    if height_m > lowest[-1] + 1e-6:
        return 0.0
    half_v = math.degrees(
        math.atan(camera.footprint_m(layers.standoff_m)[1] / 2 / layers.standoff_m)
    )
    return max(0.0, math.degrees(math.atan2(height_m, layers.standoff_m)) - half_v)


def sortie_photos(points_m: FloatArray, actions: Mapping[int, VertexAction]) -> list[Photo]:
    """Where a sortie takes its pictures: every trigger distance along the legs while the
    distance trigger is on, at the heading and gimbal pitch last set."""
    pts = np.asarray(points_m, dtype=np.float64)
    photos: list[Photo] = []
    spacing: float | None = None
    heading, pitch = 0.0, 0.0
    next_at = 0.0
    for k in range(len(pts) - 1):
        a = actions.get(k)
        if a is not None:
            if a.yaw_deg is not None:
                heading = a.yaw_deg
            if a.gimbal_pitch_deg is not None:
                pitch = a.gimbal_pitch_deg
            if a.camera_trigger_m is not None:
                spacing = a.camera_trigger_m if a.camera_trigger_m > 0 else None
                next_at = 0.0
        if spacing is None:
            continue
        leg = pts[k + 1] - pts[k]
        length = float(np.linalg.norm(leg))
        while next_at <= length:
            p = pts[k] + leg * (next_at / length if length > 0 else 0.0)
            photos.append(Photo((float(p[0]), float(p[1]), float(p[2])), heading, pitch))
            next_at += spacing
        next_at -= length
    return photos


def inspect_picture(job: InspectJob, title: str = "") -> TaskPicture:
    """The inspection's picture: the building, its orbits, every sortie."""
    from scoutgcs.app.pictures import job_picture

    rings = tuple(np.asarray(r.loop.coords) for r in job.rings)
    return job_picture(
        job.plan,
        job.building.cells,
        title,
        area_m=np.asarray(job.building.footprint.exterior.coords),
        cells_m=rings,
        notes={"facade": f"{100 * job.coverage.fraction:.1f} % at the requested overlap"},
    )
