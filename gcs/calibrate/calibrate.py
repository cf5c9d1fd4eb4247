"""Camera calibration with OpenCV: detect the board in every image (or every ``every``-th
frame of a video), then cv2.calibrateCamera (radtan: k1 k2 p1 p2 k3) or cv2.fisheye.calibrate
(equidistant: k1..k4). The result is a :class:`LensCalibration` with its RMS reprojection
error [px]."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from core.camera.calibration import DistortionModel, LensCalibration
from gcs.calibrate.boards import Board, View

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}
MIN_VIEWS = 5
NO_DISTORTION_FLAGS = (
    cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
)


class CalibrationFailed(RuntimeError):
    """Too few usable views, or OpenCV could not solve (the message says which)."""


@dataclass(frozen=True, slots=True)
class CalibrationResult:
    lens: LensCalibration
    rms_px: float
    views: int
    images: int


def gray_images(sources: Sequence[Path], every: int = 1) -> Iterator[np.ndarray]:
    """Grayscale images of image files, directories of them, and videos (every ``every``-th
    frame)."""
    for src in sources:
        if src.is_dir():
            yield from gray_images(
                sorted(p for p in src.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            )
        elif src.suffix.lower() in IMAGE_SUFFIXES:
            img = cv2.imread(str(src), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise CalibrationFailed(f"cannot read image {str(src)!r}")
            yield img
        else:
            cap = cv2.VideoCapture(str(src))
            if not cap.isOpened():
                raise CalibrationFailed(f"{str(src)!r} is neither an image nor a readable video")
            try:
                k = 0
                while True:
                    ok, frame = cap.read()
                    if not ok:
                        break
                    if k % every == 0:
                        yield frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
                    k += 1
            finally:
                cap.release()


def calibrate(
    images: Sequence[np.ndarray] | Iterator[np.ndarray], board: Board, model: DistortionModel
) -> CalibrationResult:
    """Calibrate from grayscale images of ``board``; all images must have one size."""
    views: list[View] = []
    size: tuple[int, int] | None = None
    n = 0
    for img in images:
        n += 1
        shape = (img.shape[1], img.shape[0])
        if size is None:
            size = shape
        elif shape != size:
            raise CalibrationFailed(f"images of different sizes: {size} and {shape}")
        view = board.detect(img)
        if view is not None:
            views.append(view)
    if size is None or len(views) < MIN_VIEWS:
        raise CalibrationFailed(
            f"the board was found in {len(views)} of {n} images; at least {MIN_VIEWS} are needed"
        )
    obj = [v.object_m for v in views]
    img_pts = [v.image_px for v in views]
    try:
        if model == "equidistant":
            k, d = np.eye(3), np.zeros(4)
            flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
            rms, k, d, _, _ = cv2.fisheye.calibrate(
                [o[:, None, :].astype(np.float64) for o in obj],
                [p[:, None, :].astype(np.float64) for p in img_pts],
                size,
                k,
                d,
                flags=flags,
            )
            coeffs = tuple(float(c) for c in d.ravel())
        else:
            flags = NO_DISTORTION_FLAGS if model == "none" else 0
            rms, k, d, _, _ = cv2.calibrateCamera(obj, img_pts, size, None, None, flags=flags)
            coeffs = tuple(float(c) for c in d.ravel()[:5])
    except cv2.error as err:
        raise CalibrationFailed(f"OpenCV could not calibrate: {err}") from None
    if model == "none":
        coeffs = ()
    lens = LensCalibration(
        size[0],
        size[1],
        float(k[0, 0]),
        float(k[1, 1]),
        float(k[0, 2]),
        float(k[1, 2]),
        model if model != "none" else "none",
        coeffs,
    )
    return CalibrationResult(lens, float(rms), len(views), n)
