"""The GCS side of a mission upload: `MISSION_COUNT`, answer every request, wait for the ACK.

- What the vehicle waits for (`MISSION_COUNT` until the first request, then the newest requested
  item until the next request or the ACK) is re-sent every `item_timeout_s`; the transfer fails
  after `stall_s` (`retries * timeout_s`) without progress.
- Every request is answered with `MISSION_ITEM_INT`, duplicates and legacy `MISSION_REQUEST` too.
- `INVALID_SEQUENCE` is not fatal: ArduPilot sends it for a duplicate item and keeps waiting.
  In answer to a re-sent item k it means ArduPilot holds k and lost its request for k+1, so k+1
  is sent once (ArduPilot accepts any item with the seq it waits for) instead of waiting 1 s.
- After the last item, ArduPilot answers nothing more once it has ACKed: if the ACK was lost and
  the vehicle stays silent for `timeout_s`, the upload ends unacknowledged and only the read-back
  can tell whether the vehicle holds the mission.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

from mission.items import MissionItem
from mission.link.errors import upload_error
from mission.link.messages import (
    MissionAck,
    MissionCount,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
    MissionResult,
)
from mission.link.results import RetryPolicy
from mission.link.session import Session

log = logging.getLogger(__name__)

_REPLIES = (MissionRequestInt, MissionRequest, MissionAck)


def numbered(items: Sequence[MissionItem], mission_type: int) -> list[MissionItem]:
    """Items as they go on the wire: seq 0..n-1 in order, all of `mission_type`."""
    return [
        dataclasses.replace(item, seq=seq, mission_type=mission_type)
        for seq, item in enumerate(items)
    ]


class _Upload:
    def __init__(
        self, session: Session, items: list[MissionItem], mission_type: int, policy: RetryPolicy
    ) -> None:
        self.session = session
        self.items = items
        self.mission_type = mission_type
        self.policy = policy
        self.retries = 0
        self.highest = -1  # highest seq the vehicle requested so far
        self.last_sends = 0  # times the last item was sent
        self.acked = False
        self.armed = False  # the newest item was re-sent since the last request

    def send_item(self, seq: int) -> None:
        self.session.send(MissionItemInt(item=self.items[seq]))
        if seq == len(self.items) - 1:
            self.last_sends += 1

    def run(self) -> int:
        """Upload; returns the number of re-sends (`acked` tells how it ended).

        Raises `MissionUploadError` for a refusing ACK and `MissionTimeoutError` when stuck.
        """
        session, policy, count = self.session, self.policy, len(self.items)
        clock = session.clock
        started = last_progress = last_heard = clock()
        self.send_pending()
        next_resend_at = started + policy.item_timeout_s
        while True:
            now = clock()
            if self.last_sends > 0 and now - last_heard >= policy.timeout_s:
                log.debug("no MISSION_ACK after the last item: leaving it to the read-back")
                return self.retries
            if now - last_progress >= policy.stall_s:
                if self.highest < 0:
                    raise session.timeout("upload (MISSION_COUNT)", None, started)
                raise session.timeout("upload", min(self.highest + 1, count - 1), started)
            if now >= next_resend_at:
                self.send_pending()
                self.retries += 1
                self.armed = self.highest >= 0
                next_resend_at = now + policy.item_timeout_s
            msg = session.recv_reply(min(next_resend_at, last_progress + policy.stall_s), _REPLIES)
            if msg is None:
                continue
            last_heard = clock()
            if isinstance(msg, MissionAck):
                if msg.mission_type == self.mission_type and self._finished_by(msg):
                    return self.retries
                continue
            assert isinstance(msg, MissionRequestInt | MissionRequest)
            if msg.mission_type != self.mission_type or not 0 <= msg.seq < count:
                log.debug("ignoring request outside this upload: %s", msg)
                continue
            self.send_item(msg.seq)
            self.armed = False
            if msg.seq > self.highest:
                self.highest = msg.seq
                last_progress = clock()
            next_resend_at = clock() + policy.item_timeout_s

    def send_pending(self) -> None:
        """(Re-)send what the vehicle waits for: MISSION_COUNT, or the newest requested item."""
        if self.highest < 0:
            self.session.send(MissionCount(count=len(self.items), mission_type=self.mission_type))
        else:
            self.send_item(self.highest)

    def _finished_by(self, ack: MissionAck) -> bool:
        """True when the ACK ends the upload well; raises when it ends it badly."""
        count = len(self.items)
        all_requested = count == 0 or self.highest == count - 1
        if ack.result == MissionResult.ACCEPTED:
            self.acked = all_requested and (count == 0 or self.last_sends > 0)
            return self.acked
        if ack.result == MissionResult.INVALID_SEQUENCE:
            # In answer to a re-sent item k: the vehicle holds k, its request for k+1 was lost.
            if self.armed and self.highest + 1 < count:
                self.armed = False
                self.send_item(self.highest + 1)
            return False
        seq = self.highest if self.highest >= 0 else None
        raise upload_error(ack.result, seq)


def upload_items(
    session: Session, items: Sequence[MissionItem], mission_type: int, policy: RetryPolicy
) -> tuple[list[MissionItem], int, bool]:
    """Upload `items` (renumbered from 0): (the items as sent, re-sends, ACCEPTED seen)."""
    wire_items = numbered(items, mission_type)
    upload = _Upload(session, wire_items, mission_type, policy)
    retries = upload.run()
    return wire_items, retries, upload.acked
