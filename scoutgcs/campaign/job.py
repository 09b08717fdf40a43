"""A campaign from its request to its block results: region, blocks, assignment, tasks, Dask.

The stages are in their own modules; this one strings them together, checks the region against
the DSM first (an area off the raster is one line, a part off it is clipped and said), and
takes finished blocks from the cache before anything is sent to the cluster.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.campaign.assign import Assignment, assign_blocks
from scoutgcs.campaign.blocks import (
    Block,
    CampaignFrame,
    cut_fitted_blocks,
    estimated_sortie_s,
)
from scoutgcs.campaign.cache import BlockCache, task_key
from scoutgcs.campaign.rasters import RasterSource
from scoutgcs.campaign.tasks import BlockResult, BlockTask
from scoutgcs.config import (
    CAMPAIGN_WINDOW_MARGIN_M,
    MAX_MAP_CELLS,
    MissionSettings,
    PlannerSettings,
    VehicleLimits,
)
from scoutgcs.errors import ConfigError, MapError
from scoutgcs.tasks.camera import Camera

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

__all__ = ["CampaignRequest", "CampaignResult", "plan_campaign"]


@dataclass(frozen=True)
class CampaignRequest:
    region_lonlat: BaseGeometry
    region_name: str
    dsm: RasterSource
    dtm: RasterSource | None
    sites_lonlat: tuple[tuple[float, float], ...]
    """Launch sites as (lon, lat) degrees."""
    vehicles: int
    max_flight_time_s: float
    vehicle: VehicleLimits
    planner: PlannerSettings
    mission: MissionSettings
    camera: Camera
    front_overlap: float
    side_overlap: float
    lane_angle_deg: float | None = None
    capture: str = "distance"
    max_cells: int = MAX_MAP_CELLS
    """The map cell budget (``--max-cells``) every block's window is read under."""


@dataclass(frozen=True)
class CampaignResult:
    request: CampaignRequest
    frame: CampaignFrame
    blocks: tuple[Block, ...]
    assignment: Assignment
    tasks: tuple[BlockTask, ...]
    results: dict[int, BlockResult]
    cached: int
    planned: int
    workers: int
    wall_s: float
    side_m: float
    """The coarse grid's side: the largest block (near a launch site)."""
    notes: tuple[str, ...] = field(default=())
    phases_s: dict[str, float] = field(default_factory=dict)
    """Wall time of each serial phase in this process (cutting, cluster start, ...)."""


def _raster_outline_lonlat(src: RasterSource, scratch: Path) -> BaseGeometry:
    from shapely.geometry import Polygon

    from scoutgcs.geodata.area import rectangle_outline
    from scoutgcs.geodata.georef import crs2lonlat, parse_crs
    from scoutgcs.geodata.geotiff import open_raster

    with open_raster(src.materialise(scratch), "map") as ds:
        crs = parse_crs(ds.crs, src.given)
        b = ds.bounds
        lon, lat = crs2lonlat(crs, *rectangle_outline((b.left, b.bottom), (b.right, b.top)))
    return Polygon(zip(lon.tolist(), lat.tolist(), strict=True))


def _clip_to_raster(req: CampaignRequest, scratch: Path) -> tuple[BaseGeometry, list[str]]:
    outline = _raster_outline_lonlat(req.dsm, scratch)
    region = req.region_lonlat
    if not region.intersects(outline):
        lo_lon, lo_lat, hi_lon, hi_lat = outline.bounds
        raise MapError(
            f"area {req.region_name}: the region lies outside the DSM {req.dsm.given}, which "
            f"covers lat {lo_lat:.6f}..{hi_lat:.6f}, lon {lo_lon:.6f}..{hi_lon:.6f}"
        )
    notes = []
    if not region.within(outline):
        share = 1.0 - region.intersection(outline).area / region.area
        notes.append(
            f"area {req.region_name}: {100 * share:.1f} % of the region lies outside the DSM "
            f"{req.dsm.given} and is not planned"
        )
        region = region.intersection(outline)
    for k, (lon, lat) in enumerate(req.sites_lonlat):
        from shapely.geometry import Point

        if not outline.contains(Point(lon, lat)):
            raise MapError(
                f"--launch {k + 1} ({lat:.6f}, {lon:.6f}) is outside the DSM {req.dsm.given}"
            )
    return region, notes


def _rings(geom: BaseGeometry) -> tuple[tuple[tuple[float, float], ...], ...]:
    def ring(r: Any) -> tuple[tuple[float, float], ...]:
        return tuple((float(x), float(y)) for x, y, *_ in r.coords)

    return (ring(geom.exterior), *(ring(i) for i in geom.interiors))


