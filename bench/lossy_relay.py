"""A small seeded lossy UDP relay on loopback, for the link benchmark.

GCS -> `relay.port` -> vehicle port, and back to the last GCS address. Each direction drops
(and optionally duplicates/reorders) datagrams with its own seeded `FaultModel`. It also watches
the mission traffic: when the first MISSION_COUNT passed, and when mission messages last flowed.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from types import TracebackType

from mission.mock.faults import DelayLine, FaultConfig, seeded_models

MISSION_IDS = frozenset(
    {39, 40, 44, 47, 51, 73}
)  # ITEM, REQUEST, COUNT, ACK, REQUEST_INT, ITEM_INT
MISSION_COUNT_ID = 44


def message_id(datagram: bytes) -> int | None:
    """The MAVLink message id of the first packet in a datagram (v1 or v2)."""
    if len(datagram) >= 10 and datagram[0] == 0xFD:
        return int.from_bytes(datagram[7:10], "little")
    if len(datagram) >= 6 and datagram[0] == 0xFE:
        return datagram[5]
    return None


class LossyRelay:
    def __init__(self, vehicle_port: int, loss: float, seed: int) -> None:
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.gcs_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs_side.bind(("127.0.0.1", 0))
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", 0))
        self.port = int(self.gcs_side.getsockname()[1])
        self.to_vehicle, self.to_gcs = seeded_models(FaultConfig(loss=loss), seed)
        self.gcs_address: tuple[str, int] | None = None
        self.first_count_s: float | None = None
        self.last_mission_s = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> LossyRelay:
        self._thread.start()
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.gcs_side.close()
        self.vehicle_side.close()

    def quiet_for_s(self) -> float:
        return time.monotonic() - self.last_mission_s

    def _note(self, datagram: bytes, now: float) -> None:
        kind = message_id(datagram)
        if kind in MISSION_IDS:
            self.last_mission_s = now
            if kind == MISSION_COUNT_ID and self.first_count_s is None:
                self.first_count_s = now

    def _run(self) -> None:
        line: DelayLine[tuple[socket.socket, bytes, tuple[str, int]]] = DelayLine()
        sockets = [self.gcs_side, self.vehicle_side]
        while not self._stop.is_set():
            now = time.monotonic()
            for sock, data, address in line.pop_due(now):
                sock.sendto(data, address)
            due = line.next_due_s()
            wait_s = 0.05 if due is None else max(0.0, min(0.05, due - now))
            readable, _, _ = select.select(sockets, [], [], wait_s)
            for sock in readable:
                data, sender = sock.recvfrom(65535)
                now = time.monotonic()
                self._note(data, now)
                if sock is self.gcs_side:
                    self.gcs_address = sender
                    route = (self.vehicle_side, self.vehicle, self.to_vehicle)
                elif self.gcs_address is not None:
                    route = (self.gcs_side, self.gcs_address, self.to_gcs)
                else:
                    continue
                out_sock, address, model = route
                for delay_s in model.delivery_delays_s():
                    line.push((out_sock, data, address), now + delay_s)
