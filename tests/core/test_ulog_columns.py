"""PX4 .ulg: the importer picks among candidate topics (thrust setpoint or the motors' mean,
simulator truth or motion capture) and says which it used."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from simgap.logs import LoadOptions, load_log


def _msg(kind: str, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def mocap_ulog(path: Path) -> Path:
    """A ULog (per the ULog spec) with local position, motor commands, mocap odometry and a
    distance sensor; no thrust setpoint and no simulator truth."""
    out = b"ULog\x01\x12\x35" + b"\x01" + struct.pack("<Q", 0)
    out += _msg("B", bytes(16) + struct.pack("<QQQ", 0, 0, 0))
    formats = {
        "vehicle_local_position": "float z;float vz;",
        "actuator_motors": "float[4] control;",
        "vehicle_mocap_odometry": "float[3] position;float[3] velocity;",
        "distance_sensor": "float current_distance;",
    }
    for topic, fields in formats.items():  # definitions first, subscriptions in the data
        out += _msg("F", f"{topic}:uint64_t timestamp;{fields}".encode())
    for i, topic in enumerate(formats, start=1):
        out += _msg("A", struct.pack("<BH", 0, i) + topic.encode())
    for k in range(50):
        t_us, z = 1_000_000 + k * 10_000, 1.0 - 0.01 * k
        out += _msg("D", struct.pack("<HQff", 1, t_us, -(z + 0.03), 1.0))
        out += _msg("D", struct.pack("<HQ4f", 2, t_us, 0.40, 0.42, 0.44, 0.46))
        out += _msg("D", struct.pack("<HQ6f", 3, t_us, 0.0, 0.0, -z, 0.0, 0.0, 1.0))
        out += _msg("D", struct.pack("<HQf", 4, t_us, z + 0.1))
    path.write_bytes(out)
    return path


def test_motor_mean_and_mocap_truth_are_chosen_and_named(tmp_path: Path) -> None:
    log = load_log(mocap_ulog(tmp_path / "mocap.ulg"))
    assert np.allclose(log["thrust_cmd"], 0.43, atol=1e-6)
    assert np.allclose(log["alt"] - log["truth_z"], 0.03, atol=1e-5)
    assert np.allclose(log["truth_vz"], -1.0, atol=1e-6)
    chosen = log.columns_from
    assert chosen["thrust_cmd"].startswith("actuator_motors.control[*]")
    assert chosen["truth"].startswith("vehicle_mocap_odometry.position[2]")
    assert "distance_sensor.current_distance" in chosen["unused"]


def test_map_takes_the_distance_sensor_as_altimeter(tmp_path: Path) -> None:
    path = mocap_ulog(tmp_path / "mocap.ulg")
    log = load_log(path, LoadOptions(column_map={"alt": "distance_sensor.current_distance"}))
    assert np.allclose(log["alt"] - log["truth_z"], 0.1, atol=1e-5)
    assert log.columns_from["alt"].startswith("distance_sensor.current_distance")
