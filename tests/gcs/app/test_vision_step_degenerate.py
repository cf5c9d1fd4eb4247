"""Degenerate frames through the live vision step never raise and never command anything but
a finite, clamped setpoint (issue 25.1): blank, repeated, one feature, all features on a
line, random noise, interleaved with good frames of the SITL's renderer.

The step is the one ``gcs fly`` runs (:class:`gcs.app.vision_step.VisionStep`) with the
bebop-hover PD outer loop, the flight's SLAM and the default safety settings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.settings import load_settings
from gcs.app.flight_data import FlightLog
from gcs.app.fly import flight_slam
from gcs.app.scenario_flights import scenario_flight
from gcs.app.slam_scale import ScaleHeight
from gcs.app.vision_step import Telemetry, VisionStep
from gcs.control.outer_loop import AltimeterSample
from gcs.control.safety import GuardAction
from gcs.frames.frame import Frame
from gcs.link.api import HOLD, Attitude
from sitl.camera.renderer import Renderer

SETTINGS = load_settings(overrides={"rerun.mode": "off"})
LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
ATT = Attitude(0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))
H, W = SETTINGS.camera.height_px, SETTINGS.camera.width_px


@pytest.fixture(scope="module")
def renderer() -> Renderer:
    return Renderer(SETTINGS.camera, SETTINGS.world, seed=11)


def _blank(rng: np.random.Generator) -> np.ndarray:
    return np.full((H, W), int(rng.integers(0, 256)), np.uint8)


def _one_feature(rng: np.random.Generator) -> np.ndarray:
    img = np.full((H, W), 128, np.uint8)
    y, x = int(rng.integers(10, H - 20)), int(rng.integers(10, W - 20))
    img[y : y + 8, x : x + 8] = 255
    return img


def _features_on_a_line(rng: np.random.Generator) -> np.ndarray:
    img = np.full((H, W), 60, np.uint8)
    y = int(rng.integers(20, H - 20))
    for x in range(10, W - 10, 12):
        img[y - 2 : y + 3, x : x + 5] = 250
    return img


def _noise(rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, 256, (H, W), dtype=np.uint8)


DEGENERATE = (_blank, _one_feature, _features_on_a_line, _noise)
KINDS = st.sampled_from(("good", "repeat", *range(len(DEGENERATE))))


def _step(renderer: Renderer) -> VisionStep:
    scenario = scenario_flight("bebop-hover")
    settings = scenario.vehicle_settings(SETTINGS, "pd")
    outer = scenario.outer_loop(settings, "pd", 0)
    log = FlightLog()
    step = VisionStep(scenario.plan(settings), flight_slam(settings), outer, settings.safety, log)
    frame = Frame(0.0, 0, renderer.render([0.0, 0.0, 1.3], LEVEL))
    assert step.initialise(frame, ScaleHeight(1.3, "altitude", 0.0, None), ATT) is not None
    return step


@settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(kinds=st.lists(KINDS, min_size=5, max_size=25), seed=st.integers(0, 2**16))
def test_degenerate_frames_give_finite_clamped_commands(
    renderer: Renderer, kinds: list[object], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    step = _step(renderer)
    s = SETTINGS.safety
    last = renderer.render([0.0, 0.0, 1.3], LEVEL)
    for k, kind in enumerate(kinds, start=1):
        t = k / 15.0
        if kind == "good":
            last = renderer.render([0.01 * k, 0.0, 1.3 - 0.01 * k], LEVEL)
        elif kind != "repeat":
            assert isinstance(kind, int)
            last = DEGENERATE[kind](rng)
        telemetry = Telemetry(AltimeterSample(t, 1.3), 0.0, ATT, t)
        out = step.step(Frame(t, k, last.copy()), telemetry, t)
        step.update_map()
        cmd = out.guarded.command
        values = (cmd.vx_m_s, cmd.vy_m_s, cmd.vz_m_s, cmd.yaw_rate_rad_s or 0.0)
        assert all(math.isfinite(v) for v in values), (kind, cmd)
        assert abs(cmd.vz_m_s) <= s.max_vz_m_s + 1e-12
        assert math.hypot(cmd.vx_m_s, cmd.vy_m_s) <= s.max_vxy_m_s + 1e-9
        assert out.guarded.action in (GuardAction.FLY, GuardAction.HOLD, GuardAction.LAND)
        if out.step is None:  # no pose: the wish is zero velocity
            assert (cmd.vx_m_s, cmd.vy_m_s, cmd.vz_m_s) == (0.0, 0.0, 0.0)
    assert not step.log.step_errors, step.log.step_errors


def test_a_raising_law_holds_and_is_counted_once_per_kind(renderer: Renderer) -> None:
    """A law that raises with a new message every frame: each frame is held as vision lost
    (zero velocity), the first error is reported, the rest counted under its name."""
    step = _step(renderer)
    calls = [0]

    def failing(*_: object) -> float:
        calls[0] += 1
        raise ValueError(f"law failed on call {calls[0]}")

    step.outer.controller.update = failing  # type: ignore[method-assign]
    firsts = []
    for k in range(1, 7):
        t = k / 15.0
        telemetry = Telemetry(AltimeterSample(t, 1.3), 0.0, ATT, t)
        out = step.step(Frame(t, k, renderer.render([0.0, 0.0, 1.3], LEVEL)), telemetry, t)
        assert out.step is None and out.error is not None
        assert out.guarded.command == HOLD
        firsts.append(out.error.first)
    assert firsts == [True, False, False, False, False, False]
    key = "outer loop (detector, law, x-y hold) failed: ValueError: law failed on call 1"
    assert step.log.step_errors == {key: 6}
    assert step.log.slam_lost_frames == 0
    assert step.last_vision_s == 0.0  # the initialisation's: vision is stale for the guard
