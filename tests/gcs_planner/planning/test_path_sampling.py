"""The verified path's sample count is bounded whatever the cell size and climb."""

from __future__ import annotations

import numpy as np

from gcs_planner.planning.planner import MAX_PATH_SAMPLES, PlanOptions, _sample_step_m, plan

from .scenarios import problem_from, scenario_data


def test_the_step_is_half_a_cell_unless_the_path_is_too_long_for_it() -> None:
    short = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    assert _sample_step_m(0.5, short) == 0.5
    climb = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 47_000.0]])
    assert _sample_step_m(0.005, climb) == 47_000.0 / MAX_PATH_SAMPLES


def test_a_long_climb_over_centimetre_cells_is_sampled_at_most_max_samples_times() -> None:
    # 1 cm cells, a 40 km wide AGL band: half-cell sampling would take about 8 M points.
    data = scenario_data(
        terrain={"grid_m": np.zeros((41, 41)).tolist(), "cell_size_m": 0.01},
        start={"x_m": 0.02, "y_m": 0.2, "agl_m": 10.0},
        goal={"x_m": 0.38, "y_m": 0.2, "agl_m": 40_000.0},
        uav={"diameter_m": 0.001, "danger_margin_m": 0.0, "min_agl_m": 5.0, "max_agl_m": 41_000.0},
    )
    result = plan(problem_from(data), PlanOptions(particles=20, iterations=5, nodes=4))
    # The spline is longer than its chords: allow twice the cap.
    assert result.path_local.shape[0] <= 2 * MAX_PATH_SAMPLES
    assert result.path_length_m >= 39_990.0
