"""The command line's contract: help, version, exit codes."""

from __future__ import annotations

import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

import gcs_planner
import mission
from gcs_planner.cli.main import main


def test_version_flag_prints_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"gcs-planner {gcs_planner.__version__}"


def test_help_lists_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "demo" in capsys.readouterr().out


def test_unknown_command_is_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_no_command_prints_help_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage: gcs-planner" in capsys.readouterr().out


def test_installed_console_script_runs() -> None:
    script = shutil.which("gcs-planner", path=str(Path(sys.executable).parent))
    assert script is not None, "the console script is not installed next to the interpreter"
    done = subprocess.run([script, "--version"], capture_output=True, text=True, check=False)
    assert done.returncode == 0
    assert gcs_planner.__version__ in done.stdout


def test_distribution_metadata_matches_package() -> None:
    assert metadata.version("gcs-planner") == gcs_planner.__version__
    scripts = {ep.name: ep.value for ep in metadata.entry_points(group="console_scripts")}
    assert scripts.get("gcs-planner") == "gcs_planner.cli.main:main"


@pytest.mark.parametrize("package", [gcs_planner, mission])
def test_packages_ship_py_typed(package: object) -> None:
    package_file = getattr(package, "__file__", None)
    assert package_file is not None
    assert (Path(package_file).parent / "py.typed").is_file()
