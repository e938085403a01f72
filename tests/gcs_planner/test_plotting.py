"""The plan figure: legible paths, threats that show whether they have a top, a full legend,
and the collision cylinders in the 3-D view."""

from __future__ import annotations

import io
from collections.abc import Iterator

import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

from gcs_planner.planning.planner import PlanOptions, PlanResult, plan
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.plotting import PATH_COLOURS, plan_figure, plot_plan

from .planning.scenarios import problem_from, scenario_data

THREATS = [
    {"x_m": 700.0, "y_m": 1000.0, "radius_m": 150.0, "top_m": None},
    {"x_m": 1300.0, "y_m": 900.0, "radius_m": 120.0, "top_m": 160.0},
]


@pytest.fixture(scope="module")
def planned() -> tuple[PlanningProblem, PlanResult]:
    problem = problem_from(scenario_data(threats=THREATS))
    return problem, plan(problem, PlanOptions(particles=30, iterations=10, nodes=4, seed=2))


@pytest.fixture
def figure(planned: tuple[PlanningProblem, PlanResult]) -> Iterator[Figure]:
    problem, result = planned
    figure = plan_figure(problem, {"ipso": result})
    yield figure
    plt.close(figure)


def test_the_legend_names_path_waypoints_endpoints_and_both_kinds_of_threat(
    figure: Figure,
) -> None:
    legend = figure.axes[0].get_legend()
    assert legend is not None
    labels = [text.get_text() for text in legend.get_texts()]
    assert labels[0].startswith("ipso path (") and labels[1] == "ipso waypoints (4)"
    assert {"start", "goal", "threat (no top)", "threat with a top", "danger zone"} <= set(labels)


def test_a_threat_with_a_top_looks_different_and_says_its_top(figure: Figure) -> None:
    top_view = figure.axes[0]
    discs = [p for p in top_view.patches if isinstance(p, Circle)]
    hatched = [p for p in discs if p.get_hatch()]
    assert len(hatched) == 1 and hatched[0].center == (1300.0, 900.0)
    assert "top 160 m" in [text.get_text() for text in top_view.texts]


def test_the_path_is_drawn_with_a_halo_in_a_colour_not_of_the_terrain(figure: Figure) -> None:
    line = figure.axes[0].get_lines()[0]
    assert line.get_color() == PATH_COLOURS[0]
    assert line.get_path_effects()  # the white outline that keeps it visible on any terrain


def test_the_3d_view_has_a_cylinder_per_threat(figure: Figure) -> None:
    three_d = figure.axes[-1]
    surfaces = [c for c in three_d.collections if isinstance(c, Poly3DCollection)]
    assert len(surfaces) == 1 + len(THREATS)  # the terrain, then the cylinders
    legend = three_d.get_legend()
    assert legend is not None and "threat with a top" in [t.get_text() for t in legend.get_texts()]


def test_plot_plan_writes_a_png(planned: tuple[PlanningProblem, PlanResult]) -> None:
    problem, result = planned
    out = io.BytesIO()
    plot_plan(problem, {"ipso": result}, out)
    assert out.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"
