"""The pymavlink vehicle facade against the TEST PEER (plain pymavlink) on loopback UDP."""

import asyncio
import math
from contextlib import aclosing

import pytest

from core.mavlink.encodings import TYPE_MASK_VELOCITY, TYPE_MASK_VELOCITY_YAW_RATE
from core.settings import LinkSettings
from gcs.link import connect
from gcs.link.api import CommandDenied, CommandTimeout, OffboardError, VelocitySetpoint
from gcs.link.pymavlink.vehicle import PymavlinkVehicle
from tests.support.link_peer import TestPeer, mav
from tests.support.ports import free_port


def _settings(port: int, **kw: object) -> LinkSettings:
    return LinkSettings(url=f"udpin://127.0.0.1:{port}", heartbeat_timeout_s=3.0, **kw)


def test_arm_mode_takeoff_px4() -> None:
    port = free_port()

    async def main(peer: TestPeer) -> list[str]:
        modes = []
        async with await connect(_settings(port)) as v:
            assert isinstance(v, PymavlinkVehicle)
            await v.action.arm()
            await v.action.set_mode("hold")
            async with aclosing(v.telemetry.status()) as status:
                async for s in status:
                    modes.append(s.mode)
                    if s.mode == "hold":
                        assert s.armed
                        break
            await v.action.takeoff(1.5)
        return modes

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        modes = asyncio.run(main(peer))
    assert modes[-1] == "hold"
    assert peer.armed
    assert peer.params["MIS_TAKEOFF_ALT"] == pytest.approx(1.5)
    assert [c.command for c in peer.commands] == [
        mav.MAV_CMD_COMPONENT_ARM_DISARM,
        mav.MAV_CMD_DO_SET_MODE,
        mav.MAV_CMD_NAV_TAKEOFF,
    ]
    set_mode = peer.commands[1]
    assert (set_mode.param1, set_mode.param2, set_mode.param3) == (1.0, 4.0, 3.0)  # AUTO.LOITER


def test_ardupilot_takeoff_switches_to_guided() -> None:
    port = free_port()

    async def main() -> None:
        async with await connect(_settings(port)) as v:
            await v.action.arm()
            await v.action.takeoff(2.0)

    with TestPeer(f"udpout:127.0.0.1:{port}", autopilot=mav.MAV_AUTOPILOT_ARDUPILOTMEGA) as peer:
        asyncio.run(main())
    cmds = peer.commands
    assert [c.command for c in cmds] == [
        mav.MAV_CMD_COMPONENT_ARM_DISARM,
        mav.MAV_CMD_DO_SET_MODE,
        mav.MAV_CMD_NAV_TAKEOFF,
    ]
    assert cmds[1].param2 == 4.0  # GUIDED
    assert cmds[2].param7 == 2.0
    assert peer.custom_mode == 4


def test_denied_command_quotes_statustext() -> None:
    port = free_port()
    reason = "Arming denied: throttle too high"

    async def main() -> None:
        async with await connect(_settings(port)) as v:
            await v.action.arm()

    with (
        TestPeer(f"udpout:127.0.0.1:{port}", refuse={mav.MAV_CMD_COMPONENT_ARM_DISARM: reason}),
        pytest.raises(CommandDenied) as err,
    ):
        asyncio.run(main())
    assert err.value.result == "MAV_RESULT_DENIED"
    assert err.value.status_text == reason
    assert str(err.value) == (
        f"MAV_CMD_COMPONENT_ARM_DISARM refused with MAV_RESULT_DENIED (vehicle said: {reason!r})"
    )


def test_unacknowledged_command_times_out_after_retries() -> None:
    port = free_port()

    async def main() -> None:
        v = await PymavlinkVehicle.connect(None, _settings(port), command_timeout_s=0.2)
        try:
            await v.action.land()
        finally:
            await v.close()

    with (
        TestPeer(f"udpout:127.0.0.1:{port}", ack=False) as peer,
        pytest.raises(CommandTimeout, match="MAV_CMD_NAV_LAND: no COMMAND_ACK from system 1"),
    ):
        asyncio.run(main())
    assert [c.confirmation for c in peer.commands] == [0, 1, 2, 3]


def test_offboard_streams_velocity_only_setpoints() -> None:
    """PX4: setpoints flow before OFFBOARD is requested, at >= 20 Hz, in LOCAL_NED with the
    velocity-only mask, z-up converted to NED down; stale setpoints become zero velocity."""
    port = free_port()

    async def main() -> tuple[float, float]:
        async with await connect(_settings(port)) as v:
            with pytest.raises(OffboardError, match="not active"):
                await v.offboard.set_velocity(VelocitySetpoint(vz_m_s=0.1))
            await v.offboard.start()
            t_mode = peer.commands[-1]
            assert t_mode.command == mav.MAV_CMD_DO_SET_MODE and t_mode.param2 == 6.0
            t0 = asyncio.get_running_loop().time()
            while asyncio.get_running_loop().time() - t0 < 1.0:
                await v.offboard.set_velocity(VelocitySetpoint(0.3, -0.2, 0.5, yaw_rate_rad_s=0.1))
                await asyncio.sleep(0.1)  # the app at 10 Hz: the link fills in to 20 Hz
            t_last = asyncio.get_running_loop().time()
            await asyncio.sleep(0.8)  # no new setpoint: becomes stale after 0.5 s
            await v.offboard.stop()
            return t0, t_last

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        asyncio.run(main())
    sps = peer.setpoints
    first_cmd_t = next(t for t, m in sps if m.type_mask == TYPE_MASK_VELOCITY_YAW_RATE)
    warmup = [m for t, m in sps if t < first_cmd_t]
    assert len(warmup) >= 20  # 1.2 s of zero-velocity setpoints at 20 Hz before OFFBOARD
    assert all(m.type_mask == TYPE_MASK_VELOCITY and m.vz == 0.0 for m in warmup)
    cmd = [(t, m) for t, m in sps if m.type_mask == TYPE_MASK_VELOCITY_YAW_RATE]
    m = cmd[0][1]
    assert m.coordinate_frame == mav.MAV_FRAME_LOCAL_NED
    assert (m.vx, m.vy, m.vz) == pytest.approx((0.3, 0.2, -0.5))  # NED: east = -y, down = -z
    assert m.yaw_rate == pytest.approx(-0.1)
    span = cmd[-1][0] - cmd[0][0]
    assert len(cmd) / span >= 19.0  # >= 20 Hz incl. the stale tail
    tail = [m for t, m in sps if t > cmd[-1][0]]
    assert tail and all(t.type_mask == TYPE_MASK_VELOCITY and t.vz == 0.0 for t in tail)
    assert peer.custom_mode == (4 << 16) | (3 << 24)  # stop() -> hold


