"""Sans-IO state machines for the mission protocol: upload, download, clear and set-current.

Each machine is fed the vehicle's messages and the clock (``now_s``) and answers with the messages
to send; it never touches a socket or sleeps, so retries and timeouts are deterministic in tests
(protocol.md A12; MAVSDK's MockSender/FakeTime idea). The driver loop lives in
:mod:`scoutgcs.link.client`:

    out = machine.start(now_s)
    while not machine.done:
        wait for a message until machine.deadline_s, then
        out = machine.receive(msg, now_s)   or   out = machine.poll(now_s)

Robustness on bad links comes from two things. Reply timeouts follow the measured round trip
(median of recent samples + K x their median deviation, with Karn's rule: no samples from resent
messages). And the uploader does not wait for the vehicle's slow re-request timer (0.25-1 s): when
the next request is late by one timeout it re-sends the last requested item *and* the one after it.
If the item was lost, the first copy repairs it; if the vehicle's request was lost, the vehicle has
already stored the item and accepts the second copy as the next in order. Either way a loss costs
about one round-trip timeout. Each further timeout without progress reaches one item further (up
to ``resend_window``), because the request for the item sent ahead may be lost too, and MAVSDK's
server never re-asks while stray items keep arriving. Once the last item is out, silence is
answered at the round-trip pace without backing off: a vehicle that stored it and lost its ACK
(MAVSDK never repeats one) is then settled by a readback instead of a long wait.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from scoutgcs.config import (
    DOWNLOAD_BACKOFF_MAX,
    LINK_WRONG_TYPE_ANSWERS,
    RTT_BACKOFF_FACTOR,
    RTT_MARGIN_FACTOR,
    RTT_VARIANCE_FACTOR,
    RTT_WINDOW_SAMPLES,
    LinkSettings,
)
from scoutgcs.errors import MissionFormatError
from scoutgcs.link.messages import (
    MAV_CMD_DO_SET_MISSION_CURRENT,
    MAV_CMD_MISSION_START,
    Ack,
    ClearAll,
    CommandAck,
    CommandLong,
    CommandResult,
    Count,
    CurrentSeq,
    FloatItem,
    ForeignTransfer,
    Item,
    Message,
    MissionResult,
    Request,
    RequestList,
    SetCurrent,
    describe,
    result_name,
)
from scoutgcs.mission.items import MissionItem, MissionType
from scoutgcs.wording import counted


class TransferStatus(Enum):
    """Where a transfer stands. Only SUCCEEDED means the vehicle confirmed it."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass
class TransferStats:
    """Message counts for the diagnosis and the report."""

    sent: int = 0
    received: int = 0
    retried: int = 0
    """Our own timeout-driven resends."""
    rerequested: int = 0
    """Items the vehicle asked for more than once."""
    ignored: int = 0
    """Messages that did not belong to this transfer."""


@dataclass(frozen=True)
class Diagnosis:
    """Why a transfer failed, precisely enough to act on (stage, seq, the vehicle's last word)."""

    operation: str
    stage: str
    reason: str
    seq: int | None
    last_vehicle_message: str | None
    sent: int
    received: int
    retried: int
    retryable: bool
    """True when a fresh attempt may succeed (timeouts, lost ACK); False for a vehicle NACK."""
    busy: bool = False
    """The vehicle refused to start because another transfer is still open on it (PX4)."""
    expired: bool = False
    """The caller's deadline ran out (the vehicle's silence says nothing then)."""
    unconfirmed: bool = False
    """Every item went out (the last one as requested, or ahead of a lost request) and only the
    final ACK is missing: the vehicle may well hold the list (MAVSDK's server never re-sends a
    lost ACK), so a readback can settle it."""

    def __str__(self) -> str:
        if self.stage == "items" and self.seq is not None:
            where = f"item seq {self.seq}"
        else:
            where = f"the {self.stage} stage" + ("" if self.seq is None else f" (seq {self.seq})")
        last = self.last_vehicle_message or "nothing"
        return (
            f"{self.operation} failed at {where}: {self.reason}; vehicle's last message: {last}; "
            f"sent {self.sent}, received {self.received}, retried {self.retried}"
        )


