"""A lock-step SITL with a raw MAVLink peer on real loopback sockets."""

from __future__ import annotations

import math
import socket
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.mavlink.encodings import Px4Main
from core.settings import load_settings
from sitl.app import SitlApp
from sitl.clock import LockstepClock
from sitl.mavlink.transports import open_transport


class Peer:
    """A raw MAVLink 2 peer on a UDP socket: a ground station, or an impostor."""

    def __init__(self, sysid: int = 255, compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = int(self.sock.getsockname()[1])
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._parser = mav.MAVLink(None)
        self._parser.robust_parsing = True

    def frame(self, msg: Any) -> bytes:
        data = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256
        return data

    def send(self, msg: Any, to: tuple[str, int]) -> None:
        self.sock.sendto(self.frame(msg), to)

    def send_raw(self, data: bytes, to: tuple[str, int]) -> None:
        self.sock.sendto(data, to)

    def drain(self) -> list[Any]:
        out = []
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return out
            out.extend(
                m
                for m in (self._parser.parse_buffer(data) or [])
                if not isinstance(m, mav.MAVLink_bad_data)
            )

    def close(self) -> None:
        self.sock.close()


class LockstepRig:
    """A SITL in this process, stepped explicitly, talking UDP to one :class:`Peer`."""

    def __init__(self, personality: str = "px4", overrides: dict[str, Any] | None = None) -> None:
        base = {"camera.enabled": False, "clock.mode": "lockstep"}
        base["autopilot.personality"] = personality
        settings = load_settings(overrides={**base, **(overrides or {})})
        self.gcs = Peer()
        self.transport: Any = open_transport(f"udpout://127.0.0.1:{self.gcs.port}")
        self.app = SitlApp(settings, transports=[self.transport], clock=LockstepClock())
        self.addr = ("127.0.0.1", self.transport.local_port)
        self.log: list[tuple[float, Any]] = []
        """(simulation time when received, message) of everything the vehicle sent."""
        self._mark = 0

    @property
    def now(self) -> float:
        return self.app.now_s()

    def run(self, sim_s: float, period_s: float = 0.05) -> list[Any]:
        """Advance ``sim_s``, collecting what the vehicle sends; returns those messages."""
        got: list[Any] = []
        end = self.now + sim_s - 1e-9
        while self.now < end:
            self.app.run_for(min(period_s, end - self.now))
            batch = self.gcs.drain()
            self.log.extend((self.now, m) for m in batch)
            got.extend(batch)
        return got

    def send(self, msg: Any) -> None:
        self._mark = len(self.log)
        self.gcs.send(msg, self.addr)

    def command(self, command: int, *params: float, target: int = 1, component: int = 1) -> Any:
        """COMMAND_LONG; returns its COMMAND_ACK."""
        p = [*params, *([0.0] * (7 - len(params)))]
        self.send(mav.MAVLink_command_long_message(target, component, command, 0, *p))
        return self.wait_for("COMMAND_ACK", lambda m: m.command == command)

    def wait_for(self, mtype: str, cond: Any = None, within_s: float = 0.5) -> Any:
        """The first ``mtype`` message (meeting ``cond``) received since the last send, running
        the simulation for up to ``within_s`` more if none has arrived yet."""
        end = self.now + within_s
        start = self._mark
        while True:
            for _, m in self.log[start:]:
                if m.get_type() == mtype and (cond is None or cond(m)):
                    return m
            start = len(self.log)
            if self.now >= end:
                raise AssertionError(f"no {mtype} within {within_s} s of simulation time")
            self.run(0.01)

    def texts(self) -> list[str]:
        return [m.text for _, m in self.log if m.get_type() == "STATUSTEXT"]

    def velocity(self, vx: float, vy: float, vz: float, mask: int = 3527, frame: int = 1) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED velocity setpoint (NED)."""
        self.send(
            mav.MAVLink_set_position_target_local_ned_message(
                round(self.now * 1000), 1, 1, frame, mask, 0, 0, 0, vx, vy, vz, 0, 0, 0, 0, 0
            )
        )

    def close(self) -> None:
        self.app.close()
        self.gcs.close()


def take_off(rig: LockstepRig) -> None:
    assert rig.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mav.MAV_RESULT_ACCEPTED
    ack = rig.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, *[math.nan] * 4)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    rig.wait_for("STATUSTEXT", lambda m: "Takeoff complete" in m.text, within_s=6.0)


def start_offboard(rig: LockstepRig, v_ned: tuple[float, float, float]) -> Any:
    for _ in range(15):  # 1.5 s at 10 Hz
        rig.velocity(*v_ned)
        rig.run(0.1)
    return rig.command(mav.MAV_CMD_DO_SET_MODE, 1, Px4Main.OFFBOARD, 0)
