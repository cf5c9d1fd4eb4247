"""A camera's lens as data: intrinsics and distortion, read from and written to the two files
calibration tools produce.

- OpenCV FileStorage YAML (``%YAML:1.0``, ``!!opencv-matrix``), as written by OpenCV's
  calibration samples: ``image_width``, ``image_height``, ``camera_matrix``,
  ``distortion_coefficients`` (any capitalisation, e.g. ``Camera_Matrix``), the model from
  ``distortion_model`` (written by ``gcs calibrate``) or ``fisheye_model`` (the tutorial
  sample), else plumb_bob.
- ROS ``camera_info`` YAML (camera_calibration_parsers): ``image_width``, ``image_height``,
  ``camera_matrix.data`` (row-major 3x3), ``distortion_model`` and
  ``distortion_coefficients.data``.

Distortion models: ``radtan`` (OpenCV's standard model, ROS ``plumb_bob`` / ``rational_polynomial``:
k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]) and ``equidistant`` (OpenCV fisheye, ROS
``equidistant``: k1 k2 k3 k4); ``none`` for an ideal pinhole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
import yaml

DistortionModel = Literal["none", "radtan", "equidistant"]
RADTAN_LENGTHS = (4, 5, 8, 12, 14)
EXAMPLE_LENS_FILE = Path(__file__).parent / "data" / "example-barrel-lens.yaml"
"""An example 320 x 240 lens unlike the nominal pinhole (fx != fy, off-centre principal point,
barrel distortion), OpenCV YAML: to try the calibrated-lens path without a real camera."""
ROS_MODELS: dict[str, DistortionModel] = {
    "plumb_bob": "radtan",
    "rational_polynomial": "radtan",
    "radtan": "radtan",
    "equidistant": "equidistant",
    "fisheye": "equidistant",
    "none": "none",
}


class CalibrationError(ValueError):
    """A calibration file that cannot be used (the message names the file and the fault)."""


@dataclass(frozen=True, slots=True)
class LensCalibration:
    """Pinhole intrinsics [px] of a ``width_px`` x ``height_px`` image and the lens distortion."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    model: DistortionModel = "none"
    coefficients: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.width_px < 2 or self.height_px < 2:
            raise CalibrationError(f"image size {self.width_px}x{self.height_px} is too small")
        values = (self.fx_px, self.fy_px, self.cx_px, self.cy_px, *self.coefficients)
        if not all(math.isfinite(v) for v in values) or min(self.fx_px, self.fy_px) <= 0:
            raise CalibrationError(f"intrinsics must be finite with fx, fy > 0, got {values}")
        if self.model == "radtan" and len(self.coefficients) not in RADTAN_LENGTHS:
            raise CalibrationError(
                f"radtan distortion takes {RADTAN_LENGTHS} coefficients, "
                f"got {len(self.coefficients)}"
            )
        if self.model == "equidistant" and len(self.coefficients) != 4:
            raise CalibrationError(
                f"equidistant distortion takes 4 coefficients, got {len(self.coefficients)}"
            )
        if self.model == "none" and any(self.coefficients):
            raise CalibrationError("model 'none' cannot have non-zero distortion coefficients")

    @property
    def k(self) -> np.ndarray:
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )


def read_calibration(path: str | Path) -> LensCalibration:
    """The lens of an OpenCV FileStorage or ROS camera_info YAML file."""
    p = Path(path)
    if not p.is_file():
        raise CalibrationError(f"camera calibration file {str(p)!r} does not exist")
    text = p.read_text(encoding="utf-8", errors="replace")
    try:
        if text.lstrip().startswith("%YAML") or "!!opencv-matrix" in text:
            return _from_mapping(_read_filestorage(p), p)
        data = yaml.safe_load(text)
        if not isinstance(data, dict):
            raise CalibrationError("not a YAML mapping")
        return _from_mapping(data, p)
    except CalibrationError as err:
        raise CalibrationError(f"camera calibration {str(p)!r}: {err}") from None
    except (yaml.YAMLError, cv2.error, KeyError, TypeError, ValueError) as err:
        raise CalibrationError(f"camera calibration {str(p)!r} cannot be read: {err}") from None


