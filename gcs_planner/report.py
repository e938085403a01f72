"""The plan report: a JSON-able dict of a `PlanResult` (the fields `gcs-planner plan --report`
writes and the service returns)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.plan_fence import fence_report, plan_fence, plan_rally, rally_report
from gcs_planner.planning.result import PlanResult
from gcs_planner.planning.scenario import Scenario
from gcs_planner.planning.terrain import Terrain

REPORT_VERSION = 1


def _number(value: float) -> float | None:
    """JSON has no NaN or infinity: those become null."""
    return float(value) if math.isfinite(value) else None


def _points(array: NDArray[np.float64]) -> list[list[float]]:
    return [[round(float(v), 3) for v in row] for row in np.asarray(array, dtype=np.float64)]


def _jsonable(value: Any) -> Any:
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def build_report(
    result: PlanResult, scenario: Scenario | None = None, terrain: Terrain | None = None
) -> dict[str, Any]:
    """status, feasible, algorithm, seed, runtime_s, cost{total, length, threat, altitude,
    smoothness, violation, optimiser_violation}, nodes_local, path_local ([x_m, y_m,
    alt_amsl_m] lists), min_agl_m, max_agl_m, min_threat_clearance_m (null without threats),
    history, plus the budget, parameters, reasons, the scenario's name, and `attempts` (one
    entry per optimiser run: nodes, cost, feasible, violation_m, retry_reason) with `retried`
    true when the planner ran again with more nodes. NaN and infinities are written as null.

    With the scenario and its terrain: `fence` (a feasible plan's geofence: `circles` with
    the threat index, `polygons`, `left_out` [{threat, reason}], `path_inside` and `reasons`;
    null when infeasible) and `rally` (the scenario's rally points with their position and
    altitude above home as uploaded; [] without any).

    `cost.violation` is the exact violation (m) of the verified flown path, 0 exactly when
    `feasible`; `cost.optimiser_violation` is what the optimiser's sampled cost saw on the
    node path (the other cost terms are the node path's too). `min_agl_m`, `max_agl_m` and
    `min_threat_clearance_m` are exact figures of the flown path."""
    cost = result.cost
    report: dict[str, Any] = {
        "report_version": REPORT_VERSION,
        "scenario": scenario.name if scenario is not None else None,
        "status": str(result.status),
        "feasible": bool(result.feasible),
        "algorithm": result.algorithm,
        "seed": int(result.seed),
        "runtime_s": float(result.runtime_s),
        "cost": None
        if cost is None
        else {
            "total": _number(cost.total),
            "length": _number(cost.length),
            "threat": _number(cost.threat),
            "altitude": _number(cost.altitude),
            "smoothness": _number(cost.smoothness),
            "violation": _number(cost.violation),
            "optimiser_violation": _number(cost.optimiser_violation),
        },
        "nodes_local": _points(result.nodes_local),
        "path_local": _points(result.path_local),
        "path_length_m": _number(result.path_length_m),
        "min_agl_m": _number(result.min_agl_m),
        "max_agl_m": _number(result.max_agl_m),
        "min_threat_clearance_m": _number(result.min_threat_clearance_m),
        "history": [_number(v) for v in result.history],
        "reasons": list(result.reasons),
        "altitude_repair_m": _number(result.altitude_repair_m),
        "particles": int(result.particles),
        "iterations": int(result.iterations),
        "nodes": int(result.nodes),
        "seeded": bool(result.seeded),
        "evaluations": int(result.evaluations),
        "parameters": _jsonable(dict(result.parameters)),
        "retried": result.retried,
        "attempts": [
            {
                "nodes": int(attempt.nodes),
                "cost": _number(attempt.cost),
                "feasible": bool(attempt.feasible),
                "violation_m": _number(attempt.violation_m),
                "retry_reason": attempt.retry_reason,
            }
            for attempt in result.attempts
        ],
    }
    report["fence"], report["rally"] = _fence_and_rally(result, scenario, terrain)
    return report


def _fence_and_rally(
    result: PlanResult, scenario: Scenario | None, terrain: Terrain | None
) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    if scenario is None or terrain is None:
        return None, []
    rally = rally_report(plan_rally(scenario, terrain))
    if not result.feasible:
        return None, rally
    return fence_report(plan_fence(scenario, terrain, result)), rally
