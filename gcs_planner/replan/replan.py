"""A re-plan against one live vehicle: read where it is and what it flies, decide whether the
new threats touch what it still has to fly, plan a new path from where it will be when the
new mission takes over, and (with `upload`) replace its mission safely
(`mission.link.replace`), applying the infeasible policy when no safe path exists.

The result's `timeline` holds ISO times: `requested_at`, `position_at` (the telemetry used),
`planned_at`, `uploaded_at`, `active_at` (None for what did not happen).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np

from gcs_planner.planning.planner import PlanOptions
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Conflict, Cylinder, FloatArray, first_conflict
from gcs_planner.replan.mission_map import map_mission
from gcs_planner.replan.planning import FAST_BUDGET, NewPlan, changed_scenario, plan_from
from gcs_planner.replan.policy import InfeasiblePolicy, apply_policy
from gcs_planner.replan.start import StartPoint, project_start, turn_angle_deg, turn_radius_m
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.messages import GlobalPositionInt, Message
from mission.link.replace import ReplaceOutcome, hold, profile_of, replace_mission
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink

REROUTED, NOT_NEEDED, INFEASIBLE, FAILED = "rerouted", "not_needed", "infeasible", "failed"
STOP_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class ReplanRequest:
    """`time_scale`: vehicle seconds per wall-clock second (1 for a real vehicle; a mock's
    speed-up), used to project the vehicle over the expected planning and upload time."""

    added: Sequence[Cylinder]
    removed: Sequence[int] = ()
    upload: bool = True
    policy: InfeasiblePolicy = InfeasiblePolicy.HOLD
    replan_of: str | None = None
    options: PlanOptions = FAST_BUDGET
    expected_planning_s: float = 0.5
    expected_upload_s: float = 0.5
    time_scale: float = 1.0
    position_timeout_s: float = 2.0


@dataclass
class ReplanResult:
    outcome: str
    reason: str = ""
    replan_of: str | None = None
    from_position: dict[str, Any] = field(default_factory=dict)
    timeline: dict[str, str | None] = field(default_factory=dict)
    conflict: dict[str, Any] | None = None
    start: dict[str, Any] | None = None
    policy_applied: str | None = None
    procedure: list[str] = field(default_factory=list)
    held: bool = False
    mission_items: int = 0
    first_seq: int | None = None
    new_plan: NewPlan | None = None

    def to_dict(self) -> dict[str, Any]:
        """The report (JSON-ready; the plan itself as its mission's size and first item)."""
        return {
            "outcome": self.outcome, "reason": self.reason, "replan_of": self.replan_of,
            "from_position": self.from_position, "timeline": self.timeline,
            "conflict": self.conflict, "start": self.start,
            "policy_applied": self.policy_applied, "procedure": self.procedure,
            "held": self.held, "mission_items": self.mission_items, "first_seq": self.first_seq,
        }  # fmt: skip


class PositionWatch:
    """The wall-clock arrival time of each `GLOBAL_POSITION_INT` from the vehicle."""

    def __init__(self, link: VehicleLink) -> None:
        self._system = link.target_system
        self._arrived = threading.Condition()
        self.count = 0
        self.at_s: float | None = None
        link.router.subscribe(self._on_message)

    def _on_message(self, msg: Message) -> None:
        if isinstance(msg, GlobalPositionInt) and msg.src_system == self._system:
            with self._arrived:
                self.count, self.at_s = self.count + 1, time.monotonic()
                self._arrived.notify_all()

    def wait_fresh(self, timeout_s: float) -> bool:
        """Wait for a position report newer than the call; False after `timeout_s`."""
        with self._arrived:
            seen = self.count
            return self._arrived.wait_for(lambda: self.count > seen, timeout_s)


class _Timeline:
    def __init__(self) -> None:
        self._wall, self._mono = datetime.now(UTC), time.monotonic()
        self.times: dict[str, str | None] = dict.fromkeys(
            ("requested_at", "position_at", "planned_at", "uploaded_at", "active_at")
        )
        self.times["requested_at"] = self._wall.isoformat()

    def mark(self, name: str, mono_s: float | None = None) -> None:
        at = time.monotonic() if mono_s is None else mono_s
        self.times[name] = (self._wall + timedelta(seconds=at - self._mono)).isoformat()


def replan_vehicle(
    link: VehicleLink,
    scenario: Scenario,
    terrain: Terrain,
    request: ReplanRequest,
    old_items: Sequence[MissionItem] | None = None,
    watch: PositionWatch | None = None,
) -> ReplanResult:
    """Re-plan for the vehicle on `link`; never raises for link failures (outcome `failed`)."""
    timeline = _Timeline()
    result = ReplanResult(outcome=FAILED, replan_of=request.replan_of, timeline=timeline.times)
    try:
        return _replan(link, scenario, terrain, request, old_items, watch, timeline, result)
    except MissionLinkError as exc:
        result.outcome, result.reason = FAILED, f"vehicle link: {exc}"
        return result


def _replan(
    link: VehicleLink,
    scenario: Scenario,
    terrain: Terrain,
    request: ReplanRequest,
    old_items: Sequence[MissionItem] | None,
    watch: PositionWatch | None,
    timeline: _Timeline,
    result: ReplanResult,
) -> ReplanResult:
    profile = profile_of(link)
    watch = watch or PositionWatch(link)
    if old_items is None:
        try:
            with link.mission_client() as client:
                old_items = client.download().items
        except MissionLinkError as exc:
            return _unreadable(link, request, result, profile, exc)
    new_scenario = changed_scenario(scenario, request.added, request.removed)
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    state = _fresh_state(link, watch, request, timeline, result, frame, terrain)
    if state is None:
        return result
    position = _local(state, frame)
    home = _home(state, old_items, profile, scenario, frame)
    flown = map_mission(old_items, frame, home, lambda x, y: _ground(terrain, x, y),
                        home_item=profile == "ardupilot")  # fmt: skip
    current = state.mission.current_seq or 0
    conflict = first_conflict(position, flown.route, current, request.added,
                              scenario.uav.diameter_m)  # fmt: skip
    if conflict is None:
        result.outcome, result.reason = NOT_NEEDED, "the remaining mission avoids the new threats"
        return result
    result.conflict = _conflict_report(conflict)
    held = False
    if request.upload and (
        conflict.current_leg or _within_reach(state, position, request, scenario.uav.diameter_m)
    ):
        # it flies into danger now, or could before a new mission takes over: stop first
        held, state = _hold_and_stop(link, watch, request, timeline, result, frame, terrain, state)
    home_item = old_items[0] if profile == "ardupilot" and old_items else None

    def plan_new(state: VehicleState, held: bool) -> tuple[StartPoint, NewPlan]:
        lead_s = 0.0 if held else (request.expected_planning_s + request.expected_upload_s)
        velocity = (0.0, 0.0) if held or state.velocity_m_s is None else (
            state.velocity_m_s.east, state.velocity_m_s.north)  # fmt: skip
        band = (scenario.uav.min_agl_m, scenario.uav.max_agl_m)
        ground = lambda x, y: _ground(terrain, x, y)  # noqa: E731
        start = project_start(_local(state, frame), velocity, lead_s * request.time_scale,
                              ground, band, state.heading_deg)  # fmt: skip
        return start, plan_from(new_scenario, terrain, start, profile, home_item,
                                flown.speed_m_s, flown.end, request.options)  # fmt: skip

    start, new = plan_new(state, held)
    if new.too_close and request.upload and not held:  # at speed it cannot turn: stop first
        held, state = _hold_and_stop(link, watch, request, timeline, result, frame, terrain, state)
        if held:
            start, new = plan_new(state, held)
    timeline.mark("planned_at")
    result.new_plan, result.start = new, _start_report(start, new)
    if not new.feasible:
        return _infeasible(link, request, result, new.reason, held)
    result.mission_items, result.first_seq = len(new.items), new.first_seq
    if not request.upload:
        result.outcome, result.reason = REROUTED, "planned; not uploaded"
        return result
    replaced = replace_mission(link, new.items, new.first_seq, hold_first=conflict.current_leg,
                               already_held=held)  # fmt: skip
    result.procedure = [step for step in result.procedure if step != "hold"] + replaced.steps
    if replaced.uploaded_at_s is not None:
        timeline.mark("uploaded_at", replaced.uploaded_at_s)
    if not replaced.replaced:
        result.outcome, result.reason, result.held = FAILED, replaced.reason, replaced.held
        return result
    timeline.mark("active_at", replaced.active_at_s)
    result.outcome, result.reason = REROUTED, "the new mission is active"
    return result


def _unreadable(
    link: VehicleLink, request: ReplanRequest, result: ReplanResult, profile: str, exc: Exception
) -> ReplanResult:
    """Without the mission it flies nothing can be judged: with `upload` it is held."""
    result.outcome, result.reason = FAILED, f"cannot read the vehicle's mission: {exc}"
    if request.upload:
        outcome = ReplaceOutcome(profile)
        result.held = hold(link, outcome)
        result.procedure += outcome.steps
        result.reason += "; the vehicle is left in hold" if result.held else f"; {outcome.reason}"
    return result


def _infeasible(
    link: VehicleLink, request: ReplanRequest, result: ReplanResult, reason: str, held: bool
) -> ReplanResult:
    result.outcome, result.reason = INFEASIBLE, reason
    if not request.upload:
        return result
    policy = request.policy
    commander = link.commander()
    try:
        if policy == InfeasiblePolicy.CONTINUE and held:
            commander.run("resume")  # it was held only for this re-plan
        result.policy_applied = apply_policy(policy, commander)
    except MissionLinkError as exc:
        result.reason += f"; the {policy.value} policy failed: {exc}"
    finally:
        commander.close()
    result.held = policy == InfeasiblePolicy.HOLD and result.policy_applied is not None
    return result


def _fresh_state(
    link: VehicleLink,
    watch: PositionWatch,
    request: ReplanRequest,
    timeline: _Timeline,
    result: ReplanResult,
    frame: LocalFrame,
    terrain: Terrain,
) -> VehicleState | None:
    watch.wait_fresh(request.position_timeout_s)
    state = link.state()
    if state.position is None or watch.at_s is None:
        result.outcome, result.reason = FAILED, "the vehicle reports no position"
        return None
    timeline.mark("position_at", watch.at_s)
    x, y, alt = _local(state, frame)
    result.from_position = {
        "lat_deg": state.position.lat_deg, "lon_deg": state.position.lon_deg,
        "alt_amsl_m": state.position.alt_amsl_m, "x_m": float(x), "y_m": float(y),
        "agl_m": float(alt - _ground(terrain, float(x), float(y))),
        "velocity_m_s": None if state.velocity_m_s is None else {
            "north": state.velocity_m_s.north, "east": state.velocity_m_s.east},
        "heading_deg": state.heading_deg, "mode": state.mode,
        "current_seq": state.mission.current_seq,
        "age_s": round(time.monotonic() - watch.at_s, 3),
    }  # fmt: skip
    return state


def _within_reach(
    state: VehicleState, position: FloatArray, request: ReplanRequest, diameter_m: float
) -> bool:
    """Could the vehicle reach a new collision zone (straight-line distance, a lower bound of
    the distance along its route) while the new mission is planned and uploaded, plus a turn?"""
    v = state.velocity_m_s
    speed = 0.0 if v is None else math.hypot(v.north, v.east)
    lead_s = (request.expected_planning_s + request.expected_upload_s) * request.time_scale
    reach_m = speed * lead_s + turn_radius_m(speed)
    gaps = [
        math.hypot(position[0] - t.x_m, position[1] - t.y_m) - t.radius_m - diameter_m
        for t in request.added
    ]
    return min(gaps, default=math.inf) < reach_m


def _hold_and_stop(
    link: VehicleLink,
    watch: PositionWatch,
    request: ReplanRequest,
    timeline: _Timeline,
    result: ReplanResult,
    frame: LocalFrame,
    terrain: Terrain,
    state: VehicleState,
) -> tuple[bool, VehicleState]:
    """Hold now; whether it holds, and its state once stopped."""
    outcome = ReplaceOutcome(profile_of(link))
    held = hold(link, outcome)
    result.procedure += outcome.steps
    if not held:
        return False, state
    return True, _stopped_state(link, watch, request, timeline, result, frame, terrain) or state


def _stopped_state(
    link: VehicleLink,
    watch: PositionWatch,
    request: ReplanRequest,
    timeline: _Timeline,
    result: ReplanResult,
    frame: LocalFrame,
    terrain: Terrain,
) -> VehicleState | None:
    deadline = time.monotonic() + STOP_TIMEOUT_S
    while time.monotonic() < deadline:
        state = _fresh_state(link, watch, request, timeline, result, frame, terrain)
        if state is None:
            return None
        v = state.velocity_m_s
        if v is None or math.hypot(v.north, v.east) < 0.5:
            return state
    return link.state()


def _local(state: VehicleState, frame: LocalFrame) -> np.ndarray[Any, np.dtype[np.float64]]:
    assert state.position is not None
    east, north = frame.to_local(state.position.lat_deg, state.position.lon_deg)
    return np.array([float(east), float(north), state.position.alt_amsl_m])


def _ground(terrain: Terrain, x_m: float, y_m: float) -> float:
    return float(terrain.height_at(np.array([x_m]), np.array([y_m]))[0])


def _home(
    state: VehicleState,
    items: Sequence[MissionItem],
    profile: str,
    scenario: Scenario,
    frame: LocalFrame,
) -> tuple[float, float, float]:
    """The vehicle's home: ArduPilot's seq 0; else the scenario's start, at the altitude the
    telemetry implies (AMSL minus relative)."""
    assert state.position is not None
    alt = state.position.alt_amsl_m - state.position.alt_rel_m
    if profile == "ardupilot" and items:
        return items[0].lat_deg, items[0].lon_deg, alt
    lat, lon = frame.to_geodetic(scenario.start.x_m, scenario.start.y_m)
    return float(lat), float(lon), alt


def _conflict_report(conflict: Conflict) -> dict[str, Any]:
    return {"leg_index": conflict.leg_index, "target_seq": conflict.target_seq,
            "threat_index": conflict.threat_index, "depth_m": round(-conflict.clearance_m, 3),
            "current_leg": conflict.current_leg}  # fmt: skip


def _start_report(start: StartPoint, new: NewPlan) -> dict[str, Any]:
    first_turn = 0.0
    if new.feasible and new.path_m.shape[0] >= 2:
        first_turn = turn_angle_deg(start.heading_deg, new.path_m[0], new.path_m[1])
    return {
        "takeover_m": [round(float(v), 3) for v in start.takeover_m],
        "lead_in_point_m": [round(float(v), 3) for v in start.planner_start_m],
        "lead_time_s": start.lead_time_s, "lead_in_m": round(start.lead_in_m, 3),
        "speed_m_s": round(start.speed_m_s, 3), "heading_deg": start.heading_deg,
        "first_turn_deg": round(first_turn, 3),
    }  # fmt: skip
