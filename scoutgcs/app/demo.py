"""``scoutgcs demo``: the whole job end to end, in-process, with no hardware.

Plans the scouting flight over the built-in city with the paper's settings (h = 35 m, c_z = 1 m
per c_s = sqrt(2) cells, the prism footprint) by the seed method and by the default, writes the
mission files and the picture, then starts the fake ArduPilot autopilot on loopback behind a lossy
radio proxy, uploads and verifies the mission, starts it and follows the simulated flight.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.config import (
    PAPER_CLIMB_STEP_M,
    PAPER_SCOUT_HEIGHT_M,
    PAPER_STEP_CELLS,
    MissionSettings,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.wording import counted

if TYPE_CHECKING:
    from scoutgcs.app.pipeline import PlanOutcome
    from scoutgcs.link.client import UploadReport
    from scoutgcs.link.flight import FlightReport
    from scoutgcs.mission.geo import GeoOrigin

DEMO_MAP = "builtin:city-block"
DEMO_START_M = (5.0, 5.0)
DEMO_TARGET_M = (215.0, 215.0)
DEMO_ORIGIN = (47.3977, 8.5456, 488.0)
"""Geodetic position of the map's south-west corner (lat, lon in degrees, AMSL metres)."""
DEMO_RADIO_LOSS = 0.10
"""Packet loss each way on the simulated telemetry radio."""
DEMO_RADIO_LATENCY_S = 0.01
DEMO_FLIGHT_SPEEDUP = 25.0
"""How much faster than real time the simulated vehicle flies (a 300 m flight takes ~2 s)."""
DEMO_FLIGHT_TIMEOUT_S = 60.0
DEMO_BASENAME = "city"

Step = Callable[[str], None]


@dataclass
class DemoReport:
    """What the demo did: both plans, the files, the upload and the flight."""

    outdir: Path
    outcomes: dict[str, PlanOutcome] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    upload: UploadReport | None = None
    flight: FlightReport | None = None
    radio: dict[str, Any] = field(default_factory=dict)
    vehicle_state: str = ""
    """The simulated vehicle's own account at the end (``landed`` after NAV_LAND)."""
    duration_s: float = 0.0


def demo_settings() -> tuple[VehicleLimits, PlannerSettings, MissionSettings, GeoOrigin]:
    """The paper's settings: h = 35 m, 1 m of climb per sqrt(2) cells, the prism footprint."""
    from scoutgcs.mission.geo import GeoOrigin

    vehicle = VehicleLimits(radius_m=1.0, max_climb_m=PAPER_CLIMB_STEP_M, step_m=PAPER_STEP_CELLS)
    planner = PlannerSettings(scout_height_m=PAPER_SCOUT_HEIGHT_M, projection="all")
    mission = MissionSettings(autopilot="ardupilot", end="land", fence=True)
    return vehicle, planner, mission, GeoOrigin(*DEMO_ORIGIN)


@contextmanager
def _simulated_vehicle(
    origin: GeoOrigin, loss: float, latency_s: float, seed: int
) -> Iterator[tuple[Any, Any]]:
    """A fake ArduPilot at ``origin`` on loopback, behind a lossy proxy: yields (fake, proxy)."""
    from sitl_fakes import FakeAutopilot, FakeSettings, LaneSettings, LinkProxy

    fake = FakeAutopilot(
        "udpin:127.0.0.1:0",
        FakeSettings(
            flavor="ardupilot",
            home=(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m),
            speedup=DEMO_FLIGHT_SPEEDUP,
        ),
    ).start()
    try:
        lane = LaneSettings(loss=loss, latency_s=latency_s)
        proxy = LinkProxy("udpin:127.0.0.1:0", fake.connect_url, up=lane, down=lane, seed=seed)
        proxy.start()
        try:
            yield fake, proxy
        finally:
            proxy.stop()
    finally:
        fake.stop()


