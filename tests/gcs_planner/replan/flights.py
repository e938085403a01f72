"""Flying the straight test mission on a real mock over loopback UDP, and judging its track."""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs_planner.planning.scenario import Scenario
from gcs_planner.replan.conflict import Cylinder, leg_clearance_m
from gcs_planner.replan.replan import ReplanRequest
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.results import RetryPolicy
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink, open_vehicle_link
from mission.mock import MockAutopilot
from mission.mock.track import read_track
from tests.gcs_planner.replan.scenes import START_X_M, straight_mission
from tests.mission.mock.flying import HOME, local

SPEEDUP = 25.0
FAST_LINK = RetryPolicy(timeout_s=0.4, item_timeout_s=0.1, retries=3)


@dataclass
class Flight:
    autopilot: MockAutopilot
    link: VehicleLink
    track_path: Path


@contextmanager
def flying(
    profile: str,
    tmp_path: Path,
    items: Sequence[MissionItem] | None = None,
    latency_ms: float = 0.0,
) -> Iterator[Flight]:
    """A mock in the air on `items` (default: the straight mission), armed and started;
    `latency_ms` is added to every message each way."""
    track = tmp_path / f"{profile}-track.csv"
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile=profile, home=HOME, speedup=SPEEDUP,
                      track_path=track, latency_ms=latency_ms) as autopilot,
        open_vehicle_link(autopilot.connect_url, policy=FAST_LINK) as link,
    ):  # fmt: skip
        with link.mission_client() as client:
            client.upload(list(items) if items is not None else straight_mission(profile))
        commander = link.commander()
        commander.arm()
        commander.start()
        commander.close()
        wait_for(link, lambda s: s.armed is True)  # so that `landed` is not the stale heartbeat
        yield Flight(autopilot, link, track)


def request(added: Sequence[Cylinder], **changes: object) -> ReplanRequest:
    base: dict[str, object] = {"expected_planning_s": 0.2, "expected_upload_s": 0.2,
                               "time_scale": SPEEDUP}  # fmt: skip
    base.update(changes)
    return ReplanRequest(added=list(added), **base)  # type: ignore[arg-type]


def wait_for(link: VehicleLink, done: object, timeout_s: float = 30.0) -> VehicleState:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = link.state()
        if callable(done) and done(state):
            return state
        time.sleep(0.02)
    raise AssertionError(f"not done within {timeout_s} s: {link.state()}")


def east_of_home_m(state: VehicleState) -> float:
    if state.position is None or state.position.alt_rel_m < 25:
        return -1.0
    return local(state.position.lat_deg, state.position.lon_deg)[1]


def x_of_vehicle(state: VehicleState) -> float:
    return START_X_M + east_of_home_m(state)


def landed(state: VehicleState) -> bool:
    return state.armed is False


def track_local(track_path: Path, scenario: Scenario) -> np.ndarray:
    """The flown track (N, 3) [x_m, y_m, alt_amsl_m] in the scenario's frame, airborne part."""
    frame = LocalFrame(scenario.origin.lat_deg, scenario.origin.lon_deg)
    samples = read_track(track_path)
    lat = np.array([s.lat_deg for s in samples])
    lon = np.array([s.lon_deg for s in samples])
    east, north = frame.to_local(lat, lon)
    return np.column_stack([east, north, [s.alt_amsl_m for s in samples]])


def min_clearance_m(track: np.ndarray, threats: Sequence[Cylinder], diameter_m: float) -> float:
    """The track's smallest exact clearance (chords between samples) from the zones."""
    return float(leg_clearance_m(track, threats, diameter_m).min())
