"""The GCS side of download, clear and set-current.

Download asks for the count, then for one item at a time (PX4 only accepts requests for seq n
or n-1) with `MISSION_REQUEST_INT`, re-asks every `item_timeout_s`, and fails after `stall_s`
without progress. Clear and set-current re-send every `timeout_s`, at most `retries` times.
"""

from __future__ import annotations

from mission.items import MissionItem
from mission.link.errors import MissionClearError, MissionDownloadError, MissionLinkError
from mission.link.messages import (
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
    """Items 0..count-1 one by one: (items, re-sends, why it stopped early or None)."""
    items: list[MissionItem] = []
    clock = session.clock
    restart_s = min(max(8 * policy.item_timeout_s, policy.timeout_s), policy.stall_s)
    retries = 0
    started = last_progress = clock()
    while len(items) < count:
        seq = len(items)
        session.send(MissionRequestInt(seq=seq, mission_type=mission_type))
        deadline = min(clock() + policy.item_timeout_s, last_progress + restart_s)
        while len(items) == seq:
            msg = session.recv_reply(deadline, (MissionItemInt, MissionAck))
            if msg is None:
                break
            if isinstance(msg, MissionAck):
                if msg.mission_type == mission_type and msg.result not in _NOT_FATAL:
                    return items, retries, MissionDownloadError(msg.result, seq)
                continue
            assert isinstance(msg, MissionItemInt)
            if msg.seq == seq and msg.mission_type == mission_type:
                items.append(msg.item)
                last_progress = clock()
        if len(items) == seq:
            if clock() - last_progress >= restart_s:
                return items, retries, session.timeout("download", seq, started)
            retries += 1
    return items, retries, None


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
