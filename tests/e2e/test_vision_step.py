"""``gcs fly`` and ``gcs replay`` run the one vision step (gcs/app/vision_step.py).

A real flight on the built-in SITL over loopback UDP with ``VisionStep.step`` changed (every
flown command nudged by NUDGE_M_S in x): the setpoints the vehicle received carry the nudge, a
replay with the same change reproduces every one of them, and a replay with the unchanged step
misses each flown one by the nudge. So both call that one definition, and the replay reproduces
the flight by construction.
"""

from __future__ import annotations

import asyncio
import dataclasses
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs.app.fly import FlyRequest, fly_once
from gcs.app.vision_step import StepOutcome, Telemetry, VisionStep
from gcs.control.safety import GuardAction
from gcs.frames.frame import Frame
from gcs.replay.run import ReplayRequest, replay
from tests.support.flight_settings import flight_settings

pytestmark = pytest.mark.slow

NUDGE_M_S = 0.02
"""Added to vx of every flown command: harmless to the hover, far above float32 rounding."""

_unchanged_step = VisionStep.step


def _nudged_step(self: VisionStep, frame: Frame, telemetry: Telemetry, now_s: float) -> StepOutcome:
    out = _unchanged_step(self, frame, telemetry, now_s)
    if out.guarded.action is not GuardAction.FLY:
        return out
    cmd = dataclasses.replace(out.guarded.command, vx_m_s=out.guarded.command.vx_m_s + NUDGE_M_S)
    return dataclasses.replace(out, guarded=dataclasses.replace(out.guarded, command=cmd))


@pytest.fixture
def nudged() -> Iterator[None]:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(VisionStep, "step", _nudged_step)
        yield


@pytest.fixture(scope="module")
def nudged_flight(tmp_path_factory: pytest.TempPathFactory) -> dict:
    settings = flight_settings({"scenario.duration_s": 8.0})
    run_dir = tmp_path_factory.mktemp("nudged") / "run"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(VisionStep, "step", _nudged_step)
        result = asyncio.run(fly_once(settings, FlyRequest("pd", 7, echo=False), run_dir))
    assert result.get("error") is None, result.get("error")
    return result


def test_replay_with_the_same_step_reproduces_the_changed_flight(
    nudged_flight: dict, nudged: None, tmp_path: Path
) -> None:
    r = replay(ReplayRequest(Path(nudged_flight["files"]["tlog"]), tmp_path / "replay"))
    rep = r["replay"]
    assert rep["unmatched_inputs"] == 0 and rep["setpoints_compared"] >= 100, rep
    assert rep["setpoints_differing"] == 0 and rep["reproduces_recording"] is True, rep


def test_replay_with_the_unchanged_step_misses_by_the_change(
    nudged_flight: dict, tmp_path: Path
) -> None:
    r = replay(ReplayRequest(Path(nudged_flight["files"]["tlog"]), tmp_path / "replay"))
    rep = r["replay"]
    assert rep["unmatched_inputs"] == 0
    # every command flown under the guard's FLY was nudged; holds (vision lost) were not
    assert rep["setpoints_differing"] >= 0.9 * nudged_flight["steps"], rep
    assert rep["max_abs_setpoint_diff"] == pytest.approx(NUDGE_M_S, abs=1e-6), rep
    assert rep["reproduces_recording"] is False
