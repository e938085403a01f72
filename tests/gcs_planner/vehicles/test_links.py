"""The live links: one per vehicle, reopened with back-off when they fail, surviving a vehicle
restart, never opening a serial port twice; waits and refusals name the vehicle."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs_planner.core.config import VehicleConfig
from gcs_planner.vehicles.commands import run_command
from gcs_planner.vehicles.errors import LinkNotOpenError, VehicleSilentError
from gcs_planner.vehicles.links import LinkOptions, VehicleLinks
from gcs_planner.vehicles.live_link import Backoff, LiveLink, default_opener
from mission.items import Frame, MissionItem
from mission.link.errors import ConnectionFailedError
from mission.link.results import RetryPolicy
from mission.link.transport import MemoryTransport, Transport, memory_pair
from mission.mock import MockAutopilot
from tests.gcs_planner.vehicles.support import SerialBridge, wait_for

FAST = RetryPolicy(timeout_s=0.3, item_timeout_s=0.05, retries=3)
QUICK = Backoff(first_s=0.05, max_s=0.2)


def mission(n: int) -> list[MissionItem]:
    home = MissionItem.home(-35.0, 149.0, 500.0)
    takeoff = MissionItem.takeoff(-35.0, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT)
    wps = [
        MissionItem.waypoint(-35.0 + i * 1e-4, 149.0, 20.0, Frame.GLOBAL_RELATIVE_ALT)
        for i in range(n - 2)
    ]
    return [item.with_seq(seq) for seq, item in enumerate([home, takeoff, *wps])]


def vehicle(url: str = "memory") -> VehicleConfig:
    return VehicleConfig(name="uav", url=url)


class Opener:
    """Opens memory links to a fresh mock each time, after failing `failures` times."""

    def __init__(self, failures: int = 0) -> None:
        self.failures = failures
        self.calls = 0
        self.autopilots: list[MockAutopilot] = []
        self.vehicle_ends: list[MemoryTransport] = []

    def __call__(self, url: str, system: int, component: int) -> Transport:
        self.calls += 1
        if self.calls <= self.failures:
            raise ConnectionFailedError(f"cannot open {url!r}: attempt {self.calls} refused")
        gcs_end, vehicle_end = memory_pair()
        self.vehicle_ends.append(vehicle_end)
        self.autopilots.append(MockAutopilot("memory", transport=vehicle_end).start())
        return gcs_end

    def stop(self) -> None:
        for autopilot in self.autopilots:
            autopilot.stop()


@pytest.fixture
def opener() -> Iterator[Opener]:
    made = Opener(failures=3)
    yield made
    made.stop()


def live(opener: Opener) -> LiveLink:
    return LiveLink(vehicle(), FAST, track_points=50, opener=opener, backoff=QUICK)


@given(
    st.floats(min_value=0.01, max_value=10),
    st.floats(min_value=1, max_value=100),
    st.integers(0, 40),
)
def test_the_back_off_doubles_up_to_its_cap(first_s: float, factor: float, steps: int) -> None:
    backoff = Backoff(first_s, first_s * factor)
    delays = [first_s]
    for _ in range(steps):
        delays.append(backoff.after(delays[-1]))
    assert all(b == min(2 * a, backoff.max_s) for a, b in itertools.pairwise(delays))
    assert max(delays) <= backoff.max_s


def test_failed_opens_are_retried_until_the_link_opens(opener: Opener) -> None:
    link = live(opener)
    link.start()
    try:
        link.wait_connected(10.0)
        status = link.status()
        assert opener.calls == 4 and status.open and status.opens == 1 and status.error is None
        assert link.state().autopilot == "ardupilotmega"
    finally:
        link.stop()


def test_a_failed_link_is_reopened_and_the_state_kept(opener: Opener) -> None:
    opener.failures = 0
    link = live(opener)
    link.start()
    try:
        link.wait_connected(10.0)
        wait_for(link.state, lambda s: s.position is not None)
        opener.vehicle_ends[0].close()  # the peer goes away: the link's reader fails
        opener.autopilots[0].stop()
        wait_for(link.status, lambda s: s.opens == 2)
        assert link.state().position is not None  # what it knew survives the reconnect
        link.wait_connected(10.0)
        assert opener.calls == 2
    finally:
        link.stop()
    assert not link.status().open


def test_waits_and_refusals_name_the_vehicle_and_the_cause() -> None:
    never = LiveLink(vehicle(), FAST, 10, opener=Opener(failures=10**6), backoff=QUICK)
    never.start()
    try:
        with pytest.raises(
            LinkNotOpenError, match=r"attempt \d+ refused; the link to vehicle 'uav'"
        ):
            never.wait_connected(0.3)
        with pytest.raises(LinkNotOpenError):
            run_command(never, "arm", None, FAST)
    finally:
        never.stop()

    silent_end, _vehicle_end = memory_pair()  # nobody answers on the far end
    silent = LiveLink(vehicle(), FAST, 10, opener=lambda *_: silent_end, backoff=QUICK)
    silent.start()
    try:
        silent_from = r"no heartbeat from vehicle 'uav' \(system 1\) since the link opened"
        with pytest.raises(VehicleSilentError, match=silent_from):
            silent.wait_connected(0.3)
        with pytest.raises(VehicleSilentError):
            run_command(silent, "arm", None, FAST)
    finally:
        silent.stop()


def test_a_wait_sees_the_end_of_an_open_attempt_under_way() -> None:
    release = threading.Event()

    def slow_refusal(url: str, system: int, component: int) -> Transport:
        release.wait(10)
        raise ConnectionFailedError(f"cannot open {url!r}: Connection refused")

    link = LiveLink(vehicle(), FAST, 10, opener=slow_refusal, backoff=QUICK)
    link.start()
    threading.Timer(0.5, release.set).start()
    try:
        with pytest.raises(LinkNotOpenError, match=r"^cannot open 'memory': Connection refused"):
            link.wait_connected(0.05)  # past its timeout, but the attempt under way decides
    finally:
        release.set()
        link.stop()


def test_the_udp_link_survives_the_vehicle_restarting() -> None:
    first = MockAutopilot("udpin:127.0.0.1:0").start()
    host, port = first.address
    links = VehicleLinks([vehicle(first.connect_url)], LinkOptions(upload_timeout_s=0.5))
    links.start()
    link = links.get("uav")
    assert link is not None
    try:
        link.wait_connected(10.0)
        first.stop()
        wait_for(link.state, lambda s: not s.connected)
        with MockAutopilot(f"udpin:{host}:{port}") as second:
            link.wait_connected(10.0)
            with links.mission_client(link.vehicle, 2.0) as client:
                assert client.upload(mission(5)).verified
            assert len(second.mission()) == 5
            assert run_command(link, "arm", None, FAST).result == "ACCEPTED"
        assert link.status().opens == 1  # the same socket all along
    finally:
        links.stop()


def test_a_tcp_link_is_reopened_when_the_vehicle_closes_it() -> None:
    first = MockAutopilot("tcpin:127.0.0.1:0").start()
    host, port = first.address
    options = LinkOptions(upload_timeout_s=0.5, backoff=QUICK)
    links = VehicleLinks([vehicle(first.connect_url)], options)
    links.start()
    link = links.get("uav")
    assert link is not None
    try:
        link.wait_connected(10.0)
        first.stop()  # the server end closes: the link sees it, not 10 s of silence later
        status = wait_for(link.status, lambda s: not s.open, timeout_s=5.0)
        assert status.error is not None
        assert "closed the connection" in status.error or "cannot open" in status.error
        with MockAutopilot(f"tcpin:{host}:{port}"):
            link.wait_connected(15.0)
            assert run_command(link, "arm", None, FAST).result == "ACCEPTED"
        assert link.status().opens == 2
    finally:
        links.stop()


def test_a_serial_port_is_opened_once_and_reopened_after_an_unplug(tmp_path: Path) -> None:
    with MockAutopilot("udpin:127.0.0.1:0", speedup=20) as autopilot:
        bridge = SerialBridge(tmp_path / "ttyUAV0", autopilot.address).plug()
        opens: list[str] = []

        def counting_opener(url: str, system: int, component: int) -> Transport:
            opens.append(url)
            return default_opener(url, system, component)

        url = f"{bridge.path},115200"
        options = LinkOptions(upload_timeout_s=0.5, backoff=QUICK)
        links = VehicleLinks([vehicle(url)], options, opener=counting_opener)
        links.start()
        link = links.get("uav")
        assert link is not None
        try:
            link.wait_connected(10.0)
            held: list[int] = []
            sampling = threading.Event()

            def sample_descriptors() -> None:
                while not sampling.wait(0.005):
                    held.append(bridge.open_count())

            sampler = threading.Thread(target=sample_descriptors)
            sampler.start()
            with links.mission_client(link.vehicle, 2.0) as client:  # an upload on the link
                assert client.upload(mission(8)).verified
            assert run_command(link, "arm", None, FAST).result == "ACCEPTED"
            assert run_command(link, "disarm", None, FAST).result == "ACCEPTED"
            telemetry = wait_for(link.state, lambda s: s.battery.voltage_v is not None)
            assert telemetry.position is not None and telemetry.mode is not None
            sampling.set()
            sampler.join()
            assert held and set(held) == {1}  # one descriptor on the port, throughout
            assert len(opens) == 1 and link.status().opens == 1

            bridge.unplug()  # readers get EIO; the device is gone until plugged again
            status = wait_for(link.status, lambda s: not s.open and len(opens) >= 3)
            assert status.error is not None and "cannot open" in status.error  # retried
            bridge.plug()
            link.wait_connected(10.0)
            assert link.status().opens == 2 and bridge.open_count() == 1
            assert run_command(link, "arm", None, FAST).result == "ACCEPTED"
        finally:
            links.stop()
            bridge.unplug()
