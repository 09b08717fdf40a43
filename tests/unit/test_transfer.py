"""The sans-IO transfer machines: fed hand-built messages and a fake clock, no sockets.

Names follow MAVSDK's transfer-client tests (style.md §3). The property tests run each machine
against a small simulated vehicle over a simulated link that drops, duplicates and reorders.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.config import LinkSettings
from scoutgcs.errors import MissionFormatError
from scoutgcs.link.messages import (
    MAV_CMD_DO_SET_MISSION_CURRENT,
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
)
from scoutgcs.link.transfer import (
    Clear,
    Download,
    RttEstimator,
    SetCurrentItem,
    TransferStatus,
    Upload,
)
from scoutgcs.mission.items import MavCmd, MavFrame, MissionItem, MissionType

MISSION = int(MissionType.MISSION)
FENCE = int(MissionType.FENCE)
FAST = LinkSettings(initial_timeout_s=0.2, min_timeout_s=0.05, max_timeout_s=0.5, max_retries=4)


def make_items(n: int, mission_type: int = MISSION) -> list[MissionItem]:
    return [
        MissionItem(
            seq=i,
            frame=MavFrame.GLOBAL_RELATIVE_ALT_INT,
            command=MavCmd.NAV_WAYPOINT,
            current=1 if (i == 0 and mission_type == MISSION) else 0,
            x=470_000_000 + i,
            y=80_000_000 - i,
            z=30.0 + i,
            mission_type=mission_type,
        )
        for i in range(n)
    ]


def items_sent(out: list[Message]) -> list[int]:
    return [m.item.seq for m in out if isinstance(m, Item)]


# --- upload: refusing bad input ---------------------------------------------------------------


def test_upload_rejects_empty_mission() -> None:
    with pytest.raises(MissionFormatError, match="nothing to upload"):
        Upload([], MISSION)


def test_upload_rejects_wrong_sequence() -> None:
    items = make_items(3)
    items[2] = MissionItem(seq=5, frame=6, command=16)
    with pytest.raises(MissionFormatError, match="item 2: seq is 5, expected 2"):
        Upload(items, MISSION)


def test_upload_rejects_mission_without_current() -> None:
    items = [MissionItem(seq=i, frame=6, command=16) for i in range(3)]
    with pytest.raises(MissionFormatError, match="exactly one item must be marked current"):
        Upload(items, MISSION)


def test_upload_rejects_mission_with_two_currents() -> None:
    items = [MissionItem(seq=i, frame=6, command=16, current=1) for i in range(2)]
    with pytest.raises(MissionFormatError, match=r"found items \[0, 1\]"):
        Upload(items, MISSION)


def test_upload_rejects_items_of_another_mission_type() -> None:
    with pytest.raises(MissionFormatError, match="mission_type is 1, expected 0"):
        Upload(make_items(2, FENCE), MISSION)


def test_fence_upload_needs_no_current_item() -> None:
    up = Upload(make_items(3, FENCE), FENCE)
    assert up.start(0.0) == [Count(3, FENCE)]


# --- upload: the happy path and the vehicle's freedoms -------------------------------------------


def test_upload_sends_count_then_serves_requests_until_ack() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    assert up.start(0.0) == [Count(3, MISSION)]
    for seq in range(3):
        assert items_sent(up.receive(Request(seq, MISSION), 0.01 * (seq + 1))) == [seq]
    assert up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.05) == []
    assert up.status is TransferStatus.SUCCEEDED
    assert up.stored == 3


def test_upload_serves_mission_request_and_mission_request_int_alike() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    legacy = up.receive(Request(0, MISSION, int_form=False), 0.01)
    modern = up.receive(Request(1, MISSION, int_form=True), 0.02)
    assert [type(m) for m in legacy + modern] == [Item, Item]
    assert items_sent(legacy + modern) == [0, 1]


def test_upload_serves_any_rerequested_seq_without_advancing() -> None:
    up = Upload(make_items(4), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    up.receive(Request(2, MISSION), 0.03)
    assert items_sent(up.receive(Request(0, MISSION), 0.30)) == [0]  # a vehicle re-request timer
    assert items_sent(up.receive(Request(1, MISSION), 0.31)) == [1]
    assert up.highest_requested == 2
    assert up.stats.rerequested == 2


def test_upload_answers_a_request_duplicated_on_the_link_once() -> None:
    up = Upload(make_items(4), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    assert items_sent(up.receive(Request(1, MISSION), 0.02)) == [1]
    assert up.receive(Request(1, MISSION), 0.021) == []  # the radio's copy, 1 ms later
    assert items_sent(up.receive(Request(1, MISSION), 0.5)) == [1]  # the vehicle asking again


def test_upload_handles_duplicated_and_reordered_requests() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    answered = [items_sent(up.receive(Request(seq, MISSION), 0.01)) for seq in (0, 0, 2, 1, 2)]
    assert answered == [[0], [], [2], [1], []]  # each request answered, its instant copy not
    assert up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.02) == []
    assert up.status is TransferStatus.SUCCEEDED
    assert up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.03) == []  # a duplicate ACK
    assert up.status is TransferStatus.SUCCEEDED


def test_upload_fails_when_vehicle_requests_seq_out_of_range() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    out = up.receive(Request(2, MISSION), 0.01)
    assert out == [Ack(MissionResult.OPERATION_CANCELLED, MISSION)]
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and "outside 0..1" in up.diagnosis.reason


def test_upload_fails_when_ack_arrives_too_early() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.02)
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and "too early" in up.diagnosis.reason


def test_upload_ignores_unrelated_and_foreign_messages() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    noise: list[Message] = [
        CurrentSeq(0),
        Count(7, MISSION),
        Request(0, FENCE),
        Ack(MissionResult.ACCEPTED, FENCE),
        Ack(MissionResult.ERROR, MissionType.RALLY),
        Item(make_items(1)[0]),
        CommandAck(400, 0),
        RequestList(MISSION),
        ClearAll(MISSION),
    ]
    for msg in noise:
        assert up.receive(msg, 0.01) == []
    assert up.status is TransferStatus.RUNNING
    assert up.stats.ignored == len(noise)
    assert up.stage == "count"


def test_upload_treats_ardupilot_invalid_sequence_as_a_warning() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Ack(MissionResult.INVALID_SEQUENCE, MISSION), 0.02)
    assert up.status is TransferStatus.RUNNING
    assert up.warnings and "INVALID_SEQUENCE" in up.warnings[0]
    up.receive(Request(1, MISSION), 0.03)
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.04)
    assert up.status is TransferStatus.SUCCEEDED


@pytest.mark.parametrize(
    ("result", "name"),
    [
        (MissionResult.NO_SPACE, "MAV_MISSION_NO_SPACE"),
        (MissionResult.UNSUPPORTED_FRAME, "MAV_MISSION_UNSUPPORTED_FRAME"),
        (MissionResult.INVALID_PARAM4, "MAV_MISSION_INVALID_PARAM4"),
        (MissionResult.DENIED, "MAV_MISSION_DENIED"),
    ],
)
def test_upload_nack_is_fatal_and_names_the_vehicle_answer(result: int, name: str) -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Ack(result, MISSION), 0.02)
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None
    assert name in str(up.diagnosis)
    assert not up.diagnosis.retryable


def test_upload_vehicle_cancel_is_a_retryable_failure() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Ack(MissionResult.OPERATION_CANCELLED, MISSION), 0.02)
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and up.diagnosis.retryable


def test_upload_can_be_cancelled() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    assert up.cancel(0.02) == [Ack(MissionResult.OPERATION_CANCELLED, MISSION)]
    assert up.status is TransferStatus.FAILED
    assert up.cancel(0.03) == []
    assert up.receive(Request(1, MISSION), 0.04) == []


# --- upload: timers ------------------------------------------------------------------------------


def test_upload_resends_count_until_the_first_request() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    assert up.poll(up.deadline_s - 1e-3) == []
    assert up.poll(up.deadline_s) == [Count(2, MISSION)]
    assert up.poll(up.deadline_s) == [Count(2, MISSION)]
    up.receive(Request(0, MISSION), up.deadline_s - 0.01)
    assert up.stage == "items"


def test_silence_is_retried_for_at_least_the_silent_give_up_time() -> None:
    settings = dataclasses.replace(FAST, silent_give_up_s=3.0)
    up = Upload(make_items(2), MISSION, settings)
    up.start(0.0)
    while not up.done:
        up.poll(up.deadline_s)
    assert up.finished_s >= settings.silent_give_up_s  # a rebooting vehicle is back in time
    assert up.stats.sent > settings.max_retries + 1


def test_upload_gives_up_after_retries() -> None:
    up = Upload(make_items(2), MISSION, dataclasses.replace(FAST, silent_give_up_s=0.1))
    up.start(0.0)
    sent: list[Message] = []
    while not up.done:
        sent += up.poll(up.deadline_s)
    assert sent == [Count(2, MISSION)] * FAST.max_retries
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None
    # Silence from the start: said as such, and not worth a fresh attempt.
    assert f"never answered ({FAST.max_retries + 1} sends" in up.diagnosis.reason
    assert not up.diagnosis.retryable
    assert up.diagnosis.stage == "count"


def test_upload_resends_last_item_and_the_next_after_one_timeout() -> None:
    up = Upload(make_items(5), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    assert items_sent(up.poll(up.deadline_s)) == [1, 2]


def test_upload_resends_only_the_last_item_while_awaiting_the_final_ack() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    assert up.stage == "final ack"
    assert items_sent(up.poll(up.deadline_s)) == [1]


def test_upload_timeout_follows_the_measured_round_trip() -> None:
    settings_ = LinkSettings(initial_timeout_s=0.5, min_timeout_s=0.01, max_timeout_s=1.0)
    up = Upload(make_items(30), MISSION, settings_)
    now = 0.0
    up.start(now)
    for seq in range(30):
        now += 0.03
        up.receive(Request(seq, MISSION), now)
    assert up.rtt.srtt_s == pytest.approx(0.03)
    assert up.deadline_s - now < 0.1


def test_upload_timeout_backs_off_but_stays_under_the_ceiling() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    gaps = []
    last = 0.0
    for _ in range(FAST.max_retries):
        deadline = up.deadline_s
        gaps.append(deadline - last)
        last = deadline
        up.poll(deadline)
    assert gaps == sorted(gaps)
    assert max(gaps) <= FAST.max_timeout_s + 1e-9


def test_upload_total_time_is_bounded() -> None:
    settings_ = LinkSettings(max_retries=1000, total_timeout_s=3.0)
    up = Upload(make_items(3), MISSION, settings_)
    up.start(0.0)
    now = 0.0
    while not up.done:
        now = up.deadline_s
        up.poll(now)
        if not up.done:  # the vehicle keeps re-requesting 0 but never progresses
            up.receive(Request(0, MISSION), now)
    assert now <= 3.0 + 1e-9
    assert up.diagnosis is not None and "within 3 s" in up.diagnosis.reason


def test_diagnosis_names_stage_seq_last_message_and_counts() -> None:
    up = Upload(make_items(4), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    while not up.done:
        up.poll(up.deadline_s)
    text = str(up.diagnosis)
    assert "upload of 4 mission items failed at item seq 1:" in text
    assert "MISSION_REQUEST_INT seq 1" in text
    assert f"retried {FAST.max_retries}" in text
    assert "sent " in text and "received 2" in text


# --- download ----------------------------------------------------------------------------------


def test_download_requests_a_window_then_acks_the_end() -> None:
    dl = Download(MISSION, FAST, window=2)
    assert dl.start(0.0) == [RequestList(MISSION)]
    assert dl.receive(Count(3, MISSION), 0.01) == [Request(0, MISSION), Request(1, MISSION)]
    items = make_items(3)
    assert dl.receive(Item(items[1]), 0.02) == [Request(2, MISSION)]
    assert dl.receive(Item(items[0]), 0.02) == []
    assert dl.receive(Item(items[2]), 0.03) == [Ack(MissionResult.ACCEPTED, MISSION)]
    assert dl.status is TransferStatus.SUCCEEDED
    assert dl.items == tuple(items)


def test_download_of_an_empty_list_acks_at_once() -> None:
    dl = Download(MISSION, FAST)
    dl.start(0.0)
    assert dl.receive(Count(0, MISSION), 0.01) == [Ack(MissionResult.ACCEPTED, MISSION)]
    assert dl.status is TransferStatus.SUCCEEDED and dl.items == ()


def test_download_resends_request_list_and_rerequests_lost_items() -> None:
    dl = Download(MISSION, FAST, window=1)
    dl.start(0.0)
    assert dl.poll(dl.deadline_s) == [RequestList(MISSION)]
    dl.receive(Count(2, MISSION), 0.5)
    assert dl.poll(dl.deadline_s) == [Request(0, MISSION)]


def test_download_ignores_duplicates_and_foreign_items() -> None:
    dl = Download(MISSION, FAST, window=4)
    dl.start(0.0)
    dl.receive(Count(2, MISSION), 0.01)
    items = make_items(2)
    dl.receive(Item(items[0]), 0.02)
    assert dl.receive(Item(items[0]), 0.02) == []
    assert dl.receive(Item(make_items(1, FENCE)[0]), 0.02) == []
    assert dl.receive(Count(2, MISSION), 0.02) == []  # our resent REQUEST_LIST, answered again
    assert dl.status is TransferStatus.RUNNING and dl.received_count == 1


def test_download_fails_retryably_when_the_list_changes_under_it() -> None:
    items = make_items(3)
    recount = Download(MISSION, FAST, window=4)
    recount.start(0.0)
    recount.receive(Count(3, MISSION), 0.01)
    recount.receive(Item(items[0]), 0.02)
    assert recount.receive(Count(5, MISSION), 0.03) == []
    assert recount.diagnosis is not None and recount.diagnosis.retryable
    assert "count 3, then 5" in recount.diagnosis.reason
    altered = Download(MISSION, FAST, window=4)
    altered.start(0.0)
    altered.receive(Count(3, MISSION), 0.01)
    altered.receive(Item(items[1]), 0.02)
    altered.receive(Item(dataclasses.replace(items[1], z=items[1].z + 10.0)), 0.03)
    assert altered.status is TransferStatus.FAILED
    assert altered.diagnosis is not None and "item 1 twice" in altered.diagnosis.reason


def test_a_transfer_fails_when_another_ground_station_talks_to_the_vehicle() -> None:
    for machine in (
        Upload(make_items(3), MISSION, FAST),
        Download(MISSION, FAST),
        Clear(MISSION, FAST),
    ):
        machine.start(0.0)
        machine.receive(ForeignTransfer("sysid 254 compid 190 sent the vehicle MISSION_COUNT"), 0.1)
        assert machine.status is TransferStatus.FAILED
        assert machine.diagnosis is not None and not machine.diagnosis.retryable
        assert "another ground station" in machine.diagnosis.reason
        assert "sysid 254" in machine.diagnosis.reason


def test_set_current_is_not_disturbed_by_other_stations() -> None:
    machine = SetCurrentItem(2, FAST)
    machine.start(0.0)
    machine.receive(ForeignTransfer("sysid 254 compid 190 sent the vehicle MISSION_COUNT"), 0.1)
    assert machine.status is TransferStatus.RUNNING


def test_count_refused_as_busy_is_a_retryable_busy_failure() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Ack(MissionResult.ERROR, MISSION), 0.05)
    assert up.diagnosis is not None and up.diagnosis.busy and up.diagnosis.retryable
    later = Upload(make_items(3), MISSION, FAST)
    later.start(0.0)
    later.receive(Request(0, MISSION), 0.01)
    later.receive(Ack(MissionResult.ERROR, MISSION), 0.05)
    assert later.diagnosis is not None and not later.diagnosis.busy


def test_expire_fails_for_good_and_cancels_on_the_vehicle() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    out = up.expire(5.0, "the command's --timeout of 5 s ran out")
    assert out == [Ack(MissionResult.OPERATION_CANCELLED, MISSION)]
    assert up.diagnosis is not None and not up.diagnosis.retryable
    assert "--timeout of 5 s" in str(up.diagnosis) and "seq 0" in str(up.diagnosis)


def test_download_gives_up_after_retries() -> None:
    dl = Download(MISSION, FAST)
    dl.start(0.0)
    dl.receive(Count(2, MISSION), 0.01)
    while not dl.done:
        dl.poll(dl.deadline_s)
    assert dl.diagnosis is not None
    assert dl.diagnosis.stage == "items" and dl.diagnosis.seq == 0


def test_download_fails_on_nack_naming_it() -> None:
    dl = Download(MISSION, FAST)
    dl.start(0.0)
    dl.receive(Ack(MissionResult.DENIED, MISSION), 0.01)
    assert dl.status is TransferStatus.FAILED
    assert "MAV_MISSION_DENIED" in str(dl.diagnosis)


# --- clear and set current -----------------------------------------------------------------------


def test_clear_resends_until_the_vehicle_acks() -> None:
    cl = Clear(FENCE, FAST)
    assert cl.start(0.0) == [ClearAll(FENCE)]
    assert cl.poll(cl.deadline_s) == [ClearAll(FENCE)]
    cl.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.4)
    assert not cl.done
    cl.receive(Ack(MissionResult.ACCEPTED, FENCE), 0.4)
    assert cl.status is TransferStatus.SUCCEEDED


def test_clear_all_accepts_the_ack_of_any_type() -> None:
    cl = Clear(MissionType.ALL, FAST)
    cl.start(0.0)
    cl.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.01)
    assert cl.status is TransferStatus.SUCCEEDED


def test_clear_refused_names_the_answer() -> None:
    cl = Clear(MISSION, FAST)
    cl.start(0.0)
    cl.receive(Ack(MissionResult.ERROR, MISSION), 0.01)
    assert cl.status is TransferStatus.FAILED
    assert "MAV_MISSION_ERROR" in str(cl.diagnosis)


def test_set_current_is_confirmed_only_by_mission_current() -> None:
    sc = SetCurrentItem(3, FAST)
    assert sc.start(0.0) == [CommandLong(MAV_CMD_DO_SET_MISSION_CURRENT, 3.0)]
    sc.receive(CommandAck(MAV_CMD_DO_SET_MISSION_CURRENT, CommandResult.ACCEPTED), 0.01)
    assert not sc.done
    sc.receive(CurrentSeq(1), 0.02)
    assert not sc.done
    sc.receive(CurrentSeq(3), 0.03)
    assert sc.status is TransferStatus.SUCCEEDED


def test_set_current_falls_back_to_the_message_when_the_command_is_unsupported() -> None:
    sc = SetCurrentItem(2, FAST)
    sc.start(0.0)
    out = sc.receive(CommandAck(MAV_CMD_DO_SET_MISSION_CURRENT, CommandResult.UNSUPPORTED), 0.01)
    assert out == [SetCurrent(2)]


def test_set_current_falls_back_to_the_message_when_the_command_goes_unanswered() -> None:
    sc = SetCurrentItem(2, FAST)
    sc.start(0.0)
    assert sc.poll(sc.deadline_s) == [SetCurrent(2)]


def test_rtt_estimator_timeout_stays_within_floor_and_ceiling() -> None:
    est = RttEstimator(FAST)
    assert est.timeout_s() == FAST.initial_timeout_s
    est.sample(0.0001)
    assert est.timeout_s() == FAST.min_timeout_s
    for _ in range(3):
        est.sample(10.0)
    assert est.timeout_s() == FAST.max_timeout_s


def test_rtt_estimate_shrugs_off_a_sample_inflated_by_the_vehicle_retry_timer() -> None:
    est = RttEstimator(LinkSettings(min_timeout_s=0.01))
    est.sample(0.25)  # the vehicle's first request was lost; it re-requested 0.25 s later
    for _ in range(4):
        est.sample(0.06)
    assert est.srtt_s == pytest.approx(0.06)
    assert est.timeout_s() < 0.1


# --- simulated vehicle over a faulty link --------------------------------------------------------


@dataclass
class SimVehicle:
    """A vehicle-side mission server in the style of PX4 (flavor px4) or ArduPilot (ardupilot)."""

    flavor: str
    stored: list[MissionItem] = field(default_factory=list)
    expected: int = -1
    count: int = 0
    retry_s: float = 0.25
    timer_s: float = math.inf
    idle_since_s: float = 0.0
    abort_after_s: float = 5.0
    committed: list[MissionItem] | None = None

    def request(self, now_s: float) -> list[Message]:
        self.timer_s = now_s + self.retry_s
        return [Request(self.expected, MISSION, int_form=self.flavor == "px4")]

    def receive(self, msg: Message, now_s: float) -> list[Message]:
        if isinstance(msg, Count):
            if self.expected > 0 and self.flavor == "px4":
                return [Ack(MissionResult.ERROR, MISSION)]
            self.count, self.expected, self.stored = msg.count, 0, []
            self.idle_since_s = now_s
            return self.request(now_s)
        if isinstance(msg, Item):
            if self.expected < 0:
                if self.flavor == "px4" and self.committed and msg.item.seq == self.count - 1:
                    return [Ack(MissionResult.ACCEPTED, MISSION)]
                return []
            if msg.item.seq != self.expected:
                if self.flavor == "ardupilot":
                    return [Ack(MissionResult.INVALID_SEQUENCE, MISSION)]
                return self.request(now_s)
            self.stored.append(msg.item)
            self.expected += 1
            self.idle_since_s = now_s
            if self.expected == self.count:
                self.expected, self.timer_s = -1, math.inf
                self.committed = list(self.stored)
                return [Ack(MissionResult.ACCEPTED, MISSION)]
            return self.request(now_s)
        if isinstance(msg, Ack) and msg.result == MissionResult.OPERATION_CANCELLED:
            self.expected, self.timer_s = -1, math.inf
        return []

    def poll(self, now_s: float) -> list[Message]:
        if now_s < self.timer_s:
            return []
        if now_s - self.idle_since_s > self.abort_after_s:
            self.expected, self.timer_s = -1, math.inf
            return [Ack(MissionResult.OPERATION_CANCELLED, MISSION)]
        return self.request(now_s)


@dataclass
class FaultyLink:
    """Delivers messages after a latency with jitter; drops and duplicates at random."""

    rng: np.random.Generator
    loss: float
    dup: float
    latency_s: float = 0.03
    jitter_s: float = 0.02
    drop: Callable[[str, Message], bool] | None = None
    """A scripted loss: ``drop(to, msg)`` True loses that copy (besides the random ``loss``)."""
    queue: list[tuple[float, int, str, Message]] = field(default_factory=list)
    order: int = 0

    def send(self, to: str, msgs: list[Message], now_s: float) -> None:
        for msg in msgs:
            copies = 1 + int(self.rng.random() < self.dup)
            for _ in range(copies):
                if self.rng.random() < self.loss:
                    continue
                if self.drop is not None and self.drop(to, msg):
                    continue
                t = now_s + self.latency_s + self.rng.random() * self.jitter_s
                self.order += 1
                heapq.heappush(self.queue, (t, self.order, to, msg))


@dataclass
class MavsdkSimVehicle(SimVehicle):
    """MAVSDK's MissionRawServer receiving an upload (mavlink_mission_transfer_server.cpp).

    It re-requests after 0.5 s without an item, but *any* item restarts that timer, the wrong
    ones included; it ignores items it did not ask for without a word, gives up after 5
    requests for one seq, sends its final ACK once and is silent from then on.
    """

    retry_s: float = 0.5
    requests: int = 0
    completed_s: float = math.nan

    def request(self, now_s: float) -> list[Message]:
        self.requests += 1
        return [Request(self.expected, MISSION)]

    def receive(self, msg: Message, now_s: float) -> list[Message]:
        if isinstance(msg, Count):
            if self.expected >= 0:
                return []  # busy: MAVSDK tells its user, not the link
            self.count, self.expected, self.stored = msg.count, 0, []
            self.timer_s, self.requests = now_s + self.retry_s, 0
            return self.request(now_s)
        if not isinstance(msg, Item) or self.expected < 0:
            return []
        self.timer_s = now_s + self.retry_s
        if msg.item.seq != self.expected:
            return []
        self.stored.append(msg.item)
        self.expected += 1
        if self.expected == self.count:
            self.expected, self.timer_s = -1, math.inf
            self.committed, self.completed_s = list(self.stored), now_s
            return [Ack(MissionResult.ACCEPTED, MISSION)]
        self.requests = 0
        return self.request(now_s)

    def poll(self, now_s: float) -> list[Message]:
        if now_s < self.timer_s:
            return []
        if self.requests >= 5:
            self.expected, self.timer_s = -1, math.inf
            return []
        self.timer_s = now_s + self.retry_s
        return self.request(now_s)


def run_upload(
    items: list[MissionItem],
    flavor: str,
    seed: int,
    loss: float,
    dup: float,
    *,
    drop: Callable[[str, Message], bool] | None = None,
    jitter_s: float = 0.02,
    sent: list[tuple[bool, list[int]]] | None = None,
) -> tuple[Upload, SimVehicle]:
    """Upload ``items`` to a simulated vehicle; ``sent`` collects the seqs of every batch of
    items the ground sent, with True for a timeout's resend and False for answers."""
    link = FaultyLink(np.random.default_rng(seed), loss, dup, jitter_s=jitter_s, drop=drop)
    vehicle = MavsdkSimVehicle(flavor) if flavor == "mavsdk" else SimVehicle(flavor)
    up = Upload(items, MISSION, LinkSettings(max_retries=12, total_timeout_s=60.0))
    now = 0.0
    link.send("vehicle", up.start(now), now)
    while not up.done:
        t_link = link.queue[0][0] if link.queue else math.inf
        now = min(t_link, up.deadline_s, vehicle.timer_s)
        assert now < math.inf
        if now == t_link:
            _, _, to, msg = heapq.heappop(link.queue)
            if to == "vehicle":
                link.send("ground", vehicle.receive(msg, now), now)
            else:
                answer = up.receive(msg, now)
                if sent is not None and items_sent(answer):
                    sent.append((False, items_sent(answer)))
                link.send("vehicle", answer, now)
        resent = up.poll(now)
        if sent is not None and items_sent(resent):
            sent.append((True, items_sent(resent)))
        link.send("vehicle", resent, now)
        link.send("ground", vehicle.poll(now), now)
    return up, vehicle


