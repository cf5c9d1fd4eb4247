"""Connection URLs, parsed into a typed :class:`LinkUrl`: the one parser of the SITL and the GCS.

Accepted forms (mavsdk's convention; the legacy ``udp`` and ``tcp`` mean udpin and tcpout,
pymavlink's single-colon spelling ``udpin:HOST:PORT`` is accepted too, and MAVProxy's
``--master`` serial form ``DEVICE[,BAUD]``):

- ``udpin://HOST:PORT``   bind HOST:PORT (empty HOST = 0.0.0.0, port 0 = any free port)
- ``udpout://HOST:PORT``  send to HOST:PORT from an ephemeral local port
- ``udpbcast://HOST:PORT`` send to the broadcast address HOST:PORT until a peer answers, then
  to that peer only (pymavlink's ``udpbcast:``, e.g. ``udpbcast:192.168.1.255:14550``)
- ``tcpin://HOST:PORT``   listen for TCP clients on HOST:PORT
- ``tcpout://HOST:PORT``  connect to the TCP server at HOST:PORT
- ``serial:///dev/ttyX:BAUD``  a tty at BAUD (default 57600); one of :data:`BAUD_RATES`
- ``/dev/ttyX,BAUD`` or ``/dev/ttyX``  the same tty (MAVProxy's ``--master=/dev/ttyACM0,115200``)

What each side's transport does with a URL is in ``sitl/mavlink/transports.py`` (non-blocking
sockets for the physics loop) and ``gcs/link/transport.py`` (asyncio).
"""

from __future__ import annotations

import termios
from dataclasses import dataclass
from typing import Literal

Scheme = Literal["udpin", "udpout", "udpbcast", "tcpin", "tcpout", "serial"]

_ALIASES: dict[str, Scheme] = {
    "udp": "udpin",
    "udpin": "udpin",
    "udpout": "udpout",
    "udpbcast": "udpbcast",
    "tcpin": "tcpin",
    "tcp": "tcpout",
    "tcpout": "tcpout",
    "serial": "serial",
}
BAUD_RATES: dict[int, int] = {
    int(name[1:]): getattr(termios, name)
    for name in dir(termios)
    if name.startswith("B") and name[1:].isdigit() and int(name[1:]) > 0
}
"""Baud rate -> termios speed constant, for every rate this OS can set on a tty."""
DEFAULT_BAUD = 57600
_FORMS = (
    "udpin://HOST:PORT, udpout://HOST:PORT, udpbcast://HOST:PORT, tcpin://HOST:PORT, "
    "tcpout://HOST:PORT, serial:///dev/ttyX:BAUD, /dev/ttyX,BAUD"
)


class LinkUrlError(ValueError):
    """A connection URL that cannot be used; the message quotes it, says why, shows valid forms."""


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed connection URL. ``host``/``port`` for sockets; ``device``/``baud`` for serial."""

    scheme: Scheme
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial://{self.device}:{self.baud}"
        return f"{self.scheme}://{self.host}:{self.port}"


def _fail(url: str, why: str, lead: str = "bad connection URL") -> LinkUrlError:
    return LinkUrlError(f"{lead} {url!r}: {why}; use one of {_FORMS}")


def parse_url(url: str) -> LinkUrl:
    """Parse and validate a connection URL; raise :class:`LinkUrlError` naming it and the fault."""
    text = url.strip()
    if text.startswith("/"):  # MAVProxy's DEVICE[,BAUD]
        device, comma, baud_text = text.rpartition(",")
        if not comma:
            device, baud_text = text, str(DEFAULT_BAUD)
        if not baud_text.isdigit():
            raise _fail(url, f"baud {baud_text!r} is not a number")
        return _serial(url, device, int(baud_text))
    scheme_text, sep, rest = text.partition("://")
    if not sep:  # pymavlink's "udpin:HOST:PORT"
        scheme_text, sep, rest = text.partition(":")
        if not sep or scheme_text.lower() not in _ALIASES:
            raise _fail(url, "missing '://' after the scheme")
    scheme = _ALIASES.get(scheme_text.lower())
    if scheme is None:
        raise _fail(url, f"unknown scheme {scheme_text!r}", lead="unknown connection URL")
    rest = rest.removeprefix("//")
    if scheme == "serial":
        return _parse_serial(url, rest)
    host, colon, port_text = rest.rpartition(":")
    if not colon:
        raise _fail(url, "missing ':PORT'")
    listens = scheme in ("udpin", "tcpin")
    free_port = "; 0 = any free port" if listens else ""
    if not port_text.isdigit():
        raise _fail(url, f"port {port_text!r} is not a number in 1..65535{free_port}")
    port = int(port_text)
    if not (0 if listens else 1) <= port <= 65535:
        raise _fail(url, f"port {port} is out of range (not a number in 1..65535{free_port})")
    host = host.strip("[]")
    if not listens and host in ("", "0.0.0.0"):
        raise _fail(
            url,
            f"{scheme} needs a destination host (the GCS needs the vehicle's host, the SITL "
            f"the GCS's), e.g. {scheme}://127.0.0.1:14540",
        )
    return LinkUrl(scheme, host=host or "0.0.0.0", port=port)


def _parse_serial(url: str, rest: str) -> LinkUrl:
    """``/dev/ttyX:BAUD`` or ``/dev/ttyX`` (a device name may itself contain colons)."""
    device, colon, baud_text = rest.rpartition(":")
    if not colon or not baud_text.isdigit():
        device, baud_text = rest, str(DEFAULT_BAUD)
    if not device:
        raise _fail(url, "missing serial device, e.g. serial:///dev/ttyUSB0:57600")
    if not device.startswith("/"):
        raise _fail(url, "serial needs an absolute device path, e.g. serial:///dev/ttyUSB0:57600")
    return _serial(url, device, int(baud_text))


def _serial(url: str, device: str, baud: int) -> LinkUrl:
    if baud not in BAUD_RATES:
        raise _fail(url, f"baud {baud} not supported; supported: {sorted(BAUD_RATES)}")
    return LinkUrl("serial", device=device, baud=baud)
