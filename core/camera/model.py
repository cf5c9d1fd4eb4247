"""Pinhole camera with a pitched mount on the vehicle body; shared by the renderer and the SLAM.

Frames and conventions (all lengths in metres, angles in radians unless named ``_deg``):

- world: z up (height above the floor), origin = take-off point; x, y horizontal.
- body: x forward, y left, z up (FLU); ``q_body_to_world`` = [w, x, y, z] Hamilton
  quaternion rotating body vectors into the world frame.
- camera: OpenCV optical frame, x right, y down, z forward along the optical axis.
  Pixel (u, v) = (column, row); integer pixel coordinates are pixel centres, so the
  principal point of an ideal camera is ((width - 1) / 2, (height - 1) / 2).

The mount: ``pitch_deg`` is the optical axis' angle above the horizon of a level vehicle
(-90 = straight down, -83 = the thesis' Bebop 2 camera, nearly down and slightly forward; the
image top points forward), then ``yaw_deg`` turns the camera about the body z axis (positive:
the optical axis swings left) and ``roll_deg`` turns the image about the optical axis
(positive: clockwise as seen from behind the camera). ``offset_body_m`` is the camera centre
in the body frame.

Intrinsics: an ideal pinhole from ``hfov_deg`` (fx = fy, centred principal point), or a
:class:`~core.camera.calibration.LensCalibration` (fx, fy, cx, cy and the lens distortion).
Pixel coordinates come in two kinds: *image* pixels (what the lens delivers, distorted) and
*ideal* pixels (the pinhole with the same K, no distortion); ``project``/``rays_camera`` work
in ideal pixels, ``undistort_px``/``distort_px`` convert.

Extrinsics map world points to the camera: ``X_cam = R_cw @ X_world + t_cw``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.camera.calibration import CalibrationError, LensCalibration, read_calibration
from core.vehicle_settings import CameraSettings

FloatArray = NDArray[np.float64]
PINHOLE = "pinhole"
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
"""Iterations of the radtan inversion (OpenCV's default 5 leave 1e-3 px at the corners)."""


def quat_to_rotation(q_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) of a [w, x, y, z] Hamilton quaternion (normalised here)."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    norm = float(np.linalg.norm(q))
    if q.shape != (4,) or not math.isfinite(norm) or norm < 1e-9:
        raise ValueError(f"q_body_to_world must be a finite non-zero (4,) quaternion, got {q!r}")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def mount_rotation(pitch_deg: float, roll_deg: float = 0.0, yaw_deg: float = 0.0) -> FloatArray:
    """R_body_from_camera (3, 3): columns are the camera x, y, z axes in the body frame."""
    p = math.radians(pitch_deg)
    forward = [math.cos(p), 0.0, math.sin(p)]  # optical axis (camera z)
    right = [0.0, -1.0, 0.0]  # camera x = body -y
    down = [math.sin(p), 0.0, -math.cos(p)]  # camera y, completes a right-handed frame
    pitched = np.array([right, down, forward]).T
    y, r = math.radians(yaw_deg), math.radians(roll_deg)
    about_body_z = np.array(
        [[math.cos(y), -math.sin(y), 0.0], [math.sin(y), math.cos(y), 0.0], [0.0, 0.0, 1.0]]
    )
    about_optical_axis = np.array(
        [[math.cos(r), -math.sin(r), 0.0], [math.sin(r), math.cos(r), 0.0], [0.0, 0.0, 1.0]]
    )
    r_bc: FloatArray = about_body_z @ pitched @ about_optical_axis
    return r_bc


@dataclass(frozen=True, slots=True)
class Extrinsics:
    """World -> camera transform: X_cam = r_cw @ X_world + t_cw (metres)."""

    r_cw: FloatArray
    t_cw: FloatArray

    @property
    def centre_m(self) -> FloatArray:
        """Camera centre in the world frame (3,)."""
        return -self.r_cw.T @ self.t_cw

    def to_camera(self, points_world_m: ArrayLike) -> FloatArray:
        """World points (N, 3) -> camera-frame points (N, 3)."""
        p = np.asarray(points_world_m, dtype=np.float64).reshape(-1, 3)
        return p @ self.r_cw.T + self.t_cw


@dataclass(frozen=True, slots=True)
class CameraModel:
    """Pinhole camera with optional lens distortion on a mount of the vehicle body.

    width_px, height_px: image size; hfov_deg: horizontal field of view of the ideal
    pinhole used when ``lens`` is None; lens: calibrated intrinsics and distortion (its image
    size must be width_px x height_px); pitch_deg, roll_deg, yaw_deg: the mount (module
    docstring); offset_body_m: camera centre in the body frame (FLU).
    """

    width_px: int = 320
    height_px: int = 240
    hfov_deg: float = 70.0
    pitch_deg: float = -83.0
    offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lens: LensCalibration | None = None
    roll_deg: float = 0.0
    yaw_deg: float = 0.0
    k: FloatArray = field(init=False, repr=False, compare=False)
    r_bc: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.width_px < 2 or self.height_px < 2:
            raise ValueError(
                f"image size must be at least 2x2, got {self.width_px}x{self.height_px}"
            )
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must be in (0, 180), got {self.hfov_deg}")
        lens = self.lens
        if lens is None:
            f = 0.5 * self.width_px / math.tan(math.radians(self.hfov_deg) / 2.0)
            cx, cy = (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0
            k = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
        elif (lens.width_px, lens.height_px) != (self.width_px, self.height_px):
            raise CalibrationError(
                f"the calibration is for {lens.width_px}x{lens.height_px} images, "
                f"the camera delivers {self.width_px}x{self.height_px}"
            )
        else:
            k = lens.k
        object.__setattr__(self, "k", k)
        object.__setattr__(
            self, "r_bc", mount_rotation(self.pitch_deg, self.roll_deg, self.yaw_deg)
        )

    @classmethod
    def from_settings(cls, camera: CameraSettings, lens_file: str | None = None) -> CameraModel:
        """Build from the ``camera`` section of the settings; its lens from ``lens_file``
        (the SLAM's calibration of a real camera: the image size is the file's), else from
        ``camera.calibration_file`` (the size must be the section's); ``"pinhole"`` or None:
        the ideal pinhole of hfov_deg."""
        path = lens_file or camera.calibration_file
        lens = None if path in (None, PINHOLE) else read_calibration(str(path))
        own_size = lens is not None and lens_file not in (None, PINHOLE)
        return cls(
            width_px=lens.width_px if own_size and lens else camera.width_px,
            height_px=lens.height_px if own_size and lens else camera.height_px,
            hfov_deg=camera.hfov_deg,
            pitch_deg=camera.pitch_deg,
            offset_body_m=camera.offset_body_m,
            lens=lens,
            roll_deg=camera.roll_deg,
            yaw_deg=camera.yaw_deg,
        )

    def pyramid_level(self, level: int) -> CameraModel:
        """The camera of its images halved ``level`` times by ``cv2.pyrDown`` (size
        ((w + 1) // 2, (h + 1) // 2) each time; pixel centres x' = (x + 0.5) / 2 - 0.5, so the
        focal length halves and the principal point moves alike; distortion acts on normalised
        coordinates and stays). Level 0 is this camera."""
        if level < 0:
            raise ValueError(f"pyramid level must be >= 0, got {level}")
        w, h = self.width_px, self.height_px
        for _ in range(level):
            w, h = (w + 1) // 2, (h + 1) // 2
        lens = self.lens
        if lens is not None and level > 0:
            s = 0.5**level
            lens = replace(
                lens,
                width_px=w,
                height_px=h,
                fx_px=lens.fx_px * s,
                fy_px=lens.fy_px * s,
                cx_px=(lens.cx_px + 0.5) * s - 0.5,
                cy_px=(lens.cy_px + 0.5) * s - 0.5,
            )
        return replace(self, width_px=w, height_px=h, lens=lens)

    @property
    def focal_px(self) -> float:
        """Horizontal focal length in pixels (fx)."""
        return float(self.k[0, 0])

    @property
    def distorted(self) -> bool:
        """Whether image pixels differ from ideal pixels (a lens with distortion)."""
        return self.lens is not None and self.lens.model != "none"

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view implied by the focal length (ideal pinhole)."""
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / float(self.k[1, 1])))

    def check_image(self, image: np.ndarray) -> None:
        """Raise CalibrationError if ``image`` is not the size this camera describes."""
        h, w = image.shape[:2]
        if (w, h) != (self.width_px, self.height_px):
            raise CalibrationError(
                f"frames are {w}x{h} px but the camera description is "
                f"{self.width_px}x{self.height_px} px (calibrate this camera at this "
                f"resolution, or set camera.width_px/height_px)"
            )

    def undistort_px(self, uv_px: ArrayLike) -> FloatArray:
        """Image pixels (N, 2) -> ideal pixels (N, 2) of the same K."""
        uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
        if not self.distorted or len(uv) == 0:
            return uv.copy()
        assert self.lens is not None
        dist = np.asarray(self.lens.coefficients, dtype=np.float64)
        pts = uv.reshape(-1, 1, 2)
        if self.lens.model == "equidistant":
            out = cv2.fisheye.undistortPoints(pts, self.k, dist, P=self.k)
        else:
            out = cv2.undistortPoints(
                pts, self.k, dist, R=None, P=self.k, criteria=UNDISTORT_CRITERIA
            )
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def distort_px(self, uv_ideal_px: ArrayLike) -> FloatArray:
        """Ideal pixels (N, 2) -> image pixels (N, 2): the inverse of :meth:`undistort_px`."""
        uv = np.asarray(uv_ideal_px, dtype=np.float64).reshape(-1, 2)
        if not self.distorted or len(uv) == 0:
            return uv.copy()
        assert self.lens is not None
        dist = np.asarray(self.lens.coefficients, dtype=np.float64)
        rays = self.rays_camera(uv)
        if self.lens.model == "equidistant":
            out = cv2.fisheye.distortPoints(rays[:, None, :2].copy(), self.k, dist)
        else:
            out, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), self.k, dist)
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def world_to_camera(self, pos_m: ArrayLike, q_body_to_world: ArrayLike) -> Extrinsics:
        """Extrinsics of the camera for a body pose (pos_m: body origin in the world, (3,))."""
        r_wb = quat_to_rotation(q_body_to_world)
        r_wc = r_wb @ self.r_bc
        centre = np.asarray(pos_m, dtype=np.float64).reshape(3) + r_wb @ np.asarray(
            self.offset_body_m
        )
        r_cw = r_wc.T
        return Extrinsics(r_cw=r_cw, t_cw=-r_cw @ centre)

    def project_camera(self, points_cam_m: ArrayLike) -> FloatArray:
        """Camera-frame points (N, 3) with z > 0 -> ideal pixels (N, 2); z <= 0 gives nan."""
        p = np.asarray(points_cam_m, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (p[:, :2] / z[:, None]) * np.diag(self.k)[:2] + self.k[:2, 2]
        uv[z <= 0.0] = np.nan
        return uv

    def project(self, points_world_m: ArrayLike, extr: Extrinsics) -> tuple[FloatArray, FloatArray]:
        """World points (N, 3) -> (pixels (N, 2), depth along the optical axis (N,) in m).

        Points behind the camera (depth <= 0) get nan pixels.
        """
        p_cam = extr.to_camera(points_world_m)
        return self.project_camera(p_cam), p_cam[:, 2]

    def rays_camera(self, uv_px: ArrayLike) -> FloatArray:
        """Ideal pixels (N, 2) -> ray directions in the camera frame (N, 3), scaled so z = 1."""
        uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
        xy = (uv - self.k[:2, 2]) / np.diag(self.k)[:2]
        return np.column_stack([xy, np.ones(len(uv))])

    def intersect_plane(
        self, uv_px: ArrayLike, extr: Extrinsics, plane_z_m: float = 0.0
    ) -> tuple[FloatArray, FloatArray]:
        """Ray-plane intersection with the horizontal plane z = plane_z_m (thesis eq. 2.8).

        Returns (world points (N, 3), depth along the optical axis (N,)); pixels whose ray
        does not reach the plane in front of the camera get nan.
        """
        rays_cam = self.rays_camera(uv_px)
        rays_world = rays_cam @ extr.r_cw  # = (r_wc @ ray) for each row
        centre = extr.centre_m
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = (plane_z_m - centre[2]) / rays_world[:, 2]
        depth[~(depth > 0.0)] = np.nan
        return centre + depth[:, None] * rays_world, depth

    def ground_depth(self, height_m: float, uv_px: ArrayLike | None = None) -> FloatArray:
        """Synthetic depth of a flat floor seen by a level camera height_m above it (eq. 2.8).

        The thesis writes it as d = n'n / (l'n) with n = h [0, sin a, cos a] in its own
        image axes; this is the same ray-plane intersection with a = the mount angle from
        the vertical. uv_px defaults to every pixel, giving a (height, width) depth image;
        pixels above the horizon are nan.
        """
        if uv_px is None:
            u, v = np.meshgrid(np.arange(self.width_px), np.arange(self.height_px))
            uv: np.ndarray = np.column_stack([u.ravel(), v.ravel()])
            shape: tuple[int, ...] = (self.height_px, self.width_px)
        else:
            uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
            shape = (len(uv),)
        level = np.array([1.0, 0.0, 0.0, 0.0])
        body_pos = np.array([0.0, 0.0, height_m]) - np.asarray(self.offset_body_m)
        extr = self.world_to_camera(body_pos, level)
        return self.intersect_plane(uv, extr)[1].reshape(shape)