def test_simulated_upload_succeeds_through_thirty_percent_loss() -> None:
    items = make_items(40)
    up, vehicle = run_upload(items, "px4", seed=7, loss=0.3, dup=0.05)
    assert up.status is TransferStatus.SUCCEEDED
    assert vehicle.committed == items


SIM_RTT_S = 2 * 0.03
"""The simulated link's round trip when it has no jitter."""


def lose_first(kind: type, seqs: set[int]) -> Callable[[str, Message], bool]:
    """A scripted loss: the first copy of each vehicle message ``kind`` for a seq in ``seqs``."""
    pending = set(seqs)

    def drop(to: str, msg: Message) -> bool:
        seq = getattr(msg, "seq", None)
        if to == "ground" and isinstance(msg, kind) and seq in pending:
            pending.discard(seq)
            return True
        return False

    return drop


def test_two_requests_lost_in_a_row_cost_a_few_round_trips_not_mavsdk_s_retry_timer() -> None:
    # The request for 5 is lost, then (after item 5 went out ahead) the request for 6: item 6
    # must go out without waiting for MAVSDK, whose 0.5 s re-request timer every stray item of
    # ours restarts.
    items = make_items(20)
    clean, _ = run_upload(items, "mavsdk", seed=1, loss=0.0, dup=0.0, jitter_s=0.0)
    up, vehicle = run_upload(
        items, "mavsdk", seed=1, loss=0.0, dup=0.0, jitter_s=0.0, drop=lose_first(Request, {5, 6})
    )
    assert up.status is TransferStatus.SUCCEEDED
    assert vehicle.committed == items
    assert up.duration_s - clean.duration_s <= 6 * SIM_RTT_S


