"""End to end: ``gcs fly --video udp://:PORT`` flies the built-in SITL from its RTP H.264 stream
(the SITL's camera encoded by PyAV, sent over loopback UDP with RTCP sender reports, found
without MAVLink images), and ``--video discover`` finds the same stream through the camera
protocol. Short bebop-hover PD flights in real time."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from tests.support.ports import free_port

pytest.importorskip("av", reason="the RTP video path needs the 'video' extra")

from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def fly(tmp: Path, video: str) -> dict:
    settings = load_settings(
        overrides={
            "scenario.duration_s": 10.0,
            "rerun.mode": "off",
            "link.heartbeat_timeout_s": 30.0,
        }
    )
    return asyncio.run(fly_once(settings, FlyRequest("pd", 2, video=video), tmp / "run"))


def test_fly_from_the_rtp_stream(tmp_path: Path) -> None:
    spec = f"udp://:{free_port()}"
    r = fly(tmp_path, spec)
    assert r.get("error") is None, r.get("error")
    assert r["landed"] is True
    assert f"frames from {spec}" in r["events"]
    assert any("SLAM initialised" in e for e in r["events"])
    assert r["steps"] > 100  # outer-loop steps driven by RTP frames
    assert r["slam_ate_fraction"] < 0.2
    # the render -> setpoint latency is measured on this path (RTCP sender reports)
    assert 0.0 < r["median_capture_latency_ms"] < 5000.0
    assert r["median_capture_latency_ms"] > r["median_latency_ms"]
    counters = r["video_counters"]  # the stream's own accounting is in the summary
    assert counters["frames"] >= r["steps"] and counters["sender_reports"] >= counters["frames"]


def test_fly_discovers_the_stream(tmp_path: Path) -> None:
    r = fly(tmp_path, "discover")
    assert r.get("error") is None, r.get("error")
    assert any(e.startswith("frames from udp://:") for e in r["events"])
    assert r["landed"] is True and r["steps"] > 100
