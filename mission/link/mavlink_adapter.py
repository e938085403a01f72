"""The one module that imports pymavlink: a `Transport` over a pymavlink connection.

Connection strings: `udpin:HOST:PORT` (or `udp:`; port 0 picks a free one, see
`local_address`), `udpout:HOST:PORT`, `tcp:HOST:PORT`, `tcpin:HOST:PORT`, serial
`DEVICE,BAUD` (or `DEVICE`); see `mission.link.urls`. MAVLink 2 always (`MAVLINK20=1` is set
before pymavlink is imported).

A UDP listener owns its port: pymavlink binds `udpin:` with SO_REUSEADDR, which on Linux lets a
second listener bind the same port and take part of the datagrams (two mock autopilots on one
port, each seeing half a mission upload). The adapter rebinds that socket without it, so a
port already taken is a `ConnectionFailedError` at open.
"""

from __future__ import annotations

import errno
import os
import select
import socket
import time
from typing import Any

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil

from mission.items import MissionItem, deg_to_e7, e7_to_deg
from mission.link.errors import ConnectionFailedError
from mission.link.messages import (
    Heartbeat,
    Message,
    MissionAck,
    MissionClearAll,
    MissionCount,
    MissionCurrent,
    MissionItemInt,
    MissionRequest,
    MissionRequestInt,
    MissionRequestList,
    MissionSetCurrent,
    MissionWritePartialList,
    Targeted,
)
from mission.link.transport import TransportClosedError
from mission.link.urls import parse_url
from mission.link.vehicle_codec import decode as decode_vehicle_message
from mission.link.vehicle_codec import encode as encode_vehicle_message


def _to_mavlink(mav: Any, msg: Message) -> Any:
    vehicle_message = encode_vehicle_message(mav, msg)
    if vehicle_message is not None:
        return vehicle_message
    if isinstance(msg, Heartbeat):
        return mav.heartbeat_encode(
            msg.type, msg.autopilot, msg.base_mode, msg.custom_mode, msg.system_status
        )
    if isinstance(msg, MissionItemInt):
        i = msg.item
        if msg.legacy_float:
            return mav.mission_item_encode(
                msg.target_system, msg.target_component, i.seq, i.frame, i.command, i.current,
                i.autocontinue, i.param1, i.param2, i.param3, i.param4,
                e7_to_deg(i.x), e7_to_deg(i.y), i.z, i.mission_type,
            )  # fmt: skip
        return mav.mission_item_int_encode(
            msg.target_system, msg.target_component, i.seq, i.frame, i.command, i.current,
            i.autocontinue, i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z, i.mission_type,
        )  # fmt: skip
    target = (msg.target_system, msg.target_component) if isinstance(msg, Targeted) else ()
    if isinstance(msg, MissionCount):
        return mav.mission_count_encode(*target, msg.count, msg.mission_type)
    if isinstance(msg, MissionRequestList):
        return mav.mission_request_list_encode(*target, msg.mission_type)
    if isinstance(msg, MissionRequestInt):
        return mav.mission_request_int_encode(*target, msg.seq, msg.mission_type)
    if isinstance(msg, MissionRequest):
        return mav.mission_request_encode(*target, msg.seq, msg.mission_type)
    if isinstance(msg, MissionAck):
        return mav.mission_ack_encode(*target, msg.result, msg.mission_type)
    if isinstance(msg, MissionClearAll):
        return mav.mission_clear_all_encode(*target, msg.mission_type)
    if isinstance(msg, MissionSetCurrent):
        return mav.mission_set_current_encode(*target, msg.seq)
    if isinstance(msg, MissionCurrent):
        return mav.mission_current_encode(msg.seq, msg.total)
    if isinstance(msg, MissionWritePartialList):
        return mav.mission_write_partial_list_encode(
            *target, msg.start_index, msg.end_index, msg.mission_type
        )
    raise TypeError(f"no MAVLink encoding for {type(msg).__name__}")


def _item_from(m: Any, legacy_float: bool) -> MissionItem:
    x, y = (deg_to_e7(m.x), deg_to_e7(m.y)) if legacy_float else (int(m.x), int(m.y))
    return MissionItem(
        seq=m.seq, frame=m.frame, command=m.command, current=m.current,
        autocontinue=m.autocontinue, param1=m.param1, param2=m.param2, param3=m.param3,
        param4=m.param4, x=x, y=y, z=m.z, mission_type=getattr(m, "mission_type", 0),
    )  # fmt: skip


