"""rerun really writes a recording that we reopen."""

from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader

from core.settings import RerunSettings
from gcs.viz.rerun_view import FlightView


def test_recording_is_written_and_reopened(tmp_path: Path) -> None:
    path = tmp_path / "flight.rrd"
    view = FlightView(RerunSettings(mode="file"), path, "test-run")
    rng = np.random.default_rng(0)
    for k in range(10):
        t = 0.1 * k
        view.camera(
            t,
            rng.integers(0, 255, (24, 32), dtype=np.uint8),
            rng.uniform(0, 30, (5, 2)),
            np.array([1, 0, 1, 1, 0]),
        )
        view.poses(t, np.array([0.0, 0.0, 1.0 - 0.01 * k]), np.array([0.0, 0.0, 1.0 - 0.011 * k]))
        view.signals(
            t, {"y_r": 1.0 - 0.01 * k, "J": 0.1, "fault": 0.0, "nan_is_skipped": float("nan")}
        )
    view.map_points(1.0, rng.uniform(-1, 1, (50, 3)))
    view.event(1.0, "fault detected", "WARN")
    view.close()

    summary = RrdReader(path).stream().collect().summary()
    assert "/camera/image rows=10" in summary
    assert "/signals/y_r rows=10" in summary
    assert "/world/slam rows=10" in summary and "/world/truth rows=10" in summary
    assert "/world/map rows=1" in summary
    assert "nan_is_skipped" not in summary


def test_off_mode_writes_nothing(tmp_path: Path) -> None:
    view = FlightView(RerunSettings(mode="off"), tmp_path / "x.rrd", "off")
    view.signals(0.0, {"y_r": 1.0})
    view.close()
    assert not (tmp_path / "x.rrd").exists()