def test_resends_reach_one_item_further_per_timeout_up_to_the_window() -> None:
    up = Upload(make_items(10), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    bursts = [items_sent(up.poll(up.deadline_s)) for _ in range(4)]
    window = FAST.resend_window
    assert bursts[0] == [1, 2]
    assert bursts[1] == [1, 2, 3]
    assert bursts[-1] == list(range(1, 1 + window))


@pytest.mark.parametrize(
    "lost_requests", [set(), {8, 9}], ids=["last-item-requested", "last-item-sent-ahead"]
)
def test_a_lost_final_ack_is_given_up_on_within_a_few_round_trips(lost_requests: set[int]) -> None:
    # MAVSDK never repeats its final ACK: waiting longer only delays the readback that settles it.
    # With the requests for 8 and 9 lost too, 8 and 9 go out ahead of them; the vehicle stores
    # both, and then it is the same silence.
    items = make_items(10)
    lost_request = lose_first(Request, lost_requests)
    lost_ack = lose_first(Ack, {None})

    def drop(to: str, msg: Message) -> bool:
        return lost_request(to, msg) or lost_ack(to, msg)

    up, vehicle = run_upload(items, "mavsdk", seed=1, loss=0.0, dup=0.0, jitter_s=0.0, drop=drop)
    assert vehicle.committed == items
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and up.diagnosis.unconfirmed
    assert isinstance(vehicle, MavsdkSimVehicle)
    assert up.finished_s - vehicle.completed_s <= 10 * SIM_RTT_S


def test_px4_errors_for_the_strays_of_a_resend_do_not_hide_its_re_ack_of_the_last_item() -> None:
    # PX4 is done (its ACK was lost); a resend of 2, 3, 4 earns ERROR, ERROR ("No transfer")
    # and then, for the repeated last item, ACCEPTED.
    up = Upload(make_items(5), MISSION, FAST)
    up.start(0.0)
    for seq in range(3):
        up.receive(Request(seq, MISSION), 0.01 * (seq + 1))
    for _ in range(2):
        up.poll(up.deadline_s)  # resends 2, 3, then 2, 3, 4
    now = up.deadline_s
    assert items_sent(up.poll(now))[-1] == 4
    for dt in (0.01, 0.02):
        up.receive(Ack(MissionResult.ERROR, MISSION), now + dt)
    assert up.status is TransferStatus.RUNNING
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), now + 0.03)
    assert up.status is TransferStatus.SUCCEEDED