def from_mavlink(m: Any) -> Message | None:
    """Our dataclass for a pymavlink message, or None for messages the protocol ignores."""
    kind = m.get_type()
    src = {"src_system": m.get_srcSystem(), "src_component": m.get_srcComponent()}
    mission_type = getattr(m, "mission_type", 0)
    vehicle_message = decode_vehicle_message(m, src)
    if vehicle_message is not None:
        return vehicle_message
    if kind == "HEARTBEAT":
        return Heartbeat(
            type=m.type, autopilot=m.autopilot, base_mode=m.base_mode,
            custom_mode=m.custom_mode, system_status=m.system_status, **src,
        )  # fmt: skip
    if kind == "MISSION_CURRENT":
        return MissionCurrent(seq=m.seq, total=getattr(m, "total", 0), **src)
    if not hasattr(m, "target_system"):
        return None
    tgt = {"target_system": m.target_system, "target_component": m.target_component, **src}
    if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        legacy = kind == "MISSION_ITEM"
        return MissionItemInt(item=_item_from(m, legacy), legacy_float=legacy, **tgt)
    if kind == "MISSION_COUNT":
        return MissionCount(count=m.count, mission_type=mission_type, **tgt)
    if kind == "MISSION_REQUEST_LIST":
        return MissionRequestList(mission_type=mission_type, **tgt)
    if kind == "MISSION_REQUEST_INT":
        return MissionRequestInt(seq=m.seq, mission_type=mission_type, **tgt)
    if kind == "MISSION_REQUEST":
        return MissionRequest(seq=m.seq, mission_type=mission_type, **tgt)
    if kind == "MISSION_ACK":
        return MissionAck(result=m.type, mission_type=mission_type, **tgt)
    if kind == "MISSION_CLEAR_ALL":
        return MissionClearAll(mission_type=mission_type, **tgt)
    if kind == "MISSION_SET_CURRENT":
        return MissionSetCurrent(seq=m.seq, **tgt)
    if kind == "MISSION_WRITE_PARTIAL_LIST":
        return MissionWritePartialList(
            start_index=m.start_index, end_index=m.end_index, mission_type=mission_type, **tgt
        )
    return None


def _own_the_port(conn: Any) -> None:
    """Swap pymavlink's SO_REUSEADDR listening socket for one bound to the same address
    without it (see the module docstring). Raises OSError (EADDRINUSE) when another program
    holds the port."""
    address = conn.port.getsockname()[:2]
    conn.port.close()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(address)
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    mavutil.set_close_on_exec(sock.fileno())
    conn.port = sock
    conn.fd = sock.fileno()


def _reason(exc: Exception) -> str:
    if isinstance(exc, OSError) and exc.errno == errno.EADDRINUSE:
        return "the port is already in use by another program (a mock autopilot, MAVProxy?)"
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return str(exc)


class MavlinkTransport:
    """A `Transport` over one pymavlink connection (use from one thread at a time)."""

    def __init__(self, url: str, source_system: int, source_component: int) -> None:
        device, baud = parse_url(url)
        self.url = url
        self._system_id = source_system
        self._component_id = source_component
        self._closed = False
        try:
            kwargs: dict[str, Any] = {"source_system": source_system}
            kwargs["source_component"] = source_component
            if baud is not None:
                kwargs["baud"] = baud
            self._conn: Any = mavutil.mavlink_connection(device, **kwargs)
            if device.startswith("udpin:"):
                _own_the_port(self._conn)
        except (OSError, ValueError) as exc:
            raise ConnectionFailedError(f"cannot open {url!r}: {_reason(exc)}") from exc

    @property
    def system_id(self) -> int:
        return self._system_id

    @property
    def component_id(self) -> int:
        return self._component_id

    @property
    def local_address(self) -> tuple[str, int] | None:
        """The bound (host, port) of a udpin:/tcpin: link; None for others."""
        sock = getattr(self._conn, "listen", None)
        if sock is None and getattr(self._conn, "udp_server", False):
            sock = self._conn.port
        if sock is None:
            return None
        host, port = sock.getsockname()[:2]
        return str(host), int(port)

    def send(self, msg: Message) -> None:
        if self._closed:
            raise TransportClosedError(f"{self.url} is closed")
        self._conn.mav.send(_to_mavlink(self._conn.mav, msg))

    def _drop_dead_tcp_peer(self) -> None:
        # pymavlink's tcpin never notices an orderly close and would spin on the dead socket.
        peer = getattr(self._conn, "port", None)
        if not isinstance(getattr(self._conn, "listen", None), socket.socket) or peer is None:
            return
        readable, _, _ = select.select([peer], [], [], 0)
        if readable and peer.recv(1, socket.MSG_PEEK) == b"":
            peer.close()
            self._conn.port = None
            self._conn.fd = self._conn.listen.fileno()

    def _raise_if_tcp_server_gone(self) -> None:
        # pymavlink's tcp: client (without autoreconnect) spins on a socket the server closed.
        peer = getattr(self._conn, "port", None)
        if not isinstance(self._conn, mavutil.mavtcp) or peer is None:
            return
        readable, _, _ = select.select([peer], [], [], 0)
        if readable and peer.recv(1, socket.MSG_PEEK) == b"":
            raise TransportClosedError(f"{self.url}: the vehicle closed the connection")

    def recv(self, timeout_s: float) -> Message | None:
        if self._closed:
            raise TransportClosedError(f"{self.url} is closed")
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while True:
            self._drop_dead_tcp_peer()
            self._raise_if_tcp_server_gone()
            remaining_s = deadline - time.monotonic()
            if remaining_s <= 0:
                return None
            m = self._conn.recv_match(blocking=True, timeout=remaining_s)
            if m is None:
                return None
            if m.get_type() == "BAD_DATA":
                continue
            msg = from_mavlink(m)
            if msg is not None:
                return msg

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._conn.close()


def open_transport(url: str, source_system: int, source_component: int) -> MavlinkTransport:
    """Open a MAVLink 2 link. Raises ValueError (bad URL) or ConnectionFailedError."""
    return MavlinkTransport(url, source_system, source_component)
