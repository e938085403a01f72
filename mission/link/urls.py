"""Connection strings of the MAVLink link, checked before anything is opened."""

from __future__ import annotations

_NET_SCHEMES = ("udpin:", "udpout:", "tcpin:", "tcp:")
DEFAULT_BAUD = 57600


def parse_url(url: str) -> tuple[str, int | None]:
    """Validate a connection string: (pymavlink device, baud or None). Raises ValueError."""
    for scheme in _NET_SCHEMES:
        if url.startswith(scheme):
            host, sep, port_text = url[len(scheme) :].rpartition(":")
            if not sep or not host:
                raise ValueError(f"connection {url!r}: expected {scheme}HOST:PORT")
            if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
                raise ValueError(f"connection {url!r}: port must be 0..65535, got {port_text!r}")
            if int(port_text) == 0 and scheme in ("udpout:", "tcp:"):
                raise ValueError(f"connection {url!r}: port 0 only works with udpin:/tcpin:")
            return url, None
    if not url or (":" in url.split(",")[0] and not url.startswith("/")):
        raise ValueError(
            f"connection {url!r}: expected udpin:, udpout:, tcp:, tcpin: HOST:PORT or DEVICE,BAUD"
        )
    device, sep, baud_text = url.partition(",")
    if not sep:
        return device, DEFAULT_BAUD
    if not baud_text.isdigit() or int(baud_text) <= 0:
        raise ValueError(f"connection {url!r}: baud must be a positive integer, got {baud_text!r}")
    return device, int(baud_text)
