"""The only socket code: open a MAVLink link, find the vehicle, translate messages both ways.

Connection strings come in pymavlink/MAVProxy form (``udp:`` and ``udpin:`` listen, ``udpout:``
sends, ``tcp:`` dials, ``tcpin:`` listens, serial ``/dev/ttyUSB0:57600`` or ``COM3,57600``) and in
MAVSDK form (``udpin://``, ``udpout://``, ``udp://`` = listen, ``tcp://``, ``tcpin://``,
``serial:///dev/ttyUSB0:57600``). Everything the transfer machines see is a
:mod:`scoutgcs.link.messages` value from the chosen vehicle only: other systems' traffic, and
messages addressed to someone else, are dropped here.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from scoutgcs.config import (
    AUTOPILOT_COMPID,
    GCS_COMPID,
    GCS_SYSID,
    LINK_DISCOVERY_S,
    LINK_HEARTBEAT_INTERVAL_S,
    LINK_IDENTITY_WAIT_S,
    LINK_SIGNING_KEY_BYTES,
    LINK_WAIT_REPORT_S,
    LinkSettings,
)
from scoutgcs.errors import ConfigError, ConnectionFailed
from scoutgcs.link.identity import TwinWatch, VehicleIdentity, twins_refusal
from scoutgcs.link.messages import (
    MAV_CMD_REQUEST_MESSAGE,
    Ack,
    ClearAll,
    CommandAck,
    CommandLong,
    Count,
    CurrentSeq,
    FloatItem,
    ForeignTransfer,
    GlobalPosition,
    HomePosition,
    Item,
    ItemReached,
    Message,
    Request,
    RequestList,
    SetCurrent,
)
from scoutgcs.mission.items import Autopilot, MissionItem

os.environ.setdefault("MAVLINK20", "1")

MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MSG_ID_AUTOPILOT_VERSION = 148
MAVLINK2_MAGIC = 0xFD
INCOMPAT_SIGNED = 0x01
MAX_PORT = 65535
MAX_ID = 255
_HOST_PORT = re.compile(r"^(?P<host>[^:/]*):(?P<port>[^:/]+)$")
_SERIAL = re.compile(r"^(?P<dev>/dev/[^:,]+|COM\d+)[:,](?P<baud>\d+)$", re.IGNORECASE)
_MAVSDK_SCHEMES = {
    "udpin": "udpin",
    "udp": "udpin",
    "udpout": "udpout",
    "tcp": "tcp",
    "tcpout": "tcp",
    "tcpin": "tcpin",
}
_PYMAVLINK_SCHEMES = {
    "udp": "udpin",
    "udpin": "udpin",
    "udpout": "udpout",
    "tcp": "tcp",
    "tcpin": "tcpin",
}
_EXPECTED = (
    "expected udpin:HOST:PORT, udpout:HOST:PORT, udp:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, "
    "DEVICE:BAUD, or the MAVSDK forms udpin://HOST:PORT, udpout://, tcp://, serial://DEVICE:BAUD"
)


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string. ``kind`` is udpin, udpout, tcp, tcpin or serial."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def mavutil_url(self) -> str:
        """The string :func:`pymavlink.mavutil.mavlink_connection` understands."""
        if self.kind == "serial":
            return self.device
        host = self.host or ("0.0.0.0" if self.kind in ("udpin", "tcpin") else "")
        return f"{self.kind}:{host}:{self.port}"

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def _port(url: str, text: str) -> int:
    if not text.isdigit() or not 0 < int(text) <= MAX_PORT:
        raise ConnectionFailed(
            f"connection {url!r}: port {text!r} is not a number in 1..{MAX_PORT}"
        )
    return int(text)


def parse_url(url: str) -> Endpoint:
    """Parse and validate a connection string; raises :class:`ConnectionFailed` with one line."""
    text = url.strip()
    if not text:
        raise ConnectionFailed(f"connection string is empty; {_EXPECTED}")
    serial = _SERIAL.match(text.removeprefix("serial://"))
    if serial is not None:
        baud = int(serial.group("baud"))
        if baud <= 0:
            raise ConnectionFailed(f"connection {url!r}: baud rate must be > 0")
        return Endpoint("serial", device=serial.group("dev"), baud=baud)
    if text.lower().startswith("serial:"):
        raise ConnectionFailed(
            f"connection {url!r}: a serial link is serial://DEVICE:BAUD (e.g. "
            "serial:///dev/ttyUSB0:57600) or DEVICE:BAUD"
        )
    if "://" in text:
        scheme, _, rest = text.partition("://")
        kind = _MAVSDK_SCHEMES.get(scheme.lower())
    else:
        scheme, _, rest = text.partition(":")
        kind = _PYMAVLINK_SCHEMES.get(scheme.lower())
    if kind is None:
        raise ConnectionFailed(f"connection {url!r}: unknown scheme {scheme!r}; {_EXPECTED}")
    match = _HOST_PORT.match(rest)
    if match is None:
        raise ConnectionFailed(f"connection {url!r}: expected HOST:PORT after {scheme!r}")
    host = match.group("host")
    if kind in ("udpout", "tcp") and not host:
        raise ConnectionFailed(f"connection {url!r}: {kind} needs a host to send to")
    return Endpoint(kind, host=host, port=_port(url, match.group("port")))


def resolved(endpoint: Endpoint) -> str:
    """``endpoint`` with its host resolved to an IPv4 address, so that two spellings of one
    address (``localhost`` and ``127.0.0.1``) compare equal; a listening endpoint is its port."""
    import socket

    if endpoint.kind == "serial":
        return f"serial:{os.path.realpath(endpoint.device)}"
    if endpoint.kind in ("udpin", "tcpin"):
        return f"{endpoint.kind}:*:{endpoint.port}"
    try:
        infos = socket.getaddrinfo(endpoint.host, endpoint.port, socket.AF_INET)
    except (OSError, UnicodeError):
        return str(endpoint)
    host = str(infos[0][4][0]) if infos else endpoint.host
    return f"{endpoint.kind}:{host}:{endpoint.port}"


def parse_signing_key(text: str) -> bytes:
    """A MAVLink 2 signing key: 32 bytes written as 64 hex digits; raises :class:`ConfigError`."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        raise ConfigError(
            f"signing key: {text[:8]!r}... is not hexadecimal; expected "
            f"{2 * LINK_SIGNING_KEY_BYTES} hex digits"
        ) from None
    if len(key) != LINK_SIGNING_KEY_BYTES:
        raise ConfigError(
            f"signing key: {len(key)} bytes, expected {LINK_SIGNING_KEY_BYTES} "
            f"({2 * LINK_SIGNING_KEY_BYTES} hex digits)"
        )
    return key


