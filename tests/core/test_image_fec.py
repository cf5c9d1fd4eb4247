"""Parity chunks of the image stream (docs/image-protocol.md, "Parity"): lost chunks within
the parity budget are rebuilt bit-identically, beyond it the frame is dropped and counted;
the plain stream is unchanged; absurd parity cannot grow memory or splice frames."""

import asyncio
import math
import socket

import cv2
import numpy as np
import pydantic
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from core.camera import fec
from core.camera.image_protocol import PAYLOAD_BYTES, frame_messages, jpeg_encode
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.frames.frame import Frame
from gcs.frames.reassembler import FrameReassembler
from gcs.link.connection import MavlinkConnection
from sitl.camera.stream import CameraFeed
from tests.support.fuzz_settings import FUZZ

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
FRACTION = 0.2
IDS = {"target_system": 1, "target_component": 1, "own_system": 255, "own_component": 190}
IMAGE_TYPES = ("CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA")


@pytest.fixture(scope="module")
def caps() -> list:
    """Four real rendered frames with parity (moving camera, 0.9 m above the floor)."""
    feed = CameraFeed(
        CameraSettings(fec_parity_fraction=FRACTION, header_copies=1),
        WorldSettings(texture_size_m=3.0),
        seed=4,
    )
    return [feed.capture(k / 15.0, np.array([0.02 * k, 0.0, 0.9]), LEVEL) for k in range(4)]


def jpeg_of(msgs: list) -> bytes:
    hs = msgs[1]
    return b"".join(bytes(m.data) for m in msgs[2 : 2 + hs.packets])[: hs.size]


def decoded(jpeg: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_UNCHANGED)


def parity_count(msgs: list) -> int:
    return len(msgs) - 2 - msgs[1].packets


def without(msgs: list, lost: set[int]) -> list:
    """The frame's messages less the chunks at positions ``lost`` (0 = first data chunk)."""
    return msgs[:2] + [m for i, m in enumerate(msgs[2:]) if i not in lost]


def over_udp(msgs: list) -> tuple[list[Frame], FrameReassembler]:
    """Send the messages as one datagram each over loopback UDP to a real GCS connection
    and reassemble what it publishes."""

    async def main() -> tuple[list[Frame], FrameReassembler]:
        conn = await MavlinkConnection.open("udpin://127.0.0.1:0", heartbeat=False, **IDS)
        out, frames = FrameReassembler(), []

        def on_image(msg: object) -> None:
            frame = out.feed(msg)
            if frame is not None:
                frames.append(frame)

        for kind in IMAGE_TYPES:
            conn.bus.add_listener(kind, on_image)
        packer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        port = conn.transport.local_address[1]  # type: ignore[attr-defined]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
            for m in msgs:
                tx.sendto(m.pack(packer), ("127.0.0.1", port))
                packer.seq = (packer.seq + 1) % 256
            for _ in range(400):  # up to 2 s for the loop to read them all
                if conn.stats.accepted >= len(msgs):
                    break
                await asyncio.sleep(0.005)
        await conn.close()
        assert conn.stats.accepted == len(msgs)  # loopback lost nothing: losses are ours
        return frames, out

    return asyncio.run(main())


def test_plain_stream_is_unchanged_and_parity_follows_it(caps: list) -> None:
    cap = caps[0]
    hs = cap.messages[1]
    jpeg = jpeg_of(cap.messages)
    plain = frame_messages(jpeg, hs.width, hs.height, 70, cap.t_s, cap.seq)
    assert frame_messages(jpeg, hs.width, hs.height, 70, cap.t_s, cap.seq, 0.0) == plain
    assert len(plain) == 2 + hs.packets
    packer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    assert [m.pack(packer) for m in cap.messages[: len(plain)]] == [m.pack(packer) for m in plain]
    parity = cap.messages[len(plain) :]
    assert len(parity) == math.ceil(FRACTION * hs.packets)  # one group below 129 chunks
    tag = cap.seq % 16
    assert [m.seqnr for m in parity] == [0x8000 | tag << 11 | p for p in range(len(parity))]
    assert all(len(m.data) == PAYLOAD_BYTES for m in parity)


