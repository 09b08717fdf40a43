"""What every fleet job (sites, survey, inspect, corridor) takes besides its map and its task.

The vehicle and its settings, the mission's settings, where the plan sits on Earth and the frame
the user reads positions in, the fleet and its launch points, the endurance of one sortie, and
whether the user chose the ending: one value, built once from the command line (or by a campaign
task), so the jobs cannot drift apart in what they accept. It also builds the parts every job
derives from these the same way: the flight-time model, the launch points and the FlightPlan.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from scoutgcs.app.flightplan import FlightPlan, VehicleFlight, time_model_for
from scoutgcs.app.sorties import Endurance, launch_points, sortie_end
from scoutgcs.app.userframe import UserFrame
from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits

if TYPE_CHECKING:
    from scoutgcs.flight_time import FlightTimeModel
    from scoutgcs.maps.base import ObstacleMap
    from scoutgcs.mission.geo import GeoOrigin

__all__ = ["JobOptions"]

Point = tuple[float, float]


@dataclass(frozen=True)
class JobOptions:
    """The options a fleet job shares with every other (see the module docstring)."""

    vehicle: VehicleLimits
    settings: PlannerSettings
    mission: MissionSettings = field(default_factory=MissionSettings)
    origin: GeoOrigin | None = None
    """The geodetic position of the plan's local (0, 0, 0); None: not placed on Earth."""
    frame: UserFrame | None = None
    """How positions are shown; None: local metres of the plan."""
    vehicles: int = 1
    launches_m: tuple[Point, ...] = ()
    """``--launch`` points as given (local frame); empty: spread around the start."""
    endurance: Endurance = field(default_factory=Endurance)
    end_given: bool = False
    """Whether the user chose the ending (``--end``); if not, a split job ends sorties in RTL."""

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "launches_m", tuple((float(x), float(y)) for x, y in self.launches_m)
        )

    @property
    def shown_in(self) -> UserFrame:
        """The frame messages and summaries quote positions in."""
        return self.frame or UserFrame(plan_origin=self.origin)

    def time_model(self) -> FlightTimeModel:
        """The one flight-time model of this vehicle at this mission's speed."""
        return time_model_for(self.settings, self.mission)

    def launch_points(
        self,
        m: ObstacleMap,
        start_m: Point,
        blocked: Callable[[], NDArray[np.bool_]] | None = None,
    ) -> tuple[list[Point], float | None]:
        """Each vehicle's take-off point, and the spacing when they were spread here
        (``blocked``: the job's inflated footprint if it has one, else it is made on need)."""
        from scoutgcs.app.pipeline import blocked_footprint

        return launch_points(
            m,
            blocked or (lambda: blocked_footprint(m, self.vehicle, self.settings)[1]),
            start_m,
            self.vehicles,
            self.launches_m,
        )

    def flight_plan(
        self,
        job: str,
        m: ObstacleMap,
        flights: Sequence[VehicleFlight],
        model: FlightTimeModel,
        launch_spacing_m: float | None,
        sites_m: Sequence[Point] = (),
    ) -> FlightPlan:
        """The job's FlightPlan: these options, the vehicles' flights, and the ending each
        sortie gets (RTL when the job was split and no ``--end`` was chosen)."""
        return FlightPlan(
            job=job,
            map=m,
            origin=self.origin,
            frame=self.shown_in,
            vehicles=tuple(flights),
            vehicle_limits=self.vehicle,
            settings=self.settings,
            mission=sortie_end(self.mission, self.end_given, [len(f.sorties) for f in flights]),
            time_model=model,
            launch_spacing_m=launch_spacing_m,
            sites_m=tuple((float(x), float(y)) for x, y in sites_m),
        )
