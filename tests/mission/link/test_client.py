"""The protocol client over the in-memory transport, against the mock and scripted vehicles."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest

from mission.items import Frame, MissionItem, MissionType
from mission.link import (
    MissionClient,
    MissionDeniedError,
    MissionNoSpaceError,
    MissionTimeoutError,
    MissionUploadError,
    MissionVerifyError,
    MissionWrongSenderError,
    RetryPolicy,
    memory_pair,
)
from mission.link.messages import (
    Heartbeat,
    MavAutopilot,
    Message,
    MissionAck,
    MissionCount,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
    MissionRequestList,
    MissionResult,
)
from mission.mock import MockAutopilot

FAST = RetryPolicy(timeout_s=0.2, item_timeout_s=0.05, retries=3)
Responder = Callable[[Message], list[Message]]


def mission(n: int) -> list[MissionItem]:
    home = MissionItem.home(-35.0, 149.0, 500.0)
    wps = [
        MissionItem.waypoint(-35.0 + i * 1e-4, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(n - 1)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


@contextmanager
def mock_client(
    profile: str = "ardupilot", **kwargs: object
) -> Iterator[tuple[MissionClient, MockAutopilot]]:
    gcs_end, vehicle_end = memory_pair()
    autopilot = MockAutopilot("memory", profile=profile, transport=vehicle_end, **kwargs)  # type: ignore[arg-type]
    with autopilot, MissionClient(gcs_end, policy=FAST) as client:
        client.wait_heartbeat(2.0)
        yield client, autopilot


class Scripted:
    """A vehicle that answers each message with `respond(msg)`; records what it received."""

    def __init__(self, respond: Responder, ids: tuple[int, int] = (1, 1)) -> None:
        self.gcs_end, self.end = memory_pair(ids_b=ids)
        self.respond = respond
        self.received: list[Message] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.end.recv(0.02)
            if msg is None or isinstance(msg, Heartbeat):
                continue
            self.received.append(msg)
            for reply in self.respond(msg):
                self.end.send(reply)

    def __enter__(self) -> MissionClient:
        self._thread.start()
        return MissionClient(self.gcs_end, policy=FAST)

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)

    def sent_items(self) -> list[MissionItemInt]:
        return [m for m in self.received if isinstance(m, MissionItemInt)]


def to_gcs(**fields: object) -> dict[str, object]:
    return {"target_system": 255, "target_component": 190, **fields}


def test_upload_verifies_against_the_mock_and_skips_ardupilot_home() -> None:
    items = mission(6)
    with mock_client("ardupilot") as (client, autopilot):
        result = client.upload(items)
        assert result.verified and result.items_sent == 6
        assert result.skipped_seqs == (0,)
        assert autopilot.mission() == items
        back = client.download()
        assert back.items[1:] == items[1:]
        assert back.items[0] != items[0]  # ArduPilot's own home


def test_upload_to_px4_verifies_through_the_frame_6_report() -> None:
    items = mission(4)
    with mock_client("px4") as (client, _autopilot):
        assert client.autopilot == MavAutopilot.PX4
        result = client.upload(items)
        assert result.verified and result.skipped_seqs == ()
        assert {i.frame for i in result.read_back[1:]} == {Frame.GLOBAL_RELATIVE_ALT_INT}


def test_fence_and_rally_types_are_uploaded_to_their_own_lists() -> None:
    fence = [dataclasses.replace(i, command=5003) for i in mission(3)]
    with mock_client("ardupilot") as (client, autopilot):
        client.upload(fence, mission_type=MissionType.FENCE)
        client.upload(mission(2), mission_type=MissionType.RALLY)
        assert [i.command for i in autopilot.mission(MissionType.FENCE)] == [5003] * 3
        assert len(autopilot.mission(MissionType.RALLY)) == 2
        assert autopilot.mission(MissionType.MISSION) == []
        assert client.download(MissionType.FENCE).items[0].mission_type == MissionType.FENCE


def test_clear_and_set_current() -> None:
    with mock_client("ardupilot") as (client, autopilot):
        client.upload(mission(5))
        assert client.set_current(3).seq == 3
        assert autopilot.server.current_seq == 3
        client.clear()
        assert autopilot.mission() == []
        with pytest.raises(MissionTimeoutError) as err:
            client.set_current(3)  # no such item any more: no MISSION_CURRENT(3)
        assert err.value.phase == "set current"


def serve(items: list[MissionItem], ack: bool = True, legacy: bool = False) -> Responder:
    """A minimal vehicle: requests every item once, ACKs, serves downloads of `items`."""

    def respond(msg: Message) -> list[Message]:
        kind = MissionRequest if legacy else MissionRequestInt
        if isinstance(msg, MissionCount):
            return [kind(seq=0, **to_gcs())]
        if isinstance(msg, MissionItemInt) and msg.target_system == 1:
            if msg.seq + 1 < len(items):
                return [kind(seq=msg.seq + 1, **to_gcs())]
            return [MissionAck(result=0, **to_gcs())] if ack else []
        if isinstance(msg, MissionRequestList):
            return [MissionCount(count=len(items), **to_gcs())]
        if isinstance(msg, MissionRequestInt):
            return [MissionItemInt(item=items[msg.seq], **to_gcs())]
        return []

    return respond


def test_legacy_requests_are_answered_with_mission_item_int() -> None:
    items = mission(3)
    vehicle = Scripted(serve(items, legacy=True))
    with vehicle as client:
        assert client.upload(items).verified
    sent = vehicle.sent_items()
    assert [m.seq for m in sent] == [0, 1, 2]
    assert not any(m.legacy_float for m in sent)


def test_duplicate_requests_are_answered_again() -> None:
    items = mission(3)
    inner = serve(items)

    def doubled(msg: Message) -> list[Message]:
        out = inner(msg)
        return out + [m for m in out if isinstance(m, MissionRequestInt) and m.seq == 1]

    vehicle = Scripted(doubled)
    with vehicle as client:
        client.upload(items, verify=False)
    assert [m.seq for m in vehicle.sent_items()].count(1) >= 2


def test_lost_final_ack_is_settled_by_the_read_back() -> None:
    items = mission(3)
    with Scripted(serve(items, ack=False)) as client:
        result = client.upload(items)
    assert result.verified


def test_read_back_mismatch_is_a_failure() -> None:
    items = mission(3)
    stored = [*items[:2], dataclasses.replace(items[2], x=items[2].x + 1)]
    respond = serve(items)
    reader = serve(stored)

    def lying(msg: Message) -> list[Message]:
        return (
            reader(msg) if isinstance(msg, MissionRequestInt | MissionRequestList) else respond(msg)
        )

    with Scripted(lying) as client, pytest.raises(MissionVerifyError, match="seq 2: x"):
        client.upload(items)


def test_replies_from_another_system_are_ignored() -> None:
    items = mission(2)
    with (
        Scripted(serve(items), ids=(7, 1)) as client,
        pytest.raises(MissionWrongSenderError) as err,
    ):
        client.upload(items)
    assert err.value.seen == {(7, 1)}
    assert "7/1" in str(err.value)


def test_the_component_that_answers_is_accepted() -> None:
    items = mission(3)  # MAVSDK's server answers from component 191
    with Scripted(serve(items), ids=(1, 191)) as client:
        assert client.upload(items).verified


@pytest.mark.parametrize(
    ("code", "error"),
    [
        (MissionResult.NO_SPACE, MissionNoSpaceError),
        (MissionResult.DENIED, MissionDeniedError),
        (MissionResult.UNSUPPORTED_FRAME, MissionUploadError),
    ],
)
def test_refusing_ack_names_the_code(code: int, error: type[MissionUploadError]) -> None:
    def refuse(msg: Message) -> list[Message]:
        return [MissionAck(result=code, **to_gcs())] if isinstance(msg, MissionCount) else []

    with Scripted(refuse) as client, pytest.raises(error) as err:
        client.upload(mission(3))
    assert err.value.ack_code == code
    assert err.value.result == MissionResult(code)
    assert MissionResult(code).name in str(err.value)


def test_silence_is_a_timeout_at_count_within_the_budget() -> None:
    vehicle = Scripted(lambda msg: [])
    with vehicle as client, pytest.raises(MissionTimeoutError) as err:
        client.upload(mission(3))
    assert err.value.seq is None and "MISSION_COUNT" in err.value.phase
    assert FAST.stall_s <= err.value.waited_s < FAST.stall_s + 1.0
    counts = [m for m in vehicle.received if isinstance(m, MissionCount)]
    assert len(counts) >= 3  # re-sent, not waited on forever


def test_vehicle_going_quiet_mid_upload_times_out_at_that_seq() -> None:
    items = mission(5)
    inner = serve(items)

    def stop_after_2(msg: Message) -> list[Message]:
        return [] if isinstance(msg, MissionItemInt) and msg.seq >= 2 else inner(msg)

    vehicle = Scripted(stop_after_2)
    with vehicle as client, pytest.raises(MissionTimeoutError) as err:
        client.upload(items)
    assert err.value.phase == "upload" and err.value.seq == 3
    assert [m.seq for m in vehicle.sent_items()].count(2) > 1  # the last item was re-sent


def test_ardupilot_lost_request_is_bridged_by_invalid_sequence() -> None:
    """ArduPilot answers a re-sent item k with INVALID_SEQUENCE when its request for k+1 was lost:
    the client sends k+1 at once instead of waiting for the vehicle's 1 s re-request."""
    items = mission(4)
    state = {"expected": 0, "dropped": False}

    def ardupilot(msg: Message) -> list[Message]:
        if isinstance(msg, MissionCount):
            return [MissionRequest(seq=0, **to_gcs())]
        if not isinstance(msg, MissionItemInt):
            return []
        if msg.seq != state["expected"]:
            return [MissionAck(result=MissionResult.INVALID_SEQUENCE, **to_gcs())]
        state["expected"] += 1
        if state["expected"] == len(items):
            return [MissionAck(result=0, **to_gcs())]
        if state["expected"] == 2 and not state["dropped"]:
            state["dropped"] = True
            return []  # the request for seq 2 is lost, and never re-sent here
        return [MissionRequest(seq=state["expected"], **to_gcs())]

    vehicle = Scripted(ardupilot)
    with vehicle as client:
        vehicle.end.send(Heartbeat(type=2, autopilot=MavAutopilot.ARDUPILOTMEGA))
        client.wait_heartbeat(2.0)
        assert client.upload(items, verify=False).items_sent == 4
    assert state["expected"] == 4