class RttEstimator:
    """Round trip over a window of recent samples; gives the adaptive reply timeout.

    The centre is the window's (lower) median and the spread the median absolute deviation, so
    a sample inflated by the *vehicle's* own re-request timer (its first request was lost, which
    Karn's rule cannot see) does not move the timeout, as it would a running average.
    """

    def __init__(self, settings: LinkSettings) -> None:
        self._settings = settings
        self._window: deque[float] = deque(maxlen=RTT_WINDOW_SAMPLES)
        self.srtt_s: float | None = None
        """The smoothed (median) round trip, None until the first sample."""
        self.rttvar_s = 0.0
        self.samples = 0

    def sample(self, rtt_s: float) -> None:
        """Fold in one measured round trip (only from a message that was sent once: Karn)."""
        self._window.append(max(0.0, rtt_s))
        self.samples += 1
        centre_s = _lower_median(self._window)
        self.srtt_s = centre_s
        self.rttvar_s = _lower_median([abs(v - centre_s) for v in self._window])

    def timeout_s(self, backoff: int = 0) -> float:
        """Reply timeout after ``backoff`` consecutive timeouts, within the floor/ceiling."""
        s = self._settings
        if self.srtt_s is None:
            base_s = s.initial_timeout_s
        else:
            base_s = RTT_MARGIN_FACTOR * self.srtt_s + RTT_VARIANCE_FACTOR * self.rttvar_s
        stretched_s = base_s * RTT_BACKOFF_FACTOR ** min(backoff, 32)
        return min(s.max_timeout_s, max(s.min_timeout_s, stretched_s))