@pytest.mark.parametrize("pattern", ["spread", "burst", "data_and_parity"])
def test_lost_chunks_within_the_budget_are_rebuilt_bit_identical_over_udp(
    caps: list, pattern: str
) -> None:
    a, b, c, _ = caps
    packets, budget = b.messages[1].packets, parity_count(b.messages)
    rng = np.random.default_rng(len(pattern))
    lost = {
        "spread": set(rng.choice(packets, budget, replace=False).tolist()),
        "burst": set(range(10, 10 + budget)),
        "data_and_parity": set(range(packets - budget + 2, packets + 2)),  # 2 of the parity
    }[pattern]
    assert len(lost) == budget
    frames, out = over_udp(a.messages + without(b.messages, lost) + c.messages)
    assert [f.seq for f in frames] == [a.seq, b.seq, c.seq]
    np.testing.assert_array_equal(frames[1].image, decoded(jpeg_of(b.messages)))
    lost_data = sum(i < packets for i in lost)
    assert out.fec.as_dict() == {
        "recovered_frames": 1,
        "recovered_chunks": lost_data,
        "unrecoverable": 0,
        "parity_unused": parity_count(a.messages) + parity_count(c.messages),
        "bad_parity": 0,
    }
    assert out.counters.completed == 3 and out.counters.dropped_incomplete == 0


def test_a_frame_beyond_the_budget_is_dropped_and_counted_over_udp(caps: list) -> None:
    a, b, c, _ = caps
    lost = set(range(5, 5 + parity_count(b.messages) + 1))  # one chunk more than the parity
    frames, out = over_udp(a.messages + without(b.messages, lost) + c.messages)
    assert [f.seq for f in frames] == [a.seq, c.seq]
    assert out.counters.dropped_incomplete == 1 and out.fec.unrecoverable == 1
    assert out.fec.recovered_frames == 0
    np.testing.assert_array_equal(frames[1].image, decoded(jpeg_of(c.messages)))


def test_a_large_frame_in_several_interleaved_groups_survives_a_long_burst() -> None:
    """~85 KB of noise: 3 groups; a burst of 3 x parity-per-group consecutive data chunks
    is spread over the groups by the interleaving and rebuilt."""
    image = np.random.default_rng(0).integers(0, 255, (240, 320), dtype=np.uint8)
    jpeg = jpeg_encode(image, 95)
    msgs = frame_messages(jpeg, 320, 240, 95, 1.0, 7, parity_fraction=0.1)
    packets = msgs[1].packets
    groups = fec.groups(packets)
    assert groups == 3 and parity_count(msgs) == groups * fec.parity_per_group(packets, 0.1)
    out = FrameReassembler()
    burst = set(range(40, 40 + parity_count(msgs)))
    frame = [out.feed(m) for m in without(msgs, burst)][-1]
    np.testing.assert_array_equal(frame.image, decoded(jpeg))
    assert out.fec.recovered_chunks == len(burst)


def test_parity_of_another_frame_does_not_splice_two_frames(caps: list) -> None:
    """Frame a loses its last 5 data chunks and its parity, b its trigger, handshake and all
    but its last 4 data chunks: b's data fill 4 of a's 5 holes, b's parity (tagged b) must not
    rebuild the fifth."""
    a, b, c, _ = caps
    pa, pb = a.messages[1].packets, b.messages[1].packets
    assert pa == pb
    tail_of_b = b.messages[2 + pb - 4 :]  # b's last 4 data chunks and its parity
    msgs = a.messages[: 2 + pa - 5] + tail_of_b + c.messages
    out = FrameReassembler()
    delivered = [f.seq for f in map(out.feed, msgs) if f is not None]
    assert delivered == [c.seq]
    assert out.counters.dropped_incomplete == 1


