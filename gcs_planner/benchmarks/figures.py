"""Figures of the Table 2 experiment (PNG): convergence (Figure 2), top view of the best paths
(Figure 3) and a 3-D view of the best IPSO path (Figures 4-5). matplotlib's object API (no
pyplot state), Agg backend."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from gcs_planner.benchmarks.table2 import VariantSummary
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.visibility import DetourPath

_COLOURS = ("tab:red", "tab:orange", "tab:green", "tab:blue", "tab:purple", "tab:brown")


def convergence_figure(summaries: Sequence[VariantSummary], out: Path) -> Path:
    """Best fitness against iteration, mean over the runs of each variant (log scale); variants
    outside the paper's four are dashed."""
    fig = Figure(figsize=(7.0, 4.5))
    ax = fig.add_subplot()
    for colour, summary in zip(_COLOURS, summaries, strict=False):
        history = summary.mean_history()
        style = "-" if summary.variant.group == "paper" else "--"
        ax.plot(
            range(1, len(history) + 1),
            history,
            style,
            color=colour,
            label=summary.variant.name,
        )
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best fitness (mean over runs)")
    ax.set_title("Figure 2: best fitness over iterations")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def _terrain_image(ax: Axes, problem: PlanningProblem) -> None:
    terrain = problem.terrain
    extent = (
        -0.5 * terrain.cell_x_m,
        terrain.width_m + 0.5 * terrain.cell_x_m,
        -0.5 * terrain.cell_y_m,
        terrain.height_m + 0.5 * terrain.cell_y_m,
    )
    image = ax.imshow(terrain.elevation_m, cmap="terrain", origin="upper", extent=extent)
    ax.figure.colorbar(image, ax=ax, label="elevation m AMSL")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    for k in range(problem.n_threats):
        centre = (float(problem.threat_x_m[k]), float(problem.threat_y_m[k]))
        for radius, style in (
            (problem.collision_radius_m[k], "-"),
            (problem.danger_radius_m[k], ":"),
        ):
            ax.add_patch(Circle(centre, float(radius), fill=False, color="black", linestyle=style))


def top_view_figure(
    problem: PlanningProblem,
    summaries: Sequence[VariantSummary],
    out: Path,
    bound: DetourPath | None = None,
) -> Path:
    """Top view of each variant's best path over the terrain with the threats (Figure 3)."""
    fig = Figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot()
    _terrain_image(ax, problem)
    for colour, summary in zip(_COLOURS, summaries, strict=False):
        path = summary.best_result.path_local
        if path.shape[0] >= 2:
            state = "feasible" if summary.best_result.feasible else "infeasible"
            label = f"{summary.variant.name} ({state})"
            ax.plot(path[:, 0], path[:, 1], color=colour, linewidth=1.6, label=label)
    if bound is not None and not math.isinf(bound.length_m):
        ax.plot(
            bound.polyline_m[:, 0],
            bound.polyline_m[:, 1],
            "k--",
            linewidth=1.0,
            label=f"visibility bound {bound.length_m:.0f} m",
        )
    ax.plot(*problem.start_m[:2], "k^", markersize=8)
    ax.plot(*problem.goal_m[:2], "k*", markersize=10)
    ax.set_xlabel("x east m")
    ax.set_ylabel("y north m")
    ax.set_aspect("equal")
    ax.set_title("Figure 3: top view of the best paths")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out


def view_3d_figure(problem: PlanningProblem, summary: VariantSummary, out: Path) -> Path:
    """3-D view of the variant's best path over the terrain surface (Figures 4-5)."""
    terrain = problem.terrain
    path = summary.best_result.path_local
    # the terrain around the path (its bounding box + 20 %), at most ~120 x 120 facets
    xy = path[:, :2] if path.shape[0] >= 2 else np.vstack([problem.start_m[:2], problem.goal_m[:2]])
    pad = 0.2 * np.ptp(xy, axis=0) + 2.0 * np.array([terrain.cell_x_m, terrain.cell_y_m])
    c0, c1 = (xy[:, 0].min() - pad[0], xy[:, 0].max() + pad[0]) / np.array(terrain.cell_x_m)
    r_lo = (xy[:, 1].min() - pad[1]) / terrain.cell_y_m
    r_hi = (xy[:, 1].max() + pad[1]) / terrain.cell_y_m
    cols = np.arange(max(0, int(c0)), min(terrain.cols, int(c1) + 2))
    south = np.arange(max(0, int(r_lo)), min(terrain.rows, int(r_hi) + 2))
    cols = cols[:: max(1, len(cols) // 120)]
    south = south[:: max(1, len(south) // 120)]
    grid = terrain.elevation_m[np.ix_(terrain.rows - 1 - south, cols)]
    x, y = np.meshgrid(cols * terrain.cell_x_m, south * terrain.cell_y_m)
    fig = Figure(figsize=(8.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(x, y, grid, cmap="terrain", alpha=0.45, linewidth=0)
    if path.shape[0] >= 2:
        ax.plot(
            path[:, 0],
            path[:, 1],
            path[:, 2],
            color="red",
            linewidth=2.5,
            zorder=10,
            label=f"{summary.variant.name}: {summary.best_result.path_length_m:.0f} m",
        )
    top, bottom = float(grid.max() + problem.max_agl_m), float(grid.min())
    theta = np.linspace(0.0, 2 * math.pi, 48)
    for k in range(problem.n_threats):
        r = float(problem.collision_radius_m[k])
        cx, cy = float(problem.threat_x_m[k]), float(problem.threat_y_m[k])
        ring_x, ring_y = cx + r * np.cos(theta), cy + r * np.sin(theta)
        height = min(top, float(problem.threat_top_m[k]))
        if not (x.min() - r <= cx <= x.max() + r and y.min() - r <= cy <= y.max() + r):
            continue
        for z in (bottom, height):
            ax.plot(ring_x, ring_y, np.full_like(theta, z), color="black", linewidth=0.6)
        for i in range(0, theta.size, 12):
            ax.plot(
                [ring_x[i]] * 2,
                [ring_y[i]] * 2,
                [bottom, height],
                color="black",
                linewidth=0.4,
            )
    ax.set_xlabel("x east m")
    ax.set_ylabel("y north m")
    ax.set_zlabel("alt m AMSL")
    ax.set_title(f"3-D view of the best path: {summary.variant.name}")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    return out
