"""The simulated camera as a MAVLink camera component (camera protocol v2) for its RTP stream.

Component 100 (MAV_COMP_ID_CAMERA) of the vehicle's system sends HEARTBEAT (MAV_TYPE_CAMERA)
at 1 Hz and answers MAV_CMD_REQUEST_MESSAGE addressed to it for CAMERA_INFORMATION (flag
CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM) and VIDEO_STREAM_INFORMATION (type RTPUDP, encoding H.264,
``uri`` = the UDP port the ground station listens on, as the MAVLink definition asks for
RTP/UDP streams), each with a COMMAND_ACK from the component. Other commands to it are
answered MAV_RESULT_UNSUPPORTED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mav

from sitl.mavlink.endpoint import Endpoint, Inbound

HEARTBEAT_PERIOD_S = 1.0


@dataclass(frozen=True, slots=True)
class VideoStream:
    """What VIDEO_STREAM_INFORMATION announces."""

    port: int
    width_px: int
    height_px: int
    rate_hz: float
    bitrate_bps: int
    hfov_deg: float


def video_stream(camera: Any) -> VideoStream:
    """The announced stream of a camera whose settings send RTP (``camera.rtp_url``)."""
    port = int(str(camera.rtp_url).rpartition(":")[2])
    return VideoStream(
        port,
        camera.width_px,
        camera.height_px,
        camera.rate_hz,
        camera.rtp_bitrate_bps,
        camera.hfov_deg,
    )


class CameraComponent:
    """Heartbeat and camera-protocol answers of one camera component (simulation time)."""

    def __init__(self, endpoint: Endpoint, component_id: int, stream: VideoStream) -> None:
        self.endpoint = endpoint
        self.component_id = component_id
        self.stream = stream
        self._next_heartbeat_s = 0.0

    def update(self, now_s: float) -> None:
        """Send the heartbeat when due."""
        if now_s < self._next_heartbeat_s:
            return
        self._next_heartbeat_s = now_s + HEARTBEAT_PERIOD_S
        beat = mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
        )
        self.endpoint.broadcast(beat, self.component_id)

    def handle(self, inbound: Inbound, now_s: float) -> None:
        """A COMMAND_LONG / COMMAND_INT addressed to this component."""
        msg = inbound.msg
        if msg.get_type() not in ("COMMAND_LONG", "COMMAND_INT"):
            self.endpoint.counters.unhandled += 1
            return
        self.endpoint.counters.commands += 1
        command = int(msg.command)
        answer = None
        if command == mav.MAV_CMD_REQUEST_MESSAGE and math.isfinite(msg.param1):
            answer = self._message(int(msg.param1), now_s)
        result = mav.MAV_RESULT_UNSUPPORTED if answer is None else mav.MAV_RESULT_ACCEPTED
        hdr = msg.get_header()
        ack = mav.MAVLink_command_ack_message(
            command, result, 0, 0, hdr.srcSystem, hdr.srcComponent
        )
        inbound.link.reply(inbound.stream, ack, self.component_id)
        if answer is not None:
            inbound.link.reply(inbound.stream, answer, self.component_id)

    def _message(self, msg_id: int, now_s: float) -> Any | None:
        s = self.stream
        if msg_id == mav.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION:
            return mav.MAVLink_video_stream_information_message(
                1,
                1,
                mav.VIDEO_STREAM_TYPE_RTPUDP,
                mav.VIDEO_STREAM_STATUS_FLAGS_RUNNING,
                s.rate_hz,
                s.width_px,
                s.height_px,
                s.bitrate_bps,
                0,
                round(s.hfov_deg),
                b"sitl downward camera",
                str(s.port).encode(),
                mav.VIDEO_STREAM_ENCODING_H264,
            )
        if msg_id == mav.MAVLINK_MSG_ID_CAMERA_INFORMATION:
            return mav.MAVLink_camera_information_message(
                round(now_s * 1e3) & 0xFFFFFFFF,
                list(b"gebridge".ljust(32, b"\0")),
                list(b"sitl camera".ljust(32, b"\0")),
                0,
                math.nan,
                math.nan,
                math.nan,
                s.width_px,
                s.height_px,
                0,
                mav.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM,
                0,
                b"",
            )
        return None