def run_demo(
    outdir: str | Path,
    *,
    loss: float = DEMO_RADIO_LOSS,
    seed: int = 1,
    step: Step | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> DemoReport:
    """Run the demo, writing into ``outdir``; ``step(text)`` announces each stage."""
    from scoutgcs.app.pathfile import PathFile, write_path_json
    from scoutgcs.app.pictures import outcome_note, plan_picture
    from scoutgcs.app.pipeline import plan_outcome
    from scoutgcs.app.render import render_plan
    from scoutgcs.app.route_job import write_plan_outputs
    from scoutgcs.errors import TransferFailed
    from scoutgcs.link import connect, upload
    from scoutgcs.link.flight import start_mission, watch_mission
    from scoutgcs.maps import load_map
    from scoutgcs.mission.items import MissionType

    say = step or (lambda _text: None)
    started_s = time.perf_counter()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    report = DemoReport(out)
    vehicle, planner, mission_settings, origin = demo_settings()

    say(f"loading {DEMO_MAP}")
    city = load_map(DEMO_MAP)
    for method in ("seed", "default"):
        say(f"planning with the {method} method")
        settings = PlannerSettings(**{**planner.__dict__, "method": method})
        report.outcomes[method] = plan_outcome(
            city, DEMO_START_M, DEMO_TARGET_M, vehicle=vehicle, settings=settings
        )
    best = report.outcomes["default"]
    if best.planned is None:
        assert best.error is not None
        raise best.error
    planned = best.planned

    say("writing the mission files and the picture")
    names = [f"{DEMO_BASENAME}{s}" for s in (".json", ".plan", ".waypoints", ".geojson", ".png")]
    result = write_plan_outputs(
        [out / n for n in names],
        planned,
        origin=origin,
        mission_settings=mission_settings,
        picture=lambda p: render_plan(
            dataclasses.replace(
                plan_picture(
                    planned,
                    {"seed": report.outcomes["seed"]},
                    title="Scouting flight over the city block: default vs. seed (paper) method",
                    mission_settings=mission_settings,
                ),
                notes={m: outcome_note(o) for m, o in report.outcomes.items()},
            ),
            p,
        ),
    )
    report.files.extend(result.written)
    report.warnings.extend(result.warnings)
    seed_outcome = report.outcomes["seed"]
    if seed_outcome.planned is not None:
        seed_json = out / f"{DEMO_BASENAME}-seed.json"
        seed_planned = seed_outcome.planned
        write_path_json(
            seed_json,
            PathFile(
                seed_planned.path3d.points_m,
                seed_planned.start_m,
                seed_planned.target_m,
                origin,
                dict(seed_planned.metrics),
            ),
        )
        report.files.append(seed_json)
    mission = result.mission
    assert mission is not None

    say(f"starting the fake autopilot behind a radio with {loss:.0%} loss each way")
    with _simulated_vehicle(origin, loss, DEMO_RADIO_LATENCY_S, seed) as (fake, proxy):
        with connect(proxy.connect_url, timeout_s=10.0) as conn:
            say("uploading the mission and geofence, then verifying them by download")
            kinds = [MissionType.MISSION] + ([MissionType.FENCE] if mission.fence else [])
            report.upload = upload(conn, mission, kinds, verify=True, progress=progress)
            say("the pilot arms the vehicle (scoutgcs never arms one)")
            if not fake.pilot_arm():
                raise TransferFailed(f"the simulated vehicle refused to arm: {fake.last_text}")
            say("starting the mission and watching the flight")
            start_mission(conn)
            report.flight = watch_mission(
                conn, mission.items, timeout_s=DEMO_FLIGHT_TIMEOUT_S, progress=progress
            )
        report.vehicle_state = str(fake.flight_state)
        report.radio = {
            "loss_each_way": loss,
            "up_dropped": proxy.up_stats.dropped,
            "up_delivered": proxy.up_stats.delivered,
            "down_dropped": proxy.down_stats.dropped,
            "down_delivered": proxy.down_stats.delivered,
        }
    report.duration_s = time.perf_counter() - started_s
    return report


def seed_summary(outcome: PlanOutcome) -> str:
    """One honest line about the seed method's result."""
    if outcome.planned is not None:
        m = outcome.planned.metrics
        waypoints = counted(int(m["waypoint_count"]), "waypoint")
        return f"reached, {float(m['length_m']):.1f} m, {waypoints}"
    err = outcome.error
    text = str(err) if err is not None else outcome.status
    return text.removeprefix("seed method ").removeprefix("seed method: ")


__all__ = ["DemoReport", "demo_settings", "run_demo", "seed_summary"]
