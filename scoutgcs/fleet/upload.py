"""Upload and verify one mission per vehicle, all at once, and say how each vehicle fared.

Each vehicle gets its own connection and runs the ordinary upload (with the readback check) in a
bounded pool of threads, so a slow, lossy or dead link holds up only its own vehicle. Entries
that turn out to be one vehicle (the same address spelled twice, the same hardware uid) are
refused before anything is uploaded. Progress is one line per
vehicle; the result is one :class:`VehicleResult` per vehicle, failures diagnosed, never raised
from a worker thread. A fleet file is TOML::

    [[vehicle]]
    file = "survey-v1.plan"
    connect = "udpout:127.0.0.1:14550"
    # sysid = 1   (optional, when several vehicles share one link)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scoutgcs.config import FLEET_MAX_PARALLEL, FLEET_MAX_VEHICLES
from scoutgcs.errors import ConfigError, ScoutError
from scoutgcs.link.identity import VehicleIdentity, same_vehicle

FleetProgress = Callable[[int, str, int, int], None]
"""(vehicle index, stage, done, total)."""
FleetWaiting = Callable[[int, float, float], None]
"""(vehicle index, seconds waited for its heartbeat, the limit)."""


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


@dataclass
class _Member:
    """One fleet entry between connecting and uploading."""

    index: int
    job: VehicleJob
    result: VehicleResult
    started_s: float
    conn: Any = None
    mission: Any = None
    identity: VehicleIdentity | None = None
    connect_s: float = 0.0


def _open(
    index: int,
    job: VehicleJob,
    heartbeat_s: float,
    on_wait: FleetWaiting | None,
) -> _Member:
    """Read the file, connect (waiting for a heartbeat as a single upload does) and learn who
    answers; a failure is this member's result, never raised."""
    from scoutgcs.link.connection import connect
    from scoutgcs.mission.formats import format_for, qgc_wpl, read_mission
    from scoutgcs.mission.items import Autopilot

    member = _Member(index, job, VehicleResult(job), time.monotonic())

    def waiting(elapsed_s: float, limit_s: float) -> None:
        if on_wait is not None:
            on_wait(index, elapsed_s, limit_s)

    try:
        names_itself = format_for(job.file).SUFFIXES != qgc_wpl.SUFFIXES
        mission = read_mission(job.file) if names_itself else None
        member.conn = connect(job.connect, sysid=job.sysid, timeout_s=heartbeat_s, on_wait=waiting)
        if mission is None:
            vehicle = member.conn.vehicle.autopilot if member.conn.vehicle else Autopilot.GENERIC
            stack = Autopilot.PX4 if vehicle == Autopilot.PX4 else Autopilot.ARDUPILOT
            mission = read_mission(job.file, autopilot=stack)
        member.mission = mission
        member.connect_s = time.monotonic() - member.started_s
        member.identity = member.conn.identity()  # not charged to --timeout: fleets only
    except ScoutError as exc:
        member.result.error = str(exc)
        _close(member)
    if not member.connect_s:
        member.connect_s = time.monotonic() - member.started_s
    return member


def _close(member: _Member) -> None:
    if member.conn is not None:
        member.conn.close()
        member.conn = None


def _upload_member(
    member: _Member,
    mission_types: Sequence[int],
    timeout_s: float,
    progress: FleetProgress | None,
) -> VehicleResult:
    """Upload and verify; ``timeout_s`` bounds this vehicle's own connect and transfers (the
    wait for slower members' heartbeats is not charged to it)."""
    from scoutgcs.link.client import Session, upload

    result = member.result
    waited_s = time.monotonic() - member.started_s - member.connect_s
    if member.conn is not None:
        deadline_s = member.started_s + waited_s + timeout_s

        def report(stage: str, done: int, total: int) -> None:
            if progress is not None:
                progress(member.index, stage, done, total)

        try:
            session = Session(member.conn, deadline_s=deadline_s, timeout_s=timeout_s)
            up = upload(session, member.mission, mission_types, verify=True, progress=report)
            result.ok = all(r.verified for r in up.lists)
            result.items = up.items
            result.report = up.to_json()
            if not result.ok:
                result.error = "accepted but not verified"
        except ScoutError as exc:
            result.error = str(exc)
        finally:
            _close(member)
    result.duration_s = time.monotonic() - member.started_s - waited_s
    return result


