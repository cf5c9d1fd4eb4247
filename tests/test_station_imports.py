"""The ground-station command (``gcs-station``) and the live path load none of the simulator,
the lab or the offline diagnoser: checked in a fresh interpreter's ``sys.modules``."""

from __future__ import annotations

import json
import subprocess
import sys

LIVE_PATH = (
    "gcs.cli",
    "gcs.app.fly",
    "gcs.app.mission",
    "gcs.link",
    "gcs.frames.reassembler",
    "gcs.slam.slam",
    "gcs.control.outer_loop",
    "gcs.replay.replay",
)
FORBIDDEN = ("sitl", "lab", "simgap")


def loaded_after_import(modules: tuple[str, ...]) -> list[str]:
    code = (
        "import importlib, json, sys\n"
        f"for m in {list(modules)!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    return list(json.loads(out.splitlines()[-1]))


def test_the_live_ground_station_loads_no_simulator_lab_or_diagnoser_module() -> None:
    loaded = loaded_after_import(LIVE_PATH)
    assert "gcs.app.mission" in loaded  # the check saw the live path
    offending = [m for m in loaded if m.split(".")[0] in FORBIDDEN]
    assert offending == []


def test_the_full_gcs_command_still_brings_the_diagnoser_and_the_lab() -> None:
    loaded = loaded_after_import(("lab.cli",))
    assert {"simgap.cli", "lab.chaos.cli", "gcs.cli"} <= set(loaded)
