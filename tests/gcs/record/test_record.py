"""Flight records: the contract CSV writer, GCS notes in the .tlog, and `gcs convert`."""

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pymavlink.dialects.v20 import common as mavlink2
from typer.testing import CliRunner

from core.flightlog.contract import FLIGHT_LOG_COLUMNS
from gcs.control.outer_loop import VisionStepRecord
from gcs.control.safety import GuardAction
from gcs.link.api import VelocitySetpoint
from gcs.link.tlog import TlogWriter
from gcs.record.columns import Columns
from gcs.record.flight_log import FlightLogWriter
from gcs.record.tlog_notes import TlogNotes
from lab.cli import app


def test_flight_log_rows_are_on_disk_before_close(tmp_path: Path) -> None:
    path = tmp_path / "f.csv"
    log = FlightLogWriter(path, ["t", "alt", "fault_flag", "truth_z"])
    log.write({"t": 0.0, "alt": 0.5, "fault_flag": True})
    log.write({"t": 0.1, "alt": float("nan"), "fault_flag": False, "truth_z": 0.49})
    # not closed: a killed process must leave these rows readable (line buffering)
    rows = list(csv.DictReader(path.open()))
    assert rows == [
        {"t": "0.0", "alt": "0.5", "fault_flag": "1", "truth_z": ""},
        {"t": "0.1", "alt": "", "fault_flag": "0", "truth_z": "0.49"},
    ]
    with pytest.raises(ValueError, match="not in this log"):
        log.write({"t": 0.2, "z_vision": 0.5})
    log.close()
    with pytest.raises(ValueError, match="not flight-log contract columns"):
        FlightLogWriter(tmp_path / "g.csv", ["t", "altitude"])


def _vehicle_tlog(path: Path) -> None:
    """A small .tlog: what the vehicle said plus the GCS's notes, as `gcs fly` writes it."""
    tlog = TlogWriter(path)
    veh = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    notes = TlogNotes(tlog, system=255, component=190)
    for k in range(50):
        t = 0.05 * k
        z = 1.0 - 0.01 * k
        pos = veh.local_position_ned_encode(int(t * 1e3), 0.1, -0.2, -z, 0.0, 0.0, 0.2)
        tlog.write(bytes(pos.pack(veh)), 1_700_000_000.0 + t)
        delta = veh.named_value_float_encode(int(t * 1e3), b"ALT_DELTA", 0.03)
        tlog.write(bytes(delta.pack(veh)), 1_700_000_000.0 + t)
        notes.write(t, {"z_ref": 0.48, "z_vision": z + 0.001, "fault_flag": 1.0, "alt": 9.9})
    tlog.close()


