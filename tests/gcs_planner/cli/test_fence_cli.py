"""Fence and rally on the command line: `plan --fence/--rally`, `convert` keeping them through
`.plan` <-> `.waypoints`, `upload --fence/--rally` (one part per mission_type, each verified),
and bad fence or rally files refused with exit 2."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from gcs_planner.cli.main import main
from mission.formats import load_mission_file, read_plan, write_plan, write_waypoints
from mission.formats.fence_files import read_fence_waypoints, read_rally_waypoints
from mission.geofence import (
    FenceCircle,
    FencePolygon,
    GeoFence,
    RallyPoint,
    fence_from_items,
    fence_items,
    rally_from_items,
    rally_items,
)
from mission.items import Frame, MissionItem, MissionType
from mission.link.compare import mission_differences
from mission.mock import MockAutopilot

from ..planning.scenarios import scenario_data

SMALL = ["--particles", "30", "--iterations", "10", "--nodes", "4"]
FENCE = GeoFence(
    polygons=(FencePolygon(((-35.36, 149.16), (-35.36, 149.17), (-35.37, 149.17))),),
    circles=(FenceCircle(-35.365, 149.165, 80.0),),
)
RALLY = [RallyPoint(-35.361, 149.161, 50.0), RallyPoint(-35.362, 149.162, 65.0)]


def _mission(n: int = 5) -> list[MissionItem]:
    home = MissionItem.home(-35.363262, 149.165237, 584.0)
    wps = [
        MissionItem.waypoint(-35.36 + i * 1e-4, 149.16, 30.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(n - 1)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


def _files(tmp_path: Path) -> tuple[Path, Path, Path]:
    mission, fence, rally = (tmp_path / n for n in ("m.waypoints", "f.waypoints", "r.waypoints"))
    mission.write_text(write_waypoints(_mission()))
    fence.write_text(write_waypoints(fence_items(FENCE)))
    rally.write_text(write_waypoints(rally_items(RALLY)))
    return mission, fence, rally


def _bad(tmp_path: Path, kind: str) -> Path:
    """A fence with a 2-vertex polygon, a fence circle of radius 0, a rally point too high."""
    path = tmp_path / f"{kind}.waypoints"
    if kind == "two-vertices":
        items = fence_items(FENCE)
        items = [dataclasses.replace(i, param1=2.0) for i in items[:2]] + items[3:]
    elif kind == "radius-0":
        items = fence_items(FENCE)
        items = [*items[:3], dataclasses.replace(items[3], param1=0.0)]
    else:
        items = rally_items(RALLY)
        items = [items[0], dataclasses.replace(items[1], z=40000.0)]
    path.write_text(write_waypoints(items))
    return path


BAD = [
    ("two-vertices", "--fence", "line 2: param1: a polygon needs >= 3 vertices, got 2"),
    ("radius-0", "--fence", "line 5: param1: a circle radius must be a positive number"),
    ("rally-int16", "--rally", "line 3: z: 40000 m does not fit the int16"),
]


# --- plan ----------------------------------------------------------------------------------


def _scenario(tmp_path: Path, **changes: Any) -> Path:
    data = scenario_data(
        threats=[
            {"x_m": 1000.0, "y_m": 1000.0, "radius_m": 200.0},
            {"x_m": 400.0, "y_m": 1000.0, "radius_m": 100.0, "top_m": 105.0},  # under the path
        ],
        rally=[{"x_m": 150.0, "y_m": 900.0, "agl_m": 40.0}],
        **changes,
    )
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data))
    return path


def test_plan_writes_the_fence_and_rally_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fence, rally, plan, report = (tmp_path / n for n in ("f.waypoints", "r.waypoints", "m.plan",
                                                          "r.json"))  # fmt: skip
    argv = ["plan", str(_scenario(tmp_path)), *SMALL, "--fence", str(fence), "--rally",
            str(rally), "--qgc-plan", str(plan), "--report", str(report)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "fence      1 inclusion polygon (terrain extent)" in out and "path inside" in out
    geofence = fence_from_items(read_fence_waypoints(fence.read_text()))
    data = json.loads(report.read_text())
    assert len(geofence.circles) == len(data["fence"]["circles"]) >= 1
    assert [c["threat"] for c in data["fence"]["circles"]] == [0]  # threats[1] is flown over
    assert data["fence"]["left_out"][0]["threat"] == 1 and data["fence"]["path_inside"] is True
    assert len(rally_from_items(read_rally_waypoints(rally.read_text()))) == 1
    assert read_plan(plan.read_text()).fence() == geofence
    assert data["rally"][0]["alt_rel_m"] == pytest.approx(40.0, abs=1e-3)  # flat ground


def test_plan_with_a_boundary_writes_it_as_the_inclusion_polygon(tmp_path: Path) -> None:
    fence = tmp_path / "f.waypoints"
    boundary = [[0.0, 500.0], [2000.0, 500.0], [2000.0, 1500.0], [0.0, 1500.0]]
    scenario = _scenario(tmp_path, boundary=boundary)
    assert main(["plan", str(scenario), *SMALL, "--fence", str(fence)]) == 0
    [polygon] = fence_from_items(read_fence_waypoints(fence.read_text())).polygons
    assert len(polygon.vertices_deg) == 4


@pytest.mark.parametrize("option", ["--fence", "--rally"])
def test_plan_refuses_a_fence_file_with_another_extension_before_planning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str
) -> None:
    argv = ["plan", str(_scenario(tmp_path)), *SMALL, option, str(tmp_path / "f.plan")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{option} " in err and "writes .waypoints" in err and "Traceback" not in err


def test_plan_refuses_a_bad_boundary_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _scenario(tmp_path, boundary=[[0.0, 0.0], [2000.0, 0.0]])
    assert main(["plan", str(scenario), *SMALL]) == 2
    assert "boundary" in capsys.readouterr().err


# --- convert -------------------------------------------------------------------------------


def test_convert_keeps_fence_and_rally_through_plan_and_waypoints_pairs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, fence, rally = _files(tmp_path)
    plan = tmp_path / "m.plan"
    argv = ["convert", str(mission), str(plan), "--fence", str(fence), "--rally", str(rally)]
    assert main(argv) == 0
    read = read_plan(plan.read_text())
    assert read.fence() == FENCE and read.rally() == RALLY
    back = [tmp_path / n for n in ("back.waypoints", "back-f.waypoints", "back-r.waypoints")]
    argv = ["convert", str(plan), str(back[0]), "--fence", str(back[1]), "--rally", str(back[2])]
    assert main(argv) == 0
    assert capsys.readouterr().err == ""  # nothing dropped
    assert back[1].read_text() == fence.read_text() and back[2].read_text() == rally.read_text()
    assert mission_differences(load_mission_file(back[0]), load_mission_file(mission)) == []


def test_convert_says_on_stderr_what_it_dropped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "m.plan"
    plan.write_text(write_plan(_mission(), geofence=FENCE, rally=RALLY))
    assert main(["convert", str(plan), str(tmp_path / "m.waypoints")]) == 0
    err = capsys.readouterr().err
    assert "geofence (2 areas) were dropped" in err and "--fence FILE.waypoints" in err
    assert "rally points (2 points) were dropped" in err
    with_return = tmp_path / "ret.waypoints"
    ret = MissionItem(seq=0, frame=Frame.GLOBAL, command=5000, x=-353600000, y=1491600000)
    with_return.write_text(write_waypoints([ret, *fence_items(FENCE)]))
    argv = ["convert", str(tmp_path / "m.waypoints"), str(tmp_path / "b.plan"), "--fence",
            str(with_return)]  # fmt: skip
    assert main(argv) == 0
    assert "return point (5000) was dropped" in capsys.readouterr().err
    assert read_plan((tmp_path / "b.plan").read_text()).fence() == FENCE


@pytest.mark.parametrize(("kind", "option", "message"), BAD)
def test_convert_refuses_bad_fence_and_rally_files_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, option: str, message: str
) -> None:
    mission, _, _ = _files(tmp_path)
    out = tmp_path / "out.plan"
    assert main(["convert", str(mission), str(out), option, str(_bad(tmp_path, kind))]) == 2
    err = capsys.readouterr().err
    assert option in err and message in err and "Traceback" not in err
    assert not out.exists()


def test_convert_fence_options_only_between_plan_and_waypoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, fence, _ = _files(tmp_path)
    argv = ["convert", str(mission), str(tmp_path / "x.waypoints"), "--fence", str(fence)]
    assert main(argv) == 2
    assert "only for .plan <-> .waypoints" in capsys.readouterr().err
    plan = tmp_path / "m.plan"
    plan.write_text(write_plan(_mission(), geofence=FENCE))
    argv = ["convert", str(plan), str(tmp_path / "x.waypoints"), "--fence", str(plan)]
    assert main(argv) == 2
    assert "--fence" in capsys.readouterr().err


# --- upload --------------------------------------------------------------------------------


def test_upload_sends_each_part_with_its_mission_type_and_verifies_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, fence, rally = _files(tmp_path)
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        argv = ["upload", str(mission), "--fence", str(fence), "--rally", str(rally),
                "--connect", autopilot.connect_url]  # fmt: skip
        assert main(argv) == 0
        assert fence_from_items(autopilot.mission(MissionType.FENCE)) == FENCE
        assert rally_from_items(autopilot.mission(MissionType.RALLY)) == RALLY
        assert len(autopilot.mission()) == 5
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in out] == ["mission", "fence", "rally"]
    assert all("verified by read-back" in line for line in out)
    assert "uploaded 4 items" in out[1] and "uploaded 2 items" in out[2]


def test_upload_of_a_plan_files_fence_and_rally(tmp_path: Path) -> None:
    plan = tmp_path / "m.plan"
    plan.write_text(write_plan(_mission(), geofence=FENCE, rally=RALLY))
    with MockAutopilot("udpin:127.0.0.1:0") as autopilot:
        argv = ["upload", str(plan), "--fence", str(plan), "--rally", str(plan), "--connect",
                autopilot.connect_url]  # fmt: skip
        assert main(argv) == 0
        assert fence_from_items(autopilot.mission(MissionType.FENCE)) == FENCE
        assert len(autopilot.mission(MissionType.RALLY)) == 2


def test_a_part_the_vehicle_refuses_is_reported_with_what_it_holds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, _, rally = _files(tmp_path)
    with MockAutopilot("udpin:127.0.0.1:0", capacity=5) as autopilot:  # 5 mission items fit
        big = tmp_path / "big.waypoints"
        many = GeoFence(circles=tuple(FenceCircle(-35.36, 149.16, 10.0 + i) for i in range(6)))
        big.write_text(write_waypoints(fence_items(many)))
        argv = ["upload", str(mission), "--fence", str(big), "--rally", str(rally),
                "--connect", autopilot.connect_url, "--retries", "0"]  # fmt: skip
        assert main(argv) == 1
        assert len(autopilot.mission()) == 5 and autopilot.mission(MissionType.FENCE) == []
    err = capsys.readouterr().err
    assert "upload of the fence (verified: mission; not sent: rally) failed" in err
    assert "NO_SPACE" in err


@pytest.mark.parametrize(("kind", "option", "message"), BAD)
def test_upload_refuses_bad_fence_and_rally_files_before_connecting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, option: str, message: str
) -> None:
    mission, _, _ = _files(tmp_path)
    argv = ["upload", str(mission), option, str(_bad(tmp_path, kind)), "--connect",
            "udpout:127.0.0.1:9", "--heartbeat-timeout-s", "0.1"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert option in err and message in err and "Traceback" not in err


def test_upload_fence_options_need_the_mission_type_mission(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission, fence, _ = _files(tmp_path)
    argv = ["upload", str(fence), "--mission-type", "fence", "--fence", str(fence), "--connect",
            "udpout:127.0.0.1:9"]  # fmt: skip
    assert main(argv) == 2
    assert "--fence: goes beside a mission FILE" in capsys.readouterr().err
    assert mission.exists()
