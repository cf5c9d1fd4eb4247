"""``gcs fly --camera-url``: the camera component's own link hands its image stream and the
simulator truth to the vehicle's bus, never its HEARTBEAT (which would read as an autopilot
mode change), and nothing from other components. Real UDP on loopback."""

from __future__ import annotations

import asyncio
import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.settings import LinkSettings
from gcs.app.camera_link import CameraLink
from gcs.link.bus import ANY, MessageBus


def test_camera_link_forwards_images_and_truth_only() -> None:
    async def main() -> list[tuple[str, int]]:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        bus = MessageBus()
        seen = bus.subscribe(ANY, 64)
        link = await CameraLink.open(f"udpin://127.0.0.1:{port}", LinkSettings(), bus)
        camera = mavlink.MAVLink(None, srcSystem=1, srcComponent=100)
        other = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        msgs = [
            (camera, camera.heartbeat_encode(mavlink.MAV_TYPE_CAMERA, 8, 0, 0, 4)),
            (camera, camera.camera_trigger_encode(1_000_000, 7)),
            (camera, camera.encapsulated_data_encode(0, bytes(253))),
            (camera, camera.named_value_float_encode(0, b"ALT_DELTA", 0.05)),
            (other, other.sim_state_encode(*([0.0] * 21), 0, 0)),
            (camera, camera.sim_state_encode(*([0.0] * 21), 0, 0)),
        ]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            for mav, msg in msgs:
                sender.sendto(bytes(msg.pack(mav)), ("127.0.0.1", port))
                await asyncio.sleep(0.01)
        await asyncio.sleep(0.2)
        await link.close()
        out = []
        while not seen.empty():
            m = seen.get_nowait()
            out.append((m.get_type(), m.get_srcComponent()))
        return out

    got = asyncio.run(main())
    assert got == [
        ("CAMERA_TRIGGER", 100),
        ("ENCAPSULATED_DATA", 100),
        ("NAMED_VALUE_FLOAT", 100),
        ("SIM_STATE", 100),
    ]
