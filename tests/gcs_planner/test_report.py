"""The plan report: the issue's fields, JSON-able, NaN/inf as null."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.report import build_report

from .planning.scenarios import blocked_problem, scenario_data

REQUIRED = {
    "status",
    "feasible",
    "algorithm",
    "seed",
    "runtime_s",
    "cost",
    "nodes_local",
    "path_local",
    "min_agl_m",
    "max_agl_m",
    "min_threat_clearance_m",
    "history",
}


@pytest.fixture(scope="module")
def result() -> PlanResult:
    return plan(blocked_problem(), PlanOptions(particles=30, iterations=12, nodes=4, seed=5))


def test_report_fields(result: PlanResult) -> None:
    scenario = parse_scenario(scenario_data(name="ridge"))
    report = json.loads(json.dumps(build_report(result, scenario), allow_nan=False))
    assert set(report) >= REQUIRED
    assert report["scenario"] == "ridge"
    assert report["status"] == str(result.status) and report["feasible"] == result.feasible
    assert (report["algorithm"], report["seed"]) == ("ipso", 5)
    assert set(report["cost"]) == {
        "total",
        "length",
        "threat",
        "altitude",
        "smoothness",
        "violation",
        "optimiser_violation",
    }
    assert (report["cost"]["violation"] == 0.0) is report["feasible"]
    assert report["retried"] is result.retried
    assert [a["nodes"] for a in report["attempts"]] == [a.nodes for a in result.attempts]
    assert report["attempts"][-1]["retry_reason"] == ""
    assert report["cost"]["total"] == pytest.approx(result.cost.total if result.cost else 0.0)
    assert len(report["nodes_local"]) == 4 and all(len(p) == 3 for p in report["nodes_local"])
    assert len(report["path_local"]) == result.path_local.shape[0]
    np.testing.assert_allclose(report["path_local"], result.path_local, atol=1e-3)
    assert report["history"] == pytest.approx(result.history)
    assert (report["particles"], report["iterations"], report["nodes"]) == (30, 12, 4)
    assert report["parameters"]["w_max"] == 0.9


def test_no_threats_and_invalid_results_write_null() -> None:
    invalid = PlanResult.invalid(ScenarioError("goal.x_m", "outside", "invalid_goal"), "pso", 2)
    report = build_report(invalid)
    text = json.dumps(report, allow_nan=False)
    assert report["status"] == "invalid_goal" and report["cost"] is None
    assert report["min_agl_m"] is None and report["scenario"] is None
    assert report["reasons"] == ["goal.x_m: outside"]
    assert '"path_local": []' in text


def test_plot_of_several_results_including_an_invalid_one(result: PlanResult) -> None:
    import io

    from gcs_planner.plotting import plot_plan

    invalid = PlanResult.invalid(ScenarioError("start", "inside", "invalid_start"), "pso", 1)
    buffer = io.BytesIO()
    plot_plan(blocked_problem(), {"ipso": result, "pso": invalid}, buffer)
    assert buffer.getvalue()[:4] == b"\x89PNG" and len(buffer.getvalue()) > 10_000


def test_a_retry_is_in_the_report() -> None:
    from gcs_planner.planning.result import PlanAttempt

    base = plan(blocked_problem(), PlanOptions(particles=10, iterations=2, nodes=2, seed=1))
    attempts = [
        PlanAttempt(nodes=2, cost=735_679.0, feasible=False, violation_m=3.5, retry_reason="why"),
        PlanAttempt(nodes=4, cost=364_327.0, feasible=False, violation_m=1.0),
    ]
    report = build_report(dataclasses.replace(base, attempts=attempts))
    assert report["retried"] is True
    assert report["attempts"][0] == {
        "nodes": 2,
        "cost": 735_679.0,
        "feasible": False,
        "violation_m": 3.5,
        "retry_reason": "why",
    }