def _check_id(name: str, value: int | None, low: int) -> None:
    if value is not None and not low <= value <= MAX_ID:
        raise ConfigError(f"{name} {value}: expected {low}..{MAX_ID}")


# MAV_TYPEs that are never the vehicle's autopilot: ground stations, companions, payloads, sensors.
NOT_AUTOPILOT_TYPES = frozenset(
    {5, 6, 18, 26, 27, 30, 31, 32, 33, 34, 36, 37, 38, 39, 40, 41, 42, 44, 48}
)
_TYPE_LABELS = {
    0: "generic", 1: "fixed wing", 2: "quadrotor", 4: "helicopter", 5: "antenna tracker",
    6: "ground station", 10: "rover", 11: "boat", 12: "submarine", 13: "hexarotor",
    14: "octorotor", 18: "companion computer", 20: "VTOL quadrotor", 26: "gimbal", 27: "ADS-B",
    30: "camera",
}  # fmt: skip
_AUTOPILOT_LABELS = {0: "generic", 3: "ArduPilot", 8: "none", 12: "PX4"}
MISSION_PROTOCOL_TYPES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_REQUEST",
        "MISSION_REQUEST_INT",
        "MISSION_ITEM",
        "MISSION_ITEM_INT",
        "MISSION_ACK",
        "MISSION_REQUEST_LIST",
        "MISSION_CLEAR_ALL",
        "MISSION_WRITE_PARTIAL_LIST",
    }
)