def _lower_median(values: Sequence[float] | deque[float]) -> float:
    ordered = sorted(values)
    return ordered[(len(ordered) - 1) // 2]


class TransferMachine:
    """Timers, retry counting, statistics and failure bookkeeping shared by every machine."""

    operation = "transfer"
    watch_other_stations = True
    """Fail when another ground station's mission transfer shows up (not for commands)."""

    def __init__(self, mission_type: int, settings: LinkSettings, rtt: RttEstimator | None) -> None:
        self.mission_type = int(mission_type)
        self.settings = settings
        self.rtt = rtt if rtt is not None else RttEstimator(settings)
        self.status = TransferStatus.RUNNING
        self.diagnosis: Diagnosis | None = None
        self.warnings: list[str] = []
        self.stats = TransferStats()
        self.stage = "start"
        self.started_s = math.nan
        self.finished_s = math.nan
        self._retries = 0
        self._timer_s = math.inf
        self._give_up_s = math.inf
        self._last_vehicle: str | None = None
        self._started = False
        self._wrong_type_answers = 0

    # -- public driver interface -------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.status is not TransferStatus.RUNNING

    @property
    def deadline_s(self) -> float:
        """When :meth:`poll` must next be called (``inf`` once done)."""
        if self.done:
            return math.inf
        return min(self._timer_s, self._give_up_s)

    @property
    def duration_s(self) -> float:
        return self.finished_s - self.started_s

    def start(self, now_s: float) -> list[Message]:
        if self._started:
            raise RuntimeError(f"{self.operation} already started")
        self._started = True
        self.started_s = now_s
        self._give_up_s = now_s + self.settings.total_timeout_s
        return self._count(self._on_start(now_s))

    def receive(self, msg: Message, now_s: float) -> list[Message]:
        """Feed one message from the vehicle; returns what to send in reply."""
        if self.done or not self._started:
            return []
        self.stats.received += 1
        if isinstance(msg, ForeignTransfer) and self.watch_other_stations:
            self._fail(
                now_s,
                "another ground station is using the vehicle's mission protocol "
                f"({msg.description}); only one transfer can run at a time, so nothing it or we "
                "send can be trusted until it stops",
                retryable=False,
            )
            return []
        out = self._on_message(msg, now_s)
        if out is None:
            self.stats.ignored += 1
            return []
        return self._count(out)

    def poll(self, now_s: float) -> list[Message]:
        """Run the timers; returns resends due by ``now_s`` (nothing if none are due)."""
        if self.done or not self._started:
            return []
        if now_s >= self._give_up_s:
            self._fail(
                now_s,
                f"no completion within {self.settings.total_timeout_s:g} s",
                retryable=True,
            )
            return []
        if now_s < self._timer_s:
            return []
        self._retries += 1
        limit = self._retry_limit()
        silent = self._last_vehicle is None
        if silent:
            limit = min(limit, self.settings.silent_retries)
            if self._retries > limit and now_s - self.started_s < self.settings.silent_give_up_s:
                limit = self._retries  # a fast link's short timeouts: keep asking a while longer
        if self._retries > limit:
            if self._last_vehicle is None:
                # No answer to anything we sent: a fresh attempt would only repeat the silence.
                self._fail(
                    now_s,
                    f"the vehicle never answered ({self.stats.sent} sends over "
                    f"{now_s - self.started_s:.1f} s)",
                    retryable=False,
                )
                return []
            self._fail(
                now_s,
                f"gave up after {limit} retries "
                f"(timeout {self.rtt.timeout_s(self._backoff()):.3g} s)",
                retryable=True,
            )
            return []
        self.stats.retried += 1
        out = self._on_timeout(now_s)
        self._arm(now_s)
        return self._count(out)

    def expire(self, now_s: float, reason: str) -> list[Message]:
        """The caller's overall deadline passed: fail (not retryable) and tell the vehicle."""
        if self.done:
            return []
        self._fail(now_s, reason, retryable=False)
        if self.diagnosis is not None:
            self.diagnosis = dataclasses.replace(self.diagnosis, expired=True)
        return self._count([Ack(MissionResult.OPERATION_CANCELLED, self.mission_type)])

    def cancel(self, now_s: float) -> list[Message]:
        """Abort: tell the vehicle with MISSION_ACK(OPERATION_CANCELLED) so that it goes idle."""
        if self.done:
            return []
        self._fail(now_s, "cancelled by the ground station", retryable=True)
        return self._count([Ack(MissionResult.OPERATION_CANCELLED, self.mission_type)])

    # -- for subclasses ----------------------------------------------------------------------
    def _wrong_list(self, msg: Message, got_type: int, now_s: float) -> list[Message] | None:
        """The vehicle answered about another list (mission_type) than this transfer's: ignored
        once (a late duplicate), a failure naming what it sent the second time."""
        self._wrong_type_answers += 1
        if self._wrong_type_answers < LINK_WRONG_TYPE_ANSWERS:
            return None
        self._heard(msg)
        self._fail(
            now_s,
            f"the vehicle answered this {_type_name(self.mission_type)} transfer with "
            f"{describe(msg)}, for its {_type_name(got_type)} list: it mixes up the lists "
            "(mission_type), so nothing it holds can be verified; check its firmware",
            retryable=False,
        )
        return []

    def _on_start(self, now_s: float) -> list[Message]:
        raise NotImplementedError

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        """Handle ``msg``; ``None`` means it did not belong to this transfer."""
        raise NotImplementedError

    def _on_timeout(self, now_s: float) -> list[Message]:
        raise NotImplementedError

    def _seq_for_diagnosis(self) -> int | None:
        return None

    def _retry_limit(self) -> int:
        return self.settings.max_retries

    def _backoff(self) -> int:
        """How many times the next timeout is stretched: once per timeout without progress."""
        return self._retries

    def _arm(self, now_s: float) -> None:
        self._timer_s = now_s + self.rtt.timeout_s(self._backoff())

    def _progress(self) -> None:
        self._retries = 0

    def _heard(self, msg: Message) -> None:
        self._last_vehicle = describe(msg)

    def _count(self, out: list[Message]) -> list[Message]:
        self.stats.sent += len(out)
        return out

    def _succeed(self, now_s: float) -> None:
        self.status = TransferStatus.SUCCEEDED
        self.stage = "done"
        self.finished_s = now_s

    def _unconfirmed(self) -> bool:
        return False

    def _fail(self, now_s: float, reason: str, *, retryable: bool, busy: bool = False) -> None:
        self.status = TransferStatus.FAILED
        self.finished_s = now_s
        self.diagnosis = Diagnosis(
            operation=self.operation,
            stage=self.stage,
            reason=reason,
            seq=self._seq_for_diagnosis(),
            last_vehicle_message=self._last_vehicle,
            sent=self.stats.sent,
            received=self.stats.received,
            retried=self.stats.retried,
            retryable=retryable,
            busy=busy,
            unconfirmed=retryable and self._unconfirmed(),
        )


def _type_name(mission_type: int) -> str:
    try:
        return MissionType(mission_type).name.lower()
    except ValueError:
        return f"type {mission_type}"


def check_upload_items(items: Sequence[MissionItem], mission_type: int) -> None:
    """Refuse what MAVSDK refuses (empty, wrong sequence, mixed types, not exactly one current).

    Raises :class:`MissionFormatError` naming the item.
    """
    name = _type_name(mission_type)
    if not items:
        raise MissionFormatError(
            f"{name}: nothing to upload (0 items); clear the vehicle's {name} list instead"
        )
    for index, item in enumerate(items):
        if item.seq != index:
            raise MissionFormatError(
                f"{name} item {index}: seq is {item.seq}, expected {index} (contiguous from 0)"
            )
        if item.mission_type != mission_type:
            raise MissionFormatError(
                f"{name} item {index}: mission_type is {item.mission_type}, "
                f"expected {mission_type} like the transfer"
            )
    if mission_type == MissionType.MISSION:
        currents = [item.seq for item in items if item.current]
        if len(currents) != 1:
            found = "none" if not currents else f"items {currents}"
            raise MissionFormatError(
                f"{name}: exactly one item must be marked current (normally seq 0), found {found}"
            )


class Upload(TransferMachine):
    """Ground -> vehicle: COUNT, then serve whatever the vehicle requests, until its ACK."""

    def __init__(
        self,
        items: Sequence[MissionItem],
        mission_type: int = MissionType.MISSION,
        settings: LinkSettings | None = None,
        rtt: RttEstimator | None = None,
    ) -> None:
        check_upload_items(items, int(mission_type))
        settings = settings if settings is not None else LinkSettings()
        super().__init__(mission_type, settings, rtt)
        self.operation = f"upload of {counted(len(items), _type_name(self.mission_type) + ' item')}"
        self.items = tuple(items)
        self.highest_requested = -1
        """The vehicle has stored every item below this seq."""
        self._first_sent_s: dict[int, float] = {}
        self._sends: dict[int, int] = {}
        self._last_sent_s: dict[int, float] = {}
        self._count_sent_s = math.nan
        self._count_sends = 0
        self._final_refusals = 0
        self._final_resent = False
        self._probed_last = False
        self._furthest_sent = -1
        self._strays = 0
        """Items other than the last in resends that also carried the last: a finished vehicle
        refuses each of them before it re-ACKs the last, so that many refusals are expected."""

    @property
    def n_items(self) -> int:
        return len(self.items)

    @property
    def stored(self) -> int:
        """Items the vehicle has confirmed storing (all of them once it ACCEPTED)."""
        if self.status is TransferStatus.SUCCEEDED:
            return self.n_items
        return max(0, self.highest_requested)

    def _seq_for_diagnosis(self) -> int | None:
        return None if self.highest_requested < 0 else self.highest_requested

    def _retry_limit(self) -> int:
        if self._last_item_sent:
            return min(self.settings.max_retries, self.settings.final_ack_retries)
        return self.settings.max_retries

    def _backoff(self) -> int:
        # Once the last item is out, silence means a lost ACK far more often than a slow link:
        # keep the round-trip timeout instead of stretching it (see final_ack_retries).
        return 0 if self._last_item_sent else self._retries

    def _on_start(self, now_s: float) -> list[Message]:
        self.stage = "count"
        self._count_sent_s = now_s
        self._count_sends = 1
        self._arm(now_s)
        return [Count(self.n_items, self.mission_type)]

    def _send_item(self, seq: int, now_s: float) -> Item:
        self._sends[seq] = self._sends.get(seq, 0) + 1
        self._last_sent_s[seq] = now_s
        self._first_sent_s.setdefault(seq, now_s)
        self._furthest_sent = max(self._furthest_sent, seq)
        return Item(self.items[seq])

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        if isinstance(msg, Request):
            if msg.mission_type != self.mission_type:
                return self._wrong_list(msg, msg.mission_type, now_s)
            self._heard(msg)
            return self._on_request(msg.seq, now_s)
        if isinstance(msg, Ack):
            if msg.mission_type != self.mission_type:
                return None
            self._heard(msg)
            return self._on_ack(msg.result, now_s)
        return None

    def _on_request(self, seq: int, now_s: float) -> list[Message]:
        if not 0 <= seq < self.n_items:
            self._fail(
                now_s,
                f"vehicle requested seq {seq}, outside 0..{self.n_items - 1}",
                retryable=False,
            )
            return [Ack(MissionResult.OPERATION_CANCELLED, self.mission_type)]
        if self.stage == "count":
            if self._count_sends == 1:
                self.rtt.sample(now_s - self._count_sent_s)
            self.stage = "items"
        if seq > self.highest_requested:
            previous = seq - 1
            if previous >= 0 and self._sends.get(previous) == 1:
                self.rtt.sample(now_s - self._first_sent_s[previous])
            self.highest_requested = seq
            self._progress()
        elif seq in self._sends:
            self.stats.rerequested += 1
            if now_s - self._last_sent_s.get(seq, -math.inf) < self._echo_window_s():
                # The same request twice within a fraction of a round trip is a duplicate on
                # the link (or PX4 re-asking after a duplicated item): answering every copy
                # multiplies them on a duplicating radio.
                return []
        if self.highest_requested == self.n_items - 1:
            self.stage = "final ack"
        out: list[Message] = [self._send_item(seq, now_s)]
        self._arm(now_s)
        return out

    def _echo_window_s(self) -> float:
        srtt_s = self.rtt.srtt_s
        return (
            self.settings.min_timeout_s
            if srtt_s is None
            else max(self.settings.min_timeout_s, srtt_s / 2)
        )

    def _on_ack(self, result: int, now_s: float) -> list[Message]:
        if result == MissionResult.ACCEPTED:
            # The last item may have gone out unrequested (a resend ahead of a lost request).
            if self._last_item_sent:
                self._succeed(now_s)
            else:
                self._fail(
                    now_s,
                    f"ACK arrived too early: vehicle ACCEPTED after requesting only "
                    f"{self.highest_requested + 1} of {self.n_items} items",
                    retryable=True,
                )
            return []
        if result == MissionResult.INVALID_SEQUENCE:
            # ArduPilot answers every duplicate or stray item this way and keeps waiting (A6). But
            # refusals after we re-sent the last item on a timeout mean it is no longer receiving:
            # its ACK was lost. (Before that, they answer stale duplicates still in flight.)
            if self._final_resent and not self._expected_refusal():
                self._final_refusals += 1
                if self._final_refusals >= 2:
                    self._fail(
                        now_s,
                        "vehicle stopped receiving after the last item but its ACK never came",
                        retryable=True,
                    )
                    return []
            self.warnings.append(
                f"vehicle answered {result_name(result)} near seq {self.highest_requested} "
                "(a duplicate item; harmless)"
            )
            return []
        if result == MissionResult.OPERATION_CANCELLED:
            self._fail(
                now_s, f"vehicle cancelled the upload ({result_name(result)})", retryable=True
            )
            return []
        expected = (
            result == MissionResult.ERROR and self._last_item_sent and self._expected_refusal()
        )
        if result == MissionResult.ERROR and self._last_item_sent and not self._probed_last:
            # PX4 answers a stray duplicate with ERROR once it has finished (its ACK was lost), and
            # re-ACKs a repeat of the last item: ask it with the last item instead of giving up.
            self._probed_last = True
            self.stage = "final ack"
            self.warnings.append(
                f"vehicle answered {result_name(result)} after the last item went out; "
                "asked again with the last item"
            )
            self._arm(now_s)
            return [self._send_item(self.n_items - 1, now_s)]
        if expected:
            return []  # a stray of the same resend; the answer to its last item is still to come
        if result == MissionResult.ERROR and self.stage == "count":
            # PX4 refuses a COUNT with ERROR while any transfer is open on it ("IGN MISSION_COUNT:
            # Busy"), e.g. a download whose final ACK was lost: worth retrying once it is idle.
            self._fail(
                now_s,
                f"vehicle refused the count with {result_name(result)} (busy with another "
                "transfer)",
                retryable=True,
                busy=True,
            )
            return []
        reason = f"vehicle rejected the upload with {result_name(result)}"
        self._fail(now_s, reason, retryable=self._probed_last)
        return []

    @property
    def _last_item_sent(self) -> bool:
        return self.n_items - 1 in self._sends

    def _expected_refusal(self) -> bool:
        """Count one refusal against the strays of our resends; True if it was one of those."""
        if self._strays <= 0:
            return False
        self._strays -= 1
        return True

    def _unconfirmed(self) -> bool:
        return self.stage in ("items", "final ack") and self._last_item_sent

    def _on_timeout(self, now_s: float) -> list[Message]:
        if self.stage == "count":
            self._count_sends += 1
            return [Count(self.n_items, self.mission_type)]
        # The vehicle wants some seq from the last one it asked for up to one past the furthest
        # we sent (its requests for the ones between may all have been lost). In order, so it
        # takes whichever it wants and then the rest; a vehicle ignores the others (MAVSDK, PX4)
        # or refuses them without giving up (ArduPilot's INVALID_SEQUENCE).
        first = self.highest_requested
        last = min(
            self.n_items - 1, self._furthest_sent + 1, first + self.settings.resend_window - 1
        )
        self._final_resent = self._final_resent or first == self.n_items - 1
        if last == self.n_items - 1:
            self._strays += last - first
        return [self._send_item(seq, now_s) for seq in range(first, last + 1)]


class Download(TransferMachine):
    """Vehicle -> ground: REQUEST_LIST, COUNT, a small window of pipelined requests, final ACK.

    With ``count_only`` it ends at the COUNT (and ACKs it, so the vehicle closes the transfer):
    how many items the vehicle holds, for a clear's check or a lost final ACK without a readback.
    """

    def __init__(
        self,
        mission_type: int = MissionType.MISSION,
        settings: LinkSettings | None = None,
        rtt: RttEstimator | None = None,
        window: int | None = None,
        *,
        count_only: bool = False,
    ) -> None:
        settings = settings if settings is not None else LinkSettings()
        super().__init__(mission_type, settings, rtt)
        self.count_only = count_only
        what = "count" if count_only else "download"
        self.operation = f"{what} of the {_type_name(self.mission_type)} list"
        self.window = settings.download_window if window is None else max(1, int(window))
        self.n_items = -1
        self._received: dict[int, MissionItem] = {}
        self._outstanding: dict[int, tuple[float, int]] = {}
        self._next_seq = 0
        self._list_sent_s = math.nan
        self._list_sends = 0

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The downloaded list, in seq order (complete only once SUCCEEDED)."""
        return tuple(self._received[seq] for seq in sorted(self._received))

    @property
    def received_count(self) -> int:
        return len(self._received)

    def _seq_for_diagnosis(self) -> int | None:
        if self._outstanding:
            return min(self._outstanding)
        return None

    def _retry_limit(self) -> int:
        if self.stage == "items":
            return min(self.settings.max_retries, self.settings.download_item_retries)
        return self.settings.max_retries

    def _on_start(self, now_s: float) -> list[Message]:
        self.stage = "request list"
        self._list_sent_s = now_s
        self._list_sends = 1
        self._arm(now_s)
        return [RequestList(self.mission_type)]

    def _request(self, seq: int, now_s: float) -> Request:
        _, sends = self._outstanding.get(seq, (now_s, 0))
        self._outstanding[seq] = (now_s, sends + 1)
        return Request(seq, self.mission_type)

    def _fill_window(self, now_s: float) -> list[Message]:
        out: list[Message] = []
        while len(self._outstanding) < self.window and self._next_seq < self.n_items:
            out.append(self._request(self._next_seq, now_s))
            self._next_seq += 1
        return out

    def _item_backoff(self) -> int:
        """Item re-requests stretch their timeout only a little: on a lossy link the answer is
        lost, not late, and a vehicle that gave up (MAVSDK's server, after 5 repeats) is then
        found within a few round trips instead of seconds."""
        return min(self._retries, DOWNLOAD_BACKOFF_MAX)

    def _arm_items(self, now_s: float) -> None:
        if not self._outstanding:
            self._timer_s = math.inf
            return
        oldest_s = min(sent_s for sent_s, _ in self._outstanding.values())
        self._timer_s = max(now_s, oldest_s + self.rtt.timeout_s(self._item_backoff()))

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        if isinstance(msg, FloatItem):
            if msg.mission_type != self.mission_type or self.stage != "items":
                return None
            self._heard(msg)
            self._fail(
                now_s,
                f"the vehicle answered MISSION_REQUEST_INT with the float MISSION_ITEM (seq "
                f"{msg.seq}), whose float32 degrees cannot carry a degE7 position exactly (0.4-1.7 "
                "m steps): its list cannot be verified; it needs MISSION_ITEM_INT support",
                retryable=False,
            )
            return []
        if isinstance(msg, Count):
            if msg.mission_type != self.mission_type:
                if self.stage != "request list":
                    return None
                return self._wrong_list(msg, msg.mission_type, now_s)
            if self.stage == "items" and msg.count != self.n_items:
                self._heard(msg)
                self._fail(
                    now_s,
                    f"the vehicle's list changed during the download (count {self.n_items}, then "
                    f"{msg.count}): another ground station may be changing it",
                    retryable=True,
                )
                return []
            if self.stage != "request list":
                return None
            self._heard(msg)
            if self._list_sends == 1:
                self.rtt.sample(now_s - self._list_sent_s)
            self._progress()
            self.n_items = msg.count
            if msg.count == 0 or self.count_only:
                self._succeed(now_s)
                return [Ack(MissionResult.ACCEPTED, self.mission_type)]
            self.stage = "items"
            out = self._fill_window(now_s)
            self._arm_items(now_s)
            return out
        if isinstance(msg, Item):
            item = msg.item
            if (
                self.stage == "items"
                and item.mission_type == self.mission_type
                and self._received.get(item.seq, item) != item
            ):
                self._heard(msg)
                self._fail(
                    now_s,
                    f"the vehicle sent item {item.seq} twice with different contents: its list "
                    "changed during the download (another ground station?)",
                    retryable=True,
                )
                return []
            if (
                item.mission_type != self.mission_type
                or self.stage != "items"
                or not 0 <= item.seq < self.n_items
                or item.seq in self._received
            ):
                return None
            self._heard(msg)
            sent_s, sends = self._outstanding.pop(item.seq, (math.nan, 0))
            if sends == 1:
                self.rtt.sample(now_s - sent_s)
            self._received[item.seq] = item
            self._progress()
            if len(self._received) == self.n_items:
                self._succeed(now_s)
                return [Ack(MissionResult.ACCEPTED, self.mission_type)]
            out = self._fill_window(now_s)
            self._arm_items(now_s)
            return out
        if isinstance(msg, Ack):
            if msg.mission_type != self.mission_type or msg.result == MissionResult.ACCEPTED:
                return None
            self._heard(msg)
            stale = msg.result == MissionResult.INVALID_SEQUENCE or (
                msg.result == MissionResult.ERROR and self.stage == "request list"
            )
            if stale:
                # Late answers to a previous upload's duplicate items; a real refusal repeats.
                self.warnings.append(f"ignored {describe(msg)} before the download began")
                return []
            self._fail(
                now_s,
                f"vehicle refused the download with {result_name(msg.result)}",
                retryable=msg.result == MissionResult.OPERATION_CANCELLED,
            )
            return []
        return None

    def _on_timeout(self, now_s: float) -> list[Message]:
        if self.stage == "request list":
            self._list_sends += 1
            return [RequestList(self.mission_type)]
        timeout_s = self.rtt.timeout_s(min(self._retries - 1, DOWNLOAD_BACKOFF_MAX))
        due = [seq for seq, (sent_s, _) in self._outstanding.items() if sent_s + timeout_s <= now_s]
        if not due and self._outstanding:
            due = [min(self._outstanding)]
        return [self._request(seq, now_s) for seq in sorted(due)]

    def _arm(self, now_s: float) -> None:
        if self.stage == "items":
            self._arm_items(now_s)
        else:
            super()._arm(now_s)


class Clear(TransferMachine):
    """MISSION_CLEAR_ALL until the vehicle ACKs (PX4 silently ignores a clear while busy: retry)."""

    def __init__(
        self,
        mission_type: int = MissionType.MISSION,
        settings: LinkSettings | None = None,
        rtt: RttEstimator | None = None,
    ) -> None:
        settings = settings if settings is not None else LinkSettings()
        super().__init__(mission_type, settings, rtt)
        self.operation = f"clear of the {_type_name(self.mission_type)} list"
        self._sent_s = math.nan
        self._sends = 0

    def _on_start(self, now_s: float) -> list[Message]:
        self.stage = "clear"
        self._sent_s = now_s
        self._sends = 1
        self._arm(now_s)
        return [ClearAll(self.mission_type)]

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        if not isinstance(msg, Ack):
            return None
        if msg.mission_type != self.mission_type and self.mission_type != MissionType.ALL:
            return None
        self._heard(msg)
        if msg.result == MissionResult.ACCEPTED:
            if self._sends == 1:
                self.rtt.sample(now_s - self._sent_s)
            self._succeed(now_s)
        else:
            self._fail(
                now_s, f"vehicle refused the clear with {result_name(msg.result)}", retryable=False
            )
        return []

    def _on_timeout(self, now_s: float) -> list[Message]:
        self._sends += 1
        return [ClearAll(self.mission_type)]


class SetCurrentItem(TransferMachine):
    """Make ``seq`` the active item: DO_SET_MISSION_CURRENT (224), falling back to message 41.

    Success is only ever shown by MISSION_CURRENT reporting ``seq`` (protocol.md A4).
    """

    watch_other_stations = False

    def __init__(
        self, seq: int, settings: LinkSettings | None = None, rtt: RttEstimator | None = None
    ) -> None:
        settings = settings if settings is not None else LinkSettings()
        super().__init__(MissionType.MISSION, settings, rtt)
        if seq < 0:
            raise MissionFormatError(f"set current: seq must be >= 0, got {seq}")
        self.seq = seq
        self.operation = f"set current item {seq}"
        self._legacy = False

    def _seq_for_diagnosis(self) -> int | None:
        return self.seq

    def _send(self) -> list[Message]:
        if self._legacy:
            return [SetCurrent(self.seq)]
        return [CommandLong(MAV_CMD_DO_SET_MISSION_CURRENT, float(self.seq))]

    def _on_start(self, now_s: float) -> list[Message]:
        self.stage = "command"
        self._arm(now_s)
        return self._send()

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        if isinstance(msg, CurrentSeq):
            self._heard(msg)
            if msg.seq == self.seq:
                self._succeed(now_s)
            return []
        if isinstance(msg, CommandAck) and msg.command == MAV_CMD_DO_SET_MISSION_CURRENT:
            self._heard(msg)
            if msg.result in (CommandResult.ACCEPTED, CommandResult.IN_PROGRESS):
                self.stage = "confirm"
                return []
            if msg.result == CommandResult.TEMPORARILY_REJECTED:
                return []
            if msg.result == CommandResult.UNSUPPORTED:
                self._legacy = True
                self.stage = "legacy"
                self._arm(now_s)
                return self._send()
            self._fail(
                now_s,
                f"vehicle refused DO_SET_MISSION_CURRENT (MAV_RESULT {msg.result})",
                retryable=False,
            )
            return []
        return None

    def _on_timeout(self, now_s: float) -> list[Message]:
        if self.stage == "command":
            # No COMMAND_ACK at all: the build may lack command 224; try the message form.
            self._legacy = True
            self.stage = "legacy"
        return self._send()


class StartMission(TransferMachine):
    """Start the stored mission with MAV_CMD_MISSION_START (300), resent until a COMMAND_ACK.

    Only an ACCEPTED (or IN_PROGRESS) acknowledgement counts; a refusal names the MAV_RESULT. On a
    real vehicle the mode and arming state decide whether it is accepted.
    """

    watch_other_stations = False

    def __init__(
        self, settings: LinkSettings | None = None, rtt: RttEstimator | None = None
    ) -> None:
        super().__init__(MissionType.MISSION, settings or LinkSettings(), rtt)
        self.operation = "start mission"

    def _on_start(self, now_s: float) -> list[Message]:
        self.stage = "command"
        self._arm(now_s)
        return [CommandLong(MAV_CMD_MISSION_START, 0.0)]

    def _on_message(self, msg: Message, now_s: float) -> list[Message] | None:
        if not (isinstance(msg, CommandAck) and msg.command == MAV_CMD_MISSION_START):
            return None
        self._heard(msg)
        if msg.result in (CommandResult.ACCEPTED, CommandResult.IN_PROGRESS):
            self._succeed(now_s)
        elif msg.result != CommandResult.TEMPORARILY_REJECTED:
            name = _command_result_name(msg.result)
            self._fail(now_s, f"vehicle refused MISSION_START ({name})", retryable=False)
        return []

    def _on_timeout(self, now_s: float) -> list[Message]:
        return [CommandLong(MAV_CMD_MISSION_START, 0.0)]


def _command_result_name(result: int) -> str:
    try:
        return f"MAV_RESULT_{CommandResult(result).name}"
    except ValueError:
        return f"MAV_RESULT {result}"