def _read_filestorage(path: Path) -> dict[str, Any]:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise CalibrationError("OpenCV cannot open it as FileStorage")
        out: dict[str, Any] = {}
        root = fs.root()
        names = root.keys()  # a cv2.FileNode is not a Python mapping
        for key in names:
            node = root.getNode(key)
            if node.isMap() or node.isSeq():
                mat = node.mat()
                out[key] = None if mat is None else np.asarray(mat, dtype=np.float64)
            elif node.isString():
                out[key] = node.string()
            else:
                out[key] = node.real()
        return out
    finally:
        fs.release()


def _get(data: dict[str, Any], *names: str) -> Any:
    lower = {str(k).lower(): v for k, v in data.items()}
    for name in names:
        if name in lower:
            return lower[name]
    return None


def _numbers(value: Any) -> np.ndarray:
    if isinstance(value, dict):  # ROS: {rows, cols, data}
        value = value.get("data")
    if value is None:
        raise CalibrationError("a matrix is missing")
    return np.asarray(value, dtype=np.float64).ravel()


def _from_mapping(data: dict[str, Any], path: Path) -> LensCalibration:
    width, height = _get(data, "image_width"), _get(data, "image_height")
    if width is None or height is None:
        raise CalibrationError("image_width and image_height are required")
    k = _numbers(_get(data, "camera_matrix"))
    if k.size != 9:
        raise CalibrationError(f"camera_matrix must be 3x3, got {k.size} values")
    coeffs = _get(data, "distortion_coefficients")
    dist = tuple(float(c) for c in _numbers(coeffs)) if coeffs is not None else ()
    model_text = _get(data, "distortion_model")
    if model_text is None:
        fisheye = _get(data, "fisheye_model")
        model_text = "equidistant" if fisheye else "plumb_bob"
    model = ROS_MODELS.get(str(model_text).strip().lower())
    if model is None:
        raise CalibrationError(
            f"distortion_model {model_text!r} is not one of {', '.join(sorted(ROS_MODELS))}"
        )
    if model == "radtan" and not any(dist):
        model, dist = "none", ()
    return LensCalibration(
        int(width), int(height), float(k[0]), float(k[4]), float(k[2]), float(k[5]), model, dist
    )


def write_opencv_yaml(cal: LensCalibration, path: str | Path, rms_px: float | None = None) -> None:
    """Write ``cal`` as an OpenCV FileStorage YAML (readable by cv2.FileStorage and
    :func:`read_calibration`)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("image_width", cal.width_px)
        fs.write("image_height", cal.height_px)
        fs.write("camera_matrix", cal.k)
        fs.write("distortion_model", {"radtan": "plumb_bob"}.get(cal.model, cal.model))
        fs.write("distortion_coefficients", np.array(cal.coefficients or (0.0,) * 5)[None, :])
        if rms_px is not None:
            fs.write("avg_reprojection_error", float(rms_px))
    finally:
        fs.release()


def write_ros_yaml(cal: LensCalibration, path: str | Path, name: str = "camera") -> None:
    """Write ``cal`` as a ROS camera_info YAML."""
    model = {"radtan": "plumb_bob", "none": "plumb_bob"}.get(cal.model, cal.model)
    coeffs = list(cal.coefficients) or [0.0] * 5
    p = np.hstack([cal.k, np.zeros((3, 1))])
    doc = {
        "image_width": cal.width_px,
        "image_height": cal.height_px,
        "camera_name": name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": cal.k.ravel().tolist()},
        "distortion_model": model,
        "distortion_coefficients": {"rows": 1, "cols": len(coeffs), "data": coeffs},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": np.eye(3).ravel().tolist()},
        "projection_matrix": {"rows": 3, "cols": 4, "data": p.ravel().tolist()},
    }
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
