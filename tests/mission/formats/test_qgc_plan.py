"""QGroundControl `.plan`: structure QGC expects, home as plannedHomePosition, round trips."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from typing import Any

import pytest
from hypothesis import given, settings

from mission.formats.qgc_plan import (
    FIRMWARE_PX4,
    PlanFile,
    PlanFormatError,
    dump_plan,
    read_plan,
    write_plan,
)
from mission.formats.waypoints import read_waypoints, write_waypoints
from mission.items import Frame, MissionItem, renumber
from tests.mission.support import (
    assert_same_items,
    lat_e7s,
    lon_e7s,
    mission_files,
    missions,
)


def _sample() -> list[MissionItem]:
    return renumber(
        [
            MissionItem.home(-35.3632620, 149.1652370, 584.09),
            MissionItem.takeoff(-35.3632620, 149.1652370, 20.0, Frame.GLOBAL_RELATIVE_ALT_INT),
            MissionItem.change_speed(12.0),
            MissionItem.waypoint(-35.36, 149.17, 30.5, Frame.GLOBAL_TERRAIN_ALT_INT, 3.0),
            MissionItem.waypoint(-35.37, 149.18, 640.0, Frame.GLOBAL_INT),
            MissionItem.return_to_launch(),
        ]
    )


def test_document_structure_is_what_qgc_reads() -> None:
    document = json.loads(write_plan(_sample(), firmware_type=FIRMWARE_PX4, vehicle_type=1))
    assert (document["fileType"], document["version"]) == ("Plan", 1)
    assert document["groundStation"] == "gcs-planner"
    mission = document["mission"]
    assert (mission["version"], mission["firmwareType"], mission["vehicleType"]) == (2, 12, 1)
    assert mission["plannedHomePosition"] == [-35.363262, 149.165237, 584.09]
    assert len(mission["items"]) == 5  # home is not an item
    takeoff, speed, terrain_wp, amsl_wp, rtl = mission["items"]
    assert takeoff["type"] == "SimpleItem"
    assert (takeoff["command"], takeoff["frame"], takeoff["doJumpId"]) == (22, 6, 1)
    assert takeoff["params"][4:] == [-35.363262, 149.165237, 20.0]
    assert (takeoff["AltitudeMode"], takeoff["Altitude"]) == (1, 20.0)
    assert "AltitudeMode" not in speed  # frame 2: not a position
    assert terrain_wp["AltitudeMode"] == 4
    assert amsl_wp["AltitudeMode"] == 2
    assert rtl["autoContinue"] is True
    assert document["geoFence"]["circles"] == [] and document["rallyPoints"]["points"] == []


def test_nan_params_are_null_and_read_back_as_nan() -> None:
    items = _sample()
    items[3] = replace(items[3], param4=math.nan)
    text = write_plan(items)
    assert json.loads(text)["mission"]["items"][2]["params"][3] is None
    assert math.isnan(read_plan(text).items[3].param4)


def test_every_ardupilot_file_round_trips_through_plan() -> None:
    for path in mission_files():
        items = read_waypoints(path.read_bytes().decode())
        through_plan = read_plan(write_plan(items)).items
        # .plan has no `current` flag; everything else survives, home included.
        assert_same_items(through_plan, items, check_current=False)
        back = read_waypoints(write_waypoints(through_plan))
        assert_same_items(back, items, check_current=False)


def test_plan_file_fields_round_trip() -> None:
    plan = PlanFile(
        items=_sample(),
        firmware_type=12,
        vehicle_type=1,
        cruise_speed_m_s=21.5,
        hover_speed_m_s=4.0,
        geofence={
            "circles": [{"inclusion": True, "circle": {"center": [1.0, 2.0], "radius": 30.0}}],
            "polygons": [],
            "version": 2,
        },
    )
    again = read_plan(dump_plan(plan))
    assert (again.firmware_type, again.vehicle_type) == (12, 1)
    assert (again.cruise_speed_m_s, again.hover_speed_m_s) == (21.5, 4.0)
    assert again.geofence == plan.geofence
    assert again.ground_station == "gcs-planner"
    assert_same_items(again.items, plan.items)


def _document() -> dict[str, Any]:
    result: dict[str, Any] = json.loads(write_plan(_sample()))
    return result


def _broken(change: str) -> str:
    document = _document()
    mission = document["mission"]
    if change == "fileType":
        document["fileType"] = "Mission"
    elif change == "version":
        document["version"] = 2
    elif change == "mission.version":
        mission["version"] = 1
    elif change == "home":
        mission["plannedHomePosition"] = [1.0, 2.0]
    elif change == "complex":
        mission["items"][1] = {"type": "ComplexItem", "complexItemType": "survey"}
    elif change == "params":
        mission["items"][2]["params"] = [0, 0, 0]
    elif change == "frame":
        mission["items"][0]["frame"] = "3"
    elif change == "lat":
        mission["items"][3]["params"][4] = None
    elif change == "auto":
        mission["items"][0]["autoContinue"] = 1
    elif change == "huge":
        mission["items"][2]["params"][1] = 1e39
    elif change == "home_alt":
        mission["plannedHomePosition"][2] = 1e39
    elif change == "home_lat":
        mission["plannedHomePosition"][0] = 123.0
    elif change == "home_lon":
        mission["plannedHomePosition"][1] = -180.5
    elif change == "lat_range":
        mission["items"][3]["params"][4] = 123.0
    elif change == "lon_range":
        mission["items"][3]["params"][5] = 181.0
    elif change == "frame_number":
        mission["items"][0]["frame"] = 99
    elif change == "command_number":
        mission["items"][0]["command"] = 9999
    return json.dumps(document)


@pytest.mark.parametrize(
    ("change", "where"),
    [
        ("fileType", "fileType"),
        ("version", "version"),
        ("mission.version", "mission.version"),
        ("home", "mission.plannedHomePosition"),
        ("complex", "mission.items[1]"),
        ("params", "mission.items[2].params"),
        ("frame", "mission.items[0].frame"),
        ("lat", "mission.items[3].params[4]"),
        ("auto", "mission.items[0].autoContinue"),
        ("huge", "mission.items[2]"),
        ("home_alt", "mission.plannedHomePosition[2]"),
        ("home_lat", "mission.plannedHomePosition[0]"),
        ("home_lon", "mission.plannedHomePosition[1]"),
        ("lat_range", "mission.items[3].params[4]"),
        ("lon_range", "mission.items[3].params[5]"),
        ("frame_number", "mission.items[0].frame"),
        ("command_number", "mission.items[0].command"),
    ],
)
def test_malformed_plans_name_the_field(change: str, where: str) -> None:
    with pytest.raises(PlanFormatError) as exc:
        read_plan(_broken(change))
    assert exc.value.where == where


def test_invalid_json_names_line_and_column() -> None:
    with pytest.raises(PlanFormatError) as exc:
        read_plan('{\n  "fileType": "Plan",\n  oops\n}')
    assert "line 3" in str(exc.value)


def test_writer_refuses_an_empty_list_and_infinite_values() -> None:
    with pytest.raises(ValueError, match="home"):
        write_plan([])
    with pytest.raises(ValueError, match="altitude"):
        write_plan([MissionItem.home(1.0, 2.0, math.inf)])


@settings(max_examples=100, deadline=None)
@given(missions(with_current=False), lat_e7s, lon_e7s)
def test_random_missions_round_trip_through_plan(
    items: list[MissionItem], home_x: int, home_y: int
) -> None:
    # Home as QGC stores it: only its position survives.
    home = MissionItem.home(0.0, 0.0, 0.0)
    items = [replace(home, x=home_x, y=home_y, z=items[0].z), *items[1:]]
    assert_same_items(read_plan(write_plan(items)).items, items)


def test_geofence_and_rally_points_are_written_as_qgroundcontrol_reads_them() -> None:
    from mission.geofence import FenceCircle, FencePolygon, GeoFence, RallyPoint

    fence = GeoFence(
        polygons=(FencePolygon(((-35.0, 149.0), (-35.0, 149.01), (-35.01, 149.01))),),
        circles=(FenceCircle(-35.005, 149.005, 120.0),),
    )
    rally = [RallyPoint(-35.002, 149.002, 60.0)]
    text = write_plan(_sample(), geofence=fence, rally=rally)
    document = json.loads(text)
    assert document["geoFence"]["polygons"][0] == {
        "version": 1,
        "inclusion": True,
        "polygon": [[-35.0, 149.0], [-35.0, 149.01], [-35.01, 149.01]],
    }
    assert document["geoFence"]["circles"][0]["circle"] == {
        "center": [-35.005, 149.005],
        "radius": 120.0,
    }
    assert document["rallyPoints"] == {"version": 2, "points": [[-35.002, 149.002, 60.0]]}
    again = read_plan(text)
    assert again.fence() == fence and again.rally() == rally
    assert read_plan(write_plan(_sample())).fence() == GeoFence()


@pytest.mark.parametrize(
    ("section", "value", "where"),
    [
        ("geoFence", {"polygons": [{"polygon": [[0, 0], [0, 1]]}]}, r"geoFence.polygons\[0\]"),
        ("geoFence", {"circles": [{"circle": {"center": [0, 0], "radius": 0}}]}, "radius"),
        ("rallyPoints", {"points": [[0.0, 0.0, 40000.0]]}, r"rallyPoints.points\[0\].*int16"),
        ("rallyPoints", [], "rallyPoints: expected a JSON object"),
    ],
)
def test_a_plan_with_a_fence_or_rally_a_vehicle_would_refuse_is_refused(
    section: str, value: Any, where: str
) -> None:
    document = _document()
    document[section] = value
    with pytest.raises(PlanFormatError, match=where):
        read_plan(json.dumps(document))
