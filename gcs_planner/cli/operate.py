"""`monitor` and `command`: follow a vehicle's state, and command it.

`monitor` prints one line per second (a JSON object per line with `--json`) until
`--duration-s` has passed (exit 0), or exits 1 once the vehicle was silent for the heartbeat
timeout (3 s). `command` sends one command and prints the `COMMAND_ACK` result: exit 0
ACCEPTED, 1 refused / timed out / no link, 2 bad input. The link modules (pymavlink) are
imported inside the handlers, so the CLI starts fast.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import TYPE_CHECKING, Any

from gcs_planner.cli.arguments import Subparsers, add_command, choice, positive_float
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError

if TYPE_CHECKING:
    from mission.link.telemetry import VehicleState
    from mission.link.vehicle_link import VehicleLink

COMMANDS = ("arm", "disarm", "start", "hold", "resume", "rtl", "land", "set-current")
LINE_PERIOD_S = 1.0


def register(subparsers: Subparsers) -> None:
    monitor = add_command(
        subparsers,
        "monitor",
        "print the vehicle's state every second",
        "Follow a vehicle: one line per second (a JSON object per line with --json) with its\n"
        "mode, arming, position, speed, mission progress, battery and fence. Exits 1 when the\n"
        "vehicle is silent for 3 s; 0 after --duration-s or on Ctrl-C.",
    )
    _link_options(monitor)
    monitor.add_argument(
        "--duration-s", type=positive_float, default=None, help="stop after S seconds"
    )
    monitor.add_argument("--json", action="store_true", help="one JSON object per line")
    monitor.set_defaults(handler=run_monitor)

    command = add_command(
        subparsers,
        "command",
        "arm, disarm, start, hold, resume, rtl, land or set-current N",
        "Send one command over COMMAND_LONG and print the vehicle's COMMAND_ACK result.\n"
        "Exit 0 ACCEPTED, 1 refused or no answer, 2 bad input.",
    )
    _link_options(command)
    command.add_argument(
        "action", metavar="COMMAND", type=choice, choices=COMMANDS, help=", ".join(COMMANDS)
    )
    command.add_argument("seq", metavar="N", nargs="?", type=int, help="item for set-current")
    command.add_argument(
        "--timeout-s", type=positive_float, default=1.5, help="wait for each COMMAND_ACK"
    )
    command.add_argument("--retries", type=int, default=3, help="re-sends before giving up")
    command.set_defaults(handler=run_command)


def _link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--connect", required=True, metavar="URL", help="udpout:HOST:PORT, tcp:..., DEVICE,BAUD"
    )
    parser.add_argument(
        "--target-system", type=int, default=1, help="MAVLink system id of the vehicle (0..255)"
    )
    parser.add_argument(
        "--target-component", type=int, default=1, help="MAVLink component id (0..255)"
    )
    parser.add_argument(
        "--heartbeat-timeout-s", type=positive_float, default=5.0, help="wait for first contact"
    )


def _check_link_options(args: argparse.Namespace) -> None:
    from mission.link.urls import parse_url

    try:
        parse_url(args.connect)
    except ValueError as exc:
        raise BadInputError(f"--connect: {exc}") from exc
    for name, value in (("--target-system", args.target_system),
                        ("--target-component", args.target_component)):  # fmt: skip
        if not 0 <= value <= 255:
            raise BadInputError(f"{name}: must be 0..255, got {value}")


def _open(args: argparse.Namespace, timeout_s: float = 1.5, retries: int = 3) -> VehicleLink:
    from mission.link.results import RetryPolicy
    from mission.link.vehicle_link import open_vehicle_link

    return open_vehicle_link(
        args.connect,
        target_system=args.target_system,
        target_component=args.target_component,
        policy=RetryPolicy(timeout_s=timeout_s, retries=retries),
        heartbeat_timeout_s=args.heartbeat_timeout_s,
    )


def _fail(action: str, exc: Exception) -> int:
    print(f"gcs-planner: {action} failed: {exc}", file=sys.stderr)
    return EXIT_FAILURE


def _number(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def state_line(state: VehicleState) -> str:
    """One human line: autopilot, arming, mode, position, speed, mission, battery, fence."""
    armed = {True: "armed", False: "disarmed", None: "?"}[state.armed]
    parts = [f"{state.autopilot or '?'}/{state.vehicle_type or '?'}", armed, state.mode or "?"]
    if state.position is not None:
        p = state.position
        parts.append(f"{p.lat_deg:.7f},{p.lon_deg:.7f} alt {p.alt_amsl_m:.1f} m "
                     f"(rel {p.alt_rel_m:.1f})")  # fmt: skip
    if state.velocity_m_s is not None:
        v = state.velocity_m_s
        ground_m_s = (v.north**2 + v.east**2) ** 0.5
        parts.append(f"{ground_m_s:.1f} m/s hdg {_number(state.heading_deg, '.0f')}")
    m = state.mission
    total = "?" if m.total is None else str(m.total)
    parts.append(f"wp {_number(m.current_seq, 'd')}/{total} {m.state}")
    b = state.battery
    parts.append(f"batt {_number(b.voltage_v, '.2f')} V {_number(b.remaining_pct, 'd')}%")
    parts.append(
        f"fence {'BREACHED' if state.fence.breached else 'ok'} ({state.fence.breach_count})"
    )
    return "  ".join(parts)


def run_monitor(args: argparse.Namespace) -> int:
    _check_link_options(args)
    from mission.link.errors import MissionLinkError

    try:
        link = _open(args)
    except (MissionLinkError, OSError) as exc:
        return _fail("monitor", exc)
    started = time.monotonic()
    try:
        with link:
            while True:
                state = link.state()
                print(_render(state, time.monotonic() - started, args.json), flush=True)
                if not state.connected:
                    age = _number(state.last_heartbeat_s, ".1f")
                    print(f"gcs-planner: monitor: vehicle silent ({age} s since its last "
                          "heartbeat)", file=sys.stderr)  # fmt: skip
                    return EXIT_FAILURE
                elapsed_s = time.monotonic() - started
                if args.duration_s is not None and elapsed_s >= args.duration_s:
                    return EXIT_OK
                time.sleep(min(LINE_PERIOD_S, _left(args.duration_s, elapsed_s)))
    except KeyboardInterrupt:
        return EXIT_OK


def _left(duration_s: float | None, elapsed_s: float) -> float:
    return LINE_PERIOD_S if duration_s is None else max(duration_s - elapsed_s, 0.0)


def _render(state: VehicleState, t_s: float, as_json: bool) -> str:
    if as_json:
        record: dict[str, Any] = {"t_s": round(t_s, 2), **state.to_dict()}
        return json.dumps(record)
    return f"{t_s:6.1f}s  {state_line(state)}"


def run_command(args: argparse.Namespace) -> int:
    if args.action == "set-current":
        if args.seq is None:
            raise BadInputError("N: set-current needs the mission item to fly next, e.g. "
                                "`command set-current 3`")  # fmt: skip
        if not 0 <= args.seq <= 65535:
            raise BadInputError(f"N: must be 0..65535, got {args.seq}")
    elif args.seq is not None:
        raise BadInputError(f"N: only set-current takes an item number, not {args.action}")
    if not 0 <= args.retries <= 100:
        raise BadInputError(f"--retries: must be 0..100, got {args.retries}")
    _check_link_options(args)
    from mission.link.errors import MissionLinkError

    try:
        with _open(args, args.timeout_s, args.retries) as link:
            commander = link.commander()
            outcome = commander.run(args.action, args.seq)
    except (MissionLinkError, OSError) as exc:
        return _fail(f"command {args.action}", exc)
    via = "" if outcome.via == "COMMAND_LONG" else f" (via {outcome.via})"
    print(f"{args.action}: {outcome.result_name}{via} ({outcome.command_name}, "
          f"{outcome.attempts} sent, {outcome.duration_s:.2f} s)")  # fmt: skip
    return EXIT_OK