def is_autopilot(mav_type: int, mav_autopilot: int) -> bool:
    """A heartbeat from a flight controller (its type and autopilot fields say so)."""
    return mav_autopilot != MAV_AUTOPILOT_INVALID and mav_type not in NOT_AUTOPILOT_TYPES


def _type_label(mav_type: int) -> str:
    return _TYPE_LABELS.get(mav_type, f"MAV_TYPE {mav_type}")


def ambiguous_vehicles(endpoint: Endpoint, vehicles: Sequence[Vehicle]) -> str:
    """The one-line refusal to guess between several autopilots."""
    shown = ", ".join(
        f"sysid {v.sysid} compid {v.compid} ({v.autopilot_label}, {_type_label(v.vehicle_type)})"
        for v in vehicles[:6]
    )
    more = "" if len(vehicles) <= 6 else f" and {len(vehicles) - 6} more"
    return (
        f"connection {endpoint}: several autopilots answer: {shown}{more}; "
        "use --sysid (and --compid) to choose one"
    )


@dataclass(frozen=True)
class Vehicle:
    """The system we talk to, as its first heartbeat described it."""

    sysid: int
    compid: int
    autopilot_id: int
    """MAV_AUTOPILOT of the heartbeat (3 ArduPilot, 12 PX4, 0 generic)."""
    vehicle_type: int

    @property
    def autopilot_label(self) -> str:
        return _AUTOPILOT_LABELS.get(self.autopilot_id, f"MAV_AUTOPILOT {self.autopilot_id}")

    @property
    def autopilot(self) -> Autopilot:
        if self.autopilot_id == MAV_AUTOPILOT_ARDUPILOTMEGA:
            return Autopilot.ARDUPILOT
        if self.autopilot_id == MAV_AUTOPILOT_PX4:
            return Autopilot.PX4
        return Autopilot.GENERIC


