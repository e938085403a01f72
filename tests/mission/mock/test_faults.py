"""Seeded fault injection: reproducible, at the asked rates, delivered in due order."""

from __future__ import annotations

import random

import pytest

from mission.mock.faults import DelayLine, FaultConfig, FaultModel, seeded_models
from mission.mock.reject import parse_reject
from mission.mock.server import NO_ANSWER


def decisions(config: FaultConfig, seed: int, n: int = 4000) -> list[list[float]]:
    inbound, _ = seeded_models(config, seed)
    return [inbound.delivery_delays_s() for _ in range(n)]


def test_same_seed_same_faults_other_seed_other_faults() -> None:
    cfg = FaultConfig(loss=0.3, duplicate=0.1, reorder=0.1)
    assert decisions(cfg, 7) == decisions(cfg, 7)
    assert decisions(cfg, 7) != decisions(cfg, 8)


def test_directions_are_independent() -> None:
    inbound, outbound = seeded_models(FaultConfig(loss=0.5), 3)
    a = [inbound.delivery_delays_s() for _ in range(200)]
    b = [outbound.delivery_delays_s() for _ in range(200)]
    assert a != b


def test_rates_match_the_configuration() -> None:
    n = 20000
    got = decisions(FaultConfig(loss=0.3, duplicate=0.2), seed=1, n=n)
    lost = sum(1 for d in got if not d) / n
    doubled = sum(1 for d in got if len(d) == 2) / (n * 0.7)
    assert lost == pytest.approx(0.3, abs=0.02)
    assert doubled == pytest.approx(0.2, abs=0.02)


def test_latency_and_reorder_delay_packets() -> None:
    model = FaultModel(
        FaultConfig(latency_ms=40, reorder=1.0, reorder_hold_s=0.02), random.Random(5)
    )
    delays = model.delivery_delays_s()
    assert len(delays) == 1
    assert 0.04 + 0.01 <= delays[0] <= 0.04 + 0.03


def test_no_faults_deliver_each_packet_once_at_once() -> None:
    assert all(d == [0.0] for d in decisions(FaultConfig(), seed=2, n=100))


def test_delay_line_releases_in_due_order() -> None:
    line: DelayLine[str] = DelayLine()
    line.push("late", 2.0)
    line.push("first", 1.0)
    line.push("second", 1.0)
    assert line.next_due_s() == 1.0
    assert line.pop_due(0.5) == []
    assert line.pop_due(1.5) == ["first", "second"]
    assert line.pop_due(3.0) == ["late"]
    assert len(line) == 0 and line.next_due_s() is None


@pytest.mark.parametrize("field", ["loss", "duplicate", "reorder"])
def test_probabilities_outside_0_1_are_refused_naming_the_field(field: str) -> None:
    with pytest.raises(ValueError, match=field):
        FaultConfig(**{field: 1.5})


def test_parse_reject() -> None:
    assert parse_reject("NO_SPACE") == 4
    assert parse_reject("mav_mission_denied") == 14
    assert parse_reject("2") == 2
    assert parse_reject("no_answer") == NO_ANSWER
    for bad in ("ACCEPTED", "BOGUS", "99"):
        with pytest.raises(ValueError, match="reject"):
            parse_reject(bad)
