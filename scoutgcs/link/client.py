"""Upload, download, clear and set-current over a :class:`Connection`, and verify by readback.

This is the thin driver between the sans-IO machines (:mod:`scoutgcs.link.transfer`) and the
socket (:mod:`scoutgcs.link.connection`). An upload counts as done only when the vehicle ACCEPTED
it *and* a fresh download matches what was sent under the readback rules (A8); anything else
raises :class:`TransferFailed` with the machine's diagnosis.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

from scoutgcs.config import LinkSettings
from scoutgcs.errors import ConfigError, TransferFailed
from scoutgcs.link.connection import Connection
from scoutgcs.link.messages import (
    MAV_CMD_REQUEST_MESSAGE,
    MSG_ID_HOME_POSITION,
    Ack,
    CommandLong,
    CurrentSeq,
    HomePosition,
    Item,
    Message,
    MissionResult,
)
from scoutgcs.link.readback import Readback, Storage, compare_readback
from scoutgcs.link.transfer import (
    Clear,
    Download,
    RttEstimator,
    SetCurrentItem,
    TransferMachine,
    TransferStatus,
    Upload,
)
from scoutgcs.link.traps import BUSY_ADVICE, BUSY_HINT
from scoutgcs.mission.items import Autopilot, Mission, MissionItem, MissionType, e72deg
from scoutgcs.mission.retarget import HomeDegM, retarget
from scoutgcs.wording import counted

ProgressCallback = Callable[[str, int, int], None]
"""``progress(stage, done, total)``: stage is e.g. ``upload mission`` or ``verify fence``."""

_UPLOADABLE = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)
_M = TypeVar("_M", bound=TransferMachine)


@dataclass
class ListReport:
    """What happened to one list (mission, fence or rally)."""

    mission_type: str
    items: int
    attempts: int = 0
    upload_s: float = 0.0
    verify_s: float = 0.0
    verified: bool = False
    cleared: bool = False
    sent: int = 0
    received: int = 0
    retried: int = 0
    warnings: list[str] = field(default_factory=list)
    readback_notes: list[str] = field(default_factory=list)
    """Fields the vehicle normalised or does not store, as its stack is known to (not failures)."""


@dataclass
class UploadReport:
    """Summary of :func:`upload`; ``to_json()`` is what ``scoutgcs upload --json`` prints."""

    vehicle_sysid: int
    vehicle_compid: int
    autopilot: str
    lists: list[ListReport] = field(default_factory=list)
    duration_s: float = 0.0
    rtt_s: float | None = None
    changes: list[str] = field(default_factory=list)
    """What was changed to fit the vehicle (retargeting, current flag, the home used)."""

    @property
    def items(self) -> int:
        return sum(r.items for r in self.lists)

    def to_json(self) -> dict[str, Any]:
        return {
            "ok": True,
            "vehicle": {"sysid": self.vehicle_sysid, "compid": self.vehicle_compid},
            "autopilot": self.autopilot,
            "items": self.items,
            "duration_s": round(self.duration_s, 4),
            "rtt_s": None if self.rtt_s is None else round(self.rtt_s, 5),
            "lists": [dataclasses.asdict(r) for r in self.lists],
            "changes": list(self.changes),
        }


class Session:
    """Per-connection state the transfers share: settings, the round-trip estimate, the deadline.

    ``deadline_s`` (on the connection's monotonic clock) bounds everything run in the session:
    a transfer still running then is cancelled and fails naming where it stood, so a command's
    ``--timeout`` holds however slowly the vehicle answers.
    """

    def __init__(
        self,
        conn: Connection,
        settings: LinkSettings | None = None,
        *,
        deadline_s: float = math.inf,
        timeout_s: float | None = None,
    ) -> None:
        self.conn = conn
        self.settings = settings if settings is not None else LinkSettings()
        self.rtt = RttEstimator(self.settings)
        self.deadline_s = deadline_s
        self.timeout_s = timeout_s
        """The user's bound (for the message), when the deadline came from one."""
        self.mission_totals: list[tuple[float, int]] = []
        """(time, total) of each MISSION_CURRENT that carried an item count."""
        self.pending_final_ack: tuple[int, int] | None = None
        """(mission_type, count) of the last finished download: its final ACK may be lost."""
        self.home: HomeDegM | None = None
        """The vehicle's last HOME_POSITION (lat_deg, lon_deg, alt_amsl_m), once one is seen."""

    def _note(self, msg: object) -> None:
        if isinstance(msg, HomePosition):
            self.home = (e72deg(msg.lat_e7), e72deg(msg.lon_e7), msg.alt_amsl_m)

    @property
    def autopilot(self) -> Autopilot:
        return self.conn.vehicle.autopilot if self.conn.vehicle else Autopilot.GENERIC

    def run(self, machine: _M, progress: Callable[[_M], None] | None = None) -> _M:
        """Drive ``machine`` to completion over the connection."""
        conn = self.conn
        for msg in machine.start(conn.now_s()):
            conn.send(msg)
        try:
            while not machine.done:
                if conn.now_s() >= self.deadline_s:
                    for msg in machine.expire(conn.now_s(), self._expired_reason()):
                        conn.send(msg)
                    break
                wait_s = min(machine.deadline_s, self.deadline_s) - conn.now_s()
                incoming = conn.recv(wait_s) if wait_s > 0 else None
                self._note(incoming)
                now_s = conn.now_s()
                out = machine.receive(incoming, now_s) if incoming is not None else []
                if isinstance(incoming, CurrentSeq) and incoming.total > 0:
                    self.mission_totals.append((now_s, incoming.total))
                if incoming is not None and not out:
                    out = self._answer_stale(incoming)
                out += machine.poll(now_s)
                for msg in out:
                    conn.send(msg)
                if progress is not None and incoming is not None:
                    progress(machine)
        except BaseException:
            for msg in machine.cancel(conn.now_s()):
                conn.send(msg)
            raise
        return machine

    def _expired_reason(self) -> str:
        bound = f"--timeout of {self.timeout_s:g} s" if self.timeout_s else "deadline"
        return f"the command's {bound} ran out (raise --timeout for a slow link)"

    def _answer_stale(self, msg: Message) -> list[Message]:
        """Re-send the final ACK of the previous download when the vehicle re-sends its last item
        (PX4 keeps the download open, busy, until that ACK or its 5 s timeout)."""
        pending = self.pending_final_ack
        if (
            pending is not None
            and isinstance(msg, Item)
            and (msg.item.mission_type, msg.item.seq + 1) == pending
        ):
            return [Ack(MissionResult.ACCEPTED, pending[0])]
        return []


def _session(conn: Connection | Session, settings: LinkSettings | None) -> Session:
    if isinstance(conn, Session):
        return conn
    return Session(conn, settings)


def vehicle_home(
    conn: Connection | Session, *, settings: LinkSettings | None = None
) -> HomeDegM | None:
    """The vehicle's HOME_POSITION: the last one seen, else asked for (MAV_CMD_REQUEST_MESSAGE)
    and awaited for ``home_wait_s``; None when the vehicle sends none (a generic peer)."""
    session = _session(conn, settings)
    if session.home is not None:
        return session.home
    link = session.conn
    link.send(CommandLong(MAV_CMD_REQUEST_MESSAGE, float(MSG_ID_HOME_POSITION)))
    deadline_s = link.now_s() + session.settings.home_wait_s
    while session.home is None and (left_s := deadline_s - link.now_s()) > 0:
        session._note(link.recv(left_s))
    return session.home


def _silence_hint(session: Session, diagnosis: object) -> str:
    """Why a vehicle whose heartbeats arrive may say nothing to us (protocol.md A11)."""
    if diagnosis is None or getattr(diagnosis, "last_vehicle_message", "") is not None:
        return ""
    if getattr(diagnosis, "expired", False):
        return ""  # our own deadline ended it: the vehicle's silence proves nothing
    conn = session.conn
    if conn.vehicle_signs and not conn.signing:
        return (
            "; the vehicle signs its messages (MAVLink 2 signing) but no --signing-key was given: "
            "it drops unsigned packets without a word"
        )
    return (
        "; its heartbeats arrive but nothing else does: a one-way link, or a MAVLink 2 signing "
        "mismatch (that looks like a lossy link)"
    )


def _failed(machine: TransferMachine, session: Session) -> TransferFailed:
    return TransferFailed(f"{machine.diagnosis}{_silence_hint(session, machine.diagnosis)}")


def _window(session: Session) -> int:
    """Pipelined requests only where the stack is known to take them (ArduPilot, as MAVProxy does).

    PX4 answers a request for anything but seq or seq-1 with an error; MAVSDK's server ignores
    look-ahead requests and counts every repeated request against one shared retry budget.
    """
    if session.autopilot == Autopilot.ARDUPILOT:
        return session.settings.download_window
    return 1


def download(
    conn: Connection | Session,
    mission_type: int = MissionType.MISSION,
    *,
    settings: LinkSettings | None = None,
    progress: ProgressCallback | None = None,
) -> list[MissionItem]:
    """The vehicle's ``mission_type`` list, exactly as it sent it (ArduPilot: home at seq 0)."""
    session = _session(conn, settings)
    name = MissionType(mission_type).name.lower()

    def report(m: Download) -> None:
        if progress is not None and m.n_items > 0:
            progress(f"download {name}", m.received_count, m.n_items)

    attempts = session.settings.download_attempts
    session.pending_final_ack = None
    for attempt in range(1, attempts + 1):
        machine = Download(mission_type, session.settings, session.rtt, window=_window(session))
        session.run(machine, report)
        if machine.status is TransferStatus.SUCCEEDED:
            session.pending_final_ack = (int(mission_type), machine.n_items)
            return list(machine.items)
        diagnosis = machine.diagnosis
        if diagnosis is None or not diagnosis.retryable or attempt == attempts:
            suffix = f" (attempt {attempt} of {attempts})" if attempt > 1 else ""
            raise TransferFailed(f"{diagnosis}{_silence_hint(session, diagnosis)}{suffix}")
    raise AssertionError("unreachable")


def count_held(
    conn: Connection | Session,
    mission_type: int = MissionType.MISSION,
    *,
    settings: LinkSettings | None = None,
) -> int:
    """How many items of ``mission_type`` the vehicle holds: its COUNT for a download, which is
    then closed at once (ArduPilot counts its home as a mission item)."""
    session = _session(conn, settings)
    attempts = session.settings.download_attempts
    session.pending_final_ack = None
    for attempt in range(1, attempts + 1):
        machine = Download(mission_type, session.settings, session.rtt, count_only=True)
        session.run(machine)
        if machine.status is TransferStatus.SUCCEEDED:
            # Its closing ACK may be lost too: a busy PX4 then gets it again (_wait_until_idle).
            session.pending_final_ack = (int(mission_type), machine.n_items)
            return machine.n_items
        diagnosis = machine.diagnosis
        if diagnosis is None or not diagnosis.retryable or attempt == attempts:
            raise TransferFailed(f"{diagnosis}{_silence_hint(session, diagnosis)}")
    raise AssertionError("unreachable")


def _empty_count(session: Session, mission_type: int) -> int:
    """The most items an empty list reads back with: ArduPilot's mission keeps its home."""
    ardupilot = session.autopilot == Autopilot.ARDUPILOT
    return 1 if ardupilot and mission_type == MissionType.MISSION else 0


def clear(
    conn: Connection | Session,
    mission_type: int = MissionType.MISSION,
    *,
    settings: LinkSettings | None = None,
    warnings: list[str] | None = None,
    verify: bool = True,
) -> None:
    """MISSION_CLEAR_ALL for ``mission_type`` (255 clears all three lists), then (``verify``)
    a count of each cleared list: an ACK alone does not show that the vehicle dropped anything.

    PX4 ignores a clear without a word while any transfer is open (e.g. our last download whose
    final ACK was lost), so on PX4 an unanswered clear is retried the way a busy count is
    (:func:`_wait_until_idle`, at most ``busy_retries`` times). ``warnings`` collects what that
    did, for the caller's report.
    """
    session = _session(conn, settings)
    busy_left = session.settings.busy_retries
    while True:
        machine = session.run(Clear(mission_type, session.settings, session.rtt))
        if machine.status is TransferStatus.SUCCEEDED:
            if verify:
                _check_cleared(session, mission_type)
            return
        diagnosis = machine.diagnosis
        if busy_left > 0 and session.autopilot == Autopilot.PX4 and diagnosis is not None:
            busy_left -= 1
            _wait_until_idle(session, warnings if warnings is not None else [], diagnosis.reason)
            continue
        unanswered = (
            diagnosis is not None
            and diagnosis.last_vehicle_message is None
            and not diagnosis.expired
        )
        if session.autopilot == Autopilot.PX4 and unanswered:
            raise TransferFailed(
                f"{diagnosis}; PX4 ignores a clear without a word while a mission transfer "
                f"is open on it: most likely {BUSY_HINT}; {BUSY_ADVICE}"
            )
        raise _failed(machine, session)


def _check_cleared(session: Session, mission_type: int) -> None:
    kinds = _UPLOADABLE if mission_type == MissionType.ALL else (MissionType(mission_type),)
    for kind in kinds:
        held = count_held(session, kind)
        if held > _empty_count(session, kind):
            name = kind.name.lower()
            home = " besides its home" if _empty_count(session, kind) else ""
            raise TransferFailed(
                f"clear of the {name} list not verified: the vehicle ACCEPTED the clear but "
                f"still holds {counted(held - _empty_count(session, kind), name + ' item')}"
                f"{home}; check with scoutgcs download, then clear again or upload over it"
            )


def set_current(
    conn: Connection | Session, seq: int, *, settings: LinkSettings | None = None
) -> None:
    """Make mission item ``seq`` the active one, confirmed by MISSION_CURRENT."""
    session = _session(conn, settings)
    machine = session.run(SetCurrentItem(seq, session.settings, session.rtt))
    if machine.status is not TransferStatus.SUCCEEDED:
        raise _failed(machine, session)


def fit_to_vehicle(session: Session, mission: Mission) -> tuple[Mission, list[str]]:
    """``mission`` in the connected vehicle's conventions (:func:`retarget`), and what changed.

    A generic peer (MAVSDK's server, a simulator) keeps the file's convention. A missing home on
    the way to ArduPilot is the vehicle's HOME_POSITION when it sends one, else the first
    positioned item; the notes say which.
    """
    vehicle = session.autopilot
    target = vehicle if vehicle in (Autopilot.ARDUPILOT, Autopilot.PX4) else mission.autopilot
    home = None
    if target == Autopilot.ARDUPILOT and mission.autopilot != target and not mission.has_home:
        home = vehicle_home(session)
    fitted, changes = retarget(mission, target, vehicle_home=home)
    if mission.autopilot != target:
        changes.insert(0, f"retargeted from {mission.autopilot.name} to {target.name}")
    return fitted, changes


def _upload_list(
    session: Session,
    items: Sequence[MissionItem],
    kind: MissionType,
    report: ListReport,
    progress: ProgressCallback | None,
    probe: Callable[[str], Readback | None] | None = None,
) -> Readback | None:
    """Upload one list, restarting after retryable failures. Returns what settled a lost final
    ACK (``probe(reason)``: the readback, or an empty one after a count); None when the
    vehicle's ACK confirmed it."""
    name = kind.name.lower()
    attempts = session.settings.upload_attempts
    busy_left = session.settings.busy_retries
    attempt = 0
    while True:
        attempt += 1
        report.attempts = attempt
        machine = Upload(items, kind, session.settings, session.rtt)

        def tick(m: Upload) -> None:
            if progress is not None:
                progress(f"upload {name}", m.stored, m.n_items)

        session.run(machine, tick)
        report.sent += machine.stats.sent
        report.received += machine.stats.received
        report.retried += machine.stats.retried
        report.upload_s += machine.duration_s
        report.warnings.extend(collapse_warnings(machine.warnings))
        if machine.status is TransferStatus.SUCCEEDED:
            return None
        diagnosis = machine.diagnosis
        if diagnosis is not None and diagnosis.unconfirmed and probe is not None:
            # Restarting costs a whole upload; reading back costs the same as the verify we owe,
            # and without a verify one count query settles it.
            result = probe(diagnosis.reason)
            if result is not None:
                return result
        if diagnosis is not None and diagnosis.busy and busy_left > 0:
            busy_left -= 1
            _wait_until_idle(session, report.warnings, diagnosis.reason)
            attempt -= 1  # a busy refusal stored nothing: it does not use up an attempt
            continue
        if diagnosis is not None and diagnosis.busy:
            retries = session.settings.busy_retries
            raise TransferFailed(
                f"{diagnosis} (still busy after {retries} retries): {BUSY_HINT}; {BUSY_ADVICE}"
            )
        if diagnosis is None or not diagnosis.retryable or attempt >= attempts:
            suffix = f" (attempt {attempt} of {attempts})" if attempt > 1 else ""
            raise TransferFailed(f"{diagnosis}{_silence_hint(session, diagnosis)}{suffix}")
        # Tell the vehicle to drop the half-done transfer before restarting (PX4 needs it).
        session.conn.send(Ack(MissionResult.OPERATION_CANCELLED, kind))
        report.warnings.append(f"attempt {attempt} failed ({diagnosis.reason}); restarting")


def _wait_until_idle(session: Session, warnings: list[str], reason: str) -> None:
    """A busy vehicle: close our own previous download if that is what keeps it busy (its final
    ACK was lost), else wait out the vehicle's operation timeout (PX4: 5 s) before retrying."""
    pending = session.pending_final_ack
    if pending is not None:
        session.pending_final_ack = None
        session.conn.send(Ack(MissionResult.ACCEPTED, pending[0]))
        warnings.append(f"{reason}; re-sent the final ACK of our last download, retrying")
        wait_s = session.rtt.timeout_s()
    else:
        warnings.append(
            f"{reason}: {BUSY_HINT}; retrying after the vehicle's "
            f"{session.settings.busy_wait_s:g} s timeout"
        )
        wait_s = session.settings.busy_wait_s
    conn = session.conn
    until_s = min(conn.now_s() + wait_s, session.deadline_s)
    while conn.now_s() < until_s:
        conn.recv(until_s - conn.now_s())


def upload(
    conn: Connection | Session,
    mission: Mission,
    mission_types: Sequence[int] = (MissionType.MISSION,),
    *,
    verify: bool = True,
    settings: LinkSettings | None = None,
    progress: ProgressCallback | None = None,
) -> UploadReport:
    """Put ``mission``'s lists on the vehicle and (by default) prove it by downloading them.

    ``mission_types`` may hold MISSION, FENCE, RALLY or ALL. With ALL, an empty list is cleared on
    the vehicle so that it ends up holding exactly the file; a single named type that is empty is
    refused. The mission list is first fitted to the vehicle's conventions
    (:func:`fit_to_vehicle`); ``changes`` in the report says what that changed. Raises
    :class:`TransferFailed` (with the diagnosis) unless every list was ACCEPTED and,
    with ``verify``, reads back equal.
    """
    session = _session(conn, settings)
    vehicle = session.conn._selected()
    kinds = _expand_types(mission_types)
    started_s = session.conn.now_s()
    out = UploadReport(vehicle.sysid, vehicle.compid, vehicle.autopilot.name.lower())
    if any(kind == MissionType.MISSION for kind, _ in kinds):
        mission, out.changes = fit_to_vehicle(session, mission)
    stack = vehicle.autopilot
    if stack == Autopilot.GENERIC and mission.autopilot == Autopilot.ARDUPILOT:
        stack = Autopilot.ARDUPILOT  # a generic peer stores seq 0 verbatim; skipping it is harmless
    storage = Storage(stack, vehicle.vehicle_type)
    for kind, clear_if_empty in kinds:
        items = mission.items_of(kind)
        report = ListReport(kind.name.lower(), len(items))
        out.lists.append(report)
        if not items and clear_if_empty:
            clear(session, kind, warnings=report.warnings, verify=verify)
            report.cleared = True
            report.verified = verify  # the count read back 0 (ArduPilot's mission: its home)
            continue

        def read_back(
            items: Sequence[MissionItem] = items,
            kind: MissionType = kind,
            report: ListReport = report,
        ) -> Readback:
            started_s = session.conn.now_s()
            got = download(session, kind, progress=_renamed(progress, "verify"))
            report.verify_s += session.conn.now_s() - started_s
            return compare_readback(items, got, storage, kind)

        def probe(
            reason: str,
            items: Sequence[MissionItem] = items,
            kind: MissionType = kind,
            report: ListReport = report,
        ) -> Readback | None:
            try:
                if verify:
                    result = read_back(items, kind, report)
                    settled = result.verified
                    how = "the readback shows it holds the list"
                else:
                    held = count_held(session, kind)
                    result, settled = Readback(), held == len(items)
                    how = f"it reports {held} items (a count, not a readback of their contents)"
            except TransferFailed:
                return None
            if not settled:
                return None
            report.warnings.append(f"the vehicle's final ACK never came ({reason}); {how}")
            return result

        early = _upload_list(session, items, kind, report, progress, probe)
        accepted_s = session.conn.now_s()
        if verify:
            result = early if early is not None else read_back()
            diffs = result.differences
            if diffs:
                shown = "; ".join(diffs[:3]) + ("" if len(diffs) <= 3 else f"; +{len(diffs) - 3}")
                raise TransferFailed(
                    f"verify of the {kind.name.lower()} list failed: the vehicle ACCEPTED the "
                    f"upload but reads back differently: {shown}"
                )
            if kind == MissionType.MISSION:
                _check_mission_total(session, len(items), stack, accepted_s)
            report.readback_notes = result.notes
            report.verified = True
    out.duration_s = session.conn.now_s() - started_s
    out.rtt_s = session.rtt.srtt_s
    return out


def _check_mission_total(session: Session, sent: int, stack: Autopilot, accepted_s: float) -> None:
    """The vehicle's own count (MISSION_CURRENT.total) after our ACK must be our mission's.

    A different total means the mission changed after we finished: another ground station
    uploaded or cleared. ArduPilot may count its home item or not, so both are accepted there.
    """
    expected = {sent, sent - 1} if stack == Autopilot.ARDUPILOT else {sent}
    for seen_s, total in session.mission_totals:
        if seen_s > accepted_s and total not in expected:
            raise TransferFailed(
                f"the vehicle reported {total} mission items (MISSION_CURRENT) after accepting "
                f"our {sent}: another ground station changed its mission; check with "
                "scoutgcs download"
            )


def _renamed(progress: ProgressCallback | None, verb: str) -> ProgressCallback | None:
    if progress is None:
        return None

    def inner(stage: str, done: int, total: int) -> None:
        progress(stage.replace("download", verb, 1), done, total)

    return inner


def _expand_types(mission_types: Sequence[int]) -> list[tuple[MissionType, bool]]:
    if not mission_types:
        raise ConfigError("mission types: expected at least one of mission, fence, rally, all")
    out: list[tuple[MissionType, bool]] = []
    for value in mission_types:
        try:
            kind = MissionType(value)
        except ValueError:
            raise ConfigError(
                f"mission type {value}: expected 0 (mission), 1 (fence), 2 (rally) or 255 (all)"
            ) from None
        if kind == MissionType.ALL:
            out.extend((k, True) for k in _UPLOADABLE)
        else:
            out.append((kind, False))
    seen: set[MissionType] = set()
    unique = []
    for kind, clear_if_empty in out:
        if kind not in seen:
            seen.add(kind)
            unique.append((kind, clear_if_empty))
    return unique


_DUPLICATE_NACK = re.compile(
    r"^vehicle answered (\S+) near seq \d+ \(a duplicate item; harmless\)$"
)


def collapse_warnings(warnings: Sequence[str]) -> list[str]:
    """The machine's warnings with the per-item duplicate NACKs (ArduPilot's INVALID_SEQUENCE on
    a lossy link can send dozens) folded into one line per answer, in first-seen order."""
    out: list[str] = []
    counts: dict[str, int] = {}
    for text in warnings:
        match = _DUPLICATE_NACK.match(text)
        if match is None:
            out.append(text)
            continue
        answer = match.group(1)
        if answer not in counts:
            out.append(answer)
        counts[answer] = counts.get(answer, 0) + 1
    return [
        f"vehicle answered {w} {counts[w]} time{'s' if counts[w] > 1 else ''} to duplicate items "
        "(harmless on a lossy link)"
        if w in counts
        else w
        for w in out
    ]
