"""Workers die with their parent: a real `gcs-planner serve` killed with SIGKILL mid-plan leaves no
worker (nor resource tracker) behind, and each lifeline mechanism alone ends an orphan."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from gcs_planner.jobs.lifeline import PARENT_GONE_EXIT_CODE
from tests.e2e.support import wait_ready
from tests.gcs_planner.api.support import free_tcp_port, long_plan_body
from tests.gcs_planner.jobs.procs import children_of, kill_all, still_running_after, wait_for

REPO = Path(__file__).resolve().parents[3]
EXIT_S = 10.0  # generous: the kernel's death signal acts at once, the watchdog within 0.5 s
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


@pytest.fixture
def server(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[bytes], httpx.Client]]:
    port = free_tcp_port()
    env = {**os.environ, "GCS_PLANNER_MAX_PARTICLES": "2000", "GCS_PLANNER_MAX_ITERATIONS": "2000"}
    command = [sys.executable, "-m", "gcs_planner", "serve", "--port", str(port)]
    options = ["--db", str(tmp_path / "db.sqlite3"), "--workers", "2", "--log-level", "warning"]
    process = subprocess.Popen([*command, *options], cwd=REPO, env=env, start_new_session=True)
    children: list[int] = []
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10.0) as client:
            deadline = time.monotonic() + 60.0
            while True:
                try:
                    wait_ready(client)
                    break
                except httpx.TransportError:
                    if time.monotonic() > deadline or process.poll() is not None:
                        raise
                    time.sleep(0.1)
            children = children_of(process.pid)
            yield process, client
    finally:
        if process.poll() is None:
            process.kill()
        process.wait(timeout=30)
        kill_all(children)


@linux_only
@pytest.mark.e2e
def test_a_killed_server_leaves_no_worker_behind(
    server: tuple[subprocess.Popen[bytes], httpx.Client],
) -> None:
    process, client = server
    plan_id = client.post("/v1/plans", json=long_plan_body()).json()["id"]
    wait_for(
        lambda: client.get(f"/v1/plans/{plan_id}").json(),
        lambda body: body["progress"]["iteration"] >= 1,
    )
    children = children_of(process.pid)
    assert len(children) >= 2  # two workers (and the stdlib's resource tracker)
    os.kill(process.pid, signal.SIGKILL)  # the server only, not its process group
    process.wait(timeout=30)
    assert still_running_after(children, EXIT_S) == set()


def orphan(child_code: str) -> tuple[subprocess.Popen[str], int]:
    """A parent process that starts `child_code` in a grandchild and waits; returns the parent
    and the grandchild's pid once the grandchild has printed "armed" (to the parent's stdout)."""
    child = textwrap.dedent(child_code)
    parent_code = textwrap.dedent(
        f"""
        import subprocess, sys, time
        child = subprocess.Popen([sys.executable, "-c", {child!r}])
        print(child.pid, flush=True)
        time.sleep(120)
        """
    )
    parent = subprocess.Popen(
        [sys.executable, "-c", parent_code], cwd=REPO, stdout=subprocess.PIPE, text=True
    )
    assert parent.stdout is not None
    grandchild = int(parent.stdout.readline())
    assert parent.stdout.readline().strip() == "armed"
    return parent, grandchild


def assert_orphan_exits(child_code: str) -> None:
    parent, grandchild = orphan(child_code)
    try:
        assert still_running_after([grandchild], timeout_s=0.0) == {grandchild}
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=30)
        assert still_running_after([grandchild], EXIT_S) == set()
    finally:
        kill_all([parent.pid, grandchild])
        parent.wait(timeout=30)


@linux_only
def test_the_parent_death_signal_alone_ends_an_orphan() -> None:
    assert_orphan_exits(
        """
        import time
        from gcs_planner.jobs.lifeline import set_parent_death_signal
        assert set_parent_death_signal()
        print("armed", flush=True)
        time.sleep(120)
        """
    )


@linux_only
def test_the_watchdog_alone_ends_an_orphan() -> None:
    assert_orphan_exits(
        """
        import os, time
        from gcs_planner.jobs.lifeline import start_parent_watchdog
        start_parent_watchdog(os.getppid(), poll_s=0.05)
        print("armed", flush=True)
        time.sleep(120)
        """
    )


def test_a_worker_whose_parent_is_already_gone_exits_at_once() -> None:
    code = "from gcs_planner.jobs.lifeline import arm; arm(parent_pid=-1); print('still here')"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == PARENT_GONE_EXIT_CODE and done.stdout == ""
