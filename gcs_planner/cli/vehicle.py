"""`upload`, `download`, `clear` and `mock-autopilot`: missions to and from a MAVLink vehicle.

Exit codes: 0 done (an upload only when the read-back matched), 1 the vehicle or the link
failed (the cause in one line), 2 bad input.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, TypeVar

from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from mission.formats import MissionFormatError, load_mission_file, mission_format, save_mission_file
from mission.items import MissionType
from mission.link import MissionClient, MissionLinkError, connect
from mission.link.urls import parse_url
from mission.mock.profiles import PROFILES

if TYPE_CHECKING:
    from mission.mock import MockAutopilot

T = TypeVar("T")
MISSION_TYPES = {
    "mission": MissionType.MISSION,
    "fence": MissionType.FENCE,
    "rally": MissionType.RALLY,
}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    up = subparsers.add_parser("upload", help="upload a .waypoints/.plan file and verify it")
    up.add_argument("file", metavar="FILE", type=Path, help="mission file (.waypoints or .plan)")
    _link_options(up)
    up.add_argument("--no-verify", action="store_true", help="skip the read-back comparison")
    up.set_defaults(handler=run_upload)

    down = subparsers.add_parser("download", help="download the vehicle's mission to a file")
    _link_options(down)
    down.add_argument("--out", type=Path, required=True, help="file to write (.waypoints/.plan)")
    down.set_defaults(handler=run_download)

    clear = subparsers.add_parser("clear", help="clear the vehicle's mission")
    _link_options(clear)
    clear.set_defaults(handler=run_clear)

    mock = subparsers.add_parser("mock-autopilot", help="run a mock vehicle until interrupted")
    mock.add_argument("--listen", required=True, help="e.g. udpin:127.0.0.1:14550 (port 0: free)")
    mock.add_argument("--profile", choices=sorted(PROFILES), default="ardupilot")
    mock.add_argument("--system-id", type=int, default=1)
    mock.add_argument("--home", default=None, help="LAT,LON,ALT (deg, deg, m AMSL)")
    mock.add_argument("--capacity", type=int, default=700, help="most items it stores")
    mock.add_argument("--state", type=Path, default=None, help="FILE.waypoints it loads and keeps")
    mock.add_argument("--loss", type=float, default=0.0, help="drop probability, each direction")
    mock.add_argument("--duplicate", type=float, default=0.0, help="duplicate probability")
    mock.add_argument("--reorder", type=float, default=0.0, help="reorder probability")
    mock.add_argument("--latency-ms", type=float, default=0.0, help="delay, each direction")
    mock.add_argument("--reject", default=None, help="refuse uploads: NO_SPACE, DENIED, ...")
    mock.add_argument("--seed", type=int, default=None, help="seed of the fault generator")
    mock.add_argument("--verbose", action="store_true", help="log every message (debug)")
    mock.set_defaults(handler=run_mock)


def _link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--connect", required=True, help="udpout:HOST:PORT, tcp:..., DEVICE,BAUD")
    parser.add_argument("--target-system", type=int, default=1)
    parser.add_argument("--target-component", type=int, default=1)
    parser.add_argument("--timeout-s", type=float, default=1.5, help="per-message timeout")
    parser.add_argument("--retries", type=int, default=5, help="re-sends before giving up")
    parser.add_argument("--heartbeat-timeout-s", type=float, default=5.0)
    parser.add_argument("--mission-type", choices=sorted(MISSION_TYPES), default="mission")


def _checked(name: str, value: T, ok: Callable[[T], bool], reason: str) -> T:
    if not ok(value):
        raise BadInputError(f"{name}: {reason}, got {value}")
    return value


def _open(args: argparse.Namespace) -> MissionClient:
    """Validate the link options, connect. Raises BadInputError or MissionLinkError."""
    try:
        parse_url(args.connect)
    except ValueError as exc:
        raise BadInputError(f"--connect: {exc}") from exc
    _checked("--target-system", args.target_system, lambda v: 0 <= v <= 255, "must be 0..255")
    _checked("--target-component", args.target_component, lambda v: 0 <= v <= 255, "0..255")
    _checked("--timeout-s", args.timeout_s, lambda v: v > 0, "must be > 0")
    _checked("--retries", args.retries, lambda v: 0 <= v <= 100, "must be 0..100")
    _checked("--heartbeat-timeout-s", args.heartbeat_timeout_s, lambda v: v > 0, "must be > 0")
    return connect(
        args.connect,
        target_system=args.target_system,
        target_component=args.target_component,
        timeout_s=args.timeout_s,
        retries=args.retries,
        heartbeat_timeout_s=args.heartbeat_timeout_s,
    )


def _fail(action: str, exc: Exception) -> int:
    print(f"gcs-planner: {action} failed: {exc}", file=sys.stderr)
    return EXIT_FAILURE


def run_upload(args: argparse.Namespace) -> int:
    try:
        items = load_mission_file(args.file)
    except FileNotFoundError as exc:
        raise BadInputError(f"FILE: {args.file} does not exist") from exc
    except (OSError, MissionFormatError) as exc:
        raise BadInputError(f"FILE: {exc}") from exc
    mission_type = MISSION_TYPES[args.mission_type]
    try:
        with _open(args) as client:
            result = client.upload(items, mission_type=mission_type, verify=not args.no_verify)
    except (MissionLinkError, OSError) as exc:
        return _fail("upload", exc)
    skipped = f", seq {list(result.skipped_seqs)} not compared" if result.skipped_seqs else ""
    check = f"verified by read-back{skipped}" if result.verified else "not verified"
    print(
        f"uploaded {result.items_sent} items to system {args.target_system} in "
        f"{result.duration_s:.2f} s ({result.retries} re-sends), {check}"
    )
    return EXIT_OK


def run_download(args: argparse.Namespace) -> int:
    try:
        mission_format(args.out)
    except MissionFormatError as exc:
        raise BadInputError(f"--out: {exc}") from exc
    if not args.out.parent.is_dir():
        raise BadInputError(f"--out: folder {args.out.parent} does not exist")
    try:
        with _open(args) as client:
            result = client.download(MISSION_TYPES[args.mission_type])
    except (MissionLinkError, OSError) as exc:
        return _fail("download", exc)
    save_mission_file(args.out, result.items)
    print(f"downloaded {len(result.items)} items to {args.out} in {result.duration_s:.2f} s")
    return EXIT_OK


def run_clear(args: argparse.Namespace) -> int:
    try:
        with _open(args) as client:
            client.clear(MISSION_TYPES[args.mission_type])
    except (MissionLinkError, OSError) as exc:
        return _fail("clear", exc)
    print(f"cleared the {args.mission_type} list of system {args.target_system}")
    return EXIT_OK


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
    from mission.mock import DEFAULT_HOME, MockAutopilot, parse_reject  # imports pymavlink

    try:
        parse_url(args.listen)
    except ValueError as exc:
        raise BadInputError(f"--listen: {exc}") from exc
    home = _parse_home(args.home)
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
        )
    except (ValueError, MissionFormatError) as exc:
        raise BadInputError(f"mock-autopilot: {exc}") from exc


def run_mock(args: argparse.Namespace) -> int:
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
            return _fail("mock-autopilot", exc)
        try:
            host, port = autopilot.address
            where = (
                f"{args.listen.split(':')[0]}:{host}:{port} (connect with {autopilot.connect_url})"
            )
        except RuntimeError:
            where = args.listen
        name = f"mock autopilot ({autopilot.profile.name}, system {args.system_id})"
        print(f"{name} listening on {where}", flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        autopilot.stop()
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    print("mock autopilot stopped", flush=True)
    return EXIT_OK
