"""The mock's protocol state machine, driven message by message on a virtual clock."""

from __future__ import annotations

import dataclasses

import pytest

from mission.items import Frame, MissionItem, MissionType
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
from mission.mock import ARDUPILOT, NO_ANSWER, PX4, MissionServer, Profile

GCS = {"src_system": 255, "src_component": 190, "target_system": 1, "target_component": 1}
OTHER_GCS = {**GCS, "src_system": 254}
HOME = MissionItem.home(-35.0, 149.0, 500.0)


def mission(n: int, frame: int = Frame.GLOBAL_RELATIVE_ALT) -> list[MissionItem]:
    return [
        MissionItem.waypoint(-35.0 + i * 1e-4, 149.0, 10.0 + i, frame).with_seq(i) for i in range(n)
    ]


def server(profile: Profile, **kwargs: object) -> MissionServer:
    return MissionServer(profile, HOME, **kwargs)  # type: ignore[arg-type]


def item_msg(item: MissionItem, sender: dict[str, int] = GCS) -> MissionItemInt:
    return MissionItemInt(item=item, **sender)


def upload(srv: MissionServer, items: list[MissionItem], now: float = 0.0) -> list[Message]:
    """Run a clean upload; returns the last reply (the ACK)."""
    out = srv.handle(MissionCount(count=len(items), **GCS), now)
    for item in items:
        out = srv.handle(item_msg(item), now)
    return out


def only(out: list[Message]) -> Message:
    assert len(out) == 1, out
    return out[0]


def ack_code(out: list[Message]) -> int:
    msg = only(out)
    assert isinstance(msg, MissionAck)
    return msg.result


def test_ardupilot_requests_with_legacy_request_and_accepts_in_order() -> None:
    srv = server(ARDUPILOT)
    first = only(srv.handle(MissionCount(count=3, **GCS), 0.0))
    assert isinstance(first, MissionRequest) and first.seq == 0
    assert (first.target_system, first.target_component) == (255, 190)
    items = mission(3)
    assert ack_code(upload(srv, items)) == MissionResult.ACCEPTED
    assert srv.lists[MissionType.MISSION] == items


def test_ardupilot_rerequests_after_1s_and_cancels_after_8s() -> None:
    srv = server(ARDUPILOT)
    srv.handle(MissionCount(count=2, **GCS), 0.0)
    assert srv.tick(0.9) == []
    again = only(srv.tick(1.01))
    assert isinstance(again, MissionRequest) and again.seq == 0
    srv.handle(item_msg(mission(2)[0]), 2.0)  # an item resets the 8 s timer
    assert all(isinstance(m, MissionRequest) for m in srv.tick(9.9))
    assert ack_code(srv.tick(10.01)) == MissionResult.OPERATION_CANCELLED
    assert not srv.busy


def test_ardupilot_wrong_seq_gets_invalid_sequence_and_keeps_waiting() -> None:
    srv = server(ARDUPILOT)
    items = mission(3)
    srv.handle(MissionCount(count=3, **GCS), 0.0)
    assert ack_code(srv.handle(item_msg(items[1]), 0.1)) == MissionResult.INVALID_SEQUENCE
    nxt = only(srv.handle(item_msg(items[0]), 0.2))
    assert isinstance(nxt, MissionRequest) and nxt.seq == 1


def test_ardupilot_denies_other_senders_and_downloads_during_upload() -> None:
    srv = server(ARDUPILOT)
    items = mission(2)
    srv.handle(MissionCount(count=2, **GCS), 0.0)
    assert ack_code(srv.handle(item_msg(items[0], OTHER_GCS), 0.1)) == MissionResult.DENIED
    assert ack_code(srv.handle(MissionCount(count=2, **OTHER_GCS), 0.1)) == MissionResult.DENIED
    assert ack_code(srv.handle(MissionRequestList(**OTHER_GCS), 0.1)) == MissionResult.DENIED
    # the same GCS may restart its upload
    restart = only(srv.handle(MissionCount(count=1, **GCS), 0.2))
    assert isinstance(restart, MissionRequest) and restart.seq == 0


def test_no_space_above_capacity_and_count_zero_clears() -> None:
    srv = server(ARDUPILOT, capacity=5)
    assert ack_code(srv.handle(MissionCount(count=6, **GCS), 0.0)) == MissionResult.NO_SPACE
    upload(srv, mission(3))
    assert ack_code(srv.handle(MissionCount(count=0, **GCS), 1.0)) == MissionResult.ACCEPTED
    assert srv.lists[MissionType.MISSION] == []


