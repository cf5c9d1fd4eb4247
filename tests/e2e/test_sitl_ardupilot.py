"""A plain pymavlink client (mavutil, as any script would use it) flies the ``sitl`` process in
the ArduPilot Copter personality: GUIDED, arm, take off, velocity targets, and the vehicle
stops GUID_TIMEOUT after the last target. Real UDP, subprocess, sped up; times are taken from
the vehicle's own timestamps (simulation time)."""

from __future__ import annotations

import math
import time
from typing import Any

import pytest
from pymavlink import mavutil

from tests.support.ports import free_port
from tests.support.sitl_process import start_sitl, stop_sitl

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

SPEED = 4.0
GUID_TIMEOUT_S = 3.0  # the default of autopilot.failsafe.guid_timeout_s (ArduPilot's default)
VX_M_S = 0.5


class Recorder:
    """Reads the link, remembering the latest vehicle time and every message of interest."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.t_s = 0.0
        self.log: list[tuple[float, Any]] = []

    def _keep(self, m: Any) -> None:
        if hasattr(m, "time_boot_ms"):
            self.t_s = m.time_boot_ms * 1e-3
        self.log.append((self.t_s, m))

    def pump(self, wall_s: float) -> None:
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.02)
            if m is not None:
                self._keep(m)

    def drain(self) -> None:
        """Read what is already queued: ``t_s`` is then the newest vehicle time sent."""
        while (m := self.conn.recv_match(blocking=False)) is not None:
            self._keep(m)

    def later_stamp(self, since: int, after_s: float, skip: int = 1) -> float:
        """The vehicle time of the (skip + 1)-th distinct stamp > ``after_s`` in log[since:]."""
        stamps = sorted({t for t, _ in self.log[since:] if t > after_s})
        return stamps[min(skip, len(stamps) - 1)] if stamps else math.inf

    def wait(self, mtype: str, cond: Any, wall_s: float = 10.0) -> Any:
        start = len(self.log)
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.pump(0.05)
            for _, m in self.log[start:]:
                if m.get_type() == mtype and cond(m):
                    return m
            start = len(self.log)
        raise AssertionError(f"no {mtype} matching within {wall_s} s")

    def ack(self, command: int) -> int:
        return self.wait("COMMAND_ACK", lambda m: m.command == command).result


@pytest.mark.slow
def test_pymavlink_guided_velocity_then_guid_timeout_stop() -> None:
    port = free_port()
    proc = start_sitl(
        ["--personality", "ardupilot", "--url", f"udpout://127.0.0.1:{port}", "--speed", str(SPEED)]
    )
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
    )
    try:
        hb = conn.wait_heartbeat(timeout=15)
        assert hb is not None, "no heartbeat from the SITL"
        assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        rec = Recorder(conn)
        conn.set_mode("GUIDED")  # mavutil's ArduPilot mode mapping -> DO_SET_MODE
        assert rec.ack(mavutil.mavlink.MAV_CMD_DO_SET_MODE) == 0
        rec.wait("HEARTBEAT", lambda m: m.custom_mode == 4)
        assert conn.flightmode == "GUIDED"
        conn.arducopter_arm()
        assert rec.ack(mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == 0
        rec.wait("HEARTBEAT", lambda m: m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        conn.mav.command_long_send(
            1, 1, mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 1.0
        )
        assert rec.ack(mavutil.mavlink.MAV_CMD_NAV_TAKEOFF) == 0
        rec.wait("STATUSTEXT", lambda m: "Takeoff complete" in m.text, wall_s=20.0)
        rec.pump(1.0 / SPEED)
        t_first = rec.t_s
        while rec.t_s - t_first < 3.0:  # velocity targets for 3 s (simulation time)
            rec.drain()
            conn.mav.set_position_target_local_ned_send(
                0,
                1,
                1,
                mavutil.mavlink.MAV_FRAME_LOCAL_NED,
                3527,
                0,
                0,
                0,
                VX_M_S,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
            t_last, sent_at = rec.t_s, len(rec.log)  # sent after vehicle time t_last
            rec.pump(0.1)
        stop_text = rec.wait("STATUSTEXT", lambda m: "stopping" in m.text, wall_s=10.0)
        t_stop = next(t for t, m in rec.log if m is stop_text)
        rec.pump(2.5 / SPEED)
        vx = [(t, m.vx) for t, m in rec.log if m.get_type() == "LOCAL_POSITION_NED"]
        moving = [v for t, v in vx if t_first + 1.5 <= t <= t_last + GUID_TIMEOUT_S - 0.2]
        stopped = [v for t, v in vx if t >= t_stop + 2.0]
        assert moving and min(moving) > 0.4  # obeys the targets until they expire
        # then stops: LOCAL_POSITION_NED carries the flow estimate (noise sd 0.01 m/s)
        assert stopped and abs(sum(stopped) / len(stopped)) < 0.02
        # Expiry on the vehicle clock, GUID_TIMEOUT after the vehicle received the last target:
        # it was sent after vehicle time t_last and received before the second vehicle time
        # stamped after it (under load a sped-up SITL's clock runs on while a packet waits).
        t_received_by = rec.later_stamp(sent_at, t_last)
        assert t_last + GUID_TIMEOUT_S - 0.2 <= t_stop <= t_received_by + GUID_TIMEOUT_S + 0.2, (
            t_last,
            t_received_by,
            t_stop,
        )
        conn.set_mode("LAND")
        assert rec.ack(mavutil.mavlink.MAV_CMD_DO_SET_MODE) == 0
        rec.wait("STATUSTEXT", lambda m: m.text.startswith("Disarmed"), wall_s=20.0)
    finally:
        conn.close()
        log = stop_sitl(proc)
    assert proc.returncode == 0, log
