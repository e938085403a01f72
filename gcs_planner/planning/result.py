"""The planner's result: status, cost terms, nodes, dense path, verification figures.

`PlannerStatus` is the planning core's verdict on one plan; the service's job status (queued,
running, ...) is a different vocabulary (`gcs_planner.api.models`) that only reuses the words
"feasible" and "infeasible" for a job that finished with such a plan."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.cost import CostBreakdown
from gcs_planner.planning.errors import ScenarioError

FloatArray = NDArray[np.float64]


class PlannerStatus(StrEnum):
    """FEASIBLE: the flown path passed the exact check. INFEASIBLE: the best path found fails
    it (the reasons say where). INVALID_*: the scenario was refused before planning."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    INVALID_SCENARIO = "invalid_scenario"


@dataclass(frozen=True)
class CostTerms:
    """The optimised node path's cost: total = sum w_k F_k (+ penalty when the optimiser saw a
    violation), and the violations.

    `violation` (m) is the exact check's figure for the verified flown path (`PathCheck.
    violation_m`): 0 exactly when the plan is feasible. `optimiser_violation` (m) is what the
    optimiser's sampled cost saw on the node path, which `total` was penalised with."""

    total: float
    length: float
    threat: float
    altitude: float
    smoothness: float
    violation: float
    optimiser_violation: float

    @classmethod
    def from_breakdown(
        cls, terms: CostBreakdown, verified_violation_m: float, index: int = 0
    ) -> CostTerms:
        return cls(
            total=float(terms.total[index]),
            length=float(terms.length[index]),
            threat=float(terms.threat[index]),
            altitude=float(terms.altitude[index]),
            smoothness=float(terms.smoothness[index]),
            violation=float(verified_violation_m),
            optimiser_violation=float(terms.violation[index]),
        )


@dataclass(frozen=True)
class PlanAttempt:
    """One optimiser run of a plan: its node count, the optimiser's best cost, whether its
    verified path was feasible, and why another run followed it ("" for the last run)."""

    nodes: int
    cost: float
    feasible: bool
    violation_m: float
    retry_reason: str = ""


@dataclass(eq=False)  # holds arrays: identity, not value, equality
class PlanResult:
    """`nodes_local` (n, 3) and `path_local` (M, 3) hold [x_m, y_m, alt_amsl_m]; `path_local`
    is the dense smoothed path that was verified. `min_threat_clearance_m` is +inf without
    threats; the AGL and clearance figures are NaN for invalid scenarios. `attempts` lists
    every optimiser run (more than one when the planner retried with more nodes); `nodes` is
    the kept run's node count."""

    status: PlannerStatus
    algorithm: str
    seed: int
    runtime_s: float
    cost: CostTerms | None
    nodes_local: FloatArray
    path_local: FloatArray
    min_agl_m: float
    max_agl_m: float
    min_threat_clearance_m: float
    history: list[float]
    reasons: list[str] = field(default_factory=list)
    altitude_repair_m: float = 0.0  # largest vertical move of the dense path into the band
    particles: int = 0
    iterations: int = 0
    nodes: int = 0
    seeded: bool = False
    evaluations: int = 0
    cost_eval_s: float = 0.0  # wall time inside the swarm's cost calls
    parameters: dict[str, Any] = field(default_factory=dict)
    attempts: list[PlanAttempt] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return self.status == PlannerStatus.FEASIBLE

    @property
    def retried(self) -> bool:
        return len(self.attempts) > 1

    @property
    def path_length_m(self) -> float:
        """3-D length of the dense path."""
        if self.path_local.shape[0] < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.path_local, axis=0), axis=1).sum())

    @classmethod
    def invalid(cls, error: ScenarioError, algorithm: str, seed: int) -> PlanResult:
        """A result for a scenario refused before planning (status from the error)."""
        return cls(
            status=PlannerStatus(error.status),
            algorithm=algorithm,
            seed=seed,
            runtime_s=0.0,
            cost=None,
            nodes_local=np.zeros((0, 3)),
            path_local=np.zeros((0, 3)),
            min_agl_m=float("nan"),
            max_agl_m=float("nan"),
            min_threat_clearance_m=float("nan"),
            history=[],
            reasons=[str(error)],
        )
