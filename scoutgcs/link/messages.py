"""The mission-protocol messages the transfer machines speak, as plain values.

The state machines in :mod:`scoutgcs.link.transfer` consume and produce these, never pymavlink
objects, so they run (and are tested) without a socket or a MAVLink library. Only
:mod:`scoutgcs.link.connection` translates them to and from wire bytes. Addresses are absent on
purpose: the connection fills in the target and drops other systems' traffic.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from scoutgcs.mission.items import MissionItem


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT, the ``type`` of a MISSION_ACK (protocol.md A6)."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


def result_name(value: int) -> str:
    """``MAV_MISSION_NO_SPACE`` for 4; unknown values keep their number."""
    try:
        return f"MAV_MISSION_{MissionResult(value).name}"
    except ValueError:
        return f"MAV_MISSION_RESULT {value}"


class CommandResult(IntEnum):
    """MAV_RESULT, the ``result`` of a COMMAND_ACK (the values set-current needs)."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


MAV_CMD_DO_SET_MISSION_CURRENT = 224
MAV_CMD_MISSION_START = 300
MAV_CMD_REQUEST_MESSAGE = 512
MSG_ID_HOME_POSITION = 242


@dataclass(frozen=True)
class Count:
    """MISSION_COUNT (44)."""

    count: int
    mission_type: int


@dataclass(frozen=True)
class Request:
    """MISSION_REQUEST_INT (51), or the deprecated MISSION_REQUEST (40) if not ``int_form``."""

    seq: int
    mission_type: int
    int_form: bool = True


@dataclass(frozen=True)
class Item:
    """MISSION_ITEM_INT (73); the mission_type travels inside the item."""

    item: MissionItem


@dataclass(frozen=True)
class FloatItem:
    """MISSION_ITEM (39), the deprecated float form: x/y in float32 degrees lose up to 1.7 m, so
    nothing it carries can verify a degE7 position. Only its address is kept."""

    seq: int
    mission_type: int


@dataclass(frozen=True)
class Ack:
    """MISSION_ACK (47)."""

    result: int
    mission_type: int


@dataclass(frozen=True)
class RequestList:
    """MISSION_REQUEST_LIST (43): starts a download."""

    mission_type: int


@dataclass(frozen=True)
class ClearAll:
    """MISSION_CLEAR_ALL (45)."""

    mission_type: int


@dataclass(frozen=True)
class SetCurrent:
    """MISSION_SET_CURRENT (41, deprecated but still the only form some builds handle)."""

    seq: int


@dataclass(frozen=True)
class CurrentSeq:
    """MISSION_CURRENT (42): the vehicle's active item, streamed at about 1 Hz."""

    seq: int
    mission_state: int = 0
    """MISSION_STATE (0 unknown, 1 no mission, 2 not started, 3 active, 4 paused, 5 complete)."""
    total: int = 0
    """Mission items the vehicle holds (a MAVLink 2 extension: 0 from firmware without it)."""


@dataclass(frozen=True)
class ForeignTransfer:
    """A mission-protocol message between the vehicle and some other ground station.

    Seen on shared links (routers, broadcast UDP): the vehicle answering someone else, or another
    station's COUNT, item or request addressed to the vehicle. Our transfer cannot be trusted then.
    """

    description: str


@dataclass(frozen=True)
class ItemReached:
    """MISSION_ITEM_REACHED (46): the vehicle has reached item ``seq``."""

    seq: int


@dataclass(frozen=True)
class GlobalPosition:
    """GLOBAL_POSITION_INT (33): where the vehicle is (degE7, metres above home)."""

    lat_e7: int
    lon_e7: int
    rel_alt_m: float


@dataclass(frozen=True)
class HomePosition:
    """HOME_POSITION (242): the vehicle's home (degE7, metres AMSL)."""

    lat_e7: int
    lon_e7: int
    alt_amsl_m: float


@dataclass(frozen=True)
class CommandLong:
    """COMMAND_LONG (76) with the first parameter only (all set-current needs)."""

    command: int
    param1: float


@dataclass(frozen=True)
class CommandAck:
    """COMMAND_ACK (77)."""

    command: int
    result: int


Message = (
    Count
    | Request
    | Item
    | FloatItem
    | Ack
    | RequestList
    | ClearAll
    | SetCurrent
    | CurrentSeq
    | CommandLong
    | CommandAck
    | ItemReached
    | GlobalPosition
    | ForeignTransfer
    | HomePosition
)


def describe(msg: Message) -> str:
    """A short, human description for diagnoses (``MISSION_ACK MAV_MISSION_NO_SPACE``)."""
    if isinstance(msg, Count):
        return f"MISSION_COUNT {msg.count} (type {msg.mission_type})"
    if isinstance(msg, Request):
        name = "MISSION_REQUEST_INT" if msg.int_form else "MISSION_REQUEST"
        return f"{name} seq {msg.seq} (type {msg.mission_type})"
    if isinstance(msg, Item):
        return f"MISSION_ITEM_INT seq {msg.item.seq} (type {msg.item.mission_type})"
    if isinstance(msg, FloatItem):
        return f"MISSION_ITEM (float) seq {msg.seq} (type {msg.mission_type})"
    if isinstance(msg, Ack):
        return f"MISSION_ACK {result_name(msg.result)} (type {msg.mission_type})"
    if isinstance(msg, RequestList):
        return f"MISSION_REQUEST_LIST (type {msg.mission_type})"
    if isinstance(msg, ClearAll):
        return f"MISSION_CLEAR_ALL (type {msg.mission_type})"
    if isinstance(msg, SetCurrent):
        return f"MISSION_SET_CURRENT seq {msg.seq}"
    if isinstance(msg, CurrentSeq):
        return f"MISSION_CURRENT seq {msg.seq}"
    if isinstance(msg, CommandLong):
        return f"COMMAND_LONG {msg.command} p1={msg.param1:g}"
    if isinstance(msg, ItemReached):
        return f"MISSION_ITEM_REACHED seq {msg.seq}"
    if isinstance(msg, ForeignTransfer):
        return msg.description
    if isinstance(msg, GlobalPosition):
        return f"GLOBAL_POSITION_INT {msg.lat_e7 / 1e7:.7f}, {msg.lon_e7 / 1e7:.7f}"
    if isinstance(msg, HomePosition):
        return f"HOME_POSITION {msg.lat_e7 / 1e7:.7f}, {msg.lon_e7 / 1e7:.7f}"
    return f"COMMAND_ACK {msg.command} result {msg.result}"
