"""Frames over a real UDP loopback link with pymavlink, reassembled on the other side."""

import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from core.vehicle_settings import BoxSettings, CameraSettings, WorldSettings
from gcs.frames.reassembler import FrameReassembler
from sitl.camera.renderer import Renderer
from sitl.camera.stream import CameraFeed

CAMERA = CameraSettings(rate_hz=15.0, fec_parity_fraction=0.0, header_copies=1)
"""The plain image protocol (no parity, one trigger and handshake)."""
WORLD = WorldSettings(
    texture_size_m=3.0,
    boxes=[BoxSettings(x_min_m=0.3, x_max_m=0.9, y_min_m=-0.4, y_max_m=0.4, height_m=0.5)],
)
SEED = 11
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
N_FRAMES = 10


def pose(k: int) -> np.ndarray:
    """Body position of frame k: a slow forward pass toward the box at 1 m."""
    return np.array([0.03 * k, 0.0, 1.0])


def send_frames(port: int, drop: dict[int, set[int]], camera: CameraSettings) -> None:
    """Render, encode and send N_FRAMES at the camera rate; drop[k] = chunk numbers to skip."""
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1)
    packer = mavlink2.MAVLink(None, srcSystem=1, srcComponent=mavlink2.MAV_COMP_ID_CAMERA)
    feed = CameraFeed(camera, WORLD, SEED)
    try:
        for k in range(N_FRAMES):
            cap = feed.capture(k / CAMERA.rate_hz, pose(k), LEVEL)
            for m in cap.messages:
                if m.get_type() == "ENCAPSULATED_DATA" and m.seqnr in drop.get(k, set()):
                    continue
                link.write(m.pack(packer))
            time.sleep(1.0 / CAMERA.rate_hz)
    finally:
        link.close()


def receive(
    drop: dict[int, set[int]], camera: CameraSettings = CAMERA
) -> tuple[list, FrameReassembler]:
    link = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    port = link.port.getsockname()[1]
    sender = threading.Thread(target=send_frames, args=(port, drop, camera), daemon=True)
    out = FrameReassembler()
    frames = []
    try:
        sender.start()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            msg = link.recv_match(blocking=True, timeout=0.5)
            if msg is None:
                if not sender.is_alive():
                    break
                continue
            frame = out.feed(msg, now_s=time.monotonic())
            if frame is not None:
                frames.append(frame)
    finally:
        sender.join(timeout=5.0)
        link.close()
    return frames, out


@pytest.fixture(scope="module")
def expected_images() -> list[np.ndarray]:
    """The renderer's own output for the same poses, seed and call sequence."""
    renderer = Renderer(CAMERA, WORLD, SEED)
    return [renderer.render(pose(k), LEVEL) for k in range(N_FRAMES)]


def test_frames_cross_a_udp_link_intact(expected_images: list[np.ndarray]) -> None:
    frames, out = receive(drop={})
    assert [f.seq for f in frames] == list(range(N_FRAMES))
    assert out.counters.completed == N_FRAMES
    for f in frames:
        assert f.t_s == pytest.approx(f.seq / CAMERA.rate_hz, abs=1e-6)
        assert f.image.shape == (240, 320)
        diff = np.abs(f.image.astype(int) - expected_images[f.seq].astype(int))
        assert diff.mean() < 3.0  # JPEG quality 70


def test_lost_chunks_over_udp_lose_only_their_frame(expected_images: list[np.ndarray]) -> None:
    rng = np.random.default_rng(5)
    drop = {3: {int(rng.integers(0, 30))}, 7: {0, 1}}
    frames, out = receive(drop)
    assert [f.seq for f in frames] == [k for k in range(N_FRAMES) if k not in drop]
    assert out.counters.dropped_incomplete == 2
    nxt = next(f for f in frames if f.seq == 4)
    assert np.abs(nxt.image.astype(int) - expected_images[4].astype(int)).mean() < 3.0


def test_default_parity_rebuilds_the_lost_chunks(expected_images: list[np.ndarray]) -> None:
    drop = {3: {5, 17}, 7: {0, 1, 2}}
    frames, out = receive(drop, CameraSettings(rate_hz=15.0))
    assert [f.seq for f in frames] == list(range(N_FRAMES))
    assert out.fec.recovered_frames == 2 and out.fec.recovered_chunks == 5
    for k in drop:
        diff = np.abs(frames[k].image.astype(int) - expected_images[k].astype(int))
        assert diff.mean() < 3.0
