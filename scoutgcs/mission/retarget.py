"""Retargeting a mission between ArduPilot's and PX4's conventions, saying what changed.

The two stacks read the same MISSION_ITEM_INT list differently (protocol.md A9, A10): ArduPilot
keeps its home in seq 0 (the uploader puts a placeholder there and DO_JUMP targets count it),
rejects NaN parameters on many builds, and flies terrain frames; PX4 has no home item, takes NaN
yaw as "unset" (0 would mean north) and refuses terrain frames. :func:`retarget` converts one
into the other and returns a note per change, so nothing is altered silently.
"""

from __future__ import annotations

import math
from dataclasses import replace

from scoutgcs.errors import MissionFormatError
from scoutgcs.mission.items import (
    ABSOLUTE_FRAMES,
    TERRAIN_FRAMES,
    Autopilot,
    MavCmd,
    MavFrame,
    Mission,
    MissionItem,
    deg2e7,
    e72deg,
    looks_like_home,
    with_one_current,
)

YAW_COMMANDS = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND})
"""Commands whose param4 is a yaw that PX4 flies and ArduPilot ignores (protocol D)."""

HomeDegM = tuple[float, float, float]
"""(lat_deg, lon_deg, alt_amsl_m)."""


def has_home_placeholder(mission: Mission) -> bool:
    """Whether ``mission.items[0]`` is ArduPilot's home slot (only ArduPilot missions have one)."""
    return (
        mission.autopilot == Autopilot.ARDUPILOT
        and bool(mission.items)
        and looks_like_home(mission.items[0])
    )


def _shift_jumps(items: list[MissionItem], offset: int) -> int:
    shifted = 0
    for index, item in enumerate(items):
        if item.command == MavCmd.DO_JUMP and math.isfinite(item.param1):
            target = int(item.param1) + offset
            if target < 0:
                raise MissionFormatError(
                    f"mission item {item.seq}: DO_JUMP to seq {int(item.param1)} is the home slot "
                    "and has no counterpart without one"
                )
            items[index] = replace(item, param1=float(target))
            shifted += 1
    return shifted


def _renumber(items: list[MissionItem]) -> tuple[MissionItem, ...]:
    """Contiguous seq from 0, and the current flag on the first item (what the stacks expect)."""
    return tuple(replace(item, seq=i, current=int(i == 0)) for i, item in enumerate(items))


def _drop_placeholder(mission: Mission, target: Autopilot, notes: list[str]) -> Mission:
    """ArduPilot -> PX4/generic: seq 0 becomes the planned home, DO_JUMP targets move down."""
    items = list(mission.items)
    home = mission._home()
    if items:
        seq0 = items.pop(0)
        if not looks_like_home(seq0):
            raise MissionFormatError(
                f"mission item 0 (command {seq0.command}): an ArduPilot mission starts with its "
                "home placeholder (NAV_WAYPOINT in an absolute frame)"
            )
        home = (seq0.lat_deg, seq0.lon_deg, seq0.z)
        notes.append("dropped ArduPilot's home placeholder (seq 0); it is the planned home")
    if _shift_jumps(items, -1):
        notes.append("DO_JUMP targets moved down by one (no home slot)")
    if target == Autopilot.PX4:
        unset = 0
        for index, item in enumerate(items):
            if item.command in YAW_COMMANDS and item.param4 == 0.0:
                items[index] = replace(item, param4=math.nan)
                unset += 1
        if unset:
            notes.append(
                f"{unset} yaw values 0 (ArduPilot: ignored) sent as NaN (PX4: unset; 0 is north)"
            )
    return replace(
        mission,
        items=_renumber(items),
        home_lat_deg=home[0],
        home_lon_deg=home[1],
        home_alt_amsl_m=home[2],
        autopilot=target,
    )


def _first_located(mission: Mission) -> HomeDegM | None:
    for item in mission.items:
        if item.located:
            alt_m = item.z if item.frame in ABSOLUTE_FRAMES else 0.0
            return (item.lat_deg, item.lon_deg, alt_m)
    return None


