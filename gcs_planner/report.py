"""The plan report: a JSON-able dict of a `PlanResult` (the fields `gcs-planner plan --report`
writes and the service returns)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.result import PlanResult
from gcs_planner.planning.scenario import Scenario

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


def build_report(result: PlanResult, scenario: Scenario | None = None) -> dict[str, Any]:
    """status, feasible, algorithm, seed, runtime_s, cost{total, length, threat, altitude,
    smoothness, violation}, nodes_local, path_local ([x_m, y_m, alt_amsl_m] lists), min_agl_m,
    max_agl_m, min_threat_clearance_m (null without threats), history, plus the budget,
    parameters, reasons and the scenario's name. NaN and infinities are written as null."""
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
    }
    return report
