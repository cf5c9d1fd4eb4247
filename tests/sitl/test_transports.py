"""The SITL's transports on real sockets: UDP in/out, TCP server/client, serial pty."""

from __future__ import annotations

import os
import select
import socket
import time
from typing import Any

from pymavlink.dialects.v20 import common as mav

from core.settings import load_settings
from sitl.app import SitlApp
from sitl.clock import LockstepClock
from sitl.mavlink.transports import Transport, open_transport
from tests.support.ports import free_port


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