def planned_home(
    mission: Mission, vehicle_home: HomeDegM | None, notes: list[str]
) -> HomeDegM | None:
    """The mission's home, else the vehicle's HOME_POSITION, else the first positioned item;
    ``notes`` says which was used when it was not the mission's own."""
    if mission.has_home:
        return mission._home()
    if vehicle_home is not None:
        lat, lon, alt = vehicle_home
        notes.append(
            f"home: the vehicle's HOME_POSITION ({lat:.7f}, {lon:.7f}, {alt:g} m AMSL), as "
            "the mission names none"
        )
        return vehicle_home
    first = _first_located(mission)
    if first is not None:
        notes.append(
            f"home: the first positioned item ({first[0]:.7f}, {first[1]:.7f}), as the "
            "mission names none and no HOME_POSITION is known"
        )
    return first


def _add_placeholder(mission: Mission, vehicle_home: HomeDegM | None, notes: list[str]) -> Mission:
    """PX4/generic -> ArduPilot: a home placeholder in front, DO_JUMP targets up, NaN -> 0."""
    home = planned_home(mission, vehicle_home, notes)
    items = list(mission.items)
    if items:
        if home is None:
            raise MissionFormatError(
                "mission: ArduPilot needs a home placeholder at seq 0, but the file has no home, "
                "no positioned item, and the vehicle sent no HOME_POSITION"
            )
        placeholder = MissionItem(
            seq=0,
            frame=MavFrame.GLOBAL,
            command=MavCmd.NAV_WAYPOINT,
            current=1,
            x=deg2e7(home[0]),
            y=deg2e7(home[1]),
            z=home[2],
        )
        if _shift_jumps(items, 1):
            notes.append("DO_JUMP targets moved up by one (ArduPilot's home slot)")
        nan_params = 0
        for index, item in enumerate(items):
            if any(math.isnan(p) for p in item.params):
                nan_params += sum(math.isnan(p) for p in item.params)
                p1, p2, p3, p4 = (0.0 if math.isnan(p) else p for p in item.params)
                items[index] = replace(item, param1=p1, param2=p2, param3=p3, param4=p4)
        if nan_params:
            notes.append(f"{nan_params} NaN parameters sent as 0 (ArduPilot refuses NaN)")
        notes.append("added ArduPilot's home placeholder at seq 0; the items follow from seq 1")
        items.insert(0, placeholder)
    lat, lon, alt = home if home is not None else (math.nan, math.nan, math.nan)
    return replace(
        mission,
        items=_renumber(items),
        home_lat_deg=e72deg(deg2e7(lat)) if math.isfinite(lat) else lat,
        home_lon_deg=e72deg(deg2e7(lon)) if math.isfinite(lon) else lon,
        home_alt_amsl_m=alt,
        autopilot=Autopilot.ARDUPILOT,
    )


def _check_frames(mission: Mission, target: Autopilot) -> None:
    if target != Autopilot.PX4:
        return
    for item in mission.items:
        if item.frame in TERRAIN_FRAMES:
            raise MissionFormatError(
                f"mission item {item.seq}: terrain frame {item.frame} (altitude above terrain) is "
                "refused by PX4; convert it to a relative or AMSL altitude in a planner first"
            )


def retarget(
    mission: Mission, target: Autopilot, *, vehicle_home: HomeDegM | None = None
) -> tuple[Mission, list[str]]:
    """``mission`` in ``target``'s conventions, and a note for each thing changed.

    ``vehicle_home`` (the vehicle's HOME_POSITION) stands in for a missing planned home when an
    ArduPilot placeholder must be made. Refuses (:class:`MissionFormatError`) what the target
    cannot fly: terrain frames on PX4, a DO_JUMP to ArduPilot's home slot.
    """
    target = Autopilot(target)
    notes: list[str] = []
    out = mission
    if target != mission.autopilot:
        if mission.autopilot == Autopilot.ARDUPILOT:
            out = _drop_placeholder(mission, target, notes)
        elif target == Autopilot.ARDUPILOT:
            out = _add_placeholder(mission, vehicle_home, notes)
        else:
            out = replace(mission, autopilot=target)
    _check_frames(out, target)
    items, note = with_one_current(out.items)
    if note and out is mission:
        notes.append(f"mission: {note}")
        out = replace(out, items=items)
    return out, notes


__all__ = ["HomeDegM", "has_home_placeholder", "planned_home", "retarget"]
