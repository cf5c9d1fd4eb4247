"""``gcs fly`` through MAVProxy 1.8.75 as the router between the vehicle (ArduPilot and PX4
personalities) and the ground station (``mavproxy.py --master=tcp:... --out=udp:...``), the
set-up of issue 25, in real time on loopback; the camera comes straight from the vehicle as RTP
(docs/links.md: images do not go through the router). MAVProxy's default ``--streamrate 4``
cuts ArduPilot's streams to 4 Hz: preflight refuses with the measured rates; with
``--streamrate=-1`` it flies and lands. Skipped without MAVProxy (the optional GPL-3
``mavproxy`` extra)."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
import yaml

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from lab.links.mavproxy import (
    HAVE_MAVPROXY,
    MISSING,
    free_tcp_port,
    start_mavproxy,
    start_sitl,
    stop,
    wait_for_tcp,
)
from tests.support.ports import free_port

pytestmark = [pytest.mark.skipif(not HAVE_MAVPROXY, reason=MISSING), pytest.mark.slow]


def fly_through_mavproxy(
    tmp: Path, *mavproxy_args: str, arm: bool = True, personality: str = "ardupilot"
) -> dict[str, Any]:
    settings = load_settings(
        overrides={
            "rerun.mode": "off",
            "scenario.duration_s": 16.0,
            "link.heartbeat_timeout_s": 30.0,
            "preflight.health_timeout_s": 10.0,
        }
    )
    master, gcs_port, video_port = free_tcp_port(), free_port(), free_port()
    camera = {"rtp_url": f"udp://127.0.0.1:{video_port}", "mavlink_images": False}
    vehicle = settings.model_copy(
        update={"camera": settings.camera.model_copy(update=camera)}
    ).model_dump(mode="json")
    config = tmp / "vehicle.yaml"
    config.write_text(yaml.safe_dump(vehicle), encoding="utf-8")
    sitl = start_sitl(
        personality, [f"tcpin://127.0.0.1:{master}"], tmp / "sitl.log",
        "--config", str(config), "--seed", "1",
    )  # fmt: skip
    router = None
    try:
        wait_for_tcp(master)
        router = start_mavproxy(
            tmp, f"tcp:127.0.0.1:{master}", f"--out=udp:127.0.0.1:{gcs_port}", *mavproxy_args
        )
        req = FlyRequest(
            "pd", 1, url=f"udpin://127.0.0.1:{gcs_port}", video=f"udp://:{video_port}", arm=arm
        )
        return asyncio.run(fly_once(settings, req, tmp / "run"))
    finally:
        if router is not None:
            stop(router)
        stop(sitl)


def test_mavproxy_default_streamrate_is_refused_at_preflight(tmp_path: Path) -> None:
    result = fly_through_mavproxy(tmp_path)
    error = result.get("error") or ""
    # MAVProxy asks for 4 Hz on connect, before the GCS's request, and again every 15 s: the
    # watch sees the streams fall within preflight.stream_hold_s (the window it falls in
    # measures between 4 and 25 Hz)
    assert error.startswith("refusing to arm: streams lowered after the request"), result
    low = result["preflight"]["low_streams"]
    assert low["ATTITUDE"] < 25.0 and low["LOCAL_POSITION_NED"] < 15.0, low
    assert "--streamrate=-1" in error and "ATTITUDE" in error
    assert not result["events"] or not any(e.endswith(": armed") for e in result["events"])


def test_mavproxy_streamrate_minus_one_flies_and_lands(tmp_path: Path) -> None:
    result = fly_through_mavproxy(tmp_path, "--streamrate=-1")
    assert result.get("error") is None, result.get("error")
    assert result["landed"] is True, result["events"]
    assert result["preflight"]["low_streams"] == {}
    assert result["preflight"]["obtained_hz"]["ATTITUDE"] > 40.0
    print("through MAVProxy: rmse", result["rmse"], "latency", result["median_latency_ms"],
          "lost", result["link_lost_packets"], "changes", result["stream_changes"])  # fmt: skip


def test_mavproxy_streamrate_minus_one_flies_and_lands_px4(tmp_path: Path) -> None:
    """The PX4 personality through the router: PX4 streams what it streams (MAVProxy's
    REQUEST_DATA_STREAM is ArduPilot's), the bridge's SET_MESSAGE_INTERVAL passes through."""
    result = fly_through_mavproxy(tmp_path, "--streamrate=-1", personality="px4")
    assert result.get("error") is None, result.get("error")
    assert result["landed"] is True, result["events"]
    assert result["preflight"]["low_streams"] == {}
    assert result["preflight"]["obtained_hz"]["ATTITUDE"] > 40.0
    print("PX4 through MAVProxy: rmse", result["rmse"], "latency", result["median_latency_ms"],
          "lost", result["link_lost_packets"], "changes", result["stream_changes"])  # fmt: skip