class Connection:
    """An open MAVLink link to one vehicle. Use :func:`connect`; close it (or use ``with``)."""

    def __init__(
        self,
        endpoint: Endpoint,
        *,
        source_sysid: int = GCS_SYSID,
        source_compid: int = GCS_COMPID,
        signing_key: bytes | None = None,
    ) -> None:
        from pymavlink import mavutil

        self.endpoint = endpoint
        self.vehicle: Vehicle | None = None
        self.pinned = False
        """The vehicle was chosen by --sysid: other autopilots on the link are then ignored."""
        self.source_sysid = source_sysid
        self.source_compid = source_compid
        self.foreign_dropped = 0
        self.bad_signature_dropped = 0
        self.signing = signing_key is not None
        self.vehicle_signs = False
        """The vehicle's messages carry a MAVLink 2 signature (seen whether or not we verify)."""
        self.last_error: str | None = None
        self.listeners: list[Callable[[Any, Any], None]] = []
        """Called with every raw message from the vehicle and the pymavlink encoder, before the
        transfers see it: services beside the mission protocol (terrain) answer through it."""
        self._next_heartbeat_s = 0.0
        self._twins = TwinWatch()
        self._heartbeat_kinds: dict[tuple[int, int], tuple[int, int]] = {}
        """(MAV_TYPE, MAV_AUTOPILOT) of each autopilot heard: one autopilot never changes them."""
        self.uid = 0
        """The vehicle's AUTOPILOT_VERSION uid, once one arrived (0: none)."""
        kwargs: dict[str, Any] = {
            "source_system": source_sysid,
            "source_component": source_compid,
            "autoreconnect": False,
            "retries": 0,
        }
        if endpoint.kind == "serial":
            if not os.path.exists(endpoint.device):
                raise ConnectionFailed(f"connection {endpoint}: no such serial device")
            _require_pyserial(endpoint)
            kwargs["baud"] = endpoint.baud
        _probe_listen(endpoint)
        _silence_library()
        try:
            self._mav: Any = mavutil.mavlink_connection(endpoint.mavutil_url, **kwargs)
        except OSError as exc:
            raise ConnectionFailed(f"connection {endpoint}: {_os_reason(exc, endpoint)}") from None
        if endpoint.kind == "tcp":
            # pymavlink answers a closed peer by printing a line and reading again, forever.
            self._mav.handle_eof = self._peer_closed
            self._mav.handle_disconnect = self._peer_closed
        if signing_key is not None:
            self._mav.setup_signing(signing_key, sign_outgoing=True)

    def _peer_closed(self) -> None:
        raise ConnectionFailed(
            f"connection {self.endpoint}: the TCP peer closed the connection (is it a MAVLink "
            "endpoint, and does it take only one client at a time?)"
        )

    # -- lifecycle ---------------------------------------------------------------------------
    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._mav.close()

    def __enter__(self) -> Connection:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @staticmethod
    def now_s() -> float:
        return time.monotonic()

    # -- discovery ---------------------------------------------------------------------------
    def wait_vehicle(
        self,
        timeout_s: float,
        sysid: int | None = None,
        compid: int | None = None,
        *,
        discovery_s: float = LINK_DISCOVERY_S,
        on_wait: Callable[[float, float], None] | None = None,
    ) -> Vehicle:
        """Select the autopilot on the link (matching ``sysid``/``compid`` if given).

        Only autopilot heartbeats count (not ground stations, companions, cameras, gimbals...).
        Without ``sysid``, it listens ``discovery_s`` past the first autopilot (after asking every
        system for a heartbeat) and refuses with :class:`ConfigError` if several answer. With
        ``sysid``, the first match is taken. ``on_wait(elapsed_s, timeout_s)`` is called about
        once a second while nothing has answered yet.
        """
        started_s = self.now_s()
        deadline_s = started_s + timeout_s
        found: dict[tuple[int, int], Vehicle] = {}
        others: dict[tuple[int, int], str] = {}
        signed: dict[tuple[int, int], bool] = {}
        decide_s = math.inf
        next_wait_report_s = started_s + LINK_WAIT_REPORT_S
        self._request_heartbeats()
        while True:
            self._heartbeat_due()
            now_s = self.now_s()
            if not found and on_wait is not None and now_s >= next_wait_report_s:
                next_wait_report_s = now_s + LINK_WAIT_REPORT_S
                on_wait(now_s - started_s, timeout_s)
            remaining_s = min(deadline_s, decide_s) - now_s
            if remaining_s <= 0:
                break
            msg = self._recv_raw(min(remaining_s, LINK_HEARTBEAT_INTERVAL_S))
            if msg is None or msg.get_type() != "HEARTBEAT":
                continue
            key = (msg.get_srcSystem(), msg.get_srcComponent())
            if not is_autopilot(msg.type, msg.autopilot):
                others.setdefault(key, _type_label(msg.type))
                continue
            if (sysid is not None and key[0] != sysid) or (compid is not None and key[1] != compid):
                continue
            if key not in found:
                found[key] = Vehicle(key[0], key[1], msg.autopilot, msg.type)
                signed[key] = bool(msg.get_signed()) or _has_signature(msg)
            if sysid is not None:
                break
            decide_s = min(decide_s, self.now_s() + discovery_s)
        if len(found) > 1:
            raise ConfigError(ambiguous_vehicles(self.endpoint, list(found.values())))
        if found:
            vehicle = next(iter(found.values()))
            self._select(vehicle, pinned=sysid is not None)
            self.vehicle_signs = signed[(vehicle.sysid, vehicle.compid)]
            return vehicle
        raise ConnectionFailed(self._no_vehicle(timeout_s, sysid, compid, others))

    def _select(self, vehicle: Vehicle, *, pinned: bool) -> None:
        self.vehicle = vehicle
        self.pinned = pinned
        self._mav.target_system = vehicle.sysid
        self._mav.target_component = vehicle.compid

    def _request_heartbeats(self) -> None:
        """Ask every system for a heartbeat now (MAV_CMD_REQUEST_MESSAGE, broadcast), so that
        a second autopilot is heard within a round trip, not a heartbeat period."""
        self._heartbeat_due()
        with contextlib.suppress(OSError):
            self._mav.mav.command_long_send(0, 0, MAV_CMD_REQUEST_MESSAGE, 0, 0, 0, 0, 0, 0, 0, 0)

    def _no_vehicle(
        self,
        timeout_s: float,
        sysid: int | None,
        compid: int | None,
        others: dict[tuple[int, int], str],
    ) -> str:
        wanted = "" if sysid is None else f" from sysid {sysid}"
        wanted += "" if compid is None else f" compid {compid}"
        hint = ""
        if self.bad_signature_dropped:
            hint = (
                f" ({self.bad_signature_dropped} packets with a bad or no signature dropped: "
                "the vehicle is not signing with this --signing-key)"
            )
        elif others:
            heard = ", ".join(
                f"sysid {s} compid {c} ({t})" for (s, c), t in list(others.items())[:4]
            )
            more = "" if len(others) <= 4 else f" and {len(others) - 4} more"
            hint = f" (heard only systems that are not autopilots: {heard}{more})"
        within = f"within {timeout_s:g} s"
        return f"connection {self.endpoint}: no vehicle heartbeat{wanted} {within}{hint}"

    # -- I/O ---------------------------------------------------------------------------------
    def _heartbeat_due(self) -> None:
        now_s = self.now_s()
        if now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + LINK_HEARTBEAT_INTERVAL_S
            self._mav.mav.heartbeat_send(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _recv_raw(self, timeout_s: float) -> Any:
        """One decoded pymavlink message, or None when ``timeout_s`` passes without one."""
        from pymavlink import mavutil

        deadline_s = self.now_s() + timeout_s
        while True:
            try:
                msg = self._mav.recv_msg()
            except mavutil.mavlink.MAVError:
                self.bad_signature_dropped += 1
                continue
            except OSError as exc:
                reason = exc.strerror or str(exc)
                raise ConnectionFailed(f"connection {self.endpoint}: {reason}") from None
            if msg is not None:
                if msg.get_type() == "BAD_DATA":
                    if "signature" in str(getattr(msg, "reason", "")):
                        self.bad_signature_dropped += 1
                    continue
                self._watch_identity(msg)
                return msg
            remaining_s = deadline_s - self.now_s()
            if remaining_s <= 0:
                return None
            self._mav.select(remaining_s)

    def _watch_identity(self, raw: Any) -> None:
        """Refuse when one autopilot id is answered by more than one system (identity.py)."""
        key = (raw.get_srcSystem(), raw.get_srcComponent())
        if key == (self.source_sysid, self.source_compid):
            return  # our own packets echoed by a router
        kind = raw.get_type()
        if kind == "HEARTBEAT" and is_autopilot(raw.type, raw.autopilot):
            seen = self._heartbeat_kinds.setdefault(key, (raw.type, raw.autopilot))
            if seen != (raw.type, raw.autopilot):
                first = Vehicle(key[0], key[1], seen[1], seen[0])
                now = Vehicle(key[0], key[1], raw.autopilot, raw.type)
                raise ConfigError(
                    twins_refusal(
                        str(self.endpoint),
                        key,
                        f"its heartbeats say both {first.autopilot_label} "
                        f"{_type_label(first.vehicle_type)} and {now.autopilot_label} "
                        f"{_type_label(now.vehicle_type)}",
                    )
                )
        vehicle_key = None if self.vehicle is None else (self.vehicle.sysid, self.vehicle.compid)
        if kind == "AUTOPILOT_VERSION" and key == vehicle_key:
            self.uid = int(raw.uid) or int.from_bytes(bytes(raw.uid2), "big")
        watched = key in self._heartbeat_kinds if vehicle_key is None else key == vehicle_key
        if self._twins.see(key, raw.get_seq(), _fingerprint(raw)) and watched:
            raise ConfigError(twins_refusal(str(self.endpoint), key, self._twins.evidence(key)))

    def identity(self, wait_s: float = LINK_IDENTITY_WAIT_S) -> VehicleIdentity:
        """Who the selected vehicle is: its ids, its AUTOPILOT_VERSION uid (asked for with
        MAV_CMD_REQUEST_MESSAGE and awaited ``wait_s``; 0 if it sends none) and the resolved
        address of this link."""
        vehicle = self._selected()
        if not self.uid:
            self.send(CommandLong(MAV_CMD_REQUEST_MESSAGE, float(MSG_ID_AUTOPILOT_VERSION)))
            deadline_s = self.now_s() + wait_s
            while not self.uid and (left_s := deadline_s - self.now_s()) > 0:
                self._heartbeat_due()
                self._recv_raw(min(left_s, LINK_HEARTBEAT_INTERVAL_S))
        return VehicleIdentity(vehicle.sysid, vehicle.compid, self.uid, resolved(self.endpoint))

    def recv(self, timeout_s: float) -> Message | None:
        """The next mission-protocol message from the selected vehicle, or None on timeout."""
        vehicle = self._selected()
        deadline_s = self.now_s() + max(0.0, timeout_s)
        while True:
            self._heartbeat_due()
            remaining_s = deadline_s - self.now_s()
            raw = self._recv_raw(max(0.0, min(remaining_s, LINK_HEARTBEAT_INTERVAL_S)))
            if raw is None:
                if self.now_s() >= deadline_s:
                    return None
                continue
            if raw.get_srcSystem() != vehicle.sysid or raw.get_srcComponent() != vehicle.compid:
                self._watch_foreign(raw)
                self.foreign_dropped += 1
                foreign = self._other_station(raw, vehicle)
                if foreign is not None:
                    return foreign
                continue
            self.vehicle_signs = self.vehicle_signs or bool(raw.get_signed()) or _has_signature(raw)
            target = getattr(raw, "target_system", 0)
            target_comp = getattr(raw, "target_component", 0)
            if target not in (0, self.source_sysid) or (
                target == self.source_sysid and target_comp not in (0, self.source_compid)
            ):
                self.foreign_dropped += 1
                if raw.get_type() in MISSION_PROTOCOL_TYPES:
                    return ForeignTransfer(
                        f"the vehicle sent {raw.get_type()} to sysid {target} compid "
                        f"{target_comp}, not to us (sysid {self.source_sysid} compid "
                        f"{self.source_compid})"
                    )
                continue
            for listener in self.listeners:
                listener(raw, self._mav.mav)
            msg = decode(raw)
            if msg is not None:
                return msg

    def _other_station(self, raw: Any, vehicle: Vehicle) -> ForeignTransfer | None:
        """Another station's mission-protocol message to our vehicle (seen on a shared link)."""
        if raw.get_type() not in MISSION_PROTOCOL_TYPES:
            return None
        if getattr(raw, "target_system", -1) != vehicle.sysid:
            return None
        src = (raw.get_srcSystem(), raw.get_srcComponent())
        if src == (self.source_sysid, self.source_compid):
            return None  # our own message echoed back by a router
        return ForeignTransfer(f"sysid {src[0]} compid {src[1]} sent the vehicle {raw.get_type()}")

    def _watch_foreign(self, raw: Any) -> None:
        """A second autopilot heard mid-command: refuse to guess which one was meant."""
        if (
            self.pinned
            or raw.get_type() != "HEARTBEAT"
            or not is_autopilot(raw.type, raw.autopilot)
        ):
            return
        vehicle = self._selected()
        other = Vehicle(raw.get_srcSystem(), raw.get_srcComponent(), raw.autopilot, raw.type)
        raise ConfigError(ambiguous_vehicles(self.endpoint, [vehicle, other]))

    def send(self, msg: Message) -> None:
        """Encode and send one message to the selected vehicle."""
        vehicle = self._selected()
        encode(self._mav.mav, msg, vehicle.sysid, vehicle.compid)

    def _selected(self) -> Vehicle:
        if self.vehicle is None:
            raise ConnectionFailed(f"connection {self.endpoint}: no vehicle selected yet")
        return self.vehicle


def _fingerprint(raw: Any) -> object:
    """What tells a copy of a packet from a new one: its type and its checksum."""
    try:
        return (raw.get_msgId(), raw.get_crc())
    except (AttributeError, TypeError):
        return None


def _has_signature(raw: Any) -> bool:
    """A MAVLink 2 frame with the signed flag, which pymavlink leaves unchecked without a key."""
    try:
        header = raw.get_msgbuf()
    except (AttributeError, TypeError):
        return False
    return len(header) > 2 and header[0] == MAVLINK2_MAGIC and bool(header[2] & INCOMPAT_SIGNED)


_LIBRARY_LOG = logging.getLogger("scoutgcs.link.pymavlink")


def _library_print(*args: object, **_kwargs: object) -> None:
    _LIBRARY_LOG.debug(" ".join(str(a) for a in args))


def _silence_library() -> None:
    """pymavlink prints its own notices (a closed TCP peer, reconnect attempts) on stdout, where
    they would break ``--json``: route its module's ``print`` to a debug log instead."""
    from pymavlink import mavutil

    mavutil.print = _library_print  # type: ignore[attr-defined]  # shadows the builtin


def _require_pyserial(endpoint: Endpoint) -> None:
    """pymavlink imports pyserial only when a serial link opens; say so instead of a traceback."""
    import importlib.util

    if importlib.util.find_spec("serial") is None:
        raise ConnectionFailed(
            f"connection {endpoint}: serial links need the pyserial package "
            "(pip install pyserial), which is not installed"
        )


def _probe_listen(endpoint: Endpoint) -> None:
    """Bind the listening port once ourselves: pymavlink leaks its socket when a bind fails."""
    import socket

    if endpoint.kind not in ("udpin", "tcpin"):
        return
    kind = socket.SOCK_DGRAM if endpoint.kind == "udpin" else socket.SOCK_STREAM
    with socket.socket(socket.AF_INET, kind) as probe:
        try:
            probe.bind((endpoint.host or "0.0.0.0", endpoint.port))
        except OSError as exc:
            raise ConnectionFailed(f"connection {endpoint}: {_os_reason(exc, endpoint)}") from None


def _os_reason(exc: OSError, endpoint: Endpoint) -> str:
    import errno

    if exc.errno == errno.EADDRINUSE:
        return f"cannot listen: port {endpoint.port} is already in use"
    if exc.errno == errno.ECONNREFUSED:
        return "connection refused (nothing listens there)"
    if exc.errno == errno.EADDRNOTAVAIL:
        return f"address {endpoint.host} is not available on this machine"
    return str(exc.strerror or exc)


def connect(
    url: str,
    *,
    sysid: int | None = None,
    compid: int | None = None,
    signing_key: bytes | str | None = None,
    timeout_s: float | None = None,
    source_sysid: int = GCS_SYSID,
    source_compid: int = GCS_COMPID,
    on_wait: Callable[[float, float], None] | None = None,
) -> Connection:
    """Open ``url`` and wait up to ``timeout_s`` (default: LinkSettings) for a vehicle heartbeat.

    Raises :class:`ConnectionFailed` (bad URL, port in use, no heartbeat) or :class:`ConfigError`
    (ids out of range, malformed signing key), each with one line naming the problem.
    """
    _check_id("sysid", sysid, 1)
    _check_id("compid", compid, 0)
    _check_id("source sysid", source_sysid, 1)
    _check_id("source compid", source_compid, 0)
    if timeout_s is None:
        timeout_s = LinkSettings().heartbeat_timeout_s
    if not timeout_s > 0:
        raise ConfigError(f"timeout {timeout_s}: expected > 0 s")
    key = parse_signing_key(signing_key) if isinstance(signing_key, str) else signing_key
    if key is not None and len(key) != LINK_SIGNING_KEY_BYTES:
        raise ConfigError(f"signing key: {len(key)} bytes, expected {LINK_SIGNING_KEY_BYTES}")
    conn = Connection(
        parse_url(url), source_sysid=source_sysid, source_compid=source_compid, signing_key=key
    )
    try:
        conn.wait_vehicle(timeout_s, sysid=sysid, compid=compid, on_wait=on_wait)
    except BaseException:
        conn.close()
        raise
    return conn


# -- translation between pymavlink objects and sans-IO messages --------------------------------


def decode(raw: Any) -> Message | None:
    """A pymavlink message as a sans-IO value (None for everything the transfers do not use)."""
    kind = raw.get_type()
    if kind == "MISSION_REQUEST_INT":
        return Request(raw.seq, raw.mission_type, int_form=True)
    if kind == "MISSION_REQUEST":
        return Request(raw.seq, raw.mission_type, int_form=False)
    if kind == "MISSION_ACK":
        return Ack(raw.type, raw.mission_type)
    if kind == "MISSION_COUNT":
        return Count(raw.count, raw.mission_type)
    if kind == "MISSION_ITEM_INT":
        return Item(MissionItem.from_wire(raw))
    if kind == "MISSION_ITEM":
        return FloatItem(raw.seq, raw.mission_type)
    if kind == "MISSION_CURRENT":
        return CurrentSeq(
            raw.seq, int(getattr(raw, "mission_state", 0)), int(getattr(raw, "total", 0))
        )
    if kind == "MISSION_ITEM_REACHED":
        return ItemReached(raw.seq)
    if kind == "GLOBAL_POSITION_INT":
        return GlobalPosition(raw.lat, raw.lon, raw.relative_alt / 1000.0)
    if kind == "COMMAND_ACK":
        return CommandAck(raw.command, raw.result)
    if kind == "HOME_POSITION":
        return HomePosition(raw.latitude, raw.longitude, raw.altitude / 1000.0)
    return None


def encode(mav: Any, msg: Message, target_sysid: int, target_compid: int) -> None:
    """Send ``msg`` through a pymavlink ``MAVLink`` object, addressed to the vehicle."""
    ts, tc = target_sysid, target_compid or AUTOPILOT_COMPID
    if isinstance(msg, Item):
        i = msg.item
        mav.mission_item_int_send(
            ts, tc, i.seq, i.frame, i.command, i.current, i.autocontinue,
            i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z, i.mission_type,
        )  # fmt: skip
    elif isinstance(msg, Count):
        mav.mission_count_send(ts, tc, msg.count, msg.mission_type)
    elif isinstance(msg, Request):
        mav.mission_request_int_send(ts, tc, msg.seq, msg.mission_type)
    elif isinstance(msg, Ack):
        mav.mission_ack_send(ts, tc, msg.result, msg.mission_type)
    elif isinstance(msg, RequestList):
        mav.mission_request_list_send(ts, tc, msg.mission_type)
    elif isinstance(msg, ClearAll):
        mav.mission_clear_all_send(ts, tc, msg.mission_type)
    elif isinstance(msg, SetCurrent):
        mav.mission_set_current_send(ts, tc, msg.seq)
    elif isinstance(msg, CommandLong):
        mav.command_long_send(ts, tc, msg.command, 0, msg.param1, 0, 0, 0, 0, 0, 0)
    else:
        raise TypeError(f"cannot send {type(msg).__name__} to a vehicle")