def test_convert_turns_a_tlog_into_the_contract_csv(tmp_path: Path) -> None:
    tlog = tmp_path / "flight.tlog"
    _vehicle_tlog(tlog)
    out = tmp_path / "flight.csv"
    res = CliRunner().invoke(app, ["convert", str(tlog), "-o", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out)
    assert list(df.columns) == [
        c
        for c in FLIGHT_LOG_COLUMNS
        if c in {"t", "alt", "vz", "x", "y", "z_ref", "z_vision", "fault_flag", "delta_true"}
    ]
    assert df["alt"].iloc[-1] == pytest.approx(1.0 - 0.01 * 49, abs=1e-6)
    assert df["vz"].iloc[-1] == pytest.approx(-0.2)  # NED vz 0.2 down -> -0.2 up
    assert df["y"].iloc[-1] == pytest.approx(0.2)  # NED east -0.2 -> world y (west) +0.2
    # NAMED_VALUE_FLOAT carries float32
    assert df["z_ref"].to_numpy() == pytest.approx(0.48, abs=1e-6)
    assert (df["fault_flag"] == 1.0).all()
    assert df["delta_true"].iloc[-1] == pytest.approx(0.03)
    assert df["z_vision"].iloc[-1] == pytest.approx(1.0 - 0.01 * 49 + 0.001, abs=1e-6)


def test_convert_reports_unreadable_input(tmp_path: Path) -> None:
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00\x01not a tlog at all" * 10)
    res = CliRunner().invoke(app, ["convert", str(junk)])
    assert res.exit_code == 2
    assert "junk.tlog" in res.output
    missing = CliRunner().invoke(app, ["convert", str(tmp_path / "absent.tlog")])
    assert missing.exit_code == 2 and "no such file" in missing.output


def test_columns_store_rows_compactly_with_nan_for_missing() -> None:
    cols = Columns(("t", "z", "flag"))
    for i in range(1000):
        cols.append({"t": i * 0.1, "z": None if i % 2 else 1.0, "flag": True})
    assert len(cols) == 1000
    assert cols.nbytes == 1000 * 3 * 8  # no per-row Python objects
    z = cols.column("z")
    assert np.isnan(z[1::2]).all() and (z[::2] == 1.0).all()
    assert cols.column("flag").sum() == 1000.0
    with pytest.raises(ValueError, match="not in this table"):
        cols.append({"t": 1.0, "speed": 2.0})
    with pytest.raises(KeyError, match="no column 'speed'"):
        cols.column("speed")


def test_vision_step_record_feeds_the_csv_row_report_row_and_signals() -> None:
    rec = VisionStepRecord(
        t_s=12.5, z_ref_m=0.48, y_r_m=0.41, y_i_m_s=-0.02, slam_pos_m=(0.1, -0.2, 0.5),
        slam_q_wxyz=(1.0, 0.0, 0.0, 0.0),
        residual=(-0.09, 0.01), j=0.13, fault=False, delta_hat_m=-0.09, law_vz_m_s=-0.7,
        sent=VelocitySetpoint(vz_m_s=-0.5), guard_action=GuardAction.FLY, latency_ms=21.0,
        roll_rad=0.01, pitch_rad=-0.02, truth_pos_m=(0.12, -0.19, 0.49), truth_vz_m_s=-0.03,
        delta_true_m=-0.08,
    )  # fmt: skip
    row = rec.flight_log_row()
    assert set(row) <= set(FLIGHT_LOG_COLUMNS)
    assert (row["alt"], row["z_vision"], row["truth_z"]) == (0.41, 0.5, 0.49)
    assert row["vz_cmd"] == -0.7 and rec.sent.vz_m_s == -0.5  # the law's, then the guard's
    assert row["fault_flag"] == 0.0 and row["j"] == 0.13
    assert rec.report_row()["truth_x"] == 0.12 and rec.signals()["y_r"] == 0.41
    untruthful = dataclasses.replace(rec, truth_pos_m=None, truth_vz_m_s=None)
    assert untruthful.flight_log_row()["truth_z"] is None
    assert untruthful.report_row()["truth_y"] is None


def test_columns_beyond_the_memory_budget_go_to_a_file_and_read_back_whole() -> None:
    cols = Columns(("t", "z"), spill_rows=100)
    for i in range(1050):
        cols.append({"t": i * 0.1, "z": None if i % 3 == 0 else float(i)})
    assert len(cols) == 1050
    assert cols.nbytes == 50 * 2 * 8  # only the rows since the last block stay in memory
    t, z = cols.column("t"), cols.column("z")
    np.testing.assert_array_equal(t, np.arange(1050) * 0.1)
    assert np.isnan(z[::3]).all() and (z[1::3] == np.arange(1, 1050, 3)).all()
    cols.append({"t": 105.0, "z": 1.0})
    assert cols.column("t")[-1] == 105.0 and len(cols.column("z")) == 1051


def test_column_percentiles_span_the_spilled_rows_and_skip_missing_values() -> None:
    cols = Columns(("latency_ms", "capture_ms"), spill_rows=64)
    assert np.isnan(cols.percentile("latency_ms", 50.0))
    for i in range(1001):  # 0..1000 ms, most of them in the file
        cols.append({"latency_ms": float(i), "capture_ms": None if i % 2 else float(i)})
    assert cols.percentile("latency_ms", 50.0) == 500.0
    assert cols.percentile("latency_ms", 95.0) == pytest.approx(950.0)
    assert cols.percentile("capture_ms", 100.0) == 1000.0  # the odd rows are missing, not 0
    assert cols.percentile("capture_ms", 0.0) == 0.0
