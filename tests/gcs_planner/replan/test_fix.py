"""The position a re-plan plans from: the latest report used at once when fresh enough and
moved on by its velocity over its age; the next report waited for when the latest is too old
or older than a given time; none when the vehicle stays silent."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from gcs_planner.replan.fix import read_fix
from mission.geodesy import LocalFrame
from mission.link.messages import GlobalPositionInt
from mission.link.telemetry import VehicleTracker

ORIGIN = (-35.37, 149.16)
VEHICLE = {"src_system": 1, "src_component": 1}


class FakeClock:
    def __init__(self) -> None:
        self.now = 50.0

    def __call__(self) -> float:
        return self.now


def position(east_m_s: float = 10.0, north_m: float = 0.0) -> GlobalPositionInt:
    lat, lon = LocalFrame(*ORIGIN).to_geodetic(1000.0, 2000.0 + north_m)
    return GlobalPositionInt(lat=round(float(lat) * 1e7), lon=round(float(lon) * 1e7),
                             alt=600_000, relative_alt=60_000, vy=round(east_m_s * 100),
                             **VEHICLE)  # fmt: skip


def test_a_fresh_report_is_used_at_once_and_moved_on_over_its_age() -> None:
    clock = FakeClock()
    tracker = VehicleTracker(clock=clock)
    tracker.update(position(east_m_s=10.0))
    clock.now += 0.2  # 0.2 wall seconds old, at a time scale of 5: 1 s of flight
    fix = read_fix(tracker, max_age_s=0.5, timeout_s=0.0, time_scale=5.0)
    assert fix is not None
    assert fix.age_s == pytest.approx(0.2) and fix.at_s == pytest.approx(50.0)
    frame = LocalFrame(*ORIGIN)
    moved = fix.now_m(frame) - fix.reported_m(frame)
    assert moved == pytest.approx(np.array([10.0, 0.0, 0.0]), abs=1e-9)
    assert fix.report(frame, ground_m=500.0)["age_s"] == pytest.approx(0.2)


def test_a_stale_report_waits_for_the_next_and_gives_up_when_none_comes() -> None:
    clock = FakeClock()
    tracker = VehicleTracker(clock=clock)
    assert read_fix(tracker, max_age_s=0.5, timeout_s=0.05) is None  # never reported
    tracker.update(position())
    clock.now += 1.0
    assert read_fix(tracker, max_age_s=0.5, timeout_s=0.05) is None  # too old, nothing new

    sender = threading.Timer(0.05, lambda: tracker.update(position(north_m=30.0)))
    sender.start()
    fix = read_fix(tracker, max_age_s=0.5, timeout_s=5.0)
    sender.join()
    assert fix is not None and fix.at_s == pytest.approx(51.0) and fix.age_s == 0.0
    assert fix.reported_m(LocalFrame(*ORIGIN))[1] == pytest.approx(2030.0, abs=0.05)


def test_a_report_after_a_given_time_is_waited_for_even_when_the_latest_is_fresh() -> None:
    clock = FakeClock()
    tracker = VehicleTracker(clock=clock)
    tracker.update(position(east_m_s=10.0))
    held_at_s = clock.now  # e.g. the hold was acknowledged just now
    assert read_fix(tracker, 0.5, timeout_s=0.05, newer_than_s=held_at_s) is None
    clock.now += 0.1
    sender = threading.Timer(0.05, lambda: tracker.update(position(east_m_s=0.0)))
    sender.start()
    fix = read_fix(tracker, 0.5, timeout_s=5.0, newer_than_s=held_at_s)
    sender.join()
    assert fix is not None and fix.at_s > held_at_s and fix.speed_m_s == 0.0