def test_offboard_ends_when_vehicle_leaves_mode() -> None:
    port = free_port()

    async def main() -> str | None:
        async with await connect(_settings(port)) as v:
            await v.offboard.start()
            async with aclosing(v.telemetry.status()) as status:
                async for s in status:
                    if s.mode == "offboard":
                        break
            peer.custom_mode = (4 << 16) | (6 << 24)  # failsafe: AUTO.LAND
            for _ in range(50):
                await asyncio.sleep(0.05)
                if not v.offboard.is_active:
                    break
            with pytest.raises(OffboardError, match="switched to 'land'"):
                await v.offboard.set_velocity(VelocitySetpoint())
            return v.offboard.left_mode

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        assert asyncio.run(main()) == "land"


def test_telemetry_converted_to_z_up_once() -> None:
    port = free_port()

    async def first(gen):  # type: ignore[no-untyped-def]
        async with aclosing(gen) as g:
            async for s in g:
                return s

    async def main() -> dict:
        async with await connect(_settings(port)) as v:
            t = v.telemetry
            tasks = {
                name: asyncio.create_task(first(gen))
                for name, gen in {
                    "alt": t.altitude(),
                    "alt_lp": t.altitude("local_position"),
                    "pos": t.local_position(),
                    "vz": t.vertical_speed(),
                    "att": t.attitude(),
                    "imu": t.imu(),
                    "range": t.distance_sensor(),
                    "landed": t.landed_state(),
                    "text": t.status_text(),
                }.items()
            }
            await asyncio.sleep(0.1)
            m = peer.conn.mav
            peer.send(m.altitude_encode(5_000_000, 0, 0, 0.8, 0.8, 0, 0.8))
            peer.send(m.local_position_ned_encode(1500, 1.0, 2.0, -0.75, 0.1, 0.2, -0.3))
            peer.send(m.attitude_encode(1500, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03))
            peer.send(
                m.highres_imu_encode(
                    7_000_000, 0.1, 0.2, -9.81, 0.01, 0.02, 0.03, 0, 0, 0, 0, 0, 0, 0, 0
                )
            )
            peer.send(
                m.distance_sensor_encode(
                    1500, 10, 400, 77, 0, 0, mav.MAV_SENSOR_ROTATION_PITCH_270, 0
                )
            )
            peer.send(m.extended_sys_state_encode(0, mav.MAV_LANDED_STATE_IN_AIR))
            peer.send(m.statustext_encode(mav.MAV_SEVERITY_INFO, b"Takeoff detected"))
            return {k: await asyncio.wait_for(task, 2.0) for k, task in tasks.items()}

    with TestPeer(f"udpout:127.0.0.1:{port}") as peer:
        s = asyncio.run(main())
    assert s["alt"].altitude_m == pytest.approx(0.8) and s["alt"].vehicle_time_s == 5.0
    assert s["alt_lp"].altitude_m == pytest.approx(0.75)
    assert s["pos"].pos_m == pytest.approx((1.0, -2.0, 0.75))
    assert s["pos"].vel_m_s == pytest.approx((0.1, -0.2, 0.3))
    assert s["vz"].vz_m_s == pytest.approx(0.3)
    a = s["att"]
    assert (a.roll_rad, a.pitch_rad, a.yaw_rad) == pytest.approx((0.1, -0.2, -0.3))
    assert a.rates_body_rad_s == pytest.approx((0.01, -0.02, -0.03))
    assert s["imu"].accel_body_m_s2 == pytest.approx((0.1, -0.2, 9.81))
    assert s["range"].distance_m == pytest.approx(0.77) and s["range"].max_distance_m == 4.0
    assert s["landed"].name == "IN_AIR"
    assert s["text"].text == "Takeoff detected"
    assert all(math.isfinite(x.t_s) for x in s.values() if hasattr(x, "t_s"))


def test_stream_unsubscribes_when_consumer_stops() -> None:
    port = free_port()

    async def main() -> tuple[int, int]:
        async with await connect(_settings(port)) as v:
            async with aclosing(v.telemetry.status()) as g:
                async for _ in g:
                    during = v.raw.subscriber_count("HEARTBEAT")
                    break
            return during, v.raw.subscriber_count("HEARTBEAT")

    with TestPeer(f"udpout:127.0.0.1:{port}"):
        assert asyncio.run(main()) == (1, 0)
