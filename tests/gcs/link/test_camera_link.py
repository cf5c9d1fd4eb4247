"""``gcs fly --camera-url``: the camera component's own link hands its image stream and the
simulator truth to the vehicle's bus, where the vehicle's ``images`` and ``truth`` services
(the ones the frame pump and LiveState read) deliver them; never its HEARTBEAT (which would
read as an autopilot mode change), and nothing from other components. Real UDP on loopback."""

from __future__ import annotations

import asyncio
import contextlib
import socket
from typing import Any

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.settings import LinkSettings
from gcs.app.camera_link import CameraLink
from gcs.link.bus import ANY, MessageBus
from gcs.link.images import ImageMessages
from gcs.link.sim_truth import SimState, SimTruth

HOME_LAT_E7, HOME_LON_E7 = 473_977_420, 85_455_940


def test_camera_link_feeds_the_vehicle_images_and_truth_only() -> None:
    async def main() -> tuple[list[tuple[str, int]], list[str], list[SimState], list[float]]:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        bus = MessageBus()  # the vehicle's raw bus, as in gcs fly
        autopilot = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        bus.publish(  # the autopilot's home (its own link)
            autopilot.home_position_encode(
                HOME_LAT_E7, HOME_LON_E7, 0, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
            )
        )
        seen = bus.subscribe(ANY, 64)
        images: list[str] = []
        ImageMessages(bus).add_listener(lambda m: images.append(m.get_type()))
        truth = SimTruth(bus)
        states: list[SimState] = []
        deltas: list[float] = []

        async def collect(stream: Any, into: list[Any]) -> None:
            async for item in stream:
                into.append(item)

        tasks = [
            asyncio.create_task(collect(truth.sim_state(), states)),
            asyncio.create_task(collect(truth.alt_delta(), deltas)),
        ]
        await asyncio.sleep(0)
        link = await CameraLink.open(f"udpin://127.0.0.1:{port}", LinkSettings(), bus)
        camera = mavlink.MAVLink(None, srcSystem=1, srcComponent=100)
        north_lat_e7 = HOME_LAT_E7 + 90  # ~1 m north of home
        msgs = [
            (camera, camera.heartbeat_encode(mavlink.MAV_TYPE_CAMERA, 8, 0, 0, 4)),
            (camera, camera.camera_trigger_encode(1_000_000, 7)),
            (camera, camera.encapsulated_data_encode(0, bytes(253))),
            (camera, camera.named_value_float_encode(0, b"ALT_DELTA", 0.05)),
            (autopilot, autopilot.sim_state_encode(*([0.0] * 21), 0, 0)),
            (
                camera,
                camera.sim_state_encode(
                    *([0.0] * 15), 0.5, 0, 0, 0.0, 0.0, 0.0, north_lat_e7, HOME_LON_E7
                ),
            ),
        ]
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sender:
            for mav, msg in msgs:
                sender.sendto(bytes(msg.pack(mav)), ("127.0.0.1", port))
                await asyncio.sleep(0.01)
        await asyncio.sleep(0.2)
        await link.close()
        for task in tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        out = []
        while not seen.empty():
            m = seen.get_nowait()
            out.append((m.get_type(), m.get_srcComponent()))
        return out, images, states, deltas

    got, images, states, deltas = asyncio.run(main())
    assert got == [
        ("CAMERA_TRIGGER", 100),
        ("ENCAPSULATED_DATA", 100),
        ("NAMED_VALUE_FLOAT", 100),
        ("SIM_STATE", 100),
    ]
    assert images == ["CAMERA_TRIGGER", "ENCAPSULATED_DATA"]
    assert deltas == [pytest.approx(0.05)]
    assert len(states) == 1  # the companion's SIM_STATE against the autopilot's home
    north_m, west_m, up_m = states[0].pos_m
    assert north_m == pytest.approx(1.0, abs=0.02)
    assert west_m == pytest.approx(0.0, abs=0.01)
    assert up_m == pytest.approx(0.5, abs=1e-6)
