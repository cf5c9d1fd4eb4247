"""Stream rates verified against the requests: a second ground station on the vehicle's link
(a raw pymavlink peer doing what MAVProxy's default ``--streamrate 4`` does: REQUEST_DATA_STREAM
ALL at 4 Hz, again every second) lowers the ArduPilot personality's streams; preflight refuses
with the measured rates (or warns when told to), and the watch (from the request on, in flight
too) asks again for a stream that was good and fell, and lists the change. The built-in SITL
runs in its own process on udpin, as a vehicle would."""

from __future__ import annotations

import asyncio
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
import yaml
from pymavlink import mavutil

from core.settings import Settings, load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.app.stream_rates import RateMeter, StreamWatch, request_rate
from gcs.link import connect
from tests.support.ports import free_port

pytestmark = pytest.mark.slow
LOWERED_HZ = 4


def start_vehicle(tmp: Path, settings: Settings, port: int) -> subprocess.Popen[bytes]:
    config = tmp / "vehicle.yaml"
    config.write_text(yaml.safe_dump(settings.model_dump(mode="json")), encoding="utf-8")
    args = [sys.executable, "-m", "sitl", "--config", str(config), "--seed", "1"]
    args += ["--personality", "ardupilot", "--url", f"udpin://127.0.0.1:{port}"]
    return subprocess.Popen([*args, "--log-level", "WARNING"], stderr=subprocess.DEVNULL)


class StreamLowerer:
    """Another GCS on the same link sending REQUEST_DATA_STREAM ALL at ``rate_hz`` every
    ``period_s`` (MAVProxy re-sends its --streamrate the same way)."""

    def __init__(self, port: int, rate_hz: int, period_s: float = 1.0, repeat: bool = True):
        self.link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=254)
        self.rate_hz, self.period_s, self.repeat = rate_hz, period_s, repeat
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self.stop.is_set():
            self.link.mav.heartbeat_send(6, 8, 0, 0, 0)
            self.link.mav.request_data_stream_send(1, 1, 0, self.rate_hz, 1)  # 0: ALL
            if not self.repeat:
                return
            self.stop.wait(self.period_s)

    def __enter__(self) -> StreamLowerer:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join(5)
        self.link.close()


def _preflight(tmp: Path, action: str) -> dict[str, Any]:
    settings = load_settings(
        overrides={
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
            "preflight.health_timeout_s": 10.0,
            "preflight.stream_rate_action": action,
        }
    )
    port = free_port()
    proc = start_vehicle(tmp, settings, port)
    try:
        with StreamLowerer(port, LOWERED_HZ):
            req = FlyRequest("pd", 1, url=f"udpout://127.0.0.1:{port}", arm=False, echo=False)
            return asyncio.run(fly_once(settings, req, tmp / "run"))
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_router_lowering_the_streams_is_refused_with_the_measured_rates(tmp_path: Path):
    result = _preflight(tmp_path, "refuse")
    error = result["error"] or ""
    assert error.startswith("refusing to arm: streams below 50% of the rate asked for"), result
    low = result["preflight"]["low_streams"]
    # 4 Hz, plus one message per re-sent request (the SITL restarts the stream's schedule)
    assert LOWERED_HZ - 1 <= low["ATTITUDE"] <= LOWERED_HZ + 2, low
    assert "LOCAL_POSITION_NED" in low  # the POSITION group too
    assert f"ATTITUDE {low['ATTITUDE']:.1f} of 50 Hz" in error and "--streamrate=-1" in error
    assert "The control loop uses ATTITUDE" in error


def test_warn_flies_on_with_the_consequence_said(tmp_path: Path):
    result = _preflight(tmp_path, "warn")
    assert result.get("error") is None, result.get("error")
    assert result["preflight"]["low_streams"]["ATTITUDE"] < 10.0
    assert any("streams below 50%" in n for n in result["preflight"]["notes"])


def test_the_watch_asks_again_for_a_lowered_stream_and_lists_it(tmp_path: Path):
    settings = load_settings(overrides={"link.heartbeat_timeout_s": 30.0, "camera.enabled": False})
    port = free_port()
    proc = start_vehicle(tmp_path, settings, port)

    async def run() -> tuple[list[Any], float]:
        vehicle = await connect(settings.link, f"udpout://127.0.0.1:{port}")
        events: list[str] = []
        try:
            assert await request_rate(vehicle, "ATTITUDE", 50.0) == "ACCEPTED"
            await asyncio.sleep(1.0)
            watch = StreamWatch(
                vehicle, {"ATTITUDE": 50.0}, 0.5, 2.0, lambda s: s, lambda: 0.0,
                lambda text, level="INFO": events.append(text),
            )  # fmt: skip
            task = asyncio.create_task(watch.run())
            await asyncio.sleep(2.5)  # one period at the rate asked: the watch saw it good
            with StreamLowerer(port, LOWERED_HZ, repeat=False):
                await asyncio.sleep(7.0)  # lowered, low for 2 windows, asked again
            meter = RateMeter(vehicle, ["ATTITUDE"])
            meter.start()
            await asyncio.sleep(2.0)
            meter.stop()
            task.cancel()
            return watch.changes, meter.rates(2.0)["ATTITUDE"]
        finally:
            await vehicle.close()

    try:
        changes, after_hz = asyncio.run(run())
    finally:
        proc.terminate()
        proc.wait(10)
    assert [c.name for c in changes] == ["ATTITUDE"], changes
    assert changes[0].got_hz < 0.5 * 50.0 and changes[0].request == "ACCEPTED"
    assert after_hz > 40.0  # the request was obeyed again
