"""One MAVLink connection: transport -> pymavlink parser -> target filter -> message bus.

Only packets from the configured target system/component are published; everything else is
counted in :class:`LinkStats` and dropped (other systems, other components, spoofed packets from
another UDP address once the vehicle's address is known, malformed or wrongly signed packets).
A packet tap sees every received packet of the target system (all its components, also those
not taken) and every sent one (e.g. a :class:`TlogWriter`), so a .tlog holds each component's
packets with their consecutive sequence numbers.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.urls import parse_url
from gcs.link.bus import MessageBus
from gcs.link.heartbeat import gcs_heartbeat, run_heartbeat
from gcs.link.signing import enable_signing
from gcs.link.transport import Transport, open_transport

IMAGE_MESSAGES = frozenset({"CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA"})
CAMERA_PROTOCOL_MESSAGES = frozenset({"CAMERA_INFORMATION", "VIDEO_STREAM_INFORMATION"})
"""Camera protocol v2 answers, taken from the camera components like the image stream."""
"""The image protocol's messages (docs/image-protocol.md), also taken from camera components."""

PacketTap = Callable[[bytes, float], None]  # (raw packet, unix time [s]), e.g. TlogWriter.write


class LinkError(RuntimeError):
    """Base of the link's errors."""


class NoHeartbeatError(LinkError, TimeoutError):
    """No HEARTBEAT from the target within the timeout; the message says what was seen instead."""


@dataclass
class LinkStats:
    """Counters of one connection (packets unless named otherwise)."""

    bytes_received: int = 0
    packets_received: int = 0  # decoded packets, before any filtering
    accepted: int = 0  # from the target, published on the bus
    malformed: int = 0  # bad CRC, bad length, garbage bytes, truncated datagrams
    bad_signature: int = 0  # unsigned or wrongly signed while signing is enabled
    unknown_id: int = 0  # well-formed but not in the dialect (still filtered by sender)
    foreign_address: int = 0  # UDP datagrams from another address than the vehicle's
    seq_lost: int = 0  # target-system packets missing by their senders' sequence numbers
    sent: int = 0
    send_dropped: int = 0  # nothing to send to yet (udpin before the vehicle spoke)
    ignored: Counter[tuple[int, int]] = field(default_factory=Counter)  # (sysid, compid) -> n
    heartbeats: Counter[tuple[int, int]] = field(default_factory=Counter)  # from any sender


