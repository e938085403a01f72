"""A re-plan against one live vehicle: read where it is and what it flies, decide whether the
new threats touch what it still has to fly, plan a new path from where it will be when the
new mission takes over, and (with `upload`) replace its mission safely
(`mission.link.replace`), applying the infeasible policy when no safe path exists.

It is urgent: the latest position report is used without waiting for the next (moved on by
its velocity over its age), commands go out on the urgent timer, and a vehicle left flying
while the new mission is planned and uploaded is held by a `HoldGuard` at the deadline the
plan assumed (`safety.takeover_deadline_s`).

The result's `timeline` holds ISO times: `requested_at`, `position_at` (the telemetry used),
`planned_at`, `uploaded_at`, `active_at` (None for what did not happen).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from typing import Any

from gcs_planner.planning.planner import PlanOptions
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Conflict, Cylinder, first_conflict
from gcs_planner.replan.fix import Fix, ground_at, read_fix
from gcs_planner.replan.mission_map import FlownMission, map_mission
from gcs_planner.replan.planning import FAST_BUDGET, NewPlan, changed_scenario, plan_from
from gcs_planner.replan.policy import InfeasiblePolicy, apply_policy
from gcs_planner.replan.safety import takeover_deadline_s, within_reach
from gcs_planner.replan.start import STOPPED_M_S, StartPoint, project_start, turn_angle_deg
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.replace import (
    DEADLINE_HOLD,
    HoldGuard,
    ReplaceOutcome,
    hold,
    profile_of,
    replace_mission,
    urgent_policy,
)
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink

REROUTED, NOT_NEEDED, INFEASIBLE, FAILED = "rerouted", "not_needed", "infeasible", "failed"
STOP_TIMEOUT_S = 3.0


@dataclass(frozen=True)
class ReplanRequest:
    """`time_scale`: vehicle seconds per wall-clock second (1 for a real vehicle; a mock's
    speed-up), used to project the vehicle over the expected planning and upload time (wall
    seconds) and to time the urgent commands. The latest position is used at once when it is
    at most `max_position_age_s` old (wall seconds), else the next is waited for."""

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
    max_position_age_s: float = 0.5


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
) -> ReplanResult:
    """Re-plan for the vehicle on `link`; never raises for link failures (outcome `failed`)."""
    timeline = _Timeline()
    result = ReplanResult(outcome=FAILED, replan_of=request.replan_of, timeline=timeline.times)
    try:
        return _replan(link, scenario, terrain, request, old_items, timeline, result)
    except MissionLinkError as exc:
        result.outcome, result.reason = FAILED, f"vehicle link: {exc}"
        return result


@dataclass
class _Context:
    link: VehicleLink
    request: ReplanRequest
    timeline: _Timeline
    result: ReplanResult
    frame: LocalFrame
    terrain: Terrain

    def ground(self, x_m: float, y_m: float) -> float:
        return ground_at(self.terrain, x_m, y_m)


def _replan(
    link: VehicleLink,
    scenario: Scenario,
    terrain: Terrain,
    request: ReplanRequest,
    old_items: Sequence[MissionItem] | None,
    timeline: _Timeline,
    result: ReplanResult,
) -> ReplanResult:
    profile = profile_of(link)
    if old_items is None:
        try:
            with link.mission_client() as client:
                old_items = client.download().items
        except MissionLinkError as exc:
            return _unreadable(link, request, result, profile, exc)
    new_scenario = changed_scenario(scenario, request.added, request.removed)
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    ctx = _Context(link, request, timeline, result, frame, terrain)
    fix = _fix(ctx)
    if fix is None:
        return result
    position = fix.now_m(frame)
    home = _home(fix.state, old_items, profile, scenario, frame)
    flown = map_mission(old_items, frame, home, ctx.ground, home_item=profile == "ardupilot")
    current = fix.state.mission.current_seq or 0
    diameter_m = scenario.uav.diameter_m
    conflict = first_conflict(position, flown.route, current, request.added, diameter_m)
    if conflict is None:
        result.outcome, result.reason = NOT_NEEDED, "the remaining mission avoids the new threats"
        return result
    result.conflict = _conflict_report(conflict)
    lead_s = request.expected_planning_s + request.expected_upload_s
    held, guard = False, None
    if request.upload and (conflict.current_leg or within_reach(
        position, fix.speed_m_s, lead_s, request.time_scale, request.added, diameter_m
    )):  # fmt: skip
        # it flies into danger now, or could before a new mission takes over: stop first
        held, fix = _hold_and_stop(ctx, fix)
    elif request.upload:  # it flies on meanwhile, but no further than the plan assumes
        after_s = takeover_deadline_s(position, fix.speed_m_s, flown.route, current, conflict,
                                      lead_s, request.time_scale)  # fmt: skip
        guard = HoldGuard(link, fix.used_s + after_s, request.time_scale, link.tracker.clock)
    try:
        return _plan_and_replace(ctx, new_scenario, profile, old_items, flown, conflict, fix,
                                 held, guard)  # fmt: skip
    finally:
        if guard is not None:
            guard.stop()  # no hold goes out after the re-plan ended


def _plan_and_replace(
    ctx: _Context,
    new_scenario: Scenario,
    profile: str,
    old_items: Sequence[MissionItem],
    flown: FlownMission,
    conflict: Conflict,
    fix: Fix,
    held: bool,
    guard: HoldGuard | None,
) -> ReplanResult:
    request, result, link = ctx.request, ctx.result, ctx.link
    home_item = old_items[0] if profile == "ardupilot" and old_items else None

    def plan_new(fix: Fix, held: bool) -> tuple[StartPoint, NewPlan]:
        lead_s = 0.0 if held else (request.expected_planning_s + request.expected_upload_s)
        velocity = (0.0, 0.0) if held else fix.velocity_en_m_s
        band = (new_scenario.uav.min_agl_m, new_scenario.uav.max_agl_m)
        start = project_start(fix.now_m(ctx.frame), velocity, lead_s * request.time_scale,
                              ctx.ground, band, fix.state.heading_deg)  # fmt: skip
        return start, plan_from(new_scenario, ctx.terrain, start, profile, home_item,
                                flown.speed_m_s, flown.end, request.options)  # fmt: skip

    start, new = plan_new(fix, held)
    if new.too_close and request.upload and not held:  # at speed it cannot turn: stop first
        if _guard_held(guard, result):
            held, fix = True, _stopped_fix(ctx) or fix
        else:
            held, fix = _hold_and_stop(ctx, fix)
        guard = None
        if held:
            start, new = plan_new(fix, held)
    ctx.timeline.mark("planned_at")
    result.new_plan, result.start = new, _start_report(start, new)
    if not new.feasible:
        held = _guard_held(guard, result) or held
        return _infeasible(link, request, result, new.reason, held)
    result.mission_items, result.first_seq = len(new.items), new.first_seq
    if not request.upload:
        result.outcome, result.reason = REROUTED, "planned; not uploaded"
        return result
    replaced = replace_mission(link, new.items, new.first_seq, hold_first=conflict.current_leg,
                               already_held=held, time_scale=request.time_scale,
                               guard=guard)  # fmt: skip
    result.procedure = [step for step in result.procedure if step != "hold"] + replaced.steps
    if replaced.uploaded_at_s is not None:
        ctx.timeline.mark("uploaded_at", replaced.uploaded_at_s)
    if not replaced.replaced:
        result.outcome, result.reason, result.held = FAILED, replaced.reason, replaced.held
        return result
    ctx.timeline.mark("active_at", replaced.active_at_s)
    result.outcome, result.reason = REROUTED, "the new mission is active"
    return result


def _guard_held(guard: HoldGuard | None, result: ReplanResult) -> bool:
    """Stop `guard`; True when its hold went out and the vehicle confirmed it."""
    if guard is None or not guard.stop():
        return False
    result.procedure.append(DEADLINE_HOLD)
    return guard.held


def _unreadable(
    link: VehicleLink, request: ReplanRequest, result: ReplanResult, profile: str, exc: Exception
) -> ReplanResult:
    """Without the mission it flies nothing can be judged: with `upload` it is held."""
    result.outcome, result.reason = FAILED, f"cannot read the vehicle's mission: {exc}"
    if request.upload:
        outcome = ReplaceOutcome(profile)
        result.held = hold(link, outcome, request.time_scale)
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
    commander = link.commander(urgent_policy(link.policy, request.time_scale))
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


def _fix(ctx: _Context, newer_than_s: float | None = None) -> Fix | None:
    """The position to plan from (recorded in the timeline and `from_position`); None, with
    the outcome `failed`, when the vehicle reports none."""
    request = ctx.request
    fix = read_fix(ctx.link.tracker, request.max_position_age_s, request.position_timeout_s,
                   request.time_scale, newer_than_s)  # fmt: skip
    if fix is None:
        ctx.result.outcome, ctx.result.reason = FAILED, "the vehicle reports no position"
        return None
    ctx.timeline.mark("position_at", fix.at_s)
    x_m, y_m, _ = fix.reported_m(ctx.frame)
    ctx.result.from_position = fix.report(ctx.frame, ctx.ground(float(x_m), float(y_m)))
    return fix


def _hold_and_stop(ctx: _Context, fix: Fix) -> tuple[bool, Fix]:
    """Hold now; whether it holds, and its fix once stopped."""
    outcome = ReplaceOutcome(profile_of(ctx.link))
    held = hold(ctx.link, outcome, ctx.request.time_scale)
    ctx.result.procedure += outcome.steps
    if not held:
        return False, fix
    return True, _stopped_fix(ctx) or fix


def _stopped_fix(ctx: _Context) -> Fix | None:
    """The first position reported after the hold in which the vehicle has stopped (the
    last one after `STOP_TIMEOUT_S`; None when none came)."""
    deadline = time.monotonic() + STOP_TIMEOUT_S
    after_s = ctx.link.tracker.clock()
    latest: Fix | None = None
    while time.monotonic() < deadline:
        fix = _fix(ctx, newer_than_s=after_s)
        if fix is None:
            return latest
        latest, after_s = fix, fix.at_s
        if fix.speed_m_s < STOPPED_M_S:
            return fix
    return latest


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
