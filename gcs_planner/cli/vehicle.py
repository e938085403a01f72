"""`upload`, `download` and `clear`: missions to and from a MAVLink vehicle.

Exit codes: 0 done (an upload only when the read-back matched), 1 the vehicle or the link
failed (the cause in one line), 2 bad input. The link modules are imported by the handlers.

A mission file's home row (seq 0) goes to ArduPilot as seq 0 and is not sent to PX4, which has
no home item; `download` puts a home row back in front of a PX4 mission. `--autopilot` says
which the vehicle is (default: what its heartbeat says).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from gcs_planner.cli.arguments import Subparsers, add_command, choice
from gcs_planner.cli.choices import AUTOPILOTS, MISSION_TYPES
from gcs_planner.cli.errors import EXIT_FAILURE, EXIT_OK, BadInputError
from gcs_planner.cli.progress import UploadBar

if TYPE_CHECKING:
    from mission.items import MissionItem
    from mission.link import MissionClient

T = TypeVar("T")
URL_HELP = "udpout:HOST:PORT (to a listening vehicle or mock), udpin:/udp:HOST:PORT (listen), "
URL_HELP += "tcp:HOST:PORT, tcpin:HOST:PORT or DEVICE,BAUD"
LISTEN_HINT = (
    " (a udpin:/udp: link listens and waits for the vehicle to send first; to reach a vehicle "
    "or mock autopilot that listens, use --connect udpout:HOST:PORT)"
)


def register(subparsers: Subparsers) -> None:
    up = add_command(
        subparsers,
        "upload",
        "upload a .waypoints/.plan file and verify it",
        "Upload a mission file to a vehicle with the MAVLink mission protocol, then read it "
        "back and compare\nit item by item. Exit 0 uploaded and verified, 1 refused or timed "
        "out, 2 bad input.",
    )
    up.add_argument("file", metavar="FILE", type=Path, help="mission file (.waypoints or .plan)")
    up.add_argument(
        "--fence",
        type=Path,
        metavar="FILE",
        help="also upload this geofence (.waypoints items, or a .plan's geoFence) as the "
        "fence list",
    )
    up.add_argument(
        "--rally",
        type=Path,
        metavar="FILE",
        help="also upload these rally points (.waypoints items, or a .plan's rallyPoints) as "
        "the rally list",
    )
    _link_options(up)
    _autopilot_option(up)
    up.add_argument("--no-verify", action="store_true", help="skip the read-back comparison")
    up.set_defaults(handler=run_upload)

    down = add_command(
        subparsers,
        "download",
        "download the vehicle's mission to a file",
        "Read the vehicle's mission (or fence, rally list) and write it as .waypoints or .plan.",
    )
    _link_options(down)
    _autopilot_option(down)
    down.add_argument(
        "--out", type=Path, required=True, help="file to write (.waypoints or .plan, by extension)"
    )
    down.set_defaults(handler=run_download)

    clear = add_command(
        subparsers,
        "clear",
        "clear the vehicle's mission",
        "Clear the vehicle's mission (or fence, rally list) with MISSION_CLEAR_ALL.",
    )
    _link_options(clear)
    clear.set_defaults(handler=run_clear)


def _link_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--connect", required=True, metavar="URL", help=URL_HELP)
    parser.add_argument(
        "--target-system", type=int, default=1, help="MAVLink system id of the vehicle (0..255)"
    )
    parser.add_argument(
        "--target-component",
        type=int,
        default=1,
        help="MAVLink component id of the autopilot (0..255)",
    )
    parser.add_argument("--timeout-s", type=float, default=1.5, help="per-message timeout, seconds")
    parser.add_argument(
        "--retries", type=int, default=5, help="re-sends of one message before giving up"
    )
    parser.add_argument(
        "--heartbeat-timeout-s",
        type=float,
        default=5.0,
        help="how long to wait for the vehicle's first heartbeat, seconds",
    )
    parser.add_argument(
        "--mission-type",
        type=choice,
        choices=MISSION_TYPES,
        default="mission",
        help="which of the vehicle's lists",
    )


def _autopilot_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--autopilot",
        type=choice,
        choices=("auto", *AUTOPILOTS),
        default="auto",
        help="the vehicle's firmware: ardupilot gets the file's home row as seq 0, px4 (no "
        "home item) the mission without it; auto: as the vehicle's heartbeat says",
    )


def _profile(args: argparse.Namespace, client: MissionClient) -> str | None:
    """The --autopilot choice (None: from the heartbeat); warns when the heartbeat disagrees."""
    profile: str | None = None if args.autopilot == "auto" else args.autopilot
    mismatch = client.profile_mismatch(profile)
    if mismatch is not None:
        print(f"gcs-planner: warning: {mismatch} (as --autopilot says)", file=sys.stderr)
    return profile


def _checked(name: str, value: T, ok: Callable[[T], bool], reason: str) -> T:
    if not ok(value):
        raise BadInputError(f"{name}: {reason}, got {value}")
    return value


def _open(args: argparse.Namespace) -> MissionClient:
    """Validate the link options, connect. Raises BadInputError or MissionLinkError."""
    from mission.link import connect
    from mission.link.urls import parse_url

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


def _fail(action: str, exc: Exception, url: str | None = None) -> int:
    from mission.link import ConnectionFailedError
    from mission.link.urls import is_listening

    hint = ""
    if url is not None and isinstance(exc, ConnectionFailedError) and is_listening(url):
        hint = LISTEN_HINT if "heartbeat" in str(exc) else ""
    print(f"gcs-planner: {action} failed: {exc}{hint}", file=sys.stderr)
    return EXIT_FAILURE


def _mission_type(args: argparse.Namespace) -> int:
    from mission.items import MissionType

    return int(MissionType[args.mission_type.upper()])


def _load(
    option: str, path: Path, loader: Callable[[Path], list[MissionItem]]
) -> list[MissionItem]:
    from mission.formats import MissionFormatError

    try:
        return loader(path)
    except FileNotFoundError as exc:
        raise BadInputError(f"{option}: {path} does not exist") from exc
    except OSError as exc:
        raise BadInputError(f"{option}: cannot read {path}: {exc.strerror or exc}") from exc
    except MissionFormatError as exc:
        raise BadInputError(f"{option}: {path}: {exc}") from exc


def _upload_parts(args: argparse.Namespace) -> list[tuple[str, int, list[MissionItem]]]:
    """(part name, mission_type, items) for FILE, --fence and --rally, all read and checked
    before any link is opened."""
    from mission.formats import load_mission_file
    from mission.formats.fence_files import load_fence_file, load_rally_file
    from mission.items import MissionType

    extra = [(opt, p) for opt, p in (("--fence", args.fence), ("--rally", args.rally)) if p]
    if extra and args.mission_type != "mission":
        raise BadInputError(f"{extra[0][0]}: goes beside a mission FILE (--mission-type mission)")
    parts = [(args.mission_type, _mission_type(args), _load("FILE", args.file, load_mission_file))]
    if args.fence is not None:
        parts.append(("fence", MissionType.FENCE, _load("--fence", args.fence, load_fence_file)))
    if args.rally is not None:
        parts.append(("rally", MissionType.RALLY, _load("--rally", args.rally, load_rally_file)))
    return parts


def run_upload(args: argparse.Namespace) -> int:
    """Upload each part with its mission_type, in order, verifying each by read-back; stop at
    the first that fails and say which parts the vehicle holds."""
    from mission.link import MissionLinkError

    parts = _upload_parts(args)
    names = [name for name, _, _ in parts]
    bar = UploadBar(sys.stderr)
    done: list[str] = []
    try:
        with _open(args) as client:
            profile = _profile(args, client)
            for name, mission_type, items in parts:
                result = client.upload(
                    items,
                    mission_type=mission_type,
                    verify=not args.no_verify,
                    progress=bar,
                    home_row=True,
                    profile=profile,
                )
                done.append(name)
                skipped = f", seq {list(result.skipped_seqs)} not compared"
                check = "verified by read-back" if result.verified else "not verified"
                check += skipped if result.skipped_seqs else ""
                if result.home_row_dropped:
                    check += ", the home row not sent (PX4 has no home item)"
                print(
                    f"{name + ': ' if len(parts) > 1 else ''}uploaded {result.items_sent} items "
                    f"to system {args.target_system} in {result.duration_s:.2f} s "
                    f"({result.retries} re-sends), {check}"
                )
    except (MissionLinkError, OSError) as exc:
        bar.close()
        action = "upload"
        if len(parts) > 1:
            failed, left = names[len(done)], names[len(done) + 1 :]
            action = f"upload of the {failed} (verified: {', '.join(done) or 'none'}; not sent: "
            action += f"{', '.join(left) or 'none'})"
        return _fail(action, exc, args.connect)
    return EXIT_OK


def run_download(args: argparse.Namespace) -> int:
    from mission.formats import MissionFormatError, mission_format, save_mission_file
    from mission.link import MissionLinkError

    try:
        mission_format(args.out)
    except MissionFormatError as exc:
        raise BadInputError(f"--out: {exc}") from exc
    if not args.out.parent.is_dir():
        raise BadInputError(f"--out: folder {args.out.parent} does not exist")
    try:
        with _open(args) as client:
            profile = _profile(args, client)
            result = client.download(_mission_type(args), home_row=True, profile=profile)
            chosen = client.mission_profile(profile)
    except (MissionLinkError, OSError) as exc:
        return _fail("download", exc, args.connect)
    save_mission_file(args.out, result.items)
    added = args.mission_type == "mission" and chosen is not None and not chosen.home_item_uploaded
    note = " (a placeholder home row in front: PX4 has no home item)" if added else ""
    print(f"downloaded {len(result.items)} items to {args.out} in {result.duration_s:.2f} s{note}")
    return EXIT_OK


def run_clear(args: argparse.Namespace) -> int:
    from mission.link import MissionLinkError

    try:
        with _open(args) as client:
            client.clear(_mission_type(args))
    except (MissionLinkError, OSError) as exc:
        return _fail("clear", exc, args.connect)
    print(f"cleared the {args.mission_type} list of system {args.target_system}")
    return EXIT_OK
