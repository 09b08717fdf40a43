"""A fake MAVLink autopilot that speaks the mission protocol the way ArduPilot or PX4 do.

It runs in one thread, exchanges real MAVLink 2 bytes over real sockets, and stores what it is sent
in three separate lists (mission, fence, rally). The two flavours differ where the real stacks
differ (see docs/protocol.md A8): ArduPilot asks with MISSION_REQUEST, keeps home at seq 0, writes
uploads in place and tolerates stray items; PX4 asks with MISSION_REQUEST_INT, swaps uploads in
atomically, enforces item limits and frames, and refuses a second COUNT once items have arrived.

Faults (loss, duplication, reordering, latency, bandwidth, NACKs, reboots, missing MISSION_INT
support, required signing) are injected from one seed, so a failing run can be replayed.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import math
import os
import threading
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from scoutgcs.mission.items import GLOBAL_FRAMES, MavCmd, MavFrame, MissionItem, MissionType
from sitl_fakes.endpoints import Endpoint, PeerKey, Transport, parse_endpoint
from sitl_fakes.flight import FlightSim, Position
from sitl_fakes.lanes import Lane, LaneSettings, LaneStats
from sitl_fakes.modes import Answer, ModeState
from sitl_fakes.params import FakeParams
from sitl_fakes.terrain import VehicleTerrain

Flavor = Literal["ardupilot", "px4"]

# Timers of the real stacks (protocol.md A7).
log = logging.getLogger(__name__)
"""What the fake does, at INFO (connections, transfers, flight, faults injected). Silent unless a
handler is set up (``scoutgcs fake-autopilot`` does; tests ask with pytest's ``caplog``)."""
FAULT_LOG_PERIOD_S = 5.0
"""The radio faults injected so far are summed up at most this often, and only when they change."""
_TYPE_NAMES: dict[int, str] = {
    MissionType.MISSION: "mission",
    MissionType.FENCE: "fence",
    MissionType.RALLY: "rally",
}

AP_REREQUEST_S = 1.0
AP_UPLOAD_TIMEOUT_S = 8.0
PX4_REREQUEST_S = 0.25
PX4_TIMEOUT_S = 5.0
HEARTBEAT_PERIOD_S = 1.0
MISSION_CURRENT_PERIOD_S = 1.0
POSITION_PERIOD_S = 0.2
PX4_HOME_PERIOD_S = 2.0
"""PX4 streams HOME_POSITION at a low rate; ArduPilot sends it when asked."""
MSG_ID_HOME_POSITION = 242
PX4_SHARED_SLOT = -1
"""PX4's one transfer state machine for every mission type (mavlink_mission.cpp)."""
PX4_FLOAT_FRAMES: dict[int, int] = {5: 0, 6: 3}
"""Frames PX4 reports in a float MISSION_ITEM (legacy MISSION_REQUEST): the non-_INT ones."""
MSG_ID_AUTOPILOT_VERSION = 148
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
FORCE_DISARM_MAGIC = 21196
"""COMPONENT_ARM_DISARM param2 that forces a disarm in the air (both stacks)."""
AP_FIRMWARE = (4, 5, 7)
PX4_FIRMWARE = (1, 15, 4)
FIRMWARE_TYPE_OFFICIAL = 255
"""AUTOPILOT_VERSION.flight_sw_version: major, minor, patch and FIRMWARE_VERSION_TYPE bytes."""
AUTOPILOT_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
"""What both stacks announce that a ground station relies on for missions."""
_UIDS = itertools.count(1)
"""A distinct AUTOPILOT_VERSION uid for every fake made in this process, unless one is given."""
SIM_STEP_S = 0.05
POLL_S = 0.01
DEFAULT_REBOOT_S = 2.0
DEFAULT_CRUISE_SPEED_M_S = 10.0
# Where home is unless told: an open field, AMSL altitude in metres.
DEFAULT_HOME = (47.397742, 8.545594, 488.0)
# Item limits (protocol.md A8): PX4 defaults; ArduPilot is storage bound (16 KB FRAM figure).
PX4_LIMITS = {MissionType.MISSION: 500, MissionType.FENCE: 64, MissionType.RALLY: 32}
AP_LIMITS = {MissionType.MISSION: 700, MissionType.FENCE: 255, MissionType.RALLY: 100}
PX4_FRAMES = frozenset({0, 2, 3, 5, 6})
# PX4 answers downloads in int mode with the _INT frame numbers.
PX4_INT_FRAMES: dict[int, int] = {0: 5, 3: 6}
AP_FRAMES = frozenset({0, 2, 3, 5, 6, 10, 11})
# Mission-protocol messages are addressed to the autopilot; PX4 also takes the mission planner id.
MISSION_PLANNER_COMPID = 190
# ArduPilot allows NaN only in p4 (yaw) of these commands (AP_Mission.cpp sanity_check_params).
AP_NAN_P4_OK = frozenset({16, 21, 22, 84, 85})
FENCE_COMMANDS = frozenset(range(5000, 5005))
RALLY_COMMANDS = frozenset({5100})
PX4_RALLY_EXTRA = frozenset({int(MavCmd.NAV_LOITER_TO_ALT)})
CM_PER_M = 100.0
AP_BYTE_MAX = 255
"""Largest value of a one-byte field of an ArduPilot mission command."""
MS_PER_S = 1000.0
DEGE7 = 1e7
# MAVLink 2 signing timestamps count 10 us units since 2015-01-01 00:00:00 UTC.
SIGNING_EPOCH_UNIX_S = 1420070400
SIGNING_TICKS_PER_S = 100_000
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_POWEROFF = 7
MISSION_STATE_NO_MISSION = 1
MISSION_STATE_NOT_STARTED = 2
MISSION_STATE_ACTIVE = 3
MISSION_STATE_COMPLETE = 5

R = mavlink  # MAV_MISSION_* and MAV_RESULT_* constants live in the dialect module
NAV_COMMANDS_END = 95
"""MAV_CMD_NAV_LAST: commands below it are navigation commands."""


def _finite_or_zero(value: float) -> float:
    """A command param as a number; NaN (MAVSDK's "unset") reads as 0 as the stacks take it."""
    return float(value) if math.isfinite(value) else 0.0


def _param_name(raw: Any) -> str:
    text = raw.decode(errors="replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


def _signing_now() -> int:
    """The MAVLink 2 signing timestamp for now (10 us ticks since 2015-01-01 UTC)."""
    return int((time.time() - SIGNING_EPOCH_UNIX_S) * SIGNING_TICKS_PER_S)


@dataclass(frozen=True)
class FakeSettings:
    """Everything a test can turn. Probabilities in [0, 1], times in seconds."""

    flavor: Flavor = "ardupilot"
    sysid: int = 1
    compid: int = 1
    heartbeat_period_s: float = HEARTBEAT_PERIOD_S
    home: tuple[float, float, float] = DEFAULT_HOME
    """Home as (lat_deg, lon_deg, alt_amsl_m)."""
    speedup: float = 1.0
    """Simulated seconds per real second once the mission is started."""
    cruise_speed_m_s: float = DEFAULT_CRUISE_SPEED_M_S
    limits: dict[int, int] | None = None
    """Item limits per mission type (default: the flavour's)."""
    seed: int = 0
    loss_in: float = 0.0
    loss_out: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_s: float = 0.0
    """One-way delay added in each direction."""
    jitter_s: float = 0.0
    bandwidth_bytes_s: float | None = None
    """Outgoing bytes/s (57600 baud ~ 5760 B/s); None = unlimited."""
    reject_with: int | None = None
    """A MAV_MISSION_RESULT to NACK an upload item with..."""
    reject_at_seq: int = 0
    """...when this seq arrives..."""
    reject_times: int | None = None
    """...this many times (None: every upload)."""
    reboot_at_seq: int | None = None
    """Reboot once when this upload seq arrives (state reset, silent for ``reboot_s``)."""
    reboot_s: float = DEFAULT_REBOOT_S
    no_mission_int: bool = False
    """Behave like a stack without MISSION_ITEM_INT: NACK it with MAV_MISSION_UNSUPPORTED."""
    signing_key: bytes | None = None
    """32-byte MAVLink 2 signing key: sign everything, reject unsigned traffic."""
    timer_scale: float = 1.0
    """Multiplies the stack's re-request and timeout timers (tests shrink the 8 s / 5 s waits)."""
    terrain_spacing_m: int = 100
    """ArduPilot's TERRAIN_SPACING: the grid it requests for terrain-frame items."""
    prearm_failure: str | None = None
    """A failing pre-arm check's text ("Compass not calibrated"): arming is refused with it."""
    uid: int | None = None
    """AUTOPILOT_VERSION.uid (None: one of its own; two fakes given one uid act as one board)."""
    answers_autopilot_version: bool = True
    """False: ignore requests for AUTOPILOT_VERSION, as some old or stripped stacks do."""

    def __post_init__(self) -> None:
        if self.flavor not in ("ardupilot", "px4"):
            raise ValueError(f"flavor must be 'ardupilot' or 'px4', got {self.flavor!r}")
        if not (1 <= self.sysid <= 255 and 0 <= self.compid <= 255):
            raise ValueError(
                f"sysid must be 1..255 and compid 0..255, got {self.sysid}/{self.compid}"
            )
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError(f"signing_key must be 32 bytes, got {len(self.signing_key)}")
        if not self.speedup > 0:
            raise ValueError(f"speedup must be > 0, got {self.speedup}")
        if not self.timer_scale > 0:
            raise ValueError(f"timer_scale must be > 0, got {self.timer_scale}")

    def lane_in(self) -> LaneSettings:
        return LaneSettings(loss=self.loss_in, latency_s=self.latency_s, jitter_s=self.jitter_s)

    def lane_out(self) -> LaneSettings:
        return LaneSettings(
            loss=self.loss_out,
            duplicate=self.duplicate,
            reorder=self.reorder,
            latency_s=self.latency_s,
            jitter_s=self.jitter_s,
            bandwidth_bytes_s=self.bandwidth_bytes_s,
        )


@dataclass
class _Transfer:
    """An upload the fake is receiving, or (PX4) a download it is sending."""

    direction: Literal["up", "down"]
    peer: PeerKey
    sysid: int
    compid: int
    mission_type: int
    count: int
    next_seq: int = 0
    buffer: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    last_activity_s: float = 0.0


@dataclass
class FakeCounters:
    """What the fake saw and did, for tests to assert on."""

    received: Counter[str] = field(default_factory=Counter)
    """Messages processed, by type (after inbound loss, signing and addressing checks)."""
    sent: Counter[str] = field(default_factory=Counter)
    """Messages handed to the link, by type (before outbound loss)."""
    duplicates: int = 0
    """Upload items that arrived again after being stored."""
    unsigned_rejected: int = 0
    uploads_completed: Counter[int] = field(default_factory=Counter)
    """Accepted uploads, by mission type."""
    uploads_failed: int = 0
    rejects_injected: int = 0
    reboots: int = 0
    acks_sent: list[tuple[int, int]] = field(default_factory=list)
    """(MAV_MISSION_RESULT, mission_type) of every MISSION_ACK sent, in order."""
    statustexts: list[str] = field(default_factory=list)
    commands: Counter[int] = field(default_factory=Counter)
    """COMMAND_LONG / COMMAND_INT commands received, by MAV_CMD number."""
    ignored: Counter[str] = field(default_factory=Counter)
    """Messages dropped on purpose, by type (PX4: mission messages addressed to system 0)."""


def _wire_item(msg: Any, mission_type_default: int = 0) -> MissionItem:
    """MISSION_ITEM_INT (or float MISSION_ITEM, converted with rounding) to a MissionItem."""
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if msg.frame in GLOBAL_FRAMES:
            x, y = round(x * DEGE7), round(y * DEGE7)
        else:
            x, y = round(x), round(y)
    item = MissionItem.from_wire(msg, mission_type=mission_type_default)
    return dataclasses.replace(item, x=int(x), y=int(y))


def _peer_text(peer: PeerKey) -> str:
    return f"{peer[0]}:{peer[1]}"


def _type_name(t: _Transfer) -> str:
    return _TYPE_NAMES.get(t.mission_type, str(t.mission_type))


def _direction(t: _Transfer) -> str:
    return "upload" if t.direction == "up" else "download"


def _result_name(result: int) -> str:
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(int(result))
    return entry.name if entry is not None else str(result)


class FakeAutopilot:
    """A fake vehicle on ``url`` (``udpin:127.0.0.1:0`` = ephemeral UDP port; also udpout, tcpin).

    Use as a context manager, or call :meth:`start` and :meth:`stop`. ``settings`` (or keyword
    overrides of :class:`FakeSettings`) choose the flavour and the faults; ``rng`` replaces the
    seed when given. Read :attr:`counters`, :meth:`stored`, :attr:`flight_finished` from tests.
    """

    def __init__(
        self,
        url: str = "udpin:127.0.0.1:0",
        settings: FakeSettings | None = None,
        *,
        rng: np.random.Generator | None = None,
        **overrides: Any,
    ) -> None:
        self.settings = dataclasses.replace(settings or FakeSettings(), **overrides)
        s = self.settings
        self.endpoint: Endpoint = parse_endpoint(url)
        self._transport: Transport | None = None
        parent = rng if rng is not None else np.random.default_rng(s.seed)
        rng_in, rng_out, self._rng_misc = parent.spawn(3)
        self._lane_in: Lane[PeerKey] = Lane(s.lane_in(), rng_in)
        self._lane_out: Lane[PeerKey] = Lane(s.lane_out(), rng_out)
        self.counters = FakeCounters()
        self.flight_finished = threading.Event()
        self._lock = threading.RLock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._is_px4 = s.flavor == "px4"
        self._limits: dict[int, int] = {
            int(k): v for k, v in (s.limits or (PX4_LIMITS if self._is_px4 else AP_LIMITS)).items()
        }
        lat_deg, lon_deg, alt_m = s.home
        self._home_item = MissionItem(
            seq=0,
            frame=MavFrame.GLOBAL,
            command=MavCmd.NAV_WAYPOINT,
            x=round(lat_deg * DEGE7),
            y=round(lon_deg * DEGE7),
            z=alt_m,
        )
        self._lists: dict[int, list[MissionItem]] = {
            MissionType.MISSION: [] if self._is_px4 else [self._home_item],
            MissionType.FENCE: [],
            MissionType.RALLY: [],
        }
        self._transfers: dict[int, _Transfer] = {}
        """Transfers in progress by slot: PX4 has one for all lists, ArduPilot one per list
        (MissionItemProtocol per mission type), so a fence COUNT cannot end a mission upload."""
        self._last_upload: tuple[int, int] | None = None  # PX4: (mission_type, count)
        self._parsers: dict[PeerKey, mavlink.MAVLink] = {}
        self._peers: dict[PeerKey, float] = {}
        self._routes: dict[tuple[int, int], PeerKey] = {}
        self._mav = mavlink.MAVLink(None, srcSystem=s.sysid, srcComponent=s.compid)
        if s.signing_key is not None:
            self._mav.signing.secret_key = s.signing_key
            self._mav.signing.sign_outgoing = True
            self._mav.signing.link_id = 0
            self._mav.signing.timestamp = _signing_now()
        self._px4_int_mode = True
        """PX4 answers in the form the GCS last used: a float MISSION_ITEM switches its requests
        to MISSION_REQUEST, any *_INT message back (mavlink_mission.cpp ``_int_mode``)."""
        self._warned: set[tuple[PeerKey, str]] = set()
        self._rebooting_until_s = 0.0
        self._rebooted_once = False
        self._boot_s = time.monotonic()
        self._next_heartbeat_s = 0.0
        self._next_current_s = 0.0
        self._next_position_s = 0.0
        self._next_home_s = 0.0
        self._next_sim_s = 0.0
        self.current_seq = 0
        self.modes = ModeState.initial(s.flavor)
        """Flight mode and arming, changed only by the stack's own rules (sitl_fakes.modes)."""
        self.uid = s.uid if s.uid is not None else (os.getpid() << 24) | next(_UIDS)
        self.params = FakeParams.defaults(s.flavor, s.sysid)
        self._flight: FlightSim | None = None
        self.flight_state = "idle"
        """``idle``, ``flying``, ``landed`` or ``complete``."""
        self.position = Position(lat_deg, lon_deg, 0.0)
        self.reached: list[int] = []
        self.terrain = VehicleTerrain(spacing_m=s.terrain_spacing_m)
        """The terrain the vehicle asked the ground station for, and what it got."""
        self._next_fault_log_s = 0.0
        self._faults_logged = (0, 0)

    # ----------------------------------------------------------------- lifecycle
    def start(self) -> FakeAutopilot:
        """Open the socket (raises ConnectionFailed on a bad address) and start the thread."""
        if self._thread is not None:
            return self
        self._transport = Transport(self.endpoint, "fake autopilot")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="fake-autopilot", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the socket; safe to call twice."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    def __enter__(self) -> FakeAutopilot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def address(self) -> tuple[str, int]:
        """The (host, port) the fake is bound to (its own port for udpout)."""
        if self._transport is None:
            raise RuntimeError("the fake autopilot is not started")
        return self._transport.address

    @property
    def port(self) -> int:
        return self.address[1]

    @property
    def connect_url(self) -> str:
        """The URL a ground station uses to reach this fake (udpin/tcpin listeners only)."""
        host, port = self.address
        scheme = {"udpin": "udpout", "tcpin": "tcp"}.get(self.endpoint.kind)
        if scheme is None:
            raise RuntimeError(
                "a udpout fake sends to the ground station; there is nothing to dial"
            )
        return f"{scheme}:{host}:{port}"

    # ----------------------------------------------------------------- test API
    def stored(self, mission_type: int = MissionType.MISSION) -> list[MissionItem]:
        """The list a download of ``mission_type`` would return now (ArduPilot: home at seq 0)."""
        with self._lock:
            return [self._readback(i) for i in self._lists[int(mission_type)]]

    def set_stored(self, mission_type: int, items: Iterable[MissionItem]) -> None:
        """Preload a list as if uploaded earlier (ArduPilot: give seq 1.., home is kept at 0)."""
        with self._lock:
            items = list(items)
            if not self._is_px4 and mission_type == MissionType.MISSION:
                items = [self._home_item, *items]
            self._lists[int(mission_type)] = [
                dataclasses.replace(it, seq=i, mission_type=int(mission_type))
                for i, it in enumerate(items)
            ]

    def pilot_arm(self) -> bool:
        """The pilot arms with the RC switch (not over MAVLink): the stack's own pre-arm and
        mode rules decide, as for COMPONENT_ARM_DISARM; False (and the stack's text) if refused."""
        with self._lock:
            before = (self.modes.name, self.modes.armed)
            answer = self.modes.arm(
                prearm_failure=self.settings.prearm_failure,
                mission_ready=self._mission_ready(),
                flying=self._flying,
            )
            self._after(answer, time.monotonic(), before)
            return answer.ok

    def reboot(self, duration_s: float | None = None) -> None:
        """Power-cycle: drop the transfer and queued output, stay silent for ``duration_s``."""
        with self._lock:
            self.counters.reboots += 1
            self._transfers.clear()
            self._lane_out.clear()
            self._lane_in.clear()
            self._flight = None
            self.modes = ModeState.initial(self.settings.flavor)
            self.flight_state = "idle"
            self.current_seq = 0
            wait_s = self.settings.reboot_s if duration_s is None else duration_s
            self._rebooting_until_s = time.monotonic() + wait_s
            self._next_heartbeat_s = self._rebooting_until_s
            self._boot_s = self._rebooting_until_s

    @property
    def inbound_stats(self) -> LaneStats:
        """What the injected faults did to traffic towards the fake (dropped, delivered, ...)."""
        with self._lock:
            return dataclasses.replace(self._lane_in.stats)

    @property
    def outbound_stats(self) -> LaneStats:
        """What the injected faults did to traffic from the fake (dropped, duplicated, ...)."""
        with self._lock:
            return dataclasses.replace(self._lane_out.stats)

    @property
    def busy(self) -> bool:
        """True while a transfer is in progress."""
        return bool(self._transfers)

    def _slot(self, mission_type: int) -> int:
        return PX4_SHARED_SLOT if self._is_px4 else int(mission_type)

    def _get(self, mission_type: int) -> _Transfer | None:
        return self._transfers.get(self._slot(mission_type))

    def _end(self, t: _Transfer) -> None:
        """Close ``t``'s slot (if ``t`` still holds it)."""
        slot = self._slot(t.mission_type)
        if self._transfers.get(slot) is t:
            del self._transfers[slot]

    # ----------------------------------------------------------------- loop
    def _run(self) -> None:
        transport = self._transport
        assert transport is not None
        while not self._stop.is_set():
            now_s = time.monotonic()
            waits = [POLL_S]
            for lane in (self._lane_in, self._lane_out):
                due = lane.next_due_s()
                if due is not None:
                    waits.append(due - now_s)
            for peer, data in transport.poll(max(0.0, min(waits))):
                now_s = time.monotonic()
                if now_s < self._rebooting_until_s:
                    continue
                with self._lock:
                    if peer not in self._peers:  # greet a new ground station at once
                        self._peers[peer] = now_s
                        self._next_heartbeat_s = now_s
                        log.info("ground station connected from %s", _peer_text(peer))
                    self._lane_in.push(now_s, data, peer)
            now_s = time.monotonic()
            with self._lock:
                for data, peer in self._lane_in.pop_due(now_s):
                    self._on_bytes(peer, data, now_s)
                if now_s >= self._rebooting_until_s:
                    self._tick(now_s)
                for data, peer in self._lane_out.pop_due(now_s):
                    transport.send(peer, data)

    def _parser(self, peer: PeerKey) -> mavlink.MAVLink:
        parser = self._parsers.get(peer)
        if parser is None:
            parser = mavlink.MAVLink(None)
            parser.robust_parsing = True
            if self.settings.signing_key is not None:
                parser.signing.secret_key = self.settings.signing_key
                parser.signing.allow_unsigned_callback = lambda _mav, _msgid: False
            self._parsers[peer] = parser
        return parser

    def _on_bytes(self, peer: PeerKey, data: bytes, now_s: float) -> None:
        parser = self._parser(peer)
        msgs = parser.parse_buffer(data) or []
        for msg in msgs:
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.counters.unsigned_rejected += 1
                continue
            if mtype == "UNKNOWN" or mtype.startswith("UNKNOWN"):
                continue
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if src[0] == self.settings.sysid and src[1] == self.settings.compid:
                continue  # our own echo
            self._routes[src] = peer
            target_sys = getattr(msg, "target_system", 0)
            if target_sys not in (0, self.settings.sysid):
                continue
            if self._is_px4 and target_sys == 0 and mtype.startswith("MISSION_"):
                self.counters.ignored[mtype] += 1
                continue  # PX4's CHECK_SYSID_COMPID_MISSION wants its own system id
            self.counters.received[mtype] += 1
            handler = getattr(self, f"_on_{mtype.lower()}", None)
            if handler is not None:
                handler(msg, peer, now_s)

    # ----------------------------------------------------------------- sending
    def _send(self, msg: Any, peer: PeerKey | None, now_s: float) -> None:
        """Pack once (one MAVLink seq) and queue to one peer, or to every known peer if None."""
        if self.settings.signing_key is not None:
            # Keep the signing clock on wall time as autopilots do: a receiver refuses
            # timestamps over a minute older than its own, so a long-running fake went deaf.
            self._mav.signing.timestamp = max(self._mav.signing.timestamp, _signing_now())
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        self.counters.sent[msg.get_type()] += 1
        if peer is not None:
            dests = [peer]
        else:
            assert self._transport is not None
            dests = list(dict.fromkeys([*self._transport.peers(), *self._peers]))
        for dest in dests:
            self._lane_out.push(now_s, bytes(buf), dest)

    def _ack(
        self, peer: PeerKey, sysid: int, compid: int, result: int, mtype: int, now_s: float
    ) -> None:
        self.counters.acks_sent.append((result, mtype))
        self._send(self._mav.mission_ack_encode(sysid, compid, result, mtype), peer, now_s)

    def _text(self, text: str, now_s: float, severity: int = mavlink.MAV_SEVERITY_WARNING) -> None:
        self.counters.statustexts.append(text)
        self._send(self._mav.statustext_encode(severity, text.encode()[:50]), None, now_s)

    def _text_once(self, peer: PeerKey, text: str, now_s: float) -> None:
        """A warning ArduPilot sends once per link (GCS_MAVLINK's ``*_warning_sent`` flags)."""
        if (peer, text) not in self._warned:
            self._warned.add((peer, text))
            self._text(text, now_s)

    def _request(self, t: _Transfer, now_s: float) -> None:
        t.last_request_s = now_s
        if self._is_px4 and self._px4_int_mode and not self.settings.no_mission_int:
            msg = self._mav.mission_request_int_encode(
                t.sysid, t.compid, t.next_seq, t.mission_type
            )
        else:
            msg = self._mav.mission_request_encode(t.sysid, t.compid, t.next_seq, t.mission_type)
        self._send(msg, t.peer, now_s)

    # ----------------------------------------------------------------- periodic
    def _tick(self, now_s: float) -> None:
        s = self.settings
        if now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + s.heartbeat_period_s
            self._heartbeat(now_s)
        if now_s >= self._next_current_s:
            self._next_current_s = now_s + MISSION_CURRENT_PERIOD_S
            self._mission_current(now_s)
        if self._is_px4 and now_s >= self._next_home_s:
            self._next_home_s = now_s + PX4_HOME_PERIOD_S
            self._home_position(now_s)
        k = s.timer_scale
        for t in list(self._transfers.values()):
            if self._is_px4:
                if now_s - t.last_activity_s > PX4_TIMEOUT_S * k:
                    self._end(t)
                    self.counters.uploads_failed += t.direction == "up"
                    self._text("Operation timeout", now_s)
                    log.info("%s of the %s list timed out", _direction(t), _type_name(t))
                elif t.direction == "up" and now_s - t.last_request_s >= PX4_REREQUEST_S * k:
                    self._request(t, now_s)
            else:
                if now_s - t.last_activity_s > AP_UPLOAD_TIMEOUT_S * k:
                    self._end(t)
                    self.counters.uploads_failed += 1
                    self._ack(
                        t.peer,
                        t.sysid,
                        t.compid,
                        R.MAV_MISSION_OPERATION_CANCELLED,
                        t.mission_type,
                        now_s,
                    )
                    self._text("Mission upload timeout", now_s)
                    log.info("upload of the %s list timed out", _type_name(t))
                elif now_s - t.last_request_s >= AP_REREQUEST_S * k:
                    self._request(t, now_s)
        for lat_e7, lon_e7, spacing, mask in self.terrain.due_requests(now_s):
            self._send(self._mav.terrain_request_encode(lat_e7, lon_e7, spacing, mask), None, now_s)
        if now_s >= self._next_fault_log_s:
            self._next_fault_log_s = now_s + FAULT_LOG_PERIOD_S
            self.log_fault_summary()
        if self._flight is not None and now_s >= self._next_sim_s:
            self._next_sim_s = now_s + SIM_STEP_S
            self._fly(now_s)
        if self.flight_state == "flying" and now_s >= self._next_position_s:
            self._next_position_s = now_s + POSITION_PERIOD_S
            self._global_position(now_s)

    def log_fault_summary(self) -> None:
        """One line summing up the radio faults injected so far, when they changed."""
        inbound, outbound = self._lane_in.stats, self._lane_out.stats
        dropped = (inbound.dropped, outbound.dropped)
        if dropped == self._faults_logged:
            return
        self._faults_logged = dropped
        log.info(
            "radio faults so far: dropped %d of %d packets to the vehicle, %d of %d from it",
            inbound.dropped,
            inbound.pushed,
            outbound.dropped,
            outbound.pushed,
        )

    @property
    def armed(self) -> bool:
        return self.modes.armed

    @property
    def last_text(self) -> str:
        """The last STATUSTEXT the vehicle sent ("" if none): why it refused, when it did."""
        return self.counters.statustexts[-1] if self.counters.statustexts else ""

    def _heartbeat(self, now_s: float) -> None:
        base_mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.modes.armed:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        autopilot = (
            mavlink.MAV_AUTOPILOT_PX4 if self._is_px4 else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        )
        status = MAV_STATE_ACTIVE if self.flight_state == "flying" else MAV_STATE_STANDBY
        msg = self._mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, autopilot, base_mode, self.modes.custom_mode, status
        )
        self._send(msg, None, now_s)

    def _mission_current(self, now_s: float) -> None:
        total = len(self._lists[MissionType.MISSION])
        if total == 0 or (not self._is_px4 and total <= 1):
            state = MISSION_STATE_NO_MISSION
        elif self.flight_state == "flying":
            state = MISSION_STATE_ACTIVE
        elif self.flight_state in ("landed", "complete"):
            state = MISSION_STATE_COMPLETE
        else:
            state = MISSION_STATE_NOT_STARTED
        msg = self._mav.mission_current_encode(self.current_seq, total, state, 0)
        self._send(msg, None, now_s)

    def _home_position(self, now_s: float) -> None:
        lat_deg, lon_deg, alt_m = self.settings.home
        msg = self._mav.home_position_encode(
            round(lat_deg * DEGE7),
            round(lon_deg * DEGE7),
            round(alt_m * MS_PER_S),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        )
        self._send(msg, None, now_s)

    def _global_position(self, now_s: float) -> None:
        p = self.position
        alt_amsl_m = self.settings.home[2] + p.rel_alt_m
        msg = self._mav.global_position_int_encode(
            int((now_s - self._boot_s) * MS_PER_S) & 0xFFFFFFFF,
            round(p.lat_deg * DEGE7),
            round(p.lon_deg * DEGE7),
            round(alt_amsl_m * MS_PER_S),
            round(p.rel_alt_m * MS_PER_S),
            0,
            0,
            0,
            65535,
        )
        self._send(msg, None, now_s)

    # ----------------------------------------------------------------- flight
    def _fly(self, now_s: float) -> None:
        flight = self._flight
        assert flight is not None
        for event in flight.step(SIM_STEP_S * self.settings.speedup):
            if event.kind == "current":
                self.current_seq = event.seq
                self._mission_current(now_s)
            elif event.kind == "reached":
                self.reached.append(event.seq)
                last = len(self._lists[MissionType.MISSION]) - 1
                log.info("reached item %d of %d", event.seq, last)
                self._send(self._mav.mission_item_reached_encode(event.seq), None, now_s)
            elif event.kind == "finished":
                self.flight_state = flight.state
                log.info("mission finished: %s", flight.state)
                if flight.state == "landed":
                    self.modes.landed()
                self._flight = None
                self._mission_current(now_s)
                self.flight_finished.set()
        self.position = flight.position

    def _mission_present(self) -> bool:
        items = self._lists[MissionType.MISSION]
        lo = 0 if self._is_px4 else 1
        return len(items) > lo and self._get(MissionType.MISSION) is None

    def _starts_with_takeoff(self) -> bool:
        lo = 0 if self._is_px4 else 1
        for item in self._lists[MissionType.MISSION][lo:]:
            if item.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_VTOL_TAKEOFF):
                return True
            if item.command < NAV_COMMANDS_END:  # the first navigation command decides
                return False
        return False

    def _mission_ready(self) -> bool:
        """Whether the stack would fly the stored mission from the ground now."""
        if not self._mission_present():
            return False
        if self._is_px4:
            return True
        return not self.modes.armed or self._starts_with_takeoff()

    @property
    def _flying(self) -> bool:
        return self.flight_state == "flying"

    def _take_off(self, now_s: float) -> None:
        """An armed vehicle in its mission mode on the ground: fly from the current item."""
        items = self._lists[MissionType.MISSION]
        lo = 0 if self._is_px4 else 1
        start = max(lo, self.current_seq)
        if start >= len(items):
            start = lo
        home = Position(self.settings.home[0], self.settings.home[1], 0.0)
        self._flight = FlightSim(
            items, home, self.settings.home[2], self.settings.cruise_speed_m_s, start
        )
        self.flight_finished.clear()
        self.reached = []
        self.flight_state = "flying"
        self.position = home
        self._next_sim_s = now_s
        log.info("mission started at item %d of %d: taking off", start, len(items) - 1)

    # ----------------------------------------------------------------- readback quirks
    def _readback(self, item: MissionItem, as_float: bool = False) -> MissionItem:
        """What a download returns for a stored item: each stack loses a little (A8)."""
        if self._is_px4:
            frames = PX4_FLOAT_FRAMES if as_float else PX4_INT_FRAMES
            frame = frames.get(item.frame, item.frame)
            p3 = 0.0 if item.command == MavCmd.NAV_WAYPOINT else item.param3
            current = item.current
            if item.mission_type == MissionType.MISSION:
                current = int(item.seq == self.current_seq)  # PX4 keeps one current item
            return dataclasses.replace(item, frame=int(frame), param3=p3, current=current)
        if item.mission_type == MissionType.FENCE:
            # AP_Polyfence keeps lat/lon (and radius) only: a download says frame 0, no
            # autocontinue, z 0 (MissionItemProtocol_Fence.cpp)
            return dataclasses.replace(item, frame=int(MavFrame.GLOBAL), autocontinue=0, z=0.0)
        z_m = round(item.z * CM_PER_M) / CM_PER_M if math.isfinite(item.z) else item.z
        if item.command == MavCmd.DO_SET_CAM_TRIGG_DIST:
            # AP_Mission.cpp (4.1 on): mavlink_int_to_mission_cmd keeps the distance (float) and
            # the "trigger once now" flag (one byte) of param3; mission_cmd_to_mavlink_int
            # returns those two and zero for param2 and param4.
            once = (
                min(AP_BYTE_MAX, max(0, math.trunc(item.param3)))
                if math.isfinite(item.param3)
                else 0
            )
            item = dataclasses.replace(item, param2=0.0, param3=float(once), param4=0.0)
        return dataclasses.replace(item, autocontinue=1, z=z_m)

    def _item_msg(self, item: MissionItem, sysid: int, compid: int, as_float: bool) -> Any:
        """MISSION_ITEM_INT, or the float MISSION_ITEM (x/y in degrees) a legacy request gets."""
        it = self._readback(item, as_float)
        x: float = it.x
        y: float = it.y
        encode = self._mav.mission_item_int_encode
        if as_float:
            scale = DEGE7 if it.frame in GLOBAL_FRAMES else 1.0
            x, y = it.x / scale, it.y / scale
            encode = self._mav.mission_item_encode
        return encode(
            sysid,
            compid,
            it.seq,
            it.frame,
            it.command,
            it.current,
            it.autocontinue,
            it.param1,
            it.param2,
            it.param3,
            it.param4,
            x,
            y,
            it.z,
            it.mission_type,
        )

    # ----------------------------------------------------------------- validation
    def _check_item(self, item: MissionItem, mission_type: int) -> int:
        """MAV_MISSION_ACCEPTED, or the result the real stack answers this item with."""
        frames = PX4_FRAMES if self._is_px4 else AP_FRAMES
        if item.mission_type != mission_type:
            return int(R.MAV_MISSION_ERROR)
        if item.frame not in frames:
            return int(R.MAV_MISSION_UNSUPPORTED_FRAME)
        if (
            not self._is_px4
            and mission_type == MissionType.FENCE
            and item.frame == MavFrame.MISSION
        ):
            return int(R.MAV_MISSION_UNSUPPORTED_FRAME)  # a fence point needs a global frame
        wrong_kind = {
            MissionType.MISSION: item.command in FENCE_COMMANDS or item.command in RALLY_COMMANDS,
            MissionType.FENCE: item.command not in FENCE_COMMANDS,
            MissionType.RALLY: item.command not in RALLY_COMMANDS
            and not (self._is_px4 and item.command in PX4_RALLY_EXTRA),
        }[MissionType(mission_type)]
        if wrong_kind:
            return int(R.MAV_MISSION_ERROR if self._is_px4 else R.MAV_MISSION_UNSUPPORTED)
        if not self._is_px4:
            for index, value in enumerate(item.params, start=1):
                nan_ok = index == 4 and item.command in AP_NAN_P4_OK
                if not math.isfinite(value) and not nan_ok:
                    return int(R.MAV_MISSION_INVALID_PARAM1) + index - 1
            if item.has_position and not math.isfinite(item.z):
                return int(R.MAV_MISSION_INVALID_PARAM7)
        return int(R.MAV_MISSION_ACCEPTED)

    # ----------------------------------------------------------------- handlers: upload
    def _on_mission_count(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        if mtype not in self._lists:
            self._ack(peer, *src, R.MAV_MISSION_UNSUPPORTED, mtype, now_s)
            return
        t = self._get(mtype)
        if t is not None:
            same_peer = (t.sysid, t.compid) == src
            if self._is_px4:
                if (
                    t.direction == "up"
                    and same_peer
                    and t.mission_type == mtype
                    and t.next_seq == 0
                ):
                    t.count = int(msg.count)  # a repeated COUNT before any item: ask again for 0
                    t.last_activity_s = now_s
                    self._request(t, now_s)
                    return
                # PX4's texts: mid-upload "REJ. CMD: Busy", any other open transfer (a download
                # waiting for its final ACK) "IGN MISSION_COUNT: Busy"; both answer ERROR.
                receiving = t.direction == "up" and t.next_seq > 0
                self._text(
                    "WPM: REJ. CMD: Busy" if receiving else "WPM: IGN MISSION_COUNT: Busy", now_s
                )
                self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
                return
            if not same_peer:
                self._ack(peer, *src, R.MAV_MISSION_DENIED, mtype, now_s)
                return
            self._end(t)  # ArduPilot: the same GCS may restart an upload
        count = int(msg.count)
        limit = self._limits.get(mtype, 0)
        if count > limit:
            self._text(f"Only {limit} items are supported", now_s)
            self._ack(peer, *src, R.MAV_MISSION_NO_SPACE, mtype, now_s)
            return
        if count == 0:
            self._lists[mtype] = [self._home_item] if self._ap_mission(mtype) else []
            log.info("%s list cleared by an upload of 0 items", _TYPE_NAMES.get(mtype, str(mtype)))
            self.current_seq = 0
            self.counters.uploads_completed[mtype] += 1
            self._ack(peer, *src, R.MAV_MISSION_ACCEPTED, mtype, now_s)
            return
        if self._ap_mission(mtype):  # non-atomic: truncate now, overwrite as items arrive
            self._lists[mtype] = self._lists[mtype][: max(count, 1)]
        t = _Transfer("up", peer, src[0], src[1], mtype, count, last_activity_s=now_s)
        self._transfers[self._slot(mtype)] = t
        log.info("upload of %d %s items started", count, _TYPE_NAMES.get(mtype, str(mtype)))
        self._request(t, now_s)

    def _ap_mission(self, mtype: int) -> bool:
        return not self._is_px4 and mtype == MissionType.MISSION

    def _on_mission_item_int(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        self._px4_int_mode = True
        if self.settings.no_mission_int:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            self._text("MISSION_ITEM_INT not supported", now_s)
            t = self._get(int(msg.mission_type))
            if t is not None and t.direction == "up" and (t.sysid, t.compid) == src:
                self._end(t)
                self.counters.uploads_failed += 1
            self._ack(peer, *src, R.MAV_MISSION_UNSUPPORTED, int(msg.mission_type), now_s)
            return
        self._on_item(msg, peer, now_s)

    def _on_mission_item(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        if self._is_px4:
            self._px4_int_mode = False
        elif not self.settings.no_mission_int:
            self._text_once(peer, "got MISSION_ITEM; GCS should send MISSION_ITEM_INT", now_s)
        self._on_item(msg, peer, now_s)

    def _on_item(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        seq = int(msg.seq)
        t = self._get(mtype)
        if t is None or t.direction != "up" or (t.sysid, t.compid) != src:
            if self._is_px4:
                if t is None and self._last_upload == (mtype, seq + 1):
                    self._ack(peer, *src, R.MAV_MISSION_ACCEPTED, mtype, now_s)  # final ACK lost
                    return
                self._text("IGN MISSION_ITEM: No transfer", now_s)
                self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
            else:
                self._ack(peer, *src, R.MAV_MISSION_INVALID_SEQUENCE, mtype, now_s)
            return
        if seq != t.next_seq:
            if seq < t.next_seq:
                self.counters.duplicates += 1
            if self._is_px4:
                self._request(t, now_s)  # ignore it and ask again for what we need
            else:
                self._ack(peer, *src, R.MAV_MISSION_INVALID_SEQUENCE, mtype, now_s)
            return
        s = self.settings
        if s.reboot_at_seq is not None and seq == s.reboot_at_seq and not self._rebooted_once:
            self._rebooted_once = True
            log.info("fault injected: rebooting at item %d", seq)
            self.reboot()
            return
        if (
            s.reject_with is not None
            and seq == s.reject_at_seq
            and (s.reject_times is None or self.counters.rejects_injected < s.reject_times)
        ):
            self.counters.rejects_injected += 1
            log.info("fault injected: refusing item %d with %s", seq, _result_name(s.reject_with))
            self._fail_upload(t, int(s.reject_with), now_s)
            return
        item = _wire_item(msg)
        result = self._check_item(item, t.mission_type)
        if result != R.MAV_MISSION_ACCEPTED:
            self._fail_upload(t, result, now_s)
            return
        t.last_activity_s = now_s
        if self._ap_mission(mtype):
            stored = dataclasses.replace(
                item, z=round(item.z * CM_PER_M) / CM_PER_M if math.isfinite(item.z) else item.z
            )
            lst = self._lists[mtype]
            if seq == 0:
                pass  # slot 0 is home; AP never replaces it from an upload
            elif seq < len(lst):
                lst[seq] = stored
            else:
                lst.append(stored)
        else:
            t.buffer.append(item)
        t.next_seq += 1
        if t.next_seq < t.count:
            self._request(t, now_s)
            return
        if not self._ap_mission(mtype):
            self._lists[mtype] = t.buffer  # atomic swap
        if mtype == MissionType.MISSION:
            self.current_seq = 0
            if self._is_px4:
                currents = [i.seq for i in t.buffer if i.current]
                self.current_seq = currents[-1] if currents else 0  # the last flagged wins
        self._end(t)
        self._last_upload = (mtype, t.count)
        self.counters.uploads_completed[mtype] += 1
        log.info("upload complete: stored %d %s items", t.count, _type_name(t))
        self._ack(peer, *src, R.MAV_MISSION_ACCEPTED, mtype, now_s)
        if mtype == MissionType.MISSION and not self._is_px4:
            self._want_terrain(self._lists[mtype])

    def _want_terrain(self, items: list[MissionItem]) -> None:
        """ArduPilot loads the terrain under terrain-frame items from the ground station."""
        terrain_frames = (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT)
        points = [
            (i.x / DEGE7, i.y / DEGE7)
            for i in items
            if i.frame in terrain_frames and i.has_position
        ]
        if points:
            self.terrain.want(points)

    def _on_terrain_data(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        self.terrain.on_data(
            int(msg.lat), int(msg.lon), int(msg.grid_spacing), int(msg.gridbit), list(msg.data)
        )

    def _fail_upload(self, t: _Transfer, result: int, now_s: float) -> None:
        log.info("upload of the %s list refused: %s", _type_name(t), _result_name(result))
        if result != R.MAV_MISSION_INVALID_SEQUENCE:  # AP keeps waiting after this one
            self._end(t)
            self.counters.uploads_failed += 1
        self._ack(t.peer, t.sysid, t.compid, result, t.mission_type, now_s)

    def _on_mission_ack(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        t = self._get(int(msg.mission_type))
        if t is None or (t.sysid, t.compid) != src or t.mission_type != int(msg.mission_type):
            return
        if t.direction == "down" or msg.type == R.MAV_MISSION_OPERATION_CANCELLED:
            if t.direction == "up":
                self.counters.uploads_failed += 1
            self._end(t)

    # ----------------------------------------------------------------- handlers: download
    def _on_mission_request_list(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        if mtype not in self._lists:
            self._ack(peer, *src, R.MAV_MISSION_UNSUPPORTED, mtype, now_s)
            return
        count = len(self._lists[mtype])
        t = self._get(mtype)
        if t is not None and t.direction == "up":
            result = R.MAV_MISSION_ERROR if self._is_px4 else R.MAV_MISSION_DENIED
            self._ack(peer, *src, result, mtype, now_s)
            return
        if self._is_px4:
            if t is not None and not (t.next_seq in (0, t.count) and (t.sysid, t.compid) == src):
                self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
                return
            self._transfers.pop(PX4_SHARED_SLOT, None)
            if count:
                self._transfers[PX4_SHARED_SLOT] = _Transfer(
                    "down", peer, src[0], src[1], mtype, count, last_activity_s=now_s
                )
        log.info("download of the %s list: %d items", _TYPE_NAMES.get(mtype, str(mtype)), count)
        self._send(self._mav.mission_count_encode(src[0], src[1], count, mtype), peer, now_s)

    def _on_mission_request_int(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        self._px4_int_mode = True
        if self.settings.no_mission_int:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            self._ack(peer, *src, R.MAV_MISSION_UNSUPPORTED, int(msg.mission_type), now_s)
            return
        self._serve_item(msg, peer, now_s, as_float=False)

    def _on_mission_request(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        if self._is_px4:
            self._px4_int_mode = False
        elif not self.settings.no_mission_int:
            self._text_once(peer, "got MISSION_REQUEST; use MISSION_REQUEST_INT!", now_s)
        self._serve_item(msg, peer, now_s, as_float=True)

    def _serve_item(self, msg: Any, peer: PeerKey, now_s: float, as_float: bool) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        seq = int(msg.seq)
        lst = self._lists.get(mtype)
        t = self._get(mtype)
        if self._is_px4:
            if t is None:
                self._text("IGN MISSION_ITEM_REQUEST: No active transfer", now_s)
                return  # PX4 answers nothing when no download is open
            if t.direction != "down" or (t.sysid, t.compid) != src:
                self._text("Req. WP was unexpected", now_s)
                self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
                return
            if seq not in (t.next_seq, t.next_seq - 1) or seq >= t.count:
                self._end(t)
                self._text("Req. WP was unexpected", now_s)
                self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
                return
            t.next_seq = max(t.next_seq, seq + 1)
            t.last_activity_s = now_s
        elif t is not None and t.direction == "up":
            self._ack(peer, *src, R.MAV_MISSION_DENIED, mtype, now_s)
            return
        if lst is None or not 0 <= seq < len(lst):
            self._ack(peer, *src, R.MAV_MISSION_INVALID_SEQUENCE, mtype, now_s)
            return
        self._send(self._item_msg(lst[seq], src[0], src[1], as_float), peer, now_s)

    # ----------------------------------------------------------------- handlers: clear, commands
    def _on_mission_clear_all(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        slots = list(self._lists) if mtype == MissionType.ALL else [mtype]
        busy = [t for t in self._transfers.values() if self._is_px4 or t.mission_type in slots]
        for t in busy:
            if self._is_px4:
                self._text("IGN CLEAR CMD: Busy", now_s)
                return
            if (t.sysid, t.compid) != src:
                self._ack(peer, *src, R.MAV_MISSION_DENIED, mtype, now_s)
                return
        for t in busy:
            self._end(t)  # a clear from the uploading GCS cancels its upload
        if not self._is_px4 and self.flight_state == "flying" and mtype in (0, 255):
            self._ack(peer, *src, R.MAV_MISSION_ERROR, mtype, now_s)
            return
        kinds = list(self._lists) if mtype == MissionType.ALL else [mtype]
        if any(k not in self._lists for k in kinds):
            self._ack(peer, *src, R.MAV_MISSION_UNSUPPORTED, mtype, now_s)
            return
        for kind in kinds:
            self._lists[kind] = [self._home_item] if self._ap_mission(kind) else []
        log.info(
            "cleared the %s list",
            "mission, fence and rally" if mtype == 255 else _TYPE_NAMES.get(mtype, str(mtype)),
        )
        if MissionType.MISSION in kinds:
            self.current_seq = 0
        self._ack(peer, *src, R.MAV_MISSION_ACCEPTED, mtype, now_s)

    def _set_current(self, seq: int, now_s: float) -> bool:
        n = len(self._lists[MissionType.MISSION])
        if not 0 <= seq < n or (self._is_px4 and self._transfers):
            self._text("WPM: WP CURR CMD: Not in list", now_s)
            return False
        self.current_seq = seq
        if self._flight is not None:
            self._flight.seq = seq
        self._mission_current(now_s)
        return True

    def _on_mission_set_current(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        self._set_current(int(msg.seq), now_s)

    def _on_command_long(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        params = (
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            msg.param5,
            msg.param6,
            msg.param7,
        )
        self._command(msg, params, peer, now_s)

    def _on_command_int(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        # Both stacks take the commands a ground station sends for missions in either form.
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        self._command(msg, params, peer, now_s)

    def _on_set_mode(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        """The legacy SET_MODE message: no acknowledgement but the next heartbeat."""
        custom = int(msg.custom_mode)
        if self._is_px4:
            main, sub = (custom >> 16) & 0xFF, (custom >> 24) & 0xFF
        else:
            main, sub = custom, 0
        before = (self.modes.name, self.modes.armed)
        answer = self.modes.set_mode(
            int(msg.base_mode), main, sub, mission_ready=self._mission_ready(), flying=self._flying
        )
        self._after(answer, now_s, before)

    def _after(self, answer: Answer, now_s: float, before: tuple[str, bool]) -> None:
        """What follows a command: the stack's text, and a take-off when it decided one."""
        mode, armed = self.modes.name, self.modes.armed
        if (mode, armed) != before:
            log.info("%s in %s", "armed" if armed else "disarmed", mode)
        elif not answer.ok:
            log.info("refused: %s", answer.text or f"MAV_RESULT {answer.result}")
        if answer.text:
            severity = mavlink.MAV_SEVERITY_INFO if answer.ok else mavlink.MAV_SEVERITY_CRITICAL
            self._text(answer.text, now_s, severity)
        if answer.takeoff:
            self._take_off(now_s)
        self._heartbeat(now_s)  # both stacks show a new mode or arming state at once

    def _command(self, msg: Any, params: tuple[float, ...], peer: PeerKey, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.target_component not in (0, self.settings.compid):
            return
        cmd = int(msg.command)
        self.counters.commands[cmd] += 1
        before = (self.modes.name, self.modes.armed)
        p1, p2, p3 = (_finite_or_zero(v) for v in params[:3])
        answer: Answer | None = None
        reply: Any = None
        if cmd == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            ok = self._set_current(int(p1), now_s)
            answer = Answer(mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED)
        elif cmd == mavlink.MAV_CMD_MISSION_START:
            answer = self.modes.mission_start(
                int(p1),
                int(p2),
                total=len(self._lists[MissionType.MISSION]),
                mission_ready=self._mission_ready(),
                prearm_failure=self.settings.prearm_failure,
                flying=self._flying,
            )
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            answer = self.modes.set_mode(
                int(p1), int(p2), int(p3), mission_ready=self._mission_ready(), flying=self._flying
            )
        elif cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if p1 >= 1:
                answer = self.modes.arm(
                    prearm_failure=self.settings.prearm_failure,
                    mission_ready=self._mission_ready(),
                    flying=self._flying,
                )
            else:
                answer = self.modes.disarm(flying=self._flying, force=int(p2) == FORCE_DISARM_MAGIC)
        elif cmd == mavlink.MAV_CMD_GET_HOME_POSITION or (
            cmd == mavlink.MAV_CMD_REQUEST_MESSAGE and int(p1) == MSG_ID_HOME_POSITION
        ):
            answer, reply = Answer(mavlink.MAV_RESULT_ACCEPTED), self._home_position
        elif (
            cmd == mavlink.MAV_CMD_REQUEST_MESSAGE and int(p1) == MSG_ID_AUTOPILOT_VERSION
        ) or cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if not self.settings.answers_autopilot_version:
                return
            answer, reply = Answer(mavlink.MAV_RESULT_ACCEPTED), self._autopilot_version
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            answer = Answer(mavlink.MAV_RESULT_ACCEPTED)  # rates stay the stack's own
        else:
            answer = Answer(mavlink.MAV_RESULT_UNSUPPORTED)
        self._send(self._mav.command_ack_encode(cmd, answer.result, 0, 0, *src), peer, now_s)
        if reply is not None:
            reply(now_s)
        if cmd in (
            mavlink.MAV_CMD_MISSION_START,
            mavlink.MAV_CMD_DO_SET_MODE,
            mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
        ):
            self._after(answer, now_s, before)

    def _autopilot_version(self, now_s: float) -> None:
        major, minor, patch = PX4_FIRMWARE if self._is_px4 else AP_FIRMWARE
        version = (major << 24) | (minor << 16) | (patch << 8) | FIRMWARE_TYPE_OFFICIAL
        caps = AUTOPILOT_CAPABILITIES
        if not self._is_px4:
            caps |= mavlink.MAV_PROTOCOL_CAPABILITY_TERRAIN
        msg = self._mav.autopilot_version_encode(
            caps, version, 0, 0, 0, bytes(8), bytes(8), bytes(8), 0, 0, self.uid, bytes(18)
        )
        self._send(msg, None, now_s)

    # ----------------------------------------------------------------- parameters
    def _param_value(self, index: int, peer: PeerKey, now_s: float) -> None:
        name, value = self.params.at(index)
        msg = self._mav.param_value_encode(
            name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32, len(self.params), index
        )
        self._send(msg, peer, now_s)

    def _on_param_request_list(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        for index in range(len(self.params)):
            self._param_value(index, peer, now_s)

    def _on_param_request_read(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        index = int(msg.param_index)
        if index < 0:
            index = self.params.index_of(_param_name(msg.param_id))
        if 0 <= index < len(self.params):
            self._param_value(index, peer, now_s)

    def _on_param_set(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        index = self.params.set(_param_name(msg.param_id), float(msg.param_value))
        if index >= 0:  # both stacks answer a set with the value they now hold
            self._param_value(index, peer, now_s)

    def _on_heartbeat(self, msg: Any, peer: PeerKey, now_s: float) -> None:
        self._peers[peer] = now_s
