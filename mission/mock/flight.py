"""An I/O-free multirotor that flies a mission, driven by a simulated clock (`step(dt_s)`).

What it does, in simulated seconds:
- `start_mission()` / `resume()` fly the mission from the current item: `NAV_TAKEOFF` climbs
  vertically to its altitude; `NAV_WAYPOINT`/`NAV_SPLINE_WAYPOINT` fly a straight 3-D leg at the
  speed of the last `DO_CHANGE_SPEED` (else the cruise speed) and are reached inside their
  acceptance radius (param2, else the config's), then held for param1 s; `NAV_LOITER_TIME`
  holds param1 s, `NAV_LOITER_UNLIM` forever; `NAV_LAND` flies over its point and descends;
  `NAV_RETURN_TO_LAUNCH` climbs to the RTL altitude, flies home and lands; `DO_JUMP` repeats;
  other commands pass at once. A positioned item flown from the ground climbs first (PX4's
  implicit take-off). Items at lat/lon 0/0 mean "here".
- `hold()` hovers where it is, `rtl()` and `land()` as above, `set_current(seq)` re-targets.
- The world is flat at the home altitude (no terrain database: terrain frames are flown as
  heights above home); touching it ends a landing (event `landed`).
- The mission is read live from a callable each step. With `live_mission` (ArduPilot) an item
  rewritten at the current index restarts that command, and an index past a shortened mission
  finishes the current leg and completes; `mission_replaced` applies PX4's rule (the item
  flagged current, else the old index clamped to the new count).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from mission.items import Frame, MissionItem
from mission.mock.kinematics import Body
from mission.mock.params import seconds, whole

TAKEOFF, WAYPOINT, SPLINE_WAYPOINT, LAND, RTL = 22, 16, 82, 21, 20
LOITER_UNLIM, LOITER_TURNS, LOITER_TIME, NAV_DELAY = 17, 18, 19, 93
DO_JUMP, DO_CHANGE_SPEED = 177, 178
_AMSL_FRAMES = frozenset({Frame.GLOBAL, Frame.GLOBAL_INT})
_MAX_INSTANT_ITEMS = 100  # DO commands passed in one step (a DO_JUMP loop cannot hang us)


class Activity(StrEnum):
    IDLE = "idle"  # on the ground, or hovering where it is (hold, mission complete)
    MISSION = "mission"
    RTL = "rtl"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class FlightConfig:
    cruise_m_s: float = 12.0
    climb_m_s: float = 2.5
    descent_m_s: float = 1.5
    land_m_s: float = 0.7
    acceptance_radius_m: float = 2.0
    rtl_alt_m: float = 15.0  # above home
    takeoff_alt_m: float = 2.5  # least height of an implicit take-off
    first_seq: int = 1  # ArduPilot's seq 0 is home
    live_mission: bool = True

    def __post_init__(self) -> None:
        for name in ("cruise_m_s", "climb_m_s", "descent_m_s", "land_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True, slots=True)
class FlightEvent:
    kind: str  # "reached" (seq) or "landed"
    seq: int | None = None


@dataclass
class _Leg:
    target: tuple[float, float, float]  # lat, lon, alt AMSL
    radius_m: float = 0.0


@dataclass
class _Plan:
    """What the current item or mode still has to fly: legs, then a touchdown or a hold."""

    legs: list[_Leg] = field(default_factory=list)
    touchdown: bool = False
    hold_s: float = 0.0


class FlightSimulator:
    def __init__(
        self,
        home: tuple[float, float, float],
        mission: Callable[[], Sequence[MissionItem]],
        config: FlightConfig | None = None,
    ) -> None:
        self.home = home
        self.mission = mission
        self.config = config or FlightConfig()
        self.body = Body(*home)
        self.landed = True
        self.activity = Activity.IDLE
        self.current_seq = 0
        self.speed_m_s = self.config.cruise_m_s
        self.t_s = 0.0
        self.started = False
        self.complete = False
        self.events: list[FlightEvent] = []
        self._active: MissionItem | None = None
        self._plan: _Plan | None = None
        self._jumps: dict[int, int] = {}

    # -- commands -----------------------------------------------------------------------

    def start_mission(self, first_seq: int = 0) -> None:
        self._jumps.clear()
        self.started, self.complete = True, False
        self._restart_at(max(first_seq, self.config.first_seq))
        self.activity = Activity.MISSION

    def resume(self) -> None:
        if self.complete or not self.started:
            self.start_mission(self.current_seq if not self.complete else 0)
            return
        if self.activity != Activity.MISSION:
            self._restart_at(self.current_seq)
        self.activity = Activity.MISSION

    def hold(self) -> None:
        self.activity, self._plan, self._active = Activity.IDLE, None, None
        self.body.stop()

    def rtl(self) -> None:
        """Climb to the RTL altitude, fly home, land (nothing to do on the ground)."""
        self._active, self.activity = None, Activity.RTL
        if self.landed:
            self._plan = None
            return
        home_lat, home_lon, home_alt = self.home
        alt = max(self.body.alt_amsl_m, home_alt + self.config.rtl_alt_m)
        here = (self.body.lat_deg, self.body.lon_deg, alt)
        self._plan = _Plan([_Leg(here), _Leg((home_lat, home_lon, alt))], touchdown=True)

    def land(self) -> None:
        self._active, self.activity = None, Activity.LAND
        self._plan = None if self.landed else _Plan(touchdown=True)

    def set_current(self, seq: int) -> None:
        self.complete = False
        self._restart_at(seq)

    def mission_replaced(self, items: Sequence[MissionItem]) -> None:
        """PX4: a new mission swapped in whole; fly on from its flagged item or the old index."""
        if not items:
            self.current_seq, self._active, self._plan = 0, None, None
            if self.activity == Activity.MISSION:
                self.hold()
            return
        flagged = next((seq for seq, item in enumerate(items) if item.current), None)
        self.complete = False
        self._restart_at(flagged if flagged is not None else min(self.current_seq, len(items) - 1))

    def drain_events(self) -> list[FlightEvent]:
        events, self.events = self.events, []
        return events

    # -- time ---------------------------------------------------------------------------

    def advance(self, dt_s: float, max_step_s: float = 0.1) -> None:
        """`step` in pieces of at most `max_step_s`."""
        while dt_s > 1e-9:
            piece = min(dt_s, max_step_s)
            self.step(piece)
            dt_s -= piece

    def step(self, dt_s: float) -> None:
        self.t_s += dt_s
        if self.activity == Activity.MISSION:
            self._mission_step(dt_s)
        elif self._plan is not None:  # RTL or LAND
            if self._fly(self._plan, dt_s):
                self._plan = None
        else:
            self.body.stop()

    # -- the mission --------------------------------------------------------------------

    def _restart_at(self, seq: int) -> None:
        self.current_seq, self._active, self._plan = seq, None, None

    def _mission_step(self, dt_s: float) -> None:
        items = self.mission()
        if self.config.live_mission and self._active is not None:
            live = items[self.current_seq] if self.current_seq < len(items) else None
            if live is not None and live != self._active:  # "Auto mission changed, restarted"
                self._restart_at(self.current_seq)
        if self._plan is None and not self._begin(items):
            return
        assert self._plan is not None
        if self._fly(self._plan, dt_s):
            self._finish_item(items)

    def _begin(self, items: Sequence[MissionItem]) -> bool:
        """Pass DO commands up to the next item to fly; False when the mission is over."""
        self.current_seq = max(self.current_seq, self.config.first_seq)
        for _ in range(_MAX_INSTANT_ITEMS):
            if self.current_seq >= len(items):
                self._complete(len(items))
                return False
            item = items[self.current_seq]
            plan = self._plan_for(item)
            if plan is not None:
                self._active, self._plan = item, plan
                return True
            self._do(item)
        return False

    def _do(self, item: MissionItem) -> None:
        """Execute a command that takes no time, and move on."""
        seq = self.current_seq
        if item.command == DO_JUMP:
            remaining = self._jumps.setdefault(seq, whole(item.param2))
            target = whole(item.param1, -1)
            if remaining != 0 and 0 <= target < len(self.mission()):
                self._jumps[seq] = remaining - 1 if remaining > 0 else remaining
                self.current_seq = target
                return
        elif item.command == DO_CHANGE_SPEED and seconds(item.param2) > 0:  # a positive speed
            self.speed_m_s = float(item.param2)
        self.events.append(FlightEvent("reached", seq))
        self.current_seq += 1

    def _finish_item(self, items: Sequence[MissionItem]) -> None:
        self.events.append(FlightEvent("reached", self.current_seq))
        ended = self._active is not None and self._active.command in (LAND, RTL)
        self._active, self._plan = None, None
        if ended or self.current_seq + 1 >= len(items):
            self._complete(len(items))
            return
        self.current_seq += 1
        self._begin(items)

    def _complete(self, count: int) -> None:
        self.complete = True
        self.current_seq = min(self.current_seq, max(count - 1, 0))
        self.activity, self._active, self._plan = Activity.IDLE, None, None
        self.body.stop()

    def _plan_for(self, item: MissionItem) -> _Plan | None:
        """What flying `item` means; None for commands that take no time."""
        here = (self.body.lat_deg, self.body.lon_deg, self.body.alt_amsl_m)
        if item.command == TAKEOFF:
            return _Plan([_Leg((here[0], here[1], max(self._alt_of(item), here[2])))])
        if item.command == RTL:
            self.rtl()
            self.activity = Activity.MISSION
            return self._plan
        if item.command == NAV_DELAY:
            return _Plan(hold_s=seconds(item.param1))
        if item.command not in (WAYPOINT, SPLINE_WAYPOINT, LAND, LOITER_UNLIM, LOITER_TIME,
                                LOITER_TURNS):  # fmt: skip
            return None
        lat, lon = self._position_of(item)
        if item.command == LAND:
            return _Plan([_Leg((lat, lon, here[2]))], touchdown=True)
        target = (lat, lon, self._alt_of(item))
        radius = seconds(item.param2) if item.command == WAYPOINT else 0.0  # metres
        legs = [_Leg(target, radius or self.config.acceptance_radius_m)]
        if self.landed:  # PX4 takes off by itself to fly a mission from the ground
            climb_to = max(target[2], self.home[2] + self.config.takeoff_alt_m)
            legs.insert(0, _Leg((here[0], here[1], climb_to)))
        hold_s = {LOITER_UNLIM: math.inf, LOITER_TIME: seconds(item.param1),
                  WAYPOINT: seconds(item.param1)}.get(item.command, 0.0)  # fmt: skip
        return _Plan(legs, hold_s=hold_s)

    def _position_of(self, item: MissionItem) -> tuple[float, float]:
        if item.x == 0 and item.y == 0:
            return self.body.lat_deg, self.body.lon_deg
        return item.lat_deg, item.lon_deg

    def _alt_of(self, item: MissionItem) -> float:
        if not math.isfinite(item.z):
            return self.body.alt_amsl_m
        if item.frame in _AMSL_FRAMES:
            return float(item.z)
        if item.frame == Frame.MISSION:
            return self.body.alt_amsl_m
        return self.home[2] + float(item.z)  # relative (and terrain: flat world) frames

    # -- flying -------------------------------------------------------------------------

    def _fly(self, plan: _Plan, dt_s: float) -> bool:
        """Advance `plan` by `dt_s`; True when it is done."""
        cfg, body = self.config, self.body
        if plan.legs:
            leg = plan.legs[0]
            left_m = body.fly_toward(leg.target, self.speed_m_s, cfg.climb_m_s, cfg.descent_m_s,
                                     dt_s)  # fmt: skip
            if body.alt_amsl_m > self.home[2] + 0.05:
                self.landed = False
            if left_m <= leg.radius_m + 1e-6:
                plan.legs.pop(0)
            return False
        if plan.touchdown:
            ground = (body.lat_deg, body.lon_deg, self.home[2])
            left_m = body.fly_toward(ground, self.speed_m_s, cfg.climb_m_s, cfg.land_m_s, dt_s)
            if left_m > 1e-6:
                return False
            body.stop()
            if not self.landed:
                self.landed = True
                self.events.append(FlightEvent("landed"))
            return True
        body.stop()
        plan.hold_s -= dt_s
        return plan.hold_s <= 0.0
