"""The GCS side of a mission upload: `MISSION_COUNT`, answer every request, wait for the ACK.

- Every request is answered with `MISSION_ITEM_INT`, duplicates and legacy `MISSION_REQUEST` too.
- What the vehicle waits for is re-sent, paced for the vehicle (`Pacing`):
  `MISSION_COUNT` until the first request (every `item_timeout_s`; twice that to others), and
  the last item every `item_timeout_s` until the ACK. The items in between: to ArduPilot
  (re-requests only after 1 s) the pending item 3 times `item_timeout_s` apart, then every
  `timeout_s`; to PX4 (re-requests every 250 ms) nothing; to others such as MAVSDK (restart
  their 0.5 s timer on any item, give up after 5 requests) nothing, but each item twice once
  loss was seen, and a restart from `MISSION_COUNT` when requests stop (at most `retries`).
- `INVALID_SEQUENCE` is not fatal: ArduPilot sends it for a duplicate item and keeps waiting.
  In answer to a re-sent item k it means ArduPilot holds k and lost its request for k+1, so k+1
  is sent (ArduPilot accepts any item with the seq it waits for) instead of waiting 1 s; this
  chains at most `SPECULATION_WINDOW` items past the last request, and a request resets it.
- After the last item, ArduPilot answers nothing more once it has ACKed: if the ACK was lost and
  the vehicle stays silent for `timeout_s`, the upload ends unacknowledged and only the read-back
  can tell whether the vehicle holds the mission.
- The transfer fails after `stall_s` without progress.
- `progress(requested, total, resends)`, when given, is called when the vehicle asks for a new
  item, after every re-send and once more with `requested == total` when the vehicle ACCEPTED.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from mission.items import MissionItem
from mission.link.errors import upload_error
from mission.link.messages import (
    MavAutopilot,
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
SPECULATION_WINDOW = 3
UploadProgress = Callable[[int, int, int], None]  # (items requested, total, re-sends so far)


@dataclass(frozen=True, slots=True)
class Pacing:
    count_interval_s: float  # MISSION_COUNT re-send interval
    item_resends: int  # timer re-sends of a pending (not last) item, `item_timeout_s` apart
    slow_resend_s: float | None  # then keep re-sending it this far apart
    copies_under_loss: int  # copies of each answer once a re-request was seen
    restart_after_s: float | None  # restart from MISSION_COUNT after this long without requests


def pacing_for(autopilot: int | None, policy: RetryPolicy) -> Pacing:
    """How to re-send to this kind of vehicle (its heartbeat's `MAV_AUTOPILOT`)."""
    fast_s = policy.item_timeout_s
    if autopilot == MavAutopilot.ARDUPILOTMEGA:
        return Pacing(fast_s, item_resends=3, slow_resend_s=policy.timeout_s, copies_under_loss=1,
                      restart_after_s=None)  # fmt: skip
    if autopilot == MavAutopilot.PX4:
        return Pacing(fast_s, item_resends=0, slow_resend_s=None, copies_under_loss=1,
                      restart_after_s=None)  # fmt: skip
    # MAVSDK answers a repeated MISSION_COUNT with a BUSY event to its application: not too often.
    return Pacing(2 * fast_s, item_resends=0, slow_resend_s=None, copies_under_loss=2,
                  restart_after_s=2 * policy.timeout_s)  # fmt: skip


def numbered(items: Sequence[MissionItem], mission_type: int) -> list[MissionItem]:
    """Items as they go on the wire: seq 0..n-1 in order, all of `mission_type`."""
    return [
        dataclasses.replace(item, seq=seq, mission_type=mission_type)
        for seq, item in enumerate(items)
    ]


@dataclass
class _Times:
    """The clock readings an upload's timers run from (session clock, seconds)."""

    started: float
    last_progress: float  # a request past the highest seq so far (or the start)
    last_heard: float  # any reply
    last_request: float
    next_resend_at: float

    @classmethod
    def starting_at(cls, now: float, first_resend_s: float) -> _Times:
        return cls(now, now, now, now, now + first_resend_s)


class _Upload:
    def __init__(
        self,
        session: Session,
        items: list[MissionItem],
        mission_type: int,
        policy: RetryPolicy,
        progress: UploadProgress | None = None,
    ) -> None:
        self.session = session
        self.progress = progress
        self.items = items
        self.mission_type = mission_type
        self.policy = policy
        self.pacing = pacing_for(session.autopilot, policy)
        self.retries = 0
        self.restarts = 0
        self.highest = -1  # highest seq the vehicle requested so far
        self.newest = -1  # the item the vehicle is believed to wait after (requested or inferred)
        self.last_sends = 0  # times the last item was sent
        self.acked = False
        self.armed = False  # the newest item was re-sent since the last request
        self.resends_of_seq = 0  # timer re-sends of the newest item since its request
        self.loss_seen = False
        self.inferred = False  # newest advanced on an INVALID_SEQUENCE: counts as progress

    def send_item(self, seq: int) -> None:
        copies = self.pacing.copies_under_loss if self.loss_seen else 1
        for _ in range(copies):
            self.session.send(MissionItemInt(item=self.items[seq]))
        if seq == len(self.items) - 1:
            self.last_sends += 1

    def report(self, requested: int) -> None:
        if self.progress is not None:
            self.progress(requested, len(self.items), self.retries)

    def send_count(self) -> None:
        self.session.send(MissionCount(count=len(self.items), mission_type=self.mission_type))

    def run(self) -> int:
        """Upload; returns the number of re-sends (`acked` tells how it ended).

        Raises `MissionUploadError` for a refusing ACK and `MissionTimeoutError` when stuck.
        """
        session, policy, count = self.session, self.policy, len(self.items)
        times = _Times.starting_at(session.clock(), self.pacing.count_interval_s)
        self.send_count()
        while True:
            now = session.clock()
            if self.last_sends > 0 and now - times.last_heard >= policy.timeout_s:
                log.debug("no MISSION_ACK after the last item: leaving it to the read-back")
                return self.retries
            if now - times.last_progress >= policy.stall_s:
                if self.highest < 0:
                    raise session.timeout("upload (MISSION_COUNT)", None, times.started)
                raise session.timeout("upload", min(self.newest + 1, count - 1), times.started)
            if self._should_restart(now - times.last_request):
                log.debug("the vehicle stopped requesting at seq %d: restarting", self.newest + 1)
                self.highest, self.newest, self.restarts = -1, -1, self.restarts + 1
                self.loss_seen = True
                times.last_progress = times.last_request = now
                times.next_resend_at = now  # sends MISSION_COUNT just below
            if now >= times.next_resend_at:
                resends = self.retries
                times.next_resend_at = now + self._resend_pending()
                if self.retries != resends:
                    self.report(max(self.highest, 0))
            wait_until = min(times.next_resend_at, times.last_progress + policy.stall_s)
            msg = session.recv_reply(wait_until, _REPLIES)
            if msg is None:
                continue
            times.last_heard = session.clock()
            if isinstance(msg, MissionAck):
                if self._on_ack(msg, times):
                    return self.retries
            else:
                assert isinstance(msg, MissionRequestInt | MissionRequest)
                self._on_request(msg, times)

    def _on_ack(self, msg: MissionAck, times: _Times) -> bool:
        """True when this ACK ends the upload well (raises when it ends it badly)."""
        if msg.mission_type == self.mission_type and self._finished_by(msg):
            self.report(len(self.items))
            return True
        if self.inferred:
            self.inferred = False
            times.last_progress = self.session.clock()
        return False

    def _on_request(self, msg: MissionRequestInt | MissionRequest, times: _Times) -> None:
        """Send the requested item; a request past the highest so far is progress."""
        if msg.mission_type != self.mission_type or not 0 <= msg.seq < len(self.items):
            log.debug("ignoring request outside this upload: %s", msg)
            return
        times.last_request = times.last_heard
        if msg.seq <= self.highest:
            self.loss_seen = True
        self.send_item(msg.seq)
        self.armed = False
        if msg.seq != self.newest:
            self.resends_of_seq = 0
        self.newest = msg.seq
        if msg.seq > self.highest:
            self.highest = msg.seq
            self.resends_of_seq = 0
            times.last_progress = self.session.clock()
            self.report(msg.seq)
        times.next_resend_at = self.session.clock() + self.policy.item_timeout_s

    def _should_restart(self, since_request_s: float) -> bool:
        after_s = self.pacing.restart_after_s
        return (
            after_s is not None
            and self.highest >= 0
            and self.last_sends == 0
            and since_request_s >= after_s
            and self.restarts < self.policy.retries
        )

    def _resend_pending(self) -> float:
        """Re-send what the vehicle waits for, as pacing allows; returns the next interval."""
        if self.highest < 0:
            self.send_count()
            self.retries += 1
            return self.pacing.count_interval_s
        is_last = self.newest == len(self.items) - 1
        slow_s = self.pacing.slow_resend_s
        if is_last or self.resends_of_seq < self.pacing.item_resends or slow_s is not None:
            self.send_item(self.newest)
            self.retries += 1
            self.resends_of_seq += 1
            self.armed = True
        if is_last or self.resends_of_seq < self.pacing.item_resends or slow_s is None:
            return self.policy.item_timeout_s
        return slow_s

    def _finished_by(self, ack: MissionAck) -> bool:
        """True when the ACK ends the upload well; raises when it ends it badly."""
        count = len(self.items)
        if ack.result == MissionResult.ACCEPTED:
            self.acked = count == 0 or self.last_sends > 0
            return self.acked
        if ack.result == MissionResult.INVALID_SEQUENCE:
            # In answer to a re-sent item k: the vehicle holds k, its request for k+1 was lost.
            # (Chained, at most SPECULATION_WINDOW past the last request.)
            nxt = self.newest + 1
            if self.armed and nxt < count and nxt <= self.highest + SPECULATION_WINDOW:
                self.newest, self.resends_of_seq, self.inferred = nxt, 0, True
                self.send_item(nxt)
            return False
        seq = self.newest if self.newest >= 0 else None
        raise upload_error(ack.result, seq)


def upload_items(
    session: Session,
    items: Sequence[MissionItem],
    mission_type: int,
    policy: RetryPolicy,
    progress: UploadProgress | None = None,
) -> tuple[list[MissionItem], int, bool]:
    """Upload `items` (renumbered from 0): (the items as sent, re-sends, ACCEPTED seen)."""
    wire_items = numbered(items, mission_type)
    upload = _Upload(session, wire_items, mission_type, policy, progress)
    retries = upload.run()
    return wire_items, retries, upload.acked
