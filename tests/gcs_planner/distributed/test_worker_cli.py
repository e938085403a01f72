"""`gcs-planner worker`: bad input exits 2 with a message naming what is wrong (no traceback),
and its `--help` imports none of the heavy libraries."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_planner.cli.errors import BadInputError
from gcs_planner.cli.worker import parse_queues

HEAVY = ("numpy", "fastapi", "pydantic", "matplotlib", "celery", "kombu", "redis", "sqlalchemy")


def run_worker(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    clean = {key: value for key, value in os.environ.items() if not key.startswith("GCS_PLANNER_")}
    return subprocess.run(
        [sys.executable, "-m", "gcs_planner", "worker", *args],
        env={**clean, **env},
        capture_output=True,
        text=True,
        timeout=60,
    )


@pytest.mark.parametrize(
    ("args", "env", "message"),
    [
        ([], {}, "GCS_PLANNER_BROKER_URL is not set"),
        ([], {"GCS_PLANNER_BROKER_URL": "amqp://host"}, "setting broker_url: "),
        ([], {"GCS_PLANNER_PLAN_LEASE_S": "-1", "GCS_PLANNER_BROKER_URL": "redis://x"}, "lease"),
        (["--concurrency", "0"], {}, "--concurrency"),
        (["--concurrency", "65"], {"GCS_PLANNER_BROKER_URL": "redis://x"}, "--concurrency 65"),
        (["--queues", "a b"], {"GCS_PLANNER_BROKER_URL": "redis://x"}, "--queues"),
        (
            [],
            {
                "GCS_PLANNER_BROKER_URL": "redis://127.0.0.1:1/0",
                "GCS_PLANNER_DATABASE_URL": "mysql://host/db",
            },
            "database URL",
        ),
    ],
)
def test_bad_input_exits_2_naming_it(
    args: list[str], env: dict[str, str], message: str, tmp_path: Path
) -> None:
    done = run_worker(args, {"GCS_PLANNER_DATA_DIR": str(tmp_path), **env})
    assert done.returncode == 2, done.stderr
    assert message in done.stderr
    assert "Traceback" not in done.stderr


def test_queue_names() -> None:
    assert parse_queues(None, "p.plans") == ["p.plans"]
    assert parse_queues("a, b.c ,", "p.plans") == ["a", "b.c"]
    for bad in (",", "a;b", "x" * 201):
        with pytest.raises(BadInputError):
            parse_queues(bad, "p.plans")


def test_help_imports_no_heavy_library() -> None:
    script = (
        "import sys\n"
        "from gcs_planner.cli.main import main\n"
        "try:\n"
        "    main(['worker', '--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "loaded = {m.split('.')[0] for m in sys.modules}\n"
        f"print(sorted(loaded & {set(HEAVY)!r}), file=sys.stderr)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=True
    )
    assert "--concurrency" in done.stdout and "--queues" in done.stdout
    assert done.stderr.strip().splitlines()[-1] == "[]"
