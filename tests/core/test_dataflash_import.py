"""ArduPilot DataFlash .bin logs into the flight-log contract: the importer picks the columns,
converts units (FMTU) and frames, and says which fields and which truth it used."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from core.flightlog.contract import LogFormatError
from simgap.logs import LoadOptions, load_log
from tests.support.dataflash_writer import DataFlashWriter

CTUN = ("Qffffffefffhh", "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt",
        "s----mmmmmmnn", "F----00B000BB")  # fmt: skip
XKF1 = ("QBccCfffffffccce", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
        "s#ddhnnnnmmmkkkm", "F-BBB0000000BBBB")  # fmt: skip
SIM2 = ("QdddfffffI", "TimeUS,PN,PE,PD,VN,VE,VD,As,ASpdU,UFC", "smmmnnnn--", "F000000000")
IMU = ("QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
       "s#EEEooo--O--zz", "F-000000-----00")  # fmt: skip
ATT = ("QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF", "sddddhh-", "F000000-")
RFND = ("QBfBBb", "TimeUS,Instance,Dist,Stat,Orient,Quality", "s#m--%", "F-0---")


def descent_bin(path: Path, with_truth: bool = True) -> Path:
    """2 s at 50 Hz descending at 0.25 m/s from 1 m; the EKF's datum is 2 cm off the truth's,
    core 1 reads twice the height."""
    w = DataFlashWriter()
    for name, spec in (("CTUN", CTUN), ("XKF1", XKF1), ("IMU", IMU), ("ATT", ATT),
                       ("RFND", RFND), ("SIM2", SIM2)):  # fmt: skip
        w.define(name, *spec)
    for k in range(100):
        t_us, z = int(k * 20_000), 1.0 - 0.005 * k
        w.write("CTUN", [t_us, 0.4, 0, 0.41, 0.4, 1.0, z, z, 0, z, 0, -25, -25])
        for core in (0, 1):
            w.write("XKF1", [t_us, core, 1, -2, 0, 0.1, 0.2, 0.25, 0, 0.3, 0.4,
                             -(1 + core) * z - 0.02, 0, 0, 0, 0])  # fmt: skip
        w.write("IMU", [t_us, 0, 0, 0, 0, 0.0, 0.0, -9.8, 0, 0, 25, 1, 1, 400, 400])
        w.write("ATT", [t_us, 0, 1.0, 0, -2.0, 0, 90, 0])
        w.write("RFND", [t_us, 0, z + 0.05, 4, 25, 100])
        if with_truth:
            w.write("SIM2", [t_us, 0.3, 0.4, -z, 0.1, 0.2, 0.25, 0, 1, 0])
    return w.save(path)


def test_columns_are_chosen_converted_and_named(tmp_path: Path) -> None:
    log = load_log(descent_bin(tmp_path / "descent.bin"))
    i = log.n // 2
    truth = 1.0 - 0.005 * np.interp(log["t"][i], np.arange(100) * 0.02, np.arange(100))
    assert log["truth_z"][i] == pytest.approx(truth, abs=0.006)
    # core 0, its datum moved onto the truth's (offset measured over the first second)
    assert log["alt"][i] - log["truth_z"][i] == pytest.approx(0.0, abs=1e-3)
    assert log["vz"][i] == pytest.approx(-0.25, abs=1e-6)  # NED VD -> z up
    assert log["vz_cmd"][i] == pytest.approx(-0.25, abs=1e-6)  # cm/s (FMTU) -> m/s
    assert log["truth_vz"][i] == pytest.approx(-0.25, abs=1e-6)
    assert log["az"][i] == pytest.approx(9.8, abs=1e-5)  # FRD -> z up specific force
    assert log["pitch"][i] == pytest.approx(math.radians(2.0), abs=1e-6)
    assert log["y"][i] == pytest.approx(-0.4, abs=1e-6)
    assert log["thrust_cmd"][i] == pytest.approx(0.41, abs=1e-6)
    chosen = log.columns_from
    assert chosen["alt"].startswith("XKF1[0].PD") and "CTUN.Alt" in chosen["alt"]
    assert "-0.020 m to the truth's datum" in chosen["alt"]
    assert chosen["truth"].startswith("SIM2.PD")
    assert "RFND[0].Dist" in chosen["unused"]


def test_map_picks_the_rangefinder_and_no_truth_is_said(tmp_path: Path) -> None:
    path = descent_bin(tmp_path / "notruth.bin", with_truth=False)
    log = load_log(path, LoadOptions(column_map={"alt": "RFND.Dist"}))
    assert "truth_z" not in log.columns
    assert log.columns_from["truth"].startswith("none in the log")
    assert log.columns_from["alt"].startswith("RFND.Dist")
    assert log["alt"][0] == pytest.approx(1.05, abs=1e-6)  # the range, not the EKF's 1.02
    assert np.all(np.diff(log["alt"]) <= 1e-6)


def test_not_a_dataflash_log_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "junk.bin"
    bad.write_bytes(b"\x00" * 600)
    with pytest.raises(LogFormatError, match=r"junk\.bin"):
        load_log(bad)
    with pytest.raises(LogFormatError, match=r"MSG\.Field"):
        load_log(descent_bin(tmp_path / "d.bin"), LoadOptions(column_map={"alt": "rfnd dist"}))
