"""Exact verification of a flown path: the straight legs between its points against the AGL
band (bilinear terrain), the terrain grid, the threats' collision zones and the climb limits.

Nothing is sampled: each leg's lowest and highest AGL and its clearance from every threat come
in closed form from `exact`, so a path passes only when every point of every leg does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.exact import agl_extremes, segment_threat_clearance
from gcs_planner.planning.polygon import outside_depth_m, polyline_outside_polygon
from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]
TOLERANCE_M = 1e-3  # float32 optimiser coordinates round at about a millimetre


@dataclass(frozen=True)
class PathCheck:
    """`min_threat_clearance_m` is the smallest horizontal distance to a threat's axis minus its
    collision radius (R + D), over the parts of the legs below the threat's top + D; +inf
    without threats. `violation_m` is the sum, over the checks that fail, of how far the worst
    point fails each (metres below the floor, above the ceiling, inside each collision zone,
    outside the grid, climbed or descended beyond the slope limit): 0 exactly when `feasible`
    (+inf for a malformed path)."""

    feasible: bool
    min_agl_m: float
    max_agl_m: float
    min_threat_clearance_m: float
    reasons: list[str] = field(default_factory=list)
    violation_m: float = 0.0


def _malformed(reason: str) -> PathCheck:
    nan = float("nan")
    return PathCheck(False, nan, nan, nan, [reason], violation_m=float("inf"))


class PathChecker:
    """Checks (M, 3) [x_m, y_m, alt_amsl_m] polylines exactly, leg by leg. `max_step_m` is the
    sample spacing the planner densifies its smoothed paths to (half a cell)."""

    def __init__(self, problem: PlanningProblem) -> None:
        self.problem = problem
        terrain = problem.terrain
        self.max_step_m = 0.5 * min(terrain.cell_x_m, terrain.cell_y_m)

    def check(self, points_local: FloatArray) -> PathCheck:
        points = np.asarray(points_local, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
            return _malformed("path needs at least 2 points (M, 3)")
        if not np.isfinite(points).all():
            return _malformed("path has non-finite coordinates")
        a, b = points[:-1], points[1:]
        reasons: list[str] = []
        violation_m = self._outside_grid(points, reasons)
        violation_m += self._outside_boundary(points, reasons)
        low_m, high_m, band_violation_m = self._agl_band(a, b, reasons)
        clearance_m, threat_violation_m = self._threat_clearance(a, b, reasons)
        climb_violation_m = self._slopes(a, b, reasons)
        violation_m += band_violation_m + threat_violation_m + climb_violation_m
        return PathCheck(
            feasible=not reasons,
            min_agl_m=low_m,
            max_agl_m=high_m,
            min_threat_clearance_m=clearance_m,
            reasons=reasons,
            violation_m=violation_m if reasons else 0.0,
        )

    def _outside_grid(self, points: FloatArray, reasons: list[str]) -> float:
        """Legs are straight, so the vertices inside the grid keep the whole path inside."""
        terrain = self.problem.terrain
        x, y = points[:, 0], points[:, 1]
        beyond = np.maximum.reduce(
            [-x, x - terrain.width_m, -y, y - terrain.height_m, np.zeros_like(x)]
        )
        worst = int(np.argmax(beyond))
        if beyond[worst] <= TOLERANCE_M:
            return 0.0
        reasons.append(f"leaves the terrain grid at ({x[worst]:.1f}, {y[worst]:.1f}) m")
        return float(beyond[worst])

    def _outside_boundary(self, points: FloatArray, reasons: list[str]) -> float:
        """The scenario's boundary polygon, exact for straight legs (`polygon`)."""
        boundary = self.problem.boundary_m
        if boundary is None:
            return 0.0
        why = polyline_outside_polygon(points, boundary)
        if why is None:
            return 0.0
        reasons.append(f"leaves the boundary: {why}")
        return max(outside_depth_m(points, boundary), TOLERANCE_M)

    def _agl_band(
        self, a: FloatArray, b: FloatArray, reasons: list[str]
    ) -> tuple[float, float, float]:
        """(lowest AGL, highest AGL, violation in m) of the legs a[s]-b[s]."""
        problem = self.problem
        extremes = agl_extremes(problem.terrain, a, b)
        low_leg = int(np.argmin(extremes.min_agl_m))
        high_leg = int(np.argmax(extremes.max_agl_m))
        low_m = float(extremes.min_agl_m[low_leg])
        high_m = float(extremes.max_agl_m[high_leg])
        violation_m = 0.0
        if low_m < problem.min_agl_m - TOLERANCE_M:
            x, y = _at(a[low_leg], b[low_leg], float(extremes.t_min[low_leg]))
            reasons.append(
                f"{low_m:.2f} m AGL at ({x:.1f}, {y:.1f}) m is below min_agl_m "
                f"{problem.min_agl_m:g}"
            )
            violation_m += problem.min_agl_m - low_m
        if high_m > problem.max_agl_m + TOLERANCE_M:
            x, y = _at(a[high_leg], b[high_leg], float(extremes.t_max[high_leg]))
            reasons.append(
                f"{high_m:.2f} m AGL at ({x:.1f}, {y:.1f}) m is above max_agl_m "
                f"{problem.max_agl_m:g}"
            )
            violation_m += high_m - problem.max_agl_m
        return low_m, high_m, violation_m

    def _threat_clearance(
        self, a: FloatArray, b: FloatArray, reasons: list[str]
    ) -> tuple[float, float]:
        """(smallest clearance, violation in m: the summed depth inside each zone entered)."""
        problem = self.problem
        if problem.n_threats == 0:
            return float("inf"), 0.0
        # A leg that ends within the rounding tolerance of top + D still overflies the threat.
        clearance = segment_threat_clearance(
            a,
            b,
            problem.threat_x_m,
            problem.threat_y_m,
            problem.collision_radius_m,
            problem.clear_above_m - TOLERANCE_M,
        )  # (S, K)
        per_threat = clearance.min(axis=0)
        violation_m = 0.0
        for k in np.flatnonzero(per_threat < -TOLERANCE_M):
            reasons.append(f"enters the collision zone of threats[{k}] by {-per_threat[k]:.1f} m")
            violation_m += float(-per_threat[k])
        return float(per_threat.min()), violation_m

    def _slopes(self, a: FloatArray, b: FloatArray, reasons: list[str]) -> float:
        """Violation (m) of the steepest leg beyond `max_climb_deg` / `max_descent_deg`: how
        much higher (lower) it ends than the steepest allowed leg of its length would."""
        problem = self.problem
        horizontal_m = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
        rise_m = b[:, 2] - a[:, 2]
        violation_m = 0.0
        for limit_deg, sign, word in (
            (problem.max_climb_deg, 1.0, "climbs"),
            (problem.max_descent_deg, -1.0, "descends"),
        ):
            if limit_deg is None:
                continue
            excess_m = sign * rise_m - math.tan(math.radians(limit_deg)) * horizontal_m
            worst = int(np.argmax(excess_m))
            if excess_m[worst] > TOLERANCE_M:
                angle_deg = math.degrees(math.atan2(abs(rise_m[worst]), horizontal_m[worst]))
                x, y = a[worst, 0], a[worst, 1]
                reasons.append(
                    f"{word} at {angle_deg:.1f} deg from ({x:.1f}, {y:.1f}) m, steeper than "
                    f"max_{'climb' if sign > 0 else 'descent'}_deg {limit_deg:g}"
                )
                violation_m += float(excess_m[worst])
        return violation_m


def _at(a: FloatArray, b: FloatArray, t: float) -> tuple[float, float]:
    point = a + t * (b - a)
    return float(point[0]), float(point[1])
