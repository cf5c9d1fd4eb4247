"""The link's truth and image services over a real MessageBus with real pymavlink messages:
SIM_STATE against HOME_POSITION or the simulator's home (world z up, x north, y west),
ALT_DELTA among other NAMED_VALUE_FLOATs, and image-protocol listeners that see every image
message only."""

from __future__ import annotations

import asyncio
import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from core.mavlink.frames import EARTH_RADIUS_M, GeoPoint
from gcs.link.bus import MessageBus
from gcs.link.images import ImageMessages
from gcs.link.sim_truth import SimTruth

MAV = mavlink.MAVLink(None)
LAT0, LON0 = 47.3977418, 8.5455939


def sim_state(north_m: float, east_m: float, up_m: float) -> mavlink.MAVLink_sim_state_message:
    lat = LAT0 + math.degrees(north_m / EARTH_RADIUS_M)
    lon = LON0 + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(LAT0))))
    return MAV.sim_state_encode(
        1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, lat, lon, 488.0 + up_m, 0, 0, 0.3, -0.2, 0.1,
        round(lat * 1e7), round(lon * 1e7),
    )  # fmt: skip


def test_sim_state_is_relative_to_home_and_alt_delta_is_picked_by_name() -> None:
    async def run() -> tuple[object, float]:
        bus = MessageBus()
        truth = SimTruth(bus)
        states, deltas = truth.sim_state(), truth.alt_delta()
        first_state = asyncio.ensure_future(anext(states))
        first_delta = asyncio.ensure_future(anext(deltas))
        await asyncio.sleep(0)
        bus.publish(sim_state(1.0, 2.0, 0.5))  # before HOME_POSITION: skipped
        q = [1.0, 0.0, 0.0, 0.0]
        lat0, lon0 = round(LAT0 * 1e7), round(LON0 * 1e7)
        home = MAV.home_position_encode(lat0, lon0, 488000, 0, 0, 0, q, 0, 0, 0)
        bus.publish(home)
        bus.publish(sim_state(1.0, 2.0, 0.5))
        bus.publish(MAV.named_value_float_encode(0, b"Z_REF", 0.48))
        bus.publish(MAV.named_value_float_encode(0, b"ALT_DELTA", -0.07))
        return await first_state, await first_delta

    state, delta = asyncio.run(run())
    x, y, z = state.pos_m  # type: ignore[attr-defined]
    assert abs(x - 1.0) < 0.02 and abs(y + 2.0) < 0.02 and abs(z - 0.5) < 1e-3
    assert state.vel_m_s == (0.3, 0.2, -0.1)  # type: ignore[attr-defined]
    assert abs(delta - (-0.07)) < 1e-6


def test_sim_state_against_the_simulator_home_ignores_a_home_moved_at_arming() -> None:
    """ArduCopter sets HOME_POSITION to its EKF position at arming (here 0.12 m up, a faulty
    altimeter): the truth stays on the simulator's home, the floor."""

    async def run() -> tuple[object, object]:
        bus = MessageBus()
        truth = SimTruth(bus, origin=GeoPoint(LAT0, LON0, 488.0))
        states = truth.sim_state()
        q = [1.0, 0.0, 0.0, 0.0]
        lat0, lon0 = round(LAT0 * 1e7), round(LON0 * 1e7)
        first = asyncio.ensure_future(anext(states))
        await asyncio.sleep(0)
        bus.publish(sim_state(0.0, 0.0, 0.46))  # no HOME_POSITION needed
        before = await first
        second = asyncio.ensure_future(anext(states))
        await asyncio.sleep(0)
        bus.publish(MAV.home_position_encode(lat0, lon0, 488120, 0, 0, 0, q, 0, 0, 0))
        bus.publish(sim_state(0.0, 0.0, 0.46))
        return before, await second

    before, after = asyncio.run(run())
    assert abs(before.pos_m[2] - 0.46) < 1e-3  # type: ignore[attr-defined]
    assert abs(after.pos_m[2] - 0.46) < 1e-3  # type: ignore[attr-defined]


def test_image_listeners_see_the_image_protocol_messages_only() -> None:
    bus, seen = MessageBus(), []
    images = ImageMessages(bus)
    images.add_listener(seen.append)
    bus.publish(MAV.camera_trigger_encode(1, 0))
    bus.publish(MAV.data_transmission_handshake_encode(0, 10, 4, 4, 1, 10, 80))
    bus.publish(MAV.encapsulated_data_encode(0, [0] * 253))
    bus.publish(MAV.named_value_float_encode(0, b"Z_REF", 0.48))
    images.remove_listener(seen.append)
    bus.publish(MAV.camera_trigger_encode(2, 1))
    assert [m.get_type() for m in seen] == [
        "CAMERA_TRIGGER", "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA"
    ]  # fmt: skip
