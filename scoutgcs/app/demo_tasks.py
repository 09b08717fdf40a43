"""``scoutgcs demo --task survey|sites|inspect|corridor``: a scouting task end to end on the city.

Survey: the whole city photographed by two vehicles (their own lanes and altitude bands). Sites:
eight sites in the best order, a photo at each, shared by two vehicles. Inspect: a block of the
city orbited in layers, the layers shared by two vehicles. Corridor: a strip along two streets.
Each writes the mission files and the task picture, then uploads every vehicle's mission in
parallel to a simulated fleet (one fake ArduPilot per vehicle, each dropping packets on its
radio) and verifies them by download.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.app.demo import DEMO_MAP, DEMO_ORIGIN, DEMO_START_M
from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits

DEMO_TASKS = ("survey", "sites", "inspect", "corridor")
DEMO_VEHICLES = 2
DEMO_SITES_M = (
    (100.0, 5.0),
    (5.0, 100.0),
    (215.0, 215.0),
    (105.0, 105.0),
    (205.0, 5.0),
    (5.0, 205.0),
    (155.0, 55.0),
    (55.0, 155.0),
)
"""Street corners and crossings of the built-in city (free of its buildings and towers)."""
DEMO_BUILDING_M = (130.0, 130.0)
"""A point on a 17 m block of the built-in city (the building ``demo --task inspect`` orbits)."""
DEMO_CORRIDOR_M = ((5.0, 105.0), (105.0, 105.0), (105.0, 215.0))
"""Two streets of the built-in city, joined at their crossing (``demo --task corridor``)."""
DEMO_CORRIDOR_WIDTH_M = 40.0
DEMO_UPLOAD_TIMEOUT_S = 10.0


@dataclass
class TaskDemoReport:
    task: str
    outdir: Path
    summary_line: str = ""
    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    vehicles: list[dict[str, Any]] = field(default_factory=list)
    duration_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "summary": self.summary_line,
            "files": [str(p) for p in self.files],
            "warnings": self.warnings,
            "vehicles": self.vehicles,
            "duration_s": round(self.duration_s, 3),
        }


def run_task_demo(
    task: str,
    outdir: str | Path,
    *,
    loss: float,
    seed: int = 1,
    step: Callable[[str], None] | None = None,
) -> TaskDemoReport:
    """Plan ``task`` on the city, write its files, upload them to a fake fleet and verify."""
    from shapely.geometry import box

    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.outputs import sortie_output, write_outputs
    from scoutgcs.app.render_tasks import render_task
    from scoutgcs.app.sites_job import SiteAction, plan_sites_job, sites_picture
    from scoutgcs.app.survey_job import plan_survey_job, survey_picture
    from scoutgcs.errors import ConfigError
    from scoutgcs.fleet.upload import VehicleJob, upload_fleet
    from scoutgcs.maps import load_map
    from scoutgcs.mission.geo import GeoOrigin
    from scoutgcs.mission.items import MissionType
    from scoutgcs.tasks.survey import SurveyRequest
    from sitl_fakes.fleet import FakeFleet

    if task not in DEMO_TASKS:
        raise ConfigError(f"demo --task {task!r} is not one of flight, {', '.join(DEMO_TASKS)}")
    say = step or (lambda _text: None)
    started = time.perf_counter()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    report = TaskDemoReport(task, out)
    vehicle, planner = VehicleLimits(), PlannerSettings()
    mission = MissionSettings()
    origin = GeoOrigin(*DEMO_ORIGIN)
    options = JobOptions(vehicle, planner, mission, origin, vehicles=DEMO_VEHICLES)
    say(f"loading {DEMO_MAP}")
    city = load_map(DEMO_MAP)
    x0, y0, x1, y1 = city.grid.bounds_m
    draw: Callable[[Path], object]
    if task == "survey":
        say(f"laying survey lanes over the whole city for {DEMO_VEHICLES} vehicles")
        job = plan_survey_job(
            city,
            SurveyRequest(box(x0, y0, x1, y1), DEMO_START_M),
            options,
        )
        plan = job.plan
        cov = job.coverage
        report.summary_line = (
            f"survey: {len(job.survey.order)} lanes in {len(job.survey.layout.cells)} cells, "
            f"coverage {100 * cov.fraction:.2f} % of the flyable area, "
            f"{sum(s.length_m for s in plan.sorties):.0f} m over "
            f"{DEMO_VEHICLES} vehicles"
        )

        def draw(p: Path) -> object:
            return render_task(survey_picture(job, "Survey of the city by two vehicles"), p)

    elif task == "inspect":
        from scoutgcs.app.inspect_job import inspect_picture, plan_inspect_job
        from scoutgcs.tasks.inspect import InspectRequest

        say(f"laying orbits around a block for {DEMO_VEHICLES} vehicles")
        inspect_job = plan_inspect_job(
            city,
            InspectRequest(DEMO_START_M, building_m=DEMO_BUILDING_M),
            options,
        )
        plan = inspect_job.plan
        report.summary_line = (
            f"inspect: {len(inspect_job.layers.heights_m)} orbits around a "
            f"{inspect_job.building.roof_m:.0f} m block, facade "
            f"{100 * inspect_job.coverage.fraction:.1f} % at the requested overlap, "
            f"{sum(s.length_m for s in plan.sorties):.0f} m over {DEMO_VEHICLES} vehicles"
        )

        def draw(p: Path) -> object:
            return render_task(inspect_picture(inspect_job, "Block inspection, two vehicles"), p)

    elif task == "corridor":
        from scoutgcs.app.corridor_job import corridor_picture, plan_corridor_job
        from scoutgcs.tasks.corridor import CorridorRequest

        say(f"laying corridor lanes along two streets for {DEMO_VEHICLES} vehicles")
        corridor_job = plan_corridor_job(
            city,
            CorridorRequest(DEMO_CORRIDOR_M, DEMO_CORRIDOR_WIDTH_M, DEMO_START_M),
            options,
        )
        plan = corridor_job.plan
        report.summary_line = (
            f"corridor: {len(corridor_job.layout.pieces)} lane pieces, coverage "
            f"{100 * corridor_job.coverage.fraction:.2f} % of the flyable corridor, "
            f"{sum(s.length_m for s in plan.sorties):.0f} m over {DEMO_VEHICLES} vehicles"
        )

        def draw(p: Path) -> object:
            return render_task(corridor_picture(corridor_job, "Corridor, two vehicles"), p)

    else:
        say(f"ordering {len(DEMO_SITES_M)} sites on flown distances for {DEMO_VEHICLES} vehicles")
        sites_job = plan_sites_job(
            city,
            DEMO_START_M,
            DEMO_SITES_M,
            end_m=None,
            best=True,
            action=SiteAction(photo=True),
            options=options,
        )
        plan = sites_job.plan
        report.summary_line = (
            f"sites: best order {' '.join(str(i + 1) for i in sites_job.order)} "
            f"({sites_job.ordered_length_m:.0f} m against {sites_job.given_length_m:.0f} m as "
            f"listed), a photo at each, shared by {DEMO_VEHICLES} vehicles"
        )

        def draw(p: Path) -> object:
            return render_task(sites_picture(sites_job, "Sites in the best order, two vehicles"), p)

    say("writing the mission files and the picture")
    outputs = [out / f"{task}.plan", out / f"{task}.json", out / f"{task}.png"]
    result = write_outputs(outputs, plan, picture=draw)
    report.files.extend(result.written)
    report.warnings.extend(result.warnings)
    plans = [str(sortie_output(outputs[0], plan, s)) for s in plan.sorties]
    say(f"starting {len(plans)} fake autopilots, {loss:.0%} loss each way on each radio")
    with FakeFleet.on_consecutive_ports(
        "udpin:127.0.0.1:0",
        len(plans),
        loss_in=loss,
        loss_out=loss,
        seed=seed,
        home=(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m),
    ) as fleet:
        say("uploading every vehicle's mission and geofence in parallel, then verifying")
        jobs = [VehicleJob(p, u) for p, u in zip(plans, fleet.urls(), strict=True)]
        results = upload_fleet(jobs, (MissionType.ALL,), timeout_s=DEMO_UPLOAD_TIMEOUT_S)
    report.vehicles = [
        {
            "vehicle": i + 1,
            "file": r.job.file,
            "ok": r.ok,
            "items": r.items,
            "duration_s": round(r.duration_s, 3),
            "error": r.error or None,
        }
        for i, r in enumerate(results)
    ]
    report.duration_s = time.perf_counter() - started
    return report
