"""The simulated camera as an H.264 RTP stream over UDP (the PX4 simulation convention: port
5600, payload type 96, the stream QGroundControl shows), encoded with PyAV (libx264).

Each frame is one access unit: x264 in zero-latency mode (no B-frames, no lookahead, one
slice, SPS/PPS repeated before every IDR, an IDR every second), packetised per RFC 6184
(single NAL unit packets, FU-A fragments beyond ``MAX_PAYLOAD_BYTES``; the marker bit on the
frame's last packet). The RTP timestamp is the exposure's simulation time at 90 kHz. Before
each frame an RTCP sender report on the same port (rtcp-mux, RFC 5761) pairs that timestamp
with the sender's wall clock (Unix time), so a receiver on a synchronised clock measures
the render -> receive latency.

PyAV is the optional extra ``video`` (``pip install -e '.[video]'``): its wheels bundle FFmpeg
(LGPL) together with libx264 (GPL-2+), which is why it is not a default dependency.
"""

from __future__ import annotations

import re
import socket
import struct
import time
from collections.abc import Callable
from fractions import Fraction

import numpy as np

from core.mavlink.urls import parse_url

RTP_CLOCK_HZ = 90_000
PAYLOAD_TYPE = 96
MAX_PAYLOAD_BYTES = 1200  # fits a 1500-byte Ethernet MTU with IP/UDP/RTP headers
NTP_UNIX_OFFSET_S = 2_208_988_800
MISSING = "the RTP video sender needs PyAV: pip install -e '.[video]'"
_START_CODE = re.compile(b"\x00\x00\x01")


def split_annexb(data: bytes) -> list[bytes]:
    """The NAL units of an Annex B byte stream (3- or 4-byte start codes removed)."""
    starts = [m.end() for m in _START_CODE.finditer(data)]
    nals = []
    for i, s in enumerate(starts):
        end = starts[i + 1] - 3 if i + 1 < len(starts) else len(data)
        nal = data[s:end].rstrip(b"\x00") if i + 1 < len(starts) else data[s:end]
        if nal:
            nals.append(nal)
    return nals


def rtp_payloads(nals: list[bytes], max_bytes: int = MAX_PAYLOAD_BYTES) -> list[bytes]:
    """RFC 6184 payloads for one access unit: one packet per small NAL, FU-A fragments for
    a NAL larger than ``max_bytes``."""
    out: list[bytes] = []
    for nal in nals:
        if len(nal) <= max_bytes:
            out.append(nal)
            continue
        header, body, step = nal[0], nal[1:], max_bytes - 2
        indicator = (header & 0xE0) | 28
        for i in range(0, len(body), step):
            fu = header & 0x1F
            if i == 0:
                fu |= 0x80
            if i + step >= len(body):
                fu |= 0x40
            out.append(bytes([indicator, fu]) + body[i : i + step])
    return out


def sender_report(ssrc: int, unix_s: float, rtp_timestamp: int, packets: int, octets: int) -> bytes:
    """An RTCP sender report without report blocks (28 bytes)."""
    ntp = unix_s + NTP_UNIX_OFFSET_S
    seconds = int(ntp)
    fraction = int((ntp - seconds) * 2**32) & 0xFFFFFFFF
    return struct.pack(
        "!BBHIIIIII",
        0x80,
        200,
        6,
        ssrc,
        seconds & 0xFFFFFFFF,
        fraction,
        rtp_timestamp,
        packets & 0xFFFFFFFF,
        octets & 0xFFFFFFFF,
    )


class H264Encoder:
    """Zero-latency x264 encoder for (H, W) gray or (H, W, 3) BGR uint8 frames."""

    def __init__(self, width_px: int, height_px: int, rate_hz: float, bitrate_bps: int) -> None:
        try:
            import av
        except ImportError as err:
            raise RuntimeError(MISSING) from err
        self._av = av
        ctx = av.CodecContext.create("libx264", "w")
        ctx.width, ctx.height, ctx.pix_fmt = width_px, height_px, "yuv420p"
        ctx.time_base = Fraction(1, RTP_CLOCK_HZ)
        ctx.framerate = Fraction(rate_hz).limit_denominator(1000)
        ctx.gop_size = max(1, round(rate_hz))
        ctx.max_b_frames = 0
        ctx.thread_count = 1
        ctx.bit_rate = bitrate_bps
        ctx.options = {"preset": "ultrafast", "tune": "zerolatency", "repeat-headers": "1"}
        self.ctx = ctx

    def encode(self, image: np.ndarray, pts: int) -> bytes:
        """The Annex B access unit of one frame (pts in 90 kHz ticks)."""
        fmt = "gray" if image.ndim == 2 else "bgr24"
        frame = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format=fmt)
        frame = frame.reformat(format="yuv420p")
        frame.pts = pts
        return b"".join(bytes(p) for p in self.ctx.encode(frame))


class RtpH264Sender:
    """Sends frames to ``url`` (``udp://host:port``) as RTP H.264 with RTCP sender reports.

    ssrc, first_sequence: the stream's identifiers (from the simulation seed);
    wall: the wall clock for the sender reports [s, Unix].
    """

    def __init__(
        self,
        url: str,
        width_px: int,
        height_px: int,
        rate_hz: float,
        *,
        bitrate_bps: int = 1_500_000,
        ssrc: int = 0x6765_6272,
        first_sequence: int = 0,
        wall: Callable[[], float] = time.time,
    ) -> None:
        if not url.startswith("udp://"):
            raise ValueError(f"RTP video destination must be udp://host:port, got {url!r}")
        parsed = parse_url(url)
        host = "127.0.0.1" if parsed.host in ("", "0.0.0.0") else parsed.host
        self.destination = (host, parsed.port)
        self.encoder = H264Encoder(width_px, height_px, rate_hz, bitrate_bps)
        self.ssrc = ssrc & 0xFFFFFFFF
        self.seq = first_sequence & 0xFFFF
        self.wall = wall
        self.packets = 0
        self.octets = 0
        self.send_errors = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    @property
    def port(self) -> int:
        return self.destination[1]

    def send(self, image: np.ndarray, t_s: float) -> int:
        """Encode and send one frame exposed at simulation time ``t_s`` [s] (rendered just
        now); returns the number of RTP packets sent."""
        rendered_unix_s = self.wall()  # the report dates the frame, encoding included
        timestamp = round(t_s * RTP_CLOCK_HZ) & 0xFFFFFFFF
        au = self.encoder.encode(image, round(t_s * RTP_CLOCK_HZ))
        payloads = rtp_payloads(split_annexb(au))
        self._send(sender_report(self.ssrc, rendered_unix_s, timestamp, self.packets, self.octets))
        for i, payload in enumerate(payloads):
            marker = 0x80 if i == len(payloads) - 1 else 0
            header = struct.pack(
                "!BBHII", 0x80, marker | PAYLOAD_TYPE, self.seq, timestamp, self.ssrc
            )
            self._send(header + payload)
            self.seq = (self.seq + 1) & 0xFFFF
            self.packets += 1
            self.octets += len(payload)
        return len(payloads)

    def _send(self, datagram: bytes) -> None:
        try:
            self._sock.sendto(datagram, self.destination)
        except OSError:  # nobody listening (ICMP refused) or a full buffer: a lost datagram
            self.send_errors += 1

    def close(self) -> None:
        self._sock.close()
