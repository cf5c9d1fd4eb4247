"""Byte transports for the MAVLink link, all on the asyncio event loop (no threads, no polling).

Each transport hands every received chunk to ``on_data(data, source, waited_s)``; ``source``
names the sender (a UDP ``(host, port)``, or the transport's URL for streams); ``waited_s`` is
how long the chunk waited in the kernel before it was read (UDP: the kernel's arrival stamp,
``gcs.link.receive_stamp``; streams: 0). ``datagram`` is True when a chunk is one whole
datagram (the parser then drops a truncated packet at its end).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
import termios
import tty
from collections.abc import Callable
from typing import Protocol

from core.mavlink.urls import BAUD_RATES, LinkUrl
from gcs.link import receive_stamp

OnData = Callable[[bytes, object, float], None]


class Transport(Protocol):
    """What the link needs from a transport."""

    datagram: bool

    def send(self, data: bytes) -> bool:
        """Send one packet; False when there is no peer to send to yet (nothing sent)."""
        ...

    def set_peer(self, source: object) -> None:
        """Send to ``source`` from now on (meaningful for udpin only)."""
        ...

    def close(self) -> None:
        """Start closing (no more sends); the socket may close on a later loop iteration."""
        ...

    async def wait_closed(self) -> None:
        """Return once the socket or device is really closed (its port can be bound again)."""
        ...


UDP_RECEIVE_BUFFER_BYTES = 4 << 20
"""Asked of the kernel (it caps it at net.core.rmem_max): the default ~200 KB holds only ~100
datagrams, i.e. 2-3 camera frames, and overflowed during loop stalls (chaos matrix)."""


class TransportError(OSError):
    """A transport that cannot be opened; the message names the URL."""


class UdpTransport(asyncio.DatagramProtocol):
    """udpin (bound, replies to the chosen peer), udpout (connected to the vehicle) or udpbcast
    (sends to a broadcast address until the vehicle answers, then to the vehicle, as
    pymavlink's ``udpbcast:``)."""

    datagram = True

    def __init__(self, on_data: OnData) -> None:
        self._on_data = on_data
        self._transport: asyncio.DatagramTransport | None = None
        self._stamped_fd: int | None = None  # a socket whose arrival stamps we read
        self.peer: tuple[str, int] | None = None
        self.send_errors = 0
        self._lost = asyncio.Event()  # set by connection_lost, once asyncio closed the socket

    @classmethod
    async def open(cls, url: LinkUrl, on_data: OnData) -> UdpTransport:
        loop = asyncio.get_running_loop()
        proto = cls(on_data)
        try:
            if url.scheme == "udpin":
                await loop.create_datagram_endpoint(lambda: proto, local_addr=(url.host, url.port))
            elif url.scheme == "udpbcast":
                await loop.create_datagram_endpoint(
                    lambda: proto, local_addr=("0.0.0.0", 0), allow_broadcast=True
                )
                proto.peer = (url.host, url.port)
            else:
                await loop.create_datagram_endpoint(lambda: proto, remote_addr=(url.host, url.port))
                proto.peer = (url.host, url.port)
        except OSError as err:
            raise TransportError(f"cannot open {url}: {err.strerror or err}") from err
        return proto

    @property
    def local_address(self) -> tuple[str, int]:
        assert self._transport is not None
        return self._transport.get_extra_info("sockname")[:2]

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]
        sock = transport.get_extra_info("socket")
        if sock is not None:  # room for the image stream while the loop is busy (SLAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RECEIVE_BUFFER_BYTES)
            if receive_stamp.enable(sock.fileno()):
                self._stamped_fd = sock.fileno()

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        # asyncio read this datagram just now: the socket's stamp is its arrival
        fd = self._stamped_fd
        waited = receive_stamp.waited_s(fd) if fd is not None else 0.0
        self._on_data(data, addr[:2], waited)

    def error_received(self, exc: Exception) -> None:
        self.send_errors += 1  # e.g. ICMP port unreachable while the vehicle is not up yet

    def connection_lost(self, exc: Exception | None) -> None:
        # asyncio closes the socket right after this returns, before any woken waiter runs
        self._lost.set()

    def set_peer(self, source: object) -> None:
        if self._transport is not None and self._transport.get_extra_info("peername") is None:
            self.peer = source  # type: ignore[assignment]

    def send(self, data: bytes) -> bool:
        if self._transport is None or self.peer is None or self._transport.is_closing():
            return False
        if self._transport.get_extra_info("peername") is None:
            self._transport.sendto(data, self.peer)
        else:
            self._transport.sendto(data)
        return True

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()

    async def wait_closed(self) -> None:
        if self._transport is not None:
            await self._lost.wait()


