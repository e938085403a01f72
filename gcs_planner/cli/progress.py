"""Progress bars on a terminal (stderr): silent when stderr is not a TTY (logs, pipes, tests)."""

from __future__ import annotations

from typing import TextIO

BAR_WIDTH = 30


def bar(done: int, total: int) -> str:
    filled = int(BAR_WIDTH * done / total) if total > 0 else BAR_WIDTH
    return "#" * filled + "." * (BAR_WIDTH - filled)


class ProgressBar:
    """The planner's bar: `[####....] 120/200 best 19,831.0`."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.enabled = stream.isatty()

    def __call__(self, iteration: int, iterations: int, best_cost: float) -> None:
        if not self.enabled:
            return
        self.stream.write(f"\r[{bar(iteration, iterations)}] {iteration}/{iterations} "
                          f"best {best_cost:,.1f}")  # fmt: skip
        if iteration == iterations:
            self.stream.write("\n")
        self.stream.flush()


class UploadBar:
    """An upload's bar: `[####....] item 12/40, 3 re-sends`, then the read-back line."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.enabled = stream.isatty()
        self.finished = False

    def __call__(self, requested: int, total: int, resends: int) -> None:
        if not self.enabled or self.finished:
            return
        self.stream.write(f"\r[{bar(requested, total)}] item {requested}/{total}, "
                          f"{resends} re-sends")  # fmt: skip
        if requested >= total:
            self.stream.write("\naccepted; reading the mission back to verify it\n")
            self.finished = True
        self.stream.flush()

    def close(self) -> None:
        """End the line of a transfer that stopped before the vehicle accepted it."""
        if self.enabled and not self.finished:
            self.stream.write("\n")
            self.stream.flush()
            self.finished = True
