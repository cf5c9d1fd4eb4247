"""The rerun recording: written by the real recorder, reopened with rerun's own reader."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from rerun.chunk import RrdReader

from core.camera.model import CameraModel
from core.settings import RerunSettings, load_settings
from gcs.app.scenario_flights import TablePass
from gcs.frames.frame import Frame
from gcs.slam.map import SlamMap
from gcs.viz.layout import IMAGE, SIGNALS
from gcs.viz.rerun_view import MAP_PERIOD_S, FlightView
from gcs.viz.rrd_contents import entity_archetypes
from gcs.viz.scene import Scene
from gcs.viz.trail import Trail

RATE_HZ = 15.0


def jpeg_frame(t_s: float, seq: int, rng: np.random.Generator) -> Frame:
    image = rng.integers(0, 255, (24, 32), dtype=np.uint8)
    ok, buf = cv2.imencode(".jpg", image)
    assert ok
    return Frame(t_s, seq, image, buf.tobytes())


def a_map(n_keyframes: int, n_points: int) -> SlamMap:
    m = SlamMap()
    m.points_m = np.random.default_rng(n_keyframes).uniform(-1, 1, (n_points, 3))
    m.alive = np.ones(n_points, bool)
    m.alive[0] = False  # a culled point is not drawn
    m.keyframes = [None] * n_keyframes  # type: ignore[list-item]
    m.keyframes_added = n_keyframes
    return m


def column_rows(path: Path, entity: str, component: str) -> list:
    """Every temporal value of ``entity``'s ``component`` (e.g. "EncodedImage:blob")."""
    values: list = []
    for chunk in RrdReader(path).stream().collect().stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component in batch.schema.names:
            values += batch.column(component).to_pylist()
    return values


def table_scene() -> Scene:
    settings = TablePass("6.3").vehicle_settings(load_settings(), "ftc-residual")
    return Scene.from_settings(settings, CameraModel.from_settings(settings.camera))


