"""Figures of plans: a top view over the terrain with the threats, and a 3-D view (Agg).

Legible on any terrain colour: paths are drawn with a white halo, in colours the `terrain`
colour map does not use. Threats show what they are: an unbounded one (no top) is a solid red
collision disc, one with a top is hatched orange and labelled with its top altitude; the dashed
ring is the danger zone. The 3-D view draws the collision cylinders (up to their top, or
through the whole view for unbounded ones) and keeps the paths in front of the surface.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, BinaryIO

import matplotlib

matplotlib.use("Agg")

import matplotlib.patheffects as patheffects
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch

from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.result import PlanResult

_MAX_SURFACE_CELLS = 120  # per side of the 3-D surface (the grid is subsampled)
PATH_COLOURS = ("black", "#e6007e", "#ff7f0e", "#6a3d9a")  # not in the terrain colour map
UNBOUNDED_COLOUR = "#d62728"
TOPPED_COLOUR = "#ff9f1c"
_HALO = [patheffects.withStroke(linewidth=4.5, foreground="white")]
_CYLINDER_SIDES = 36


def _colour(index: int) -> str:
    return PATH_COLOURS[index % len(PATH_COLOURS)]


def _has_top(problem: PlanningProblem, k: int) -> bool:
    return bool(np.isfinite(problem.threat_top_m[k]))


def _threat_legend(problem: PlanningProblem) -> list[Any]:
    handles: list[Any] = []
    tops = [_has_top(problem, k) for k in range(problem.n_threats)]
    if not all(tops):
        handles.append(Patch(fc=UNBOUNDED_COLOUR, ec="darkred", alpha=0.7, label="threat (no top)"))
    if any(tops):
        handles.append(
            Patch(fc=TOPPED_COLOUR, ec="saddlebrown", hatch="///", label="threat with a top")
        )
    if problem.n_threats:
        handles.append(Line2D([], [], ls="--", color="darkred", label="danger zone"))
    return handles


def _draw_threats(axes: Axes, problem: PlanningProblem) -> None:
    for k in range(problem.n_threats):
        centre = (float(problem.threat_x_m[k]), float(problem.threat_y_m[k]))
        axes.add_patch(
            Circle(centre, float(problem.danger_radius_m[k]), fill=False, ls="--", ec="darkred")
        )
        if _has_top(problem, k):
            radius = float(problem.collision_radius_m[k])
            axes.add_patch(Circle(centre, radius, fc=TOPPED_COLOUR, ec="none", alpha=0.8))
            axes.add_patch(
                Circle(centre, radius, fill=False, ec="saddlebrown", hatch="///", lw=1.2)
            )
            edge = (centre[0] + 0.7 * radius, centre[1] + 0.7 * radius)
            axes.annotate(
                f"top {problem.threat_top_m[k]:.0f} m", edge, xytext=(3, 3),
                textcoords="offset points", fontsize=7, weight="bold", color="saddlebrown",
                path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")],
            )  # fmt: skip
        else:
            radius = float(problem.collision_radius_m[k])
            axes.add_patch(Circle(centre, radius, fc=UNBOUNDED_COLOUR, ec="darkred", alpha=0.7))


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
    _draw_threats(axes, problem)
    handles: list[Any] = []
    for index, (name, result) in enumerate(results.items()):
        colour = _colour(index)
        if result.path_local.shape[0] >= 2:
            state = "feasible" if result.feasible else str(result.status)
            (line,) = axes.plot(
                result.path_local[:, 0], result.path_local[:, 1], lw=2.0, color=colour,
                path_effects=_HALO, label=f"{name} path ({state})", zorder=5,
            )  # fmt: skip
            handles.append(line)
        if result.nodes_local.shape[0]:
            (nodes,) = axes.plot(
                result.nodes_local[:, 0], result.nodes_local[:, 1], "o", ms=4.5, color="white",
                mec=colour, mew=1.2, label=f"{name} waypoints ({result.nodes_local.shape[0]})",
                zorder=6,
            )  # fmt: skip
            handles.append(nodes)
    (start,) = axes.plot(
        *problem.start_m[:2], "o", color="lime", mec="black", ms=9, label="start", zorder=7
    )
    (goal,) = axes.plot(
        *problem.goal_m[:2], "*", color="gold", mec="black", ms=15, label="goal", zorder=7
    )
    axes.set_xlim(extent[0], extent[1])
    axes.set_ylim(extent[2], extent[3])
    axes.set_xlabel("x east (m)")
    axes.set_ylabel("y north (m)")
    axes.set_title(f"{problem.name}: top view")
    axes.legend(
        handles=[*handles, start, goal, *_threat_legend(problem)],
        loc="best",
        fontsize=7,
        framealpha=0.9,
    )


def _cylinder(
    axes: Any, x_m: float, y_m: float, radius_m: float, bottom_m: float, top_m: float, colour: str
) -> None:
    theta = np.linspace(0.0, 2.0 * np.pi, _CYLINDER_SIDES)
    heights = np.array([bottom_m, top_m])
    grid_theta, grid_z = np.meshgrid(theta, heights)
    axes.plot_surface(
        x_m + radius_m * np.cos(grid_theta), y_m + radius_m * np.sin(grid_theta), grid_z,
        color=colour, alpha=0.35, linewidth=0, shade=False, zorder=3,
    )  # fmt: skip
    rim = (x_m + radius_m * np.cos(theta), y_m + radius_m * np.sin(theta))
    axes.plot(*rim, np.full_like(theta, top_m), color=colour, lw=1.0, zorder=3)


def _three_d_view(
    figure: Figure, problem: PlanningProblem, results: Mapping[str, PlanResult]
) -> None:
    terrain = problem.terrain
    axes: Any = figure.add_subplot(1, 2, 2, projection="3d", computed_zorder=False)
    step_r = max(1, terrain.rows // _MAX_SURFACE_CELLS)
    step_c = max(1, terrain.cols // _MAX_SURFACE_CELLS)
    rows = np.arange(0, terrain.rows, step_r)
    cols = np.arange(0, terrain.cols, step_c)
    grid_x, grid_y = np.meshgrid(
        cols * terrain.cell_x_m, (terrain.rows - 1 - rows) * terrain.cell_y_m
    )
    surface = terrain.elevation_m[np.ix_(rows, cols)]
    axes.plot_surface(grid_x, grid_y, surface, cmap="terrain", alpha=0.45, linewidth=0, zorder=1)
    paths = [r.path_local[:, 2] for r in results.values() if r.path_local.shape[0] >= 2]
    ceiling_m = max([float(np.max(surface)), *(float(np.max(z)) for z in paths)]) + 50.0
    floor_m = float(np.min(surface))
    for k in range(problem.n_threats):
        top_m = float(problem.threat_top_m[k]) if _has_top(problem, k) else ceiling_m
        colour = TOPPED_COLOUR if _has_top(problem, k) else UNBOUNDED_COLOUR
        _cylinder(
            axes, float(problem.threat_x_m[k]), float(problem.threat_y_m[k]),
            float(problem.collision_radius_m[k]), floor_m, min(top_m, ceiling_m), colour,
        )  # fmt: skip
    lines: list[Any] = []
    for index, (name, result) in enumerate(results.items()):
        path = result.path_local
        if path.shape[0] >= 2:
            lines += axes.plot(
                path[:, 0], path[:, 1], path[:, 2], lw=2.4, color=_colour(index),
                path_effects=_HALO, label=f"{name} path", zorder=10,
            )  # fmt: skip
    axes.scatter(*problem.start_m, color="lime", edgecolor="black", s=40, zorder=11)
    axes.scatter(*problem.goal_m, color="gold", edgecolor="black", marker="*", s=120, zorder=11)
    axes.set_zlim(floor_m, ceiling_m)
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("alt (m AMSL)")
    axes.set_title("3-D view")
    handles = [*lines, *_threat_legend(problem)]
    if handles:
        axes.legend(handles=handles, loc="upper left", fontsize=7)


def plan_figure(problem: PlanningProblem, results: Mapping[str, PlanResult]) -> Figure:
    """The figure of every result's dense path: top view with threats (axes 0), 3-D (axes 2;
    axes 1 is the colour bar). The caller closes it (`plt.close`)."""
    figure = plt.figure(figsize=(14, 6.5))
    try:
        _top_view(figure, problem, results)
        _three_d_view(figure, problem, results)
        figure.tight_layout()
    except BaseException:
        plt.close(figure)
        raise
    return figure


def plot_plan(
    problem: PlanningProblem, results: Mapping[str, PlanResult], out: Path | BinaryIO
) -> None:
    """Draw every result's dense path (top view with threats, and 3-D) into a PNG at `out`."""
    figure = plan_figure(problem, results)
    try:
        figure.savefig(out, format="png", dpi=110)
    finally:
        plt.close(figure)