@settings(max_examples=60)
@given(
    n=st.integers(1, 25),
    flavor=st.sampled_from(["px4", "ardupilot", "mavsdk"]),
    seed=st.integers(0, 2**32 - 1),
    loss=st.sampled_from([0.0, 0.1, 0.3, 0.6, 0.9]),
    dup=st.sampled_from([0.0, 0.1, 0.4]),
)
def test_faulty_link_never_yields_a_false_upload_success(
    n: int, flavor: str, seed: int, loss: float, dup: float
) -> None:
    items = make_items(n)
    up, vehicle = run_upload(items, flavor, seed, loss, dup)
    if loss == 0.0:  # so the success branch below is exercised, not only the failure one
        assert up.status is TransferStatus.SUCCEEDED
    if up.status is TransferStatus.SUCCEEDED:
        assert vehicle.committed == items
    else:
        assert up.diagnosis is not None and up.diagnosis.reason


@settings(max_examples=40)
@given(
    n=st.integers(1, 25),
    flavor=st.sampled_from(["px4", "ardupilot", "mavsdk"]),
    seed=st.integers(0, 2**32 - 1),
    loss=st.sampled_from([0.1, 0.3, 0.6]),
)
def test_a_timeout_resends_a_short_run_in_order_never_a_flood(
    n: int, flavor: str, seed: int, loss: float
) -> None:
    # Politeness towards the real stacks: at most resend_window items per timeout, consecutive
    # and ascending, from an item the vehicle asked for to at most one past the furthest sent.
    sent: list[tuple[bool, list[int]]] = []
    run_upload(make_items(n), flavor, seed, loss, dup=0.1, sent=sent)
    window = LinkSettings().resend_window
    furthest = -1
    for is_resend, seqs in sent:
        if is_resend:
            assert 1 <= len(seqs) <= window
            assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
            assert seqs[-1] <= furthest + 1
        furthest = max(furthest, seqs[-1])


