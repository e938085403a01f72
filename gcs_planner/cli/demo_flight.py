"""The demo's flight: the demo mission flown on a mock autopilot at a speed-up, re-planned in
the air around a threat that appears on the path ahead halfway through.

A fresh mock (the same profile and home) gets the mission, fence and rally over loopback UDP,
is armed and started; progress lines are printed at most twice a second. Halfway along the
mission a pop-up threat is placed on the path ahead and `replan_vehicle` re-routes the vehicle
in the air; its timeline is printed, then the flight goes on to the end of the mission.
Writes `flight.csv` (the mock's track), `flight.json` (the re-plan report and the pop-up
threat) and `flight.png` (`gcs_planner.flight_plot`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import numpy as np

from gcs_planner.planning.result import PlanResult
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Cylinder, FloatArray, leg_clearance_m, remaining_legs
from gcs_planner.replan.mission_map import map_mission
from gcs_planner.replan.planning import threats_of
from gcs_planner.replan.policy import InfeasiblePolicy
from gcs_planner.replan.replan import REROUTED, ReplanRequest, ReplanResult, replan_vehicle
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink, open_vehicle_link

DEMO_SPEEDUP = 100.0  # the ~20 km demo at 12 m/s flies in ~17 s of wall time
PROGRESS_PERIOD_S = 0.5
POLL_PERIOD_S = 0.05
THREAT_AHEAD_M = 2000.0  # along the path still to fly, from the vehicle
THREAT_RADIUS_M = 500.0
DEFAULT_CRUISE_M_S = 12.0
_MARGIN_S = 30.0


@dataclass(frozen=True)
class DemoMission:
    """What the demo planned and uploaded: `items` as exported (with the home row), `extra`
    the (name, mission_type, items) of the fence and rally."""

    out: Path
    profile: str
    scenario: Scenario
    terrain: Terrain
    result: PlanResult
    items: list[MissionItem]
    extra: Sequence[tuple[str, int, Sequence[MissionItem]]]


@dataclass
class Flight:
    """What happened in the air."""

    replan: ReplanResult | None = None
    threat: Cylinder | None = None
    replan_at_m: FloatArray | None = None
    landed: bool = False
    end_state: VehicleState | None = None


class Route:
    """The mission the vehicle flies, in the scenario's local frame, for distances to go."""

    def __init__(self, mission: DemoMission, items: Sequence[MissionItem], home_alt_m: float):
        scenario, terrain = mission.scenario, mission.terrain
        self.frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
        home = (mission.items[0].lat_deg, mission.items[0].lon_deg, home_alt_m)
        self.flown = map_mission(
            items, self.frame, home, lambda x, y: ground_m(terrain, x, y),
            home_item=mission.profile == "ardupilot",
        )  # fmt: skip
        self.total = len(items)

    def local(self, state: VehicleState) -> FloatArray:
        assert state.position is not None
        east, north = self.frame.to_local(state.position.lat_deg, state.position.lon_deg)
        return np.array([float(east), float(north), state.position.alt_amsl_m])

    def ahead(self, state: VehicleState) -> FloatArray:
        """(L + 1, 3): the polyline still to fly, from the vehicle."""
        polyline, _ = remaining_legs(
            self.local(state), self.flown.route, state.mission.current_seq or 0
        )
        return polyline

    def to_go_m(self, state: VehicleState) -> float:
        return horizontal_length_m(self.ahead(state))


def ground_m(terrain: Terrain, x_m: float, y_m: float) -> float:
    return float(terrain.height_at(np.array([x_m]), np.array([y_m]))[0])


def horizontal_length_m(polyline: FloatArray) -> float:
    steps = np.diff(polyline[:, :2], axis=0)
    return float(np.hypot(steps[:, 0], steps[:, 1]).sum())


def point_along(polyline: FloatArray, distance_m: float) -> FloatArray:
    """The point `distance_m` along `polyline` (N, 3) horizontally (its end if shorter)."""
    steps: FloatArray = np.hypot(*np.diff(polyline[:, :2], axis=0).T)
    walked = np.concatenate([[0.0], np.cumsum(steps)])
    if distance_m >= walked[-1]:
        end: FloatArray = polyline[-1].copy()
        return end
    leg = int(np.searchsorted(walked, distance_m, side="right")) - 1
    fraction = (distance_m - walked[leg]) / steps[leg] if steps[leg] > 0 else 0.0
    point: FloatArray = polyline[leg] + fraction * (polyline[leg + 1] - polyline[leg])
    return point


