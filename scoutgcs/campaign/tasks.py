"""One block = one task: read only the block's DSM/DTM window, plan its transit apart (along the
line, in small windows: :mod:`.transit`) and its survey with the survey job, compose them into
its sorties (:mod:`.compose`), write them, and fly the written missions through ``scoutgcs
check`` over the same DSM/DTM: the block's status is the check's verdict, not the planner's.

A task gets paths (never arrays): the worker opens the rasters itself and reads by window. Bad
input or an infeasible block is an answer (``status = "failed"`` with the reason), not an
exception, so Dask does not retry what would fail again; anything else (a lost worker, a crash)
raises and Dask's ``retries`` run it again.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.campaign.rasters import RasterSource
from scoutgcs.config import MAX_MAP_CELLS, MissionSettings, PlannerSettings, VehicleLimits
from scoutgcs.tasks.camera import Camera

__all__ = ["BlockResult", "BlockTask", "plan_block", "preflight"]

Ring = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class BlockTask:
    """Everything a worker needs to plan one block (small, picklable; rasters as paths)."""

    block_id: int
    key: str
    """Content hash of every input (the cache key)."""
    polygon_lonlat: tuple[Ring, ...]
    """Exterior ring first, then holes, (lon, lat) degrees."""
    launch_lonlat: tuple[float, float]
    window_lonlat: Ring
    """The box the worker reads: the block alone (never its launch spot), widened by a margin."""
    dsm: RasterSource
    dtm: RasterSource | None
    vehicle: VehicleLimits
    planner: PlannerSettings
    mission: MissionSettings
    camera: Camera
    front_overlap: float
    side_overlap: float
    lane_angle_deg: float | None
    capture: str
    max_flight_time_s: float
    max_distance_m: float | None = None
    max_cells: int = MAX_MAP_CELLS
    """The map cell budget (``--max-cells``) the worker loads the window under."""


@dataclass(frozen=True)
class BlockResult:
    """What a block's task returns: its missions as file text, and its figures."""

    block_id: int
    key: str
    status: str
    """``ok``; ``failed`` (not planned, with the reason); ``collision`` or ``check-failed``
    (planned, but the check of its written missions found a collision or another error)."""
    reason: str = ""
    missions: tuple[str, ...] = ()
    """One ``.plan`` text per sortie, in flight order."""
    sortie_time_s: tuple[float, ...] = ()
    sortie_length_m: tuple[float, ...] = ()
    coverage: dict[str, Any] = field(default_factory=dict)
    plan_time_s: float = 0.0
    cpu_s: float = 0.0
    """CPU time the block took on its worker (its wall time depends on what else runs there)."""
    peak_rss_mb: float = 0.0
    worker: str = ""
    check_errors: dict[str, int] = field(default_factory=dict)
    """The check's errors by kind (``collision``, ``flight-time``, ...) over the block's sorties."""
    check_warnings: dict[str, int] = field(default_factory=dict)
    check_first: str = ""
    """The check's first finding (an error if any), as its line says it."""
    transit_m: float = 0.0
    """The transit's length each way."""
    window_cells: int = 0
    """Cells of the window the task read for its survey."""
    tracks: tuple[Any, ...] = ()
    """Each sortie flown as the check flies it (:func:`~.airspace.geodetic_track`), for the
    campaign's airspace timetable: flown here, in parallel, not in the client afterwards."""

    def as_json(self) -> dict[str, Any]:
        return {
            "block_id": self.block_id,
            "key": self.key,
            "status": self.status,
            "reason": self.reason,
            "missions": list(self.missions),
            "sortie_time_s": list(self.sortie_time_s),
            "sortie_length_m": list(self.sortie_length_m),
            "coverage": self.coverage,
            "plan_time_s": self.plan_time_s,
            "cpu_s": self.cpu_s,
            "peak_rss_mb": self.peak_rss_mb,
            "worker": self.worker,
            "check_errors": self.check_errors,
            "check_warnings": self.check_warnings,
            "check_first": self.check_first,
            "transit_m": self.transit_m,
            "window_cells": self.window_cells,
            "tracks": [list(map(list, t)) for t in self.tracks],
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> BlockResult:
        return cls(
            block_id=int(d["block_id"]),
            key=str(d["key"]),
            status=str(d["status"]),
            reason=str(d.get("reason", "")),
            missions=tuple(d.get("missions", ())),
            sortie_time_s=tuple(float(t) for t in d.get("sortie_time_s", ())),
            sortie_length_m=tuple(float(t) for t in d.get("sortie_length_m", ())),
            coverage=dict(d.get("coverage", {})),
            plan_time_s=float(d.get("plan_time_s", 0.0)),
            cpu_s=float(d.get("cpu_s", 0.0)),
            peak_rss_mb=float(d.get("peak_rss_mb", 0.0)),
            worker=str(d.get("worker", "")),
            check_errors={str(k): int(v) for k, v in d.get("check_errors", {}).items()},
            check_warnings={str(k): int(v) for k, v in d.get("check_warnings", {}).items()},
            check_first=str(d.get("check_first", "")),
            transit_m=float(d.get("transit_m", 0.0)),
            window_cells=int(d.get("window_cells", 0)),
            tracks=tuple(
                tuple(tuple(float(v) for v in part) for part in t) for t in d.get("tracks", ())
            ),
        )


_SCRATCH: dict[int, Path] = {}


def _scratch() -> Path:
    """This worker process's own folder for built mosaics and mission text."""
    pid = os.getpid()
    if pid not in _SCRATCH:
        _SCRATCH[pid] = Path(tempfile.mkdtemp(prefix="scoutgcs-campaign-"))
    return _SCRATCH[pid]


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def plan_block(task: BlockTask) -> BlockResult:
    """Plan one block on this worker (see the module docstring)."""
    from scoutgcs.errors import ScoutError

    t0, c0 = time.perf_counter(), time.process_time()
    worker = f"{os.uname().nodename}:{os.getpid()}"
    try:
        result = _plan(task)
    except ScoutError as exc:
        return BlockResult(
            task.block_id,
            task.key,
            "failed",
            str(exc),
            plan_time_s=time.perf_counter() - t0,
            cpu_s=time.process_time() - c0,
            peak_rss_mb=_peak_rss_mb(),
            worker=worker,
        )
    status = status_of(result["check_errors"])
    return BlockResult(
        task.block_id,
        task.key,
        status,
        "" if status == "ok" else result["check_first"],
        **result,
        plan_time_s=time.perf_counter() - t0,
        cpu_s=time.process_time() - c0,
        peak_rss_mb=_peak_rss_mb(),
        worker=worker,
    )


def _plan(task: BlockTask) -> dict[str, Any]:
    """The block's sorties as mission text, composed of transit and survey, and checked."""
    from scoutgcs.maps.budget import map_cell_budget

    with map_cell_budget(task.max_cells):
        return _plan_within_budget(task)


def _plan_within_budget(task: BlockTask) -> dict[str, Any]:
    import dataclasses

    import numpy as np
    from shapely.geometry import Polygon

    from scoutgcs.app.georoute import origin_for_map
    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.survey_job import plan_survey_job
    from scoutgcs.campaign.compose import compose_sorties, entry_point, sortie_plan
    from scoutgcs.campaign.transit import plan_transit
    from scoutgcs.config import CAMPAIGN_FIT_MARGIN_S, CAMPAIGN_FIT_ROUNDS
    from scoutgcs.errors import PlanningError
    from scoutgcs.geodata import GeoRequest, load_georeferenced
    from scoutgcs.geodata.georef import EnuFrame
    from scoutgcs.tasks.survey import SurveyRequest

    scratch = _scratch()
    dsm = task.dsm.materialise(scratch)
    dtm = None if task.dtm is None else task.dtm.materialise(scratch)
    shell = task.polygon_lonlat[0]
    centre = (
        sum(p[0] for p in shell[:-1]) / (len(shell) - 1),
        sum(p[1] for p in shell[:-1]) / (len(shell) - 1),
    )
    request = GeoRequest(home_lonlat=centre, area_lonlat=task.window_lonlat, ground=dtm)
    m = load_georeferenced(dsm, request)
    if dtm is not None:
        m = dataclasses.replace(m, ground_source=str(dtm))
    origin = origin_for_map(m, None)
    assert m.geo is not None and origin is not None
    frame = EnuFrame(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)

    def local(ring: Ring) -> list[tuple[float, float]]:
        a = np.asarray(ring, dtype=np.float64)
        p = frame.lonlat2enu(a[:, 0], a[:, 1])
        return [(float(x), float(y)) for x, y in p[:, :2]]

    shell_m, *holes = task.polygon_lonlat
    area = Polygon(local(shell_m), [local(h) for h in holes])
    launch = frame.lonlat2enu(np.array([task.launch_lonlat[0]]), np.array([task.launch_lonlat[1]]))
    launch_m = (float(launch[0, 0]), float(launch[0, 1]))
    entry_m = entry_point(m, area, launch_m, task.vehicle.radius_m)
    transit = plan_transit(
        dsm,
        dtm,
        frame,
        launch_m,
        entry_m,
        radius_m=task.vehicle.radius_m,
        clearance_m=task.planner.scout_height_m,
        max_slope=task.vehicle.max_climb_slope,
        ceiling_agl_m=task.vehicle.max_alt_m,
        what=f"transit to block {task.block_id}",
    )
    survey = SurveyRequest(
        area=area,
        start_m=entry_m,
        camera=task.camera,
        front_overlap=task.front_overlap,
        side_overlap=task.side_overlap,
        lane_angle_deg=task.lane_angle_deg,
        capture=task.capture,
    )
    model_plan = None
    budget_s = task.max_flight_time_s - _transit_overhead_s(task, transit, m, origin, entry_m)
    for _ in range(CAMPAIGN_FIT_ROUNDS + 1):
        if budget_s <= 0:
            break
        job = plan_survey_job(
            m,
            survey,
            JobOptions(
                task.vehicle,
                task.planner,
                task.mission,
                origin,
                endurance=Endurance(task.max_distance_m, budget_s),
            ),
        )
        sorties, plan_origin = compose_sorties(job.plan, transit, launch_m, m, origin)
        longest_s = max(s.time.total_s for s in sorties)
        if longest_s <= task.max_flight_time_s:
            model_plan = sortie_plan(job.plan, sorties, plan_origin, launch_m)
            break
        budget_s -= longest_s - task.max_flight_time_s + CAMPAIGN_FIT_MARGIN_S
    if model_plan is None:
        raise PlanningError(
            f"block {task.block_id}: its transit ({transit_length_m(transit):.0f} m each way) "
            f"leaves no survey within --max-flight-time {task.max_flight_time_s:g} s"
        )
    texts = _write_texts(task, scratch, model_plan)
    findings = _check_texts(task, scratch, texts, dsm, dtm)
    tracks = _fly_tracks(task, scratch, texts, dsm, dtm)
    return {
        "missions": tuple(texts),
        "sortie_time_s": tuple(float(s.time.total_s) for s in model_plan.sorties),
        "sortie_length_m": tuple(float(s.length_m) for s in model_plan.sorties),
        "coverage": job.coverage.as_dict(),
        "transit_m": transit_length_m(transit),
        "window_cells": int(m.grid.shape[0] * m.grid.shape[1]),
        "tracks": tracks,
        **findings,
    }


def _fly_tracks(
    task: BlockTask, scratch: Path, texts: Sequence[str], dsm: Path, dtm: Path | None
) -> tuple[Any, ...]:
    """Each written mission flown as the check flies it, for the airspace timetable."""
    from scoutgcs.app.flightplan import time_model_for
    from scoutgcs.campaign.airspace import geodetic_track
    from scoutgcs.check.raster_surface import RasterSurface
    from scoutgcs.mission.formats import read_mission

    model = time_model_for(task.planner, task.mission)
    out = []
    with RasterSurface(dsm, dtm) as surface:
        for k, text in enumerate(texts):
            f = scratch / f"block-{task.block_id}-track-{k + 1}.plan"
            f.write_text(text, encoding="utf-8")
            try:
                mission = read_mission(f)
            finally:
                f.unlink()
            out.append(geodetic_track(mission, surface, model, task.vehicle.radius_m))
    return tuple(out)


def transit_length_m(transit: Any) -> float:
    import numpy as np

    return float(np.linalg.norm(np.diff(transit.xy_m, axis=0), axis=1).sum())


def _transit_overhead_s(
    task: BlockTask, transit: Any, m: Any, origin: Any, entry_m: tuple[float, float]
) -> float:
    """What the transit adds to a survey sortie flown from the entry point: the flight out and
    back from the launch (its climbs included) less the survey's own take-off and landing."""
    import numpy as np

    from scoutgcs.app.flightplan import time_model_for

    model = time_model_for(task.planner, task.mission)
    ground_entry = float(m.ground_at_m(np.array(entry_m))) + origin.alt_amsl_m
    z_survey = ground_entry + task.planner.scout_height_m
    out = np.column_stack([transit.xy_m, transit.z_amsl_m])
    path = np.vstack([out, [[entry_m[0], entry_m[1], z_survey]], out[::-1]])
    launch_ground = transit.launch_ground_amsl_m
    t = model.sortie(
        path,
        takeoff_climb_m=float(path[0, 2] - launch_ground),
        landing_descent_m=float(path[-1, 2] - launch_ground),
    )
    own = model.takeoff_s(task.planner.scout_height_m) + model.landing_s(
        task.planner.scout_height_m
    )
    return float(t.total_s - own)


def _write_texts(task: BlockTask, scratch: Path, plan: Any) -> list[str]:
    from scoutgcs.app.outputs import write_outputs

    out = scratch / f"block-{task.block_id}-{task.key[:12]}.plan"
    written = write_outputs([out], plan).written
    texts = []
    for p in written:
        texts.append(p.read_text(encoding="utf-8"))
        p.unlink()
    return texts


def check_limits_for(task: BlockTask) -> Any:
    """The limits ``scoutgcs check`` holds the block's missions to: the campaign's vehicle."""
    from scoutgcs.app.flightplan import time_model_for
    from scoutgcs.check import CheckLimits
    from scoutgcs.check.limits import slope_angle_deg

    v = task.vehicle
    climb_deg = slope_angle_deg(v.max_climb_m, v.step_m)
    return CheckLimits(
        radius_m=v.radius_m,
        min_agl_m=v.min_alt_m,
        max_alt_m=v.max_alt_m,
        max_climb_deg=climb_deg,
        max_descent_deg=climb_deg,
        max_flight_time_s=task.max_flight_time_s,
        flight_time=time_model_for(task.planner, task.mission),
    )


def check_mission_texts(
    texts: Sequence[str], folder: Path, dsm: Path, dtm: Path | None, limits: Any, stem: str
) -> dict[str, Any]:
    """Each mission flown by ``scoutgcs check`` (its own code path, the same function the
    command runs) over the DSM/DTM, one file at a time (a vehicle flies its sorties one after
    another): the errors and warnings by kind, and the first finding's line."""
    from scoutgcs.check import MapSpec, check_missions
    from scoutgcs.check.findings import Severity
    from scoutgcs.check.report import finding_line

    errors: dict[str, int] = {}
    warnings: dict[str, int] = {}
    lines: list[tuple[bool, str]] = []
    spec = MapSpec(source=str(dsm), ground=dtm)
    for k, text in enumerate(texts):
        f = folder / f"{stem}-check-{k + 1}.plan"
        f.write_text(text, encoding="utf-8")
        try:
            report = check_missions([f], spec, limits)
        finally:
            f.unlink()
        for finding in report.findings:
            into = errors if finding.severity is Severity.ERROR else warnings
            into[finding.check] = into.get(finding.check, 0) + 1
            text = finding_line(finding, None).removeprefix(f"{f}: ")
            lines.append((finding.severity is not Severity.ERROR, f"sortie {k + 1}: {text}"))
    first = min(lines, key=lambda x: x[0])[1] if lines else ""
    return {"check_errors": errors, "check_warnings": warnings, "check_first": first}


def _check_texts(
    task: BlockTask, scratch: Path, texts: Sequence[str], dsm: Path, dtm: Path | None
) -> dict[str, Any]:
    return check_mission_texts(
        texts, scratch, dsm, dtm, check_limits_for(task), f"block-{task.block_id}"
    )


def status_of(check_errors: dict[str, int]) -> str:
    """A block's status from its check: a collision is said as such, never ``ok``."""
    if check_errors.get("collision"):
        return "collision"
    if check_errors:
        return "check-failed"
    return "ok"


def preflight(paths: tuple[str, ...], sources: tuple[RasterSource, ...]) -> dict[str, Any]:
    """Run on every worker before any block: scoutgcs imports, and every raster file opens.

    It also loads everything a block runs (the planner, the check, numba's compiled kernels from
    their cache), so that a block's CPU time is its own work, not the worker's start-up.
    Returns ``{"ok": bool, "problem": str, "warmup_s": float}``; the caller names the worker.
    """
    t0 = time.perf_counter()
    try:
        import scoutgcs.app.survey_job  # (the planner the tasks run)
        from scoutgcs.geodata.geotiff import open_raster
    except ImportError as exc:
        return {"ok": False, "problem": f"cannot import scoutgcs ({exc})"}
    from scoutgcs.errors import ScoutError

    for name in paths:
        if not os.access(name, os.R_OK):
            return {"ok": False, "problem": f"cannot read {name}"}
    try:
        for s in sources:
            with open_raster(s.materialise(_scratch()), "map"):
                pass
    except (ScoutError, OSError) as exc:
        return {"ok": False, "problem": str(exc)}
    import scoutgcs.campaign.compose
    import scoutgcs.campaign.transit
    import scoutgcs.check.run
    import scoutgcs.planning.path2d
    import scoutgcs.tasks.survey  # noqa: F401  (imported for their start-up cost only)

    return {"ok": True, "problem": "", "warmup_s": time.perf_counter() - t0}
