"""The range reading is stamped in vehicle time on both backends (gcs.app.live_state)."""

from __future__ import annotations

from typing import Any

from gcs.app.live_state import LiveState
from gcs.app.slam_scale import RANGE_SOURCE, scale_height
from gcs.app.vehicle_clock import VehicleClock
from gcs.control.outer_loop import AltimeterSample
from gcs.link.api import Attitude, DistanceSensor


def live_at(vehicle_time_s: float) -> LiveState:
    clock = VehicleClock()
    clock.observe(vehicle_time_s)
    vehicle: Any = None  # the handlers under test never touch the vehicle
    return LiveState(vehicle, clock)


def test_a_range_without_vehicle_time_gets_the_vehicle_clock_and_scales_slam() -> None:
    # mavsdk's Telemetry plugin: t_s on the link's monotonic clock (hours since boot here),
    # no vehicle timestamp; real PX4 on mavsdk scaled SLAM from the altitude instead ("range
    # sample 12514.61 s from the altitude's", 2026-12-25)
    live = live_at(50.0)
    live._on_range(DistanceSensor(12_560.0, None, 1.10, 0.02, 5.0))
    assert live.range is not None and abs(live.range.vehicle_time_s - 50.0) < 0.5
    flat = Attitude(12_560.0, 50.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))
    height = scale_height(AltimeterSample(50.0, 0.95), "altitude", live.range, flat)
    assert height.source == RANGE_SOURCE
    assert abs(height.height_m - 1.105) < 1e-9  # + half the 1 cm step


def test_a_range_with_vehicle_time_keeps_it() -> None:
    live = live_at(50.0)
    live._on_range(DistanceSensor(12_560.0, 49.9, 1.10, 0.02, 5.0))
    assert live.range is not None and live.range.vehicle_time_s == 49.9
