"""`gcs-planner plan` and `gcs-planner schema`: exit codes, report, plot, messages."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from gcs_planner.cli.main import main
from gcs_planner.planning.defaults import demo_scenario, demo_scenario_data

from ..planning.scenarios import scenario_data

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
SMALL = ["--particles", "30", "--iterations", "10", "--nodes", "4"]


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data))
    return path


def _detour() -> dict[str, Any]:
    return scenario_data(threats=[{"x_m": 1000.0, "y_m": 1000.0, "radius_m": 200.0}])


def test_feasible_plan_exits_0_with_report_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report, plot = tmp_path / "out.json", tmp_path / "out.png"
    code = main(
        [
            "plan",
            str(_write(tmp_path, _detour())),
            *SMALL,
            "--seed",
            "3",
            "--report",
            str(report),
            "--plot",
            str(plot),
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.out
    assert "status     feasible" in out.out and "algorithm  ipso" in out.out
    assert out.err == ""  # no progress bar when stderr is not a terminal
    data = json.loads(report.read_text())
    assert data["status"] == "feasible" and data["feasible"] is True and data["seed"] == 3
    assert data["min_threat_clearance_m"] >= 0 and len(data["history"]) == 10
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_infeasible_plan_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    wall = [{"x_m": 1000.0, "y_m": float(y), "radius_m": 150.0} for y in range(0, 2001, 200)]
    data = scenario_data(
        threats=wall,
        start={"x_m": 100.0, "y_m": 1100.0, "agl_m": 50.0},
        goal={"x_m": 1900.0, "y_m": 1100.0, "agl_m": 50.0},
    )
    report = tmp_path / "r.json"
    code = main(["plan", str(_write(tmp_path, data)), *SMALL, "--report", str(report)])
    assert code == 1
    assert "status     infeasible" in capsys.readouterr().out
    assert json.loads(report.read_text())["feasible"] is False


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"start": {"x_m": 100.0, "y_m": 1000.0, "agl_m": 5.0}}, "start.agl_m"),
        ({"goal": {"x_m": 9000.0, "y_m": 1000.0, "agl_m": 50.0}}, "goal.x_m"),
        ({"version": 3}, "version"),
    ],
)
def test_bad_scenarios_exit_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: dict[str, Any], message: str
) -> None:
    code = main(["plan", str(_write(tmp_path, scenario_data(**change))), *SMALL])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err


def test_missing_file_and_bad_options_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", str(tmp_path / "absent.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    path = _write(tmp_path, _detour())
    for argv in (["--particles", "0"], ["--algorithm", "gwo"], ["--seed", "x"]):
        with pytest.raises(SystemExit) as exc:
            main(["plan", str(path), *argv])
        assert exc.value.code == 2


def test_unwritable_report_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, _detour())
    code = main(["plan", str(path), *SMALL, "--report", str(tmp_path / "no" / "dir" / "r.json")])
    assert code == 2 and "--report" in capsys.readouterr().err


def test_progress_bar_on_a_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main(["plan", str(_write(tmp_path, _detour())), *SMALL]) == 0
    err = capsys.readouterr().err
    assert "10/10" in err and "#" in err


def test_schema_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "Scenario" and "Threat" in schema["$defs"]


def test_example_file_is_the_demo_scenario() -> None:
    data = json.loads((EXAMPLES / "jacksboro.json").read_text())
    assert data == json.loads(json.dumps(demo_scenario_data()))
    assert demo_scenario().terrain.model_dump() == {"builtin": "jacksboro"}
    assert len(demo_scenario().threats) == 6


@pytest.mark.parametrize(
    "path", sorted(set(EXAMPLES.glob("*.json")) - set(EXAMPLES.glob("*.schema.json"))), ids=str
)
def test_every_example_is_a_valid_scenario(path: Path) -> None:
    from gcs_planner.planning.problem import PlanningProblem
    from gcs_planner.terrain_io import load_scenario_file

    scenario, terrain = load_scenario_file(path)
    problem = PlanningProblem.from_scenario(scenario, terrain)
    assert problem.n_threats == len(scenario.threats) > 0


def test_published_schema_file_is_current() -> None:
    from gcs_planner.planning.scenario import Scenario

    published = json.loads((EXAMPLES / "scenario.schema.json").read_text())
    assert published == json.loads(json.dumps(Scenario.model_json_schema()))


def test_summary_without_threats(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(_write(tmp_path, scenario_data())), *SMALL]) == 0
    assert "no threat in the way" in capsys.readouterr().out


def test_bad_mission_option_is_refused_before_planning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, _detour())
    report = tmp_path / "report.json"
    argv = ["plan", str(path), *SMALL, "--report", str(report), "--speed-m-s", "-3"]
    assert main(argv) == 2
    assert "--speed-m-s" in capsys.readouterr().err
    assert not report.exists()  # nothing was planned


@pytest.mark.parametrize(
    ("outputs", "message"),
    [
        (
            ["--plot", "/nonexistent/p.png"],
            "--plot /nonexistent/p.png: folder /nonexistent does not",
        ),
        (["--plot", "{tmp}/p.jpg"], "--plot {tmp}/p.jpg: writes .png files, found '.jpg'"),
        (["--report", "{tmp}/r.txt"], "--report {tmp}/r.txt: writes .json files"),
        (["--waypoints", "{tmp}/out.plan"], "--waypoints {tmp}/out.plan: writes .waypoints"),
        (["--qgc-plan", "{tmp}/out.waypoints"], "--qgc-plan {tmp}/out.waypoints: writes .plan"),
        (["--kml", "{tmp}/p"], "--kml {tmp}/p: writes .kml files, found no extension"),
        (["--geojson", "{tmp}"], "--geojson {tmp}: writes .geojson"),
        (["--report", "{tmp}/x.json", "--geojson", "{tmp}/x.json"], "is also --report"),
        (["--report", "{tmp}/scenario.json"], "is also the scenario"),
        (["--plot", "{tmp}/scenario.json/p.png"], "folder {tmp}/scenario.json is not a folder"),
    ],
)
def test_output_paths_are_checked_before_planning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], outputs: list[str], message: str
) -> None:
    path = _write(tmp_path, _detour())
    report = tmp_path / "first.json"
    argv = [a.replace("{tmp}", str(tmp_path)) for a in outputs]
    assert main(["plan", str(path), *SMALL, "--report", str(report), *argv]) == 2
    out = capsys.readouterr()
    assert message.replace("{tmp}", str(tmp_path)) in out.err
    assert "status" not in out.out and not report.exists()  # nothing was planned
    assert json.loads(path.read_text()) == _detour()  # the scenario is untouched


@pytest.mark.parametrize("particles", ["1000000", "10000000"])
def test_a_budget_beyond_memory_is_refused_with_the_estimate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], particles: str
) -> None:
    path = _write(tmp_path, _detour())
    assert main(["plan", str(path), "--particles", particles]) == 2
    err = capsys.readouterr().err
    assert f"--particles {particles} with 40 nodes needs about" in err and "GiB" in err
    assert "lower --particles or --nodes" in err and "Traceback" not in err


def test_the_memory_cap_is_an_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, _detour())
    assert main(["plan", str(path), *SMALL, "--max-memory-gb", "0.00001"]) == 2
    assert "more than the --max-memory-gb cap of 1e-05 GiB" in capsys.readouterr().err
    assert main(["plan", str(path), *SMALL, "--max-memory-gb", "1"]) == 0


def test_algorithm_in_capitals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(_write(tmp_path, _detour())), *SMALL, "--algorithm", "PSO"]) == 0
    assert "algorithm  pso" in capsys.readouterr().out
