"""Entry point of the `gcs-planner` command (the console script calls `main`).

Kept tiny on purpose: everything else is imported inside `main`'s `try`, so that Ctrl-C at any
instant, even while the modules load, ends with "interrupted" and exit 130, never a traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

EXIT_INTERRUPTED = 130  # gcs_planner.cli.errors.EXIT_INTERRUPTED, not imported: see above


def main(argv: Sequence[str] | None = None) -> int:
    try:
        from gcs_planner.cli.app import run

        return run(argv)
    except KeyboardInterrupt:
        return _interrupted()


def _interrupted() -> int:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the exit
    print("gcs-planner: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED
