"""The quality bound of a problem: the threats that are obstacles, and the shortest path.

`problem_bound` is the exact shortest horizontal path inside the map and outside every
collision disc (see `visibility`); no feasible path is shorter. Threats with a finite top
(`top_m` AMSL): the cost treats a segment entirely above `top + D` as clear, so such a threat is
a disc for the bound only if the UAV cannot be above it anywhere over the disc: `top + D >=
ceiling`, the ceiling being the highest terrain near the disc + `max_agl_m`
(`overfly_ceilings_amsl_m`). Dropping a threat only relaxes the problem, so the bound stays a
lower bound; so does ignoring the terrain.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.visibility import Bounds, DetourPath, Disc, shortest_path

FloatArray = NDArray[np.float64]


def collision_discs(
    threats: Sequence[tuple[float, float, float, float | None]],
    diameter_m: float,
    ceilings_amsl_m: Sequence[float] | None = None,
) -> list[Disc]:
    """Collision-zone discs of the threats `(x_m, y_m, radius_m, top_m)` that cannot be overflown.

    `ceilings_amsl_m[k]` is the highest altitude the UAV may fly over threat k's disc (highest
    terrain in it + max AGL). A threat with `top_m` None, or with `top_m + diameter_m >= ceiling`,
    is an obstacle; the others are dropped. Without ceilings every threat is an obstacle.
    """
    if diameter_m < 0:
        raise ValueError("diameter_m: must be >= 0")
    discs: list[Disc] = []
    for index, (x_m, y_m, radius_m, top_m) in enumerate(threats):
        if radius_m < 0:
            raise ValueError(f"threats[{index}].radius_m: must be >= 0")
        overflown = (
            top_m is not None
            and ceilings_amsl_m is not None
            and top_m + diameter_m < ceilings_amsl_m[index]
        )
        if not overflown:
            discs.append(Disc(float(x_m), float(y_m), float(radius_m) + float(diameter_m)))
    return discs


def overfly_ceilings_amsl_m(problem: PlanningProblem) -> list[float]:
    """Per threat: the highest altitude the AGL band allows anywhere over its collision disc.

    Grid cells within one cell diagonal of the disc count (a bilinear height never exceeds its
    cells), so the ceiling is never too low and the bound never too high.
    """
    terrain = problem.terrain
    grid = terrain.elevation_m
    xs = np.arange(terrain.cols) * terrain.cell_x_m
    ys = (terrain.rows - 1 - np.arange(terrain.rows)) * terrain.cell_y_m
    reach_m = math.hypot(terrain.cell_x_m, terrain.cell_y_m)
    ceilings: list[float] = []
    for x_m, y_m, radius_m in zip(
        problem.threat_x_m, problem.threat_y_m, problem.collision_radius_m, strict=True
    ):
        r = float(radius_m) + reach_m
        cols, rows = np.abs(xs - x_m) <= r, np.abs(ys - y_m) <= r
        if not cols.any() or not rows.any():
            ceilings.append(-math.inf)  # the disc is off the grid: never flown over
            continue
        inside = (xs[cols][None, :] - x_m) ** 2 + (ys[rows][:, None] - y_m) ** 2 <= r * r
        sub = grid[np.ix_(rows, cols)]
        top = float(sub[inside].max()) if inside.any() else float(sub.max())
        ceilings.append(top + problem.max_agl_m)
    return ceilings


def threat_tuples(problem: PlanningProblem) -> list[tuple[float, float, float, float | None]]:
    return [
        (float(x), float(y), float(r), None if math.isinf(top) else float(top))
        for x, y, r, top in zip(
            problem.threat_x_m,
            problem.threat_y_m,
            problem.threat_radius_m,
            problem.threat_top_m,
            strict=True,
        )
    ]


def problem_discs(problem: PlanningProblem) -> list[Disc]:
    """Collision discs (R_k + D) of the threats that the AGL band cannot overfly."""
    return collision_discs(
        threat_tuples(problem), problem.diameter_m, overfly_ceilings_amsl_m(problem)
    )


def map_bounds(problem: PlanningProblem) -> Bounds:
    """The terrain's rectangle in the local frame: (0, 0, width_m, height_m)."""
    return (0.0, 0.0, problem.terrain.width_m, problem.terrain.height_m)


def problem_bound(problem: PlanningProblem) -> DetourPath:
    """The shortest horizontal start-goal path inside the map and outside every collision disc
    (a lower bound; length inf when the discs wall the goal off inside the map)."""
    return shortest_path(
        problem.start_m[:2], problem.goal_m[:2], problem_discs(problem), map_bounds(problem)
    )