def refuse_same_endpoint(jobs: Sequence[VehicleJob]) -> None:
    """Two entries that reach one address for the same system are one vehicle: refused before
    any link is opened (``udpout:localhost:P`` is ``udpout:127.0.0.1:P``)."""
    from scoutgcs.errors import ConnectionFailed
    from scoutgcs.link.connection import parse_url, resolved

    seen: dict[tuple[str, int | None], int] = {}
    for index, job in enumerate(jobs):
        try:
            address = resolved(parse_url(job.connect))
        except ConnectionFailed:
            continue  # that entry fails on its own, with the URL's diagnosis
        first = seen.setdefault((address, job.sysid), index)
        if first != index:
            raise ConfigError(
                f"fleet: vehicle {first + 1} ({jobs[first].connect}) and vehicle {index + 1} "
                f"({job.connect}) are the same endpoint ({address}): one vehicle cannot hold "
                "two missions; give each vehicle its own connection (or its own sysid on a "
                "shared link)"
            )


def _refuse_same_vehicle(members: Sequence[_Member]) -> None:
    """Entries whose vehicles proved to be one (same uid, or same ids at one address)."""
    known = [m for m in members if m.identity is not None]
    for k, a in enumerate(known):
        for b in known[k + 1 :]:
            assert a.identity is not None and b.identity is not None
            why = same_vehicle(a.identity, b.identity)
            if why is not None:
                raise ConfigError(
                    f"fleet: vehicle {a.index + 1} ({a.job.connect}) and vehicle {b.index + 1} "
                    f"({b.job.connect}) are one vehicle ({why}): it can hold only one mission; "
                    "remove one entry or fix its connection"
                )


def upload_fleet(
    jobs: Sequence[VehicleJob],
    mission_types: Sequence[int],
    *,
    timeout_s: float,
    progress: FleetProgress | None = None,
    on_wait: FleetWaiting | None = None,
) -> list[VehicleResult]:
    """Upload every job's file to its vehicle in parallel; one result per job, in order.

    At most ``FLEET_MAX_PARALLEL`` vehicles are connected or uploaded at once, and a fleet over
    ``FLEET_MAX_VEHICLES`` is refused. Each member waits for its heartbeat as a single upload
    does (``heartbeat_timeout_s``, reported through ``on_wait``), so a switched-off vehicle fails
    alone within it. Entries that are one vehicle are refused (:class:`ConfigError`) before
    anything is uploaded. ``timeout_s`` bounds each vehicle's own part, as it bounds a single
    upload.
    """
    from scoutgcs.config import LinkSettings

    if len(jobs) > FLEET_MAX_VEHICLES:
        raise ConfigError(
            f"fleet: {len(jobs)} vehicles, at most {FLEET_MAX_VEHICLES} per upload; split the "
            "fleet into several uploads"
        )
    refuse_same_endpoint(jobs)
    heartbeat_s = min(timeout_s, LinkSettings().heartbeat_timeout_s)
    workers = max(1, min(FLEET_MAX_PARALLEL, len(jobs)))
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="fleet") as pool:
        members = list(
            pool.map(lambda i: _open(i, jobs[i], heartbeat_s, on_wait), range(len(jobs)))
        )
        try:
            _refuse_same_vehicle(members)
        except ConfigError:
            for member in members:
                _close(member)
            raise
        return list(
            pool.map(
                lambda m: _upload_member(m, mission_types, timeout_s, progress),
                members,
            )
        )
