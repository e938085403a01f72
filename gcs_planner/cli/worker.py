"""`gcs-planner worker`: a plan worker of scale-out mode (Celery on Redis), on any machine that
reaches the database and the broker.

Settings come from `GCS_PLANNER_*` environment variables, as for `serve`: the broker
(`GCS_PLANNER_BROKER_URL`, required), the database (`GCS_PLANNER_DATABASE_URL`), the key
prefix, the lease. Bad settings, no broker URL or a database that cannot be opened exit 2.
"""

from __future__ import annotations

import argparse
import re

from gcs_planner.cli.arguments import Subparsers, add_command, choice, positive_int
from gcs_planner.cli.choices import LOG_LEVELS
from gcs_planner.cli.errors import BadInputError

MAX_CONCURRENCY = 64
_QUEUE_NAME = re.compile(r"^[A-Za-z0-9_.:-]{1,200}$")


def register(subparsers: Subparsers) -> None:
    parser = add_command(
        subparsers,
        "worker",
        "run a plan worker (scale-out mode: Celery on Redis)",
        "Run plans from the broker's plans queue in worker processes (GCS_PLANNER_BROKER_URL, "
        "GCS_PLANNER_DATABASE_URL; docs/service.md).\nExit 2 on bad settings or without a "
        "broker URL.",
    )
    parser.add_argument(
        "--concurrency",
        type=positive_int,
        help="plan processes (default: GCS_PLANNER_WORKERS, 1)",
    )
    parser.add_argument(
        "--queues",
        metavar="Q,...",
        help="queues to take plans from (default: the deployment's plans queue, <prefix>.plans)",
    )
    parser.add_argument(
        "--log-level", type=choice, choices=LOG_LEVELS, default="info", help="the log's level"
    )
    parser.set_defaults(handler=run)


def parse_queues(text: str | None, default: str) -> list[str]:
    if text is None:
        return [default]
    queues = [name.strip() for name in text.split(",") if name.strip()]
    if not queues:
        raise BadInputError("--queues: name at least one queue")
    for name in queues:
        if not _QUEUE_NAME.match(name):
            raise BadInputError(f"--queues: {name!r} is not a queue name (letters, digits, _.:-)")
    return queues


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from gcs_planner.cli.serve import check_database
    from gcs_planner.core.config import Settings

    try:
        settings = Settings()
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(part) for part in first["loc"])
        raise BadInputError(f"setting {field}: {first['msg']}") from None
    if settings.broker_url is None:
        raise BadInputError(
            "GCS_PLANNER_BROKER_URL is not set: a worker takes its plans from the broker "
            "(redis://host:6379/0)"
        )
    concurrency = args.concurrency if args.concurrency is not None else settings.workers
    if concurrency > MAX_CONCURRENCY:
        raise BadInputError(f"--concurrency {concurrency}: at most {MAX_CONCURRENCY}")
    from gcs_planner.distributed.names import Names

    queues = parse_queues(args.queues, Names(settings.redis_prefix).plans_queue)
    database_name = check_database(settings.database)

    from gcs_planner.distributed.worker_node import run_worker

    print(f"gcs-planner: plan worker on {', '.join(queues)} (db {database_name})", flush=True)
    return run_worker(settings, concurrency, queues, args.log_level)
