"""``gcs fly --scenario table-pass`` over loopback UDP (thesis 6.3: a 1 m table under a 1.5 m
flight): the SITL's range sensor jumps by the table height, SLAM keeps the true height, and the
residual-gated jump compensation keeps the climb well below what PD on vision alone allows
(0.39 m) and far below the uncorrected 1 m. Also the forward camera: a second image stream
from component 101 that reaches the vision gate and not the SLAM's pump."""

from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from core.camera.model import CameraModel
from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.app.frame_pump import FramePump
from gcs.app.front_camera import FrontCameraFeed
from gcs.app.live_state import LiveState
from gcs.app.scenario_flights import TablePass
from gcs.app.vehicle_clock import VehicleClock
from gcs.control.table_pass_laws import make_law
from gcs.replay.run import ReplayRequest, replay
from lab.cli import app
from tests.support.builtin_vehicle import builtin_vehicle
from tests.support.flight_settings import flight_settings


@pytest.mark.e2e
def test_residual_gated_compensation_prevents_the_6_3_climb(tmp_path: Path) -> None:
    # The jump answered within a few vision frames; paced (sitl.pacing): the SITL waits for
    # the answer to each frame past 15 ms, so a busy machine slows the flight down instead of
    # lengthening the frame -> setpoint latency the climb and the dip depend on (load average
    # 13-14: climb 0.12 m, dip 0.09 m paced; unpaced at load 11 it climbed 0.57 m;
    # docs/busy-machine-tests.md).
    settings = flight_settings()
    req = FlyRequest("ftc-residual", 0, scenario="table-pass", case="6.3")
    r = asyncio.run(fly_once(settings, req, tmp_path / "ftc"))
    assert r.get("error") is None, r.get("error")
    assert r["landed"] is True and r["scenario"] == "table-pass/6.3"
    assert r["over_rows"] > 100  # the vehicle really flew over the table
    assert r["gate_fraction"] > 0.8  # the residual saw the jump for the whole table
    assert r["climb_m"] < 0.3, r["climb_m"]  # PD on vision alone: 0.39 m, uncorrected 1 m
    assert r["exit_dip_m"] < 0.2, r["exit_dip_m"]  # the far edge's release (0.3 m before it)
    assert r["slam_path_table_m"] > 1.5 and r["slam_ate_table_m"] < 0.2  # scored over the table
    df = pd.read_csv(r["files"]["csv"])
    over = df["alt"] < 0.8  # the autopilot's altitude jumped by the 1 m table
    assert over.sum() > 50
    assert np.abs(df["z_vision"][over] - df["truth_z"][over]).max() < 0.1  # SLAM stays metric
    # The jump compensation counts each command for the vehicle time it was in force: the
    # replay must give it the recorded command times to reproduce the flight's setpoints.
    rep = replay(ReplayRequest(Path(r["files"]["tlog"]), tmp_path / "replay"))["replay"]
    assert rep["setpoints_compared"] > 300 and rep["reproduces_recording"] is True, rep


@pytest.mark.e2e
def test_forward_camera_frames_reach_the_gate_and_not_the_slam_pump(tmp_path: Path) -> None:
    settings = TablePass("5.3").vehicle_settings(load_settings(), "ftc-cnn")
    assert settings.front_camera.enabled and settings.world.boxes

    errors: list[Exception] = []  # the gate's exceptions (none expected)

    async def run() -> tuple[int, float, set[tuple[int, int]]]:
        async with builtin_vehicle(settings, tmp_path) as vehicle:
            _, gate = make_law("ftc-cnn", CameraModel.from_settings(settings.front_camera))
            live = LiveState(vehicle, VehicleClock(1.0))
            live.start()
            front = FrontCameraFeed(vehicle, gate, live, lambda t_s: False, errors.append)
            slam_pump = FramePump(frozenset({settings.link.target_component, 100}))
            tasks = [
                asyncio.create_task(front.run(0.5)),
                asyncio.create_task(slam_pump.from_mavlink(vehicle)),
            ]
            sizes: set[tuple[int, int]] = set()
            for _ in range(40):
                rf = await slam_pump.next(0.5)
                if rf is not None:
                    sizes.add(rf.frame.image.shape[:2])
            for task in tasks:
                task.cancel()
            await live.stop()
            return front.frames, gate.cnn_probability, sizes

    frames, probability, slam_sizes = asyncio.run(run())
    assert frames >= 20  # 20 Hz forward stream for the ~3 s above
    assert 0.0 <= probability <= 1.0  # the CNN ran on the flow of real received frames
    assert slam_sizes == {(240, 320)}  # only the downward camera reached the SLAM's pump
    assert not errors, errors


def test_unknown_law_and_case_are_rejected() -> None:
    with pytest.raises(ValueError, match="table-pass law"):
        TablePass("6.3").vehicle_settings(load_settings(), "ftc1")
    with pytest.raises(ValueError, match="case"):
        TablePass("7.1")


def test_cli_rejects_a_law_of_the_other_scenario_before_flying() -> None:
    res = CliRunner().invoke(app, ["fly", "--scenario", "table-pass", "--controller", "ftc1"])
    assert res.exit_code == 2 and "ftc-residual" in res.output
    res = CliRunner().invoke(app, ["fly", "--scenario", "hover", "--controller", "pd"])
    assert res.exit_code == 2 and "bebop-hover" in res.output
