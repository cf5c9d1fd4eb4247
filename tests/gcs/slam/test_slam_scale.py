"""The SLAM's scale height at initialisation (gcs.app.slam_scale): the downward range sensor's
tilt-corrected reading when usable, else the altitude; y_r's datum offset against it taken out
of y_r by the outer loop. Real pymavlink messages, packed and parsed as on the wire."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from core.settings import load_settings
from gcs.app.scenario_flights import BebopHover
from gcs.app.slam_scale import RANGE_SOURCE, scale_height
from gcs.control.outer_loop import AltimeterSample
from gcs.link.api import Attitude
from gcs.link.messages import altitude_from_local_position, attitude, distance_sensor
from gcs.replay.telemetry_history import TelemetryHistory
from gcs.slam.slam import SlamPose
from plugins.base import Reference

DOWN = mav.MAV_SENSOR_ROTATION_PITCH_270
BOOT_MS = 61_500


def on_the_wire(msg: mav.MAVLink_message, rx_time_s: float = 0.0) -> mav.MAVLink_message:
    """``msg`` packed by the vehicle (system 1) and parsed back, stamped as the link does."""
    sender = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    parsed = mav.MAVLink(None).parse_buffer(msg.pack(sender))
    assert parsed is not None and len(parsed) == 1
    parsed[0].rx_time_s = rx_time_s
    return parsed[0]


def ekf_height(z_up_m: float, boot_ms: int = BOOT_MS) -> AltimeterSample:
    """y_r as the mission holds it: LOCAL_POSITION_NED's z (ArduCopter's EKF3 height)."""
    msg = on_the_wire(mav.MAVLink_local_position_ned_message(boot_ms, 0, 0, -z_up_m, 0, 0, 0))
    a = altitude_from_local_position(msg)
    assert a.vehicle_time_s is not None
    return AltimeterSample(a.vehicle_time_s, a.altitude_m)


def range_msg(
    cm: int,
    orientation: int = DOWN,
    quality: int = 0,
    boot_ms: int = BOOT_MS,
    min_cm: int = 1,
    max_cm: int = 500,
) -> mav.MAVLink_message:
    """DISTANCE_SENSOR as ArduPilot's GCS_MAVLINK::send_distance_sensor fills it."""
    return on_the_wire(
        mav.MAVLink_distance_sensor_message(
            boot_ms,
            min_cm,
            max_cm,
            cm,
            mav.MAV_DISTANCE_SENSOR_UNKNOWN,
            0,
            orientation,
            0,
            signal_quality=quality,
        )
    )


def attitude_of(roll_rad: float, pitch_rad: float) -> Attitude:
    return attitude(
        on_the_wire(mav.MAVLink_attitude_message(BOOT_MS, roll_rad, pitch_rad, 0.3, 0, 0, 0))
    )


def test_the_range_gives_the_scale_and_the_ekf_datum_offset() -> None:
    y_r = ekf_height(0.93)  # the EKF 0.07 m low, as ArduCopter's after the ground's GE fault
    rng = distance_sensor(range_msg(101))
    assert rng is not None and rng.signal_quality == 0
    att = attitude_of(0.10, -0.05)
    h = scale_height(y_r, "local_position", rng, att)
    tilt_cos = math.cos(0.10) * math.cos(0.05)
    assert h.source == RANGE_SOURCE
    assert h.height_m == pytest.approx(1.015 * tilt_cos)  # 101 cm truncated: 1.015 m centre
    assert h.datum_offset_m == pytest.approx(0.93 - 1.015 * tilt_cos)
    assert h.range_t_s == pytest.approx(BOOT_MS * 1e-3)
    assert "range sensor" in h.describe() and f"{h.datum_offset_m:+.3f}" in h.describe()


@pytest.mark.parametrize(
    ("rng", "roll_rad", "why"),
    [
        (range_msg(101, quality=1), 0.0, "invalid"),
        (range_msg(0), 0.0, "outside"),  # below RNGFND1_MIN: the GE fault on the ground
        (range_msg(500), 0.0, "outside"),  # at max: out of range high
        (range_msg(101, boot_ms=BOOT_MS - 400), 0.0, "from the altitude"),
        (range_msg(140), math.radians(50), "tilted 50 deg"),
    ],
)
def test_an_unusable_range_leaves_the_altitude(rng: object, roll_rad: float, why: str) -> None:
    sensor = distance_sensor(rng)
    assert sensor is not None
    h = scale_height(ekf_height(0.93), "local_position", sensor, attitude_of(roll_rad, 0.0))
    assert (h.source, h.height_m, h.datum_offset_m, h.range_t_s) == (
        "local_position",
        pytest.approx(0.93),
        0.0,
        None,
    )
    assert why in h.why_not_range and why in h.describe()


def test_a_forward_range_sensor_is_no_height() -> None:
    assert distance_sensor(range_msg(101, orientation=mav.MAV_SENSOR_ROTATION_NONE)) is None
    h = scale_height(ekf_height(0.93), "local_position", None, attitude_of(0.0, 0.0))
    assert h.source == "local_position" and "no downward range sensor" in h.describe()


def test_the_replay_finds_the_range_sample_of_the_initialisation() -> None:
    """The FRAME_IN note names the range sample by its time; the history gives it back
    converted as live, so the replay's scale height is the flight's to the bit."""
    history = TelemetryHistory()
    for k in range(5):
        history.add(range_msg(98 + k, boot_ms=BOOT_MS - 100 * (4 - k)))
    live = distance_sensor(range_msg(102))
    att = attitude_of(0.02, 0.01)
    found = history.distance_sensor(BOOT_MS * 1e-3)
    assert found is not None
    y_r = ekf_height(0.95)
    assert scale_height(y_r, "local_position", found, att) == scale_height(
        y_r, "local_position", live, att
    )
    assert history.distance_sensor(BOOT_MS * 1e-3 + 0.05) is None


def test_the_outer_loop_takes_the_datum_offset_out_of_y_r() -> None:
    """y_r 0.07 m below the SLAM height (the EKF's datum): r1 = y_r - y_v is 0, not -0.07."""
    settings = load_settings()
    residuals = {}
    for offset_m in (0.0, -0.07):
        outer = BebopHover().outer_loop(settings, "pd", 0)
        outer.y_r_datum_offset_m = offset_m
        for k in range(5):
            t = 10.0 + 0.05 * k
            pose = SlamPose(t, True, np.array([0.0, 0.0, 1.0]), np.array([1.0, 0, 0, 0]), 80, "ok")
            step = outer.step(pose, Reference(1.0), AltimeterSample(t, 0.93), 0.0, 0.0)
        residuals[offset_m] = step.detection.residual[0]
        assert step.meas.y_r_m == pytest.approx(0.93 - offset_m)
    assert residuals[0.0] == pytest.approx(-0.07)
    assert residuals[-0.07] == pytest.approx(0.0, abs=1e-12)
