"""Altitude repair of a dense path that leaves the AGL band by a little.

The optimiser checks terrain clearance at a few samples per segment against a conservative
block envelope; a segment that crosses a block corner between two samples can still dip a few
metres out of the band. Such small misses are repaired on the dense path itself: every sample
outside [ground + min_agl, ground + max_agl] is moved vertically just inside the band. The
horizontal track is unchanged, and the result is verified again like any other path.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.problem import PlanningProblem

FloatArray = NDArray[np.float64]


def repair_altitude(
    problem: PlanningProblem, path: FloatArray, max_change_m: float
) -> tuple[FloatArray, float] | None:
    """(repaired (M, 3) path, largest vertical change in m), or None when some sample is more
    than `max_change_m` outside the band (or the band is too narrow to aim inside it)."""
    x, y, z = path[:, 0], path[:, 1], path[:, 2]
    ground = problem.terrain.height_at(x, y)
    floor = ground + problem.min_agl_m
    ceiling = ground + problem.max_agl_m
    outside = (z < floor) | (z > ceiling)
    if not outside.any():
        return path, 0.0
    inset_m = min(0.5, 0.25 * (problem.max_agl_m - problem.min_agl_m))
    target = np.clip(z, floor + inset_m, ceiling - inset_m)
    change_m = float(np.abs(target - z)[outside].max())
    if change_m > max_change_m:
        return None
    repaired = path.copy()
    repaired[outside, 2] = target[outside]
    return repaired, change_m
