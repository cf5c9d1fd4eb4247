"""RTP H.264: the SITL's sender and the GCS's depacketiser/decoder, pure and over loopback UDP."""

import asyncio
import struct

import numpy as np
import pytest

pytest.importorskip("av", reason="the RTP video path needs the 'video' extra")

from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.frames.rtp_h264 import H264Depacketizer, is_rtcp, parse_sender_report
from gcs.frames.rtp_source import RtpH264Source, parse_udp_url
from gcs.frames.video_source import VideoSourceError
from sitl.camera.renderer import Renderer
from sitl.camera.rtp_sender import (
    H264Encoder,
    RtpH264Sender,
    rtp_payloads,
    sender_report,
    split_annexb,
)

CAMERA = CameraSettings(rate_hz=15.0)
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def rendered(n: int) -> list[np.ndarray]:
    """n frames of the SITL's textured floor, flying forward at 1 m."""
    renderer = Renderer(CAMERA, WorldSettings(texture_size_m=3.0), 5)
    return [renderer.render(np.array([0.02 * k, 0.0, 1.0]), LEVEL) for k in range(n)]


def packets(images: list[np.ndarray], rate_hz: float = 15.0) -> list[list[bytes]]:
    """The datagrams (sender report first) of each frame, as the SITL's sender builds them."""
    enc = H264Encoder(CAMERA.width_px, CAMERA.height_px, rate_hz, 1_500_000)
    out, seq = [], 65530  # wraps within the clip
    for k, img in enumerate(images):
        ts = round((100.0 + k / rate_hz) * 90_000)
        frame = [sender_report(7, 1000.0 + k / rate_hz, ts, 0, 0)]
        payloads = rtp_payloads(split_annexb(enc.encode(img, ts)))
        for i, p in enumerate(payloads):
            marker = 0x80 if i == len(payloads) - 1 else 0
            frame.append(struct.pack("!BBHII", 0x80, marker | 96, seq & 0xFFFF, ts, 7) + p)
            seq += 1
        out.append(frame)
    return out


def decoded(datagrams: list[bytes]) -> tuple[list, RtpH264Source]:
    source = RtpH264Source("udp://127.0.0.1:1", clock=lambda: 50.0, wall=lambda: 1000.5)
    frames = [f for d in datagrams if (f := source.feed(d)) is not None]
    return frames, source


def test_frames_survive_encoding_packetising_and_decoding() -> None:
    images = rendered(20)
    datagrams = [d for frame in packets(images) for d in frame]
    frames, source = decoded(datagrams)
    assert len(frames) == 20 and source.depacketizer.counters.lost_packets == 0
    assert any(len(p) > 1200 for p in [b"".join(f) for f in packets(images[:1])])  # FU-A used
    for k, f in enumerate(frames):
        gray = f.image if f.image.ndim == 2 else f.image.mean(axis=2)
        assert np.abs(gray.astype(float) - images[k].astype(float)).mean() < 6.0
        # sender report of this very frame: rendered at 1000 + k/15 (Unix), received at 1000.5
        assert f.latency_s == pytest.approx(0.5 - k / 15.0, abs=1e-6)


def test_a_lost_packet_drops_frames_until_the_next_idr() -> None:
    per_frame = packets(rendered(20))  # IDR every 15 frames (1 s)
    per_frame[3] = per_frame[3][:2] + per_frame[3][3:]  # one packet of frame 3 lost
    frames, source = decoded([d for frame in per_frame for d in frame])
    c = source.depacketizer.counters
    assert c.lost_packets == 1
    assert c.dropped_frames == 15 - 3  # frames 3..14 (no reference), back at the IDR 15
    assert [f.seq for f in frames] == list(range(3 + 5))
    assert source.decode_errors == 0


def test_garbage_and_foreign_streams_are_counted_not_fatal() -> None:
    per_frame = packets(rendered(2))
    foreign = bytearray(per_frame[1][1])
    foreign[8:12] = (99).to_bytes(4, "big")  # another SSRC, alone: not the stream
    garbage = [b"", b"\x00" * 40, b"\x80\x00" + b"\xff" * 20, b"\xa0\x60" + b"\x00" * 10 + b"\xff"]
    datagrams = [d for f in per_frame for d in f]
    frames, source = decoded(garbage + datagrams[:3] + [bytes(foreign)] + datagrams[3:])
    assert len(frames) == 2
    c = source.depacketizer.counters
    assert c.malformed == len(garbage) and c.foreign_packets == 1


def test_a_restarted_camera_new_ssrc_is_followed() -> None:
    first = [d for f in packets(rendered(3)) for d in f]
    restarted = []
    for d in (d for f in packets(rendered(20)) for d in f):
        d = bytearray(d)
        if not is_rtcp(bytes(d)):
            d[8:12] = (1234).to_bytes(4, "big")
        restarted.append(bytes(d))
    frames, source = decoded(first + restarted)
    assert len(frames) == 3 + 5  # the new stream from its first full IDR (frame 15) on
    c = source.depacketizer.counters
    assert c.malformed == 0 and c.foreign_packets == 7  # probation: the 8th is the stream's


def test_stap_a_and_sender_reports() -> None:
    depack = H264Depacketizer()
    sps, pps, idr = b"\x67\x01\x02", b"\x68\x03", b"\x65" + b"\x10" * 50
    stap = b"\x18" + b"".join(len(n).to_bytes(2, "big") + n for n in (sps, pps))
    header = struct.pack("!BBHII", 0x80, 96, 1, 9000, 3)
    assert depack.feed(header + stap) is None
    last = struct.pack("!BBHII", 0x80, 0x80 | 96, 2, 9000, 3)
    au = depack.feed(last + idr)
    assert au is not None and au.idr and au.rtp_timestamp == 9000
    assert split_annexb(au.annexb) == [sps, pps, idr]
    sr = sender_report(3, 1_700_000_000.25, 9000, 2, 60)
    assert is_rtcp(sr) and not is_rtcp(header)
    report = parse_sender_report(sr)
    assert report is not None and report.rtp_timestamp == 9000
    assert report.unix_s == pytest.approx(1_700_000_000.25, abs=1e-6)


def test_udp_url_parsing() -> None:
    assert parse_udp_url("udp://:5600") == ("0.0.0.0", 5600)
    assert parse_udp_url("udp://127.0.0.1:5600") == ("127.0.0.1", 5600)
    for bad in ("rtsp://x:5600", "udp://:0", "udp://:port", "udp://5600"):
        with pytest.raises(VideoSourceError):
            parse_udp_url(bad)


def test_loopback_stream_from_the_sitl_sender() -> None:
    """The SITL's sender to the GCS's source over a real UDP socket, with measured latency."""
    images = rendered(10)

    async def main() -> list:
        source = RtpH264Source(f"udp://127.0.0.1:{_free_port()}", grayscale=True)
        got: list = []

        async def rx() -> None:
            async for f in source.frames():
                got.append(f)

        task = asyncio.create_task(rx())
        await asyncio.sleep(0.1)
        sender = RtpH264Sender(f"udp://127.0.0.1:{source.port}", 320, 240, 15.0)
        for k, img in enumerate(images):
            sender.send(img, k / 15.0)
            await asyncio.sleep(1 / 30)
        await asyncio.sleep(0.2)
        task.cancel()
        sender.close()
        return got

    got = asyncio.run(main())
    assert [f.seq for f in got] == list(range(10))
    assert all(f.image.shape == (240, 320) for f in got)
    assert all(f.latency_s is not None and 0.0 <= f.latency_s < 0.5 for f in got)
    assert [f.t_s for f in got] == sorted(f.t_s for f in got)


def _free_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
