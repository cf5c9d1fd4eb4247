"""RTP H.264 depacketisation (RFC 6184) and RTCP sender reports (RFC 3550), pure and bounded.

``H264Depacketizer.feed(datagram)`` takes one UDP datagram and returns the access unit it
completed, if any: the frame's NAL units in Annex B form (start code + NAL) with its RTP
timestamp. Single NAL unit packets (types 1-23), STAP-A (24) and FU-A (28) are understood;
an access unit ends at the RTP marker bit or when a packet of a later timestamp arrives.

Loss handling: a sequence-number gap inside a frame loses that frame; after any loss the
decoder's reference frames are unknown, so frames are dropped until the next IDR (NAL type 5)
arrives. RTCP packets (payload types 200-204) on the same port (rtcp-mux, RFC 5761) or on
the port above are parsed for sender reports, which map RTP time to the sender's wall clock.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, fields

NTP_UNIX_OFFSET_S = 2_208_988_800  # seconds from 1900-01-01 (NTP epoch) to 1970-01-01
START_CODE = b"\x00\x00\x00\x01"
RTP_VERSION = 2
NAL_IDR = 5
NAL_STAP_A = 24
NAL_FU_A = 28
RTCP_SENDER_REPORT = 200
MAX_FRAME_BYTES = 4 * 1024 * 1024  # a larger access unit is dropped (bounded memory)
PROBATION_PACKETS = 8  # packets in a row from a new SSRC before the stream switches to it


@dataclass(slots=True)
class RtpCounters:
    """What happened to the datagrams and frames of one stream."""

    packets: int = 0
    frames: int = 0
    lost_packets: int = 0  # sequence-number gaps
    dropped_frames: int = 0  # incomplete, or waiting for an IDR after a loss
    malformed: int = 0  # not RTP v2, wrong payload type, truncated, unsupported NAL type
    foreign_packets: int = 0  # of another SSRC than the stream's
    sender_reports: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True, slots=True)
class AccessUnit:
    """One coded frame: Annex B bytes, its 32-bit RTP timestamp, whether it holds an IDR."""

    rtp_timestamp: int
    annexb: bytes
    idr: bool


@dataclass(frozen=True, slots=True)
class SenderReport:
    """RTCP SR: the sender's wall clock [s, Unix] at RTP timestamp ``rtp_timestamp``."""

    ssrc: int
    unix_s: float
    rtp_timestamp: int


def parse_sender_report(data: bytes) -> SenderReport | None:
    """The first sender report of a (compound) RTCP packet, None if it has none."""
    i = 0
    while i + 4 <= len(data):
        first, pt, length_words = struct.unpack_from("!BBH", data, i)
        size = 4 * (length_words + 1)
        if first >> 6 != RTP_VERSION or i + size > len(data):
            return None
        if pt == RTCP_SENDER_REPORT and size >= 28:
            ssrc, ntp_s, ntp_frac, rtp_ts = struct.unpack_from("!IIII", data, i + 4)
            return SenderReport(ssrc, ntp_s - NTP_UNIX_OFFSET_S + ntp_frac / 2**32, rtp_ts)
        i += size
    return None


def is_rtcp(data: bytes) -> bool:
    """RFC 5761 demultiplexing: RTCP packet types 200-204 sit where RTP has M + payload type."""
    return len(data) >= 2 and 200 <= data[1] <= 204


