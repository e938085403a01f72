"""Addressing over one transport: stamp targets on what we send, filter what we receive.

Only replies from the target system count. The component must be the target's, except that the
first component of the target system that answers a mission message is accepted and then kept
(target component 0, or MAVSDK's server answering from component 191 instead of 1).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable

from mission.link.errors import ConnectionFailedError, MissionTimeoutError, MissionWrongSenderError
from mission.link.messages import Heartbeat, MavAutopilot, Message, Targeted
from mission.link.transport import Transport

log = logging.getLogger(__name__)

HEARTBEAT_PERIOD_S = 1.0
Clock = Callable[[], float]


class Session:
    """One GCS talking to one vehicle (target system/component) over a transport."""

    def __init__(
        self,
        transport: Transport,
        target_system: int = 1,
        target_component: int = 1,
        clock: Clock = time.monotonic,
    ) -> None:
        self.transport = transport
        self.target_system = target_system
        self.target_component = target_component
        self.clock = clock
        self.reply_component: int | None = target_component or None
        self.autopilot: int | None = None
        self.foreign_senders: set[tuple[int, int]] = set()
        self._heard_reply = False
        self._next_heartbeat_at = 0.0

    def send(self, msg: Targeted) -> None:
        addressed = dataclasses.replace(
            msg, target_system=self.target_system, target_component=self.target_component
        )
        log.debug("send %s", addressed)
        self.transport.send(addressed)

    def send_heartbeat_if_due(self) -> None:
        now = self.clock()
        if now >= self._next_heartbeat_at:
            self._next_heartbeat_at = now + HEARTBEAT_PERIOD_S
            self.transport.send(Heartbeat())

    def wait_heartbeat(self, timeout_s: float) -> Heartbeat:
        """Wait for a heartbeat from the target system, sending ours every second meanwhile."""
        deadline = self.clock() + timeout_s
        while True:
            self.send_heartbeat_if_due()
            now = self.clock()
            if now >= deadline:
                raise ConnectionFailedError(
                    f"no heartbeat from system {self.target_system} within {timeout_s:.1f} s"
                )
            msg = self.transport.recv(min(deadline, self._next_heartbeat_at) - now)
            if isinstance(msg, Heartbeat) and msg.src_system == self.target_system:
                self._note_heartbeat(msg)
                return msg

    def _note_heartbeat(self, msg: Heartbeat) -> None:
        if msg.autopilot != MavAutopilot.INVALID and (
            self.autopilot is None or msg.src_component == self.target_component
        ):
            self.autopilot = msg.autopilot

    def _addressed_to_us(self, msg: Message) -> bool:
        if not isinstance(msg, Targeted):
            return True
        return msg.target_system in (0, self.transport.system_id) and msg.target_component in (
            0,
            self.transport.component_id,
        )

    def recv_reply(self, deadline: float, kinds: tuple[type[Message], ...]) -> Message | None:
        """The next message of one of `kinds` from the target, or None at `deadline`."""
        while True:
            self.send_heartbeat_if_due()
            now = self.clock()
            if now >= deadline:
                return None
            msg = self.transport.recv(min(deadline, self._next_heartbeat_at) - now)
            if msg is None:
                continue
            if isinstance(msg, Heartbeat):
                if msg.src_system == self.target_system:
                    self._note_heartbeat(msg)
                continue
            if not isinstance(msg, kinds) or not self._addressed_to_us(msg):
                continue
            if self._from_target(msg):
                log.debug("recv %s", msg)
                return msg
            self.foreign_senders.add((msg.src_system, msg.src_component))
            log.debug("ignored from another sender: %s", msg)

    def _from_target(self, msg: Message) -> bool:
        if msg.src_system != self.target_system:
            return False
        if self.reply_component is None or (
            not self._heard_reply and msg.src_component != self.reply_component
        ):
            log.debug("accepting replies from component %d", msg.src_component)
            self.reply_component = msg.src_component
        if msg.src_component != self.reply_component:
            return False
        self._heard_reply = True
        return True

    def timeout(self, phase: str, seq: int | None, started: float) -> MissionTimeoutError:
        """The error for a wait that ran out: wrong sender if only others answered."""
        waited_s = self.clock() - started
        if self.foreign_senders:
            return MissionWrongSenderError(
                phase,
                expected=(self.target_system, self.target_component),
                seen=set(self.foreign_senders),
                seq=seq,
                waited_s=waited_s,
            )
        return MissionTimeoutError(phase, seq, waited_s)
