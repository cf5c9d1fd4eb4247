"""Camera calibration as data: `gcs calibrate` on views the renderer makes of a chessboard or a
ChArUco board lying on the floor, the calibration YAML formats, rendering through a distorted
lens, and the SLAM with and without the lens's calibration."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from core.camera.calibration import (
    EXAMPLE_LENS_FILE,
    CalibrationError,
    LensCalibration,
    read_calibration,
    write_opencv_yaml,
    write_ros_yaml,
)
from core.camera.model import CameraModel
from core.settings import SlamSettings
from core.vehicle_settings import CameraSettings, WorldSettings
from gcs.calibrate.boards import Board, BoardSpecError, Charuco, Chessboard, parse_board
from gcs.slam.slam import MetricMonoSlam
from lab.cli import app
from lab.slam.flights import hover_descent_hold, imu_attitude, render_flight
from lab.slam.track_flight import track_flight
from sitl.camera.renderer import Renderer
from sitl.state import euler_to_quat

PX_PER_M = 1000.0
FLOOR_M = 1.6
NOMINAL = CameraModel()  # 320 x 240, hfov 70 deg
LENS = read_calibration(EXAMPLE_LENS_FILE)  # fx != fy, off-centre, barrel


@pytest.fixture(scope="module")
def lens_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("lens") / "lens.yaml"
    write_opencv_yaml(LENS, path)
    return path


def board_world(board: Board, folder: Path) -> tuple[WorldSettings, np.ndarray]:
    """The board printed on a white floor (as the renderer's floor texture), and its corners
    [m]. The texture image is stored flipped: the renderer maps image rows to world +y, which
    mirrors it as seen from above."""
    img = board.image(round(board.square_m * PX_PER_M), 0)
    side = round(FLOOR_M * PX_PER_M)
    canvas = np.full((side, side), 255, np.uint8)
    h, w = img.shape
    y0, x0 = (side - h) // 2, (side - w) // 2
    canvas[y0 : y0 + h, x0 : x0 + w] = img
    (folder / "world").mkdir(parents=True, exist_ok=True)
    path = folder / "world" / "floor.png"
    cv2.imwrite(str(path), canvas)
    hw, hh = w / 2 / PX_PER_M, h / 2 / PX_PER_M
    corners = np.array([[-hw, -hh, 0], [hw, -hh, 0], [hw, hh, 0], [-hw, hh, 0]])
    world = WorldSettings(
        floor_texture=str(path), texture_size_m=FLOOR_M, texture_px_per_m=PX_PER_M
    )
    return world, corners


def render_views(
    board: Board, folder: Path, lens_file: Path | None, n: int = 30, noise_std: float = 1.0
) -> tuple[list[Path], Renderer, list[tuple[np.ndarray, np.ndarray]]]:
    """n seeded views with the whole board in the image (tilted up to 26 deg), as PNG files,
    the renderer and the body poses."""
    world, corners = board_world(board, folder)
    renderer = Renderer(
        CameraSettings(noise_std=noise_std, calibration_file=str(lens_file) if lens_file else None),
        world,
        3,
    )
    poses = []
    cam = renderer.lens_camera
    rng = np.random.default_rng(0)
    paths: list[Path] = []
    while len(paths) < n:
        pos = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.35, 0.7)])
        q = euler_to_quat(*rng.uniform(-0.45, 0.45, 2), rng.uniform(-np.pi, np.pi))
        uv, depth = cam.project(corners, cam.world_to_camera(pos, q))
        uv = cam.distort_px(uv)
        if np.all(depth > 0) and np.all(uv > 6) and np.all(uv < [320 - 7, 240 - 7]):
            path = folder / f"view{len(paths):02d}.png"
            cv2.imwrite(str(path), renderer.render(pos, q))
            paths.append(path)
            poses.append((pos, q))
    return paths, renderer, poses


def run_calibrate(args: list[str]) -> str:
    result = CliRunner().invoke(app, ["calibrate", *args])
    assert result.exit_code == 0, result.output
    return result.output


def assert_within_1_percent(found: LensCalibration, true_k: np.ndarray) -> None:
    got = np.array([found.fx_px, found.fy_px, found.cx_px, found.cy_px])
    want = np.array([true_k[0, 0], true_k[1, 1], true_k[0, 2], true_k[1, 2]])
    assert np.all(np.abs(got / want - 1.0) < 0.01), (got, want)


def test_calibrate_recovers_a_distorted_lens_from_chessboard_views(
    tmp_path: Path, lens_file: Path
) -> None:
    _, renderer, _ = render_views(Chessboard(9, 6, 0.04), tmp_path, lens_file)
    out = tmp_path / "camera.yaml"
    text = run_calibrate([str(tmp_path), "--board", "chessboard:9x6:0.04", "--out", str(out)])
    assert "RMS reprojection" in text
    found = read_calibration(out)
    assert found.model == "radtan" and (found.width_px, found.height_px) == (320, 240)
    assert_within_1_percent(found, renderer.lens_camera.k)
    assert found.coefficients[0] == pytest.approx(LENS.coefficients[0], abs=0.03)


def test_calibrate_from_charuco_views_and_a_video(tmp_path: Path) -> None:
    paths, renderer, _ = render_views(Charuco(6, 4, 0.08, 0.06), tmp_path, None)
    video = tmp_path / "views.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 5.0, (320, 240))
    for p in paths:
        writer.write(cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2BGRA)[:, :, :3])
    writer.release()
    out = tmp_path / "camera_info.yaml"
    spec = "charuco:6x4:0.08:0.06:DICT_4X4_50"
    run_calibrate([str(video), "--board", spec, "--every", "1", "--ros", "--out", str(out)])
    found = read_calibration(out)
    assert_within_1_percent(found, renderer.lens_camera.k)
    assert abs(found.coefficients[0]) < 0.05  # an undistorted lens


def test_rendered_corners_land_where_the_lens_model_puts_them(
    tmp_path: Path, lens_file: Path
) -> None:
    board = Chessboard(9, 6, 0.04)
    paths, renderer, poses = render_views(board, tmp_path, lens_file, n=1, noise_std=0.0)
    cam = renderer.lens_camera
    pos, q = poses[0]
    view = board.detect(cv2.imread(str(paths[0]), cv2.IMREAD_GRAYSCALE))
    assert view is not None
    # the inner corners in the world (the texture's centre is the world origin); compared as
    # sets, since the detector numbers them from either end
    i, j = np.meshgrid(np.arange(9) - 4.0, np.arange(6) - 2.5)
    world_m = np.column_stack([i.ravel() * 0.04, j.ravel() * 0.04, np.zeros(i.size)])
    uv, _ = cam.project(world_m, cam.world_to_camera(pos, q))
    predicted = cam.distort_px(uv)
    err = np.linalg.norm(view.image_px[:, None, :] - predicted[None], axis=2).min(axis=1)
    assert np.median(err) < 0.5 and err.max() < 1.5, err
    ideal_err = np.linalg.norm(view.image_px[:, None, :] - uv[None], axis=2).min(axis=1)
    assert ideal_err.max() > 3.0  # the lens really bends the image
    assert np.allclose(cam.undistort_px(predicted), uv, atol=1e-3)


def test_calibration_files_round_trip_and_bad_files_say_why(tmp_path: Path) -> None:
    fisheye = LensCalibration(
        640, 480, 300.0, 301.0, 320.5, 240.5, "equidistant", (0.1, -0.02, 0.003, -0.001)
    )
    for writer, name in ((write_opencv_yaml, "cv.yaml"), (write_ros_yaml, "ros.yaml")):
        for lens in (LENS, fisheye):
            writer(lens, tmp_path / name)
            assert read_calibration(tmp_path / name) == pytest.approx(lens) or (
                read_calibration(tmp_path / name).coefficients == pytest.approx(lens.coefficients)
            )
    sample = tmp_path / "sample.yaml"  # OpenCV's tutorial sample spelling
    fs = cv2.FileStorage(str(sample), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.write("Camera_Matrix", fisheye.k)
    fs.write("Distortion_Coefficients", np.array(fisheye.coefficients)[:, None])
    fs.write("fisheye_model", 1)
    fs.release()
    got = read_calibration(sample)
    assert got.model == "equidistant" and got.coefficients == pytest.approx(fisheye.coefficients)
    bad = tmp_path / "bad.yaml"
    bad.write_text("image_width: 320\nimage_height: 240\ncamera_matrix: [1, 2, 3]\n")
    with pytest.raises(CalibrationError, match=r"bad\.yaml.*3x3"):
        read_calibration(bad)
    with pytest.raises(CalibrationError, match="does not exist"):
        read_calibration(tmp_path / "missing.yaml")
    with pytest.raises(BoardSpecError, match="chessboard:COLSxROWS"):
        parse_board("chess:9x6")


def test_a_description_of_another_size_is_refused(tmp_path: Path, lens_file: Path) -> None:
    big = CameraSettings(width_px=640, height_px=480, calibration_file=str(lens_file))
    with pytest.raises(CalibrationError, match="640x480"):  # the simulator's lens must fit
        CameraModel.from_settings(big)
    slam_camera = CameraModel.from_settings(big, str(lens_file))  # the SLAM's: the file's size
    assert (slam_camera.width_px, slam_camera.height_px) == (320, 240)
    slam = MetricMonoSlam(
        CameraModel.from_settings(CameraSettings(), str(lens_file)), SlamSettings()
    )
    with pytest.raises(CalibrationError, match="frames are 640x480 px"):
        slam.initialise(np.zeros((480, 640), np.uint8), 0.0, 1.0, np.array([1.0, 0, 0, 0]))


@pytest.mark.e2e
@pytest.mark.slow
def test_slam_altitude_with_a_distorted_lens_needs_its_calibration(lens_file: Path) -> None:
    """Same flight, same seed: rendered through the ideal pinhole (reference), through the
    distorted lens with SLAM given its calibration, and with SLAM assuming the nominal pinhole."""
    flight = hover_descent_hold(np.random.default_rng(4), duration_s=14.0)

    def z_rmse(render_lens: Path | None, slam_camera: str | None) -> float:
        camera_settings = CameraSettings(calibration_file=str(render_lens) if render_lens else None)
        frames = list(render_flight(flight, camera_settings, 4, 70))
        camera = CameraModel.from_settings(camera_settings, slam_camera)
        hints = imu_attitude(flight, np.random.default_rng(5))
        run = track_flight(MetricMonoSlam(camera, SlamSettings()), flight, frames, hints)
        assert run.ok.mean() > 0.95
        ref_z = flight.pos_m[:, 2]
        return float(np.sqrt(np.mean((run.pos_m[:, 2] - ref_z) ** 2)))

    reference = z_rmse(None, None)
    calibrated = z_rmse(lens_file, None)
    nominal = z_rmse(lens_file, "pinhole")
    assert abs(calibrated - reference) < 0.01, (calibrated, reference)
    assert nominal > reference + 0.01, (nominal, reference)


def test_calibrate_a_fisheye_lens(tmp_path: Path) -> None:
    fisheye = LensCalibration(
        320, 240, 200.0, 201.0, 161.0, 118.0, "equidistant", (0.05, -0.02, 0.005, -0.001)
    )
    lens_file = tmp_path / "fisheye.yaml"
    write_ros_yaml(fisheye, lens_file)
    _, renderer, _ = render_views(Chessboard(9, 6, 0.04), tmp_path / "views", lens_file)
    out = tmp_path / "found.yaml"
    args = [str(tmp_path / "views"), "--board", "chessboard:9x6:0.04", "--model", "equidistant"]
    run_calibrate([*args, "--out", str(out)])
    found = read_calibration(out)
    assert found.model == "equidistant" and len(found.coefficients) == 4
    assert_within_1_percent(found, renderer.lens_camera.k)
