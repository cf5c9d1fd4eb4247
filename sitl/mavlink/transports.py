"""The SITL's byte transports behind connection URLs (UDP, TCP, serial), all non-blocking,
polled from the physics loop (the GCS's asyncio ones are in ``gcs/link/transport.py``).

- ``udpout://HOST:PORT``  bind an ephemeral local port, send to HOST:PORT and also answer
  every peer that talks to us (PX4 SITL style; mavsdk ``udpin://0.0.0.0:PORT`` sees us).
- ``udpin://HOST:PORT``   bind HOST:PORT and answer whoever talks to it (``udp://`` too).
- ``udpbcast://HOST:PORT`` as udpout, to a broadcast address (SO_BROADCAST).
- ``tcpin://HOST:PORT``   listen, serve any number of clients.
- ``tcpout://HOST:PORT``  connect (and reconnect every second while refused).
- ``serial:///dev/ttyX:BAUD`` a tty in raw mode (a pty works for tests).
"""

from __future__ import annotations

import contextlib
import errno
import os
import socket
import termios
import time
import tty
from dataclasses import dataclass, field
from typing import Protocol

from core.mavlink.urls import BAUD_RATES, LinkUrl, LinkUrlError, parse_url

PEER_EXPIRY_S = 10.0
"""A UDP peer that has been silent this long (wall time) is no longer sent to."""
MAX_PEERS = 8
"""At most this many learned UDP peers per link (the longest silent is dropped first)."""
MAX_PENDING_BYTES = 1 << 20
"""Stream transports buffer at most this much unsent data; beyond it whole writes are dropped."""
RECONNECT_PERIOD_S = 1.0
MAX_DATAGRAMS_PER_READ = 32
"""Bounds the work of one read, so a flood cannot delay the next physics step by much."""


@dataclass(slots=True)
class Chunk:
    """Bytes read from a link. ``stream`` names the byte stream they belong to (one parser each);
    ``datagram`` chunks are complete in themselves (a parser is reset after each)."""

    stream: object
    data: bytes
    datagram: bool


@dataclass(slots=True)
class TransportStats:
    """Byte-level counters of one transport."""

    rx_bytes: int = 0
    tx_bytes: int = 0
    tx_errors: int = 0
    tx_dropped: int = 0


class Transport(Protocol):
    """A non-blocking byte link."""

    url: LinkUrl
    stats: TransportStats

    def fileno_list(self) -> list[int]: ...

    def read(self) -> list[Chunk]: ...

    def write(self, data: bytes) -> None: ...

    def reply(self, stream: object, data: bytes) -> None: ...

    def flush(self) -> None: ...

    def close(self) -> None: ...

    def describe(self) -> str: ...

    def learn_peer(self, stream: object) -> None: ...


class UdpTransport:
    """UDP: a bound socket that sends to a default peer (udpout) and to every peer heard from."""

    def __init__(self, url: LinkUrl, default_peer: tuple[str, int] | None) -> None:
        self.url = url
        self.stats = TransportStats()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 22)
        if url.scheme == "udpbcast":
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        bind = (url.host, url.port) if url.scheme == "udpin" else ("0.0.0.0", 0)
        self._sock.bind(bind)
        self._sock.setblocking(False)
        self._default = (
            (socket.gethostbyname(default_peer[0]), default_peer[1]) if default_peer else None
        )
        self._peers: dict[tuple[str, int], float] = {}

    @property
    def local_port(self) -> int:
        return int(self._sock.getsockname()[1])

    def fileno_list(self) -> list[int]:
        return [self._sock.fileno()]

    def read(self) -> list[Chunk]:
        chunks: list[Chunk] = []
        while len(chunks) < MAX_DATAGRAMS_PER_READ:
            try:
                data, peer = self._sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on this socket
                continue
            self.stats.rx_bytes += len(data)
            chunks.append(Chunk(peer, data, datagram=True))
        return chunks

    def learn_peer(self, peer: object) -> None:
        """Remember a peer that sent a valid MAVLink frame (so junk senders get no traffic)."""
        if isinstance(peer, tuple):
            self._peers.pop(peer, None)
            self._peers[peer] = time.monotonic()  # most recent last
            while len(self._peers) > MAX_PEERS:
                del self._peers[next(iter(self._peers))]

    def _targets(self) -> list[tuple[str, int]]:
        now = time.monotonic()
        for peer in [p for p, seen in self._peers.items() if now - seen > PEER_EXPIRY_S]:
            del self._peers[peer]
        targets = list(self._peers)
        if self._default is not None and self._default not in self._peers:
            targets.append(self._default)
        return targets

    def _send(self, data: bytes, peer: tuple[str, int]) -> None:
        try:
            self._sock.sendto(data, peer)
            self.stats.tx_bytes += len(data)
        except BlockingIOError:
            self.stats.tx_dropped += 1
        except OSError:
            self.stats.tx_errors += 1

    def write(self, data: bytes) -> None:
        for peer in self._targets():
            self._send(data, peer)

    def reply(self, stream: object, data: bytes) -> None:
        if isinstance(stream, tuple):
            self._send(data, stream)

    def flush(self) -> None:
        """Nothing is buffered for UDP."""

    def close(self) -> None:
        self._sock.close()

    def describe(self) -> str:
        dest = f" -> {self._default[0]}:{self._default[1]}" if self._default else ""
        return f"{self.url.scheme} local port {self.local_port}{dest}"


