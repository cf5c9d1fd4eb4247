"""The SITL's camera as a MAVLink camera component with an RTP stream, against a raw peer
(lock-step) and against the GCS's discovery (real time), over loopback sockets."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from tests.support.builtin_vehicle import builtin_vehicle
from tests.support.ports import free_port
from tests.support.sitl_rig import LockstepRig

pytest.importorskip("av", reason="the SITL's RTP sender needs the 'video' extra")

from core.settings import load_settings
from gcs.frames.rtp_h264 import H264Depacketizer

CAMERA = mav.MAV_COMP_ID_CAMERA


def test_camera_component_announces_and_describes_its_stream() -> None:
    port = free_port()
    video = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    video.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    video.bind(("127.0.0.1", port))
    video.setblocking(False)
    rig = LockstepRig(overrides={"camera.enabled": True, "camera.rtp_url": f"udp://:{port}"})
    try:
        msgs = rig.run(1.05)
        beats = [m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == CAMERA]
        assert beats and all(b.type == mav.MAV_TYPE_CAMERA for b in beats)
        msg_id = mav.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION
        ack = rig.command(mav.MAV_CMD_REQUEST_MESSAGE, msg_id, component=CAMERA)
        assert ack.result == mav.MAV_RESULT_ACCEPTED and ack.get_srcComponent() == CAMERA
        info = rig.wait_for("VIDEO_STREAM_INFORMATION")
        assert info.get_srcComponent() == CAMERA
        assert info.type == mav.VIDEO_STREAM_TYPE_RTPUDP and info.uri == str(port)
        assert (info.resolution_h, info.resolution_v) == (320, 240)
        assert info.encoding == mav.VIDEO_STREAM_ENCODING_H264
        cam_id = mav.MAVLINK_MSG_ID_CAMERA_INFORMATION
        assert rig.command(mav.MAV_CMD_REQUEST_MESSAGE, cam_id, component=CAMERA).result == 0
        cam = rig.wait_for("CAMERA_INFORMATION")
        assert cam.flags & mav.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
        other = rig.command(mav.MAV_CMD_NAV_TAKEOFF, component=CAMERA)
        assert other.result == mav.MAV_RESULT_UNSUPPORTED
        depack, frames = H264Depacketizer(), 0
        while True:
            try:
                frames += depack.feed(video.recv(65536)) is not None
            except BlockingIOError:
                break
        assert depack.counters.lost_packets == 0
        assert frames >= 16 and depack.counters.sender_reports == frames  # 15 Hz
    finally:
        rig.close()
        video.close()


def test_no_camera_component_without_an_rtp_stream() -> None:
    rig = LockstepRig(overrides={"camera.enabled": True})
    try:
        msgs = rig.run(1.05)
        assert not [m for m in msgs if m.get_srcComponent() == CAMERA]
        rig.send(
            mav.MAVLink_command_long_message(
                1, CAMERA, mav.MAV_CMD_REQUEST_MESSAGE, 0, 269, 0, 0, 0, 0, 0, 0
            )
        )
        assert not [m for m in rig.run(0.3) if m.get_type() == "COMMAND_ACK"]
    finally:
        rig.close()


@pytest.mark.e2e
@pytest.mark.slow
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
def test_gcs_discovers_the_builtin_sitl_stream(tmp_path: Path, backend: str) -> None:
    """Through the facade (``vehicle.cameras``) on both backends."""
    port = free_port()
    settings = load_settings(
        overrides={
            "camera.rtp_url": f"udp://127.0.0.1:{port}",
            "link.heartbeat_timeout_s": 30.0,
            "link.backend": backend,
        }
    )

    async def main() -> tuple:
        async with builtin_vehicle(settings, tmp_path) as vehicle:
            info = await vehicle.cameras.video_stream()
            return info, vehicle.cameras.announced()

    info, cameras = asyncio.run(main())
    assert cameras == [CAMERA]
    assert info is not None and info.video_spec == f"udp://:{port}"
