"""Connection URLs in MAVSDK's convention, parsed into a typed :class:`LinkUrl`.

Accepted forms (MAVSDK 2+; the legacy ``udp://`` and ``tcp://`` map to udpin and tcpout):

- ``udpin://HOST:PORT``   bind and listen (``udpin://0.0.0.0:14540``), reply to the vehicle
- ``udpout://HOST:PORT``  send to the vehicle at HOST:PORT from an ephemeral local port
- ``tcpout://HOST:PORT``  connect to a TCP server (the vehicle)
- ``tcpin://HOST:PORT``   accept one TCP client (the vehicle) at a time
- ``serial:///dev/ttyUSB0:57600``  a serial device and its baud rate (default 57600)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Scheme = Literal["udpin", "udpout", "tcpin", "tcpout", "serial"]

_ALIASES: dict[str, Scheme] = {
    "udpin": "udpin",
    "udp": "udpin",
    "udpout": "udpout",
    "tcpin": "tcpin",
    "tcpout": "tcpout",
    "tcp": "tcpout",
    "serial": "serial",
}
DEFAULT_BAUD = 57600
_EXAMPLES = "udpin://0.0.0.0:14540, udpout://127.0.0.1:14540, tcpout://127.0.0.1:5760, serial:///dev/ttyUSB0:57600"


class LinkUrlError(ValueError):
    """A connection URL that cannot be used; the message quotes it and shows valid forms."""


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed connection URL. host/port for network schemes; device/baud for serial."""

    scheme: Scheme
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial://{self.device}:{self.baud}"
        return f"{self.scheme}://{self.host}:{self.port}"


def _fail(url: str, why: str) -> LinkUrlError:
    return LinkUrlError(f"bad connection URL {url!r}: {why} (examples: {_EXAMPLES})")


def parse_url(url: str) -> LinkUrl:
    """Parse ``url``; raise :class:`LinkUrlError` naming the URL and what is wrong."""
    scheme_text, sep, rest = url.partition("://")
    if not sep:
        raise _fail(url, "missing '://'")
    scheme = _ALIASES.get(scheme_text.lower())
    if scheme is None:
        raise _fail(url, f"unknown scheme {scheme_text!r}, use one of {sorted(set(_ALIASES))}")
    if scheme == "serial":
        return _parse_serial(url, rest)
    host, colon, port_text = rest.rpartition(":")
    if not colon:
        raise _fail(url, "missing ':PORT'")
    listens = scheme in ("udpin", "tcpin")  # port 0 = an ephemeral port (tests)
    if not port_text.isdigit() or not (0 if listens else 1) <= int(port_text) < 65536:
        raise _fail(url, f"port {port_text!r} is not a number in 1..65535")
    host = host.strip("[]")
    if not host:
        if scheme in ("udpout", "tcpout"):
            raise _fail(url, f"{scheme} needs the vehicle's host")
        host = "0.0.0.0"
    return LinkUrl(scheme=scheme, host=host, port=int(port_text))


def _parse_serial(url: str, rest: str) -> LinkUrl:
    device, colon, baud_text = rest.rpartition(":")
    if not colon or not baud_text.isdigit():
        device, baud_text = rest, str(DEFAULT_BAUD)
    if not device:
        raise _fail(url, "missing serial device")
    baud = int(baud_text)
    if baud <= 0:
        raise _fail(url, f"baud rate {baud} must be positive")
    return LinkUrl(scheme="serial", device=device, baud=baud)
