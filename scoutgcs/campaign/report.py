"""What a campaign writes into OUTDIR: each vehicle's sorties in flight order (``.plan`` files as
the survey job's writers made them), the blocks as GeoJSON with status, time and coverage, the
summary JSON, and the map page. A failed block is listed with its reason; the rest is written.
A block the check found a collision in (status ``collision``) or another error in
(``check-failed``) is listed with the check's first finding, and its missions are not written
among the sorties to fly. The check's findings over every block are summed in ``check``.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any

from scoutgcs.atomic import write_text_atomic
from scoutgcs.campaign.airspace import GeoTrack, ScheduledSortie
from scoutgcs.campaign.rasters import INPUTS
from scoutgcs.config import CAMPAIGN_TURNAROUND_S

if TYPE_CHECKING:
    from scoutgcs.campaign.job import CampaignResult

__all__ = ["write_campaign"]

VEHICLE_DIR = re.compile(r"^vehicle-\d{2,}$")
SUMMARY_JSON = "campaign.json"
SUMMARY_GEOJSON = "campaign.geojson"
PAGE = "campaign.html"


def _vehicle_dir(outdir: Path, vehicle: int) -> Path:
    return outdir / f"vehicle-{vehicle + 1:02d}"


def write_campaign(result: CampaignResult, outdir: Path, *, page: bool = True) -> dict[str, Any]:
    """Write every output; returns the summary (also written as ``campaign.json``)."""
    import time

    from scoutgcs.jsontext import dumps_json

    t_write = time.perf_counter()
    phases = dict(result.phases_s)
    for old in outdir.iterdir():  # an earlier run's missions: replaced, never mixed in
        if old.is_dir() and VEHICLE_DIR.match(old.name):
            shutil.rmtree(old)
    features = []
    vehicles_json: list[dict[str, Any]] = []
    written: list[tuple[str, Path]] = []
    scheduled: list[ScheduledSortie] = []
    flown: list[GeoTrack | None] = []
    flat: list[dict[str, Any]] = []
    sortie_times: list[float] = []
    covered = flyable = 0.0
    for v in result.assignment.vehicles:
        clock_s = 0.0
        number = 0
        folder = _vehicle_dir(outdir, v.vehicle)
        v_sorties = []
        for order, bid in enumerate(v.blocks):
            r = result.results.get(bid)
            block = result.blocks[bid]
            props: dict[str, Any] = {
                "block": bid,
                "vehicle": v.vehicle + 1,
                "launch_site": v.site + 1,
                "order": order + 1,
                "scout_height_m": v.scout_height_m,
                "area_m2": block.area_m2,
                "status": "missing" if r is None else r.status,
            }
            if r is not None and r.status == "ok":
                files = []
                for k, text in enumerate(r.missions):
                    folder.mkdir(exist_ok=True)
                    name = folder / f"v{v.vehicle + 1:02d}-s{number + 1:03d}-block{bid:04d}.plan"
                    write_text_atomic(name, text)
                    written.append((f"vehicle {v.vehicle + 1} sortie {number + 1}", name))
                    files.append(name.relative_to(outdir).as_posix())
                    t = r.sortie_time_s[k]
                    flat.append(
                        {
                            "sortie": number + 1,
                            "block": bid,
                            "file": files[-1],
                            "start_s": clock_s,
                            "flight_time_s": t,
                            "length_m": r.sortie_length_m[k],
                        }
                    )
                    v_sorties.append(flat[-1])
                    sortie_times.append(t)
                    scheduled.append(ScheduledSortie(name, v.vehicle, clock_s))
                    flown.append(r.tracks[k] if len(r.tracks) == len(r.missions) else None)
                    clock_s += t + CAMPAIGN_TURNAROUND_S
                    number += 1
                cov = r.coverage
                covered += float(cov.get("covered_m2", 0.0))
                flyable += float(cov.get("flyable_m2", 0.0))
                props.update(
                    sorties=len(r.missions),
                    flight_time_s=sum(r.sortie_time_s),
                    coverage=cov.get("coverage"),
                    covered_m2=cov.get("covered_m2"),
                    flyable_m2=cov.get("flyable_m2"),
                    plan_time_s=r.plan_time_s,
                    files=files,
                )
            elif r is not None:
                props["reason"] = r.reason
            if r is not None and r.status != "failed":
                props["check_errors"] = dict(r.check_errors)
                props["check_warnings"] = dict(r.check_warnings)
                props["transit_m"] = r.transit_m
            features.append(
                {
                    "type": "Feature",
                    "properties": props,
                    "geometry": _geometry(result, bid),
                }
            )
        vehicles_json.append(
            {
                "vehicle": v.vehicle + 1,
                "launch_site": v.site + 1,
                "launch": list(reversed(result.frame.point_lonlat(*v.launch_m))),
                "scout_height_m": v.scout_height_m,
                "blocks": [b for b in v.blocks],
                "sorties": v_sorties,
                "busy_s": max(0.0, clock_s - CAMPAIGN_TURNAROUND_S) if v_sorties else 0.0,
            }
        )
    failed = [
        {"block": r.block_id, "status": r.status, "reason": r.reason}
        for r in sorted(result.results.values(), key=lambda r: r.block_id)
        if r.status != "ok"
    ]
    check_errors: dict[str, int] = {}
    check_warnings: dict[str, int] = {}
    for r in result.results.values():
        for into, found in ((check_errors, r.check_errors), (check_warnings, r.check_warnings)):
            for kind, n in found.items():
                into[kind] = into.get(kind, 0) + n
    phases["write_missions_s"] = time.perf_counter() - t_write
    mark = time.perf_counter()
    conflicts = _schedule(result, outdir, scheduled, flat, flown)
    phases["airspace_s"] = time.perf_counter() - mark
    for vj in vehicles_json:
        vj["busy_s"] = max((s["start_s"] + s["flight_time_s"] for s in vj["sorties"]), default=0.0)
    summary: dict[str, Any] = {
        "status": "ok" if not failed else "partial",
        "blocks": len(result.blocks),
        "blocks_ok": len(result.blocks) - len(failed),
        "blocks_failed": failed,
        "blocks_cached": result.cached,
        "blocks_planned": result.planned,
        "block_side_m": result.side_m,
        "sorties": len(sortie_times),
        "max_sortie_time_s": max(sortie_times, default=0.0),
        "max_flight_time_s": result.request.max_flight_time_s,
        "coverage": covered / flyable if flyable > 0 else None,
        "covered_m2": covered,
        "flyable_m2": flyable,
        "campaign_time_s": max((v["busy_s"] for v in vehicles_json), default=0.0),
        "airspace_conflicts": len(conflicts),
        "collisions": check_errors.get("collision", 0),
        "check": {"errors": check_errors, "warnings": check_warnings},
        "ground_holds_s": sum(float(d["hold_s"]) for d in flat),
        "conflicts": [
            {
                "a": Path(a).relative_to(outdir).as_posix(),
                "b": Path(b).relative_to(outdir).as_posix(),
                "at_s": t,
            }
            for a, b, t in conflicts
        ],
        "dsm": str(result.request.dsm.materialise(outdir / INPUTS)),
        "dtm": None
        if result.request.dtm is None
        else str(result.request.dtm.materialise(outdir / INPUTS)),
        "workers": result.workers,
        "wall_s": result.wall_s,
        "vehicles": vehicles_json,
        "notes": list(result.notes),
        "phases_s": phases,
    }
    write_text_atomic(
        outdir / SUMMARY_GEOJSON,
        json.dumps({"type": "FeatureCollection", "features": features}, indent=1),
    )
    if page and written:
        mark = time.perf_counter()
        _page(result, outdir / PAGE, written)
        summary["page"] = PAGE
        phases["page_s"] = time.perf_counter() - mark
    write_text_atomic(outdir / SUMMARY_JSON, dumps_json(summary))
    return summary


def _schedule(
    result: CampaignResult,
    outdir: Path,
    scheduled: list[ScheduledSortie],
    flat: list[dict[str, Any]],
    flown: list[GeoTrack | None],
) -> list[tuple[str, str, float]]:
    """Every sortie's take-off time, held on the ground where two vehicles would meet (judged
    from the written files, as the block's task flew them, or flown here for blocks cached
    before tasks did); what still meets after the holds."""
    from scoutgcs.app.flightplan import time_model_for
    from scoutgcs.campaign.airspace import deconflict, flown_tracks, local_tracks

    req = result.request
    dsm = req.dsm.materialise(outdir / INPUTS)
    dtm = None if req.dtm is None else req.dtm.materialise(outdir / INPUTS)
    model = time_model_for(req.planner, req.mission)
    if all(t is not None for t in flown):
        tracks = local_tracks([t for t in flown if t is not None])
    else:
        files = [s.file for s in scheduled]
        tracks = flown_tracks(files, dsm, dtm, model, req.vehicle.radius_m)
    starts, holds, left = deconflict(
        tracks,
        [s.vehicle for s in scheduled],
        [float(d["flight_time_s"]) for d in flat],
        CAMPAIGN_TURNAROUND_S,
    )
    for d, start, hold in zip(flat, starts, holds, strict=True):
        d["start_s"] = start
        d["hold_s"] = hold
    return [(str(scheduled[i].file), str(scheduled[j].file), t) for i, j, t in left]


def _geometry(result: CampaignResult, bid: int) -> dict[str, Any]:
    from shapely.geometry import mapping

    return dict(mapping(result.frame.to_lonlat(result.blocks[bid].polygon_m)))


def _page(result: CampaignResult, out: Path, written: list[tuple[str, Path]]) -> None:
    """The map page over every written mission, the blocks drawn by status."""
    from scoutgcs.mappage.page import Area, page_for_missions, write_page
    from scoutgcs.mission.formats import read_mission

    missions = [(label, read_mission(p)) for label, p in written]
    by_status: dict[str, list[Any]] = {}
    for b in result.blocks:
        r = result.results.get(b.block_id)
        status = "planned" if r is not None and r.status == "ok" else "failed"
        poly = result.frame.to_lonlat(b.polygon_m)
        rings = tuple(
            tuple((float(lat), float(lon)) for lon, lat, *_ in ring.coords)
            for ring in (poly.exterior, *poly.interiors)
        )
        by_status.setdefault(status, []).append(rings)
    colors = {"planned": "#2e7d32", "failed": "#c62828"}
    areas = tuple(
        Area(f"blocks {s}", tuple(polys), colors[s]) for s, polys in sorted(by_status.items())
    )
    page = page_for_missions(
        f"campaign: {len(result.blocks)} blocks, {len(missions)} sorties", missions, areas=areas
    )
    write_page(out, page)
