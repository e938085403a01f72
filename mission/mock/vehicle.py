"""The mock vehicle beside the mission server: arming, modes, commands, fence, flight, telemetry.

Like `MissionServer`, it has no I/O: `handle(msg, now)` answers `COMMAND_LONG` with
`COMMAND_ACK`, `tick(now)` flies and returns the telemetry due; `now` is wall-clock seconds and
the flight runs `speedup` times faster in simulated time (in steps of at most `MAX_STEP_S`,
each checked against the fence). It refuses what its autopilot refuses (`FlightBehaviour`):
disarming in flight, AUTO from the ground without a take-off item (ArduPilot), a start without
a mission. A fence breach is counted, logged, reported in `FENCE_STATUS` and answered with the
profile's action. The mission index is the server's `current_seq` (so the legacy
`MISSION_SET_CURRENT` moves it too); the stored mission is read live from the server.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from mission.items import MissionItem, MissionType
from mission.link.messages import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    UINT16_MAX,
    CommandAck,
    CommandLong,
    Heartbeat,
    MavResult,
    MavType,
    Message,
    MissionCurrent,
    MissionItemReached,
    MissionState,
)
from mission.mock.behaviour import FLIGHT_BEHAVIOURS
from mission.mock.fence import Fence, breached, fence_from_items
from mission.mock.flight import TAKEOFF, Activity, FlightSimulator
from mission.mock.params import whole
from mission.mock.publisher import Schedule, battery_message, fence_message, position_message
from mission.mock.server import MissionServer
from mission.mock.track import TrackSample

log = logging.getLogger(__name__)

ARM_DISARM, DO_SET_MODE, MISSION_START, DO_SET_MISSION_CURRENT = 400, 176, 300, 224
NAV_RETURN_TO_LAUNCH, NAV_LAND, SET_MESSAGE_INTERVAL = 20, 21, 511
FORCE_DISARM_MAGIC = 21196
MAX_STEP_S = 0.1  # simulated seconds per flight step
TRACK_PERIOD_S = 1.0  # simulated seconds between track samples
BATTERY_FLIGHT_S = 3600.0  # endurance in the air; on the ground armed it lasts ten times longer
MAV_STATE_STANDBY, MAV_STATE_ACTIVE = 3, 4
_NAV_COMMAND_LAST = 95
TrackCallback = Callable[[TrackSample], None]


class MockVehicle:
    def __init__(
        self,
        profile_name: str,
        autopilot: int,
        server: MissionServer,
        home: tuple[float, float, float],
        now: float,
        speedup: float = 1.0,
        cruise_m_s: float = 12.0,
        on_sample: TrackCallback | None = None,
    ) -> None:
        if not speedup > 0:
            raise ValueError(f"speedup must be > 0, got {speedup}")
        if not cruise_m_s > 0:
            raise ValueError(f"cruise_m_s must be > 0, got {cruise_m_s}")
        self.behaviour = FLIGHT_BEHAVIOURS[profile_name]
        self.autopilot = autopilot
        self.server = server
        self.speedup = speedup
        self.on_sample = on_sample
        self.sim = FlightSimulator(home, self._items, self.behaviour.flight_config(cruise_m_s))
        self.armed = False
        self.mode = self.behaviour.initial_mode
        self.battery_pct = 100.0
        self.fence = fence_from_items(server.lists[MissionType.FENCE])
        self.fence_breached = False
        self.breach_count = 0
        self.breach_time_ms = 0
        self.breaches: list[tuple[float, float, float]] = []  # (t_s, lat_deg, lon_deg)
        self._wall_s = now
        self._schedule = Schedule(now, now)
        self._written_seq = server.current_seq
        self._published: tuple[int, int, int] | None = None  # (seq, total, state) last sent
        self._out: list[Message] = []
        self._next_sample_s = 0.0
        self._sampled: tuple[str, int] | None = None

    def _items(self) -> Sequence[MissionItem]:
        return self.server.lists[MissionType.MISSION]

    # -- the server's hooks ---------------------------------------------------------------

    def mission_stored(self, mission_type: int, items: list[MissionItem]) -> None:
        """Called by the server when an upload (or clear) completes."""
        if mission_type == MissionType.FENCE:
            self.fence = fence_from_items(items)
            log.info("fence stored: %d circles, %d polygons", len(self.fence.circles),
                     len(self.fence.polygons))  # fmt: skip
        elif mission_type == MissionType.MISSION:
            if not self.behaviour.live_mission or not items:  # a clear resets the index
                self.sim.mission_replaced(items)
            self._write_seq()

    def _sync_seq(self) -> None:
        if self.server.current_seq != self._written_seq:  # a legacy MISSION_SET_CURRENT
            self.sim.set_current(self.server.current_seq)
            self._written_seq = self.server.current_seq

    def _write_seq(self) -> None:
        self.server.current_seq = self._written_seq = self.sim.current_seq

    # -- messages -------------------------------------------------------------------------

    def handle(self, msg: Message, now: float) -> list[Message]:
        self._sync_seq()
        if not isinstance(msg, CommandLong):
            return []
        result = self._command(msg)
        log.info("%s %d -> %s (mode %s, armed %s)", type(msg).__name__, msg.command,
                 MavResult(result).name, self.mode, self.armed)  # fmt: skip
        ack = CommandAck(
            target_system=msg.src_system,
            target_component=msg.src_component,
            command=msg.command,
            result=result,
        )
        self._write_seq()
        return [ack, *self._drain(now, force_current=True)]

    def tick(self, now: float) -> list[Message]:
        self._sync_seq()
        dt_s = max(now - self._wall_s, 0.0) * self.speedup
        self._wall_s = now
        self._fly(dt_s)
        self._write_seq()
        return self._drain(now)

    def next_due_s(self) -> float:
        return self._schedule.next_due_s()

    def heartbeat(self) -> Heartbeat:
        base_mode = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base_mode |= MAV_MODE_FLAG_SAFETY_ARMED
        return Heartbeat(
            type=MavType.QUADROTOR,
            autopilot=self.autopilot,
            base_mode=base_mode,
            custom_mode=self.behaviour.modes.number(self.mode),
            system_status=MAV_STATE_ACTIVE if self.armed else MAV_STATE_STANDBY,
        )

    def mission_current(self) -> MissionCurrent:
        count = len(self._items())
        in_mission = self.mode == self.behaviour.mission_mode
        return MissionCurrent(
            seq=self.sim.current_seq,
            total=count if count else UINT16_MAX,
            mission_state=self._mission_state(count),
            mission_mode=1 if in_mission else (2 if self.sim.started else 0),
        )

    def _mission_state(self, count: int) -> int:
        if count == 0:
            return MissionState.NO_MISSION
        if self.sim.complete:
            return MissionState.COMPLETE
        if self.sim.activity == Activity.MISSION:
            return MissionState.ACTIVE
        return MissionState.PAUSED if self.sim.started else MissionState.NOT_STARTED

    def _drain(self, now: float, force_current: bool = False) -> list[Message]:
        out, self._out = self._out, []
        current = self.mission_current()
        key = (current.seq, current.total, current.mission_state)
        position_due, status_due = self._schedule.due(now)
        if key != self._published or force_current:  # 1 Hz: with the heartbeat
            self._published = key
            out.append(current)
        if position_due:
            time_ms = round(self.sim.t_s * 1000.0)
            out.append(position_message(self.sim.body, self.sim.home[2], time_ms))
        if status_due:
            out.append(battery_message(self.battery_pct))
            out.append(fence_message(self.fence_breached, self.breach_count, self.breach_time_ms))
        return out

    # -- commands -------------------------------------------------------------------------

    def _command(self, msg: CommandLong) -> int:
        if msg.command == ARM_DISARM:
            return self._arm_disarm(msg.param1 > 0.5, whole(msg.param2) == FORCE_DISARM_MAGIC)
        if msg.command == DO_SET_MODE:
            custom_mode = self.behaviour.modes.from_set_mode_params(msg.param2, msg.param3)
            return self._set_mode(self.behaviour.modes.name(custom_mode))
        if msg.command == MISSION_START:
            return self._start(whole(msg.param1))
        if msg.command == NAV_RETURN_TO_LAUNCH:
            return self._set_mode(self.behaviour.rtl_mode)
        if msg.command == NAV_LAND:
            return self._set_mode(self.behaviour.land_mode)
        if msg.command == DO_SET_MISSION_CURRENT:
            return self._set_current(whole(msg.param1, -1))
        if msg.command == SET_MESSAGE_INTERVAL:
            return MavResult.ACCEPTED  # the mock streams at its own rates
        return MavResult.UNSUPPORTED

    def _arm_disarm(self, arm: bool, force: bool) -> int:
        if arm:
            self.armed = True
            return MavResult.ACCEPTED
        if not self.sim.landed and not force:
            log.info("disarm refused: the vehicle is flying")
            return self.behaviour.refuse_disarm
        self.armed = False
        return MavResult.ACCEPTED

    def _set_mode(self, name: str) -> int:
        activity = self.behaviour.mode_activity.get(name)
        if activity is None:
            log.info("mode %s refused: not a mode this mock flies", name)
            return self.behaviour.refuse_mode
        if activity == Activity.MISSION and not self._mission_flyable(self.sim.current_seq):
            return self.behaviour.refuse_mode
        self._enter(name)
        return MavResult.ACCEPTED

    def _enter(self, name: str) -> None:
        activity = self.behaviour.mode_activity[name]
        self.mode = name
        if activity == Activity.MISSION:
            self.sim.resume()
        elif activity == Activity.RTL:
            self.sim.rtl()
        elif activity == Activity.LAND:
            self.sim.land()
        else:
            self.sim.hold()

    def _start(self, first_seq: int) -> int:
        start = max(first_seq, self.behaviour.first_seq)
        if not self._mission_flyable(start):
            return self.behaviour.refuse_mission
        self.mode = self.behaviour.mission_mode
        self.sim.start_mission(start)
        return MavResult.ACCEPTED

    def _set_current(self, seq: int) -> int:
        if not 0 <= seq < len(self._items()):
            return self.behaviour.refuse_mission
        self.sim.set_current(seq)
        return MavResult.ACCEPTED

    def _mission_flyable(self, start: int) -> bool:
        """A navigation item to fly from `start`; from the ground on ArduPilot, a take-off."""
        items = self._items()[max(start, self.behaviour.first_seq) :]
        nav = [item.command for item in items if item.command <= _NAV_COMMAND_LAST]
        if not nav:
            log.info("mission refused: no navigation item from seq %d", start)
            return False
        if self.behaviour.takeoff_item_required and self.sim.landed and nav[0] != TAKEOFF:
            log.info("Auto: Missing Takeoff Cmd")
            return False
        return True

    # -- flight ---------------------------------------------------------------------------

    def _fly(self, dt_s: float) -> None:
        while dt_s > 1e-9:
            step_s = min(dt_s, MAX_STEP_S)
            dt_s -= step_s
            if self.armed:
                self.sim.step(step_s)
                drain_s = BATTERY_FLIGHT_S * (10.0 if self.sim.landed else 1.0)
                self.battery_pct -= 100.0 * step_s / drain_s
                self._check_fence()
            else:
                self.sim.t_s += step_s
            self._after_step()

    def _after_step(self) -> None:
        for event in self.sim.drain_events():
            if event.kind == "reached" and event.seq is not None:
                self._out.append(MissionItemReached(seq=event.seq))
            elif event.kind == "landed" and self.armed:
                self.armed = False
                log.info("landed: disarmed")
        completed = self.behaviour.completed_mode
        if (
            completed is not None
            and self.sim.complete
            and not self.sim.landed
            and self.mode == self.behaviour.mission_mode
        ):
            self.mode = completed
        self._sample()

    def _check_fence(self) -> None:
        fence: Fence = self.fence
        if fence.empty or self.sim.landed:
            return
        body = self.sim.body
        now_breached = breached(fence, body.lat_deg, body.lon_deg,
                                self.behaviour.union_of_inclusions)  # fmt: skip
        if now_breached == self.fence_breached:
            return
        self.fence_breached = now_breached
        action = self.behaviour.fence_action_mode
        if now_breached:
            self.breach_count += 1
            self.breach_time_ms = round(self.sim.t_s * 1000.0)
            self.breaches.append((self.sim.t_s, body.lat_deg, body.lon_deg))
            log.warning("fence breached at %.7f, %.7f (breach %d): %s", body.lat_deg,
                        body.lon_deg, self.breach_count, action)  # fmt: skip
        else:
            log.info("fence breach cleared")
        self._out.append(fence_message(now_breached, self.breach_count, self.breach_time_ms))
        if now_breached and self.mode not in (action, self.behaviour.land_mode,
                                              self.behaviour.rtl_mode):  # fmt: skip
            self._enter(action)

    def _sample(self) -> None:
        if self.on_sample is None:
            return
        key = (self.mode, self.sim.current_seq)
        if self.sim.t_s < self._next_sample_s and key == self._sampled:
            return
        self._sampled = key
        self._next_sample_s = self.sim.t_s + TRACK_PERIOD_S
        body = self.sim.body
        self.on_sample(TrackSample(self.sim.t_s, body.lat_deg, body.lon_deg, body.alt_amsl_m, *key))
