"""``rerun.mode: connect``: the flight's recording streamed to a remote viewer (issue 25, the
companion computer streaming to a laptop). The remote end is rerun's own server, started here
(``rerun --port P --save FILE``: the gRPC relay a viewer runs, saving what it receives), on
loopback; the test reopens what it saved."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from core.settings import RerunSettings
from gcs.viz.rerun_view import FlightView
from gcs.viz.rrd_contents import entity_archetypes
from tests.support.ports import free_port

RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
pytestmark = pytest.mark.skipif(RERUN is None, reason="rerun-sdk's rerun command not installed")


def _listening(port: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.1)
    return False


def _received(path: Path, timeout_s: float) -> dict[str, set[str]]:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            found = entity_archetypes(path) if path.is_file() else {}
        except Exception:  # still being written
            found = {}
        if "/events" in found or time.monotonic() > deadline:
            return found
        time.sleep(0.2)


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # read while the server writes it
def test_a_flight_view_streams_to_a_remote_rerun_server(tmp_path: Path) -> None:
    assert RERUN is not None
    port, saved = free_port(socket.SOCK_STREAM), tmp_path / "remote.rrd"
    server = subprocess.Popen(
        [RERUN, "--port", str(port), "--save", str(saved)],
        stdout=(tmp_path / "rerun.log").open("wb"), stderr=subprocess.STDOUT,
        start_new_session=True,  # the rerun script runs the viewer binary as its child
    )  # fmt: skip
    try:
        assert _listening(port, 20), (tmp_path / "rerun.log").read_text()[-1000:]
        address = f"rerun+http://127.0.0.1:{port}/proxy"
        view = FlightView(RerunSettings(mode="connect", address=address), None, "remote")
        for k in range(40):
            t = 0.05 * k
            view.signals(t, {"z_ref": 0.48, "y_r": 0.5 + 0.001 * k, "vz_cmd": -0.01})
            pos = np.array([0.0, 0.0, 0.5])
            view.poses(t, pos, np.array([1.0, 0.0, 0.0, 0.0]), pos)
        view.event(2.0, "landed")
        view.close()
        found = _received(saved, 20)
    finally:
        os.killpg(server.pid, signal.SIGTERM)  # the script and the binary it started
        server.wait(10)
    assert "TextLog" in found.get("/events", set()), found
    assert any("Scalars" in kinds for kinds in found.values()), found