def test_absurd_parity_chunks_cannot_grow_memory() -> None:
    """A handshake of 6000 bytes (24 chunks), no data, then parity chunks with every index:
    those beyond the code are counted bad, only what fits max_size_bytes is kept."""
    out = FrameReassembler(max_size_bytes=8 * 1024)
    out.feed(mavlink2.MAVLink_camera_trigger_message(2_000_000, 3))
    out.feed(mavlink2.MAVLink_data_transmission_handshake_message(0, 6000, 64, 48, 24, 253, 80))
    tag, junk = fec.frame_tag(3), bytes(range(253))
    for p in range(fec.PARITY_MAX):
        out.feed(mavlink2.MAVLink_encapsulated_data_message(fec.parity_seqnr(tag, p), junk))
        assert out.buffered_bytes <= out.max_size_bytes
    kept = (8 * 1024 - 6000) // 253
    assert out.buffered_bytes == 6000 + kept * 253
    valid = fec.BLOCKS_MAX - 24  # parity block numbers 24..255
    assert out.fec.bad_parity == fec.PARITY_MAX - valid
    assert out.fec.parity_unused == valid - kept
    out.feed(mavlink2.MAVLink_camera_trigger_message(2_100_000, 4))
    assert out.counters.dropped_incomplete == 1 and out.fec.unrecoverable == 1
    assert out.buffered_bytes == 0


def test_duplicate_parity_is_ignored_and_a_wrong_tag_drops_the_frame(caps: list) -> None:
    a = caps[0]
    packets = a.messages[1].packets
    parity = a.messages[2 + packets :]
    out = FrameReassembler()
    head = without(a.messages, {0, 1})[: 2 + packets - 2]  # all data but chunks 0 and 1
    results = [out.feed(m) for m in [*head, parity[0], parity[0], parity[1]]]
    assert results[-1] is not None and not any(results[:-1])
    assert out.counters.duplicate_chunks == 1 and out.fec.recovered_chunks == 2
    other = FrameReassembler()
    wrong = mavlink2.MAVLink_encapsulated_data_message(
        fec.parity_seqnr(fec.frame_tag(a.seq + 1), 0), bytes(parity[0].data)
    )
    for m in [*head, wrong, *parity]:
        assert other.feed(m) is None
    assert other.counters.dropped_incomplete == 1


def test_the_setting_is_checked() -> None:
    with pytest.raises(pydantic.ValidationError, match="fec_parity_fraction"):
        CameraSettings(fec_parity_fraction=1.5)
    with pytest.raises(ValueError, match="parity fraction"):
        fec.parity_per_group(10, -0.1)


def _small_frame(seq: int) -> list:
    image = np.random.default_rng(seq).integers(0, 255, (48, 64), dtype=np.uint8)
    return frame_messages(jpeg_encode(image, 80), 64, 48, 80, 1.0 + seq, seq, 1.0)


SMALL = _small_frame(1)
random_parity = st.builds(
    mavlink2.MAVLink_encapsulated_data_message,
    st.integers(fec.PARITY_BASE, 0xFFFF) | st.sampled_from([fec.parity_seqnr(1, 0), 0x7FFF]),
    st.binary(min_size=253, max_size=253) | st.binary(max_size=300),
)


@FUZZ
@given(st.lists(st.sampled_from(SMALL) | random_parity, max_size=80))
def test_random_parity_among_real_chunks_stays_bounded(msgs: list) -> None:
    out = FrameReassembler(max_size_bytes=4 * 1024)
    delivered = []
    for m in [*msgs, *_small_frame(1000)]:
        frame = out.feed(m)
        assert out.buffered_bytes <= out.max_size_bytes
        if frame is not None:
            delivered.append(frame.seq)
    assert delivered[-1:] == [1000]  # a good frame after any of that still arrives
