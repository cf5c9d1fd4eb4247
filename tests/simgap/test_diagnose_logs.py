"""Flight-log contract loading: CSV/Parquet options, bad rows, .tlog and .ulg importers."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pymavlink.dialects.v20 import common as mav

from simgap.logs import (
    LoadOptions,
    LogFormatError,
    MissingColumnsError,
    load_log,
    load_logs,
    parse_column_map,
    parse_names,
)
from simgap.vehicle import parse_vehicle
from tests.support.ulog import ulog_bytes


def _csv(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_csv_nan_rows_and_truncated_last_line_are_dropped_and_counted(tmp_path: Path) -> None:
    text = (
        "t,alt,truth_z\n0.0,1.0,1.0\n0.1,nan,1.0\n0.2,1.02,1.01\n0.3,bad,1.0\n0.4,1.0,0.99\n0.5,1.0"
    )
    log = load_log(_csv(tmp_path / "f.csv", text))
    assert np.allclose(log["t"], [0.0, 0.2, 0.4])
    assert log.dropped_rows == {"truncated": 1, "nan:alt": 2}
    assert "truncated" in log.dropped_summary()


def test_complete_last_line_without_newline_is_kept(tmp_path: Path) -> None:
    log = load_log(_csv(tmp_path / "f.csv", "t,alt\n0,1\n1,2"))
    assert log.n == 2 and not log.dropped_rows


def test_time_that_does_not_increase_is_dropped(tmp_path: Path) -> None:
    log = load_log(_csv(tmp_path / "f.csv", "t,alt\n0,1\n1,2\n1,3\n0.5,4\n2,5\n"))
    assert np.allclose(log["t"], [0, 1, 2]) and log.dropped_rows == {"time": 2}


def test_column_map_time_unit_angles_and_z_down(tmp_path: Path) -> None:
    text = "time_ms,z,down_alt,roll_deg,pitch_deg,vd\n0,-1.0,-0.9,10,5,0.5\n20,-1.1,-1.0,0,0,0.5\n"
    options = LoadOptions(
        column_map=parse_column_map(
            "t=time_ms,truth_z=z,alt=down_alt,roll=roll_deg,pitch=pitch_deg,vz=vd"
        ),
        angles="deg",
        z_down=True,
        time_unit="ms",
    )
    log = load_log(_csv(tmp_path / "ned.csv", text), options)
    assert np.allclose(log["t"], [0.0, 0.02])
    assert np.allclose(log["truth_z"], [1.0, 1.1])  # NED z -> height up
    assert np.allclose(log["alt"], [0.9, 1.0])
    assert np.allclose(log["vz"], [-0.5, -0.5])  # descending in NED is negative up
    assert np.isclose(log["roll"][0], np.deg2rad(10.0))
    assert np.isclose(log["pitch"][0], -np.deg2rad(5.0))  # FRD pitch -> FLU pitch


def test_header_less_file_with_names(tmp_path: Path) -> None:
    options = LoadOptions(names=parse_names("t,alt,truth_z"))
    log = load_log(_csv(tmp_path / "raw.csv", "0,1.0,1.0\n0.01,1.1,1.0\n"), options)
    assert log.has("t", "alt", "truth_z") and log.n == 2


def test_missing_time_and_bad_map_say_what_is_wrong(tmp_path: Path) -> None:
    path = _csv(tmp_path / "f.csv", "time,alt\n0,1\n1,2\n")
    with pytest.raises(MissingColumnsError, match="needs a time column 't'"):
        load_log(path)
    with pytest.raises(LogFormatError, match="lacks"):
        load_log(path, LoadOptions(column_map={"t": "seconds"}))
    with pytest.raises(ValueError, match="not a contract column"):
        parse_column_map("height=z")


def test_an_analysis_names_the_columns_it_needs(tmp_path: Path) -> None:
    log = load_log(_csv(tmp_path / "f.csv", "t,alt\n0,1\n1,2\n"))
    with pytest.raises(MissingColumnsError, match=r"dynamics channel needs column.*thrust_cmd"):
        log.require("dynamics channel", "thrust_cmd", "truth_z")


def test_parquet_and_unique_names(tmp_path: Path) -> None:
    frame = pd.DataFrame({"t": [0.0, 0.1, 0.2], "alt": [1.0, 1.0, 1.1], "other": [1, 2, 3]})
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    frame.to_parquet(tmp_path / "a" / "flight.parquet")
    frame.to_parquet(tmp_path / "b" / "flight.parquet")
    logs = load_logs([tmp_path / "a" / "flight.parquet", tmp_path / "b" / "flight.parquet"])
    assert [g.name for g in logs] == ["flight", "flight-2"]
    assert "other" not in logs[0].columns


def test_vehicle_key_values_and_errors() -> None:
    v = parse_vehicle("mass_kg=1.5,rotor_radius_m=0.127,max_thrust_n=36")
    assert (v.airframe.mass_kg, v.airframe.rotor_radius_m, v.max_thrust_n) == (1.5, 0.127, 36.0)
    with pytest.raises(ValueError, match="unknown vehicle key"):
        parse_vehicle("mass=1.5")
    with pytest.raises(ValueError, match="mass_kg='-1': Input should be greater than 0"):
        parse_vehicle("mass_kg=-1")


def _write_tlog(path: Path) -> None:
    """A .tlog as MAVProxy writes it: 8-byte big-endian us timestamp + packed message."""
    m = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    with path.open("wb") as f:

        def put(t_s: float, msg) -> None:  # type: ignore[no-untyped-def]
            f.write(struct.pack(">Q", int((1.7e9 + t_s) * 1e6)) + msg.pack(m))

        put(
            0.0, mav.MAVLink_home_position_message(0, 0, 100_000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0)
        )
        for k in range(50):
            t = 0.02 * k
            boot_ms = int(1000 + t * 1000)
            z_up = 1.0 - 0.1 * t
            put(t, mav.MAVLink_local_position_ned_message(boot_ms, 0.5, -0.2, -z_up, 0, 0, 0.1))
            put(t, mav.MAVLink_attitude_message(boot_ms, 0.01, -0.02, 0.0, 0, 0, 0))
            put(
                t,
                mav.MAVLink_highres_imu_message(
                    boot_ms * 1000, 0, 0, -9.81, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
                ),
            )
            state = [
                1,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                -9.81,
                0,
                0,
                0,
                0,
                0,
                100.0 + z_up + 0.01,
                0,
                0,
                0,
                0,
                0.1,
            ]
            put(t + 0.001, mav.MAVLink_sim_state_message(*state))


def test_tlog_written_by_pymavlink_imports_to_the_contract(tmp_path: Path) -> None:
    path = tmp_path / "flight.tlog"
    _write_tlog(path)
    log = load_log(path)
    assert log.has("t", "alt", "vz", "x", "y", "roll", "pitch", "az", "truth_z", "truth_vz")
    assert not log.has("thrust_cmd")
    assert log["t"][0] == 0.0 and np.all(np.diff(log["t"]) > 0)
    assert np.all(np.diff(log["alt"]) <= 1e-12)  # descending in NED (z grows) = falling height
    assert np.isclose(log["alt"][0], 1.0 - 0.1 * 0.0, atol=0.01)
    assert np.allclose(log["truth_z"] - log["alt"], 0.01, atol=0.005)
    assert np.allclose(log["vz"], -0.1) and np.allclose(log["truth_vz"], -0.1)
    assert np.allclose(log["az"], 9.81) and np.allclose(log["y"], 0.2)
    assert np.allclose(log["pitch"], 0.02)


def test_tlog_without_usable_messages_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "empty.tlog"
    path.write_bytes(b"")
    with pytest.raises(LogFormatError, match="no usable MAVLink messages"):
        load_log(path)


def test_ulog_imports_local_position_and_ground_truth(tmp_path: Path) -> None:
    path = tmp_path / "px4.ulg"
    path.write_bytes(ulog_bytes())
    log = load_log(path)
    assert log.has("t", "alt", "vz", "truth_z", "truth_vz")
    assert np.allclose(log["alt"] - log["truth_z"], 0.02, atol=1e-5)
    assert np.allclose(log["vz"], 1.0) and log["alt"][-1] > log["alt"][0]


def test_unreadable_ulog_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.ulg"
    path.write_bytes(b"not a ulog at all")
    with pytest.raises(LogFormatError, match="PX4 ULog"):
        load_log(path)


def test_the_frame_is_detected_from_gravity_or_the_heights(tmp_path: Path) -> None:
    """No --z-down/--z-up: az holds -g in FRD (+g z up); without az, heights are negative in
    NED."""
    ned = load_log(_csv(tmp_path / "a.csv", "t,truth_z,az\n0,-1.0,-9.7\n0.01,-1.1,-9.9\n"))
    assert np.allclose(ned["truth_z"], [1.0, 1.1]) and np.allclose(ned["az"], [9.7, 9.9])
    assert "detected from az median -9.8" in ned.frame
    heights = load_log(_csv(tmp_path / "b.csv", "t,alt\n0,-0.5\n0.01,-0.6\n"))
    assert np.allclose(heights["alt"], [0.5, 0.6]) and "alt median" in heights.frame
    up = load_log(_csv(tmp_path / "c.csv", "t,truth_z,az\n0,1.0,9.7\n0.01,1.1,9.9\n"))
    assert np.allclose(up["truth_z"], [1.0, 1.1]) and up.frame == ""
    # an FRD accelerometer next to z-up positions: the heights decide, az is left out
    mixed = load_log(_csv(tmp_path / "d.csv", "t,truth_z,az\n0,1.0,-9.7\n0.01,1.1,-9.9\n"))
    assert np.allclose(mixed["truth_z"], [1.0, 1.1]) and not mixed.has("az")
    assert mixed.frame.startswith("z up: az left out")
    # a log on the ground (heights near 0) tells nothing: z up
    ground = load_log(_csv(tmp_path / "f.csv", "t,alt\n0,-0.01\n0.01,-0.02\n"))
    assert np.allclose(ground["alt"], [-0.01, -0.02]) and ground.frame == ""
    given = load_log(
        _csv(tmp_path / "e.csv", "t,alt\n0,-0.5\n0.01,-0.6\n"), LoadOptions(z_down=False)
    )
    assert np.allclose(given["alt"], [-0.5, -0.6])
