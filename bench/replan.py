"""In-flight re-planning around pop-up threats, on the flying mock over loopback UDP.

Each run: a flat 4 km square (the mock's world is flat), a vehicle flying a straight 2.5 km
mission (a waypoint every 250 m) at 15 m/s at 60 m, and a threat reported on the path still
ahead (seeded: 300-1500 m ahead, radius 80-200 m, up to half a radius off the line). The
re-plan (`replan_vehicle`, fast budget) reroutes it with the per-profile procedure
(`mission.link.replace`); the mock writes the flown track. Success = the track (chords
between 1 s samples) never enters any collision zone, stays inside the fence (the terrain's
extent), and reaches the goal (within 5 m).

Reported per profile and link loss (the mock drops that share of messages both ways):
outcomes, success rate, time from the report to the new mission active (p50/p95, wall clock),
and the reaction distance: speed x that time plus the turn (the lead-in leg's turn radius, 0
when the vehicle was held and turned on the spot). Baselines on the same scenarios: no re-plan
(how many tracks enter the new threat) and, on ArduPilot, a naive replacement (a path planned
from where the vehicle is, uploaded in flight without hold, set-current or resume).

The mock flies `--speedup` times faster than the wall clock and the re-plan projects the
vehicle with that time scale, so every wall-clock delay costs `speedup` times more flight: the
flown results are pessimistic; the reaction distances are in real-time terms.

    .venv/bin/python bench/replan.py [--runs 20] [--speedup 60] [--workers 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

from gcs_planner.planning.scenario import Scenario, parse_scenario
from gcs_planner.planning.terrain import Terrain
from gcs_planner.replan.conflict import Cylinder, leg_clearance_m
from gcs_planner.replan.replan import ReplanRequest, ReplanResult, replan_vehicle
from gcs_planner.terrain_io import load_terrain
from mission.geodesy import LocalFrame
from mission.items import MissionItem
from mission.link.errors import MissionLinkError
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
WAYPOINT_STEP_M = 250.0  # the old mission: a waypoint every 250 m along the line
LINK = RetryPolicy(timeout_s=0.2, item_timeout_s=0.1, retries=8)
Mode = str  # "replan", "none" (no re-plan), "naive"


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


def popup(seed: int) -> Cylinder:
    rng = np.random.default_rng(seed)
    radius = float(rng.uniform(80.0, 200.0))
    ahead = float(rng.uniform(300.0, 1500.0))
    return Cylinder(REPORT_AT_X_M + ahead, START_M[1] + float(rng.uniform(-0.5, 0.5)) * radius,
                    radius)  # fmt: skip


@dataclass
class Run:
    profile: str
    loss: float
    mode: Mode
    seed: int
    threat: Cylinder
    outcome: str = ""
    entered: bool = False
    outside_fence: bool = False
    reached: bool = False
    active_s: float | None = None
    reaction_m: float | None = None
    error: str = ""

    @property
    def success(self) -> bool:
        return not self.entered and not self.outside_fence and self.reached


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


def _seconds(result: ReplanResult) -> float | None:
    from datetime import datetime

    start, end = result.timeline.get("requested_at"), result.timeline.get("active_at")
    if not start or not end:
        return None
    return (datetime.fromisoformat(end) - datetime.fromisoformat(start)).total_seconds()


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
        if run.mode != "none":
            naive = run.mode == "naive"  # plans from where the vehicle is now, uploads as is
            request = ReplanRequest(added=[run.threat], upload=not naive, time_scale=speedup,
                                    expected_planning_s=0.0 if naive else 0.1,
                                    expected_upload_s=0.0 if naive else 0.2 + 3 * run.loss,
                                    )  # fmt: skip
            result = replan_vehicle(link, sc, terrain, request, old)
            run.outcome = result.outcome
            if run.mode == "naive" and result.new_plan is not None and result.new_plan.feasible:
                started = time.monotonic()
                with link.mission_client() as client:
                    client.upload(result.new_plan.items)
                run.active_s = time.monotonic() - started
            elif run.mode == "replan":
                run.active_s = _seconds(result)
                if run.active_s is not None and result.start is not None:
                    run.reaction_m = SPEED_M_S * run.active_s + float(result.start["lead_in_m"])
        _wait(link, lambda _: _finished(ap, run), 60.0)


def _finished(ap: MockAutopilot, run: Run) -> bool:
    """Landed, or holding after a re-plan that did not reroute (read from the mock itself:
    the tracked arming state lags by up to a heartbeat)."""
    holding = ap.vehicle.mode in {"BRAKE", "LOITER"} and run.outcome not in ("", "rerouted")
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
        run.entered = bool(leg_clearance_m(airborne, [run.threat], DIAMETER_M).min() <= 0.0)
    run.outside_fence = bool(((track[:, :2] < 0) | (track[:, :2] > SIDE_M)).any())
    run.reached = bool(np.hypot(track[:, 0] - GOAL_M[0], track[:, 1] - GOAL_M[1]).min() < 5.0)


def _pct(values: list[float], q: float) -> str:
    if not values:
        return "-"
    return f"{float(np.percentile(values, q)):.2f}"


def table(runs: list[Run]) -> str:
    lines = ["| profile | loss | mode | runs | rerouted / not needed / infeasible / failed | "
             "success | entered threat | request -> active p50 / p95 (s) | "
             "reaction distance p50 / p95 (m) |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    cells = {(r.profile, r.loss, r.mode) for r in runs}
    keys = sorted(cells, key=lambda k: (k[2] != "replan", k))
    for profile, loss, mode in keys:
        group = [r for r in runs if (r.profile, r.loss, r.mode) == (profile, loss, mode)]
        outcomes = ("rerouted", "not_needed", "infeasible", "failed")
        counts = " / ".join(str(sum(r.outcome == o for r in group)) for o in outcomes)
        if mode == "none":
            counts = "-"
        active = [r.active_s for r in group if r.active_s is not None]
        reaction = [r.reaction_m for r in group if r.reaction_m is not None]
        lines.append(
            f"| {profile} | {loss:.0%} | {mode} | {len(group)} | {counts} | "
            f"{sum(r.success for r in group)}/{len(group)} | "
            f"{sum(r.entered for r in group)}/{len(group)} | "
            f"{_pct(active, 50)} / {_pct(active, 95)} | "
            f"{_pct(reaction, 50)} / {_pct(reaction, 95)} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="seeded scenarios per cell")
    parser.add_argument("--speedup", type=float, default=60.0)
    parser.add_argument("--workers", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="3 runs per cell")
    parser.add_argument("--json", type=Path, help="also write every run as JSON")
    args = parser.parse_args(argv)
    runs_per_cell = 3 if args.quick else args.runs
    world = scenario()
    plan = [Run(p, loss, "replan", seed, popup(seed)) for p in ("ardupilot", "px4")
            for loss in (0.0, 0.1) for seed in range(runs_per_cell)]  # fmt: skip
    plan += [Run("ardupilot", 0.0, "none", seed, popup(seed)) for seed in range(runs_per_cell)]
    plan += [Run("ardupilot", loss, "naive", seed, popup(seed)) for loss in (0.0, 0.1)
             for seed in range(runs_per_cell)]  # fmt: skip
    started = time.monotonic()
    with ThreadPoolExecutor(args.workers) as pool:
        done = list(pool.map(lambda run: fly(run, args.speedup, world), plan))
    elapsed = time.monotonic() - started
    print(f"Machine: {platform.processor() or platform.machine()}, Python {sys.version.split()[0]};"
          f" {len(done)} flights, speed-up {args.speedup:g}, {args.workers} workers, "
          f"{elapsed:.0f} s.\n")  # fmt: skip
    print(table(done))
    errors = [r for r in done if r.error]
    if errors:
        print(f"\n{len(errors)} runs with errors, e.g. {errors[0].profile} seed {errors[0].seed}: "
              f"{errors[0].error}")  # fmt: skip
    if args.json is not None:
        args.json.write_text(json.dumps([r.__dict__ | {"threat": r.threat.__dict__}
                                         for r in done], indent=1), encoding="utf-8")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
