"""Dense verification of a flown path: terrain clearance within the AGL band and threat zones."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.geometry import densify, point_segment_distance
from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]
_TOLERANCE_M = 1e-3  # float32 optimiser coordinates round at about a millimetre


@dataclass(frozen=True)
class PathCheck:
    """`min_threat_clearance_m` is the smallest horizontal distance to a threat's axis minus its
    collision radius (R + D), over the segments that are not above the threat; +inf without
    threats."""

    feasible: bool
    min_agl_m: float
    max_agl_m: float
    min_threat_clearance_m: float
    reasons: list[str] = field(default_factory=list)


class PathChecker:
    """Checks (M, 3) [x_m, y_m, alt_amsl_m] polylines, densified to half a cell per step."""

    def __init__(self, problem: PlanningProblem) -> None:
        self.problem = problem
        terrain = problem.terrain
        self.max_step_m = 0.5 * min(terrain.cell_x_m, terrain.cell_y_m)

    def check(self, points_local: FloatArray) -> PathCheck:
        problem = self.problem
        points = np.asarray(points_local, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
            return PathCheck(False, np.nan, np.nan, np.nan, ["path needs at least 2 points (M, 3)"])
        if not np.isfinite(points).all():
            return PathCheck(False, np.nan, np.nan, np.nan, ["path has non-finite coordinates"])
        dense = densify(points, self.max_step_m)
        x, y, z = dense[:, 0], dense[:, 1], dense[:, 2]
        reasons: list[str] = []
        terrain = problem.terrain
        outside = (x < -_TOLERANCE_M) | (x > terrain.width_m + _TOLERANCE_M)
        outside |= (y < -_TOLERANCE_M) | (y > terrain.height_m + _TOLERANCE_M)
        if outside.any():
            i = int(np.argmax(outside))
            reasons.append(f"leaves the terrain grid at ({x[i]:.1f}, {y[i]:.1f}) m")
        agl = z - terrain.height_at(x, y)
        low_i, high_i = int(np.argmin(agl)), int(np.argmax(agl))
        if agl[low_i] < problem.min_agl_m - _TOLERANCE_M:
            reasons.append(
                f"{agl[low_i]:.1f} m AGL at ({x[low_i]:.1f}, {y[low_i]:.1f}) m is below "
                f"min_agl_m {problem.min_agl_m:g}"
            )
        if agl[high_i] > problem.max_agl_m + _TOLERANCE_M:
            reasons.append(
                f"{agl[high_i]:.1f} m AGL at ({x[high_i]:.1f}, {y[high_i]:.1f}) m is above "
                f"max_agl_m {problem.max_agl_m:g}"
            )
        clearance = self._threat_clearance(dense, reasons)
        return PathCheck(
            feasible=not reasons,
            min_agl_m=float(agl[low_i]),
            max_agl_m=float(agl[high_i]),
            min_threat_clearance_m=clearance,
            reasons=reasons,
        )

    def _threat_clearance(self, dense: FloatArray, reasons: list[str]) -> float:
        problem = self.problem
        if problem.n_threats == 0:
            return float("inf")
        a, b = dense[:-1, None, :], dense[1:, None, :]
        distance = point_segment_distance(
            a[..., 0], a[..., 1], b[..., 0], b[..., 1], problem.threat_x_m, problem.threat_y_m
        )  # (M-1, K)
        above = np.minimum(a[..., 2], b[..., 2]) >= problem.clear_above_m - _TOLERANCE_M
        margin = np.where(above, np.inf, distance - problem.collision_radius_m)
        per_threat = margin.min(axis=0)
        for k in np.flatnonzero(per_threat < -_TOLERANCE_M):
            reasons.append(f"enters the collision zone of threats[{k}] by {-per_threat[k]:.1f} m")
        return float(per_threat.min())
