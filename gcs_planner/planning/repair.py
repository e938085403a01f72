"""Altitude repair of a dense path that misses the AGL band or an overflight by a little.

The optimiser checks terrain clearance at a few samples per segment against a conservative
block envelope; a segment that crosses a block corner between two samples can still dip a few
metres out of the band. It also rates a segment clear of a threat with a top when both of its
ends are at or above `top + D`, while the spline flown through the nodes can sag a few metres
below the nodes over the threat. Such small misses are repaired on the dense path itself: every
sample outside [ground + min_agl, ground + max_agl] is moved vertically just inside the band,
and both ends of every step that enters a threat's collision zone below `top + D` are lifted
just above it. Then a leg whose interior still leaves the band (bilinear terrain kinks at cell
edges between the samples; its exact extremes say by how much) has both its ends moved by that
much plus the inset. The horizontal track is unchanged, and the result is verified again like
any other path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.exact import agl_extremes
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
    inset_m = _inset_m(problem)
    floor = ground + problem.min_agl_m
    ceiling = ground + problem.max_agl_m
    overflight = _overflight_floor(problem, path)
    floor_target = np.maximum(floor + inset_m, overflight + inset_m)
    outside = (z < floor) | (z > ceiling) | (z < overflight)
    if outside.any():
        if (floor_target > ceiling - inset_m)[outside].any():
            return None  # an overflight that the band does not leave room for
        repaired = path.copy()
        repaired[outside, 2] = np.clip(z, floor_target, ceiling - inset_m)[outside]
    else:
        repaired = path
    shift_m = _leg_shift_m(problem, repaired, inset_m)
    if shift_m is None:
        return None
    if shift_m.any():
        repaired = repaired.copy()
        repaired[:, 2] += shift_m
    if repaired is path:
        return path, 0.0
    change_m = float(np.abs(repaired[:, 2] - z).max())
    if change_m > max_change_m:
        return None
    return repaired, change_m


def _inset_m(problem: PlanningProblem) -> float:
    """How far inside the band a repair aims."""
    return min(0.5, 0.25 * (problem.max_agl_m - problem.min_agl_m))


def _leg_shift_m(problem: PlanningProblem, path: FloatArray, inset_m: float) -> FloatArray | None:
    """(M,) vertical moves of the samples that bring back into the band the legs whose
    interior leaves it while both ends are inside (bilinear terrain kinks at cell edges between
    samples). Moving both ends of a leg by the same amount moves every point of it by that
    amount, so each sample takes the largest move of its two legs; None when a sample would
    have to move both up and down."""
    extremes = agl_extremes(problem.terrain, path[:-1], path[1:])
    lift = np.where(
        extremes.min_agl_m < problem.min_agl_m,
        problem.min_agl_m + inset_m - extremes.min_agl_m,
        0.0,
    )
    drop = np.where(
        extremes.max_agl_m > problem.max_agl_m,
        extremes.max_agl_m - (problem.max_agl_m - inset_m),
        0.0,
    )
    up = np.zeros(path.shape[0])  # sample i takes the larger move of legs i - 1 and i
    up[:-1] = lift
    np.maximum(up[1:], lift, out=up[1:])
    down = np.zeros(path.shape[0])
    down[:-1] = drop
    np.maximum(down[1:], drop, out=down[1:])
    if ((up > 0.0) & (down > 0.0)).any():
        return None
    shift: FloatArray = up - down
    return shift
