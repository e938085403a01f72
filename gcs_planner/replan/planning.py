"""The new plan of a re-plan: the scenario with the threats changed and the start moved to
where the vehicle takes over, planned with a fast budget, verified like every plan, and built
into the mission that replaces the one flown.

No I/O. The new mission flies AMSL altitudes (the vehicle's home stays where it launched, so
relative altitudes computed from the new start would be wrong); its first item is the
take-over point, then the lead-in point along the heading, then the planned path.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcs_planner.exports import ExportError, build_mission_for
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.planner import PlanOptions, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.result import PlanResult
from gcs_planner.planning.scenario import Endpoint, Scenario, Threat
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Cylinder, FloatArray, inside_zone, leg_clearance_m
from gcs_planner.replan.start import StartPoint
from mission.frames import mav_frame
from mission.items import Command, Frame, MissionItem, renumber
from mission.options import MissionOptions
from mission.profiles import get_profile

TOO_CLOSE = "too close to turn away"
FAST_BUDGET = PlanOptions(particles=120, iterations=60, nodes=10, refine_nodes=False)


@dataclass(frozen=True)
class NewPlan:
    """`feasible` False: `reason` says why. `items` are numbered as the vehicle numbers them
    (ArduPilot: its home at seq 0; PX4: no home item); `first_seq` is the first new item to
    fly (PX4: flagged `current`). `path_m` is the verified polyline from the take-over point."""

    feasible: bool
    reason: str = ""
    items: list[MissionItem] = field(default_factory=list)
    first_seq: int = 0
    path_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    result: PlanResult | None = None

    @property
    def too_close(self) -> bool:
        """Infeasible only because of the way to the take-over point at the vehicle's speed
        (stopping first may still leave a path)."""
        return self.reason.startswith(TOO_CLOSE)


def threats_of(scenario: Scenario) -> list[Cylinder]:
    return [Cylinder(t.x_m, t.y_m, t.radius_m, t.top_m) for t in scenario.threats]


def changed_scenario(
    scenario: Scenario, added: Sequence[Cylinder], removed: Sequence[int] = ()
) -> Scenario:
    """The scenario's threats plus `added` minus those at the indices `removed`."""
    for index in removed:
        if not 0 <= index < len(scenario.threats):
            raise ScenarioError("remove_threats", f"no threat {index} in the scenario")
    kept = [t for i, t in enumerate(scenario.threats) if i not in set(removed)]
    new = [Threat(x_m=c.x_m, y_m=c.y_m, radius_m=c.radius_m, top_m=c.top_m) for c in added]
    return scenario.model_copy(update={"threats": kept + new})


def plan_from(
    scenario: Scenario,
    terrain: Terrain,
    start: StartPoint,
    autopilot: str,
    home_item: MissionItem | None,
    speed_m_s: float | None,
    end: str,
    options: PlanOptions = FAST_BUDGET,
) -> NewPlan:
    """Plan `scenario` (threats already changed) from `start` to its goal and build the
    replacement mission. Infeasible (with the reason) when the vehicle is inside a collision
    zone, cannot reach the take-over point without entering one, or no verified path exists."""
    threats, diameter = threats_of(scenario), scenario.uav.diameter_m
    points = (("the vehicle", start.position_m), ("the take-over point", start.takeover_m),
              ("the lead-in point", start.planner_start_m))  # fmt: skip
    for name, point in points:
        index = inside_zone(point, threats, diameter)
        if index is not None:
            too_close = "" if name == "the vehicle" else f"{TOO_CLOSE}: "
            return NewPlan(False, f"{too_close}{name} is inside the collision zone of "
                           f"threats[{index}]")  # fmt: skip
    approach = np.vstack([start.position_m, start.takeover_m, start.planner_start_m])
    clearance = leg_clearance_m(approach, threats, diameter)
    if clearance.size and (clearance <= 0.0).any():
        index = int(np.argmin(clearance.min(axis=0)))
        return NewPlan(False, f"{TOO_CLOSE}: the vehicle's way to the take-over "
                       f"point enters the collision zone of threats[{index}]")  # fmt: skip
    ground = float(terrain.height_at(np.array([start.planner_start_m[0]]),
                                     np.array([start.planner_start_m[1]]))[0])  # fmt: skip
    moved = scenario.model_copy(update={"start": Endpoint(
        x_m=float(start.planner_start_m[0]), y_m=float(start.planner_start_m[1]),
        agl_m=float(start.planner_start_m[2]) - ground)})  # fmt: skip
    try:
        problem = PlanningProblem.from_scenario(moved, terrain)
    except ScenarioError as error:
        return NewPlan(False, f"the new start cannot be planned from: {error}")
    result = plan(problem, options)
    if not result.feasible:
        return NewPlan(False, "no feasible path: " + "; ".join(result.reasons), result=result)
    path = np.asarray(result.path_local, dtype=np.float64)
    if start.lead_in_m > 0:
        path = np.vstack([start.takeover_m, path])
    check = PathChecker(problem).check(path)
    if not check.feasible:
        return NewPlan(False, "the path from the take-over point fails verification: "
                       + "; ".join(check.reasons), result=result)  # fmt: skip
    mission_options = MissionOptions(autopilot=autopilot, alt_frame="amsl", speed_m_s=speed_m_s,
                                     end=end)  # fmt: skip
    try:
        built = build_mission_for(moved, terrain, dataclasses.replace(result, path_local=path),
                                  mission_options)  # fmt: skip
    except ExportError as exc:
        return NewPlan(False, f"the new mission cannot be built: {exc}", result=result)
    items, first_seq = _replacement_items(built.items, autopilot, home_item)
    return NewPlan(True, items=items, first_seq=first_seq, path_m=path, result=result)


def _replacement_items(
    built: Sequence[MissionItem], autopilot: str, home_item: MissionItem | None
) -> tuple[list[MissionItem], int]:
    """The builder's mission (home, take-off, ...) as an in-flight mission: the take-off
    becomes a waypoint at the take-over point, ArduPilot keeps the vehicle's own home item."""
    frame = mav_frame(MissionOptions(autopilot=autopilot, alt_frame="amsl").frame)
    items = list(built)
    if home_item is not None:
        items[0] = home_item
    takeoff = items[1]
    assert takeoff.command == Command.NAV_TAKEOFF
    items[1] = MissionItem.waypoint(takeoff.lat_deg, takeoff.lon_deg, takeoff.z, frame)
    wire = get_profile(autopilot).wire_items(renumber(items))
    first = 1 if autopilot == "ardupilot" else 0
    if autopilot != "ardupilot":
        wire[first] = dataclasses.replace(wire[first], current=1)
    assert wire[first].frame in (Frame.GLOBAL, Frame.GLOBAL_INT)
    return wire, first
