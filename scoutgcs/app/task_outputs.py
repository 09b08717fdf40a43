"""Writing task flights by output suffix: path files, missions, one picture.

A task may fly as several missions (sorties, vehicles): each output name then gets the flight's
suffix before its extension (``survey.plan`` -> ``survey-1.plan``, ``survey-2.plan``). Every
output is checked and every mission built before anything is written, so a bad output or a
mission over the item limit leaves no file half done.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.trajectory import Path3D

if TYPE_CHECKING:
    from scoutgcs.app.render_tasks import TaskPicture
    from scoutgcs.app.task_mission import VertexAction
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import Mission

Metric = float | int | str


@dataclass(frozen=True)
class TaskFlight:
    """One mission's worth of a task: its verified path and what to do at its vertices."""

    suffix: str
    """Inserted before each output's extension when a task has several flights ("-1", "-v2")."""
    path3d: Path3D
    work_leg: tuple[bool, ...]
    actions: Mapping[int, VertexAction]
    metrics: dict[str, Metric] = field(default_factory=dict)


def flight_path(out: Path, flight: TaskFlight, several: bool) -> Path:
    """Where ``flight``'s copy of output ``out`` goes."""
    return out.with_name(f"{out.stem}{flight.suffix}{out.suffix}") if several else out


def write_task_outputs(
    outputs: Sequence[str | Path],
    flights: Sequence[TaskFlight],
    *,
    obstacle_map: ObstacleMap,
    vehicle: VehicleLimits,
    settings: PlannerSettings,
    origin: GeoOrigin | None,
    mission_settings: MissionSettings,
    picture: Callable[[], TaskPicture],
) -> tuple[list[Path], list[str]]:
    """Write every flight to each output; returns the files written and warnings to show."""
    from scoutgcs.app.outputs import (
        MISSION_SUFFIXES,
        PATH_SUFFIX,
        PICTURE_SUFFIX,
        _check_outputs,
        map_ref_for,
    )
    from scoutgcs.app.pathfile import PathFile, PathSettings, write_path_json
    from scoutgcs.app.task_mission import task_mission
    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.mission.formats import dropped_lists, write_mission

    paths = [Path(o) for o in outputs]
    _check_outputs(paths, origin)
    several = len(flights) > 1
    warnings: list[str] = []
    missions: list[Mission | None] = []
    for flight in flights:
        mission = None
        if origin is not None and any(p.suffix.lower() in MISSION_SUFFIXES for p in paths):
            mission, notes = task_mission(
                flight.path3d.points_m,
                flight.actions,
                origin,
                mission_settings,
                obstacle_map=obstacle_map,
                ceiling_m=vehicle.max_alt_m,
            )
            warnings.extend(f"geofence: {n}" for n in notes if f"geofence: {n}" not in warnings)
        missions.append(mission)
    with all_or_nothing():  # every output lands, or none does
        written: list[Path] = []
        for p in paths:
            suffix = p.suffix.lower()
            if suffix == PICTURE_SUFFIX:
                from scoutgcs.app.render_tasks import render_task

                written.append(render_task(picture(), p))
                continue
            for flight, mission in zip(flights, missions, strict=True):
                out = flight_path(p, flight, several)
                if suffix == PATH_SUFFIX:
                    pts = flight.path3d.points_m
                    write_path_json(
                        out,
                        PathFile(
                            pts,
                            tuple(float(v) for v in pts[0]),  # type: ignore[arg-type]
                            tuple(float(v) for v in pts[-1]),  # type: ignore[arg-type]
                            origin,
                            dict(flight.metrics),
                            map_ref_for(out, obstacle_map) if obstacle_map.source else None,
                            PathSettings.from_settings(vehicle, settings),
                        ),
                    )
                else:
                    assert mission is not None
                    write_mission(out, mission)
                    dropped = dropped_lists(out, mission)
                    if dropped:
                        warnings.append(
                            f"{out}: {suffix} files cannot hold the {' and '.join(dropped)}"
                        )
                written.append(out)
    return written, warnings