def run_download(
    items: list[MissionItem], seed: int, loss: float, dup: float, window: int
) -> Download:
    link = FaultyLink(np.random.default_rng(seed), loss, dup)
    dl = Download(MISSION, LinkSettings(max_retries=12), window=window)
    now = 0.0
    link.send("vehicle", dl.start(now), now)
    while not dl.done:
        t_link = link.queue[0][0] if link.queue else math.inf
        now = min(t_link, dl.deadline_s)
        if now == t_link:
            _, _, to, msg = heapq.heappop(link.queue)
            if to == "vehicle":
                reply: list[Message] = []
                if isinstance(msg, RequestList):
                    reply = [Count(len(items), MISSION)]
                elif isinstance(msg, Request) and msg.seq < len(items):
                    reply = [Item(items[msg.seq])]
                link.send("ground", reply, now)
            else:
                link.send("vehicle", dl.receive(msg, now), now)
        link.send("vehicle", dl.poll(now), now)
    return dl


@settings(max_examples=40)
@given(
    n=st.integers(0, 25),
    seed=st.integers(0, 2**32 - 1),
    loss=st.sampled_from([0.0, 0.2, 0.5, 0.9]),
    dup=st.sampled_from([0.0, 0.3]),
    window=st.integers(1, 6),
)
def test_faulty_link_never_yields_a_wrong_download(
    n: int, seed: int, loss: float, dup: float, window: int
) -> None:
    items = make_items(n)
    dl = run_download(items, seed, loss, dup, window)
    if loss == 0.0:  # so the success branch below is exercised, not only the failure one
        assert dl.status is TransferStatus.SUCCEEDED
    if dl.status is TransferStatus.SUCCEEDED:
        assert list(dl.items) == items
    else:
        assert dl.diagnosis is not None


