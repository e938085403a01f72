"""`gcs-planner mock-autopilot`: a SITL-free vehicle on a real socket, until interrupted.

Exit codes: 0 stopped by SIGINT/SIGTERM, 1 the socket could not be opened (e.g. the port is
taken: a port has one listener), 2 bad input. The mock (and pymavlink) is imported by the
handler.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from gcs_planner.cli.arguments import Subparsers, add_command, choice, positive_float
from gcs_planner.cli.choices import AUTOPILOTS
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError

if TYPE_CHECKING:
    from mission.mock import MockAutopilot


def register(subparsers: Subparsers) -> None:
    mock = add_command(
        subparsers,
        "mock-autopilot",
        "run a mock vehicle until interrupted",
        "Run a mock ArduPilot or PX4 vehicle that speaks the MAVLink mission protocol on a real "
        "socket,\nwith seeded link faults. It prints the URL to connect with; Ctrl-C or SIGTERM "
        "stops it.",
    )
    mock.add_argument(
        "--listen",
        required=True,
        metavar="URL",
        help="udpin:HOST:PORT or udp:HOST:PORT (port 0: a free one), tcpin:HOST:PORT",
    )
    mock.add_argument(
        "--profile",
        type=choice,
        choices=AUTOPILOTS,
        default="ardupilot",
        help="whose mission-protocol behaviour and quirks to mimic",
    )
    mock.add_argument("--system-id", type=int, default=1, help="its MAVLink system id (1..255)")
    mock.add_argument("--home", default=None, help="LAT,LON,ALT home (deg, deg, m AMSL)")
    mock.add_argument("--capacity", type=int, default=700, help="most items it stores")
    mock.add_argument(
        "--state", type=Path, default=None, help="FILE.waypoints it loads at start and keeps"
    )
    mock.add_argument(
        "--loss", type=float, default=0.0, help="drop probability, each direction (0..1)"
    )
    mock.add_argument("--duplicate", type=float, default=0.0, help="duplicate probability (0..1)")
    mock.add_argument("--reorder", type=float, default=0.0, help="reorder probability (0..1)")
    mock.add_argument("--latency-ms", type=float, default=0.0, help="added delay, each direction")
    mock.add_argument(
        "--reject", default=None, help="refuse uploads: NO_SPACE, DENIED, ... or NO_ANSWER"
    )
    mock.add_argument(
        "--seed", type=int, default=None, help="seed of the fault generator (default: random)"
    )
    mock.add_argument(
        "--speedup", type=positive_float, default=1.0, metavar="K",
        help="simulated flight time runs K times faster than the wall clock",
    )  # fmt: skip
    mock.add_argument(
        "--cruise-m-s", type=positive_float, default=12.0,
        help="speed until the mission's DO_CHANGE_SPEED",
    )  # fmt: skip
    mock.add_argument(
        "--track", type=Path, default=None, metavar="FILE.csv",
        help="write the flown track (t_s, lat_deg, lon_deg, alt_amsl_m, mode, current_seq)",
    )  # fmt: skip
    mock.add_argument("--verbose", action="store_true", help="log every message (debug)")
    mock.set_defaults(handler=run_mock)


def _parse_home(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        lat_deg, lon_deg, alt_m = (float(p) for p in parts)
    except ValueError as exc:
        raise BadInputError(f"--home: expected LAT,LON,ALT numbers, got {text!r}") from exc
    if not (-90 <= lat_deg <= 90 and -180 <= lon_deg <= 180):
        raise BadInputError(f"--home: latitude/longitude out of range in {text!r}")
    return lat_deg, lon_deg, alt_m


def _mock_from_args(args: argparse.Namespace) -> MockAutopilot:
    from mission.formats import MissionFormatError, mission_format
    from mission.link.urls import parse_url
    from mission.mock import DEFAULT_HOME, MockAutopilot, parse_reject

    try:
        parse_url(args.listen)
    except ValueError as exc:
        raise BadInputError(f"--listen: {exc}") from exc
    home = _parse_home(args.home)
    if args.track is not None and not args.track.parent.is_dir():
        raise BadInputError(f"--track: folder {args.track.parent} does not exist")
    if args.state is not None:
        try:
            mission_format(args.state)
        except MissionFormatError as exc:
            raise BadInputError(f"--state: {exc}") from exc
    try:
        reject = parse_reject(args.reject) if args.reject is not None else None
    except ValueError as exc:
        raise BadInputError(f"--reject: {exc}") from exc
    try:
        return MockAutopilot(
            args.listen,
            profile=args.profile,
            system_id=args.system_id,
            capacity=args.capacity,
            state_path=args.state,
            loss=args.loss,
            duplicate=args.duplicate,
            reorder=args.reorder,
            latency_ms=args.latency_ms,
            reject=reject,
            seed=args.seed,
            home=home if home is not None else DEFAULT_HOME,
            speedup=args.speedup,
            cruise_m_s=args.cruise_m_s,
            track_path=args.track,
        )
    except (ValueError, MissionFormatError) as exc:
        raise BadInputError(f"mock-autopilot: {exc}") from exc


def _where(autopilot: MockAutopilot, listen: str) -> str:
    from mission.link.urls import parse_url

    try:
        host, port = autopilot.address
    except RuntimeError:
        return listen
    scheme = parse_url(listen)[0].split(":")[0]  # udp: is udpin:
    return f"{scheme}:{host}:{port} (connect with {autopilot.connect_url})"


def run_mock(args: argparse.Namespace) -> int:
    from mission.link import MissionLinkError

    if args.verbose:
        logging.basicConfig(level=logging.DEBUG, format="%(asctime)s %(message)s")
    autopilot = _mock_from_args(args)
    stop = threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            autopilot.start()
        except (MissionLinkError, OSError) as exc:
            print(f"gcs-planner: mock-autopilot failed: {exc}", file=sys.stderr)
            return EXIT_FAILURE
        name = f"mock autopilot ({autopilot.profile.name}, system {args.system_id})"
        print(f"{name} listening on {_where(autopilot, args.listen)}", flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        autopilot.stop()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    print("mock autopilot stopped", flush=True)
    return EXIT_OK
