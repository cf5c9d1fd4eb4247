"""Pinhole camera with a pitched mount on the vehicle body; shared by the renderer and the SLAM.

Frames and conventions (all lengths in metres, angles in radians unless named ``_deg``):

- world: z up (height above the floor), origin = take-off point; x, y horizontal.
- body: x forward, y left, z up (FLU); ``q_body_to_world`` = [w, x, y, z] Hamilton
  quaternion rotating body vectors into the world frame.
- camera: OpenCV optical frame, x right, y down, z forward along the optical axis.
  Pixel (u, v) = (column, row); integer pixel coordinates are pixel centres, so the
  principal point of an ideal camera is ((width - 1) / 2, (height - 1) / 2).

The mount is a pure pitch about the body y axis: ``pitch_deg`` is the optical axis'
angle above the horizon of a level vehicle (-90 = straight down, -83 = the thesis'
Bebop 2 camera, nearly down and slightly forward; the image top points forward).
``offset_body_m`` is the camera centre in the body frame.

Extrinsics map world points to the camera: ``X_cam = R_cw @ X_world + t_cw``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.vehicle_settings import CameraSettings

FloatArray = NDArray[np.float64]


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


def mount_rotation(pitch_deg: float) -> FloatArray:
    """R_body_from_camera (3, 3): columns are the camera x, y, z axes in the body frame."""
    p = math.radians(pitch_deg)
    forward = [math.cos(p), 0.0, math.sin(p)]  # optical axis (camera z)
    right = [0.0, -1.0, 0.0]  # camera x = body -y
    down = [math.sin(p), 0.0, -math.cos(p)]  # camera y, completes a right-handed frame
    return np.array([right, down, forward]).T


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
    """Ideal pinhole camera (square pixels, no distortion) on a pitched mount.

    width_px, height_px: image size; hfov_deg: horizontal field of view;
    pitch_deg: mount pitch above the horizon (negative = down);
    offset_body_m: camera centre in the body frame (FLU).
    """

    width_px: int = 320
    height_px: int = 240
    hfov_deg: float = 70.0
    pitch_deg: float = -83.0
    offset_body_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    k: FloatArray = field(init=False, repr=False, compare=False)
    r_bc: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.width_px < 2 or self.height_px < 2:
            raise ValueError(
                f"image size must be at least 2x2, got {self.width_px}x{self.height_px}"
            )
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"hfov_deg must be in (0, 180), got {self.hfov_deg}")
        f = 0.5 * self.width_px / math.tan(math.radians(self.hfov_deg) / 2.0)
        cx, cy = (self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0
        object.__setattr__(self, "k", np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]]))
        object.__setattr__(self, "r_bc", mount_rotation(self.pitch_deg))

    @classmethod
    def from_settings(cls, camera: CameraSettings) -> CameraModel:
        """Build from the ``camera`` section of the settings."""
        return cls(
            width_px=camera.width_px,
            height_px=camera.height_px,
            hfov_deg=camera.hfov_deg,
            pitch_deg=camera.pitch_deg,
            offset_body_m=camera.offset_body_m,
        )

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (fx = fy)."""
        return float(self.k[0, 0])

    @property
    def vfov_deg(self) -> float:
        """Vertical field of view implied by the focal length."""
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / self.focal_px))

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
        """Camera-frame points (N, 3) with z > 0 -> pixels (N, 2). Points with z <= 0 give nan."""
        p = np.asarray(points_cam_m, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (p[:, :2] / z[:, None]) * self.focal_px + self.k[:2, 2]
        uv[z <= 0.0] = np.nan
        return uv

    def project(self, points_world_m: ArrayLike, extr: Extrinsics) -> tuple[FloatArray, FloatArray]:
        """World points (N, 3) -> (pixels (N, 2), depth along the optical axis (N,) in m).

        Points behind the camera (depth <= 0) get nan pixels.
        """
        p_cam = extr.to_camera(points_world_m)
        return self.project_camera(p_cam), p_cam[:, 2]

    def rays_camera(self, uv_px: ArrayLike) -> FloatArray:
        """Pixels (N, 2) -> ray directions in the camera frame (N, 3), scaled so z = 1."""
        uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
        xy = (uv - self.k[:2, 2]) / self.focal_px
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
