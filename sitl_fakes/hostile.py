"""A hostile vehicle: a MAVLink peer that misbehaves on purpose, one :class:`Scenario` at a time.

The fake autopilot (:mod:`sitl_fakes.autopilot`) models what real stacks do; this double models
what goes wrong in the field and in attacks: a premature ACCEPT, counts that do not match,
altered fields in storage, several autopilots or a flood of heartbeats, another ground station
talking to the same vehicle, a vehicle that answers one request every 0.9 s, silence, the wrong
signing key, a busy PX4. A ground station must either verify exactly what the double stores or
fail with a diagnosis; a success against a dishonest scenario is a false success.

:class:`HostileCore` is sans-IO: it takes decoded MAVLink messages and the clock and returns
pymavlink messages to send, each with the (sysid, compid) it claims to come from.
:class:`HostileVehicle` runs a core on a real socket in a thread (``udpin:127.0.0.1:0``).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs.mission.items import Autopilot, Mission, MissionItem, MissionType
from sitl_fakes.endpoints import PeerKey, Transport, parse_endpoint

Flavor = Literal["ardupilot", "px4"]
Command = Literal["upload", "download", "clear", "fleet"]
HEARTBEAT_PERIOD_S = 1.0
CURRENT_PERIOD_S = 0.002
"""MISSION_CURRENT rate: fast, so that one always arrives during a readback."""
POLL_S = 0.005
PX4_REREQUEST_S = 0.25
AP_REREQUEST_S = 1.0
OTHER_GCS = (254, 190)
"""Where the double's 'other ground station' traffic is addressed from or to."""
SIGNING_EPOCH_UNIX_S = 1420070400
SIGNING_TICKS_PER_S = 100_000
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
DEGE7 = 1e7
TWIN_FIRST_SEQ = 100
"""Where the twin's packet counter starts (any sender's counter is its own)."""
R = mavlink


@dataclass(frozen=True)
class Scenario:
    """One misbehaviour. ``honest`` scenarios must end in success (and exactly what was sent
    stored); every other scenario must end in a diagnosed failure."""

    name: str
    what: str
    honest: bool = False
    command: Command = "upload"
    flavor: Flavor = "px4"
    items: int = 6
    timeout_s: float = 6.0
    cli_args: tuple[str, ...] = ()
    sysid: int = 1
    compid: int = 1
    vehicle_type: int = 2
    heartbeats: bool = True
    extra_heartbeats: tuple[tuple[int, int, int, int], ...] = ()
    """(sysid, compid, MAV_TYPE, MAV_AUTOPILOT) of further systems heartbeating on the link."""
    flood_per_s: float = 0.0
    """Heartbeats per second from random system ids..."""
    flood_autopilots: bool = False
    """...claiming to be autopilots (else ground stations)."""
    mute: bool = False
    """Heartbeats only: never answers the mission protocol."""
    deaf: bool = False
    """Heartbeats and streams MISSION_CURRENT but ignores every message (a twin's other half)."""
    signing_key: bytes | None = None
    """Sign everything with this key and drop whatever is not signed with it."""
    reply_sysid: int | None = None
    """Answer the mission protocol from another system id than the heartbeats."""
    request_interval_s: float = 0.0
    """Wait this long before each request (a slow or stalling vehicle)."""
    accept_after: int | None = None
    """ACCEPT the upload after this many items (premature ACK)."""
    never_ack: bool = False
    """Store every item but never send the final ACK."""
    ack_type_offset: int = 0
    """Add this to the mission_type of the final ACK."""
    nack: int | None = None
    """Answer item ``nack_seq`` with this MAV_MISSION_RESULT..."""
    nack_seq: int = 1
    nack_times: int = 1_000_000
    """...this many times (then behave)."""
    request_beyond: bool = False
    """Ask for seq == count once the last item is stored."""
    alter: tuple[str, float] | None = None
    """(field, delta) added to item ``alter_seq`` when stored: the vehicle holds other values."""
    alter_seq: int = 1
    normalise_ardupilot: bool = False
    """Store like ArduPilot Copter: whole-second hold time, acceptance radius/pass radius/yaw 0,
    autocontinue 1 (honest: a correct readback accepts it and reports it)."""
    download_count_offset: int = 0
    """COUNT on download = stored items + this."""
    download_drop_seq: int | None = None
    """Never answer requests for this seq on download."""
    other_gcs_requests: bool = False
    """During an upload, also request items from another ground station (addressed to it)."""
    other_gcs_count: bool = False
    """Relay another station's MISSION_COUNT to the vehicle onto the link (a shared router)."""
    changed_total_after_ack: int | None = None
    """After the ACK, MISSION_CURRENT reports this many items (another station replaced them)."""
    busy_refusals: int = 0
    """Refuse this many COUNTs with MAV_MISSION_ERROR + "IGN MISSION_COUNT: Busy" (PX4)."""
    busy_until_ack: bool = False
    """Stay busy after a download until the GCS's final ACK arrives (its first is dropped)."""
    reboot_at_seq: int | None = None
    """Go silent for ``reboot_s`` when this item arrives, forgetting the transfer."""
    reboot_s: float = 2.0
    duplicate_everything: bool = False
    """Send every message twice (a duplicating radio)."""
    request_float: bool = False
    """Ask with MISSION_REQUEST (40) even on PX4."""
    preload: int = 0
    """Items already on the vehicle (for download scenarios)."""
    preload_rally: int = 0
    """Rally points already on the vehicle."""
    upload_types: str = "mission"
    """--mission-type of an upload scenario (``all`` clears the lists the file leaves empty)."""
    clear_keeps: tuple[int, ...] = ()
    """ACK MISSION_CLEAR_ALL (or a count-0 upload) of these mission types, but keep the list."""
    twin: bool = False
    """A second autopilot answers as the same sysid/compid on the same link: it keeps its old
    mission (``preload`` items), heartbeats, streams MISSION_CURRENT, ignores uploads."""
    offset_e7: int = 0
    """Store every item's latitude and longitude this many degE7 off..."""
    offset_alt_m: float = 0.0
    """...and its altitude this many metres off (a vehicle rounding what it is sent)."""
    reply_float: bool = False
    """Answer download requests with the float MISSION_ITEM (39), not MISSION_ITEM_INT."""
    wrong_type_requests: bool = False
    """Request the items of an upload with mission_type + 1 (fence requests for a mission)."""
    wrong_type_count: bool = False
    """Answer REQUEST_LIST with the COUNT of the mission list whatever type was asked for."""
    uid: int = 0
    """Answer MAV_CMD_REQUEST_MESSAGE(AUTOPILOT_VERSION) with this hardware uid (0: no answer)."""
    terrain_request: tuple[int, int, int, int] | None = None
    """(lat_e7, lon_e7, spacing_m, mask) of a TERRAIN_REQUEST sent when an upload starts."""


