"""Data safety: SIGKILL of the GCS process in mid-flight leaves a readable flight CSV and .tlog
up to the kill, and the SITL lands the vehicle by its own offboard-loss failsafe. Real
processes on loopback UDP, both with the paced test flights' settings
(tests.support.flight_settings: sped up; the SITL stops waiting for the killed ground
station's frame answers after 2 s)."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core.flightlog.importers import import_tlog
from gcs.app.builtin_sitl import BuiltinSitl, free_udp_port
from lab.reliability.evidence import read_sitl_log
from simgap.logs import load_log
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.e2e  # a flight or a whole pipeline: not the fast subset

ROWS_BEFORE_KILL = 20
TLOG_FLUSH_S = 0.5  # gcs.link.tlog.TlogWriter's flush period

GCS_SCRIPT = """
import asyncio, sys
from pathlib import Path
from gcs.app.fly import FlyRequest, fly_once
from tests.support.flight_settings import flight_settings
s = flight_settings({"scenario.duration_s": 60.0})
asyncio.run(fly_once(s, FlyRequest("ftc1", 3, url=sys.argv[1]), Path(sys.argv[2])))
"""


def _csv_rows(path: Path) -> int:
    return max(0, path.read_text().count("\n") - 1) if path.is_file() else 0


def _wait(condition, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def test_sigkill_of_the_gcs_leaves_readable_logs_and_the_sitl_lands(tmp_path: Path):
    settings = flight_settings({"scenario.duration_s": 60.0})
    port = free_udp_port()
    sitl_dir, gcs_dir = tmp_path / "sitl", tmp_path / "gcs"

    async def start_sitl() -> BuiltinSitl:
        return await BuiltinSitl.start(settings, 3, sitl_dir, port)

    loop = asyncio.new_event_loop()
    sitl = loop.run_until_complete(start_sitl())
    gcs_err = (tmp_path / "gcs.stderr").open("wb")
    gcs = subprocess.Popen(
        [sys.executable, "-c", GCS_SCRIPT, f"udpin://127.0.0.1:{port}", str(gcs_dir)],
        stdout=gcs_err,
        stderr=subprocess.STDOUT,
        cwd=Path(__file__).resolve().parents[2],  # the repository: tests.support imports
    )
    try:
        csv = gcs_dir / "flight.csv"
        _wait(lambda: _csv_rows(csv) >= ROWS_BEFORE_KILL or gcs.poll() is not None, 60, "rows")
        assert gcs.poll() is None, (tmp_path / "gcs.stderr").read_text()[-2000:]
        os.kill(gcs.pid, signal.SIGKILL)
        killed_unix_s = time.time()
        gcs.wait(10)
        rows_at_kill = _csv_rows(csv)

        def landed() -> bool:
            return any(e.text == "Landing detected" for e in read_sitl_log(sitl.log_path))

        _wait(landed, 30, "the SITL's failsafe landing")
    finally:
        if gcs.poll() is None:
            gcs.kill()
        gcs_err.close()
        loop.run_until_complete(sitl.stop())
        loop.close()
    texts = [e.text for e in read_sitl_log(sitl.log_path)]
    order = [
        "Failsafe: offboard signal lost, holding",
        "Failsafe: offboard lost, landing",
        "Landing detected",
    ]
    assert [t for t in texts if t in order] == order, texts
    log = load_log(csv)  # a torn last line is dropped and counted, never fatal
    assert len(log["t"]) >= rows_at_kill - 1 >= ROWS_BEFORE_KILL - 1
    assert set(log.dropped_rows) <= {"truncated"}
    table = import_tlog(gcs_dir / "flight.tlog")
    assert {"alt", "vz_cmd", "z_vision"} <= set(table.columns)
    # the tlog's merged table starts with the first vision note, like the CSV's rows
    csv_span_s = log["t"][-1] - log["t"][0]
    assert table["t"].iloc[-1] >= csv_span_s - 2 * TLOG_FLUSH_S
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(gcs_dir / "flight.tlog"), dialect="common")
    last = None
    while (msg := conn.recv_match()) is not None:
        last = msg
    conn.close()
    assert last is not None and last._timestamp >= killed_unix_s - 2 * TLOG_FLUSH_S