def test_generic_vehicle_that_gives_up_is_restarted_from_count() -> None:
    """MAVSDK gives up silently after 5 requests; the client starts over with MISSION_COUNT."""
    items = mission(4)
    inner = serve(items)
    counts = []

    def gives_up_once(msg: Message) -> list[Message]:
        if isinstance(msg, MissionCount):
            counts.append(msg)
        if len(counts) == 1 and isinstance(msg, MissionItemInt) and msg.seq >= 1:
            return []  # first attempt: silence after item 1
        return inner(msg)

    with Scripted(gives_up_once) as client:
        assert client.upload(items).verified
    assert len(counts) >= 2


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_empty_upload_clears_the_mission(profile: str) -> None:
    with mock_client(profile) as (client, autopilot):
        client.upload(mission(3))
        result = client.upload([])
        assert result.verified and result.items_sent == 0
        assert autopilot.mission() == []


def test_target_component_0_locks_onto_the_component_that_answers() -> None:
    items = mission(3)
    vehicle = Scripted(serve(items), ids=(1, 191))
    with vehicle:
        client = MissionClient(vehicle.gcs_end, target_system=1, target_component=0, policy=FAST)
        assert client.upload(items).verified
        assert client.session.reply_component == 191
    assert all(m.target_component == 0 for m in vehicle.received if isinstance(m, MissionCount))


