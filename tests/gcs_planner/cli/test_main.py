"""The command line's contract: help, version, exit codes."""

from __future__ import annotations

import contextlib
import shutil
import signal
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


_INTERRUPT_DURING_IMPORT = """
import builtins, sys
real_import = builtins.__import__
def interrupting(name, *args, **kwargs):
    if name == {module!r}:
        raise KeyboardInterrupt  # what Ctrl-C does while that module loads
    return real_import(name, *args, **kwargs)
builtins.__import__ = interrupting
from gcs_planner.cli.main import main
sys.exit(main({argv!r}))
"""


@pytest.mark.parametrize(
    ("module", "argv"),
    [
        ("gcs_planner.cli.app", ["--help"]),  # the first import main makes
        ("gcs_planner.planning.planner", ["plan", "examples/jacksboro.json"]),  # in a handler
        ("mission.link", ["upload", "x.waypoints", "--connect", "udpout:127.0.0.1:9"]),
    ],
)
def test_ctrl_c_while_modules_load_exits_130_without_a_traceback(
    module: str, argv: list[str]
) -> None:
    code = _INTERRUPT_DURING_IMPORT.format(module=module, argv=argv)
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
        cwd=Path(__file__).resolve().parents[3],
    )
    assert done.returncode == 130
    assert done.stderr == "gcs-planner: interrupted\n"


def test_ctrl_c_during_a_plan_exits_130_without_a_traceback() -> None:
    examples = Path(__file__).resolve().parents[3] / "examples"
    argv = [sys.executable, "-m", "gcs_planner", "plan", str(examples / "jacksboro.json")]
    with subprocess.Popen(
        [*argv, "--iterations", "1000000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    ) as proc:
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=1.5)  # let it start; whenever SIGINT lands, the exit is the same
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert b"Traceback" not in err and b"interrupted" in err


def test_a_handler_interrupted_exits_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from gcs_planner.cli import schema

    def interrupted(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(schema, "run", interrupted)
    assert main(["schema"]) == 130
    assert capsys.readouterr().err == "gcs-planner: interrupted\n"
