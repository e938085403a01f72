"""`gcs-planner plan`: the grid-cell limit as a setting, a goal at the start, and the retry
summary."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from gcs_planner.cli.main import main

from ..planning.scenarios import scenario_data

SMALL = ["--particles", "20", "--iterations", "5", "--nodes", "3"]


def _write(tmp_path: Path, data: dict[str, Any]) -> Path:
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data))
    return path


def test_max_cells_option_and_environment(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = str(_write(tmp_path, scenario_data()))  # a 41 x 41 = 1681-cell grid
    assert main(["plan", scenario, *SMALL, "--max-cells", "1000"]) == 2
    err = capsys.readouterr().err
    assert "terrain" in err and "1681" in err and "1000" in err and "Traceback" not in err
    monkeypatch.setenv("GCS_PLANNER_MAX_GRID_CELLS", "1500")
    assert main(["plan", scenario, *SMALL]) == 2
    assert "1500" in capsys.readouterr().err
    assert main(["plan", scenario, *SMALL, "--max-cells", "2000"]) == 0  # the option wins
    capsys.readouterr()
    monkeypatch.setenv("GCS_PLANNER_MAX_GRID_CELLS", "many")
    assert main(["plan", scenario, *SMALL]) == 2
    assert "GCS_PLANNER_MAX_GRID_CELLS" in capsys.readouterr().err
    monkeypatch.delenv("GCS_PLANNER_MAX_GRID_CELLS")
    with pytest.raises(SystemExit) as refused:
        main(["plan", scenario, *SMALL, "--max-cells", "0"])
    assert refused.value.code == 2 and "--max-cells" in capsys.readouterr().err


def test_a_goal_at_the_start_exits_2_naming_the_goal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    same = {"x_m": 100.0, "y_m": 1000.0, "agl_m": 50.0}
    assert main(["plan", str(_write(tmp_path, scenario_data(goal=same))), *SMALL]) == 2
    err = capsys.readouterr().err
    assert "goal:" in err and "loiter" in err and "Traceback" not in err
    loop = _write(tmp_path, scenario_data(goal=same, loiter=True))
    assert main(["plan", str(loop), *SMALL]) in (0, 1)  # planned, whatever the verdict


def test_a_retry_is_shown_with_both_costs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wall = [{"x_m": 1000.0, "y_m": float(y), "radius_m": 150.0} for y in range(0, 2001, 200)]
    report = tmp_path / "report.json"
    code = main(
        [
            "plan",
            str(_write(tmp_path, scenario_data(threats=wall))),
            *SMALL,
            "--report",
            str(report),
        ]
    )
    out = capsys.readouterr().out
    assert code == 1
    assert "nodes=3," in out  # what was asked for, not what the retry used
    assert "attempt    3 nodes: cost" in out and "attempt    6 nodes: cost" in out
    assert "retry      the verified path with 3 nodes is infeasible" in out
    data = json.loads(report.read_text())
    assert data["retried"] is True and [a["nodes"] for a in data["attempts"]] == [3, 6]
    kept = min(data["attempts"], key=lambda a: a["cost"])
    assert data["nodes"] == kept["nodes"] and f"{kept['nodes']} nodes: cost" in out
    assert data["cost"]["total"] == pytest.approx(kept["cost"])
