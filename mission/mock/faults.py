"""Seeded link faults: loss, duplicates, reordering and latency, for messages or datagrams.

A `FaultModel` decides, per packet, when each copy is delivered (none: lost; two: duplicated;
a reordered packet is held back `reorder_hold_s` so that later packets overtake it). A
`DelayLine` holds packets until they are due. Used by the mock autopilot in both directions
and by the bench's lossy UDP relay.
"""

from __future__ import annotations

import heapq
import itertools
import random
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class FaultConfig:
    loss: float = 0.0  # probability a packet is dropped
    duplicate: float = 0.0  # probability a delivered packet arrives twice
    reorder: float = 0.0  # probability a packet is held back behind later ones
    latency_ms: float = 0.0  # one-way delay added to every packet
    reorder_hold_s: float = 0.03

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {value}")
        if self.latency_ms < 0:
            raise ValueError(f"latency_ms must be >= 0, got {self.latency_ms}")

    @property
    def active(self) -> bool:
        return any((self.loss, self.duplicate, self.reorder, self.latency_ms))


class FaultModel:
    """Per-packet fault decisions from one seeded random generator."""

    def __init__(self, config: FaultConfig, rng: random.Random) -> None:
        self.config = config
        self.rng = rng

    def delivery_delays_s(self) -> list[float]:
        """Delays (s) after which each copy of one packet is delivered; [] when it is lost."""
        cfg = self.config
        if cfg.loss and self.rng.random() < cfg.loss:
            return []
        base_s = cfg.latency_ms / 1000.0
        delays = [base_s]
        if cfg.duplicate and self.rng.random() < cfg.duplicate:
            delays.append(base_s)
        if cfg.reorder and self.rng.random() < cfg.reorder:
            delays[0] += cfg.reorder_hold_s * (0.5 + self.rng.random())
        return delays


class DelayLine(Generic[T]):
    """Packets waiting for their delivery time (FIFO among equal times)."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, T]] = []
        self._order = itertools.count()

    def push(self, packet: T, due_s: float) -> None:
        heapq.heappush(self._heap, (due_s, next(self._order), packet))

    def pop_due(self, now_s: float) -> list[T]:
        due: list[T] = []
        while self._heap and self._heap[0][0] <= now_s:
            due.append(heapq.heappop(self._heap)[2])
        return due

    def next_due_s(self) -> float | None:
        return self._heap[0][0] if self._heap else None

    def __len__(self) -> int:
        return len(self._heap)


def seeded_models(config: FaultConfig, seed: int | None) -> tuple[FaultModel, FaultModel]:
    """Independent (inbound, outbound) models; the same seed gives the same faults."""
    base = random.Random(seed)
    return (
        FaultModel(config, random.Random(base.getrandbits(64))),
        FaultModel(config, random.Random(base.getrandbits(64))),
    )
