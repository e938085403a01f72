"""What the service does with a vehicle when no safe path exists
(`GCS_PLANNER_REPLAN_ON_INFEASIBLE`): `hold` (default) stops it where it is, `rtl` sends it
home, `continue` leaves it on its mission (the operator takes over)."""

from __future__ import annotations

from enum import StrEnum
from typing import Protocol


class InfeasiblePolicy(StrEnum):
    HOLD = "hold"
    RTL = "rtl"
    CONTINUE = "continue"


class Commander(Protocol):
    """What the policy needs of `mission.link.actions.VehicleCommander`."""

    def run(self, action: str, seq: int | None = None) -> object: ...


def parse_policy(text: str) -> InfeasiblePolicy:
    """ValueError naming the choices for anything else."""
    try:
        return InfeasiblePolicy(text.strip().lower())
    except ValueError:
        names = ", ".join(policy.value for policy in InfeasiblePolicy)
        raise ValueError(f"must be one of {names}, got {text!r}") from None


def apply_policy(policy: InfeasiblePolicy, commander: Commander) -> str:
    """Command the vehicle as `policy` says; what was done ("hold", "rtl" or "continue").
    Raises what the commander raises when the vehicle refuses or does not answer."""
    if policy == InfeasiblePolicy.CONTINUE:
        return policy.value
    commander.run(policy.value)
    return policy.value
