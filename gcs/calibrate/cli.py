"""``gcs calibrate IMAGES_OR_VIDEO... --board SPEC --out camera.yaml``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from core.camera.calibration import write_opencv_yaml, write_ros_yaml
from gcs.calibrate.boards import FORMS, BoardSpecError, parse_board
from gcs.calibrate.calibrate import CalibrationFailed, calibrate, gray_images
from gcs.cli_console import make_console

console = make_console()


def calibrate_command(
    sources: Annotated[list[Path], typer.Argument(help="images, folders of images, or videos")],
    board: Annotated[str, typer.Option(help=FORMS)] = "chessboard:9x6:0.025",
    model: Annotated[str, typer.Option(help="radtan (plumb_bob) | equidistant | none")] = "radtan",
    out: Annotated[Path, typer.Option(help="the calibration YAML to write")] = Path("camera.yaml"),
    ros: Annotated[bool, typer.Option(help="write ROS camera_info instead of OpenCV")] = False,
    every: Annotated[int, typer.Option(min=1, help="use every N-th video frame")] = 10,
) -> None:
    """Calibrate the camera's lens (cv2.calibrateCamera / cv2.fisheye.calibrate) from views
    of a chessboard or ChArUco board, and write the YAML that camera.calibration_file /
    slam.camera_file take."""
    if model not in ("radtan", "equidistant", "none"):
        raise typer.BadParameter(f"--model must be radtan, equidistant or none, got {model!r}")
    missing = [str(s) for s in sources if not s.exists()]
    if missing:
        raise typer.BadParameter(f"not found: {', '.join(missing)}")
    try:
        result = calibrate(gray_images(sources, every), parse_board(board), model)  # type: ignore[arg-type]
    except (BoardSpecError, CalibrationFailed) as err:
        console.print(f"[red]{err}[/red]", highlight=False)
        raise typer.Exit(1) from None
    lens = result.lens
    if ros:
        write_ros_yaml(lens, out)
    else:
        write_opencv_yaml(lens, out, result.rms_px)
    console.print(
        f"board in {result.views} of {result.images} images, RMS reprojection "
        f"{result.rms_px:.3f} px; {lens.width_px}x{lens.height_px}: fx {lens.fx_px:.2f} "
        f"fy {lens.fy_px:.2f} cx {lens.cx_px:.2f} cy {lens.cy_px:.2f}, {lens.model} "
        f"{[round(c, 5) for c in lens.coefficients]} -> {out}"
    )


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_command)
