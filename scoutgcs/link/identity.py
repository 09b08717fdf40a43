"""Which vehicle is this? Proof that a link speaks to one autopilot, and that fleet entries differ.

A MAVLink system id is a setting, not an identity: two simulators or two factory-fresh autopilots
both say sysid 1 compid 1, and one vehicle reached through two addresses says the same id twice.
Three kinds of evidence are used, all sans-IO (fed by :mod:`scoutgcs.link.connection`):

- **Packet sequence numbers.** Every MAVLink sender counts its packets (0..255, one counter per
  component). Loss only skips ahead; two senders behind one id interleave two counters, so the
  sequence keeps jumping backwards. :class:`TwinWatch` counts those rewinds.
- **Heartbeat contents.** One autopilot does not change its MAV_TYPE or MAV_AUTOPILOT.
- **AUTOPILOT_VERSION's uid** (a hardware serial, when the stack sends one) and the endpoint's
  resolved address: :func:`same_vehicle` says when two fleet entries are one vehicle.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from scoutgcs.config import LINK_REORDER_TOLERANCE, LINK_TWIN_REWINDS

RECENT_PACKETS = 256
"""Packets remembered per id, so that a copy arriving late by another path is not a rewind."""

SEQ_MODULO = 256

Key = tuple[int, int]
"""(sysid, compid)."""


@dataclass
class _Stream:
    last_seq: int
    rewinds: int = 0
    packets: int = 1
    recent: deque[object] = field(default_factory=lambda: deque(maxlen=RECENT_PACKETS))


class TwinWatch:
    """Counts sequence rewinds per (sysid, compid); :meth:`see` says when a key has shown more
    than one sender. A duplicated packet (same number, or a copy seen before: two routes to one
    vehicle) and small reordering are not rewinds."""

    def __init__(
        self, rewinds: int = LINK_TWIN_REWINDS, reorder_tolerance: int = LINK_REORDER_TOLERANCE
    ) -> None:
        self._limit = rewinds
        self._tolerance = reorder_tolerance
        self._streams: dict[Key, _Stream] = {}

    def see(self, key: Key, seq: int, fingerprint: object = None) -> bool:
        """Record packet ``seq`` from ``key``; True once ``key`` has rewound too often.

        ``fingerprint`` (e.g. the packet's checksum) identifies a copy of a packet already seen:
        it arrived again by a slower route and says nothing about who sent it."""
        stream = self._streams.get(key)
        mark = (seq % SEQ_MODULO, fingerprint)
        if stream is None:
            self._streams[key] = _Stream(seq % SEQ_MODULO)
            self._streams[key].recent.append(mark)
            return False
        if fingerprint is not None and mark in stream.recent:
            return False
        stream.recent.append(mark)
        step = (seq - stream.last_seq) % SEQ_MODULO
        stream.packets += 1
        if step != 0:
            stream.last_seq = seq % SEQ_MODULO
        if SEQ_MODULO // 2 < step <= SEQ_MODULO - self._tolerance:
            stream.rewinds += 1
        return stream.rewinds >= self._limit

    def evidence(self, key: Key) -> str:
        """The rewinds seen from ``key``, for the refusal."""
        stream = self._streams.get(key)
        if stream is None:
            return "no packets"
        return (
            f"its MAVLink packet sequence jumped backwards {stream.rewinds} times in "
            f"{stream.packets} packets, as two senders' counters do when they interleave"
        )


def twins_refusal(where: str, key: Key, evidence: str) -> str:
    """The one-line refusal when several autopilots answer as one id."""
    return (
        f"connection {where}: more than one system answers as sysid {key[0]} compid {key[1]} "
        f"({evidence}): an upload could land on either, and a readback could come from the "
        "other; give each autopilot its own system id (ArduPilot SYSID_THISMAV, PX4 MAV_SYS_ID)"
    )


@dataclass(frozen=True)
class VehicleIdentity:
    """What tells one vehicle from another: its ids, its hardware uid (0 when it sends none) and
    the address its link resolves to."""

    sysid: int
    compid: int
    uid: int
    address: str
    """The endpoint as resolved (``udpout:127.0.0.1:14550``): equal for two spellings of one."""

    def describe(self) -> str:
        uid = f", uid {self.uid:#x}" if self.uid else ""
        return f"sysid {self.sysid} compid {self.compid}{uid} at {self.address}"


def same_vehicle(a: VehicleIdentity, b: VehicleIdentity) -> str | None:
    """Why ``a`` and ``b`` are one vehicle (None when nothing shows that they are).

    The same hardware uid is one vehicle whatever the links; without a uid, the same ids at the
    same resolved address are. The same ids at different addresses (two simulators, each sysid
    1) are taken as different vehicles: nothing on the wire can tell them apart.
    """
    if a.uid and a.uid == b.uid:
        return f"both report AUTOPILOT_VERSION uid {a.uid:#x}"
    if (a.sysid, a.compid) == (b.sysid, b.compid) and a.address == b.address:
        return f"both are sysid {a.sysid} compid {a.compid} at {a.address}"
    return None
