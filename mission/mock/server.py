"""The vehicle side of the mission protocol, as a state machine without I/O.

`handle(msg, now)` and `tick(now)` return the messages to send; the caller owns the clock and
the link (see `autopilot.py`). Behaviour follows a `Profile` (ArduPilot or PX4).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, field

from mission.items import Frame, MissionItem, MissionType, renumber
from mission.link.compare import canonical_frame
from mission.link.messages import (
    Message,
    MissionAck,
    MissionClearAll,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
    MissionRequestList,
    MissionResult,
    MissionSetCurrent,
    MissionWritePartialList,
)
from mission.mock.profiles import DO_JUMP, Profile

log = logging.getLogger(__name__)

NO_ANSWER = -1  # `reject` value: ignore every mission message
_REJECT_AT_COUNT = (MissionResult.NO_SPACE, MissionResult.DENIED)
_INT_TWIN: dict[int, int] = {
    Frame.GLOBAL: Frame.GLOBAL_INT,
    Frame.GLOBAL_RELATIVE_ALT: Frame.GLOBAL_RELATIVE_ALT_INT,
    Frame.GLOBAL_TERRAIN_ALT: Frame.GLOBAL_TERRAIN_ALT_INT,
}
PX4_DOWNLOAD_TIMEOUT_S = 5.0
StoredCallback = Callable[[int, list[MissionItem]], None]


@dataclass
class _Receive:
    """An upload in progress (also a partial write)."""

    mission_type: int
    partner: tuple[int, int]
    first: int
    last: int  # inclusive
    expected: int
    last_receive_s: float
    last_request_s: float
    staged: list[MissionItem] = field(default_factory=list)


@dataclass
class _Send:
    """A PX4 download in progress."""

    mission_type: int
    partner: tuple[int, int]
    expected: int
    last_activity_s: float


def _partner(msg: Message) -> tuple[int, int]:
    return msg.src_system, msg.src_component


def _ack(msg: Message, result: int, mission_type: int) -> MissionAck:
    return MissionAck(
        target_system=msg.src_system,
        target_component=msg.src_component,
        result=result,
        mission_type=mission_type,
    )


class MissionServer:
    """The mission lists of one vehicle and the protocol that reads and writes them."""

    def __init__(
        self,
        profile: Profile,
        home: MissionItem,
        capacity: int = 700,
        reject: int | None = None,
        on_stored: StoredCallback | None = None,
    ) -> None:
        self.profile = profile
        self.home = home
        self.capacity = capacity
        self.reject = reject
        self.on_stored = on_stored
        self.lists: dict[int, list[MissionItem]] = {int(t): [] for t in MissionType if t != 255}
        self.current_seq = 0
        self._rx: _Receive | None = None
        self._tx: _Send | None = None
        self._last_done: tuple[tuple[int, int], int, int] | None = None  # partner, type, count

    @property
    def busy(self) -> bool:
        return self._rx is not None or self._tx is not None

    def as_mission_file(self, items: list[MissionItem]) -> list[MissionItem]:
        """A stored mission as a mission file (home row at seq 0). PX4 stores no home item (its
        seq 0 is flown), so its home goes in front; ArduPilot's seq 0 is its home already."""
        if self.profile.home_at_seq0 or not items:
            return renumber(items)
        return renumber([self.home, *items])

    def from_mission_file(self, items: list[MissionItem]) -> list[MissionItem]:
        """A mission file's items as this vehicle stores them: PX4 without the home row."""
        return renumber(items if self.profile.home_at_seq0 else items[1:])

    def handle(self, msg: Message, now: float) -> list[Message]:
        if self.reject == NO_ANSWER:
            return []
        handlers: dict[type[Message], Callable[[Message, float], list[Message]]] = {
            MissionCount: self._on_count,
            MissionWritePartialList: self._on_partial,
            MissionItemInt: self._on_item,
            MissionRequestList: self._on_request_list,
            MissionRequestInt: self._on_request,
            MissionRequest: self._on_request,
            MissionAck: self._on_ack,
            MissionClearAll: self._on_clear,
            MissionSetCurrent: self._on_set_current,
        }
        handler = handlers.get(type(msg))
        if handler is None:
            return []
        return handler(msg, now)

    # -- upload -------------------------------------------------------------------------

    def _request(self, rx: _Receive) -> Message:
        kind = MissionRequest if self.profile.legacy_requests else MissionRequestInt
        return kind(
            target_system=rx.partner[0],
            target_component=rx.partner[1],
            seq=rx.expected,
            mission_type=rx.mission_type,
        )

    def _on_count(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionCount)
        mt, rx = msg.mission_type, self._rx
        if mt not in self.lists:
            return [_ack(msg, MissionResult.UNSUPPORTED, mt)]
        if rx is not None:
            if _partner(msg) != rx.partner:
                busy = MissionResult.ERROR if self.profile.count_restarts_at_seq0 else None
                return [_ack(msg, busy or MissionResult.DENIED, mt)]
            if self.profile.count_restarts_at_seq0:  # PX4: our request 0 was probably lost
                if rx.expected == rx.first == 0 and rx.mission_type == mt:
                    rx.last_request_s = now
                    return [self._request(rx)]
                return [_ack(msg, MissionResult.ERROR, mt)]
            self._rx = None  # ArduPilot: the same GCS restarts its upload
        if self._tx is not None:
            return [_ack(msg, MissionResult.ERROR, mt)]
        if self.reject in _REJECT_AT_COUNT:
            return [_ack(msg, self.reject, mt)]
        if msg.count > self.capacity:
            return [_ack(msg, MissionResult.NO_SPACE, mt)]
        if msg.count == 0:
            self._store(mt, [])
            return [_ack(msg, MissionResult.ACCEPTED, mt)]
        if not self.profile.atomic_upload:
            del self.lists[mt][msg.count :]  # ArduPilot truncates, then writes as items come
        self._rx = _Receive(mt, _partner(msg), 0, msg.count - 1, 0, now, now)
        return [self._request(self._rx)]

    def _on_partial(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionWritePartialList)
        mt = msg.mission_type
        if not self.profile.partial_write or mt not in self.lists:
            return [_ack(msg, MissionResult.UNSUPPORTED, mt)]
        size = len(self.lists[mt])
        start, end = msg.start_index, msg.end_index
        if start > size or end > size or end < start or start < 0:
            return [_ack(msg, MissionResult.ERROR, mt)]
        self._rx = _Receive(mt, _partner(msg), start, end, start, now, now)
        return [self._request(self._rx)]

    def _on_item(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionItemInt)
        rx, seq = self._rx, msg.seq
        if rx is None:
            done = self._last_done
            if self.profile.reack_last_item and done == (_partner(msg), msg.mission_type, seq + 1):
                return [_ack(msg, MissionResult.ACCEPTED, msg.mission_type)]
            return []  # ArduPilot has no upload link any more: nothing is sent
        if msg.mission_type != rx.mission_type:
            return []
        if seq != rx.expected:
            if self.profile.ack_wrong_seq:
                return [_ack(msg, MissionResult.INVALID_SEQUENCE, rx.mission_type)]
            return []
        if _partner(msg) != rx.partner:
            if self.profile.ack_wrong_seq:
                return [_ack(msg, MissionResult.DENIED, rx.mission_type)]
            return []
        result = self._check(msg.item, rx)
        if result != MissionResult.ACCEPTED:
            self._rx = None
            return [_ack(msg, result, rx.mission_type)]
        item = dataclasses.replace(msg.item, seq=seq, mission_type=rx.mission_type)
        if self.profile.atomic_upload:
            rx.staged.append(item)
        else:
            target = self.lists[rx.mission_type]
            if seq < len(target):
                target[seq] = item
            else:
                target.append(item)
        rx.expected += 1
        rx.last_receive_s = now
        if rx.expected <= rx.last:
            rx.last_request_s = now
            return [self._request(rx)]
        self._rx = None
        stored = rx.staged if self.profile.atomic_upload else self.lists[rx.mission_type]
        self._store(rx.mission_type, stored)
        self._last_done = (rx.partner, rx.mission_type, rx.last + 1)
        return [_ack(msg, MissionResult.ACCEPTED, rx.mission_type)]

    def _check(self, item: MissionItem, rx: _Receive) -> int:
        rejecting = self.reject is not None and self.reject not in _REJECT_AT_COUNT
        if rejecting and self.reject is not None and item.seq == rx.first:
            return self.reject
        if rx.mission_type == MissionType.MISSION:
            result = self.profile.check_item(item.frame, item.command)
            if result != MissionResult.ACCEPTED:
                return result
            if item.command == DO_JUMP and not 0 < int(item.param1) <= rx.last:
                return MissionResult.ERROR
        return MissionResult.ACCEPTED

    def _store(self, mission_type: int, items: list[MissionItem]) -> None:
        self.lists[mission_type] = list(items)
        if mission_type == MissionType.MISSION and self.current_seq >= len(items):
            self.current_seq = 0
        log.debug("stored %d items of mission type %d", len(items), mission_type)
        if self.on_stored is not None:
            self.on_stored(mission_type, list(items))

    # -- download -----------------------------------------------------------------------

    def _on_request_list(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionRequestList)
        mt = msg.mission_type
        if mt not in self.lists:
            return [_ack(msg, MissionResult.UNSUPPORTED, mt)]
        if self._rx is not None:
            busy = MissionResult.ERROR if self.profile.strict_download else MissionResult.DENIED
            return [_ack(msg, busy, mt)]
        if self.profile.strict_download:
            self._tx = _Send(mt, _partner(msg), 0, now)
        count = len(self.lists[mt])
        return [
            MissionCount(
                target_system=msg.src_system,
                target_component=msg.src_component,
                count=count,
                mission_type=mt,
            )
        ]

    def _on_request(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionRequestInt | MissionRequest)
        mt, seq = msg.mission_type, msg.seq
        if self._rx is not None:
            if self.profile.strict_download:
                return []  # PX4: during an upload, requests are not for us
            return [_ack(msg, MissionResult.DENIED, mt)]
        if mt not in self.lists:
            return [_ack(msg, MissionResult.UNSUPPORTED, mt)]
        if self.profile.strict_download:
            tx = self._tx
            if tx is None or tx.partner != _partner(msg) or tx.mission_type != mt:
                return [_ack(msg, MissionResult.ERROR, mt)]
            if seq == tx.expected:
                tx.expected += 1
            elif seq != tx.expected - 1:
                self._tx = None
                return [_ack(msg, MissionResult.ERROR, mt)]
            tx.last_activity_s = now
        items = self.lists[mt]
        if not 0 <= seq < len(items):
            return [_ack(msg, MissionResult.ERROR, mt)]
        item = items[seq]
        if self.profile.home_at_seq0 and mt == MissionType.MISSION and seq == 0:
            item = self.home
        legacy = isinstance(msg, MissionRequest)
        if self.profile.int_frames_on_read and not legacy:
            item = dataclasses.replace(item, frame=int(_INT_TWIN.get(item.frame, item.frame)))
        elif legacy:
            item = dataclasses.replace(item, frame=canonical_frame(item.frame))
        return [
            MissionItemInt(
                target_system=msg.src_system,
                target_component=msg.src_component,
                item=item,
                legacy_float=legacy,
            )
        ]

    def _on_ack(self, msg: Message, now: float) -> list[Message]:
        tx = self._tx
        if tx is not None and tx.partner == _partner(msg):
            self._tx = None
        return []

    # -- clear, current, timers ----------------------------------------------------------

    def _on_clear(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionClearAll)
        if self.profile.busy_ignores_control and self.busy:
            return []
        if self._rx is not None:
            return [_ack(msg, MissionResult.ERROR, msg.mission_type)]
        types = list(self.lists) if msg.mission_type == MissionType.ALL else [msg.mission_type]
        if any(t not in self.lists for t in types):
            return [_ack(msg, MissionResult.UNSUPPORTED, msg.mission_type)]
        for mission_type in types:
            self._store(mission_type, [])
        return [_ack(msg, MissionResult.ACCEPTED, msg.mission_type)]

    def _on_set_current(self, msg: Message, now: float) -> list[Message]:
        assert isinstance(msg, MissionSetCurrent)
        if self.profile.busy_ignores_control and self.busy:
            return []
        if not 0 <= msg.seq < len(self.lists[MissionType.MISSION]):
            return []
        self.current_seq = msg.seq
        return [self.mission_current()]

    def mission_current(self) -> MissionCurrent:
        return MissionCurrent(seq=self.current_seq, total=len(self.lists[MissionType.MISSION]))

    def tick(self, now: float) -> list[Message]:
        """Timers: re-request a pending item, abandon a stalled upload or download."""
        out: list[Message] = []
        rx = self._rx
        if rx is not None:
            if now - rx.last_receive_s > self.profile.give_up_s:
                self._rx = None
                log.debug("upload timed out waiting for seq %d", rx.expected)
                if self.profile.cancel_ack:
                    out.append(
                        MissionAck(
                            target_system=rx.partner[0],
                            target_component=rx.partner[1],
                            result=MissionResult.OPERATION_CANCELLED,
                            mission_type=rx.mission_type,
                        )
                    )
            elif now - rx.last_request_s > self.profile.rerequest_s:
                rx.last_request_s = now
                out.append(self._request(rx))
        tx = self._tx
        if tx is not None and now - tx.last_activity_s > PX4_DOWNLOAD_TIMEOUT_S:
            self._tx = None
        return out

    def next_timer_s(self) -> float | None:
        """When `tick` next has something to do (None: no timer running)."""
        rx = self._rx
        if rx is None:
            return None if self._tx is None else self._tx.last_activity_s + PX4_DOWNLOAD_TIMEOUT_S
        return min(
            rx.last_request_s + self.profile.rerequest_s, rx.last_receive_s + self.profile.give_up_s
        )
