"""COMMAND_LONG: re-sends with confirmation, IN_PROGRESS, refusals by MAV_RESULT name, and the
operator's actions as each autopilot wants them (scripted vehicles over the in-memory link)."""

from __future__ import annotations

import threading
from collections.abc import Callable

import pytest

from mission.link import RetryPolicy, memory_pair
from mission.link.actions import VehicleCommander
from mission.link.commands import (
    CommandRejectedError,
    CommandTimeoutError,
    CommandUnsupportedError,
    send_command,
)
from mission.link.messages import (
    CommandAck,
    CommandLong,
    Heartbeat,
    MavAutopilot,
    MavResult,
    MavType,
    Message,
    MissionCurrent,
    MissionSetCurrent,
)
from mission.link.session import Session

FAST = RetryPolicy(timeout_s=0.1, item_timeout_s=0.05, retries=3)
Responder = Callable[[Message], list[Message]]


def ack(msg: CommandLong, result: int, progress: int = 0) -> CommandAck:
    return CommandAck(
        target_system=255,
        target_component=190,
        command=msg.command,
        result=result,
        progress=progress,
    )


class Vehicle:
    """Answers each message with `respond(msg)`; records the commands it received."""

    def __init__(self, respond: Responder, autopilot: int = MavAutopilot.ARDUPILOTMEGA) -> None:
        self.gcs_end, self.end = memory_pair()
        self.respond = respond
        self.received: list[Message] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.session = Session(self.gcs_end)
        self.session.autopilot = autopilot

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.end.recv(0.02)
            if msg is None or isinstance(msg, Heartbeat):
                continue
            self.received.append(msg)
            for reply in self.respond(msg):
                self.end.send(reply)

    def commands(self) -> list[CommandLong]:
        return [m for m in self.received if isinstance(m, CommandLong)]

    def __enter__(self) -> Vehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)


