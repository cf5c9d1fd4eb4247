"""MAVProxy 1.8.75 as a plain client of the built-in SITL (real time, TCP on loopback): no
"fence breach" on the ArduPilot personality (SYS_STATUS has ArduPilot's GEOFENCE health bit),
and the parameters arrive without MAVProxy's MAVFTP timeout (the SITL NAKs the FTP request, so
MAVProxy falls back to PARAM_REQUEST_LIST within its next 1 s check; it waited ~11 s before)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pymavlink import mavutil

from lab.links.mavproxy import (
    HAVE_MAVPROXY,
    MISSING,
    free_tcp_port,
    start_mavproxy,
    start_sitl,
    stop,
    wait_for_tcp,
    wait_for_text,
)

pytestmark = [pytest.mark.skipif(not HAVE_MAVPROXY, reason=MISSING), pytest.mark.slow]

PARAMS_WITHIN_S = 4.0  # from the vehicle's first message in MAVProxy's .tlog


def _first_times(tlog: Path) -> tuple[float, float | None]:
    """(first message, first PARAM_VALUE) times in a .tlog [s]."""
    log = mavutil.mavlink_connection(str(tlog))
    first = param = None
    while (msg := log.recv_match()) is not None:
        first = msg._timestamp if first is None else first
        if msg.get_type() == "PARAM_VALUE":
            param = msg._timestamp
            break
    assert first is not None
    return first, param


@pytest.mark.parametrize("personality", ["ardupilot", "px4"])
def test_mavproxy_connects_and_fetches_parameters_at_once(tmp_path: Path, personality: str) -> None:
    port = free_tcp_port()
    sitl = start_sitl(
        personality, [f"tcpin://127.0.0.1:{port}"], tmp_path / "sitl.log", "--no-camera"
    )
    mp = None
    try:
        wait_for_tcp(port)
        mp = start_mavproxy(tmp_path, f"tcp:127.0.0.1:{port}")
        out = tmp_path / "mavproxy.out"
        assert wait_for_text(out, "Received", 60.0), out.read_text(errors="replace")
        wait_for_text(out, "Saved", 5.0)
    finally:
        if mp is not None:
            stop(mp)
        stop(sitl)
    said = out.read_text(errors="replace")
    assert "FTP: request timed out" not in said, said
    got = re.search(r"Received (\d+) parameters", said)
    assert got is not None and int(got.group(1)) > 5, said
    if personality == "ardupilot":  # real PX4 sets no GEOFENCE bit: MAVProxy says it there too
        assert "fence breach" not in said, said
    first, param = _first_times(tmp_path / "mavproxy.tlog")
    assert param is not None and param - first < PARAMS_WITHIN_S, (first, param)
