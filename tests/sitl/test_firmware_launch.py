"""Starting real firmware without it: the command lines and parameter files, and the clear
error of `gcs fly --firmware` when the binary is not configured (CI has none)."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from core.mavlink.frames import GeoPoint
from sitl.firmware.launch import (
    SPECS,
    FirmwareNotFound,
    firmware_binary,
    firmware_command,
    parse_overrides,
    read_params,
)

HOME = GeoPoint(47.397742, 8.545594, 488.0)


def test_px4_params_file_reaches_px4_as_environment_overrides_last(tmp_path: Path) -> None:
    params = dict(read_params(SPECS["px4"].params))
    assert params["EKF2_HGT_REF"] == "0" and params["MPC_THR_HOVER"] == "0.40"
    assert {f"CA_ROTOR{i}_KM" for i in range(4)} <= set(params)
    build = tmp_path / "build"
    (build / "bin").mkdir(parents=True)
    binary = build / "bin" / "px4"
    cmd, env = firmware_command(
        "px4", binary, tmp_path / "w", HOME, parse_overrides(["EKF2_GND_EFF_DZ=0"])
    )
    assert cmd == [str(binary), "-d", "-w", str(tmp_path / "w"), str(build.resolve() / "etc")]
    assert env["PX4_SYS_AUTOSTART"] == "10016"
    assert env["PX4_PARAM_EKF2_GND_EFF_DZ"] == "0"  # the override wins over the file's 4.0
    assert env["PX4_PARAM_CA_ROTOR2_KM"] == "-0.016"


def test_arducopter_command_adds_overrides_as_a_second_defaults_file(tmp_path: Path) -> None:
    cmd, env = firmware_command(
        "arducopter", Path("/fw/arducopter"), tmp_path, HOME, [("GND_EFFECT_COMP", "0")], 3.0
    )
    defaults = cmd[cmd.index("--defaults") + 1].split(",")
    assert defaults[0] == str(SPECS["arducopter"].params)
    assert (tmp_path / "overrides.parm").read_text() == "GND_EFFECT_COMP 0\n"
    assert cmd[cmd.index("--speedup") + 1] == "3" and env == {}
    assert cmd[cmd.index("--home") + 1] == "47.397742,8.545594,488.0,0"


def test_bad_parameter_lines_and_binaries_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.params"
    bad.write_text("GOOD 1\nBROKEN\n")
    with pytest.raises(ValueError, match=r"bad\.params:2"):
        read_params(bad)
    with pytest.raises(ValueError, match="NAME=VALUE"):
        parse_overrides(["NOVALUE"])
    script = tmp_path / "px4"
    script.write_text("#!/bin/sh\n")
    with pytest.raises(FirmwareNotFound, match="not an executable"):
        firmware_binary("px4", str(script))
    script.chmod(script.stat().st_mode | stat.S_IXUSR)
    assert firmware_binary("px4", str(script)) == script


def test_gcs_fly_firmware_without_binary_names_the_variable_and_build_script(
    tmp_path: Path,
) -> None:
    env = {k: v for k, v in os.environ.items() if k != "GEBRIDGE_PX4"}
    done = subprocess.run(
        [sys.executable, "-c", "from lab.cli import app; app(prog_name='gcs')", "fly",
         "--firmware", "px4", "--controller", "pd", "--rerun", "off"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env,
    )  # fmt: skip
    out = done.stdout + done.stderr
    assert done.returncode == 2, out
    assert "GEBRIDGE_PX4" in out and "make px4_sitl" in out