def test_upload_accepts_the_ack_after_the_last_item_went_out_ahead_of_its_request() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    assert items_sent(up.poll(up.deadline_s)) == [1, 2]  # the request for 2 was lost
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), up.deadline_s)
    assert up.status is TransferStatus.SUCCEEDED


def test_download_ignores_stale_nacks_left_over_from_an_upload() -> None:
    dl = Download(MISSION, FAST)
    dl.start(0.0)
    assert dl.receive(Ack(MissionResult.INVALID_SEQUENCE, MISSION), 0.01) == []
    assert dl.receive(Ack(MissionResult.ERROR, MISSION), 0.01) == []
    assert dl.status is TransferStatus.RUNNING
    assert dl.receive(Count(0, MISSION), 0.02) == [Ack(MissionResult.ACCEPTED, MISSION)]


def test_download_gives_up_on_items_sooner_so_the_client_can_start_over() -> None:
    settings_ = LinkSettings(max_retries=20, download_item_retries=3)
    dl = Download(MISSION, settings_)
    dl.start(0.0)
    dl.receive(Count(2, MISSION), 0.01)
    while not dl.done:
        dl.poll(dl.deadline_s)
    assert dl.stats.retried == 3
    assert dl.diagnosis is not None and dl.diagnosis.retryable