class _StreamWriter:
    """Non-blocking writes to a byte stream with a bounded backlog (no partial frames lost)."""

    def __init__(self, send: object, stats: TransportStats) -> None:
        self._send = send
        self._stats = stats
        self._pending = bytearray()

    def write(self, data: bytes) -> bool:
        """Queue ``data`` and push what the OS takes; False if the peer is gone."""
        if len(self._pending) + len(data) > MAX_PENDING_BYTES:
            self._stats.tx_dropped += 1
        else:
            self._pending += data
        return self.flush()

    def flush(self) -> bool:
        while self._pending:
            try:
                n = self._send(self._pending)  # type: ignore[operator]
            except (BlockingIOError, InterruptedError):
                return True
            except OSError:
                self._stats.tx_errors += 1
                return False
            self._stats.tx_bytes += n
            del self._pending[:n]
        return True


@dataclass(slots=True)
class _TcpClient:
    sock: socket.socket
    writer: _StreamWriter = field(init=False)


class TcpServerTransport:
    """tcpin: accept any number of clients; every client gets every outgoing message."""

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self.stats = TransportStats()
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._server.bind((url.host, url.port))
        self._server.listen(8)
        self._server.setblocking(False)
        self._clients: dict[int, _TcpClient] = {}

    @property
    def local_port(self) -> int:
        return int(self._server.getsockname()[1])

    def fileno_list(self) -> list[int]:
        return [self._server.fileno(), *self._clients]

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._server.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _TcpClient(sock)
            client.writer = _StreamWriter(sock.send, self.stats)
            self._clients[sock.fileno()] = client

    def _drop(self, fd: int) -> None:
        client = self._clients.pop(fd, None)
        if client is not None:
            client.sock.close()

    def read(self) -> list[Chunk]:
        self._accept()
        chunks: list[Chunk] = []
        for fd, client in list(self._clients.items()):
            try:
                data = client.sock.recv(8192)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                data = b""
            if not data:
                self._drop(fd)
                continue
            self.stats.rx_bytes += len(data)
            chunks.append(Chunk(fd, data, datagram=False))
        return chunks

    def write(self, data: bytes) -> None:
        for fd, client in list(self._clients.items()):
            if not client.writer.write(data):
                self._drop(fd)

    def reply(self, stream: object, data: bytes) -> None:
        client = self._clients.get(stream)  # type: ignore[call-overload]
        if client is not None and not client.writer.write(data):
            self._drop(client.sock.fileno())

    def flush(self) -> None:
        for fd, client in list(self._clients.items()):
            if not client.writer.flush():
                self._drop(fd)

    def close(self) -> None:
        for fd in list(self._clients):
            self._drop(fd)
        self._server.close()

    def learn_peer(self, stream: object) -> None:
        """Stream peers are known by their connection."""

    def describe(self) -> str:
        return f"tcpin listening on port {self.local_port} ({len(self._clients)} clients)"


