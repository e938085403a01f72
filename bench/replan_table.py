"""One flight of `bench/replan.py` and the markdown table of many.

Per profile and link loss the `replan` cell states its reaction distance: the largest reaction
distance of its flights. Each row counts success over all its flights and over those announced
at or beyond the stated reaction distance of the same profile and loss (for the baselines: the
ArduPilot `replan` cell's, on the same scenarios).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from gcs_planner.replan.conflict import Cylinder
from mission.link.replace import DEADLINE_HOLD


@dataclass
class Run:
    profile: str
    loss: float
    mode: str  # "replan", "none" (no re-plan), "naive"
    seed: int
    threat: Cylinder
    outcome: str = ""
    reason: str = ""
    procedure: list[str] = field(default_factory=list)
    entered: bool = False
    clearance_m: float | None = None
    outside_fence: bool = False
    reached: bool = False
    announce_m: float | None = None
    position_age_s: float | None = None
    active_s: float | None = None
    flown_m: float | None = None
    planned_m: float | None = None
    reaction_m: float | None = None
    error: str = ""

    @property
    def success(self) -> bool:
        return not self.entered and not self.outside_fence and self.reached

    def as_dict(self) -> dict[str, Any]:
        return asdict(self) | {"success": self.success}


def stated_reaction_m(runs: list[Run], profile: str, loss: float) -> float | None:
    """The reaction distance the bench states for `profile` at `loss`: its largest."""
    values = [r.reaction_m for r in runs if (r.profile, r.loss, r.mode) == (profile, loss,
              "replan") and r.reaction_m is not None]  # fmt: skip
    return max(values) if values else None


def _pct(values: list[float], q: float, digits: int = 2) -> str:
    if not values:
        return "-"
    return f"{float(np.percentile(values, q)):.{digits}f}"


def _announced_beyond(group: list[Run], stated: float | None) -> str:
    if stated is None:
        return "-"
    beyond = [r for r in group if r.announce_m is not None and r.announce_m >= stated]
    return f"{sum(r.success for r in beyond)}/{len(beyond)}"


def table(runs: list[Run]) -> str:
    lines = ["| profile | loss | mode | runs | rerouted / not needed / infeasible / failed | "
             "deadline holds | success | entered threat | request -> active p50 / p95 (s) | "
             "announce distance min / p50 (m) | reaction distance p50 / p95 / stated (m) | "
             "success, announced >= stated |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    cells = {(r.profile, r.loss, r.mode) for r in runs}
    keys = sorted(cells, key=lambda k: (k[2] != "replan", k))
    for profile, loss, mode in keys:
        group = [r for r in runs if (r.profile, r.loss, r.mode) == (profile, loss, mode)]
        outcomes = ("rerouted", "not_needed", "infeasible", "failed")
        counts = " / ".join(str(sum(r.outcome == o for r in group)) for o in outcomes)
        deadline = str(sum(DEADLINE_HOLD in r.procedure for r in group))
        if mode != "replan":
            counts = "-" if mode == "none" else counts
            deadline = "-"
        stated = stated_reaction_m(runs, profile, loss)
        if stated is None:
            stated = stated_reaction_m(runs, "ardupilot", loss)
        active = [r.active_s for r in group if r.active_s is not None]
        announce = [r.announce_m for r in group if r.announce_m is not None]
        reaction = [r.reaction_m for r in group if r.reaction_m is not None]
        stated_text = "-" if mode != "replan" or stated is None else f"{stated:.0f}"
        lines.append(
            f"| {profile} | {loss:.0%} | {mode} | {len(group)} | {counts} | {deadline} | "
            f"{sum(r.success for r in group)}/{len(group)} | "
            f"{sum(r.entered for r in group)}/{len(group)} | "
            f"{_pct(active, 50)} / {_pct(active, 95)} | "
            f"{_pct(announce, 0, 0)} / {_pct(announce, 50, 0)} | "
            f"{_pct(reaction, 50, 0)} / {_pct(reaction, 95, 0)} / {stated_text} | "
            f"{_announced_beyond(group, stated)} |"
        )
    return "\n".join(lines)
