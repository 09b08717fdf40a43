"""One block = one task: read only the block's DSM/DTM window, plan its survey with the survey
job, and return its missions as text with its figures.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.campaign.rasters import RasterSource
from scoutgcs.config import MissionSettings, PlannerSettings, VehicleLimits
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
    """The box the worker reads: the block and its launch spot, widened by a margin."""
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


@dataclass(frozen=True)
class BlockResult:
    """What a block's task returns: its missions as file text, and its figures."""

    block_id: int
    key: str
    status: str
    """``ok`` or ``failed``."""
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
    return BlockResult(
        task.block_id,
        task.key,
        "ok",
        missions=result[0],
        sortie_time_s=result[1],
        sortie_length_m=result[2],
        coverage=result[3],
        plan_time_s=time.perf_counter() - t0,
        cpu_s=time.process_time() - c0,
        peak_rss_mb=_peak_rss_mb(),
        worker=worker,
    )


def _plan(
    task: BlockTask,
) -> tuple[tuple[str, ...], tuple[float, ...], tuple[float, ...], dict[str, Any]]:
    import dataclasses

    import numpy as np
    from shapely.geometry import Polygon

    from scoutgcs.app.georoute import origin_for_map
    from scoutgcs.app.job_options import JobOptions
    from scoutgcs.app.outputs import write_outputs
    from scoutgcs.app.sorties import Endurance
    from scoutgcs.app.survey_job import plan_survey_job
    from scoutgcs.geodata import GeoRequest, load_georeferenced
    from scoutgcs.geodata.georef import EnuFrame
    from scoutgcs.tasks.survey import SurveyRequest

    scratch = _scratch()
    dsm = task.dsm.materialise(scratch)
    dtm = None if task.dtm is None else task.dtm.materialise(scratch)
    request = GeoRequest(
        home_lonlat=task.launch_lonlat,
        area_lonlat=task.window_lonlat,
        ground=dtm,
        points=(("launch", *task.launch_lonlat),),
    )
    m = load_georeferenced(dsm, request)
    if dtm is not None:
        m = dataclasses.replace(m, ground_source=str(dtm))
    origin = origin_for_map(m, None)
    assert m.geo is not None
    frame = EnuFrame(m.geo.lat_deg, m.geo.lon_deg, m.geo.alt_amsl_m)

    def local(ring: Ring) -> list[tuple[float, float]]:
        a = np.asarray(ring, dtype=np.float64)
        p = frame.lonlat2enu(a[:, 0], a[:, 1])
        return [(float(x), float(y)) for x, y in p[:, :2]]

    shell, *holes = task.polygon_lonlat
    area = Polygon(local(shell), [local(h) for h in holes])
    survey = SurveyRequest(
        area=area,
        start_m=(0.0, 0.0),
        camera=task.camera,
        front_overlap=task.front_overlap,
        side_overlap=task.side_overlap,
        lane_angle_deg=task.lane_angle_deg,
        capture=task.capture,
    )
    job = plan_survey_job(
        m,
        survey,
        JobOptions(
            task.vehicle,
            task.planner,
            task.mission,
            origin,
            endurance=Endurance(task.max_distance_m, task.max_flight_time_s),
        ),
    )
    out = scratch / f"block-{task.block_id}-{task.key[:12]}.plan"
    written = write_outputs([out], job.plan).written
    texts = []
    for p in written:
        texts.append(p.read_text(encoding="utf-8"))
        p.unlink()
    sorties = job.plan.sorties
    return (
        tuple(texts),
        tuple(float(s.time.total_s) for s in sorties),
        tuple(float(s.length_m) for s in sorties),
        job.coverage.as_dict(),
    )


def preflight(paths: tuple[str, ...], sources: tuple[RasterSource, ...]) -> dict[str, Any]:
    """Run on every worker before any block: scoutgcs imports, and every raster file opens.

    Returns ``{"ok": bool, "problem": str}``; the caller names the worker.
    """
    try:
        import scoutgcs.app.survey_job  # noqa: F401  (the planner the tasks run)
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
    return {"ok": True, "problem": ""}
