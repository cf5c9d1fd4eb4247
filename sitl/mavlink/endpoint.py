"""The vehicle's MAVLink endpoint: links (transport + parser + encoder + stream schedule),
frame decoding with counted rejects, and sending to one peer or to every link.

Bad input is never fatal: garbage bytes, wrong CRCs, truncated frames and unknown message ids
are counted in :class:`Counters` and dropped. UDP datagrams are parsed on their own (a
garbage datagram cannot swallow the start of the next one).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, fields
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.mavlink.signing import enable_signing, is_signature_reject
from sitl.mavlink.streams import StreamScheduler
from sitl.mavlink.transports import Chunk, Transport

log = logging.getLogger("sitl")

STATUSTEXT_LEN = 50


@dataclass(slots=True)
class Counters:
    """What the endpoint received and what it did with it (exposed in SYS_STATUS and logs)."""

    frames: int = 0
    bad_frames: int = 0
    """garbage bytes, wrong CRC, truncated or malformed frames"""
    bad_signature: int = 0
    """unsigned or wrongly signed frames while signing is enabled"""
    unknown_messages: int = 0
    """valid frames with a message id this dialect does not know"""
    foreign_target: int = 0
    """addressed to another system or component"""
    unhandled: int = 0
    """known messages the vehicle does not act on"""
    rejected_setpoints: int = 0
    commands: int = 0
    sent: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def summary(self) -> str:
        return " ".join(f"{k}={v}" for k, v in self.as_dict().items())


@dataclass(slots=True)
class Inbound:
    """A decoded message, the link it came on and the peer/stream to reply to."""

    msg: Any
    link: Link
    stream: object


class Link:
    """One transport with its own parsers, encoder (sequence numbers) and stream schedule."""

    def __init__(
        self,
        transport: Transport,
        sysid: int,
        compid: int,
        schedule: StreamScheduler,
        counters: Counters,
        signing_key: bytes | None = None,
    ) -> None:
        self.transport = transport
        self.schedule = schedule
        self._counters = counters
        self._signing_key = signing_key
        self._min_ticks = 0
        self._sysid = sysid
        self._encoder = self._new_encoder(compid)
        self._component_encoders: dict[int, mav.MAVLink] = {compid: self._encoder}
        self._parsers: dict[object, mav.MAVLink] = {}

    def _new_encoder(self, compid: int) -> mav.MAVLink:
        encoder = mav.MAVLink(None, srcSystem=self._sysid, srcComponent=compid)
        if self._signing_key is not None:
            enable_signing(encoder, self._signing_key)
            encoder.signing.timestamp = max(encoder.signing.timestamp, self._min_ticks)
        return encoder

    def set_signing_key(self, key: bytes | None, min_ticks: int = 0) -> None:
        """Sign with ``key`` from the next packet on and accept only packets signed with it
        (None: no signing); the signing timestamp starts at ``min_ticks`` at least. Each
        component keeps its sequence numbers."""
        self._signing_key, self._min_ticks = key, min_ticks
        for compid, old in list(self._component_encoders.items()):
            encoder = self._new_encoder(compid)
            encoder.seq = old.seq
            self._component_encoders[compid] = encoder
        self._encoder = self._component_encoders[self._encoder.srcComponent]
        self._parsers.clear()  # new parsers, with the key

    def _parser(self, stream: object) -> mav.MAVLink:
        parser = self._parsers.get(stream)
        if parser is None:
            if len(self._parsers) > 64:  # many UDP peers over time: keep the table bounded
                self._parsers.clear()
            parser = mav.MAVLink(None)
            parser.robust_parsing = True
            if self._signing_key is not None:  # each peer is its own signing stream
                enable_signing(parser, self._signing_key, sign_outgoing=False)
            self._parsers[stream] = parser
        return parser

    def decode(self, chunk: Chunk) -> list[Any]:
        """Messages in ``chunk``; rejects are counted, never raised."""
        parser = self._parser(chunk.stream)
        out = []
        c = self._counters
        try:
            msgs = parser.parse_buffer(chunk.data) or []
        except Exception:  # pymavlink raises on a few malformed inputs even when robust
            msgs = []
            c.bad_frames += 1
            self._reset(parser)
        for m in msgs:
            if isinstance(m, mav.MAVLink_bad_data):
                if is_signature_reject(m):
                    c.bad_signature += 1
                else:
                    c.bad_frames += 1
            elif isinstance(m, mav.MAVLink_unknown):
                c.unknown_messages += 1
            else:
                c.frames += 1
                out.append(m)
        if chunk.datagram:
            if parser.buf_len() > 0:
                c.bad_frames += 1  # a truncated frame at the end of the datagram
            self._reset(parser)
        if out:
            self.transport.learn_peer(chunk.stream)
        return out

    @staticmethod
    def _reset(parser: mav.MAVLink) -> None:
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mav.HEADER_LEN_V1 + 2

    def pack(self, msg: Any, component: int | None = None) -> bytes:
        """Frame ``msg`` as the vehicle's component, or as another ``component`` of the same
        system (a camera); each component numbers its own packets."""
        encoder = self._encoder if component is None else self._component_encoders.get(component)
        if encoder is None:
            assert component is not None  # the vehicle's own encoder always exists
            encoder = self._component_encoders[component] = self._new_encoder(component)
        data = msg.pack(encoder)
        encoder.seq = (encoder.seq + 1) % 256
        return bytes(data)

    def send(self, msg: Any, component: int | None = None) -> None:
        self.transport.write(self.pack(msg, component))
        self._counters.sent += 1

    def reply(self, stream: object, msg: Any, component: int | None = None) -> None:
        """``msg`` to the peer of ``stream``, from the vehicle's component or ``component``."""
        self.transport.reply(stream, self.pack(msg, component))
        self._counters.sent += 1