class StreamTransport:
    """tcpout (connect) or tcpin (accept one vehicle at a time; later clients are refused)."""

    datagram = False

    def __init__(self, url: LinkUrl, on_data: OnData) -> None:
        self._url = url
        self._on_data = on_data
        self._writer: asyncio.StreamWriter | None = None
        self._server: asyncio.Server | None = None
        self._readers: set[asyncio.Task[None]] = set()
        self.refused_clients = 0

    @classmethod
    async def open(cls, url: LinkUrl, on_data: OnData) -> StreamTransport:
        t = cls(url, on_data)
        try:
            if url.scheme == "tcpout":
                reader, writer = await asyncio.open_connection(url.host, url.port)
                t._attach(reader, writer)
            else:
                t._server = await asyncio.start_server(t._accept, url.host, url.port)
        except OSError as err:
            raise TransportError(f"cannot open {url}: {err.strerror or err}") from err
        return t

    @property
    def local_address(self) -> tuple[str, int]:
        if self._server is not None:
            return self._server.sockets[0].getsockname()[:2]
        assert self._writer is not None
        return self._writer.get_extra_info("sockname")[:2]

    async def _accept(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self._writer is not None and not self._writer.is_closing():
            self.refused_clients += 1
            writer.close()
            return
        self._attach(reader, writer)

    def _attach(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._writer = writer
        task = asyncio.get_running_loop().create_task(self._read(reader, writer))
        self._readers.add(task)
        task.add_done_callback(self._readers.discard)

    async def _read(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        source = str(self._url)
        try:
            while data := await reader.read(65536):
                self._on_data(data, source, 0.0)
        except ConnectionError:
            pass
        finally:
            writer.close()

    def set_peer(self, source: object) -> None:
        """A stream has exactly one peer."""

    def send(self, data: bytes) -> bool:
        if self._writer is None or self._writer.is_closing():
            return False
        self._writer.write(data)
        return True

    def close(self) -> None:
        for task in list(self._readers):
            task.cancel()
        if self._writer is not None:
            self._writer.close()
        if self._server is not None:
            self._server.close()

    async def wait_closed(self) -> None:
        await asyncio.gather(*self._readers, return_exceptions=True)
        if self._writer is not None:
            with contextlib.suppress(ConnectionError):
                await self._writer.wait_closed()
        if self._server is not None:
            await self._server.wait_closed()


class SerialTransport:
    """A POSIX serial device (or pty) in raw mode, read through ``loop.add_reader``."""

    datagram = False

    def __init__(self, url: LinkUrl, fd: int, on_data: OnData) -> None:
        self._url = url
        self._fd: int | None = fd
        self._on_data = on_data
        self._loop = asyncio.get_running_loop()
        self._pending = bytearray()
        self._loop.add_reader(fd, self._readable)

    @classmethod
    async def open(cls, url: LinkUrl, on_data: OnData) -> SerialTransport:
        try:
            fd = os.open(url.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as err:
            raise TransportError(f"cannot open {url}: {err.strerror}") from err
        try:
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            attrs[4] = attrs[5] = BAUD_RATES[url.baud]  # ispeed, ospeed (parse_url checked it)
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except termios.error as err:
            os.close(fd)
            raise TransportError(f"cannot open {url}: not a serial device ({err})") from err
        return cls(url, fd, on_data)

    def _readable(self) -> None:
        assert self._fd is not None
        try:
            data = os.read(self._fd, 65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:  # device gone (e.g. USB unplugged, pty closed)
            self.close()
            return
        if not data:  # hang-up
            self.close()
            return
        self._on_data(data, str(self._url), 0.0)

    def _writable(self) -> None:
        self._flush()

    def _flush(self) -> None:
        assert self._fd is not None
        try:
            n = os.write(self._fd, self._pending)
        except (BlockingIOError, InterruptedError):
            n = 0
        except OSError:  # device gone: drop what is pending, stop using it
            self._pending.clear()
            self.close()
            return
        del self._pending[:n]
        if self._pending:
            self._loop.add_writer(self._fd, self._writable)
        else:
            self._loop.remove_writer(self._fd)

    def set_peer(self, source: object) -> None:
        """A serial line has exactly one peer."""

    def send(self, data: bytes) -> bool:
        if self._fd is None:
            return False
        self._pending += data
        self._flush()
        return True

    def close(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        self._loop.remove_reader(fd)
        self._loop.remove_writer(fd)
        with contextlib.suppress(OSError):
            os.close(fd)

    async def wait_closed(self) -> None:
        """``close`` closes the descriptor at once."""


async def open_transport(url: LinkUrl, on_data: OnData) -> Transport:
    """Open the transport for ``url``; raise :class:`TransportError` naming the URL on failure."""
    if url.scheme in ("udpin", "udpout", "udpbcast"):
        return await UdpTransport.open(url, on_data)
    if url.scheme in ("tcpin", "tcpout"):
        return await StreamTransport.open(url, on_data)
    return await SerialTransport.open(url, on_data)