@pytest.mark.parametrize("loss", [0.0, 0.3])
def test_upload_progress_counts_up_to_the_total_with_the_resends(loss: float) -> None:
    calls: list[tuple[int, int, int]] = []
    with mock_client(loss=loss, seed=5) as (client, _):
        result = client.upload(mission(12), progress=lambda *call: calls.append(call))
    requested = [call[0] for call in calls]
    assert calls[-1] == (12, 12, calls[-1][2])  # ACCEPTED: every item, once
    assert requested == sorted(requested) and {call[1] for call in calls} == {12}
    if not loss:
        assert requested == [*range(12), 12]  # every new request, then the ACK
    resends = [call[2] for call in calls]
    assert resends == sorted(resends) and resends[-1] <= result.retries
    if loss:
        assert resends[-1] > 0  # the re-sends a lossy link costs are shown as they happen


def test_a_read_back_denied_while_the_vehicle_still_receives_restarts_the_upload() -> None:
    """Every copy of the last item is lost: the client ends the upload unacknowledged, the
    read-back is DENIED (ArduPilot still receives), and the upload is made again."""
    items = mission(4)
    with mock_client("ardupilot") as (client, autopilot):
        handle = autopilot.server.handle
        counts: list[int] = []

        def losing_the_first_last_item(msg: Message, now: float) -> list[Message]:
            if isinstance(msg, MissionCount):
                counts.append(msg.count)
            last = isinstance(msg, MissionItemInt) and msg.seq == len(items) - 1
            return [] if last and len(counts) == 1 else handle(msg, now)

        autopilot.server.handle = losing_the_first_last_item  # type: ignore[method-assign]
        result = client.upload(items)
        stored = autopilot.mission()
    assert result.verified and len(counts) == 2
    assert [(i.x, i.y) for i in stored[1:]] == [(i.x, i.y) for i in items[1:]]