def test_lost_acks_are_re_sent_with_confirmation_incremented() -> None:
    seen: list[int] = []

    def respond(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        seen.append(msg.confirmation)
        return [ack(msg, MavResult.ACCEPTED)] if len(seen) == 3 else []  # two ACKs lost

    with Vehicle(respond) as vehicle:
        outcome = send_command(vehicle.session, 400, (1, 0, 0, 0, 0, 0, 0), FAST)
    assert seen == [0, 1, 2]
    assert (outcome.result_name, outcome.attempts, outcome.command_name) == (
        "ACCEPTED",
        3,
        "COMPONENT_ARM_DISARM",
    )


def test_in_progress_stops_re_sending_and_waits_for_the_final_ack() -> None:
    def respond(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        return [ack(msg, MavResult.IN_PROGRESS, 10), ack(msg, MavResult.IN_PROGRESS, 60)]

    with Vehicle(respond) as vehicle:
        with pytest.raises(CommandTimeoutError) as err:
            send_command(vehicle.session, 300, policy=FAST, in_progress_timeout_s=0.3)
        assert err.value.in_progress and "IN_PROGRESS" in str(err.value)
        assert len(vehicle.commands()) == 1  # never re-sent once in progress

    def finish_later(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        final = ack(msg, MavResult.ACCEPTED)
        # the result comes three ACK timeouts later: only IN_PROGRESS keeps the client waiting
        threading.Timer(3 * FAST.timeout_s, lambda: holder[0].end.send(final)).start()
        return [ack(msg, MavResult.IN_PROGRESS, 20)]

    holder: list[Vehicle] = []
    with Vehicle(finish_later) as vehicle:
        holder.append(vehicle)
        outcome = send_command(vehicle.session, 300, policy=FAST)
        assert (outcome.result_name, outcome.attempts) == ("ACCEPTED", 1)
        assert len(vehicle.commands()) == 1


@pytest.mark.parametrize(
    "result", [MavResult.DENIED, MavResult.FAILED, MavResult.TEMPORARILY_REJECTED]
)
def test_refusal_carries_the_mav_result_name(result: MavResult) -> None:
    def respond(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        return [ack(msg, result)]

    with Vehicle(respond) as vehicle, pytest.raises(CommandRejectedError) as err:
        VehicleCommander(vehicle.session, FAST).disarm()
    assert err.value.result == result and err.value.result_name == result.name
    assert f"COMMAND_ACK {result.name}" in str(err.value)


def test_silence_times_out_after_the_retries_and_other_commands_acks_do_not_count() -> None:
    def respond(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        return [CommandAck(target_system=255, target_component=190, command=176, result=0)]

    with Vehicle(respond) as vehicle, pytest.raises(CommandTimeoutError) as err:
        send_command(vehicle.session, 400, policy=FAST)
    assert err.value.attempts == FAST.retries + 1
    assert len(vehicle.commands()) == FAST.retries + 1


def accept_all(msg: Message) -> list[Message]:
    return [ack(msg, MavResult.ACCEPTED)] if isinstance(msg, CommandLong) else []


@pytest.mark.parametrize(
    ("autopilot", "action", "command", "params"),
    [
        (MavAutopilot.ARDUPILOTMEGA, "arm", 400, (1.0, 0.0)),
        (MavAutopilot.ARDUPILOTMEGA, "disarm", 400, (0.0, 0.0)),
        (MavAutopilot.ARDUPILOTMEGA, "start", 300, (0.0, 0.0)),
        (MavAutopilot.ARDUPILOTMEGA, "hold", 176, (1.0, 17.0, 0.0)),  # BRAKE
        (MavAutopilot.ARDUPILOTMEGA, "resume", 176, (1.0, 3.0, 0.0)),  # AUTO
        (MavAutopilot.PX4, "hold", 176, (1.0, 4.0, 3.0)),  # AUTO / LOITER
        (MavAutopilot.PX4, "resume", 176, (1.0, 4.0, 4.0)),  # AUTO / MISSION
        (MavAutopilot.PX4, "rtl", 20, ()),
        (MavAutopilot.PX4, "land", 21, ()),
    ],
)
def test_each_action_is_the_command_its_autopilot_wants(
    autopilot: int, action: str, command: int, params: tuple[float, ...]
) -> None:
    with Vehicle(accept_all, autopilot) as vehicle:
        VehicleCommander(vehicle.session, FAST).run(action)
        sent = vehicle.commands()
    assert [m.command for m in sent] == [command]
    got = (sent[0].param1, sent[0].param2, sent[0].param3)[: len(params)]
    assert got == params


def test_hold_on_arducopter_falls_back_to_loiter_when_brake_is_refused() -> None:
    def respond(msg: Message) -> list[Message]:
        assert isinstance(msg, CommandLong)
        return [ack(msg, MavResult.FAILED if msg.param2 == 17 else MavResult.ACCEPTED)]

    with Vehicle(respond) as vehicle:
        VehicleCommander(vehicle.session, FAST).hold()
        assert [m.param2 for m in vehicle.commands()] == [17.0, 5.0]  # BRAKE, then LOITER


def test_arduplane_holds_in_loiter() -> None:
    with Vehicle(accept_all) as vehicle:
        kind = (MavAutopilot.ARDUPILOTMEGA, MavType.FIXED_WING)
        VehicleCommander(vehicle.session, FAST, kind=lambda: kind).hold()
        assert [m.param2 for m in vehicle.commands()] == [12.0]


def test_set_current_uses_224_and_the_legacy_message_only_when_unsupported() -> None:
    with Vehicle(accept_all) as vehicle:
        outcome = VehicleCommander(vehicle.session, FAST).set_current(4)
        assert outcome.via == "COMMAND_LONG"
        assert [(m.command, m.param1) for m in vehicle.commands()] == [(224, 4.0)]
        assert not any(isinstance(m, MissionSetCurrent) for m in vehicle.received)

    def old_vehicle(msg: Message) -> list[Message]:
        if isinstance(msg, CommandLong):
            return [ack(msg, MavResult.UNSUPPORTED)]
        if isinstance(msg, MissionSetCurrent):
            return [MissionCurrent(seq=msg.seq, total=9)]
        return []

    with Vehicle(old_vehicle) as vehicle:
        outcome = VehicleCommander(vehicle.session, FAST).set_current(4)
        assert (outcome.via, outcome.result_name) == ("MISSION_SET_CURRENT", "ACCEPTED")
        assert [m.seq for m in vehicle.received if isinstance(m, MissionSetCurrent)] == [4]


def test_set_current_refused_is_not_retried_the_legacy_way() -> None:
    def respond(msg: Message) -> list[Message]:
        return [ack(msg, MavResult.DENIED)] if isinstance(msg, CommandLong) else []

    with Vehicle(respond) as vehicle, pytest.raises(CommandRejectedError):
        VehicleCommander(vehicle.session, FAST).set_current(40)
    assert not any(isinstance(m, MissionSetCurrent) for m in vehicle.received)


def test_unknown_actions_and_modes_of_unknown_autopilots_are_errors() -> None:
    with Vehicle(accept_all, MavAutopilot.GENERIC) as vehicle:
        commander = VehicleCommander(vehicle.session, FAST)
        with pytest.raises(ValueError, match="command must be one of"):
            commander.run("fly")
        with pytest.raises(ValueError, match="needs seq"):
            commander.run("set-current")
        with pytest.raises(CommandUnsupportedError, match="modes of autopilot 0"):
            commander.hold()
        assert vehicle.commands() == []