class Endpoint:
    """All links of the vehicle."""

    def __init__(
        self,
        transports: list[Transport],
        sysid: int,
        compid: int,
        default_rates: dict[int, float],
        signing_key: bytes | None = None,
    ) -> None:
        """``signing_key``: sign every frame sent and drop unsigned or wrongly signed ones."""
        if not 1 <= sysid <= 254 or not 1 <= compid <= 254:
            raise ValueError(f"system/component id must be 1..254 (got {sysid}/{compid})")
        self.sysid, self.compid = sysid, compid
        self.counters = Counters()
        self.links = [
            Link(t, sysid, compid, StreamScheduler(default_rates), self.counters, signing_key)
            for t in transports
        ]
        self._statustext_id = 0

    def fds(self) -> list[int]:
        return [fd for link in self.links for fd in link.transport.fileno_list()]

    def receive(self, max_messages: int) -> list[Inbound]:
        """Read what is waiting on every link (at most about ``max_messages`` messages)."""
        out: list[Inbound] = []
        for link in self.links:
            for chunk in link.transport.read():
                out.extend(Inbound(m, link, chunk.stream) for m in link.decode(chunk))
            if len(out) >= max_messages:
                break
        return out

    def broadcast(self, msg: Any, component: int | None = None) -> None:
        """``msg`` on every link, from the vehicle's component or from ``component``."""
        for link in self.links:
            link.send(msg, component)

    def flush(self) -> None:
        for link in self.links:
            link.transport.flush()

    def set_signing_key(self, key: bytes | None, min_ticks: int = 0) -> None:
        """:meth:`Link.set_signing_key` on every link at once."""
        for link in self.links:
            link.set_signing_key(key, min_ticks)

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT on every link; texts over 50 characters go in chunks (MAVLink 2 id/seq)."""
        data = text.encode("ascii", errors="replace")
        if len(data) <= STATUSTEXT_LEN:
            self.broadcast(mav.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i : i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
        if len(data) % STATUSTEXT_LEN == 0:
            chunks.append(b"")  # a full last chunk has no NUL: an empty one ends the text
        for seq, part in enumerate(chunks):
            self.broadcast(mav.MAVLink_statustext_message(severity, part, self._statustext_id, seq))

    def describe(self) -> list[str]:
        return [link.transport.describe() for link in self.links]

    def close(self) -> None:
        for link in self.links:
            link.transport.close()