def test_upload_error_after_the_last_item_went_out_asks_again_with_the_last_item() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    for seq in range(2):
        up.receive(Request(seq, MISSION), 0.01)
    up.poll(up.deadline_s)  # resends 1 and, ahead of its request, 2
    out = up.receive(Ack(MissionResult.ERROR, MISSION), 0.5)  # PX4: "No transfer" for stray 1
    assert items_sent(out) == [2]
    assert up.status is TransferStatus.RUNNING
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.6)  # PX4 re-ACKs the repeated last item
    assert up.status is TransferStatus.SUCCEEDED


def test_upload_error_repeated_for_the_last_item_fails_but_may_be_retried() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    up.receive(Ack(MissionResult.ERROR, MISSION), 0.03)
    up.receive(Ack(MissionResult.ERROR, MISSION), 0.04)
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and up.diagnosis.retryable
    assert "MAV_MISSION_ERROR" in up.diagnosis.reason


def test_upload_error_before_the_last_item_is_fatal() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Ack(MissionResult.ERROR, MISSION), 0.02)
    assert up.diagnosis is not None and not up.diagnosis.retryable


def test_duplicate_item_nacks_are_folded_into_one_warning_per_answer() -> None:
    from scoutgcs.link.client import collapse_warnings

    raw = [
        "vehicle answered MAV_MISSION_INVALID_SEQUENCE near seq 3 (a duplicate item; harmless)",
        "attempt 1 failed (timeout); restarting",
        "vehicle answered MAV_MISSION_INVALID_SEQUENCE near seq 9 (a duplicate item; harmless)",
        "vehicle answered MAV_MISSION_INVALID_SEQUENCE near seq 12 (a duplicate item; harmless)",
    ]
    assert collapse_warnings(raw) == [
        "vehicle answered MAV_MISSION_INVALID_SEQUENCE 3 times to duplicate items "
        "(harmless on a lossy link)",
        "attempt 1 failed (timeout); restarting",
    ]
    assert collapse_warnings(raw[1:2]) == raw[1:2]