class H264Depacketizer:
    """Reassembles H.264 access units of one RTP stream (the first SSRC seen, or a new
    one that sends ``PROBATION_PACKETS`` packets in a row)."""

    def __init__(self, payload_type: int | None = None) -> None:
        """payload_type: accept only this RTP payload type (None: any dynamic one, 96-127)."""
        self.payload_type = payload_type
        self.counters = RtpCounters()
        self.last_report: SenderReport | None = None
        self._ssrc: int | None = None
        self._candidate: int | None = None
        self._candidate_run = 0
        self._next_seq: int | None = None
        self._timestamp: int | None = None
        self._nals: list[bytes] = []
        self._size = 0
        self._broken = False  # a packet of the frame in assembly was lost
        self._need_idr = True  # until the first IDR and after every loss
        self._fu: bytearray | None = None

    @property
    def ssrc(self) -> int | None:
        """The stream's SSRC (None before its first packet)."""
        return self._ssrc

    def require_idr(self) -> None:
        """Drop frames until the next IDR (the decoder could not use the last one)."""
        self._need_idr = True

    def feed(self, data: bytes) -> AccessUnit | None:
        """One datagram (RTP or RTCP); returns the access unit it completed, if any."""
        if is_rtcp(data):
            report = parse_sender_report(data)
            if report is not None:
                self.counters.sender_reports += 1
                self.last_report = report
            return None
        header = self._header(data)
        if header is None:
            self.counters.malformed += 1
            return None
        ssrc, marker, seq, timestamp, payload = header
        if ssrc != self._ssrc and not self._probation(ssrc):
            self.counters.foreign_packets += 1
            return None
        if ssrc == self._ssrc:
            self._candidate_run = 0
        self.counters.packets += 1
        lost = 0
        if self._next_seq is not None and seq != self._next_seq:
            lost = (seq - self._next_seq) & 0xFFFF
            if lost >= 0x8000:  # late or repeated (reordered): dropped
                self.counters.malformed += 1
                return None
            self.counters.lost_packets += lost
            self._broken = True  # the lost packets were this frame's or the next one's
        self._next_seq = (seq + 1) & 0xFFFF
        done = None
        if self._timestamp is not None and timestamp != self._timestamp:
            done = self._finish()  # the previous frame's marker packet did not arrive
            self._broken = lost > 0
        self._timestamp = timestamp
        self._take(payload)
        if marker:
            done = self._finish() or done
        return done

    def _header(self, data: bytes) -> tuple[int, bool, int, int, bytes] | None:
        """(SSRC, marker, sequence number, timestamp, payload) of a well-formed RTP packet."""
        if len(data) < 13 or data[0] >> 6 != RTP_VERSION:
            return None
        first, second, seq, timestamp, ssrc = struct.unpack_from("!BBHII", data)
        pt = second & 0x7F
        if (self.payload_type is None and not 96 <= pt <= 127) or (
            self.payload_type is not None and pt != self.payload_type
        ):
            return None
        start = 12 + 4 * (first & 0x0F)
        if first & 0x10:  # header extension: 16-bit profile, 16-bit length in words
            if len(data) < start + 4:
                return None
            start += 4 + 4 * struct.unpack_from("!H", data, start + 2)[0]
        end = len(data)
        if first & 0x20:  # padding: the last byte counts the padding bytes
            end -= data[-1]
        if end <= start:
            return None
        return ssrc, bool(second & 0x80), seq, timestamp, data[start:end]

    def _probation(self, ssrc: int) -> bool:
        """Whether a packet of another SSRC starts being the stream: the first one, or one
        that sent ``PROBATION_PACKETS`` in a row (a restarted camera), as in RFC 3550."""
        if self._ssrc is not None:
            self._candidate, self._candidate_run = (
                ssrc,
                self._candidate_run + 1 if ssrc == self._candidate else 1,
            )
            if self._candidate_run < PROBATION_PACKETS:
                return False
        self._ssrc, self._candidate, self._candidate_run = ssrc, None, 0
        self._next_seq, self._timestamp, self._nals, self._size, self._fu = None, None, [], 0, None
        self._broken, self._need_idr = False, True
        return True

    def _take(self, payload: bytes) -> None:
        nal_type = payload[0] & 0x1F
        if 1 <= nal_type <= 23:
            self._add(payload)
        elif nal_type == NAL_STAP_A:
            i = 1
            while i + 2 <= len(payload):
                (n,) = struct.unpack_from("!H", payload, i)
                if n == 0 or i + 2 + n > len(payload):
                    self.counters.malformed += 1
                    self._broken = True
                    return
                self._add(payload[i + 2 : i + 2 + n])
                i += 2 + n
        elif nal_type == NAL_FU_A and len(payload) >= 2:
            self._take_fragment(payload)
        else:
            self.counters.malformed += 1
            self._broken = True

    def _take_fragment(self, payload: bytes) -> None:
        indicator, fu_header = payload[0], payload[1]
        if fu_header & 0x80:  # start: rebuild the NAL header from F, NRI and the type
            self._fu = bytearray([(indicator & 0xE0) | (fu_header & 0x1F)])
        if self._fu is None:  # the start fragment was lost
            self._broken = True
            return
        self._fu += payload[2:]
        if len(self._fu) > MAX_FRAME_BYTES:
            self._fu, self._broken = None, True
            return
        if fu_header & 0x40:  # end
            self._add(bytes(self._fu))
            self._fu = None

    def _add(self, nal: bytes) -> None:
        self._size += len(nal) + len(START_CODE)
        if self._size > MAX_FRAME_BYTES:
            self._broken = True
            return
        self._nals.append(nal)

    def _finish(self) -> AccessUnit | None:
        nals, broken, timestamp = self._nals, self._broken or self._fu is not None, self._timestamp
        self._nals, self._size, self._broken, self._fu, self._timestamp = [], 0, False, None, None
        if not nals and not broken:
            return None
        idr = any(n[0] & 0x1F == NAL_IDR for n in nals)
        if broken:
            self._need_idr = True
        if broken or (self._need_idr and not idr):
            self.counters.dropped_frames += 1
            return None
        self._need_idr = False
        self.counters.frames += 1
        assert timestamp is not None
        return AccessUnit(timestamp, b"".join(START_CODE + n for n in nals), idr)