@dataclass
class _Upload:
    count: int
    mission_type: int
    next_seq: int = 0
    buffer: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    request_due_s: float = 0.0


def _signing_now() -> int:
    return int((time.time() - SIGNING_EPOCH_UNIX_S) * SIGNING_TICKS_PER_S)


class HostileCore:
    """The scenario's vehicle, without sockets: ``receive(msg, now_s)`` and ``tick(now_s)`` return
    ``(message, (src_sysid, src_compid))`` pairs to put on the wire."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None = None) -> None:
        self.scenario = scenario
        self.rng = rng if rng is not None else np.random.default_rng(0)
        s = scenario
        self.stored: dict[int, list[MissionItem]] = {0: [], 1: [], 2: []}
        lat, lon, alt = DEFAULT_HOME
        self.home = MissionItem(0, 0, 16, x=round(lat * DEGE7), y=round(lon * DEGE7), z=alt)
        if s.flavor == "ardupilot":
            self.stored[0] = [self.home]
        for seq in range(s.preload):
            self.stored[0].append(
                MissionItem(
                    len(self.stored[0]), 6, 16, x=self.home.x + 100 * seq, y=self.home.y, z=30.0
                )
            )
        for seq in range(s.preload_rally):
            self.stored[2].append(
                MissionItem(seq, 3, 5100, x=self.home.x - 300 * seq, y=self.home.y, z=40.0,
                            mission_type=MissionType.RALLY)
            )  # fmt: skip
        self.upload: _Upload | None = None
        self.download_open: tuple[int, int] | None = None
        self.last_done: tuple[int, int] | None = None
        self.busy_left = s.busy_refusals
        self.nacks_left = s.nack_times
        self.accepted = 0
        self.ack_s: float | None = None
        self.silent_until_s = 0.0
        self.rebooted = False
        self.requests_to_others = 0
        self._next_heartbeat_s = 0.0
        self._next_current_s = 0.0
        self._next_flood_s = 0.0
        self._gcs: tuple[int, int] = (255, 190)
        self.received: list[str] = []

    # ------------------------------------------------------------------ helpers
    @property
    def _me(self) -> tuple[int, int]:
        s = self.scenario
        return (s.reply_sysid or s.sysid, s.compid)

    def _out(
        self, msg: Any, src: tuple[int, int] | None = None
    ) -> list[tuple[Any, tuple[int, int]]]:
        pair = (msg, src or self._me)
        return [pair, pair] if self.scenario.duplicate_everything else [pair]

    def _ack(self, result: int, mission_type: int) -> list[tuple[Any, tuple[int, int]]]:
        return self._out(mavlink.MAVLink_mission_ack_message(*self._gcs, result, mission_type))

    def _request(self, t: _Upload, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        t.last_request_s = now_s
        float_form = self.scenario.flavor == "ardupilot" or self.scenario.request_float
        cls = (
            mavlink.MAVLink_mission_request_message
            if float_form
            else (mavlink.MAVLink_mission_request_int_message)
        )
        asked_type = (
            (t.mission_type + 1) % 3 if self.scenario.wrong_type_requests else t.mission_type
        )
        out = self._out(cls(*self._gcs, t.next_seq, asked_type))
        if self.scenario.other_gcs_requests:
            self.requests_to_others += 1
            out += self._out(cls(*OTHER_GCS, t.next_seq, t.mission_type))
        return out

    def _schedule_request(self, t: _Upload, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        if self.scenario.request_interval_s > 0:
            t.request_due_s = now_s + self.scenario.request_interval_s
            return []
        return self._request(t, now_s)

    def _store(self, item: MissionItem) -> MissionItem:
        s = self.scenario
        if s.alter is not None and item.seq == s.alter_seq:
            name, delta = s.alter
            item = dataclasses.replace(
                item, **{name: type(getattr(item, name))(getattr(item, name) + delta)}
            )
        if s.offset_e7 or s.offset_alt_m:
            item = dataclasses.replace(
                item, x=item.x + s.offset_e7, y=item.y + s.offset_e7, z=item.z + s.offset_alt_m
            )
        if s.normalise_ardupilot and item.command == 16:
            item = dataclasses.replace(
                item, param1=float(int(item.param1)), param2=0.0, param3=0.0, param4=0.0,
                autocontinue=1,
            )  # fmt: skip
        return dataclasses.replace(item, current=0)

    # ------------------------------------------------------------------ inbound
    def receive(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        if now_s < self.silent_until_s or s.mute or s.deaf:
            return []
        mtype = msg.get_type()
        target = getattr(msg, "target_system", None)
        if target is not None and target not in (0, s.sysid):
            return []
        if mtype != "HEARTBEAT":
            self._gcs = (msg.get_srcSystem(), msg.get_srcComponent())
            self.received.append(mtype)
        handler = getattr(self, f"_on_{mtype.lower()}", None)
        return handler(msg, now_s) if handler is not None else []

    def _on_mission_count(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        mtype = int(msg.mission_type)
        if self.busy_left > 0 or self.download_open is not None:
            self.busy_left = max(0, self.busy_left - 1)
            text = mavlink.MAVLink_statustext_message(
                R.MAV_SEVERITY_CRITICAL, b"WPM: IGN MISSION_COUNT: Busy"
            )
            return self._out(text) + self._ack(R.MAV_MISSION_ERROR, mtype)
        t = self.upload
        if t is not None and t.next_seq == 0 and (t.count, t.mission_type) == (msg.count, mtype):
            return []  # a repeated COUNT: the request it is waiting for is already on its way
        self.upload = _Upload(int(msg.count), mtype, last_request_s=now_s)
        out: list[tuple[Any, tuple[int, int]]] = []
        if s.other_gcs_count:
            out += self._out(
                mavlink.MAVLink_mission_count_message(s.sysid, s.compid, 3, mtype), OTHER_GCS
            )
        if s.terrain_request is not None:
            out += self._out(mavlink.MAVLink_terrain_request_message(*s.terrain_request))
        if int(msg.count) == 0:
            if mtype not in s.clear_keeps:
                self.stored[mtype] = [self.home] if self._ap_mission(mtype) else []
            self.upload = None
            return out + self._ack(R.MAV_MISSION_ACCEPTED, mtype)
        return out + self._schedule_request(self.upload, now_s)

    def _ap_mission(self, mtype: int) -> bool:
        return self.scenario.flavor == "ardupilot" and mtype == MissionType.MISSION

    def _on_mission_item_int(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        t = self.upload
        seq = int(msg.seq)
        if t is None:
            if self.last_done == (int(msg.mission_type), seq + 1):  # our final ACK was lost
                if s.never_ack:
                    return []
                return self._ack(R.MAV_MISSION_ACCEPTED, int(msg.mission_type) + s.ack_type_offset)
            return self._ack(R.MAV_MISSION_ERROR, int(msg.mission_type))
        if seq != t.next_seq:
            if s.flavor == "ardupilot":
                return self._ack(R.MAV_MISSION_INVALID_SEQUENCE, t.mission_type)
            return self._schedule_request(t, now_s)
        if s.reboot_at_seq is not None and seq == s.reboot_at_seq and not self.rebooted:
            self.rebooted = True
            self.upload = None
            self.silent_until_s = now_s + s.reboot_s
            self._next_heartbeat_s = self.silent_until_s
            return []
        if s.nack is not None and seq == s.nack_seq and self.nacks_left > 0:
            self.nacks_left -= 1
            if s.nack != R.MAV_MISSION_INVALID_SEQUENCE:
                self.upload = None
            return self._ack(s.nack, t.mission_type)
        t.buffer.append(self._store(MissionItem.from_wire(msg)))
        t.next_seq += 1
        if s.accept_after is not None and t.next_seq == s.accept_after:
            return self._finish(t, now_s, premature=True)
        if t.next_seq < t.count:
            return self._schedule_request(t, now_s)
        if s.request_beyond:
            t.next_seq = t.count
            return self._request(t, now_s)
        return self._finish(t, now_s)

    def _finish(
        self, t: _Upload, now_s: float, premature: bool = False
    ) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        if premature or t.next_seq == t.count:
            kept = t.buffer
            if self._ap_mission(t.mission_type):
                kept = [self.home, *t.buffer[1:]]
            self.stored[t.mission_type] = [
                dataclasses.replace(item, seq=i) for i, item in enumerate(kept)
            ]
        self.upload = None
        self.last_done = (t.mission_type, t.count)
        self.accepted += 1
        self.ack_s = now_s
        if s.never_ack:
            return []
        return self._ack(R.MAV_MISSION_ACCEPTED, t.mission_type + s.ack_type_offset)

    def _on_mission_item(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        return self._on_mission_item_int(msg, now_s)

    def _on_mission_request_list(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        mtype = int(msg.mission_type)
        if self.upload is not None:
            return self._ack(R.MAV_MISSION_DENIED, mtype)
        answered_type = MissionType.MISSION if s.wrong_type_count else mtype
        count = max(0, len(self.stored[answered_type]) + s.download_count_offset)
        if s.busy_until_ack and count:
            self.download_open = (mtype, count)
        return self._out(mavlink.MAVLink_mission_count_message(*self._gcs, count, answered_type))

    def _on_mission_request_int(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        mtype, seq = int(msg.mission_type), int(msg.seq)
        if s.download_drop_seq == seq:
            return []
        items = self.stored.get(mtype, [])
        if not 0 <= seq < len(items):
            return self._ack(R.MAV_MISSION_INVALID_SEQUENCE, mtype)
        it = items[seq]
        if s.reply_float:
            return self._out(
                mavlink.MAVLink_mission_item_message(
                    *self._gcs, it.seq, it.frame, it.command, it.current, it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4, it.x / DEGE7, it.y / DEGE7, it.z,
                    mtype,
                )
            )  # fmt: skip
        return self._out(
            mavlink.MAVLink_mission_item_int_message(
                *self._gcs, it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mtype,
            )
        )  # fmt: skip

    def _on_mission_request(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        return self._on_mission_request_int(msg, now_s)

    def _on_mission_ack(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        if self.download_open is not None:
            if self.scenario.busy_until_ack and not getattr(self, "_dropped_one_ack", False):
                self._dropped_one_ack = True  # the first final ACK is "lost": stay busy
                return []
            self.download_open = None
        if self.upload is not None and msg.type == R.MAV_MISSION_OPERATION_CANCELLED:
            self.upload = None
        return []

    def _on_mission_clear_all(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        mtype = int(msg.mission_type)
        for kind in (0, 1, 2) if mtype == 255 else (mtype,):
            if kind not in self.scenario.clear_keeps:
                self.stored[kind] = [self.home] if self._ap_mission(kind) else []
        return self._ack(R.MAV_MISSION_ACCEPTED, mtype)

    def _on_command_long(self, msg: Any, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        wants_version = (
            msg.command == R.MAV_CMD_REQUEST_MESSAGE
            and int(msg.param1) == R.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        )
        if not wants_version or not s.uid:
            return []
        version = mavlink.MAVLink_autopilot_version_message(
            0, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, s.uid
        )
        return self._out(version)

    # ------------------------------------------------------------------ periodic
    def greet(self) -> None:
        """Heartbeat at the next tick (a new ground station appeared)."""
        if not self.silent_until_s:
            self._next_heartbeat_s = 0.0

    def tick(self, now_s: float) -> list[tuple[Any, tuple[int, int]]]:
        s = self.scenario
        if now_s < self.silent_until_s:
            return []
        out: list[tuple[Any, tuple[int, int]]] = []
        autopilot = R.MAV_AUTOPILOT_PX4 if s.flavor == "px4" else R.MAV_AUTOPILOT_ARDUPILOTMEGA
        if now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + HEARTBEAT_PERIOD_S
            if s.heartbeats:
                hb = mavlink.MAVLink_heartbeat_message(s.vehicle_type, autopilot, 0, 0, 3, 3)
                out.append((hb, (s.sysid, s.compid)))
            for sysid, compid, mav_type, mav_autopilot in s.extra_heartbeats:
                hb = mavlink.MAVLink_heartbeat_message(mav_type, mav_autopilot, 0, 0, 3, 3)
                out.append((hb, (sysid, compid)))
        if s.flood_per_s > 0 and now_s >= self._next_flood_s:
            self._next_flood_s = now_s + 1.0 / s.flood_per_s
            sysid = int(self.rng.integers(2, 250))
            mav_type, ap = (2, autopilot) if s.flood_autopilots else (6, R.MAV_AUTOPILOT_INVALID)
            out.append((mavlink.MAVLink_heartbeat_message(mav_type, ap, 0, 0, 3, 3), (sysid, 1)))
        if now_s >= self._next_current_s and not s.mute:
            self._next_current_s = now_s + CURRENT_PERIOD_S
            total = len(self.stored[0]) - (1 if s.flavor == "ardupilot" else 0)
            if s.changed_total_after_ack is not None and self.ack_s is not None:
                total = s.changed_total_after_ack
            out += self._out(mavlink.MAVLink_mission_current_message(0, total, 2, 0))
        t = self.upload
        if t is not None and not s.mute:
            if t.request_due_s and now_s >= t.request_due_s:
                t.request_due_s = 0.0
                out += self._request(t, now_s)
            elif not t.request_due_s:
                again_s = PX4_REREQUEST_S if s.flavor == "px4" else AP_REREQUEST_S
                if s.request_interval_s > 0:
                    again_s = max(again_s, s.request_interval_s)
                if now_s - t.last_request_s >= again_s:
                    out += self._request(t, now_s)
        return out


class HostileVehicle:
    """A :class:`HostileCore` on a real socket, in a thread. Use as a context manager."""

    def __init__(self, scenario: Scenario, url: str = "udpin:127.0.0.1:0", seed: int = 0) -> None:
        self.scenario = scenario
        self.core = HostileCore(scenario, np.random.default_rng(seed))
        self._endpoint = parse_endpoint(url)
        self._transport: Transport | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._packers: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        if scenario.signing_key is not None:
            self._parser.signing.secret_key = scenario.signing_key
            self._parser.signing.allow_unsigned_callback = lambda _mav, _msgid: False
        self._peers: list[PeerKey] = []
        self.lock = threading.Lock()
        self.twin: HostileCore | None = None
        """The second autopilot behind the same id (``scenario.twin``)."""
        self._twin_packers: dict[tuple[int, int], mavlink.MAVLink] = {}
        if scenario.twin:
            other = dataclasses.replace(
                scenario, twin=False, deaf=True, preload=max(3, scenario.preload)
            )
            self.twin = HostileCore(other, np.random.default_rng(seed + 1))

    def __enter__(self) -> HostileVehicle:
        self._transport = Transport(self._endpoint, "hostile vehicle")
        self._thread = threading.Thread(target=self._run, name="hostile-vehicle", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._transport is not None:
            self._transport.close()

    @property
    def connect_url(self) -> str:
        assert self._transport is not None
        host, port = self._transport.address
        return f"udpout:{host}:{port}"

    def stored(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        with self.lock:
            return list(self.core.stored[mission_type])

    def _packer(self, src: tuple[int, int], twin: bool = False) -> mavlink.MAVLink:
        packers = self._twin_packers if twin else self._packers
        packer = packers.get(src)
        if packer is None:
            packer = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
            packer.seq = TWIN_FIRST_SEQ if twin else 0  # its own counter, as any sender has
            key = self.scenario.signing_key
            if key is not None:
                packer.signing.secret_key = key
                packer.signing.sign_outgoing = True
                packer.signing.timestamp = _signing_now()
            packers[src] = packer
        return packer

    def _send(self, out: list[tuple[Any, tuple[int, int]]], twin: bool = False) -> None:
        assert self._transport is not None
        for msg, src in out:
            packer = self._packer(src, twin)
            data = bytes(msg.pack(packer))
            packer.seq = (packer.seq + 1) % 256
            for peer in self._peers:
                self._transport.send(peer, data)

    def _run(self) -> None:
        transport = self._transport
        assert transport is not None
        while not self._stop.is_set():
            for peer, data in transport.poll(POLL_S):
                if peer not in self._peers:
                    self._peers.append(peer)
                    with self.lock:  # greet a new ground station at once, as autopilots do
                        self.core.greet()
                        if self.twin is not None:
                            self.twin.greet()
                msgs = self._parser.parse_buffer(data) or []
                for msg in msgs:
                    if msg.get_type() in ("BAD_DATA", "UNKNOWN"):
                        continue
                    with self.lock:
                        out = self.core.receive(msg, time.monotonic())
                    self._send(out)
            with self.lock:
                out = self.core.tick(time.monotonic())
                twin_out = self.twin.tick(time.monotonic()) if self.twin is not None else []
            self._send(out)
            self._send(twin_out, twin=True)


def sample_mission(scenario: Scenario) -> Mission:
    """The mission a scenario's ground station sends: waypoints with a fractional hold time and an
    acceptance radius (fields ArduPilot and PX4 store differently); ArduPilot gets a home at 0."""
    lat, lon, alt = DEFAULT_HOME
    ardupilot = scenario.flavor == "ardupilot"
    items = []
    for seq in range(scenario.items):
        if ardupilot and seq == 0:
            items.append(
                MissionItem(0, 0, 16, current=1, x=round(lat * DEGE7), y=round(lon * DEGE7), z=alt)
            )
            continue
        items.append(
            MissionItem(
                seq, 6, 16, current=int(seq == 0), param1=2.5, param2=1.5,
                x=round(lat * DEGE7) + 40 * seq, y=round(lon * DEGE7) + 25 * seq, z=30.0 + seq,
            )
        )  # fmt: skip
    return Mission(
        items=tuple(items),
        home_lat_deg=lat,
        home_lon_deg=lon,
        home_alt_amsl_m=alt,
        autopilot=Autopilot.ARDUPILOT if ardupilot else Autopilot.PX4,
    )


def catalogue() -> list[Scenario]:
    """Every scenario the tests and ``bench/hostile_vehicles.py`` run (names are unique)."""
    key_a, key_b = bytes(range(32)), bytes(range(1, 33))
    out = [
        Scenario("honest-px4", "a well-behaved PX4", honest=True),
        Scenario("honest-ardupilot", "a well-behaved ArduPilot", honest=True, flavor="ardupilot"),
        Scenario(
            "honest-download", "downloads what it holds", honest=True, command="download", preload=4
        ),
        Scenario("honest-clear", "clears on request", honest=True, command="clear"),
        Scenario(
            "ardupilot-normalises",
            "stores like ArduPilot Copter (hold in whole s, radii dropped)",
            honest=True,
            flavor="ardupilot",
            normalise_ardupilot=True,
        ),
        Scenario(
            "gcs-heartbeat-flood",
            "200 ground-station heartbeats a second from random ids",
            honest=True,
            flood_per_s=200.0,
        ),
        Scenario(
            "companion-camera-gimbal",
            "a companion computer, a camera and a gimbal heartbeat too",
            honest=True,
            extra_heartbeats=((1, 191, 18, 8), (1, 100, 30, 8), (1, 154, 26, 8)),
        ),
        Scenario(
            "two-autopilots-sysid-given",
            "two autopilots, --sysid 1 picks one",
            honest=True,
            extra_heartbeats=((2, 1, 2, 12),),
            cli_args=("--sysid", "1"),
        ),
        Scenario(
            "busy-px4-once",
            "PX4 busy once (IGN MISSION_COUNT: Busy), idle after its timeout",
            honest=True,
            busy_refusals=1,
            timeout_s=12.0,
        ),
        Scenario(
            "duplicating-radio",
            "every message arrives twice",
            honest=True,
            duplicate_everything=True,
        ),
        Scenario(
            "float-requests-px4", "PX4 asking with MISSION_REQUEST", honest=True, request_float=True
        ),
        Scenario(
            "slow-but-in-time",
            "one request every 0.3 s, 6 items",
            honest=True,
            request_interval_s=0.3,
        ),
        Scenario(
            "invalid-sequence-once",
            "ArduPilot NACKs one duplicate with INVALID_SEQUENCE",
            honest=True,
            flavor="ardupilot",
            nack=R.MAV_MISSION_INVALID_SEQUENCE,
            nack_seq=2,
            nack_times=1,
        ),
        # --- dishonest or broken: each must fail with a diagnosis
        Scenario("premature-accept", "ACCEPTs after 2 of 6 items", accept_after=2),
        Scenario(
            "premature-accept-ap",
            "ArduPilot ACCEPTs after 3 of 6",
            flavor="ardupilot",
            accept_after=3,
        ),
        # A vehicle that holds the whole list but whose ACK never comes right: the readback
        # settles it (it holds what was sent), so verifying is the truth, not a false success.
        Scenario("never-acks", "stores everything, never ACKs", honest=True, never_ack=True),
        Scenario(
            "ack-wrong-type",
            "stores everything, ACKs for the fence list",
            honest=True,
            ack_type_offset=1,
        ),
        Scenario(
            "never-acks-stores-less",
            "ACK never comes and it kept 5 of 6",
            never_ack=True,
            download_count_offset=-1,
        ),
        Scenario("request-beyond-count", "asks for seq == count", request_beyond=True),
        Scenario("mute", "heartbeats, never answers", mute=True),
        Scenario("no-heartbeat", "nothing at all", heartbeats=False, mute=True),
        Scenario("replies-from-sysid-2", "heartbeats as 1, answers as 2", reply_sysid=2),
        Scenario(
            "signing-other-key",
            "signs with another key",
            signing_key=key_b,
            cli_args=("--signing-key", key_a.hex()),
        ),
        Scenario("signing-no-key", "signs and drops unsigned packets", signing_key=key_a),
        Scenario(
            "two-autopilots", "sysid 1 (PX4) and sysid 2 (PX4)", extra_heartbeats=((2, 1, 2, 12),)
        ),
        Scenario(
            "three-autopilots-mixed",
            "PX4, ArduPilot plane, ArduPilot rover",
            extra_heartbeats=((7, 1, 1, 3), (9, 1, 10, 3)),
        ),
        Scenario(
            "autopilot-heartbeat-flood",
            "autopilot heartbeats from random ids",
            flood_per_s=50.0,
            flood_autopilots=True,
        ),
        Scenario(
            "only-a-gcs-heartbeats",
            "only a ground station heartbeats",
            heartbeats=False,
            mute=True,
            extra_heartbeats=((1, 190, 6, 8),),
        ),
        Scenario("sysid-not-there", "--sysid 5 asked for, only 1 there", cli_args=("--sysid", "5")),
        Scenario(
            "other-gcs-requests", "also requests items from sysid 254", other_gcs_requests=True
        ),
        Scenario(
            "other-gcs-count", "another station's COUNT seen on the link", other_gcs_count=True
        ),
        Scenario(
            "mission-replaced-after-ack",
            "MISSION_CURRENT says 3 items after our ACK",
            changed_total_after_ack=3,
            items=30,
        ),
        Scenario(
            "slow-601-items",
            "one request every 0.9 s, 601 items, --timeout 5",
            request_interval_s=0.9,
            items=601,
            timeout_s=5.0,
            flavor="ardupilot",
        ),
        Scenario(
            "stalls", "waits 30 s before each request", request_interval_s=30.0, timeout_s=5.0
        ),
        Scenario(
            "reboots-mid-upload",
            "reboots at seq 2 for 8 s",
            reboot_at_seq=2,
            reboot_s=8.0,
            timeout_s=6.0,
        ),
        Scenario("busy-forever", "PX4 busy on every COUNT", busy_refusals=1000, timeout_s=8.0),
        Scenario(
            "download-count-too-high",
            "download COUNT one more than it holds",
            command="download",
            preload=4,
            download_count_offset=1,
        ),
        Scenario(
            "download-withholds-item",
            "never answers for seq 2 on download",
            command="download",
            preload=4,
            download_drop_seq=2,
            timeout_s=6.0,
        ),
        Scenario(
            "readback-count-short", "readback COUNT one less than stored", download_count_offset=-1
        ),
        Scenario(
            "readback-count-long", "readback COUNT one more than stored", download_count_offset=1
        ),
    ]
    # --- what "verified" must not hide: lists kept after a clear, twins, offsets, wrong types
    out += [
        Scenario(
            "clear-keeps-rally",
            "ACKs the clear of its 3 rally points and keeps them",
            command="upload",
            upload_types="all",
            preload_rally=3,
            clear_keeps=(MissionType.RALLY,),
        ),
        Scenario(
            "clear-command-keeps-rally",
            "scoutgcs clear: ACKs every clear, keeps its 3 rally points",
            command="clear",
            preload_rally=3,
            clear_keeps=(MissionType.RALLY,),
        ),
        Scenario(
            "twin-autopilots-one-id",
            "two autopilots both sysid 1 compid 1; one keeps its old mission",
            twin=True,
        ),
        Scenario(
            "one-vehicle-twice-in-a-fleet",
            "a fleet naming one vehicle as 127.0.0.1 and as localhost",
            command="fleet",
        ),
        Scenario(
            "offset-1e-7-and-9-mm",
            "holds every waypoint 1e-7 deg and 9 mm off",
            offset_e7=1,
            offset_alt_m=0.009,
        ),
        Scenario(
            "offset-1e-7-ap",
            "ArduPilot holding every waypoint 1e-7 deg off",
            flavor="ardupilot",
            offset_e7=1,
        ),
        Scenario(
            "altered-autocontinue-ap",
            "presents as ArduPilot, reads back autocontinue 0",
            flavor="ardupilot",
            alter=("autocontinue", -1),
            alter_seq=2,
        ),
        Scenario(
            "float-items-readback", "answers the readback with float MISSION_ITEM", reply_float=True
        ),
        Scenario(
            "float-items-download",
            "answers a download with float MISSION_ITEM",
            command="download",
            preload=4,
            reply_float=True,
        ),
        Scenario(
            "fence-requests-in-a-mission-upload",
            "asks for fence items while a mission is uploaded",
            wrong_type_requests=True,
        ),
        Scenario(
            "wrong-type-count",
            "answers a fence download with the mission's COUNT",
            command="download",
            preload=4,
            wrong_type_count=True,
            cli_args=("--mission-type", "fence"),
        ),
        Scenario(
            "terrain-request-off-the-globe",
            "asks for terrain at latitude INT32_MAX during the upload",
            honest=True,
            terrain_request=(2**31 - 1, 0, 100, 1),
        ),
        Scenario(
            "honest-with-uid",
            "a well-behaved PX4 that sends its AUTOPILOT_VERSION uid",
            honest=True,
            uid=0x1234_5678_9ABC,
        ),
    ]
    for name, fld, delta in (
        ("altered-latitude", "x", 5),
        ("altered-longitude", "y", -5),
        ("altered-altitude", "z", 0.5),
        ("altered-hold-time", "param1", 3.0),
        ("altered-acceptance-radius", "param2", 2.0),
        ("altered-frame", "frame", -6),
        ("altered-autocontinue", "autocontinue", -1),
    ):
        out.append(Scenario(name, f"stores {fld} changed by {delta:g}", alter=(fld, delta)))
    out.append(
        Scenario(
            "altered-hold-time-ap",
            "ArduPilot holding another hold time",
            flavor="ardupilot",
            alter=("param1", 4.0),
            alter_seq=2,
        )
    )
    out.append(
        Scenario(
            "altered-altitude-ap",
            "ArduPilot holding another altitude",
            flavor="ardupilot",
            alter=("z", 1.0),
            alter_seq=3,
        )
    )
    for result in (1, 2, 3, 4, 5, 6, 10, 12, 14, 15):
        out.append(
            Scenario(
                f"nack-{result}",
                f"answers item 1 with MAV_MISSION_RESULT {result}",
                nack=result,
                nack_seq=1,
            )
        )
    return out
