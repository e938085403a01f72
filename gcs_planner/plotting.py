"""Figures of plans: a top view over the terrain with the threats, and a 3-D view (Agg)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import BinaryIO

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.result import PlanResult

_MAX_SURFACE_CELLS = 120  # per side of the 3-D surface (the grid is subsampled)


def _top_view(figure: Figure, problem: PlanningProblem, results: Mapping[str, PlanResult]) -> None:
    terrain = problem.terrain
    axes = figure.add_subplot(1, 2, 1)
    extent = (
        -terrain.cell_x_m / 2,
        terrain.width_m + terrain.cell_x_m / 2,
        -terrain.cell_y_m / 2,
        terrain.height_m + terrain.cell_y_m / 2,
    )
    image = axes.imshow(terrain.elevation_m, extent=extent, origin="upper", cmap="terrain")
    figure.colorbar(image, ax=axes, shrink=0.7, label="elevation (m AMSL)")
    for k in range(problem.n_threats):
        centre = (problem.threat_x_m[k], problem.threat_y_m[k])
        axes.add_patch(Circle(centre, problem.danger_radius_m[k], fill=False, ls="--", ec="red"))
        axes.add_patch(Circle(centre, problem.threat_radius_m[k], fc="red", alpha=0.35, ec="red"))
    for name, result in results.items():
        if result.path_local.shape[0] >= 2:
            state = "feasible" if result.feasible else str(result.status)
            axes.plot(
                result.path_local[:, 0], result.path_local[:, 1], lw=1.6, label=f"{name} ({state})"
            )
        if result.nodes_local.shape[0]:
            axes.plot(result.nodes_local[:, 0], result.nodes_local[:, 1], ".", ms=4, color="black")
    axes.plot(*problem.start_m[:2], "o", color="lime", mec="black", label="start")
    axes.plot(*problem.goal_m[:2], "*", color="gold", mec="black", ms=12, label="goal")
    axes.set_xlim(extent[0], extent[1])
    axes.set_ylim(extent[2], extent[3])
    axes.set_xlabel("x east (m)")
    axes.set_ylabel("y north (m)")
    axes.set_title(f"{problem.name}: top view")
    axes.legend(loc="best", fontsize=7)


def _three_d_view(
    figure: Figure, problem: PlanningProblem, results: Mapping[str, PlanResult]
) -> None:
    terrain = problem.terrain
    axes = figure.add_subplot(1, 2, 2, projection="3d")
    step_r = max(1, terrain.rows // _MAX_SURFACE_CELLS)
    step_c = max(1, terrain.cols // _MAX_SURFACE_CELLS)
    rows = np.arange(0, terrain.rows, step_r)
    cols = np.arange(0, terrain.cols, step_c)
    grid_x, grid_y = np.meshgrid(
        cols * terrain.cell_x_m, (terrain.rows - 1 - rows) * terrain.cell_y_m
    )
    surface = terrain.elevation_m[np.ix_(rows, cols)]
    axes.plot_surface(grid_x, grid_y, surface, cmap="terrain", alpha=0.45, linewidth=0, zorder=1)
    for name, result in results.items():
        path = result.path_local
        if path.shape[0] >= 2:
            axes.plot(path[:, 0], path[:, 1], path[:, 2], lw=2.8, label=name, zorder=10)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("alt (m AMSL)")
    axes.set_title("3-D view")
    if results:
        axes.legend(loc="upper left", fontsize=7)


def plot_plan(
    problem: PlanningProblem, results: Mapping[str, PlanResult], out: Path | BinaryIO
) -> None:
    """Draw every result's dense path (top view with threats, and 3-D) into a PNG at `out`."""
    figure = plt.figure(figsize=(14, 6.5))
    try:
        _top_view(figure, problem, results)
        _three_d_view(figure, problem, results)
        figure.tight_layout()
        figure.savefig(out, format="png", dpi=110)
    finally:
        plt.close(figure)