class TcpClientTransport:
    """tcpout: connect to a server, reconnecting every second while it is not there."""

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self.stats = TransportStats()
        self._sock: socket.socket | None = None
        self._writer: _StreamWriter | None = None
        self._connected = False
        self._next_attempt = 0.0
        self._connect()

    def _connect(self) -> None:
        now = time.monotonic()
        if self._sock is not None or now < self._next_attempt:
            return
        self._next_attempt = now + RECONNECT_PERIOD_S
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        err = sock.connect_ex((self.url.host, self.url.port))
        if err not in (0, errno.EINPROGRESS, errno.EWOULDBLOCK):
            sock.close()
            return
        self._sock, self._connected = sock, err == 0
        self._writer = _StreamWriter(sock.send, self.stats)

    def _check_connected(self) -> bool:
        if self._sock is None:
            self._connect()
            return False
        if not self._connected:
            err = self._sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
            if err == 0:
                try:
                    self._sock.getpeername()
                    self._connected = True
                except OSError:
                    return False
            else:
                self._reset()
                return False
        return True

    def _reset(self) -> None:
        if self._sock is not None:
            self._sock.close()
        self._sock, self._writer, self._connected = None, None, False

    def fileno_list(self) -> list[int]:
        return [self._sock.fileno()] if self._sock is not None and self._connected else []

    def read(self) -> list[Chunk]:
        if not self._check_connected() or self._sock is None:
            return []
        try:
            data = self._sock.recv(8192)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:
            self._reset()
            return []
        self.stats.rx_bytes += len(data)
        return [Chunk(self, data, datagram=False)]

    def write(self, data: bytes) -> None:
        if self._check_connected() and self._writer is not None and not self._writer.write(data):
            self._reset()

    def reply(self, stream: object, data: bytes) -> None:
        self.write(data)

    def flush(self) -> None:
        if self._check_connected() and self._writer is not None and not self._writer.flush():
            self._reset()

    def close(self) -> None:
        self._reset()

    def learn_peer(self, stream: object) -> None:
        """Stream peers are known by their connection."""

    def describe(self) -> str:
        state = "connected" if self._connected else "connecting"
        return f"tcpout to {self.url.host}:{self.url.port} ({state})"


class SerialTransport:
    """A tty (serial port or pty) in raw 8N1 mode at the URL's baud rate."""

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self.stats = TransportStats()
        try:
            self._fd = os.open(url.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as err:
            raise LinkUrlError(f"{url}: cannot open {url.device}: {err.strerror}") from None
        try:
            tty.setraw(self._fd)
            attrs = termios.tcgetattr(self._fd)
            attrs[4] = attrs[5] = BAUD_RATES[url.baud]
            termios.tcsetattr(self._fd, termios.TCSANOW, attrs)
        except termios.error as err:
            os.close(self._fd)
            raise LinkUrlError(f"{url}: {url.device} is not a terminal device ({err})") from None
        self._writer = _StreamWriter(lambda b: os.write(self._fd, b), self.stats)

    def fileno_list(self) -> list[int]:
        return [self._fd]

    def read(self) -> list[Chunk]:
        try:
            data = os.read(self._fd, 8192)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:  # the other end of a pty closed
            return []
        self.stats.rx_bytes += len(data)
        return [Chunk(self, data, datagram=False)] if data else []

    def write(self, data: bytes) -> None:
        self._writer.write(data)

    def reply(self, stream: object, data: bytes) -> None:
        self._writer.write(data)

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            os.close(self._fd)

    def learn_peer(self, stream: object) -> None:
        """Stream peers are known by their connection."""

    def describe(self) -> str:
        return f"serial {self.url.device} at {self.url.baud} baud"


def open_transport(url: str | LinkUrl) -> Transport:
    """Open the transport a URL names (raises :class:`LinkUrlError` or ``OSError``)."""
    spec = parse_url(url) if isinstance(url, str) else url
    if spec.scheme in ("udpout", "udpbcast"):
        return UdpTransport(spec, default_peer=(spec.host, spec.port))
    if spec.scheme == "udpin":
        return UdpTransport(spec, default_peer=None)
    if spec.scheme == "tcpin":
        return TcpServerTransport(spec)
    if spec.scheme == "tcpout":
        return TcpClientTransport(spec)
    return SerialTransport(spec)
