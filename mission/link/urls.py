"""Connection strings of the MAVLink link, checked before anything is opened.

- `udpin:HOST:PORT` listens on HOST:PORT (port 0 picks a free one) and answers whoever sends;
  `udp:HOST:PORT` is the same, as in pymavlink and MAVProxy (`--master=udp:...` listens);
- `udpout:HOST:PORT` sends to a vehicle (or a mock autopilot) that listens there;
- `tcp:HOST:PORT` connects, `tcpin:HOST:PORT` accepts one connection;
- `DEVICE[,BAUD]` is a serial port (57600 baud by default).
HOST is a name or an IPv4 address (pymavlink splits on the last colon: no IPv6).
"""

from __future__ import annotations

LISTEN_SCHEMES = ("udpin:", "udp:", "tcpin:")
_NET_SCHEMES = ("udpin:", "udpout:", "udp:", "tcpin:", "tcp:")
_ALIASES = {"udp:": "udpin:"}
DEFAULT_BAUD = 57600
_EXPECTED = "udpin:, udp:, udpout:, tcp:, tcpin: HOST:PORT or DEVICE,BAUD"


def parse_url(url: str) -> tuple[str, int | None]:
    """Validate a connection string: (pymavlink device, baud or None). Raises ValueError.

    The device is the URL with `udp:` spelled `udpin:` (what pymavlink makes of it)."""
    for scheme in _NET_SCHEMES:
        if url.startswith(scheme):
            _check_host_port(url, scheme)
            return _ALIASES.get(scheme, scheme) + url[len(scheme) :], None
    if not url or (":" in url.split(",")[0] and not url.startswith("/")):
        raise ValueError(f"connection {url!r}: expected {_EXPECTED}")
    device, sep, baud_text = url.partition(",")
    if not sep:
        return device, DEFAULT_BAUD
    if not baud_text.isdigit() or int(baud_text) <= 0:
        raise ValueError(f"connection {url!r}: baud must be a positive integer, got {baud_text!r}")
    return device, int(baud_text)


def _check_host_port(url: str, scheme: str) -> None:
    host, sep, port_text = url[len(scheme) :].rpartition(":")
    if not sep or not host:
        raise ValueError(f"connection {url!r}: expected {scheme}HOST:PORT")
    if ":" in host:
        raise ValueError(f"connection {url!r}: HOST must be a name or an IPv4 address")
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ValueError(f"connection {url!r}: port must be 0..65535, got {port_text!r}")
    if int(port_text) == 0 and scheme not in LISTEN_SCHEMES:
        raise ValueError(f"connection {url!r}: port 0 only works with udpin:/udp:/tcpin:")


def is_listening(url: str) -> bool:
    """True for a link that waits for the other end to send first (udpin:, udp:, tcpin:)."""
    return url.startswith(LISTEN_SCHEMES)
