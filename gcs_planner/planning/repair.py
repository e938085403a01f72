"""Altitude repair of a dense path that misses the AGL band or an overflight by a little.

The optimiser checks terrain clearance at a few samples per segment against a conservative
block envelope; a segment that crosses a block corner between two samples can still dip a few
metres out of the band. It also rates a segment clear of a threat with a top when both of its
ends are at or above `top + D`, while the spline flown through the nodes can sag a few metres
below the nodes over the threat. Such small misses are repaired on the dense path itself: every
sample outside [ground + min_agl, ground + max_agl] is moved vertically just inside the band,
and both ends of every step that enters a threat's collision zone below `top + D` are lifted
just above it. The horizontal track is unchanged, and the result is verified again like any
other path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.geometry import point_segment_distance
from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]


def _overflight_floor(problem: PlanningProblem, path: FloatArray) -> FloatArray:
    """(M,) lowest altitude AMSL each sample needs to overfly the threats with a top whose
    collision zone a step next to it enters (-inf where none)."""
    floor = np.full(path.shape[0], -np.inf)
    topped = np.flatnonzero(np.isfinite(problem.clear_above_m))
    if topped.size == 0 or path.shape[0] < 2:
        return floor
    a, b = path[:-1, None, :], path[1:, None, :]
    distance = point_segment_distance(
        a[..., 0],
        a[..., 1],
        b[..., 0],
        b[..., 1],
        problem.threat_x_m[topped],
        problem.threat_y_m[topped],
    )  # (M-1, K')
    clear_above = problem.clear_above_m[topped]
    need = np.where(distance < problem.collision_radius_m[topped], clear_above, -np.inf)
    step_floor = need.max(axis=1)  # (M-1,)
    floor[:-1] = step_floor
    np.maximum(floor[1:], step_floor, out=floor[1:])
    return floor


def repair_altitude(
    problem: PlanningProblem, path: FloatArray, max_change_m: float
) -> tuple[FloatArray, float] | None:
    """(repaired (M, 3) path, largest vertical change in m), or None when some sample is more
    than `max_change_m` outside the band or under an overflight, or the band is too narrow
    to aim inside it."""
    x, y, z = path[:, 0], path[:, 1], path[:, 2]
    ground = problem.terrain.height_at(x, y)
    inset_m = min(0.5, 0.25 * (problem.max_agl_m - problem.min_agl_m))
    floor = ground + problem.min_agl_m
    ceiling = ground + problem.max_agl_m
    overflight = _overflight_floor(problem, path)
    floor_target = np.maximum(floor + inset_m, overflight + inset_m)
    outside = (z < floor) | (z > ceiling) | (z < overflight)
    if not outside.any():
        return path, 0.0
    if (floor_target > ceiling - inset_m)[outside].any():
        return None  # an overflight that the band does not leave room for
    target = np.clip(z, floor_target, ceiling - inset_m)
    change_m = float(np.abs(target - z)[outside].max())
    if change_m > max_change_m:
        return None
    repaired = path.copy()
    repaired[outside, 2] = target[outside]
    return repaired, change_m
