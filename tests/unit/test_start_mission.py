"""MISSION_START as a sans-IO machine: resent until acknowledged, refusals named."""

from __future__ import annotations

from scoutgcs.config import LinkSettings
from scoutgcs.link.messages import (
    MAV_CMD_MISSION_START,
    CommandAck,
    CommandLong,
    CommandResult,
    CurrentSeq,
)
from scoutgcs.link.transfer import StartMission, TransferStatus

FAST = LinkSettings(initial_timeout_s=0.2, min_timeout_s=0.05, max_timeout_s=0.5, max_retries=3)
START = CommandLong(MAV_CMD_MISSION_START, 0.0)


def test_start_mission_succeeds_on_accepted_ack() -> None:
    m = StartMission(FAST)
    assert m.start(0.0) == [START]
    m.receive(CommandAck(MAV_CMD_MISSION_START, CommandResult.ACCEPTED), 0.01)
    assert m.status is TransferStatus.SUCCEEDED


def test_start_mission_resends_the_command_when_the_ack_is_lost() -> None:
    m = StartMission(FAST)
    m.start(0.0)
    assert m.poll(m.deadline_s) == [START]
    assert not m.done


def test_start_mission_gives_up_after_the_retries() -> None:
    m = StartMission(FAST)
    m.start(0.0)
    for _ in range(10):
        if m.done:
            break
        m.poll(m.deadline_s)
    assert m.status is TransferStatus.FAILED
    assert m.diagnosis is not None and "start mission" in str(m.diagnosis)


def test_start_mission_refusal_names_the_result() -> None:
    m = StartMission(FAST)
    m.start(0.0)
    m.receive(CommandAck(MAV_CMD_MISSION_START, CommandResult.FAILED), 0.01)
    assert m.status is TransferStatus.FAILED
    assert "MAV_RESULT_FAILED" in str(m.diagnosis)


def test_start_mission_ignores_other_acks_and_messages() -> None:
    m = StartMission(FAST)
    m.start(0.0)
    m.receive(CommandAck(224, CommandResult.FAILED), 0.01)
    m.receive(CurrentSeq(3), 0.02)
    assert not m.done
    m.receive(CommandAck(MAV_CMD_MISSION_START, CommandResult.TEMPORARILY_REJECTED), 0.03)
    assert not m.done