def test_recording_holds_each_entity_with_its_archetype(tmp_path: Path) -> None:
    path = tmp_path / "flight.rrd"
    view = FlightView(RerunSettings(mode="file"), path, "test-run", table_scene())
    rng = np.random.default_rng(0)
    for k in range(20):
        t = k / RATE_HZ
        view.camera(jpeg_frame(t, k, rng), rng.uniform(0, 30, (5, 2)), np.array([1, 0, 1, 1, 0]))
        pos = np.array([0.02 * k, 0.0, 1.0])
        view.poses(t, pos, np.array([1.0, 0.0, 0.0, 0.0]), pos + 0.01)
        view.slam_map(t, a_map(1 + k // 10, 40))
        view.signals(t, {"z_ref": 0.48, "y_r": 1.0, "y_v": 0.99, "J": 0.1, "vz_cmd": -0.1})
    view.event(1.0, "fault detected", "WARN")
    view.close()

    found = entity_archetypes(path)
    expected = {
        "/world": {"ViewCoordinates"},
        "/world/floor": {"Mesh3D"},
        "/world/boxes": {"Boxes3D"},
        "/world/vehicle": {"Transform3D"},
        "/world/vehicle/camera": {"Transform3D"},
        f"/{IMAGE}": {"Pinhole", "EncodedImage"},
        f"/{IMAGE}/tracked": {"Points2D"},
        f"/{IMAGE}/untracked": {"Points2D"},
        "/world/map": {"Points3D"},
        "/world/slam/path/0000": {"LineStrips3D"},
        "/world/truth/path/0000": {"LineStrips3D"},
        "/world/truth/position": {"Points3D"},
        "/signals/height/z_vision": {"Scalars", "SeriesLines"},
        "/signals/command/vz_cmd": {"Scalars", "SeriesLines"},
        "/signals/detector/J": {"Scalars", "SeriesLines"},
        "/events": {"TextLog"},
    }
    for entity, archetypes in expected.items():
        assert archetypes <= found.get(entity, set()), (entity, found.get(entity))
    assert not any("Image" in a and a != "EncodedImage" for a in set().union(*found.values()))

    blobs = column_rows(path, f"/{IMAGE}", "EncodedImage:blob")
    assert len(blobs) == 20 and all(bytes(b[0][:2]) == b"\xff\xd8" for b in blobs)  # JPEG
    media = column_rows(path, f"/{IMAGE}", "EncodedImage:media_type")
    assert {m[0] for m in media} == {"image/jpeg"}
    maps = column_rows(path, "/world/map", "Points3D:positions")
    assert len(maps) == 1 and len(maps[0]) == 39  # one keyframe change, culled point left out


def test_plots_are_split_by_unit() -> None:
    plots = {key: series.plot for key, series in SIGNALS.items()}
    assert {plots[k] for k in ("z_ref", "y_r", "y_v", "truth_z")} == {"height"}
    assert {plots[k] for k in ("J", "fault")} == {"detector"}
    assert plots["vz_cmd"] == "command" and plots["delta_hat"] == "fault"


def test_map_is_logged_at_new_keyframes_at_most_every_period(tmp_path: Path) -> None:
    path = tmp_path / "map.rrd"
    view = FlightView(RerunSettings(mode="file"), path, "map")
    view.slam_map(0.0, a_map(1, 10))  # first keyframe: logged
    view.slam_map(0.5, a_map(1, 10))  # same keyframes: not
    view.slam_map(1.0, a_map(2, 10))  # new keyframe, too soon: not
    view.slam_map(MAP_PERIOD_S + 0.1, a_map(2, 12))  # due: logged
    view.close()
    assert [len(p) for p in column_rows(path, "/world/map", "Points3D:positions")] == [9, 11]


def test_a_decoded_video_frame_is_recorded_as_jpeg(tmp_path: Path) -> None:
    path = tmp_path / "video.rrd"
    view = FlightView(RerunSettings(mode="file"), path, "video")
    view.camera(Frame(0.0, 0, np.full((24, 32, 3), 128, np.uint8)))  # no JPEG: a video source
    view.close()
    blob = column_rows(path, f"/{IMAGE}", "EncodedImage:blob")[0][0]
    assert cv2.imdecode(np.frombuffer(bytes(blob), np.uint8), cv2.IMREAD_COLOR).shape == (24, 32, 3)


def test_unknown_signal_is_an_error(tmp_path: Path) -> None:
    view = FlightView(RerunSettings(mode="file"), tmp_path / "x.rrd", "x")
    with pytest.raises(ValueError, match="unknown signal 'height'"):
        view.signals(0.0, {"height": 1.0})
    view.close()


def test_trail_segments_are_bounded_joined_and_rate_limited() -> None:
    trail = Trail(segment_s=10.0, period_s=0.5, min_step_m=0.003)
    logs: list[tuple[int, np.ndarray]] = []
    t = np.arange(0.0, 30.0, 1.0 / RATE_HZ)
    for ti in t:
        logs += trail.add(float(ti), np.array([0.01 * ti, 0.0, 1.0]))  # 1 cm/s
    logs += trail.flush()
    segments = sorted({i for i, _ in logs})
    assert segments == [0, 1, 2]
    assert len(logs) <= 30.0 / 0.5 + 2 * len(segments)  # the period bounds the logging rate
    last = {i: pts for i, pts in logs}
    assert max(len(p) for p in last.values()) <= 10.0 * RATE_HZ + 1  # memory per segment
    for i in segments[1:]:
        np.testing.assert_array_equal(last[i][0], last[i - 1][-1])  # joined
    end = [0.01 * t[-1], 0.0, 1.0]
    np.testing.assert_allclose(last[2][-1], end, atol=0.003)  # flushed, up to min_step_m


def test_a_hover_adds_no_points() -> None:
    trail = Trail()
    logs = [trail.add(k / RATE_HZ, np.array([0.0, 0.0, 1.0 + 1e-4 * (k % 2)])) for k in range(60)]
    assert not any(logs) and not trail.flush()


def test_scene_takes_the_scenarios_table_and_the_slam_camera() -> None:
    scene = table_scene()
    assert len(scene.box_mins_m) == 1 and scene.box_sizes_m[0, 2] > 0.5
    box_max = scene.box_mins_m[0, :2] + scene.box_sizes_m[0, :2]
    corners = scene.floor_corners_m()
    assert np.all(corners[:, :2].min(axis=0) < [0.0, 0.0]) and np.all(corners[:, 2] == 0.0)
    assert np.all(corners[:, :2].max(axis=0) > box_max)  # the floor is under the table
    assert scene.rig is not None and scene.rig.k_px[0, 0] > 0


def test_off_mode_writes_nothing(tmp_path: Path) -> None:
    view = FlightView(RerunSettings(mode="off"), tmp_path / "x.rrd", "off")
    view.signals(0.0, {"y_r": 1.0})
    view.close()
    assert not (tmp_path / "x.rrd").exists()


def test_camera_every_n_keeps_every_nth_frame_and_every_signal(tmp_path: Path) -> None:
    path = tmp_path / "thin.rrd"
    view = FlightView(RerunSettings(mode="file", camera_every_n=3), path, "thin")
    rng = np.random.default_rng(1)
    for k in range(10):
        view.camera(jpeg_frame(k / RATE_HZ, k, rng), rng.uniform(0, 30, (4, 2)))
        view.signals(k / RATE_HZ, {"y_r": 1.0})
    view.close()
    assert len(column_rows(path, f"/{IMAGE}", "EncodedImage:blob")) == 4  # frames 0, 3, 6, 9
    assert len(column_rows(path, f"/{IMAGE}/untracked", "Points2D:positions")) == 4
    assert len(column_rows(path, "/signals/height/y_r", "Scalars:scalars")) == 10
