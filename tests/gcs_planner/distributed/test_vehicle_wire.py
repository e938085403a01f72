"""What crosses between API replicas and `gcs-planner vehicles` comes back equal (NaN
parameters included), replies carry failures as the same `VehicleOperationError`, and the
mirror of a vehicle keeps the newest state, goes "link down" when its state key is gone, and
reads only the newest track points it needs."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
import redis

from gcs_planner.api.vehicle_backend import FlownMission, VehicleOperationError
from gcs_planner.core.config import VehicleConfig
from gcs_planner.distributed.names import Names
from gcs_planner.distributed.vehicle_mirror import MirroredTrack, MirroredVehicle
from gcs_planner.distributed.vehicle_wire import (
    command_from_json,
    command_to_json,
    failure_to_json,
    items_from_json,
    items_to_json,
    mission_from_json,
    mission_to_json,
    point_to_json,
    replan_from_json,
    replan_to_json,
    state_from_json,
    state_to_json,
    status_to_json,
)
from gcs_planner.replan.conflict import Cylinder
from gcs_planner.vehicles.commands import CommandReply
from gcs_planner.vehicles.live_link import LinkStatus
from gcs_planner.vehicles.replans import ReplanSpec
from gcs_planner.vehicles.track import TrackPoint
from mission.items import Frame, MissionItem
from mission.link.telemetry import (
    Battery,
    FenceState,
    MissionProgress,
    Position,
    VehicleState,
    Velocity,
)
from tests.services import redis_url

FLYING = VehicleState(
    connected=True,
    last_heartbeat_s=0.4,
    autopilot="px4",
    vehicle_type="quadrotor",
    armed=True,
    mode="MISSION",
    position=Position(47.1, 8.2, 612.5, 30.0),
    velocity_m_s=Velocity(1.0, -2.0, 0.5),
    heading_deg=91.0,
    mission=MissionProgress(current_seq=3, total=7, state="active"),
    last_reached_seq=2,
    battery=Battery(15.9, 81),
    fence=FenceState(breached=True, breach_count=2),
)


def items() -> list[MissionItem]:
    waypoint = MissionItem.waypoint(47.1, 8.2, 30.0, Frame.GLOBAL_RELATIVE_ALT, hold_s=2.0)
    return [
        MissionItem.home(47.1, 8.2, 580.0),
        MissionItem(seq=1, frame=3, command=16, param4=math.nan, x=471000000, y=82000000, z=30),
        waypoint.with_seq(2),
    ]


def same_items(left: list[MissionItem], right: list[MissionItem]) -> bool:
    """Equal field for field, NaN equal to NaN."""

    def key(item: MissionItem) -> tuple[object, ...]:
        values = (getattr(item, field.name) for field in dataclasses.fields(item))
        return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in values)

    return [key(item) for item in left] == [key(item) for item in right]


@pytest.mark.parametrize("state", [VehicleState(), FLYING])
def test_a_state_comes_back_equal(state: VehicleState) -> None:
    assert state_from_json(json.loads(json.dumps(state_to_json(state)))) == state


def test_items_come_back_equal_nan_parameters_too() -> None:
    wire = json.dumps(items_to_json(items()), allow_nan=False)  # strict JSON
    assert same_items(items_from_json(json.loads(wire)), items())


def test_a_replan_job_comes_back_equal() -> None:
    spec = ReplanSpec(
        plan_id="p2",
        replan_of="p1",
        vehicle="uav",
        request={"algorithm": "ipso", "replan": {"vehicle": "uav"}},
        scenario={"version": 1},
        added=(Cylinder(10.0, 20.0, 30.0), Cylinder(1.0, 2.0, 3.0, 700.0)),
        removed=(0, 2),
        upload=True,
        old_items=tuple(items()),
    )
    back = replan_from_json(json.loads(json.dumps(replan_to_json(spec), allow_nan=False)))
    assert back.old_items is not None and same_items(list(back.old_items), items())
    assert {**vars_of(back), "old_items": None} == {**vars_of(spec), "old_items": None}
    without = ReplanSpec("p3", "p1", "uav", {}, {}, (), (), False)
    assert replan_from_json(json.loads(json.dumps(replan_to_json(without)))) == without


def vars_of(spec: ReplanSpec) -> dict[str, object]:
    return {field.name: getattr(spec, field.name) for field in dataclasses.fields(spec)}


def test_replies_carry_the_answer_or_the_failure() -> None:
    reply = CommandReply("arm", "COMPONENT_ARM_DISARM", "ACCEPTED", 1, "COMMAND_LONG")
    assert command_from_json(json.loads(json.dumps(command_to_json(reply)))) == reply
    mission = FlownMission(items(), FLYING, "px4")
    back = mission_from_json(json.loads(json.dumps(mission_to_json(mission), allow_nan=False)))
    assert back.state == FLYING and back.profile == "px4" and same_items(back.items, items())

    refused = VehicleOperationError(
        "refused", "MISSION_START refused: COMMAND_ACK FAILED", "FAILED"
    )
    with pytest.raises(VehicleOperationError) as caught:
        command_from_json(json.loads(json.dumps(failure_to_json(refused))))
    assert (caught.value.kind, caught.value.detail, caught.value.result) == (
        "refused", "MISSION_START refused: COMMAND_ACK FAILED", "FAILED")  # fmt: skip
    assert caught.value.status_code == 409
    with pytest.raises(VehicleOperationError) as unknown:
        mission_from_json({"error": {"kind": "gremlins", "detail": "?"}})
    assert unknown.value.kind == "link_failed" and unknown.value.status_code == 503


def payload(owner: str, seq: int, state: VehicleState, opened: bool = True) -> dict[str, object]:
    status = LinkStatus(open=opened, opens=1, error=None)
    return {"owner": owner, "seq": seq, "sent_s": 0.0, "status": status_to_json(status),
            "state": state_to_json(state), "track_capacity": 50}  # fmt: skip


def test_the_mirror_keeps_the_newest_state_and_goes_down_when_unpublished() -> None:
    track = MirroredTrack(redis.Redis.from_url(redis_url()), "unused", 10)
    mirrored = MirroredVehicle(VehicleConfig(name="uav", url="udpout:127.0.0.1:9"), track)
    assert mirrored.status().open is False and not mirrored.published  # never heard of
    assert "gcs-planner vehicles" in (mirrored.status().error or "")

    mirrored.apply(payload("a", 2, FLYING))
    mirrored.apply(payload("a", 1, VehicleState()))  # an older one, arriving late: dropped
    assert mirrored.state().armed is True and mirrored.status().open is True
    assert track.capacity == 50
    age = mirrored.state().last_heartbeat_s
    assert age is not None and age >= 0.4  # the age grows from what was published
    assert mirrored.feed.latest() is not None

    mirrored.lapse()  # its state key is gone: the vehicles process is dead
    assert mirrored.status().open is False and mirrored.state().connected is False
    assert mirrored.state().armed is True  # what was last known, but not connected

    mirrored.apply(payload("b", 1, VehicleState(connected=True)))  # a new owner starts at 1
    assert mirrored.status().open is True and mirrored.state().connected is True


def test_the_mirrored_track_reads_only_what_is_newer(redis_prefix: str) -> None:
    client = redis.Redis.from_url(redis_url())
    key = Names(redis_prefix).vehicle_track("uav")
    points = [TrackPoint(1000.0 + i, 47.0, 8.0, 600.0, 20.0) for i in range(300)]
    client.rpush(key, *(json.dumps(point_to_json(point)) for point in points))
    track = MirroredTrack(client, key, 6000)
    try:
        assert track.since() == points
        assert track.since(1290.0) == points[291:]
        assert track.since(1010.0) == points[11:]  # more than the first read: read again
        assert track.since(5000.0) == []
        assert MirroredTrack(client, key + "-none", 10).since(1.0) == []
    finally:
        client.close()
