"""The ArduPilot SITL generator's barometer glitch follows the true height on real ArduCopter:
the session asks for SIM_STATE (ArduCopter streams none) and sets SIM_BARO_GLITCH from it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pymavlink import DFReader

from lab.diagnose.generators.ardupilot_sitl_cases import Withheld, run_session
from lab.diagnose.generators.cases import GeneratorCase
from tests.support.isolated import ARDUCOPTER_MARKS

pytestmark = ARDUCOPTER_MARKS


def _baro_error(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [s], true height above home [m], BARO[0].Alt - true height [m])."""
    log = DFReader.DFReader_binary(str(path))
    baro, sim = [], []
    while (m := log.recv_match(type=["BARO", "SIM2"])) is not None:
        if m.get_type() == "BARO" and m.I == 0:
            baro.append((m.TimeUS * 1e-6, m.Alt))
        elif m.get_type() == "SIM2":
            sim.append((m.TimeUS * 1e-6, -m.PD))
    b, s = np.array(baro), np.array(sim)
    z = np.interp(b[:, 0], s[:, 0], s[:, 1])
    return b[:, 0], z, b[:, 1] - z


def test_glitch_is_larger_near_the_floor(tmp_path: Path) -> None:
    glitch = {"mode": "ge_bias", "amplitude_m": 0.3, "decay_z_over_r": 3.0}
    case = GeneratorCase("ardupilot-sitl", 0, "altimeter_ground_effect",
                         ("altimeter_ground_effect",), Withheld(baro=glitch), 1)  # fmt: skip
    (log,) = run_session(case, [[0.5, 2.0]], tmp_path)
    t, z, err = _baro_error(log)
    airborne = t > t[np.argmax(z > 0.3)]
    low = airborne & (z > 0.3) & (z < 0.6)
    high = airborne & (z > 1.8)
    assert low.sum() > 15 and high.sum() > 15  # BARO is logged at ~10 Hz, 6 s holds
    # the vehicle flies on the glitched baro, so it holds ~0.45 m (z/r ~2.6) against ~2 m
    # (z/r ~11): A exp(-(z/r)/3) is ~0.13 m against ~0.01 m (a glitch that ignored the height,
    # as before SIM_STATE was asked for, gives no difference)
    assert float(np.median(err[low]) - np.median(err[high])) == pytest.approx(0.12, abs=0.06)