def build_tasks(
    req: CampaignRequest, scratch: Path
) -> tuple[CampaignFrame, list[Block], Assignment, list[BlockTask], float, list[str]]:
    """Cut, assign and describe every block as a task (nothing is planned yet)."""
    import math

    import numpy as np
    from shapely.geometry import Point

    from scoutgcs.geodata.georef import EnuFrame
    from scoutgcs.tasks.camera import lane_spacing_m

    if not req.sites_lonlat:
        raise ConfigError("--launch LAT,LON: give at least one launch site")
    region_ll, notes = _clip_to_raster(req, scratch)
    c = region_ll.centroid
    frame = CampaignFrame(EnuFrame(float(c.y), float(c.x), 0.0))
    region_m = frame.to_m(region_ll)
    sites_m = [frame.point_m(lon, lat) for lon, lat in req.sites_lonlat]
    model = _time_model(req)
    height = req.planner.scout_height_m
    spacing = lane_spacing_m(req.camera, height, req.side_overlap)
    blocks, side = cut_fitted_blocks(
        region_m, sites_m, model, req.max_flight_time_s, spacing, height
    )
    est = [
        estimated_sortie_s(
            model,
            b.area_m2,
            math.sqrt(b.area_m2),
            spacing,
            min(b.polygon_m.distance(Point(s)) for s in sites_m),
            height,
        )
        for b in blocks
    ]
    usable = _free_ground(req, scratch, frame)
    for k, site in enumerate(sites_m):
        if not usable(np.array([site]))[0]:
            lon, lat = req.sites_lonlat[k]
            raise ConfigError(
                f"--launch {k + 1} ({lat:.6f}, {lon:.6f}): something stands within "
                f"{req.vehicle.radius_m:g} m of it on the DSM {req.dsm.given} (over the DTM); "
                "give a launch site on free ground"
            )
    assignment = assign_blocks(
        blocks, est, sites_m, req.vehicles, height, req.vehicle.max_alt_m, usable
    )
    tasks = []
    for v in assignment.vehicles:
        import dataclasses

        planner = dataclasses.replace(req.planner, scout_height_m=v.scout_height_m)
        for bid in v.blocks:
            b = blocks[bid]
            # The block alone: the transit from the launch spot is read along its line.
            window = b.polygon_m.envelope.buffer(CAMPAIGN_WINDOW_MARGIN_M, join_style="mitre")
            t = BlockTask(
                block_id=bid,
                key="",
                polygon_lonlat=_rings(frame.to_lonlat(b.polygon_m)),
                launch_lonlat=frame.point_lonlat(*v.launch_m),
                window_lonlat=_rings(frame.to_lonlat(window))[0],
                dsm=req.dsm,
                dtm=req.dtm,
                vehicle=req.vehicle,
                planner=planner,
                # The block's window cannot hold a geofence around the transit: none is written.
                mission=dataclasses.replace(req.mission, fence=False),
                camera=req.camera,
                front_overlap=req.front_overlap,
                side_overlap=req.side_overlap,
                lane_angle_deg=req.lane_angle_deg,
                capture=req.capture,
                max_flight_time_s=req.max_flight_time_s,
                max_cells=req.max_cells,
            )
            tasks.append(dataclasses.replace(t, key=task_key(t)))
    tasks.sort(key=lambda t: t.block_id)
    return frame, blocks, assignment, tasks, side, notes


def _free_ground(req: CampaignRequest, scratch: Path, frame: CampaignFrame) -> Any:
    """Which campaign-frame points stand on free ground (:func:`.transit.free_ground`)."""
    from scoutgcs.campaign.transit import free_ground

    dsm = req.dsm.materialise(scratch)
    dtm = None if req.dtm is None else req.dtm.materialise(scratch)

    def usable(points_m: Any) -> Any:
        return free_ground(dsm, dtm, frame.enu, points_m, req.vehicle.radius_m)

    return usable


def _time_model(req: CampaignRequest) -> Any:
    from scoutgcs.app.flightplan import time_model_for

    return time_model_for(req.planner, req.mission)


def plan_campaign(
    req: CampaignRequest,
    outdir: Path,
    *,
    scheduler: str = "local",
    workers: int | None = None,
    progress: bool = True,
    on_submitted: Any = None,
) -> CampaignResult:
    """Plan every block not already cached, on Dask; returns every block's result."""
    from scoutgcs.campaign.run import check_workers, connect, run_blocks

    t0 = time.perf_counter()
    from scoutgcs.campaign.rasters import INPUTS

    scratch = outdir / INPUTS
    phases: dict[str, float] = {}
    frame, blocks, assignment, tasks, side, notes = build_tasks(req, scratch)
    phases["cut_and_assign_s"] = time.perf_counter() - t0
    cache = BlockCache(outdir)
    results: dict[int, BlockResult] = {}
    pending: list[BlockTask] = []
    for t in tasks:
        hit = cache.get(t.key)
        if hit is not None:
            results[t.block_id] = hit
        else:
            pending.append(t)
    n_workers = 0
    if pending:
        mark = time.perf_counter()
        with connect(scheduler, workers) as client:
            phases["cluster_start_s"] = time.perf_counter() - mark
            mark = time.perf_counter()
            sources = [req.dsm] + ([req.dtm] if req.dtm is not None else [])
            n_workers = check_workers(client, sources)
            phases["worker_preflight_s"] = time.perf_counter() - mark
            mark = time.perf_counter()
            for r in run_blocks(
                client, pending, cache, progress=progress, on_submitted=on_submitted
            ):
                results[r.block_id] = r
            phases["blocks_s"] = time.perf_counter() - mark
            mark = time.perf_counter()
        phases["cluster_stop_s"] = time.perf_counter() - mark
    return CampaignResult(
        request=req,
        frame=frame,
        blocks=tuple(blocks),
        assignment=assignment,
        tasks=tuple(tasks),
        results=results,
        cached=len(tasks) - len(pending),
        planned=len(pending),
        workers=n_workers,
        wall_s=time.perf_counter() - t0,
        side_m=side,
        notes=tuple(notes),
        phases_s=phases,
    )