def popup_threat(route: Route, state: VehicleState, scenario: Scenario) -> Cylinder:
    """A threat on the path ahead of the vehicle, short of the goal."""
    ahead = route.ahead(state)
    goal_room_m = THREAT_RADIUS_M + 2 * scenario.uav.danger_margin_m
    distance = min(THREAT_AHEAD_M, horizontal_length_m(ahead) - goal_room_m)
    centre = point_along(ahead, max(distance, 0.0))
    return Cylinder(float(centre[0]), float(centre[1]), THREAT_RADIUS_M)


def agl_m(route: Route, terrain: Terrain, state: VehicleState) -> float:
    here = route.local(state)
    return float(here[2]) - ground_m(terrain, float(here[0]), float(here[1]))


def progress_line(route: Route, terrain: Terrain, state: VehicleState, elapsed_s: float) -> str:
    seq = state.mission.current_seq
    seen = "-" if seq is None else str(seq)
    line = f"flight {elapsed_s:6.0f} s  seq {seen:>3}/{route.total - 1:<3} {state.mode or '?':<8}"
    if state.position is not None:
        line += f"  to go {route.to_go_m(state):8,.0f} m  {agl_m(route, terrain, state):5.0f} m AGL"
    return line


def timeline_lines(result: ReplanResult) -> list[str]:
    """The re-plan's timeline as offsets from the request, then its procedure and outcome."""
    times = result.timeline
    requested = times.get("requested_at")
    lines = []
    for name in ("requested_at", "position_at", "planned_at", "uploaded_at", "active_at"):
        value = times.get(name)
        if value is None or requested is None:
            lines.append(f"  {name:<13} -")
            continue
        offset = datetime.fromisoformat(value) - datetime.fromisoformat(requested)
        lines.append(f"  {name:<13} {offset.total_seconds():+7.3f} s   {value}")
    if result.procedure:
        lines.append(f"  procedure     {' -> '.join(result.procedure)}")
    lines.append(f"  outcome       {result.outcome}: {result.reason}")
    return lines


def _wait_position(link: VehicleLink, timeout_s: float) -> VehicleState:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = link.state()
        if state.position is not None:
            return state
        time.sleep(POLL_PERIOD_S)
    raise MissionLinkError(f"the vehicle reported no position within {timeout_s:.0f} s")


def _replan(
    link: VehicleLink, mission: DemoMission, route: Route, state: VehicleState, speedup: float
) -> Flight:
    threat = popup_threat(route, state, mission.scenario)
    print(
        f"pop-up threat at x {threat.x_m:,.0f} m, y {threat.y_m:,.0f} m, radius "
        f"{threat.radius_m:.0f} m, on the path {THREAT_AHEAD_M:,.0f} m ahead: re-planning"
    )
    request = ReplanRequest(added=[threat], policy=InfeasiblePolicy.RTL, time_scale=speedup)
    result = replan_vehicle(link, mission.scenario, mission.terrain, request)
    print("re-plan timeline:")
    print("\n".join(timeline_lines(result)))
    return Flight(replan=result, threat=threat, replan_at_m=route.local(state))


def fly(link: VehicleLink, mission: DemoMission, speedup: float) -> Flight:
    """Arm, start, follow the flight to its end, re-planning halfway; raises MissionLinkError."""
    home_alt_m = mission.items[0].alt_m
    route = Route(mission, link_items(link), home_alt_m)
    commander = link.commander()
    try:
        commander.run("arm")
        commander.run("start")
    finally:
        commander.close()
    started = time.monotonic()
    total_m = route.to_go_m(_wait_position(link, timeout_s=10.0))
    cruise_m_s = route.flown.speed_m_s or DEFAULT_CRUISE_M_S
    deadline = started + 3 * total_m / cruise_m_s / speedup + _MARGIN_S
    flight = Flight()
    next_line_s, seen_armed = 0.0, False
    while time.monotonic() < deadline:
        state = link.state()
        now = time.monotonic()
        # armed comes with the heartbeat, once a wall second: landed is armed, then disarmed
        seen_armed = seen_armed or bool(state.armed)
        if seen_armed and state.armed is False:
            flight.landed = True
            break
        if now >= next_line_s:
            next_line_s = now + PROGRESS_PERIOD_S
            print(progress_line(route, mission.terrain, state, (now - started) * speedup))
        halfway = state.position is not None and route.to_go_m(state) <= total_m / 2
        if flight.replan is None and halfway:
            flight = _replan(link, mission, route, state, speedup)
            result = flight.replan
            if result is not None and result.outcome == REROUTED and result.new_plan is not None:
                route = Route(mission, result.new_plan.items, home_alt_m)
        time.sleep(POLL_PERIOD_S)
    flight.end_state = link.state()
    return flight


