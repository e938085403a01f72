"""Errors that the CLI turns into exit codes."""

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a Ctrl-C


class BadInputError(Exception):
    """The user gave input that cannot be used: the CLI prints the message and exits with 2."""
