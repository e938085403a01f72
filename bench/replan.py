"""In-flight re-planning around pop-up threats, on the flying mock over loopback UDP.

Each run: a flat 4 km square (the mock's world is flat), a vehicle flying a straight 2.5 km
mission (a waypoint every 250 m) at 15 m/s at 60 m, and a threat reported on the path still
ahead (seeded: its collision zone begins 40-1000 m ahead of the report point, spread evenly
over that range, so that some threats come closer than the reaction distance; radius
80-200 m, centre up to half a radius off the line). The
re-plan (`replan_vehicle`, fast budget) reroutes it with the per-profile procedure
(`mission.link.replace`); the mock writes the flown track. Success = the track (chords
between the mock's samples, one a simulated second) never enters any collision zone, stays
inside the fence (the terrain's extent), and reaches the goal (within 5 m).

Per flight (`bench/replan_table.py` has the table):
- announce distance: along the path, from where the vehicle truly is at the report (the mock's
  state) to the edge of the threat's collision zone;
- reaction distance, in the vehicle's own metres: the larger of (a) speed x time-scale x the
  wall time it flew on after the report (to the hold that stopped it, read from the mock, else
  to the new mission active), plus the braking distance when held or the turn (the lead-in,
  the turn radius at 3 m/s²) when not; and (b) the distance along the path to where the new
  path leaves it (the lead-in point: the take-over point the re-plan projected, plus the turn).
Per profile and loss the bench states the reaction distance (the largest of its flights) and
counts success over the flights announced at or beyond it, beside the full counts. Baselines
on the same scenarios: no re-plan, and on ArduPilot a naive replacement (a path planned from
where the vehicle is, uploaded in flight without hold, set-current or resume).

The mock flies `--speedup` times faster than the wall clock and the re-plan is told that time
scale, so every wall-clock delay costs `speedup` times more flight: keep it modest (15).

    .venv/bin/python bench/replan.py [--runs 20] [--speedup 15] [--workers 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
from replan_table import Run, table  # bench/ is on sys.path when run as a script

from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Cylinder, leg_clearance_m
from gcs_planner.replan.replan import ReplanRequest, ReplanResult, replan_vehicle
from gcs_planner.replan.start import stopping_distance_m
from gcs_planner.terrain_io import load_terrain
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.errors import MissionLinkError
from mission.link.messages import Message
from mission.link.results import RetryPolicy
from mission.link.telemetry import VehicleState
from mission.link.vehicle_link import VehicleLink, open_vehicle_link
from mission.mock import MockAutopilot
from mission.mock.kinematics import moved, offset_m
from mission.mock.track import read_track

HOME = (-35.363262, 149.165237, 584.0)
START_M, GOAL_M, SIDE_M, CELL_M = (500.0, 500.0), (3000.0, 500.0), 4000.0, 50.0
CRUISE_M, SPEED_M_S, DIAMETER_M = 60.0, 15.0, 2.0
REPORT_AT_X_M = 700.0
EDGE_AHEAD_M = (40.0, 1000.0)  # where the collision zone begins, ahead of the report point
WAYPOINT_STEP_M = 250.0  # the old mission: a waypoint every 250 m along the line
LINK = RetryPolicy(timeout_s=0.2, item_timeout_s=0.1, retries=8)
HOLD_MODES = frozenset({"BRAKE", "LOITER"})


def scenario() -> tuple[Scenario, Terrain]:
    lat, lon = moved(HOME[0], HOME[1], -START_M[1], -START_M[0])
    side = int(SIDE_M / CELL_M) + 1
    data = {
        "version": 1, "name": "bench-replan", "origin": {"lat_deg": lat, "lon_deg": lon},
        "terrain": {"grid_m": [[HOME[2]] * side] * side, "cell_size_m": CELL_M},
        "start": {"x_m": START_M[0], "y_m": START_M[1], "agl_m": CRUISE_M},
        "goal": {"x_m": GOAL_M[0], "y_m": GOAL_M[1], "agl_m": CRUISE_M},
        "uav": {"diameter_m": DIAMETER_M, "danger_margin_m": 20.0, "min_agl_m": 30.0,
                "max_agl_m": 120.0},
    }  # fmt: skip
    parsed = parse_scenario(data)
    return parsed, load_terrain(parsed.terrain, None)


def mission_items(profile: str) -> list[MissionItem]:
    from mission.items import Frame

    rel = Frame.GLOBAL_RELATIVE_ALT_INT
    goal = moved(HOME[0], HOME[1], GOAL_M[1] - START_M[1], GOAL_M[0] - START_M[0])
    items = [MissionItem.home(*HOME)] if profile == "ardupilot" else []
    items += [MissionItem.takeoff(HOME[0], HOME[1], 30.0, rel), MissionItem.change_speed(SPEED_M_S)]
    for east_m in np.arange(WAYPOINT_STEP_M, GOAL_M[0] - START_M[0] + 1.0, WAYPOINT_STEP_M):
        items.append(MissionItem.waypoint(*moved(HOME[0], HOME[1], 0.0, float(east_m)), CRUISE_M,
                                          rel))  # fmt: skip
    items.append(MissionItem.land(*goal, rel))
    return [item.with_seq(seq) for seq, item in enumerate(items)]


def popup(seed: int, strata: int) -> Cylinder:
    """A threat whose collision zone begins within `EDGE_AHEAD_M` ahead of the report point:
    seed k of `strata` in the k-th of as many equal parts of that range (a seeded place in it),
    so that every run count spreads its threats over the whole range."""
    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(80.0, 200.0))
    low_m, high_m = EDGE_AHEAD_M
    edge_m = low_m + (seed % strata + float(rng.uniform())) * (high_m - low_m) / strata
    off_m = float(rng.uniform(-0.5, 0.5)) * radius
    half_chord_m = math.sqrt((radius + DIAMETER_M) ** 2 - off_m**2)
    return Cylinder(REPORT_AT_X_M + edge_m + half_chord_m, START_M[1] + off_m, radius)


def zone_entry_x_m(threat: Cylinder) -> float:
    """Where the mission's straight line (y = START_M[1]) enters the collision zone."""
    zone_m = threat.radius_m + DIAMETER_M
    return threat.x_m - math.sqrt(zone_m**2 - (threat.y_m - START_M[1]) ** 2)


