"""The GCS side of download, clear and set-current.

Download asks for the count, then for one item at a time (PX4 only accepts requests for seq n
or n-1) with `MISSION_REQUEST_INT`, re-asks every `item_timeout_s`, and fails after `stall_s`
without progress. Clear and set-current re-send every `timeout_s`, at most `retries` times.
"""

from __future__ import annotations

from mission.items import MissionItem
from mission.link.errors import MissionClearError, MissionDownloadError, MissionLinkError
from mission.link.messages import (
    MavAutopilot,
    Message,
    MissionAck,
    MissionClearAll,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionRequestInt,
    MissionRequestList,
    MissionResult,
    MissionSetCurrent,
    Targeted,
)
from mission.link.results import RetryPolicy
from mission.link.session import Session


def _control_exchange(
    session: Session,
    request: Targeted,
    kinds: tuple[type[Message], ...],
    phase: str,
    policy: RetryPolicy,
    wanted_seq: int | None = None,
) -> tuple[Message, int]:
    """Send `request` until a reply of `kinds` comes: (reply, re-sends)."""
    started = session.clock()
    for attempt in range(policy.retries + 1):
        session.send(request)
        deadline = session.clock() + policy.timeout_s
        while True:
            reply = session.recv_reply(deadline, kinds)
            if reply is None:
                break
            if isinstance(reply, MissionCurrent) and reply.seq != wanted_seq:
                continue  # the periodic report of the old current item
            if isinstance(reply, MissionAck) and reply.result == MissionResult.INVALID_SEQUENCE:
                continue  # a late answer to an item of an earlier upload
            reply_type = getattr(reply, "mission_type", None)
            request_type = getattr(request, "mission_type", None)
            if reply_type is not None and request_type is not None and reply_type != request_type:
                continue
            return reply, attempt
    raise session.timeout(phase, wanted_seq, started)


ARDUPILOT_WINDOW = 4  # download requests outstanding at once (ArduPilot only)
# ACKs that can arrive late from an earlier upload and say nothing about this download.
_NOT_FATAL = (MissionResult.ACCEPTED, MissionResult.INVALID_SEQUENCE)


def download_items(
    session: Session, mission_type: int, policy: RetryPolicy
) -> tuple[list[MissionItem], int]:
    """Read the vehicle's list of `mission_type`: (items, re-sends).

    A transfer the vehicle abandoned (MAVSDK gives up after 5 re-sends, PX4 aborts on an
    out-of-order request with ERROR) is restarted from `MISSION_REQUEST_LIST`, at most
    `retries` times.
    """
    retries = 0
    for restart in range(policy.retries + 1):
        count, count_retries = _request_count(session, mission_type, policy)
        items, item_retries, failure = _fetch_items(session, mission_type, count, policy)
        retries += count_retries + item_retries + restart
        if failure is None:
            session.send(MissionAck(result=MissionResult.ACCEPTED, mission_type=mission_type))
            return items, retries
        if restart == policy.retries:
            raise failure
    raise AssertionError("unreachable")


def _fetch_items(
    session: Session, mission_type: int, count: int, policy: RetryPolicy
) -> tuple[list[MissionItem], int, MissionLinkError | None]:
    """Items 0..count-1: (items, re-sends, why it stopped early or None).

    Up to `window` requests are outstanding (ArduPilot answers any seq in any order; PX4 and
    MAVSDK want them one by one); each is re-sent after `item_timeout_s`.
    """
    window = ARDUPILOT_WINDOW if session.autopilot == MavAutopilot.ARDUPILOTMEGA else 1
    got: dict[int, MissionItem] = {}
    requested_at: dict[int, float] = {}
    clock = session.clock
    # Only vehicles that give up on their own (MAVSDK: 5 sends per item) need an early restart.
    known = session.autopilot in (MavAutopilot.ARDUPILOTMEGA, MavAutopilot.PX4)
    quick_s = max(8 * policy.item_timeout_s, policy.timeout_s)
    restart_s = policy.stall_s if known else min(quick_s, policy.stall_s)
    retries = first_missing = 0
    started = last_progress = clock()
    while first_missing < count:
        now = clock()
        if now - last_progress >= restart_s:
            done = [got[seq] for seq in range(first_missing)]
            return done, retries, session.timeout("download", first_missing, started)
        for seq in range(first_missing, min(count, first_missing + window)):
            asked = requested_at.get(seq)
            if seq not in got and (asked is None or now - asked >= policy.item_timeout_s):
                retries += asked is not None
                session.send(MissionRequestInt(seq=seq, mission_type=mission_type))
                requested_at[seq] = now
        pending = [
            requested_at[s]
            for s in range(first_missing, first_missing + window)
            if s in requested_at and s not in got
        ]
        deadline = min([*(t + policy.item_timeout_s for t in pending), last_progress + restart_s])
        msg = session.recv_reply(deadline, (MissionItemInt, MissionAck))
        if isinstance(msg, MissionAck):
            if msg.mission_type == mission_type and msg.result not in _NOT_FATAL:
                done = [got[seq] for seq in range(first_missing)]
                return done, retries, MissionDownloadError(msg.result, first_missing)
        elif isinstance(msg, MissionItemInt) and _wanted(msg, mission_type, requested_at, got):
            got[msg.seq] = msg.item
            last_progress = clock()
            while first_missing in got:
                first_missing += 1
    return [got[seq] for seq in range(count)], retries, None


def _wanted(
    msg: MissionItemInt,
    mission_type: int,
    requested_at: dict[int, float],
    got: dict[int, MissionItem],
) -> bool:
    """An item we asked for and do not have yet."""
    return msg.mission_type == mission_type and msg.seq in requested_at and msg.seq not in got


def _request_count(session: Session, mission_type: int, policy: RetryPolicy) -> tuple[int, int]:
    """`MISSION_REQUEST_LIST` every `item_timeout_s` until `MISSION_COUNT`: (count, re-sends)."""
    started = session.clock()
    retries = -1
    while session.clock() - started < policy.stall_s:
        retries += 1
        session.send(MissionRequestList(mission_type=mission_type))
        deadline = min(session.clock() + policy.item_timeout_s, started + policy.stall_s)
        while True:
            reply = session.recv_reply(deadline, (MissionCount, MissionAck))
            if reply is None:
                break
            if getattr(reply, "mission_type", mission_type) != mission_type:
                continue
            if isinstance(reply, MissionCount):
                return reply.count, retries
            assert isinstance(reply, MissionAck)
            if reply.result not in _NOT_FATAL:
                raise MissionDownloadError(reply.result)
    raise session.timeout("download (MISSION_REQUEST_LIST)", None, started)


def clear_items(session: Session, mission_type: int, policy: RetryPolicy) -> int:
    """`MISSION_CLEAR_ALL` until ACKed; returns re-sends. Raises `MissionClearError`."""
    reply, retries = _control_exchange(
        session, MissionClearAll(mission_type=mission_type), (MissionAck,), "clear", policy
    )
    assert isinstance(reply, MissionAck)
    if reply.result != MissionResult.ACCEPTED:
        raise MissionClearError(reply.result)
    return retries


def set_current_item(session: Session, seq: int, policy: RetryPolicy) -> int:
    """`MISSION_SET_CURRENT` until `MISSION_CURRENT(seq)` comes back; returns re-sends."""
    _, retries = _control_exchange(
        session, MissionSetCurrent(seq=seq), (MissionCurrent,), "set current", policy, seq
    )
    return retries
