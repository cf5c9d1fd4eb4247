"""The companion-computer set-up: ``gcs fly`` on a serial line to the autopilot (the built-in
SITL in its own process on the other end), the camera as RTP from the camera (not through the
autopilot's link). The line is a pty pair paced to the baud rate (``lab/links/uart_wire.py``): a
full flight at 921600 baud lands with the RMSE of the same flight over UDP; at 57600 the
preflight states the telemetry budget and what fits. The MAVLink image stream is refused on a
serial link with the reason. Real time, loopback only."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from core.settings import Settings, load_settings
from gcs.app.fly import FlyRequest, fly_once
from lab.links.uart_wire import UartWire
from tests.support.ports import free_port

pytestmark = pytest.mark.slow
TELEMETRY_ONLY = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0}  # the vehicle's own defaults at 57600


def gcs_settings() -> Settings:
    return load_settings(
        overrides={
            "rerun.mode": "off",
            "scenario.duration_s": 16.0,
            "link.heartbeat_timeout_s": 30.0,
            "preflight.health_timeout_s": 10.0,
            "preflight.stream_hold_s": 0.0,  # no router on a UART
        }
    )


def start_vehicle(
    tmp: Path, settings: Settings, url: str, video_port: int | None, streams: Any = None
) -> subprocess.Popen[bytes]:
    camera = (
        {"enabled": False}
        if video_port is None
        else {"rtp_url": f"udp://127.0.0.1:{video_port}", "mavlink_images": False}
    )
    vehicle = settings.model_copy(
        update={"camera": settings.camera.model_copy(update=camera)}
    ).model_dump(mode="json")
    if streams is not None:
        vehicle["autopilot"]["stream_rates_hz"] = streams
    tmp.mkdir(parents=True, exist_ok=True)
    config = tmp / "vehicle.yaml"
    config.write_text(yaml.safe_dump(vehicle), encoding="utf-8")
    args = [sys.executable, "-m", "sitl", "--config", str(config), "--seed", "1", "--url", url]
    args += ["--personality", "ardupilot"]  # GUID_TIMEOUT 3 s: a loaded GCS's stall is no failsafe
    return subprocess.Popen(
        [*args, "--log-level", "WARNING"], stdout=(tmp / "sitl.log").open("wb"),
        stderr=subprocess.STDOUT,
    )  # fmt: skip


def fly(tmp: Path, vehicle_url: str, gcs_url: str, video: bool = True, arm: bool = True,
        streams: Any = None) -> dict[str, Any]:  # fmt: skip
    settings = gcs_settings()
    video_port = free_port() if video else None
    proc = start_vehicle(tmp, settings, vehicle_url, video_port, streams)
    try:
        req = FlyRequest(
            "pd", 1, url=gcs_url, video=None if video_port is None else f"udp://:{video_port}",
            arm=arm, echo=False,
        )  # fmt: skip
        return asyncio.run(fly_once(settings, req, tmp / "run"))
    finally:
        proc.terminate()
        proc.wait(10)


def test_a_flight_at_921600_baud_lands_as_over_udp(tmp_path: Path) -> None:
    """The same flight over UDP and over the line: both land, the line carried everything the
    GCS asked for (no stream below the fraction), and the GCS stepped as often on either link.
    (Their RMSE is compared in docs/links.md: in real time on a loaded machine the SLAM may
    lose track on both, which says nothing about the link.)"""
    with UartWire(921600) as wire:
        serial = fly(tmp_path / "serial", f"serial://{wire.a_path}:921600", f"{wire.b_path},921600")
        moved = list(wire.moved)
    port = free_port()
    udp = fly(tmp_path / "udp", f"udpout://127.0.0.1:{port}", f"udpin://127.0.0.1:{port}")
    for name, r in (("serial", serial), ("udp", udp)):
        print(name, r.get("rmse"), r.get("median_latency_ms"), r.get("steps"), r["events"][-3:])
    print("bytes a->b, b->a", moved)
    for r in (serial, udp):
        assert r.get("error") is None, r.get("error")
        assert r["landed"] is True, r["events"]
        assert r["preflight"]["low_streams"] == {} and r["stream_changes"] == []
    assert "921600 baud" in serial["preflight"]["link_budget"]
    assert serial["preflight"]["obtained_hz"]["ATTITUDE"] > 45.0
    assert moved[0] > 50_000 and moved[1] > 3_000  # telemetry down, commands and setpoints up
    assert serial["link_lost_packets"] == 0


def test_at_57600_baud_the_preflight_states_what_fits(tmp_path: Path) -> None:
    with UartWire(57600) as wire:
        result = fly(
            tmp_path, f"serial://{wire.a_path}:57600", f"serial://{wire.b_path}:57600",
            arm=False, streams=TELEMETRY_ONLY,
        )  # fmt: skip
    budget = result["preflight"]["link_budget"]
    assert budget.startswith("link budget at 57600 baud (5.8 kB/s each way)"), budget
    assert "tight" in budget and "image stream (~169 kB/s) does not fit" in budget
    assert result.get("error") is None, result.get("error")  # telemetry-only preflight passes
    assert result["preflight"]["obtained_hz"]["ATTITUDE"] > 40.0


def test_the_image_stream_is_refused_on_a_serial_link(tmp_path: Path) -> None:
    with UartWire(921600) as wire:
        result = fly(
            tmp_path, f"serial://{wire.a_path}:921600", f"serial://{wire.b_path}:921600",
            video=False, arm=False,
        )  # fmt: skip
    assert result["error"].startswith("the MAVLink image stream is refused on the serial link")
    assert "92.2 kB/s" in result["error"] and "--video" in result["error"]