def test_upload_shrugs_off_refusals_of_stale_duplicates_once_the_last_item_is_out() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    up.receive(Request(1, MISSION), 0.03)  # a duplicated request: the last item goes out twice
    for t_s in (0.04, 0.05):  # answers to duplicates of item 0 that were still in flight
        assert up.receive(Ack(MissionResult.INVALID_SEQUENCE, MISSION), t_s) == []
    assert up.status is TransferStatus.RUNNING
    up.receive(Ack(MissionResult.ACCEPTED, MISSION), 0.06)
    assert up.status is TransferStatus.SUCCEEDED


def test_upload_refusals_of_the_resent_last_item_mean_its_ack_was_lost() -> None:
    up = Upload(make_items(2), MISSION, FAST)
    up.start(0.0)
    up.receive(Request(0, MISSION), 0.01)
    up.receive(Request(1, MISSION), 0.02)
    now = up.deadline_s
    assert items_sent(up.poll(now)) == [1]  # no ACK: the last item again
    up.receive(Ack(MissionResult.INVALID_SEQUENCE, MISSION), now + 0.01)
    up.receive(Ack(MissionResult.INVALID_SEQUENCE, MISSION), now + 0.02)
    assert up.status is TransferStatus.FAILED
    assert up.diagnosis is not None and up.diagnosis.retryable
    assert "ACK never came" in up.diagnosis.reason


def test_diagnosis_of_a_one_item_upload_reads_in_the_singular_and_names_the_stage() -> None:
    up = Upload(make_items(1), MISSION, FAST)
    up.start(0.0)
    while not up.done:
        up.poll(up.deadline_s)
    text = str(up.diagnosis)
    assert text.startswith("upload of 1 mission item failed at the count stage:"), text


def test_a_count_only_download_ends_at_the_count_and_closes_it() -> None:
    dl = Download(MISSION, FAST, count_only=True)
    dl.start(0.0)
    assert dl.receive(Count(7, MISSION), 0.01) == [Ack(MissionResult.ACCEPTED, MISSION)]
    assert dl.status is TransferStatus.SUCCEEDED and dl.n_items == 7 and dl.items == ()


def test_download_fails_naming_a_count_for_another_list_when_it_repeats() -> None:
    dl = Download(FENCE, FAST)
    dl.start(0.0)
    assert dl.receive(Count(4, MISSION), 0.01) == []  # once: a late duplicate, perhaps
    assert dl.status is TransferStatus.RUNNING
    dl.receive(Count(4, MISSION), 0.02)
    assert dl.status is TransferStatus.FAILED and dl.diagnosis is not None
    assert "with MISSION_COUNT 4 (type 0), for its mission list" in dl.diagnosis.reason
    assert not dl.diagnosis.retryable


def test_download_fails_on_a_float_item_naming_it() -> None:
    dl = Download(MISSION, FAST)
    dl.start(0.0)
    dl.receive(Count(2, MISSION), 0.01)
    dl.receive(FloatItem(0, MISSION), 0.02)
    assert dl.status is TransferStatus.FAILED and dl.diagnosis is not None
    assert "float MISSION_ITEM (seq 0)" in dl.diagnosis.reason


def test_upload_fails_naming_requests_for_another_list() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    assert up.receive(Request(0, FENCE), 0.01) == []
    up.receive(Request(0, FENCE), 0.02)
    assert up.status is TransferStatus.FAILED and up.diagnosis is not None
    assert "MISSION_REQUEST_INT seq 0 (type 1), for its fence list" in up.diagnosis.reason


def test_an_expired_transfer_says_so_in_its_diagnosis() -> None:
    up = Upload(make_items(3), MISSION, FAST)
    up.start(0.0)
    assert up.expire(0.5, "out of time") == [Ack(MissionResult.OPERATION_CANCELLED, MISSION)]
    assert up.diagnosis is not None and up.diagnosis.expired
