"""`gcs-planner bench table2` at tiny budgets: the table, the rows, the figures, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs_planner.benchmarks.experiment import (
    FIGURE2,
    FIGURE2_ABLATION,
    FIGURE3,
    FIGURE_3D,
    FIGURE_PRODUCT_3D,
    RUNS_JSON,
    TABLE,
    run_table2,
)
from gcs_planner.benchmarks.scenarios import default_scenario_data, load_bench_scenario
from gcs_planner.benchmarks.table2 import (
    COLUMNS,
    PAPER_VARIANTS,
    VARIANTS,
    iterations_to_within,
    run_variant,
)
from gcs_planner.benchmarks.terrain_suite import terrain_suite
from gcs_planner.cli.main import main
from gcs_planner.planning.errors import ScenarioError
from gcs_planner.planning.feasibility import PathChecker
from gcs_planner.planning.problem import PlanningProblem
from gcs_planner.planning.route_legs import legs_violation_m
from gcs_planner.planning.scenario import parse_scenario
from gcs_planner.planning.seeding import problem_bound
from gcs_planner.terrain_io import load_terrain

REPO = Path(__file__).resolve().parents[2]
CHRISTMAS = REPO / "bench" / "scenarios" / "christmas.json"
SHARED_DEM = REPO / ".." / "shared" / "testdata" / "terrain" / "ChrismasTerrain.tif"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _scenario(tmp_path: Path, **changes: Any) -> Path:
    data: dict[str, Any] = {
        "version": 1,
        "name": "tiny-bench",
        "origin": {"lat_deg": 0.0, "lon_deg": 0.0},
        "terrain": {"synthetic": {"rows": 41, "cols": 41, "cell_size_m": 50.0, "seed": 1}},
        "start": {"x_m": 200.0, "y_m": 1000.0, "agl_m": 150.0},
        "goal": {"x_m": 1800.0, "y_m": 1000.0, "agl_m": 150.0},
        "threats": [{"x_m": 1000.0, "y_m": 1000.0, "radius_m": 250.0, "top_m": None}],
        "uav": {"diameter_m": 5.0, "danger_margin_m": 30.0, "min_agl_m": 50.0, "max_agl_m": 600.0},
    }
    data.update(changes)
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_iterations_to_within_one_percent() -> None:
    assert iterations_to_within([200.0, 150.0, 101.0, 100.5, 100.0]) == 3
    assert iterations_to_within([100.0, 100.0]) == 1
    assert iterations_to_within([]) == 0


def test_variants_are_the_paper_ablation_and_product_rows() -> None:
    assert [v.algorithm for v in PAPER_VARIANTS] == ["pso", "ldwpso", "cpso", "ipso"]
    assert all(v.paper_faithful for v in VARIANTS if v.group != "product")
    ablated = {key for v in VARIANTS if v.group == "ablation" for key in v.swarm}
    assert ablated == {"chaos_init", "adaptive", "mutation"}
    product = [v for v in VARIANTS if v.group == "product"]
    assert [v.paper_faithful for v in product] == [False, False]
    assert product[0].options(10, 5, 4, 0).uses_seeding()
    assert not product[1].options(10, 5, 4, 0).uses_seeding()
    assert not PAPER_VARIANTS[-1].options(10, 5, 4, 0).uses_seeding()


def test_run_variant_is_seeded_and_summarised(tmp_path: Path) -> None:
    bench = load_bench_scenario(_scenario(tmp_path))
    bound = problem_bound(bench.problem).length_m
    a = run_variant(bench.problem, PAPER_VARIANTS[0], 2, (12, 4, 4), bound, seed0=5)
    b = run_variant(bench.problem, PAPER_VARIANTS[0], 2, (12, 4, 4), bound, seed0=5)
    assert [r.seed for r in a.runs] == [5, 6]
    assert [r.fitness for r in a.runs] == [r.fitness for r in b.runs]
    assert a.best_fitness == min(r.fitness for r in a.runs) <= a.mean_fitness
    assert len(a.mean_history()) == 4
    ratios = [r.length_m / bound for r in a.runs if r.feasible]
    assert math.isnan(a.median_bound_ratio) if not ratios else a.median_bound_ratio >= 1.0


def test_table2_writes_table_and_figures(tmp_path: Path) -> None:
    bench = load_bench_scenario(_scenario(tmp_path))
    report = run_table2(bench, tmp_path / "out", runs=2, budget=(12, 4, 4))
    header = "| " + " | ".join(COLUMNS) + " |"
    assert report.markdown.count(header) == 3  # paper, ablation, product tables
    for variant in VARIANTS:
        assert f"| {variant.name} |" in report.markdown
    for name in (
        TABLE,
        RUNS_JSON,
        FIGURE2,
        FIGURE2_ABLATION,
        FIGURE3,
        FIGURE_3D,
        FIGURE_PRODUCT_3D,
    ):
        assert (tmp_path / "out" / name).is_file()
    for name in (FIGURE2, FIGURE2_ABLATION, FIGURE3, FIGURE_3D, FIGURE_PRODUCT_3D):
        assert (tmp_path / "out" / name).read_bytes()[:8] == PNG_MAGIC
    assert report.bound_m > 1600.0  # the threat sits on the straight line
    records = json.loads((tmp_path / "out" / RUNS_JSON).read_text(encoding="utf-8"))
    assert [v["name"] for v in records["variants"]] == [v.name for v in VARIANTS]
    assert all(len(v["runs"]) == 2 for v in records["variants"])
    product = report.summaries[-2]
    assert product.variant.name == "ipso (product default)"
    assert all(r.feasible for r in product.runs)


def test_cli_table2_without_ablation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    argv = ["bench", "table2", "--runs", "1", "--particles", "10", "--iterations", "3"]
    argv += ["--nodes", "3", "--scenario", str(_scenario(tmp_path)), "--out", str(out)]
    assert main([*argv, "--no-ablation", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "| pso |" in text and "without Cauchy" not in text
    assert "| ipso (product default) |" in text
    assert (out / TABLE).read_text(encoding="utf-8").strip() in text


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--runs", "0"], "--runs"),
        (["--particles", "-3"], "--particles"),
        (["--scenario", "/no/such/file.json"], "--scenario"),
    ],
)
def test_cli_bad_numbers_and_files_exit_2(
    extra: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "table2", *extra]) == 2
    assert needle in capsys.readouterr().err


def test_cli_invalid_scenario_names_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _scenario(tmp_path, start={"x_m": 1000.0, "y_m": 1000.0, "agl_m": 150.0})
    assert main(["bench", "table2", "--scenario", str(bad), "--runs", "1"]) == 2
    err = capsys.readouterr().err
    assert "start" in err and "Traceback" not in err


def test_builtin_default_scenario_is_valid_and_blocked() -> None:
    bench = load_bench_scenario(None)
    assert bench.source == "builtin:jacksboro"
    assert bench.problem.n_threats == len(default_scenario_data()["threats"])
    straight = math.dist(bench.problem.start_m[:2], bench.problem.goal_m[:2])
    assert problem_bound(bench.problem).length_m > straight


def test_bench_christmas_scenario_loads_from_shared() -> None:
    if not SHARED_DEM.is_file():
        pytest.skip("../shared/testdata is not available")
    bench = load_bench_scenario(CHRISTMAS)
    assert (bench.terrain.rows, bench.terrain.cols) == (879, 1045)
    assert bench.problem.n_threats == 6
    straight = math.dist(bench.problem.start_m[:2], bench.problem.goal_m[:2])
    assert problem_bound(bench.problem).length_m > straight


def test_missing_scenario_file_is_a_scenario_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="scenario"):
        load_bench_scenario(tmp_path / "absent.json")


def _suite_problem(data: dict[str, Any]) -> PlanningProblem:
    scenario = parse_scenario(json.loads(json.dumps(data)))  # what a scenario file would hold
    return PlanningProblem.from_scenario(scenario, load_terrain(scenario.terrain, None))


def test_terrain_suite_covers_the_issue_and_every_reference_flies() -> None:
    suite = terrain_suite(0)
    names = [item.name for item in suite]
    assert len(set(names)) == len(names)
    assert {item.kind for item in suite} == {
        "canyon",
        "plateau",
        "lattice",
        "kinks",
        "map-edge",
        "rolling",
        "tiny",
    }
    for item in suite:
        problem = _suite_problem(item.data)
        bound = problem_bound(problem).length_m
        if item.reference_m is None:  # the closed wall: no path inside the map
            assert item.name == "threat-wall-closed" and math.isinf(bound)
            continue
        reference = item.reference_m
        assert np.allclose(reference[0], problem.start_m) and np.allclose(
            reference[-1], problem.goal_m
        )
        assert legs_violation_m(problem, reference).max() == 0.0, item.name
        assert PathChecker(problem).check(reference).feasible, item.name
        horizontal = float(np.hypot(*np.diff(reference[:, :2], axis=0).T).sum())
        assert horizontal >= bound * (1.0 - 1e-9), item.name


def test_terrain_suite_blocks_the_straight_line_where_terrain_is_the_obstacle() -> None:
    for item in terrain_suite(3):
        problem = _suite_problem(item.data)
        straight = np.vstack([problem.start_m, problem.goal_m])
        flies = legs_violation_m(problem, straight).max() == 0.0
        assert flies == (item.kind == "tiny"), item.name


def test_terrain_suite_is_drawn_from_its_seed() -> None:
    first, again, other = terrain_suite(1), terrain_suite(1), terrain_suite(2)
    assert [a.data == b.data for a, b in zip(first, again, strict=True)] == [True] * len(first)
    assert any(a.data != b.data for a, b in zip(first, other, strict=True))
