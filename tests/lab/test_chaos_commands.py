"""A command retried after its COMMAND_ACK was lost (``confirmation`` > 0) gets the first answer
again instead of running twice - found by the chaos matrix (20 % loss: a retried take-off was
refused as "already flying" and the mission aborted)."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from tests.support.sitl_rig import LockstepRig

TAKEOFF = mav.MAV_CMD_NAV_TAKEOFF


def _takeoff(rig: LockstepRig, confirmation: int) -> int:
    nan = math.nan
    rig.send(
        mav.MAVLink_command_long_message(1, 1, TAKEOFF, confirmation, 0, 0, 0, nan, nan, nan, nan)
    )
    return rig.wait_for("COMMAND_ACK", lambda m: m.command == TAKEOFF).result


def test_a_retried_takeoff_is_answered_like_the_first():
    rig = LockstepRig()
    try:
        assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
        assert _takeoff(rig, 0) == mav.MAV_RESULT_ACCEPTED
        rig.run(0.5)  # climbing: no longer on the ground
        assert _takeoff(rig, 1) == mav.MAV_RESULT_ACCEPTED  # the retry
        assert _takeoff(rig, 0) == mav.MAV_RESULT_DENIED  # a new take-off in the air
        rig.run(3.5)
        assert _takeoff(rig, 2) == mav.MAV_RESULT_DENIED  # too late to be a retry
    finally:
        rig.close()