def _wait(link: VehicleLink, done: Callable[[VehicleState], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if done(link.state()):
            return True
        time.sleep(0.02)
    return False


def _x_m(state: VehicleState) -> float:
    if state.position is None or state.position.alt_rel_m < 25:
        return -1.0
    return START_M[0] + offset_m(HOME[0], HOME[1], state.position.lat_deg,
                                 state.position.lon_deg)[1]  # fmt: skip


def _true_x_m(ap: MockAutopilot, at_s: float) -> float:
    """Where the mock's vehicle is at wall time `at_s` (its last step, moved on at its speed)."""
    vehicle = ap.vehicle
    body = vehicle.sim.body
    since_s = max(at_s - vehicle._wall_s, 0.0) * vehicle.speedup
    east = offset_m(HOME[0], HOME[1], body.lat_deg, body.lon_deg)[1]
    return START_M[0] + east + body.east_m_s * since_s


def _record_holds(ap: MockAutopilot, holds: list[float]) -> None:
    """Append the wall time of every command that puts the mock into a hold mode."""
    vehicle = ap.vehicle
    handle = vehicle.handle

    def recording(msg: Message, now: float) -> list[Message]:
        before = vehicle.mode
        out = handle(msg, now)
        if vehicle.mode in HOLD_MODES and before not in HOLD_MODES:
            holds.append(now)
        return out

    vehicle.handle = recording  # type: ignore[method-assign]


def _seconds(result: ReplanResult, start: str, end: str) -> float | None:
    first, last = result.timeline.get(start), result.timeline.get(end)
    if not first or not last:
        return None
    return (datetime.fromisoformat(last) - datetime.fromisoformat(first)).total_seconds()


def fly(run: Run, speedup: float, world: tuple[Scenario, Terrain]) -> Run:
    sc, terrain = world
    with TemporaryDirectory() as tmp:
        track_path = Path(tmp) / "track.csv"
        try:
            _fly(run, speedup, sc, terrain, track_path)
        except (MissionLinkError, OSError, AssertionError) as exc:
            run.error = str(exc)[:120]
        if track_path.exists():
            _judge(run, sc, track_path)
    return run


def _fly(run: Run, speedup: float, sc: Scenario, terrain: Terrain, track_path: Path) -> None:
    with (
        MockAutopilot("udpin:127.0.0.1:0", profile=run.profile, home=HOME, speedup=speedup,
                      track_path=track_path, loss=run.loss, seed=run.seed) as ap,
        open_vehicle_link(ap.connect_url, policy=LINK) as link,
    ):  # fmt: skip
        with link.mission_client() as client:
            client.upload(mission_items(run.profile))
            old = client.download().items
        commander = link.commander()
        commander.arm()
        commander.start()
        commander.close()
        if not _wait(link, lambda s: _x_m(s) >= REPORT_AT_X_M, 60.0):
            raise AssertionError("never reached the report point")
        holds: list[float] = []
        _record_holds(ap, holds)
        reported_s = time.monotonic()
        x_m = _true_x_m(ap, reported_s)
        run.announce_m = zone_entry_x_m(run.threat) - x_m
        if run.mode != "none":
            _replan(run, link, sc, terrain, old, speedup, reported_s, x_m, holds)
        _wait(link, lambda _: _finished(ap, run), 60.0)


def _replan(
    run: Run,
    link: VehicleLink,
    sc: Scenario,
    terrain: Terrain,
    old: list[MissionItem],
    speedup: float,
    reported_s: float,
    x_m: float,
    holds: list[float],
) -> None:
    naive = run.mode == "naive"  # plans from where the vehicle is now, uploads as is
    request = ReplanRequest(added=[run.threat], upload=not naive, time_scale=speedup,
                            expected_planning_s=0.0 if naive else 0.1,
                            expected_upload_s=0.0 if naive else 0.2 + 3 * run.loss,
                            )  # fmt: skip
    result = replan_vehicle(link, sc, terrain, request, old)
    run.outcome, run.reason, run.procedure = result.outcome, result.reason, result.procedure
    if naive and result.new_plan is not None and result.new_plan.feasible:
        started = time.monotonic()
        with link.mission_client() as client:
            client.upload(result.new_plan.items)
        run.active_s = time.monotonic() - started
        return
    if naive:
        return
    run.active_s = _seconds(result, "requested_at", "active_at")
    run.position_age_s = result.from_position.get("age_s")
    if run.active_s is None or result.start is None:
        return
    active_s = reported_s + run.active_s
    stopped = [t for t in holds if t <= active_s]
    flew_s = (stopped[0] if stopped else active_s) - reported_s
    then_m = stopping_distance_m(SPEED_M_S) if stopped else float(result.start["lead_in_m"])
    run.flown_m = SPEED_M_S * speedup * flew_s + then_m
    run.planned_m = float(result.start["lead_in_point_m"][0]) - x_m
    run.reaction_m = max(run.flown_m, run.planned_m)


def _finished(ap: MockAutopilot, run: Run) -> bool:
    """Landed, or holding after a re-plan that did not reroute (read from the mock itself:
    the tracked arming state lags by up to a heartbeat)."""
    holding = ap.vehicle.mode in HOLD_MODES and run.outcome not in ("", "rerouted")
    return not ap.vehicle.armed or holding


def _judge(run: Run, sc: Scenario, track_path: Path) -> None:
    frame = LocalFrame(sc.origin.lat_deg, sc.origin.lon_deg)
    samples = read_track(track_path)
    if not samples:
        return
    east, north = frame.to_local(np.array([s.lat_deg for s in samples]),
                                 np.array([s.lon_deg for s in samples]))  # fmt: skip
    track = np.column_stack([east, north, [s.alt_amsl_m for s in samples]])
    airborne = track[track[:, 2] > HOME[2] + 0.5]
    if airborne.shape[0] >= 2:
        clearance = leg_clearance_m(airborne, [run.threat], DIAMETER_M)
        run.clearance_m = float(clearance.min())
        run.entered = run.clearance_m <= 0.0
    run.outside_fence = bool(((track[:, :2] < 0) | (track[:, :2] > SIDE_M)).any())
    run.reached = bool(np.hypot(track[:, 0] - GOAL_M[0], track[:, 1] - GOAL_M[1]).min() < 5.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="seeded scenarios per cell")
    parser.add_argument("--speedup", type=float, default=15.0)
    parser.add_argument("--workers", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="2 runs per cell, speed-up 30")
    parser.add_argument("--json", type=Path, help="also write every run as JSON")
    args = parser.parse_args(argv)
    if args.runs < 1 or not args.speedup > 0 or args.workers < 1:
        parser.error("--runs and --workers must be >= 1, --speedup > 0")
    runs_per_cell = 2 if args.quick else args.runs
    speedup = 30.0 if args.quick else args.speedup
    world = scenario()
    threats = [popup(seed, runs_per_cell) for seed in range(runs_per_cell)]
    plan = [Run(p, loss, "replan", seed, threats[seed]) for p in ("ardupilot", "px4")
            for loss in (0.0, 0.1) for seed in range(runs_per_cell)]  # fmt: skip
    plan += [Run("ardupilot", 0.0, "none", seed, threats[seed]) for seed in range(runs_per_cell)]
    plan += [Run("ardupilot", loss, "naive", seed, threats[seed]) for loss in (0.0, 0.1)
             for seed in range(runs_per_cell)]  # fmt: skip
    started = time.monotonic()
    with ThreadPoolExecutor(args.workers) as pool:
        done = list(pool.map(lambda run: fly(run, speedup, world), plan))
    elapsed = time.monotonic() - started
    print(f"Machine: {platform.processor() or platform.machine()}, Python {sys.version.split()[0]};"
          f" {len(done)} flights, speed-up {speedup:g}, {args.workers} workers, "
          f"{elapsed:.0f} s.\n")  # fmt: skip
    print(table(done))
    errors = [r for r in done if r.error]
    if errors:
        print(f"\n{len(errors)} runs with errors, e.g. {errors[0].profile} seed {errors[0].seed}: "
              f"{errors[0].error}")  # fmt: skip
    if args.json is not None:
        args.json.write_text(json.dumps([r.as_dict() for r in done], indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
