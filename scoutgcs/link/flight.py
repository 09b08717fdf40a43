"""Start the stored mission and follow the vehicle to the end of it.

The vehicle reports progress with MISSION_ITEM_REACHED, MISSION_CURRENT (about 1 Hz, with the
mission state) and GLOBAL_POSITION_INT. Any one of them can be lost on a radio link, so the end of
the flight is recognised from either: the last item reached, or MISSION_CURRENT saying complete.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from scoutgcs.config import LINK_HEARTBEAT_INTERVAL_S, LinkSettings
from scoutgcs.errors import TransferFailed
from scoutgcs.link.client import Session, _session
from scoutgcs.link.connection import Connection
from scoutgcs.link.messages import CurrentSeq, GlobalPosition, ItemReached
from scoutgcs.link.transfer import StartMission, TransferStatus
from scoutgcs.mission.items import MissionItem

MISSION_STATE_COMPLETE = 5
"""MISSION_STATE_COMPLETE in MISSION_CURRENT.mission_state."""
MAV_MODE_FLAG_SAFETY_ARMED = 128
"""HEARTBEAT.base_mode bit set while the motors are armed."""
ARMED_STATE_WAIT_HEARTBEATS = 2.5
"""Heartbeat periods to wait for the vehicle's arming state before starting a mission."""


@dataclass
class FlightReport:
    """What the vehicle reported while it flew the mission."""

    reached: list[int] = field(default_factory=list)
    """Items reported reached, in order (duplicates removed)."""
    last_seq: int = -1
    finished: bool = False
    duration_s: float = 0.0
    positions: int = 0
    max_rel_alt_m: float = 0.0
    final_lat_deg: float | None = None
    final_lon_deg: float | None = None
    final_rel_alt_m: float | None = None


def vehicle_armed(conn: Connection | Session, settings: LinkSettings | None = None) -> bool | None:
    """The arming state in the vehicle's next heartbeat; None if no heartbeat came in time."""
    session = _session(conn, settings)
    link = session.conn
    seen: list[bool] = []

    def on_raw(raw: object, _mav: object) -> None:
        if getattr(raw, "get_type", lambda: "")() == "HEARTBEAT":
            seen.append(bool(int(getattr(raw, "base_mode", 0)) & MAV_MODE_FLAG_SAFETY_ARMED))

    link.listeners.append(on_raw)
    try:
        deadline_s = link.now_s() + ARMED_STATE_WAIT_HEARTBEATS * LINK_HEARTBEAT_INTERVAL_S
        while not seen and (left_s := deadline_s - link.now_s()) > 0:
            session._note(link.recv(left_s))
    finally:
        link.listeners.remove(on_raw)
    return seen[-1] if seen else None


def start_mission(conn: Connection | Session, settings: LinkSettings | None = None) -> None:
    """Send MISSION_START until the vehicle acknowledges it; :class:`TransferFailed` if refused.

    scoutgcs never arms a vehicle, and PX4 arms itself on MISSION_START, so a vehicle that is not
    armed is refused before anything is sent: the pilot arms it, then the mission is started.
    """
    session = _session(conn, settings)
    armed = vehicle_armed(session)
    if armed is None:
        raise TransferFailed(
            "start mission: no heartbeat from the vehicle, so its arming state is unknown; "
            "nothing was sent"
        )
    if not armed:
        raise TransferFailed(
            "start mission: the vehicle is disarmed. scoutgcs never arms a vehicle: arm it "
            "(RC switch or your ground station), then start the mission; nothing was sent"
        )
    machine = session.run(StartMission(session.settings, session.rtt))
    if machine.status is not TransferStatus.SUCCEEDED:
        raise TransferFailed(str(machine.diagnosis))


def watch_mission(
    conn: Connection | Session,
    items: Sequence[MissionItem],
    *,
    timeout_s: float,
    progress: Callable[[str, int, int], None] | None = None,
) -> FlightReport:
    """Follow the flight of ``items`` until its last item or ``timeout_s``; return what was seen.

    Raises :class:`TransferFailed` naming the last item reached if the flight does not end in time.
    """
    session = _session(conn, None)
    link = session.conn
    last = len(items) - 1
    report = FlightReport()
    started_s = link.now_s()
    deadline_s = started_s + timeout_s
    while link.now_s() < deadline_s:
        msg = link.recv(deadline_s - link.now_s())
        if isinstance(msg, ItemReached):
            if msg.seq not in report.reached:
                report.reached.append(msg.seq)
            report.last_seq = max(report.last_seq, msg.seq)
        elif isinstance(msg, CurrentSeq):
            report.last_seq = max(report.last_seq, msg.seq - 1)
            if msg.mission_state == MISSION_STATE_COMPLETE and msg.seq >= last:
                report.last_seq = last
        elif isinstance(msg, GlobalPosition):
            report.positions += 1
            report.final_lat_deg = msg.lat_e7 / 1e7
            report.final_lon_deg = msg.lon_e7 / 1e7
            report.final_rel_alt_m = msg.rel_alt_m
            report.max_rel_alt_m = max(report.max_rel_alt_m, msg.rel_alt_m)
        else:
            continue
        if progress is not None:
            progress("flight", max(report.last_seq, 0), last)
        if report.last_seq >= last:
            report.finished = True
            break
    report.duration_s = link.now_s() - started_s
    if not report.finished:
        raise TransferFailed(
            f"flight: the mission did not end within {timeout_s:g} s; last item reached "
            f"{report.last_seq} of {last}"
        )
    return report
