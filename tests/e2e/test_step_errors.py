"""No exception in the vision step ends a flight badly (issue 25.1).

A real flight on the built-in SITL over loopback UDP where the keyframe refine raises
numpy's ``LinAlgError: Singular matrix`` once (the failure seen through MAVProxy) and, from 8 s
after the SLAM initialisation on, the PD law raises on every call. The first is caught and the
flight goes on; the second is held as lost vision until the guard lands. The run lands and
writes summary.json, the CSV, the .tlog and a report naming both errors, with the tracebacks
in gcs.log; the replay of its .tlog meets the same errors and reproduces every setpoint.
The table-pass forward camera's gate (CNN) raising is reported and its feed goes on.
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import gcs.slam.slam as slam_module
from core.camera.model import CameraModel
from core.settings import load_settings
from gcs.app.fly import FlyRequest, fly_once
from gcs.app.front_camera import FrontCameraFeed
from gcs.app.live_state import LiveState
from gcs.app.scenario_flights import TablePass
from gcs.app.vehicle_clock import VehicleClock
from gcs.control.table_pass_laws import make_law
from gcs.replay.run import ReplayRequest, replay
from plugins.controllers.pd import PD
from tests.support.builtin_vehicle import builtin_vehicle
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.slow

LAW_FAILS_AFTER_S = 8.0  # after the law's first call (the SLAM initialisation)
HOLD_S = 16.0  # the plan's hold: the law fails in it


def _failing_once(real: Any) -> Any:
    calls = {"n": 0}

    def refine(*args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == 2:
            raise np.linalg.LinAlgError("Singular matrix")
        return real(*args, **kwargs)

    return refine


def _failing_law(real: Any) -> Any:
    first: dict[int, float] = {}

    def update(self: PD, meas: Any, ref: Any, detection: Any) -> float:
        t0 = first.setdefault(id(self), meas.t_s)
        if meas.t_s - t0 > LAW_FAILS_AFTER_S:
            raise ZeroDivisionError("law plugin made to fail")
        return real(self, meas, ref, detection)

    return update


def _patched(mp: pytest.MonkeyPatch) -> None:
    mp.setattr(slam_module, "refine_window", _failing_once(slam_module.refine_window))
    mp.setattr(PD, "update", _failing_law(PD.update))


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    settings = flight_settings({"scenario.duration_s": HOLD_S})
    run_dir = tmp_path_factory.mktemp("errors") / "run"
    with pytest.MonkeyPatch.context() as mp:
        _patched(mp)
        asyncio.run(fly_once(settings, FlyRequest("pd", 4, echo=False), run_dir))
    return json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))


def test_the_flight_lands_with_all_its_records(flight: dict) -> None:
    assert flight.get("error") is None, flight.get("error")
    assert flight["landed"] is True
    files = flight["files"]
    for name in ("tlog", "csv", "report", "log"):
        assert Path(files[name]).stat().st_size > 0, name
    assert len(pd.read_csv(files["csv"])) == flight["steps"] > 50
    events = flight["events"]
    guard = [e for e in events if "safety guard" in e]
    assert any("holds: vision lost" in e for e in guard), events
    assert any("lands: vision lost" in e for e in guard), events
    assert not any("hold complete" in e for e in events), events  # ended by the guard


def test_summary_report_and_log_name_the_errors(flight: dict) -> None:
    errors = flight["step_errors"]
    refine = "SLAM map update failed: LinAlgError: Singular matrix"
    law = "outer loop (detector, law, x-y hold) failed: ZeroDivisionError: law plugin made to fail"
    assert errors.get(refine) == 1, errors
    assert errors.get(law, 0) >= 2, errors  # every frame until the guard landed, counted
    report = Path(flight["files"]["report"]).read_text(encoding="utf-8")
    assert "LinAlgError: Singular matrix" in report and "ZeroDivisionError" in report
    log = Path(flight["files"]["log"]).read_text(encoding="utf-8")
    assert "Traceback (most recent call last)" in log
    assert "raise np.linalg.LinAlgError" in log and "raise ZeroDivisionError" in log


def test_the_replay_meets_the_same_errors_and_reproduces_the_setpoints(
    flight: dict, tmp_path: Path
) -> None:
    with pytest.MonkeyPatch.context() as mp:
        _patched(mp)
        r = replay(ReplayRequest(Path(flight["files"]["tlog"]), tmp_path / "replay"))
    rep = r["replay"]
    assert rep["unmatched_inputs"] == 0 and rep["setpoints_differing"] == 0, rep
    assert rep["reproduces_recording"] is True
    assert r["step_errors"] == flight["step_errors"]


def test_a_failing_forward_camera_gate_is_reported_and_fed_on(tmp_path: Path) -> None:
    """The table-pass CNN gate raising on every other forward frame (real frames of the
    built-in SITL's forward camera): each exception reaches ``on_error``, the feed goes on."""
    settings = TablePass("5.3").vehicle_settings(load_settings(), "ftc-cnn")
    errors: list[Exception] = []

    async def run() -> int:
        async with builtin_vehicle(settings, tmp_path) as vehicle:
            _, gate = make_law("ftc-cnn", CameraModel.from_settings(settings.front_camera))
            real, calls = gate.on_frame, [0]

            def flaky(*args: Any) -> None:
                calls[0] += 1
                if calls[0] % 2 == 0:
                    raise RuntimeError(f"gate made to fail on frame {calls[0]}")
                real(*args)

            gate.on_frame = flaky  # type: ignore[method-assign]
            live = LiveState(vehicle, VehicleClock(1.0))
            live.start()
            front = FrontCameraFeed(vehicle, gate, live, lambda t_s: False, errors.append)
            task = asyncio.create_task(front.run(0.5))
            await asyncio.sleep(3.0)
            task.cancel()
            await live.stop()
            assert not task.done() or task.cancelled()  # it never ended by itself
            return front.frames

    frames = asyncio.run(run())
    assert frames >= 10 and len(errors) >= 10, (frames, len(errors))
    assert abs(frames - len(errors)) <= 1
    assert all("gate made to fail" in str(e) for e in errors)
