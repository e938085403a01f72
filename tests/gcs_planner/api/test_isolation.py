"""The isolated checker: work runs in another process, under a memory cap and a time limit, and
a call that breaks either costs only that call (the next one gets a fresh helper)."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator

import pytest

from gcs_planner.api.isolation import (
    IsolatedRunner,
    IsolationMemoryError,
    IsolationTimeoutError,
)

MEMORY_BYTES = 768 << 20


def process_id() -> int:
    return os.getpid()


def allocate(n_bytes: int) -> int:
    return len(bytearray(n_bytes))


def sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def fail() -> None:
    raise ValueError("the function's own error")


@pytest.fixture
def runner() -> Iterator[IsolatedRunner]:
    isolated = IsolatedRunner(MEMORY_BYTES, timeout_s=20.0)
    try:
        yield isolated
    finally:
        isolated.stop()


def test_calls_run_in_one_other_process(runner: IsolatedRunner) -> None:
    helper = runner.call(process_id)
    assert helper != os.getpid()
    assert runner.call(process_id) == helper  # the helper is kept between calls


def test_a_call_over_the_memory_cap_fails_alone(runner: IsolatedRunner) -> None:
    assert runner.call(allocate, 64 << 20) == 64 << 20
    with pytest.raises(IsolationMemoryError, match="768 MiB"):
        runner.call(allocate, 2 * MEMORY_BYTES)
    assert runner.call(allocate, 64 << 20) == 64 << 20


def test_a_call_over_the_time_limit_is_killed(runner: IsolatedRunner) -> None:
    first = runner.call(process_id)
    runner.timeout_s = 0.5
    with pytest.raises(IsolationTimeoutError, match=r"longer than 0\.5 s"):
        runner.call(sleep, 30.0)
    runner.timeout_s = 20.0
    assert runner.call(sleep, 0.0) == 0.0
    assert runner.call(process_id) != first  # the slow helper was replaced


def test_the_functions_own_errors_come_back(runner: IsolatedRunner) -> None:
    helper = runner.call(process_id)
    with pytest.raises(ValueError, match="the function's own error"):
        runner.call(fail)
    assert runner.call(process_id) == helper
