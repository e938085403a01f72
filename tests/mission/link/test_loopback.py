"""Client and mock autopilot over real loopback sockets (UDP and TCP, each on its own free port)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from mission.formats import load_mission_file
from mission.items import Frame, MissionItem
from mission.link import (
    MissionClient,
    MissionDeniedError,
    MissionNoSpaceError,
    MissionTimeoutError,
    MissionUploadError,
    UploadResult,
    connect,
)
from mission.link.compare import mission_differences
from mission.link.messages import MissionResult
from mission.mock import NO_ANSWER, MockAutopilot

MISSIONS = Path(__file__).resolve().parents[3] / ".." / "shared" / "testdata" / "ardupilot-missions"
FILES = sorted(MISSIONS.glob("*.txt")) if MISSIONS.is_dir() else []

# What PX4 says to each real ArduPilot file: the first item it cannot take (None: accepted).
PX4_REFUSALS = {
    "ArduCopter_Tests__DO_CHANGE_SPEED__mission.txt": (MissionResult.UNSUPPORTED, 3),
    "ArduCopter_Tests__Parachute__copter_parachute_mission.txt": None,
    "ArduCopter_Tests__TerrainDBPreArm__terrain_wp.txt": (MissionResult.UNSUPPORTED_FRAME, 1),
    "ArduCopter_Tests__copter_terrain_mission.txt": (MissionResult.UNSUPPORTED_FRAME, 2),
    "ArduPlane_Tests__MISSION_CHECKSUM__justhome.txt": None,
    "ArduPlane_Tests__MainFlight__ap1.txt": (MissionResult.UNSUPPORTED, 4),
    "ArduPlane_Tests__MissionItemTypes__items.txt": (MissionResult.UNSUPPORTED, 2),
}


def small_mission(n: int = 5, frame: int = Frame.GLOBAL_RELATIVE_ALT) -> list[MissionItem]:
    home = MissionItem.home(-35.363262, 149.165237, 584.0)
    wps = [MissionItem.waypoint(-35.36 + i * 1e-4, 149.16, 30.0 + i, frame) for i in range(n - 1)]
    return [item.with_seq(seq) for seq, item in enumerate([home, *wps])]


def need_testdata() -> None:
    if not FILES:
        pytest.skip("../shared/testdata/ardupilot-missions is not available")


def client_for(autopilot: MockAutopilot, **kwargs: float) -> MissionClient:
    options = {"heartbeat_timeout_s": 10.0, **kwargs}
    return connect(autopilot.connect_url, **options)  # type: ignore[arg-type]


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_real_mission_round_trips_through_the_ardupilot_mock(
    path: Path, tmp_path: Path
) -> None:
    need_testdata()
    items = load_mission_file(path)
    state = tmp_path / "vehicle.waypoints"
    with MockAutopilot("udpin:127.0.0.1:0", state_path=state) as autopilot:
        with client_for(autopilot) as client:
            result = client.upload(items)
            back = client.download().items
        assert result.verified and result.items_sent == len(items)
        assert autopilot.mission() == items
    assert mission_differences(items, back, skip_seqs=frozenset({0})) == []
    assert load_mission_file(state) == items


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_real_mission_through_the_px4_mock(path: Path) -> None:
    need_testdata()
    items = load_mission_file(path)
    refusal = PX4_REFUSALS[path.name]
    before = small_mission(3)
    autopilot = MockAutopilot("udpin:127.0.0.1:0", profile="px4")
    with autopilot, client_for(autopilot) as client:
        client.upload(before)
        if refusal is None:
            assert client.upload(items).verified
            assert mission_differences(items, client.download().items) == []
            return
        with pytest.raises(MissionUploadError) as err:
            client.upload(items)
        assert (err.value.ack_code, err.value.seq) == refusal
        assert MissionResult(refusal[0]).name in str(err.value)
        assert autopilot.mission() == before  # PX4 keeps the old mission


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_upload_and_download_over_tcp(profile: str) -> None:
    items = small_mission(8)
    with MockAutopilot("tcpin:127.0.0.1:0", profile=profile) as autopilot:
        assert autopilot.connect_url.startswith("tcp:")
        with client_for(autopilot) as client:
            assert client.upload(items).verified
            skip = frozenset({0}) if profile == "ardupilot" else frozenset()
            assert mission_differences(items, client.download().items, skip) == []


def lossy_upload(index: int) -> UploadResult:
    profile = "ardupilot" if index % 2 == 0 else "px4"
    items = small_mission(5)
    faults = {"loss": 0.3, "duplicate": 0.1, "reorder": 0.1}
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile, seed=index, **faults) as autopilot:  # type: ignore[arg-type]
        with client_for(autopilot) as client:
            result = client.upload(items)
        assert autopilot.mission() == items
    return result


def test_50_uploads_under_30_percent_loss_duplicates_and_reordering_all_verify() -> None:
    with ThreadPoolExecutor(max_workers=10) as pool:
        results = list(pool.map(lossy_upload, range(50)))
    assert len(results) == 50
    assert all(r.verified for r in results)
    assert sum(r.retries for r in results) > 50  # the faults really hit


@pytest.mark.parametrize(
    ("kwargs", "error", "code"),
    [
        ({"capacity": 3}, MissionNoSpaceError, MissionResult.NO_SPACE),
        ({"reject": MissionResult.NO_SPACE}, MissionNoSpaceError, MissionResult.NO_SPACE),
        ({"reject": MissionResult.DENIED}, MissionDeniedError, MissionResult.DENIED),
        (
            {"reject": MissionResult.UNSUPPORTED_FRAME},
            MissionUploadError,
            MissionResult.UNSUPPORTED_FRAME,
        ),
    ],
)
@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_rejecting_vehicle_fails_naming_the_cause(
    profile: str, kwargs: dict[str, int], error: type[MissionUploadError], code: int
) -> None:
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile, **kwargs) as autopilot:  # type: ignore[arg-type]
        with client_for(autopilot) as client, pytest.raises(error) as err:
            client.upload(small_mission(5))
        assert err.value.ack_code == code
        assert autopilot.mission() == []


def test_silent_vehicle_fails_within_the_configured_time() -> None:
    with MockAutopilot("udpin:127.0.0.1:0", reject=NO_ANSWER) as autopilot:
        client = client_for(autopilot, timeout_s=0.3, retries=2)
        with client, pytest.raises(MissionTimeoutError) as err:
            client.upload(small_mission(5))
    assert "MISSION_COUNT" in err.value.phase
    assert 0.6 <= err.value.waited_s < 2.0


@pytest.mark.parametrize("profile", ["ardupilot", "px4"])
def test_latency_and_loss_together_still_verify(profile: str) -> None:
    items = small_mission(6)
    faults = {"loss": 0.1, "latency_ms": 40, "seed": 11}
    with MockAutopilot("udpin:127.0.0.1:0", profile=profile, **faults) as autopilot:  # type: ignore[arg-type]
        with client_for(autopilot) as client:
            assert client.upload(items).verified
        assert autopilot.mission() == items
