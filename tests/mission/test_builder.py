"""Path -> mission: item layout, fewest waypoints, tolerance, and feasibility of what is flown.

The flown polyline is rebuilt here from the mission items alone (degE7 positions, altitudes per
frame), independently of the builder's own bookkeeping, and judged by the synthetic checker.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from mission.builder import Mission, MissionBuildError, build_mission
from mission.frames import AltFrame
from mission.geodesy import LocalFrame
from mission.items import Command, Frame, MissionItem, deg_to_e7
from mission.options import MissionOptions, MissionOptionsError
from mission.polyline import points_to_polyline_distance
from tests.mission.synthetic import FloatArray, World, sample, terrain_following

ORIGIN = (-35.3632, 149.1652)


def flown_from_items(items: list[MissionItem], world: World) -> tuple[FloatArray, FloatArray]:
    """(vertices from take-off through the waypoints, the curve flown between them)."""
    home = items[0]
    nav = [items[1], *[it for it in items[2:] if it.command == Command.NAV_WAYPOINT]]
    frame = LocalFrame(*ORIGIN)
    x, y = frame.to_local([it.lat_deg for it in nav], [it.lon_deg for it in nav])
    z = np.array([it.z for it in nav])
    kinds = {it.frame for it in nav}
    assert len(kinds) == 1
    kind = kinds.pop()
    if kind == Frame.GLOBAL_RELATIVE_ALT_INT:
        alt = z + home.z
    elif kind == Frame.GLOBAL_INT:
        alt = z
    else:
        assert kind == Frame.GLOBAL_TERRAIN_ALT_INT
        alt = z + world.ground(x, y)
    vertices = np.column_stack([x, y, alt])
    if kind == Frame.GLOBAL_TERRAIN_ALT_INT:
        return vertices, terrain_following(vertices, world, world.step_m)
    return vertices, vertices


def _wiggly_path(world: World, count: int = 200) -> FloatArray:
    t = np.linspace(0.0, 1.0, count)
    x = 2000.0 * t
    y = 300.0 * np.sin(2.0 * np.pi * t)
    return np.column_stack([x, y, world.ground(x, y) + 60.0])


def _build(path: FloatArray, world: World, **options: object) -> Mission:
    return build_mission(
        path,
        *ORIGIN,
        world.ground,
        world.checker,
        MissionOptions(**options),  # type: ignore[arg-type]
    )


def test_item_layout() -> None:
    world = World()
    path = _wiggly_path(world)
    mission = _build(path, world, speed_m_s=12.0, acceptance_radius_m=3.0, end="land")
    items = mission.items
    assert [it.seq for it in items] == list(range(len(items)))
    home, takeoff, speed = items[0], items[1], items[2]
    local = LocalFrame(*ORIGIN)
    start_lat, start_lon = local.to_geodetic(path[0, 0], path[0, 1])
    goal_lat, goal_lon = local.to_geodetic(path[-1, 0], path[-1, 1])
    assert (home.command, home.frame) == (Command.NAV_WAYPOINT, Frame.GLOBAL)
    assert (home.x, home.y) == (deg_to_e7(float(start_lat)), deg_to_e7(float(start_lon)))
    assert home.z == pytest.approx(float(world.ground(path[0, 0], path[0, 1])), abs=1e-3)
    assert (takeoff.command, takeoff.frame) == (Command.NAV_TAKEOFF, 6)
    assert (takeoff.x, takeoff.y) == (home.x, home.y)
    assert takeoff.z == pytest.approx(60.0, abs=1e-3)
    assert (speed.command, speed.param2) == (Command.DO_CHANGE_SPEED, 12.0)
    waypoints = items[3:-1]
    assert all(it.command == Command.NAV_WAYPOINT and it.param2 == 3.0 for it in waypoints)
    goal = waypoints[-1]
    assert (goal.x, goal.y) == (deg_to_e7(float(goal_lat)), deg_to_e7(float(goal_lon)))
    land = items[-1]
    assert land.command == Command.NAV_LAND and (land.x, land.y) == (goal.x, goal.y)
    ground_goal = float(world.ground(path[-1, 0], path[-1, 1]))
    assert land.z == pytest.approx(ground_goal - home.z, abs=1e-3)
    assert len(mission.waypoints_local) == len(waypoints) + 1


@pytest.mark.parametrize(("end", "last"), [("rtl", Command.NAV_RETURN_TO_LAUNCH), ("none", 16)])
def test_end_actions(end: str, last: int) -> None:
    world = World()
    items = _build(_wiggly_path(world), world, end=end).items
    assert items[-1].command == last
    assert sum(it.command == Command.DO_CHANGE_SPEED for it in items) == 0


def test_straight_path_needs_only_the_goal() -> None:
    world = World(amplitude_m=0.0)
    t = np.linspace(0.0, 1.0, 300)
    path = np.column_stack([1500.0 * t, 800.0 * t, 100.0 + 50.0 + 20.0 * t])
    mission = _build(path, world, tolerance_m=0.5)
    assert [it.command for it in mission.items] == [16, 22, 16, 20]
    assert mission.path_indices == (0, 299)


def test_corner_is_kept() -> None:
    world = World(amplitude_m=0.0)
    leg = np.linspace(0.0, 1000.0, 101)
    xy = np.concatenate(
        [np.column_stack([leg, 0 * leg]), np.column_stack([0 * leg + 1000, leg])[1:]]
    )
    path = np.column_stack([xy, np.full(len(xy), 160.0)])
    mission = _build(path, world, tolerance_m=1.0)
    assert mission.path_indices == (0, 100, 200)


def test_checker_forces_refinement_around_a_threat() -> None:
    # A half circle around a disc: with a huge tolerance the straight chord would cross it.
    angle = np.linspace(np.pi, 0.0, 181)
    x, y = 500.0 + 500.0 * np.cos(angle), 500.0 * np.sin(angle)
    world = World(amplitude_m=0.0, discs=[(500.0, 0.0, 480.0)])
    path = np.column_stack([x, y, np.full(len(x), 160.0)])
    assert world.checker(path)
    mission = _build(path, world, tolerance_m=2000.0)
    vertices, _ = flown_from_items(mission.items, world)
    assert world.checker(vertices)
    assert len(mission.path_indices) > 3
    loose = build_mission(path, *ORIGIN, world.ground, None, MissionOptions(tolerance_m=2000.0))
    assert loose.path_indices == (0, 180)


def test_the_planner_checker_catches_a_knife_ridge_between_leg_samples() -> None:
    """A leg that skips the crest of a one-cell knife ridge (bilinear 30 m cells) dips under
    the band right on the crest, between any half-cell samples of it: the planner's exact
    checker makes the builder keep a waypoint there."""
    from gcs_planner.planning.feasibility import PathChecker
    from gcs_planner.planning.problem import PlanningProblem
    from gcs_planner.planning.scenario import parse_scenario
    from gcs_planner.terrain_io import load_terrain

    grid = np.zeros((5, 5))
    grid[:, 2] = 100.0  # the crest along x = 60 m
    data = {
        "version": 1,
        "name": "knife",
        "origin": {"lat_deg": ORIGIN[0], "lon_deg": ORIGIN[1]},
        "terrain": {"grid_m": grid.tolist(), "cell_size_m": 30.0},
        "start": {"x_m": 0.0, "y_m": 10.0, "agl_m": 125.0},
        "goal": {"x_m": 110.0, "y_m": 100.0, "agl_m": 125.0},
        "uav": {"diameter_m": 1.0, "danger_margin_m": 1.0, "min_agl_m": 30.0, "max_agl_m": 200.0},
    }
    scenario = parse_scenario(data)
    problem = PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))
    terrain, checker = problem.terrain, PathChecker(problem)
    t = np.union1d(np.linspace(0.0, 1.0, 11), [60.0 / 110.0])  # a path point on the crest
    xy = np.array([0.0, 10.0]) + t[:, None] * np.array([110.0, 90.0])
    ground = terrain.height_at(xy[:, 0], xy[:, 1])
    path = np.column_stack([xy, np.maximum(125.0, ground + 35.0)])
    assert checker.check(path).feasible
    mission = build_mission(
        path,
        *ORIGIN,
        terrain.height_at,
        lambda points: checker.check(points).feasible,
        MissionOptions(alt_frame="amsl", tolerance_m=20.0),
    )
    flown = mission.flown_local
    assert len(flown) >= 3  # a straight start-goal leg is within tolerance but 25 m AGL
    ends = np.linspace(0.0, 1.0, 20_001)[:, None]
    dense = np.concatenate([a + ends * (b - a) for a, b in itertools.pairwise(flown)])
    agl = dense[:, 2] - terrain.height_at(dense[:, 0], dense[:, 1])
    assert agl.min() >= problem.min_agl_m - 1e-3


def test_tolerance_is_kept_in_every_frame() -> None:
    world = World()
    path = _wiggly_path(world)
    for frame in ("relative", "amsl", "terrain"):
        mission = _build(path, world, alt_frame=frame, tolerance_m=3.0, terrain_step_m=2.0)
        _, flown = flown_from_items(mission.items, world)
        assert float(points_to_polyline_distance(path, flown).max()) <= 3.0 + 0.01, frame
        assert world.checker(flown), frame
        assert mission.max_deviation_m <= 3.0 + 0.01


def test_smaller_tolerance_never_means_fewer_waypoints() -> None:
    world = World()
    path = _wiggly_path(world)
    counts = [len(_build(path, world, tolerance_m=tol).items) for tol in (50.0, 10.0, 2.0, 0.5)]
    assert counts == sorted(counts)
    assert counts[0] < counts[-1]


def test_px4_profile() -> None:
    world = World()
    path = _wiggly_path(world)
    with pytest.raises(MissionOptionsError) as exc:
        MissionOptions(autopilot="px4", alt_frame="terrain")
    assert exc.value.field == "alt_frame"
    mission = _build(path, world, autopilot="px4", alt_frame="terrain", terrain_fallback=True)
    assert mission.alt_frame is AltFrame.AMSL
    assert {it.frame for it in mission.items[1:]} == {5}
    assert mission.items[-1].command == Command.NAV_RETURN_TO_LAUNCH


def test_errors() -> None:
    world = World()
    path = _wiggly_path(world)
    with pytest.raises(MissionBuildError, match="max_items"):
        _build(path, world, tolerance_m=0.01, max_items=10)
    with pytest.raises(MissionBuildError, match="itself"):
        _build(path, World(min_agl_m=70.0))
    with pytest.raises(MissionBuildError, match="shape"):
        _build(path[:, :2], world)
    with pytest.raises(MissionBuildError, match="2 points"):
        _build(path[:1], world)
    low = path.copy()
    low[:, 2] = world.ground(low[:, 0], low[:, 1]) - 5.0
    with pytest.raises(MissionBuildError, match="below the ground"):
        build_mission(low, *ORIGIN, world.ground, None, MissionOptions())


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"autopilot": "inav"}, "autopilot"),
        ({"alt_frame": "agl"}, "alt_frame"),
        ({"end": "loiter"}, "end"),
        ({"speed_m_s": 0.0}, "speed_m_s"),
        ({"tolerance_m": -1.0}, "tolerance_m"),
        ({"acceptance_radius_m": float("nan")}, "acceptance_radius_m"),
        ({"max_items": 3}, "max_items"),
    ],
)
def test_bad_options_name_the_field(options: dict[str, object], field: str) -> None:
    with pytest.raises(MissionOptionsError) as exc:
        MissionOptions(**options)  # type: ignore[arg-type]
    assert exc.value.field == field


@st.composite
def worlds_and_paths(draw: st.DrawFn) -> tuple[World, FloatArray]:
    t = np.linspace(0.0, 1.0, 150)
    length = draw(st.floats(500.0, 3000.0))
    heading = draw(st.floats(0.0, 2.0 * np.pi))
    bumps = [draw(st.floats(-300.0, 300.0)) for _ in range(3)]
    along = length * t
    lateral = sum(a * np.sin((k + 1) * np.pi * t) for k, a in enumerate(bumps))
    x = along * np.cos(heading) - lateral * np.sin(heading)
    y = along * np.sin(heading) + lateral * np.cos(heading)
    world = World(amplitude_m=draw(st.floats(0.0, 60.0)))
    agl = draw(st.floats(40.0, 100.0)) + draw(st.floats(-30.0, 30.0)) * np.sin(np.pi * t)
    path = np.column_stack([x, y, world.ground(x, y) + agl])
    dense = sample(path, world.step_m)
    dense_agl = dense[:, 2] - world.ground(dense[:, 0], dense[:, 1])
    low, high = draw(st.floats(0.5, 10.0)), draw(st.floats(0.5, 10.0))
    discs = []
    for _ in range(draw(st.integers(0, 3))):
        index = draw(st.integers(0, len(path) - 1))
        offset = np.array([draw(st.floats(-200.0, 200.0)), draw(st.floats(-200.0, 200.0))])
        centre = path[index, :2] + offset
        clearance = float(np.hypot(*(dense[:, :2] - centre).T).min())
        radius = clearance - draw(st.floats(0.5, 5.0))
        if radius >= 5.0:
            discs.append((float(centre[0]), float(centre[1]), radius))
    world = World(
        amplitude_m=world.amplitude_m,
        min_agl_m=float(dense_agl.min()) - low,
        max_agl_m=float(dense_agl.max()) + high,
        discs=discs,
    )
    return world, path


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    worlds_and_paths(),
    st.sampled_from(["relative", "amsl", "terrain"]),
    st.floats(1.0, 200.0),
)
def test_simplified_polyline_is_feasible_when_the_smooth_path_is(
    world_and_path: tuple[World, FloatArray], frame: str, tolerance_m: float
) -> None:
    world, path = world_and_path
    assume(world.checker(path))
    mission = _build(
        path, world, alt_frame=frame, tolerance_m=tolerance_m, terrain_step_m=world.step_m
    )
    vertices, flown = flown_from_items(mission.items, world)
    assert world.violations(flown) == 0
    assert float(points_to_polyline_distance(path, flown).max()) <= tolerance_m + 0.01
    assert np.allclose(vertices[-1], path[-1], atol=0.01)
    assert len(mission.items) <= len(path) + 3
