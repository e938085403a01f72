"""The service's re-plans: each runs in a thread against a vehicle's live link
(`gcs_planner.replan.replan.replan_vehicle`) and ends as a normal plan record whose report is
the planner's report of the new path plus the re-plan's `replan_of`, `from_position`,
`outcome`, `reason`, `timeline`, `conflict`, `procedure`, `held` and `policy_applied`.

A rerouted plan that became the vehicle's active mission is also recorded as a verified upload
of the new plan to the vehicle, so the next threat report is checked against it.

`remaining_conflict` is the quick check of `POST /v1/vehicles/{name}/threats`: does the mission
the vehicle flies, from where it is, enter a collision zone of the reported threats?
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import uuid
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from gcs_planner.exports import ExportError, render_exports
from gcs_planner.jobs.events import EventHub, record_event
from gcs_planner.jobs.status import JobStatus
from gcs_planner.jobs.uploads import redact_connection
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.planner import PlanOptions
from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Conflict, Cylinder, first_conflict
from gcs_planner.replan.mission_map import map_mission
from gcs_planner.replan.planning import changed_scenario
from gcs_planner.replan.policy import InfeasiblePolicy
from gcs_planner.replan.replan import (
    FAILED,
    INFEASIBLE,
    NOT_NEEDED,
    REROUTED,
    ReplanRequest,
    ReplanResult,
    replan_vehicle,
)
from gcs_planner.report import build_report
from gcs_planner.storage.plans import PlanRecord, PlanRepository
from gcs_planner.storage.terrains import TerrainRepository
from gcs_planner.storage.uploads import UploadOutcome, UploadRepository
from gcs_planner.terrain_io import load_terrain, read_terrain_bytes
from gcs_planner.vehicles.live_link import LiveLink
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.telemetry import VehicleState
from mission.options import MissionOptions, MissionOptionsError

LOG = logging.getLogger(__name__)
INTERRUPTED_REPLAN = "interrupted: the server stopped before this re-plan ran"
UNEXPECTED_FAILURE = "the re-plan failed unexpectedly (see the server log)"
STATUS_OF = {
    REROUTED: JobStatus.FEASIBLE,
    NOT_NEEDED: JobStatus.FEASIBLE,  # the mission flown stays safe
    INFEASIBLE: JobStatus.INFEASIBLE,
    FAILED: JobStatus.FAILED,
}


@dataclass(frozen=True)
class ReplanSpec:
    """One re-plan, without the link (what crosses to the process that holds the link):
    `request` is the new plan's stored request (its scenario already has the threats changed);
    `scenario` is the plan's scenario before the change, `added` and `removed` the change.
    `old_items`: the mission the vehicle flies, when already read."""

    plan_id: str
    replan_of: str
    vehicle: str
    request: dict[str, Any]
    scenario: dict[str, Any]
    added: tuple[Cylinder, ...]
    removed: tuple[int, ...]
    upload: bool
    old_items: tuple[MissionItem, ...] | None = None

    def job(self, live: LiveLink) -> ReplanJob:
        return ReplanJob(self, live)


@dataclass(frozen=True)
class ReplanJob:
    """A re-plan with the live link of its vehicle, in the process that holds the link."""

    spec: ReplanSpec
    live: LiveLink


def is_flying(state: VehicleState) -> str | None:
    """None when the vehicle is heard, armed and reports a position; else why not."""
    if not state.connected:
        return "no heartbeat from it"
    if state.armed is not True:
        return "it is disarmed"
    if state.position is None:
        return "it reports no position"
    return None


def budget_of(request: dict[str, Any]) -> PlanOptions:
    return PlanOptions(
        algorithm=request["algorithm"],
        particles=request["particles"],
        iterations=request["iterations"],
        nodes=request["nodes"],
        seed=request["seed"],
        refine_nodes=False,  # a re-plan answers fast
    )


def remaining_conflict(
    state: VehicleState,
    profile: str,
    items: Sequence[MissionItem],
    scenario: Scenario,
    terrain: Terrain,
    added: Sequence[Cylinder],
) -> Conflict | None:
    """The first leg still to fly (from the vehicle's position) that enters a collision zone
    of `added`; None when the remaining mission avoids them. `state` has a position."""
    assert state.position is not None
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)

    def ground(x_m: float, y_m: float) -> float:
        return float(terrain.height_at(np.array([x_m]), np.array([y_m]))[0])

    home_alt = state.position.alt_amsl_m - state.position.alt_rel_m
    if profile == "ardupilot" and items:
        home = (items[0].lat_deg, items[0].lon_deg, home_alt)
    else:
        lat, lon = frame.to_geodetic(scenario.start.x_m, scenario.start.y_m)
        home = (float(lat), float(lon), home_alt)
    flown = map_mission(items, frame, home, ground, home_item=profile == "ardupilot")
    east, north = frame.to_local(state.position.lat_deg, state.position.lon_deg)
    position = np.array([float(east), float(north), state.position.alt_amsl_m])
    current = state.mission.current_seq or 0
    return first_conflict(position, flown.route, current, added, scenario.uav.diameter_m)


def load_plan_terrain(scenario: Scenario, terrains: TerrainRepository) -> Terrain:
    def lookup(terrain_id: str) -> Terrain:
        stored = terrains.file(terrain_id)
        if stored is None:
            raise KeyError(terrain_id)
        return read_terrain_bytes(stored.data, stored.filename, stored.cell_size_m)

    return load_terrain(scenario.terrain, None, stored=lookup)


class ReplanRunner:
    """Runs re-plans in threads, one at a time per vehicle (`vehicle_lock`)."""

    def __init__(
        self,
        plans: PlanRepository,
        uploads: UploadRepository,
        terrains: TerrainRepository,
        hub: EventHub,
        policy: InfeasiblePolicy,
        threads: int = 2,
    ) -> None:
        self.plans, self.uploads, self.terrains, self.hub = plans, uploads, terrains, hub
        self.policy = policy
        self._executor = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="replan")
        self._locks_guard = threading.Lock()
        self._vehicle_locks: dict[str, threading.Lock] = {}

    def vehicle_lock(self, name: str) -> threading.Lock:
        with self._locks_guard:
            return self._vehicle_locks.setdefault(name, threading.Lock())

    def submit(self, job: ReplanJob) -> None:
        self._executor.submit(self._run, job)

    def stop(self) -> None:
        self._executor.shutdown(wait=True, cancel_futures=True)

    def settle_after_restart(self, queued: Sequence[PlanRecord]) -> list[PlanRecord]:
        """Fail the re-plans a previous run left queued (the vehicle has flown on since: a
        re-plan from then is stale); the other plans, to re-queue."""
        others = []
        for record in queued:
            if "replan" in record.request:
                self.plans.finish(record.id, JobStatus.FAILED, error=INTERRUPTED_REPLAN)
            else:
                others.append(record)
        return others

    def _run(self, job: ReplanJob) -> None:
        with self.vehicle_lock(job.live.name):
            if not self.plans.mark_running(job.spec.plan_id):
                return
            self._publish(job.spec.plan_id)
            try:
                status, report, error, artifacts = self._replan(job)
            except Exception:  # a re-plan must end with a status, whatever went wrong
                LOG.exception("re-plan %s failed unexpectedly", job.spec.plan_id)
                status, report, error, artifacts = JobStatus.FAILED, None, UNEXPECTED_FAILURE, {}
            self.plans.finish(job.spec.plan_id, status, report, error, artifacts)
            self._publish(job.spec.plan_id)

    def _publish(self, plan_id: str) -> None:
        record = self.plans.get(plan_id)
        if record is not None:
            self.hub.publish(plan_id, record_event(record))

    def _replan(
        self, job: ReplanJob
    ) -> tuple[JobStatus, dict[str, Any] | None, str | None, dict[str, bytes]]:
        try:
            scenario = parse_scenario(job.spec.scenario)
            terrain = load_plan_terrain(scenario, self.terrains)
            new_scenario = changed_scenario(scenario, job.spec.added, job.spec.removed)
        except (ScenarioError, KeyError, ValueError) as exc:
            return JobStatus.FAILED, None, f"the plan's scenario cannot be re-planned: {exc}", {}
        live = job.live
        request = ReplanRequest(
            added=job.spec.added,
            removed=job.spec.removed,
            upload=job.spec.upload,
            policy=self.policy,
            replan_of=job.spec.replan_of,
            options=budget_of(job.spec.request),
            time_scale=live.vehicle.time_scale,
        )
        with live.command_lock:  # the re-plan's commands do not interleave with the operator's
            link = live.connected_link()
            items = list(job.spec.old_items) if job.spec.old_items is not None else None
            result = replan_vehicle(link, scenario, terrain, request, items)
        report: dict[str, Any] = {}
        artifacts: dict[str, bytes] = {}
        new = result.new_plan
        if new is not None and new.result is not None:
            planned = dataclasses.replace(new.result, path_local=new.path_m) if new.feasible else (
                new.result)  # fmt: skip
            report = build_report(planned, new_scenario, terrain)
            if new.feasible:
                artifacts = self._exports(job, new_scenario, terrain, planned, report)
        report.update(result.to_dict())
        report["vehicle"] = live.name
        if result.outcome == REROUTED and result.timeline.get("active_at") is not None:
            self._record_upload(job, result)
        status = STATUS_OF.get(result.outcome, JobStatus.FAILED)
        error = None
        if status is not JobStatus.FEASIBLE:
            error = redact_connection(result.reason, live.vehicle.url)
            report["reason"] = error
        return status, report, error, artifacts

    def _exports(
        self,
        job: ReplanJob,
        scenario: Scenario,
        terrain: Terrain,
        planned: Any,
        report: dict[str, Any],
    ) -> dict[str, bytes]:
        """The new path's exports, as a normal plan's (AMSL altitudes, as the vehicle flies)."""
        mission = dict(job.spec.request.get("mission", {}), alt_frame="amsl")
        try:
            texts = render_exports(scenario, terrain, planned, MissionOptions(**mission))
        except (ExportError, MissionOptionsError) as exc:
            report["export_error"] = str(exc)
            return {}
        return {name: text.encode("utf-8") for name, text in texts.items()}

    def _record_upload(self, job: ReplanJob, result: ReplanResult) -> None:
        upload_id = uuid.uuid4().hex
        self.uploads.create(upload_id, job.spec.plan_id, job.live.name)
        self.uploads.mark_running(upload_id)
        outcome = UploadOutcome(verified=True, items_sent=result.mission_items)
        self.uploads.finish(upload_id, outcome)
