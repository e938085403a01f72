"""`COMMAND_LONG` to one vehicle, answered by `COMMAND_ACK`: retries, confirmation, IN_PROGRESS.

- The command is re-sent every `policy.timeout_s` without an ACK, at most `policy.retries`
  times, with `confirmation` incremented on each re-send (the vehicle can tell a repeat).
- `IN_PROGRESS` means the vehicle is working on it: re-sending stops and the final ACK is
  awaited, each further `IN_PROGRESS` (a progress report) extending the wait by
  `in_progress_timeout_s`.
- Only ACKs of the same command from the target system count (`Session` filters the sender).
Results carry the `MAV_RESULT` name: `CommandOutcome.result_name` on success (ACCEPTED),
`CommandRejectedError.result_name` on a refusal; `CommandTimeoutError` when no answer came.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.items import command_name
from mission.link.errors import MissionLinkError
from mission.link.messages import CommandAck, CommandLong, MavResult, mav_result_name
from mission.link.results import RetryPolicy
from mission.link.session import Session

IN_PROGRESS_TIMEOUT_S = 10.0
Params = tuple[float, float, float, float, float, float, float]


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """A command the vehicle ACCEPTED."""

    command: int
    result_name: str
    attempts: int  # COMMAND_LONGs sent
    duration_s: float
    via: str = "COMMAND_LONG"  # or MISSION_SET_CURRENT (the legacy fallback)

    @property
    def command_name(self) -> str:
        return command_name(self.command)


class CommandError(MissionLinkError):
    """A command that did not end ACCEPTED."""

    def __init__(self, command: int, message: str) -> None:
        self.command = command
        super().__init__(message)


class CommandRejectedError(CommandError):
    """The vehicle answered with a `MAV_RESULT` other than ACCEPTED (`result`, `result_name`)."""

    def __init__(self, command: int, result: int, detail: str = "") -> None:
        self.result = result
        self.result_name = mav_result_name(result)
        extra = f" ({detail})" if detail else ""
        super().__init__(
            command, f"{command_name(command)} refused: COMMAND_ACK {self.result_name}{extra}"
        )


class CommandTimeoutError(CommandError):
    """No final `COMMAND_ACK` within the retry budget."""

    def __init__(self, command: int, attempts: int, waited_s: float, in_progress: bool) -> None:
        self.attempts = attempts
        self.waited_s = waited_s
        self.in_progress = in_progress
        how = "stayed IN_PROGRESS" if in_progress else f"no COMMAND_ACK after {attempts} sends"
        super().__init__(command, f"{command_name(command)} timed out: {how}, {waited_s:.1f} s")


class CommandUnsupportedError(CommandError):
    """The command cannot be expressed for this vehicle (e.g. modes of an unknown autopilot)."""


def send_command(
    session: Session,
    command: int,
    params: Params = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    policy: RetryPolicy | None = None,
    in_progress_timeout_s: float = IN_PROGRESS_TIMEOUT_S,
) -> CommandOutcome:
    """Send `command` until its final ACK. Raises `CommandRejectedError`/`CommandTimeoutError`."""
    policy = policy or RetryPolicy()
    clock = session.clock
    started = clock()
    attempts = 0
    in_progress = False
    deadline = started
    while True:
        now = clock()
        if now >= deadline:
            if in_progress or attempts > policy.retries:
                raise CommandTimeoutError(command, attempts, now - started, in_progress)
            session.send(_command_long(command, attempts, params))
            attempts += 1
            deadline = clock() + policy.timeout_s
        reply = session.recv_reply(deadline, (CommandAck,))
        if not isinstance(reply, CommandAck) or reply.command != command:
            continue
        if reply.result == MavResult.IN_PROGRESS:
            in_progress = True
            deadline = clock() + in_progress_timeout_s
            continue
        if reply.result != MavResult.ACCEPTED:
            raise CommandRejectedError(command, reply.result)
        return CommandOutcome(command, mav_result_name(reply.result), attempts, clock() - started)


def _command_long(command: int, confirmation: int, params: Params) -> CommandLong:
    p1, p2, p3, p4, p5, p6, p7 = params
    return CommandLong(
        command=command, confirmation=min(confirmation, 255), param1=p1, param2=p2,
        param3=p3, param4=p4, param5=p5, param6=p6, param7=p7,
    )  # fmt: skip
