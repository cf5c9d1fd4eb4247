"""OpenCV video source: a real video file written by cv2.VideoWriter, read as async frames."""

import asyncio
import itertools
import time

import cv2
import numpy as np
import pytest

from gcs.frames.video_source import VideoSource, VideoSourceError, parse_source

N_FRAMES = 12
SIZE = (160, 120)  # width, height


def frame_image(k: int) -> np.ndarray:
    """Frame k: a bright square that moves 8 px right per frame on a gray background."""
    img = np.full((SIZE[1], SIZE[0], 3), 60, np.uint8)
    cv2.rectangle(img, (10 + 8 * k, 40), (40 + 8 * k, 70), (230, 230, 230), -1)
    return img


@pytest.fixture
def video_file(tmp_path) -> str:
    path = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), 15.0, SIZE)
    assert writer.isOpened()
    for k in range(N_FRAMES):
        writer.write(frame_image(k))
    writer.release()
    return path


async def collect(source: VideoSource) -> list:
    return [f async for f in source.frames()]


def test_video_file_frames_in_order_with_receive_stamps(video_file: str) -> None:
    ticks = itertools.count()
    source = VideoSource(video_file, clock=lambda: 0.5 * next(ticks), grayscale=True)
    frames = asyncio.run(collect(source))
    assert [f.seq for f in frames] == list(range(N_FRAMES))
    assert [f.t_s for f in frames] == [0.5 * k for k in range(N_FRAMES)]
    for f in frames:
        expected = cv2.cvtColor(frame_image(f.seq), cv2.COLOR_BGR2GRAY)
        assert f.image.shape == expected.shape
        assert np.abs(f.image.astype(int) - expected.astype(int)).mean() < 4.0


def test_event_loop_keeps_running_while_reading(video_file: str) -> None:
    async def main() -> tuple[int, int]:
        beats = 0

        async def heartbeat() -> None:
            nonlocal beats
            while True:
                beats += 1
                await asyncio.sleep(0)

        task = asyncio.create_task(heartbeat())
        frames = await collect(VideoSource(video_file))
        task.cancel()
        return len(frames), beats

    n, beats = asyncio.run(main())
    assert n == N_FRAMES and beats > N_FRAMES  # the loop ran between frames
    assert VideoSource(video_file).grayscale is False


def test_colour_frames_by_default(video_file: str) -> None:
    frames = asyncio.run(collect(VideoSource(video_file)))
    assert frames[0].image.shape == (SIZE[1], SIZE[0], 3)


def test_unopenable_source_names_itself(tmp_path) -> None:
    missing = str(tmp_path / "missing.mp4")
    with pytest.raises(VideoSourceError, match=r"missing\.mp4"):
        asyncio.run(collect(VideoSource(missing)))


def test_gstreamer_pipeline_opens_or_says_gstreamer_is_missing() -> None:
    source = VideoSource("videotestsrc num-buffers=3 ! videoconvert ! appsink")
    assert source.api == cv2.CAP_GSTREAMER
    if "GStreamer:                   NO" in cv2.getBuildInformation():
        with pytest.raises(VideoSourceError, match="no GStreamer support"):
            asyncio.run(collect(source))
    else:
        assert len(asyncio.run(collect(source))) == 3


def test_source_spec_parsing() -> None:
    assert parse_source(0)[:2] == (0, cv2.CAP_ANY)
    assert parse_source("2")[:2] == (2, cv2.CAP_ANY)
    assert parse_source("rtsp://192.168.42.1/live")[0] == "rtsp://192.168.42.1/live"
    with pytest.raises(VideoSourceError):
        parse_source("  ")


def test_pyav_file_source_stamps_frames_from_their_pts(video_file: str) -> None:
    pytest.importorskip("av", reason="the PyAV source needs the 'video' extra")
    from gcs.frames.av_source import AvSource
    from gcs.frames.open_video import open_video

    start = time.monotonic()
    frames = asyncio.run(collect(AvSource(video_file, grayscale=True)))
    assert time.monotonic() - start >= (N_FRAMES - 1) / 15.0  # played at 15 fps
    assert [f.seq for f in frames] == list(range(N_FRAMES))
    # stamped from the PTS, 1/15 s apart, anchored on the least delayed frame
    assert np.allclose(np.diff([f.t_s for f in frames]), 1 / 15.0, atol=0.01)
    assert start <= frames[0].t_s <= start + 1.0
    expected = cv2.cvtColor(frame_image(5), cv2.COLOR_BGR2GRAY)
    assert np.abs(frames[5].image.astype(int) - expected.astype(int)).mean() < 4.0
    assert isinstance(open_video(video_file, clock=lambda: 0.0), AvSource)
    with pytest.raises(VideoSourceError, match=r"missing\.mkv"):
        asyncio.run(collect(AvSource(video_file.replace("clip.avi", "missing.mkv"))))