def test_ardupilot_reads_home_at_seq0_and_answers_legacy_request_with_float_item() -> None:
    srv = server(ARDUPILOT)
    items = mission(2)
    upload(srv, items)
    count = only(srv.handle(MissionRequestList(**GCS), 1.0))
    assert isinstance(count, MissionCount) and count.count == 2
    seq0 = only(srv.handle(MissionRequestInt(seq=0, **GCS), 1.0))
    assert isinstance(seq0, MissionItemInt) and seq0.item == HOME
    legacy = only(srv.handle(MissionRequest(seq=1, **GCS), 1.0))
    assert isinstance(legacy, MissionItemInt) and legacy.legacy_float
    assert ack_code(srv.handle(MissionRequestInt(seq=2, **GCS), 1.0)) == MissionResult.ERROR


def test_ardupilot_failed_upload_leaves_a_partial_mission() -> None:
    srv = server(ARDUPILOT)
    old = mission(4, Frame.GLOBAL)
    upload(srv, old)
    new = mission(3)
    srv.handle(MissionCount(count=3, **GCS), 0.0)
    srv.handle(item_msg(new[0]), 0.0)
    srv.tick(9.0)  # cancelled
    assert srv.lists[MissionType.MISSION] == [new[0], *old[1:3]]


def test_ardupilot_partial_write_replaces_a_range() -> None:
    srv = server(ARDUPILOT)
    items = mission(4)
    upload(srv, items)
    changed = dataclasses.replace(items[2], z=99.0)
    first = only(srv.handle(MissionWritePartialList(start_index=2, end_index=2, **GCS), 1.0))
    assert isinstance(first, MissionRequest) and first.seq == 2
    assert ack_code(srv.handle(item_msg(changed), 1.1)) == MissionResult.ACCEPTED
    assert srv.lists[MissionType.MISSION] == [*items[:2], changed, items[3]]
    bad = MissionWritePartialList(start_index=3, end_index=1, **GCS)
    assert ack_code(srv.handle(bad, 2.0)) == MissionResult.ERROR


def test_fence_and_rally_lists_are_separate() -> None:
    srv = server(ARDUPILOT)
    fence = [dataclasses.replace(i, command=5003, mission_type=1) for i in mission(2)]
    srv.handle(MissionCount(count=2, mission_type=MissionType.FENCE, **GCS), 0.0)
    for item in fence:
        out = srv.handle(item_msg(item), 0.0)
    assert ack_code(out) == MissionResult.ACCEPTED
    assert srv.lists[MissionType.FENCE] == fence
    assert srv.lists[MissionType.MISSION] == []
    assert srv.lists[MissionType.RALLY] == []


def test_px4_retries_every_250ms_and_gives_up_silently_after_5s() -> None:
    srv = server(PX4)
    first = only(srv.handle(MissionCount(count=2, **GCS), 0.0))
    assert isinstance(first, MissionRequestInt)
    assert srv.tick(0.2) == []
    assert isinstance(only(srv.tick(0.26)), MissionRequestInt)
    assert srv.tick(5.01) == []  # no ACK on that path
    assert not srv.busy


def test_px4_ignores_wrong_seq_and_reacks_a_repeated_last_item() -> None:
    srv = server(PX4)
    items = mission(2)
    srv.handle(MissionCount(count=2, **GCS), 0.0)
    assert srv.handle(item_msg(items[1]), 0.1) == []
    # a repeated COUNT before any item counts as a lost request
    assert isinstance(only(srv.handle(MissionCount(count=2, **GCS), 0.1)), MissionRequestInt)
    srv.handle(item_msg(items[0]), 0.2)
    assert ack_code(srv.handle(MissionCount(count=2, **GCS), 0.2)) == MissionResult.ERROR
    assert ack_code(srv.handle(item_msg(items[1]), 0.3)) == MissionResult.ACCEPTED
    assert ack_code(srv.handle(item_msg(items[1]), 0.4)) == MissionResult.ACCEPTED


@pytest.mark.parametrize(
    ("frame", "command", "code"),
    [
        (Frame.GLOBAL_TERRAIN_ALT, 16, MissionResult.UNSUPPORTED_FRAME),
        (Frame.GLOBAL_TERRAIN_ALT_INT, 16, MissionResult.UNSUPPORTED_FRAME),
        (Frame.GLOBAL_RELATIVE_ALT, 178, MissionResult.UNSUPPORTED),
        (Frame.MISSION, 16, MissionResult.UNSUPPORTED_FRAME),
    ],
)
def test_px4_refuses_items_it_cannot_fly_and_keeps_the_old_mission(
    frame: int, command: int, code: int
) -> None:
    srv = server(PX4)
    old = mission(2)
    upload(srv, old)
    bad = dataclasses.replace(mission(2)[1], frame=frame, command=command)
    srv.handle(MissionCount(count=2, **GCS), 1.0)
    srv.handle(item_msg(old[0]), 1.0)
    assert ack_code(srv.handle(item_msg(bad), 1.0)) == code
    assert srv.lists[MissionType.MISSION] == old  # PX4 uploads are atomic
    assert not srv.busy


