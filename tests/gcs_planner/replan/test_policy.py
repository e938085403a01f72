"""The infeasible policy: what each setting commands."""

from __future__ import annotations

import pytest

from gcs_planner.replan.policy import InfeasiblePolicy, apply_policy, parse_policy


class RecordingCommander:
    def __init__(self) -> None:
        self.sent: list[str] = []

    def run(self, action: str, seq: int | None = None) -> object:
        self.sent.append(action)
        return None


@pytest.mark.parametrize(("policy", "sent"), [("hold", ["hold"]), ("rtl", ["rtl"]),
                                              ("continue", [])])  # fmt: skip
def test_each_policy_commands_what_it_names(policy: str, sent: list[str]) -> None:
    commander = RecordingCommander()
    assert apply_policy(parse_policy(policy), commander) == policy
    assert commander.sent == sent


def test_the_default_is_hold_and_unknown_names_are_refused() -> None:
    assert parse_policy(" HOLD ") is InfeasiblePolicy.HOLD
    with pytest.raises(ValueError, match="hold, rtl, continue"):
        parse_policy("land")
