"""Failsafes and timeouts in simulation time (lock-step, real UDP): PX4 offboard loss -> Hold
after COM_OF_LOSS_T, then Land after COM_FAIL_ACT_T; ArduPilot GUIDED velocity targets expire
after GUID_TIMEOUT and the vehicle stops."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from sitl.mavlink import px4
from tests.support.sitl_rig import LockstepRig, start_offboard, take_off

TICK_S = 0.01  # one control period
LATE_S = 2 * TICK_S + 1e-6
"""A transition is detected at the first control period after its deadline and seen in the
telemetry sent at the end of that period: never early, at most two periods late."""


def within_deadline(measured_s: float, deadline_s: float) -> bool:
    return deadline_s <= measured_s <= deadline_s + LATE_S


def fast_heartbeat(rig: LockstepRig) -> None:
    ack = rig.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HEARTBEAT, 10_000)
    assert ack.result == mav.MAV_RESULT_ACCEPTED


def mode_changes(rig: LockstepRig, since_s: float) -> list[tuple[float, px4.Mode]]:
    """(time received, mode) of every HEARTBEAT whose mode differs from the previous one."""
    out: list[tuple[float, px4.Mode]] = []
    for t, m in rig.log:
        if m.get_type() != "HEARTBEAT" or t < since_s:
            continue
        mode = px4.decode_custom_mode(m.custom_mode)
        if not out or out[-1][1] != mode:
            out.append((t, mode))
    return out


def set_param(rig: LockstepRig, name: str, value: float, integer: bool = False) -> None:
    raw = struct.unpack("<f", struct.pack("<i", int(value)))[0] if integer else value
    ptype = mav.MAV_PARAM_TYPE_INT32 if integer else mav.MAV_PARAM_TYPE_REAL32
    rig.send(mav.MAVLink_param_set_message(1, 1, name.encode(), raw, ptype))
    assert rig.wait_for("PARAM_VALUE", lambda m: m.param_id == name).param_value == raw


def fly_offboard_then_stop(rig: LockstepRig) -> float:
    """Take off, fly north at 0.3 m/s in OFFBOARD for 2 s, stop sending; the last send time."""
    take_off(rig)
    fast_heartbeat(rig)
    assert start_offboard(rig, (0.3, 0.0, 0.0)).result == mav.MAV_RESULT_ACCEPTED
    for _ in range(20):
        rig.velocity(0.3, 0.0, 0.0)
        rig.run(0.1, period_s=TICK_S)
    t_last = rig.now
    rig.velocity(0.3, 0.0, 0.0)
    return t_last


@pytest.mark.parametrize(("loss_s", "hold_s"), [(None, None), (0.5, 1.0)])
def test_px4_offboard_loss_holds_then_lands(loss_s: float | None, hold_s: float | None) -> None:
    rig = LockstepRig()
    try:
        if loss_s is not None:
            set_param(rig, "COM_OF_LOSS_T", loss_s)
            set_param(rig, "COM_FAIL_ACT_T", hold_s)  # type: ignore[arg-type]
        fs = rig.app.settings.autopilot.failsafe
        loss, hold = fs.com_of_loss_t_s, fs.hold_before_land_s
        t_last = fly_offboard_then_stop(rig)
        rig.run(loss + hold + 4.0, period_s=TICK_S)
        changes = mode_changes(rig, t_last)
        modes = [m for _, m in changes]
        assert modes[:3] == [px4.OFFBOARD, px4.HOLD, px4.LAND]
        t_hold, t_land = changes[1][0], changes[2][0]
        assert within_deadline(t_hold - t_last, loss), t_hold - t_last
        assert within_deadline(t_land - t_hold, hold), t_land - t_hold
        texts = rig.texts()
        assert any("offboard signal lost, holding" in t for t in texts)
        assert any("offboard lost, landing" in t for t in texts)
        # Holding: the vehicle stopped (it was flying north at 0.3 m/s).
        during_hold = [
            m
            for t, m in rig.log
            if t_hold + 0.8 * hold <= t < t_land and m.get_type() == "SIM_STATE"
        ]
        assert during_hold and all(math.hypot(m.vn, m.ve) < 0.1 for m in during_hold)
        # Landing: descending, then on the ground and disarmed.
        landing = [
            m
            for t, m in rig.log
            if t_land + 0.5 <= t < t_land + 1.5 and m.get_type() == "SIM_STATE"
        ]
        assert landing and all(m.vd > 0.25 for m in landing)
        rig.run(3.0)
        assert rig.app.vehicle.on_ground and not rig.app.vehicle.armed
    finally:
        rig.close()


def test_px4_offboard_loss_action_hold_never_lands() -> None:
    rig = LockstepRig()
    try:
        set_param(rig, "COM_OBL_RC_ACT", 5, integer=True)  # 5 = Hold
        t_last = fly_offboard_then_stop(rig)
        rig.run(6.0, period_s=0.05)
        assert [m for _, m in mode_changes(rig, t_last)] == [px4.OFFBOARD, px4.HOLD]
        assert not rig.app.vehicle.on_ground
    finally:
        rig.close()


def test_px4_setpoints_keep_offboard_alive() -> None:
    rig = LockstepRig()
    try:
        take_off(rig)
        assert start_offboard(rig, (0.0, 0.0, 0.0)).result == 0
        t0 = rig.now
        for _ in range(50):  # 2.5 Hz: slow but above the 2 Hz floor, inside COM_OF_LOSS_T
            rig.velocity(0.0, 0.0, 0.0)
            rig.run(0.4)
        assert [m for _, m in mode_changes(rig, t0)] == [px4.OFFBOARD]
    finally:
        rig.close()


def test_ardupilot_guided_velocity_expires_after_guid_timeout() -> None:
    rig = LockstepRig("ardupilot")
    try:
        assert rig.command(mav.MAV_CMD_DO_SET_MODE, 1, 4).result == 0  # GUIDED
        assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == 0
        assert rig.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 1.0).result == 0
        rig.wait_for("STATUSTEXT", lambda m: "Takeoff complete" in m.text, within_s=6.0)
        for _ in range(20):
            rig.velocity(0.5, 0.0, 0.0)
            rig.run(0.1)
        t_last = rig.now
        rig.velocity(0.5, 0.0, 0.0)
        timeout = rig.app.settings.autopilot.failsafe.guid_timeout_s
        rig.run(timeout + 3.0, period_s=TICK_S)
        stop = next(t for t, m in rig.log if m.get_type() == "STATUSTEXT" and "stopping" in m.text)
        assert within_deadline(stop - t_last, timeout), stop - t_last
        sims: list[tuple[float, Any]] = [(t, m) for t, m in rig.log if m.get_type() == "SIM_STATE"]
        before = [m.vn for t, m in sims if t_last + 0.5 < t < stop]
        after = [m.vn for t, m in sims if t > stop + 2.0]
        assert before and min(before) > 0.45  # still obeying the last target until the timeout
        assert after and max(abs(v) for v in after) < 0.05  # stopped
        hb = rig.wait_for("HEARTBEAT", within_s=1.1)
        assert hb.custom_mode == 4  # still GUIDED
    finally:
        rig.close()