def test_ardupilot_accepts_terrain_frames() -> None:
    srv = server(ARDUPILOT)
    items = mission(2, Frame.GLOBAL_TERRAIN_ALT)
    assert ack_code(upload(srv, items)) == MissionResult.ACCEPTED


def test_px4_download_reports_int_frames_and_only_serves_n_or_n_minus_1() -> None:
    srv = server(PX4)
    items = mission(3)
    upload(srv, items)
    srv.handle(MissionRequestList(**GCS), 1.0)
    got = only(srv.handle(MissionRequestInt(seq=0, **GCS), 1.0))
    assert isinstance(got, MissionItemInt)
    assert got.item.frame == Frame.GLOBAL_RELATIVE_ALT_INT
    assert got.item == dataclasses.replace(items[0], frame=Frame.GLOBAL_RELATIVE_ALT_INT)
    assert isinstance(only(srv.handle(MissionRequestInt(seq=0, **GCS), 1.0)), MissionItemInt)
    assert ack_code(srv.handle(MissionRequestInt(seq=2, **GCS), 1.0)) == MissionResult.ERROR
    assert not srv.busy


def test_px4_ignores_clear_and_set_current_during_a_transfer() -> None:
    srv = server(PX4)
    upload(srv, mission(3))
    srv.handle(MissionCount(count=2, **GCS), 1.0)
    assert srv.handle(MissionClearAll(**GCS), 1.0) == []
    assert srv.handle(MissionSetCurrent(seq=1, **GCS), 1.0) == []
    assert len(srv.lists[MissionType.MISSION]) == 3


def test_set_current_answers_mission_current_only_for_a_valid_seq() -> None:
    srv = server(ARDUPILOT)
    upload(srv, mission(3))
    current = only(srv.handle(MissionSetCurrent(seq=2, **GCS), 1.0))
    assert current == MissionCurrent(seq=2, total=3)
    assert srv.handle(MissionSetCurrent(seq=3, **GCS), 1.0) == []
    assert srv.current_seq == 2


def test_clear_all_accepted_when_idle_error_while_receiving() -> None:
    srv = server(ARDUPILOT)
    upload(srv, mission(3))
    srv.handle(MissionCount(count=2, **GCS), 1.0)
    assert ack_code(srv.handle(MissionClearAll(**GCS), 1.0)) == MissionResult.ERROR
    srv.tick(10.0)
    assert ack_code(srv.handle(MissionClearAll(**GCS), 11.0)) == MissionResult.ACCEPTED
    assert srv.lists[MissionType.MISSION] == []


@pytest.mark.parametrize("code", [MissionResult.NO_SPACE, MissionResult.DENIED])
def test_reject_at_count(code: int) -> None:
    srv = server(ARDUPILOT, reject=code)
    assert ack_code(srv.handle(MissionCount(count=2, **GCS), 0.0)) == code


def test_reject_at_first_item_and_no_answer() -> None:
    srv = server(ARDUPILOT, reject=MissionResult.UNSUPPORTED_FRAME)
    srv.handle(MissionCount(count=2, **GCS), 0.0)
    assert ack_code(srv.handle(item_msg(mission(2)[0]), 0.0)) == MissionResult.UNSUPPORTED_FRAME
    silent = server(ARDUPILOT, reject=NO_ANSWER)
    assert silent.handle(MissionCount(count=2, **GCS), 0.0) == []
    assert silent.handle(MissionRequestList(**GCS), 0.0) == []


def test_stored_callback_sees_each_accepted_upload() -> None:
    seen: list[tuple[int, int]] = []
    srv = server(ARDUPILOT, on_stored=lambda t, items: seen.append((t, len(items))))
    upload(srv, mission(3))
    srv.handle(MissionCount(count=2, **GCS), 1.0)  # unfinished: not stored
    assert seen == [(MissionType.MISSION, 3)]


def test_do_jump_outside_the_mission_is_an_error() -> None:
    srv = server(ARDUPILOT)
    items = [*mission(2), MissionItem(seq=2, frame=Frame.MISSION, command=177, param1=5.0)]
    assert ack_code(upload(srv, items)) == MissionResult.ERROR
