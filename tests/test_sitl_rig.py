"""A lock-step SITL with a raw MAVLink peer on real loopback sockets (used by the other
``test_sitl_*`` files), and the transport tests: UDP in/out, TCP server/client, serial pty."""

from __future__ import annotations

import os
import select
import socket
import time
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from core.settings import load_settings
from sitl.app import SitlApp
from sitl.clock import LockstepClock
from sitl.mavlink.transports import Transport, open_transport


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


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


@pytest.fixture
def rig() -> Any:
    r = LockstepRig()
    yield r
    r.close()


# -- transports ---------------------------------------------------------------------------------


def _roundtrip(app: SitlApp, send: Any, recv: Any) -> list[Any]:
    """Send a COMMAND_LONG through ``send`` and collect what comes back via ``recv``."""
    peer = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    parser = mav.MAVLink(None)
    cmd = mav.MAVLink_command_long_message(
        1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0
    )
    send(bytes(cmd.pack(peer)))
    got: list[Any] = []
    for _ in range(60):  # 1.2 s of simulation time: at least one HEARTBEAT
        app.run_for(0.02)
        while data := recv():
            got.extend(parser.parse_buffer(data) or [])
    return got


def _app_with(transport: Transport) -> SitlApp:
    settings = load_settings(overrides={"camera.enabled": False, "clock.mode": "lockstep"})
    return SitlApp(settings, transports=[transport], clock=LockstepClock())


def _nonblocking_recv(sock: socket.socket) -> Any:
    def recv() -> bytes:
        r, _, _ = select.select([sock], [], [], 0.0)
        return sock.recv(65536) if r else b""

    return recv


def test_udpin_answers_whoever_talks_to_it() -> None:
    port = free_port()
    app = _app_with(open_transport(f"udpin://127.0.0.1:{port}"))
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    try:
        app.run_for(0.5)  # nobody has talked yet: nothing may arrive
        assert not select.select([client], [], [], 0.05)[0]
        got = _roundtrip(
            app, lambda b: client.sendto(b, ("127.0.0.1", port)), _nonblocking_recv(client)
        )
        types = {m.get_type() for m in got}
        assert {"COMMAND_ACK", "AUTOPILOT_VERSION", "HEARTBEAT"} <= types
    finally:
        app.close()
        client.close()


def test_tcpin_serves_a_client() -> None:
    port = free_port(socket.SOCK_STREAM)
    app = _app_with(open_transport(f"tcpin://127.0.0.1:{port}"))
    client = socket.create_connection(("127.0.0.1", port))
    try:
        got = _roundtrip(app, client.sendall, _nonblocking_recv(client))
        assert {"COMMAND_ACK", "AUTOPILOT_VERSION", "HEARTBEAT"} <= {m.get_type() for m in got}
    finally:
        app.close()
        client.close()


def test_tcpout_connects_and_reconnects_to_a_server() -> None:
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = int(server.getsockname()[1])
    app = _app_with(open_transport(f"tcpout://127.0.0.1:{port}"))
    try:
        conn, _ = server.accept()
        got = _roundtrip(app, conn.sendall, _nonblocking_recv(conn))
        assert {"COMMAND_ACK", "AUTOPILOT_VERSION"} <= {m.get_type() for m in got}
        conn.close()  # the vehicle must notice and connect again (after RECONNECT_PERIOD_S)
        server.settimeout(5.0)
        deadline = time.monotonic() + 5.0
        conn2 = None
        while conn2 is None and time.monotonic() < deadline:
            app.run_for(0.1)
            r, _, _ = select.select([server], [], [], 0.1)
            if r:
                conn2, _ = server.accept()
        assert conn2 is not None, "no reconnection within 5 s"
        got = _roundtrip(app, conn2.sendall, _nonblocking_recv(conn2))
        assert "COMMAND_ACK" in {m.get_type() for m in got}
        conn2.close()
    finally:
        app.close()
        server.close()


def test_serial_link_over_a_pty() -> None:
    master, slave = os.openpty()
    app = _app_with(open_transport(f"serial://{os.ttyname(slave)}:115200"))
    os.set_blocking(master, False)

    def recv() -> bytes:
        try:
            return os.read(master, 65536)
        except BlockingIOError:
            return b""

    try:
        got = _roundtrip(app, lambda b: os.write(master, b), recv)
        assert {"COMMAND_ACK", "AUTOPILOT_VERSION", "HEARTBEAT"} <= {m.get_type() for m in got}
    finally:
        app.close()
        os.close(master)
        os.close(slave)