class MavlinkConnection:
    """Asyncio MAVLink endpoint. Create with :meth:`open`; close with :meth:`close`."""

    def __init__(
        self,
        url: str,
        *,
        target_system: int,
        target_component: int,
        own_system: int,
        own_component: int,
        signing_key: bytes | None = None,
        relock_after_s: float = 5.0,
        clock: Callable[[], float] = time.monotonic,
        camera_components: Iterable[int] = (),
    ) -> None:
        """Only the target's messages are taken, plus the image-protocol and camera-protocol
        messages (:data:`IMAGE_MESSAGES`, :data:`CAMERA_PROTOCOL_MESSAGES`) of
        ``camera_components`` of the target system."""
        self.url = url
        self.target_system = target_system
        self.target_component = target_component
        self.camera_senders = frozenset((target_system, c) for c in camera_components)
        self.mav = mavlink.MAVLink(None, srcSystem=own_system, srcComponent=own_component)
        self.mav.robust_parsing = True
        if signing_key is not None:
            enable_signing(self.mav, signing_key)
        self.bus = MessageBus()
        self.stats = LinkStats()
        self.clock = clock
        self._relock_after_s = relock_after_s
        self._transport: Transport | None = None
        self._peer: object | None = None
        self._peer_rx_s = -float("inf")
        self._taps: list[PacketTap] = []
        self._last_seq: dict[tuple[int, int], int] = {}
        self._heartbeat_task: asyncio.Task[None] | None = None
        self._target_heartbeat = asyncio.Event()

    @classmethod
    async def open(cls, url: str, *, heartbeat: bool = True, **kwargs: Any) -> MavlinkConnection:
        """Open the transport of ``url`` and start the 1 Hz GCS heartbeat (unless disabled)."""
        conn = cls(url, **kwargs)
        conn._transport = await open_transport(parse_url(url), conn._on_data)
        if heartbeat:
            conn._heartbeat_task = asyncio.get_running_loop().create_task(
                run_heartbeat(conn.send, conn.mav), name=f"gcs-heartbeat {url}"
            )
        return conn

    @property
    def transport(self) -> Transport:
        assert self._transport is not None, "connection not open"
        return self._transport

    # ---- taps -------------------------------------------------------------------------------
    def add_tap(self, tap: PacketTap) -> None:
        """Call ``tap(packet, unix_time_s)`` for every received packet of the target system and
        every sent packet."""
        self._taps.append(tap)

    def remove_tap(self, tap: PacketTap) -> None:
        if tap in self._taps:
            self._taps.remove(tap)

    def _tee(self, packet: bytes, unix_time_s: float) -> None:
        for tap in self._taps:
            tap(packet, unix_time_s)

    # ---- sending ----------------------------------------------------------------------------
    def send(self, msg: Any, *, record: bool = True) -> bool:
        """Pack (sequence number, signature) and send ``msg``; False if there is no peer yet.
        The sequence number advances only with a packet really sent (and tapped), so the
        vehicle and the .tlog see consecutive numbers. ``record`` False: not tapped (a
        message carrying a secret, SETUP_SIGNING, never reaches the .tlog)."""
        packet = bytes(msg.pack(self.mav))
        if not self.transport.send(packet):
            self.stats.send_dropped += 1
            return False
        self.mav.seq = (self.mav.seq + 1) % 256
        self.stats.sent += 1
        if record:
            self._tee(packet, time.time())
        return True

    def start_signing(self, key: bytes) -> None:
        """Sign from now on and accept only packets signed with ``key``; the target's next
        (signed) HEARTBEAT is waited for anew by :meth:`wait_heartbeat`."""
        enable_signing(self.mav, key)
        self._target_heartbeat.clear()

    # ---- receiving --------------------------------------------------------------------------
    def _reset_parser(self) -> None:
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink.HEADER_LEN_V1 + 2

    def _on_data(self, data: bytes, source: object, waited_s: float = 0.0) -> None:
        """A received chunk that waited ``waited_s`` [s] in the kernel: its messages are
        stamped with its arrival on :attr:`clock`, not with the (later) time it was read."""
        st = self.stats
        rx_s = self.clock() - waited_s
        st.bytes_received += len(data)
        datagram = self.transport.datagram
        if (
            datagram
            and self._peer is not None
            and source != self._peer
            and rx_s - self._peer_rx_s < self._relock_after_s
        ):
            st.foreign_address += 1  # not the vehicle's address (the vehicle spoke recently)
            return
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception:  # robust parsing should not raise; never let a packet kill the link
            st.malformed += 1
            self._reset_parser()
            return
        if datagram and self.mav.buf_len() > 0:
            st.malformed += 1  # a truncated packet at the end of the datagram
            self._reset_parser()
        for msg in msgs:
            self._on_message(msg, source, rx_s)

    def _on_message(self, msg: Any, source: object, rx_s: float) -> None:
        st = self.stats
        msg_type = msg.get_type()
        if msg_type == "BAD_DATA":
            if "signature" in str(getattr(msg, "reason", "")):
                st.bad_signature += 1
            else:
                st.malformed += 1
            return
        st.packets_received += 1
        if msg_type.startswith("UNKNOWN"):
            st.unknown_id += 1
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg_type == "HEARTBEAT":
            st.heartbeats[sender] += 1
        msg._timestamp = time.time()
        if sender[0] == self.target_system:
            seq, last = msg.get_seq(), self._last_seq.get(sender)
            if last is not None:
                st.seq_lost += (seq - last - 1) % 256
            self._last_seq[sender] = seq
            if self._taps:
                self._tee(bytes(msg.get_msgbuf()), msg._timestamp)
        if sender != (self.target_system, self.target_component) and not (
            sender in self.camera_senders
            and (msg_type in IMAGE_MESSAGES or msg_type in CAMERA_PROTOCOL_MESSAGES)
        ):
            st.ignored[sender] += 1
            return
        if self._transport is not None and self.transport.datagram and source != self._peer:
            self._peer = source
            self.transport.set_peer(source)
            if self._heartbeat_task is not None:
                self.send(gcs_heartbeat(self.mav))  # greet the vehicle at once
        self._peer_rx_s = rx_s
        st.accepted += 1
        msg.rx_time_s = rx_s
        if msg_type == "HEARTBEAT":
            self._target_heartbeat.set()
        self.bus.publish(msg)

    # ---- heartbeat wait ---------------------------------------------------------------------
    async def wait_heartbeat(self, timeout_s: float) -> Any:
        """The target's first HEARTBEAT; raise :class:`NoHeartbeatError` saying what was seen."""
        try:
            await asyncio.wait_for(self._target_heartbeat.wait(), timeout_s)
        except TimeoutError:
            raise NoHeartbeatError(self._no_heartbeat_message(timeout_s)) from None
        return self.bus.latest("HEARTBEAT")

    def _no_heartbeat_message(self, timeout_s: float) -> str:
        st = self.stats
        seen = [f"saw {st.packets_received} packets"]
        others = sorted(st.heartbeats)
        if others:
            who = ", ".join(f"system {s} component {c}" for s, c in others)
            seen.append(f"heartbeats from {who} only")
        for count, what in (
            (st.malformed, "malformed"),
            (st.bad_signature, "with a bad signature" + self._signature_detail()),
            (st.foreign_address, "from another address than the vehicle's"),
        ):
            if count:
                seen.append(f"{count} {what}")
        return (
            f"no HEARTBEAT from system {self.target_system} component {self.target_component} "
            f"on {self.url} within {timeout_s:.1f} s; " + "; ".join(seen)
        )

    def _signature_detail(self) -> str:
        """Why packets failed the signature check: signed with another key, or unsigned."""
        other = self.mav.signing.badsig_count  # pymavlink: signed, signature not ours
        unsigned = max(0, self.stats.bad_signature - other)
        why = []
        if other:
            why.append(f"{other} signed with another key than ours")
        if unsigned:
            why.append(f"{unsigned} unsigned")
        return f" ({', '.join(why)})" if why else ""

    # ---- lifecycle --------------------------------------------------------------------------
    async def close(self) -> None:
        """Stop the heartbeat and close the transport (idempotent); returns once the socket is
        really closed, so its port can be bound again at once."""
        if self._heartbeat_task is not None:
            self._heartbeat_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._heartbeat_task
            self._heartbeat_task = None
        if self._transport is not None:
            self._transport.close()
            await self._transport.wait_closed()
