"""The mavsdk backend (real mavsdk 4.x) against the TEST PEER (plain pymavlink) on loopback."""

import asyncio

import pytest
from pymavlink import mavutil

from core.mavlink.encodings import TYPE_MASK_VELOCITY_YAW
from core.settings import LinkSettings
from gcs.link import connect
from gcs.link.api import CommandDenied, VelocitySetpoint
from gcs.link.connection import LinkError, NoHeartbeatError
from gcs.link.mavsdk.vehicle import MavsdkVehicle
from gcs.link.tlog import TlogWriter
from tests.support.link_peer import TestPeer, mav
from tests.support.ports import free_port


def _settings(port: int, **kw: object) -> LinkSettings:
    kw.setdefault("heartbeat_timeout_s", 3.0)
    return LinkSettings(url=f"udpin://127.0.0.1:{port}", backend="mavsdk", **kw)


def test_arm_mode_offboard_and_raw_bus(tmp_path) -> None:  # type: ignore[no-untyped-def]
    port = free_port()
    path = tmp_path / "mavsdk.tlog"

    async def main() -> int:
        with TlogWriter(path) as tlog:
            async with await connect(_settings(port), tap=tlog.write) as v:
                assert isinstance(v, MavsdkVehicle)
                q = v.raw.subscribe("ATTITUDE", 8)
                peer.send(peer.conn.mav.attitude_encode(77, 0.1, 0.2, 0.3, 0, 0, 0))
                att = await asyncio.wait_for(q.get(), 2.0)
                assert att.time_boot_ms == 77 and att.get_srcSystem() == 1
                assert att.pitch == pytest.approx(0.2)  # raw stays NED: it is the wire message
                chunks = v.raw.subscribe("ENCAPSULATED_DATA", 8)
                texts = v.raw.subscribe("STATUSTEXT", 8)
                payload = bytes((7 * i) % 256 for i in range(253))
                peer.send(peer.conn.mav.encapsulated_data_encode(9, payload))
                peer.send(peer.conn.mav.statustext_encode(6, b"camera ready"))
                chunk = await asyncio.wait_for(chunks.get(), 2.0)
                assert chunk.seqnr == 9 and bytes(chunk.data) == payload
                assert (await asyncio.wait_for(texts.get(), 2.0)).text == "camera ready"
                # a simulator note (FRAME_ACK) goes out through MavlinkDirect
                v.raw_sender(mav.MAVLink_named_value_int_message(1234, b"FRAME_ACK", 42))
                for _ in range(40):
                    if "NAMED_VALUE_INT" in peer.newest:
                        break
                    await asyncio.sleep(0.05)
                await v.action.arm()
                await v.action.set_mode("hold")
                await v.offboard.start()
                assert v.offboard.is_active
                for _ in range(5):
                    await v.offboard.set_velocity(VelocitySetpoint(0.3, -0.2, 0.5))
                    await asyncio.sleep(0.1)
                await v.offboard.stop()
                return len(peer.setpoints)

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        asyncio.run(main())
    assert peer.armed
    note = peer.newest["NAMED_VALUE_INT"]
    assert (note.time_boot_ms, note.name, note.value) == (1234, "FRAME_ACK", 42)
    set_modes = [c for c in peer.commands if c.command == mav.MAV_CMD_DO_SET_MODE]
    assert (set_modes[0].param2, set_modes[0].param3) == (4.0, 3.0)  # hold = AUTO.LOITER
    last = peer.setpoints[-1][1]
    assert last.type_mask == TYPE_MASK_VELOCITY_YAW and last.coordinate_frame == 1
    moving = [m for _, m in peer.setpoints if m.vz != 0.0]
    assert moving and (moving[0].vx, moving[0].vy, moving[0].vz) == pytest.approx((0.3, 0.2, -0.5))
    log = mavutil.mavlink_connection(str(path))
    types = set()
    while (m := log.recv_match()) is not None:
        types.add(m.get_type())
    assert {"HEARTBEAT", "ATTITUDE", "COMMAND_ACK"} <= types


def test_denied_arm_quotes_statustext() -> None:
    port = free_port()

    async def main() -> None:
        async with await connect(_settings(port)) as v:
            await v.action.arm()

    reason = "Arming denied: not calibrated"
    with (
        TestPeer(f"udpout:127.0.0.1:{port}", refuse={mav.MAV_CMD_COMPONENT_ARM_DISARM: reason}),
        pytest.raises(CommandDenied) as err,
    ):
        asyncio.run(main())
    assert err.value.result == "COMMAND_DENIED"
    assert err.value.status_text == reason


def test_wrong_system_and_ardupilot_are_refused() -> None:
    port = free_port()

    async def main() -> None:
        await connect(_settings(port, heartbeat_timeout_s=2.0))

    with (
        TestPeer(f"udpout:127.0.0.1:{port}", system=42),
        pytest.raises(NoHeartbeatError, match="saw heartbeats from system 42 only"),
    ):
        asyncio.run(main())
    port = free_port()
    with (
        TestPeer(f"udpout:127.0.0.1:{port}", autopilot=mav.MAV_AUTOPILOT_ARDUPILOTMEGA),
        pytest.raises(LinkError, match="PX4 only"),
    ):
        asyncio.run(main())


def test_no_vehicle_names_the_url() -> None:
    port = free_port()

    async def main() -> None:
        await connect(_settings(port, heartbeat_timeout_s=0.5))

    with pytest.raises(NoHeartbeatError, match=f"on udpin://127.0.0.1:{port} within 0.5 s"):
        asyncio.run(main())
