"""Upload and verify one mission per vehicle, all at once, and say how each vehicle fared.

Each vehicle gets its own connection and its own thread running the ordinary upload (with the
readback check), so a slow or lossy link holds up only its own vehicle. Progress is one line per
vehicle; the result is one :class:`VehicleResult` per vehicle, failures diagnosed, never raised
from a worker thread. A fleet file is TOML::

    [[vehicle]]
    file = "survey-v1.plan"
    connect = "udpout:127.0.0.1:14550"
    # sysid = 1   (optional, when several vehicles share one link)
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.errors import ConfigError, ScoutError

FleetProgress = Callable[[int, str, int, int], None]
"""(vehicle index, stage, done, total)."""


@dataclass(frozen=True)
class VehicleJob:
    file: str
    connect: str
    sysid: int | None = None


@dataclass
class VehicleResult:
    job: VehicleJob
    ok: bool = False
    items: int = 0
    duration_s: float = 0.0
    error: str = ""
    report: dict[str, Any] = field(default_factory=dict)

    def line(self, index: int) -> str:
        name = f"vehicle {index + 1} ({self.job.file} -> {self.job.connect})"
        if self.ok:
            return f"{name}: uploaded {self.items} items in {self.duration_s:.2f} s: verified"
        return f"{name}: FAILED after {self.duration_s:.2f} s: {self.error}"


def read_fleet_file(path: str | Path) -> list[VehicleJob]:
    """The ``[[vehicle]]`` tables of a fleet TOML file; files are relative to it."""
    from scoutgcs.inputs import loads_toml, read_text_file

    p = Path(path)
    data = loads_toml(read_text_file(p, error=ConfigError, what="fleet"), error=ConfigError)
    tables = data.get("vehicle")
    if not isinstance(tables, list) or not tables:
        raise ConfigError(f"fleet file {p}: expected one [[vehicle]] table per vehicle")
    jobs = []
    for i, t in enumerate(tables):
        if not isinstance(t, dict) or not isinstance(t.get("file"), str):
            raise ConfigError(f'fleet file {p}: vehicle {i + 1} needs file = "MISSION"')
        if not isinstance(t.get("connect"), str):
            raise ConfigError(f'fleet file {p}: vehicle {i + 1} needs connect = "URL"')
        sysid = t.get("sysid")
        if sysid is not None and (isinstance(sysid, bool) or not isinstance(sysid, int)):
            raise ConfigError(f"fleet file {p}: vehicle {i + 1} sysid must be an integer")
        file = t["file"] if Path(t["file"]).is_absolute() else str(p.parent / t["file"])
        jobs.append(VehicleJob(file, t["connect"], sysid))
    return jobs


def pair_jobs(files: Sequence[str], urls: Sequence[str]) -> list[VehicleJob]:
    """FILE i goes to --connect i."""
    if len(files) != len(urls):
        raise ConfigError(
            f"upload: {len(files)} files and {len(urls)} --connect URLs; give one URL per file"
        )
    return [VehicleJob(f, u) for f, u in zip(files, urls, strict=True)]


def _one(
    index: int,
    job: VehicleJob,
    mission_types: Sequence[int],
    timeout_s: float,
    progress: FleetProgress | None,
) -> VehicleResult:
    from scoutgcs.link.client import upload
    from scoutgcs.link.connection import connect
    from scoutgcs.mission.formats import format_for, qgc_wpl, read_mission
    from scoutgcs.mission.items import Autopilot

    result = VehicleResult(job)
    started = time.perf_counter()
    try:
        names_itself = format_for(job.file).SUFFIXES != qgc_wpl.SUFFIXES
        mission = read_mission(job.file) if names_itself else None
        with connect(job.connect, sysid=job.sysid, timeout_s=timeout_s) as conn:
            if mission is None:
                vehicle = conn.vehicle.autopilot if conn.vehicle else Autopilot.GENERIC
                stack = Autopilot.PX4 if vehicle == Autopilot.PX4 else Autopilot.ARDUPILOT
                mission = read_mission(job.file, autopilot=stack)

            def report(stage: str, done: int, total: int) -> None:
                if progress is not None:
                    progress(index, stage, done, total)

            up = upload(conn, mission, mission_types, verify=True, progress=report)
        result.ok = all(r.verified or r.cleared for r in up.lists)
        result.items = up.items
        result.report = up.to_json()
        if not result.ok:
            result.error = "accepted but not verified"
    except ScoutError as exc:
        result.error = str(exc)
    result.duration_s = time.perf_counter() - started
    return result


def upload_fleet(
    jobs: Sequence[VehicleJob],
    mission_types: Sequence[int],
    *,
    timeout_s: float,
    progress: FleetProgress | None = None,
) -> list[VehicleResult]:
    """Upload every job's file to its vehicle in parallel; one result per job, in order."""
    results: list[VehicleResult | None] = [None] * len(jobs)

    def work(i: int) -> None:
        results[i] = _one(i, jobs[i], mission_types, timeout_s, progress)

    threads = [threading.Thread(target=work, args=(i,), daemon=True) for i in range(len(jobs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return [
        r if r is not None else VehicleResult(jobs[i], error="no result")
        for i, r in enumerate(results)
    ]
