"""Image protocol: encoder framing, reassembly round trip, loss, lateness, bad input (pure)."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from core.camera.image_protocol import PAYLOAD_BYTES, frame_messages
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.frames.reassembler import FrameReassembler, jpeg_dimensions
from sitl.camera.stream import CameraFeed, ImageStreamer

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


PLAIN = CameraSettings(fec_parity_fraction=0.0, header_copies=1)
"""The plain image protocol (these tests): one trigger and handshake, no parity."""


@pytest.fixture(scope="module")
def feed() -> CameraFeed:
    return CameraFeed(PLAIN, WorldSettings(texture_size_m=3.0), seed=2)


def frames_of(feed: CameraFeed, n: int, t0: float = 0.0) -> list:
    """n captured frames along a short forward path, 1/15 s apart."""
    return [feed.capture(t0 + k / 15.0, np.array([0.02 * k, 0.0, 0.9]), LEVEL) for k in range(n)]


def jpeg_of(msgs: list) -> bytes:
    hs = msgs[1]
    data = b"".join(bytes(m.data) for m in msgs[2:])
    return data[: hs.size]


def test_encoder_framing(feed: CameraFeed) -> None:
    cap = feed.capture(12.345678, np.array([0.0, 0.0, 1.0]), LEVEL)
    trig, hs, *chunks = cap.messages
    assert trig.get_type() == "CAMERA_TRIGGER" and trig.time_usec == 12345678
    assert trig.seq == cap.seq
    assert hs.get_type() == "DATA_TRANSMISSION_HANDSHAKE"
    assert hs.type == mavlink2.MAVLINK_DATA_STREAM_IMG_JPEG
    assert (hs.width, hs.height, hs.payload, hs.jpg_quality) == (320, 240, PAYLOAD_BYTES, 70)
    assert hs.packets == len(chunks) == math.ceil(hs.size / PAYLOAD_BYTES)
    assert [c.seqnr for c in chunks] == list(range(hs.packets))
    assert all(len(c.data) == PAYLOAD_BYTES for c in chunks)
    tail = bytes(chunks[-1].data)[hs.size - (hs.packets - 1) * PAYLOAD_BYTES :]
    assert tail == bytes(len(tail))  # zero padding
    jpeg = jpeg_of(cap.messages)
    assert jpeg[:2] == b"\xff\xd8" and jpeg[-2:] == b"\xff\xd9"
    assert jpeg_dimensions(jpeg) == (320, 240)


def test_messages_pack_and_parse_as_mavlink2(feed: CameraFeed) -> None:
    cap = feed.capture(1.0, np.array([0.0, 0.0, 1.0]), LEVEL)
    tx, rx = mavlink2.MAVLink(None, 1, 1), mavlink2.MAVLink(None, 255, 190)
    parsed = []
    for m in cap.messages:
        parsed += rx.parse_buffer(m.pack(tx)) or []
    assert [p.get_type() for p in parsed] == [m.get_type() for m in cap.messages]
    out = FrameReassembler()
    frames = [f for f in map(out.feed, parsed) if f is not None]
    assert len(frames) == 1


def test_round_trip_equals_the_decoded_jpeg(feed: CameraFeed) -> None:
    out = FrameReassembler()
    for cap in frames_of(feed, 3, t0=5.0):
        results = [out.feed(m) for m in cap.messages]
        assert all(r is None for r in results[:-1])
        frame = results[-1]
        expected = cv2.imdecode(np.frombuffer(jpeg_of(cap.messages), np.uint8), 0)
        np.testing.assert_array_equal(frame.image, expected)
        assert frame.jpeg == jpeg_of(cap.messages)  # kept as received, for the recording
        assert frame.seq == cap.seq and frame.t_s == pytest.approx(cap.t_s, abs=1e-6)
        assert np.mean(np.abs(frame.image.astype(int) - cap.image.astype(int))) < 3.0
    assert out.counters.as_dict() == {
        "completed": 3,
        "dropped_incomplete": 0,
        "dropped_late": 0,
        "bad_handshake": 0,
        "decode_errors": 0,
        "ignored_chunks": 0,
        "duplicate_chunks": 0,
        "repeated_headers": 0,
    }
    assert out.buffered_bytes == 0


@pytest.mark.parametrize("seed", range(4))
def test_lost_chunks_lose_that_frame_only(feed: CameraFeed, seed: int) -> None:
    rng = np.random.default_rng(seed)
    caps = frames_of(feed, 3)
    out = FrameReassembler()
    delivered = []
    for k, cap in enumerate(caps):
        msgs = cap.messages
        if k == 1:
            chunks = msgs[2:]
            lost = set(rng.choice(len(chunks), size=rng.integers(1, 4), replace=False).tolist())
            msgs = msgs[:2] + [c for i, c in enumerate(chunks) if i not in lost]
        delivered += [f for f in map(out.feed, msgs) if f is not None]
    assert [f.seq for f in delivered] == [caps[0].seq, caps[2].seq]
    assert out.counters.dropped_incomplete == 1 and out.counters.completed == 2


def test_lost_handshake_does_not_splice_two_frames(feed: CameraFeed) -> None:
    """Frame 0 loses its tail, frame 1 loses trigger and handshake: nothing is delivered."""
    a, b, c = frames_of(feed, 3)
    out = FrameReassembler()
    msgs = a.messages[:-3] + b.messages[2:] + c.messages
    delivered = [f for f in map(out.feed, msgs) if f is not None]
    assert [f.seq for f in delivered] == [c.seq]
    assert out.counters.dropped_incomplete == 1
    assert out.counters.ignored_chunks == len(b.messages) - 3


def test_frame_without_trigger_is_dropped(feed: CameraFeed) -> None:
    a, b = frames_of(feed, 2)
    out = FrameReassembler()
    delivered = [f for f in map(out.feed, a.messages[1:] + b.messages) if f is not None]
    assert [f.seq for f in delivered] == [b.seq]
    assert out.counters.dropped_incomplete == 1


def test_late_and_slow_frames_are_dropped(feed: CameraFeed) -> None:
    a, b = frames_of(feed, 2)
    out = FrameReassembler(timeout_s=0.5)
    for m in b.messages + a.messages:  # a is older than the frame already delivered
        out.feed(m)
    assert out.counters.completed == 1 and out.counters.dropped_late == 1
    c = feed.capture(10.0, np.array([0.0, 0.0, 1.0]), LEVEL)
    for i, m in enumerate(c.messages):
        out.feed(m, now_s=100.0 + 0.02 * i)  # assembly spans 0.02 s * ~45 > 0.5 s
    assert out.counters.dropped_late == 2
    restart = feed.capture(0.5, np.array([0.0, 0.0, 1.0]), LEVEL)  # vehicle clock restarted
    assert [out.feed(m) for m in restart.messages][-1] is not None


def handshake(**over: int) -> mavlink2.MAVLink_data_transmission_handshake_message:
    f = {"type": 0, "size": 1000, "width": 320, "height": 240, "packets": 4, "payload": 253}
    f.update(over)
    return mavlink2.MAVLink_data_transmission_handshake_message(jpg_quality=70, **f)


@pytest.mark.parametrize(
    "bad",
    [
        {"packets": 65535},
        {"size": 10_000_000, "packets": math.ceil(10_000_000 / 253)},
        {"size": 0, "packets": 0},
        {"payload": 0},
        {"payload": 254, "packets": 4},
        {"packets": 5},
        {"type": mavlink2.MAVLINK_DATA_STREAM_IMG_PNG},
        {"width": 0},
        {"height": 60000},
    ],
)
def test_absurd_handshakes_are_rejected_without_allocating(bad: dict) -> None:
    out = FrameReassembler(max_size_bytes=256 * 1024)
    out.feed(mavlink2.MAVLink_camera_trigger_message(1_000_000, 1))
    out.feed(handshake(**bad))
    assert out.counters.bad_handshake == 1 and out.buffered_bytes == 0
    out.feed(mavlink2.MAVLink_encapsulated_data_message(0, [0] * 253))
    assert out.counters.ignored_chunks == 1


def test_corrupt_jpeg_counts_as_decode_error(feed: CameraFeed) -> None:
    cap = frames_of(feed, 1)[0]
    msgs = list(cap.messages)
    bad = bytearray(msgs[2].data)
    bad[2:40] = bytes(38)  # destroys the header segments after SOI
    msgs[2] = mavlink2.MAVLink_encapsulated_data_message(0, bytes(bad))
    out = FrameReassembler()
    assert all(out.feed(m) is None for m in msgs)
    assert out.counters.decode_errors == 1


def test_jpeg_header_must_match_the_handshake(feed: CameraFeed) -> None:
    cap = frames_of(feed, 1)[0]
    jpeg = jpeg_of(cap.messages)
    lying = frame_messages(jpeg, 640, 480, 70, 1.0, 7)  # claims another size
    out = FrameReassembler()
    assert all(out.feed(m) is None for m in lying)
    assert out.counters.decode_errors == 1


def test_streamer_numbers_frames_and_works_in_colour() -> None:
    s = ImageStreamer(CameraSettings(jpeg_quality=90, fec_parity_fraction=0.0, header_copies=1))
    img = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    m0, m1 = s.encode(img, 0.0), s.encode(img, 0.1)
    assert (m0[0].seq, m1[0].seq, m0[1].jpg_quality) == (0, 1, 90)
    out = FrameReassembler()
    frame = [out.feed(m) for m in m0][-1]
    assert frame.image.shape == (48, 64, 3)


def test_camera_feed_schedule(feed: CameraFeed) -> None:
    class State:
        pos_m = np.array([0.0, 0.0, 1.0])
        q_body_to_world = LEVEL
        vel_m_s = np.zeros(3)

    fresh = CameraFeed(
        PLAIN.model_copy(update={"rate_hz": 10.0}), WorldSettings(texture_size_m=1.0), 0
    )
    times = np.arange(0.0, 1.0, 0.01)
    got = [t for t in times if fresh.poll(float(t), State()) is not None]
    assert len(got) == 10
    np.testing.assert_allclose(np.diff(got), 0.1, atol=0.011)


# --- property test: random and absurd messages -------------------------------------------

u8 = st.integers(0, 255)
triggers = st.builds(
    mavlink2.MAVLink_camera_trigger_message, st.integers(0, 2**64 - 1), st.integers(0, 2**32 - 1)
)
handshakes = st.builds(
    mavlink2.MAVLink_data_transmission_handshake_message,
    st.integers(0, 7),
    st.one_of(st.integers(0, 2**32 - 1), st.integers(0, 2000)),
    st.integers(0, 65535),
    st.integers(0, 65535),
    st.one_of(st.integers(0, 65535), st.integers(0, 10)),
    st.one_of(u8, st.just(253)),
    u8,
)
chunks = st.builds(
    mavlink2.MAVLink_encapsulated_data_message,
    st.one_of(st.integers(0, 65535), st.integers(0, 10)),
    st.one_of(
        st.lists(u8, min_size=253, max_size=253),
        st.lists(st.integers(-5, 300), max_size=300),
        st.binary(max_size=300),
        st.none(),
    ),
)
others = st.sampled_from([mavlink2.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3), None, 42, "x"])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(triggers, handshakes, chunks, others), max_size=60))
def test_reassembler_survives_random_messages(msgs: list) -> None:
    out = FrameReassembler(max_size_bytes=64 * 1024)
    for m in msgs:
        frame = out.feed(m)
        assert out.buffered_bytes <= 64 * 1024
        if frame is not None:
            assert frame.image.ndim in (2, 3)
    c = out.counters
    handshake_count = sum(
        isinstance(m, mavlink2.MAVLink_data_transmission_handshake_message) for m in msgs
    )
    settled = (
        c.completed + c.dropped_incomplete + c.dropped_late + c.bad_handshake + c.decode_errors
    )
    # every handshake settles its frame, is a copy of the pending one (repeated_headers, which
    # also counts trigger copies) or is the one still pending
    assert settled <= handshake_count <= settled + c.repeated_headers + 1
