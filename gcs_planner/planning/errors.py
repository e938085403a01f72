"""The planning core's one error type: a scenario that cannot be planned, naming the field."""

from __future__ import annotations

INVALID_SCENARIO = "invalid_scenario"
INVALID_START = "invalid_start"
INVALID_GOAL = "invalid_goal"


class ScenarioError(ValueError):
    """A scenario (or its terrain) that cannot be used.

    `field` is a dotted path into the scenario ("start.agl_m", "threats[2].radius_m", "terrain"),
    `reason` says what is wrong, and `status` is the plan status it maps to
    (`invalid_scenario`, `invalid_start` or `invalid_goal`). `str(error)` is "field: reason".
    """

    def __init__(self, field: str, reason: str, status: str = INVALID_SCENARIO) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
        self.status = status

    def __reduce__(self) -> tuple[type[ScenarioError], tuple[str, str, str]]:
        return (ScenarioError, (self.field, self.reason, self.status))