def link_items(link: VehicleLink) -> list[MissionItem]:
    with link.mission_client() as client:
        return client.download().items


def track_local(track_path: Path, scenario: Scenario) -> FloatArray:
    """(N, 3) the flown track `[x_m, y_m, alt_amsl_m]` in the scenario's frame."""
    from mission.mock.track import read_track

    samples = read_track(track_path)
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    if not samples:
        return np.zeros((0, 3))
    east, north = frame.to_local(
        np.array([s.lat_deg for s in samples]), np.array([s.lon_deg for s in samples])
    )
    return np.column_stack([east, north, [s.alt_amsl_m for s in samples]])


def end_lines(mission: DemoMission, flight: Flight, track: FloatArray) -> list[str]:
    scenario = mission.scenario
    threats = threats_of(scenario) + ([flight.threat] if flight.threat else [])
    clearance = leg_clearance_m(track, threats, scenario.uav.diameter_m)
    lines = [f"track      {track.shape[0]} samples, {horizontal_length_m(track):,.0f} m flown"]
    if clearance.size:
        lines.append(f"clearance  {clearance.min():,.1f} m from the nearest collision zone "
                     "(the scenario's threats and the pop-up)")  # fmt: skip
    if track.shape[0]:
        goal = np.array([scenario.goal.x_m, scenario.goal.y_m])
        miss = float(np.hypot(*(track[-1, :2] - goal)))
        state = flight.end_state
        mode = state.mode if state is not None else "?"
        ended = "landed (disarmed)" if flight.landed else "still flying (timed out)"
        lines.append(f"end        {ended} in {mode}, {miss:,.1f} m from the goal")
    return lines


def fly_demo(mission: DemoMission, speedup: float = DEMO_SPEEDUP) -> int:
    """The whole demo flight (see the module docstring); the exit code (0: re-routed, ended)."""
    from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK
    from gcs_planner.flight_plot import FlightPicture, plot_flight
    from mission.mock import MockAutopilot

    out = mission.out
    track_path, report_path, picture_path = (
        out / "flight.csv", out / "flight.json", out / "flight.png"
    )  # fmt: skip
    print(f"4/4 flying the mission on a mock {mission.profile} autopilot at {speedup:.0f}x")
    home = (mission.items[0].lat_deg, mission.items[0].lon_deg, mission.items[0].alt_m)
    with MockAutopilot("udpin:127.0.0.1:0", profile=mission.profile, home=home,
                       speedup=speedup, track_path=track_path) as vehicle:  # fmt: skip
        try:
            with open_vehicle_link(vehicle.connect_url, heartbeat_timeout_s=5.0) as link:
                with link.mission_client() as client:
                    client.upload(mission.items, home_row=True)
                    for _name, mission_type, part in mission.extra:
                        if part:
                            client.upload(list(part), mission_type=mission_type)
                flight = fly(link, mission, speedup)
        except MissionLinkError as exc:
            print(f"flight failed: {exc}")
            return EXIT_FAILURE
    track = track_local(track_path, mission.scenario)
    print("\n".join(end_lines(mission, flight, track)))
    report = {
        "popup_threat": None if flight.threat is None else vars(flight.threat),
        "replan": None if flight.replan is None else flight.replan.to_dict(),
        "landed": flight.landed,
        "track_samples": int(track.shape[0]),
    }
    report_path.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    new_plan = flight.replan.new_plan if flight.replan is not None else None
    plot_flight(
        FlightPicture(
            scenario=mission.scenario, terrain=mission.terrain,
            first_path_m=mission.result.path_local,
            popup=flight.threat, replan_at_m=flight.replan_at_m,
            replan_path_m=None if new_plan is None or not new_plan.feasible else new_plan.path_m,
            track_m=track,
        ),
        picture_path,
    )  # fmt: skip
    print(f"wrote      {track_path}, {report_path}, {picture_path}")
    rerouted = flight.replan is not None and flight.replan.outcome == REROUTED
    return EXIT_OK if rerouted and flight.landed else EXIT_FAILURE
