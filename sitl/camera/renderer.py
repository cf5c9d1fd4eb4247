"""Render the camera image of the world from a true vehicle pose with plane homographies.

The world is the textured floor z = 0 and optional axis-aligned boxes (tables). Every
surface is a textured plane; a plane point (a, b) maps to a pixel by the homography
``K [R e_a, R e_b, R o + t]`` (o: plane origin, e_a, e_b: its unit axes in the world).
The floor is one ``cv2.warpPerspective`` over the whole image; each visible box face is a
second warp restricted to its bounding rectangle and pasted through its polygon mask, far
boxes first. A box stands on the floor and the camera is above the floor, so a box always
occludes the floor and never the reverse; the front faces of one convex box never overlap.
Beyond its texture the floor repeats mirrored; pixels whose ray misses the floor (above the
horizon) get ``SKY_GRAY``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtri

from core.camera.calibration import LensCalibration
from core.camera.model import CameraModel, Extrinsics
from core.vehicle_settings import BoxSettings, CameraSettings, WorldSettings
from sitl.camera.texture import Image, PlaneTexture, make_texture

FloatArray = NDArray[np.float64]

SKY_GRAY = 90
SIDE_SHADE = 0.7  # box side faces are darker than the top
MIN_CAMERA_HEIGHT_M = 0.01  # the camera is never rendered closer to the floor than this
NEAR_PLANE_M = 0.005
MAX_BLUR_PX = 25
MAX_CANVAS_SCALE = 3.0  # largest pinhole canvas for a distorted lens, in image sizes


@dataclass(frozen=True, slots=True)
class Face:
    """A textured rectangle o + a e_a + b e_b, 0 <= a <= size_a, 0 <= b <= size_b (m).

    normal: outward unit normal; the face is visible from points on its positive side.
    """

    texture: PlaneTexture
    origin_m: FloatArray
    axis_a: FloatArray
    axis_b: FloatArray
    normal: FloatArray
    size_m: tuple[float, float]

    def corners_m(self) -> FloatArray:
        """The 4 world corners (4, 3) in order around the rectangle."""
        sa, sb = self.size_m
        o, ea, eb = self.origin_m, self.axis_a, self.axis_b
        return np.array([o, o + sa * ea, o + sa * ea + sb * eb, o + sb * eb])

    def faces_point(self, point_m: FloatArray) -> bool:
        """True if point_m lies on the outward side of the face (so the face is visible)."""
        return float((point_m - self.origin_m) @ self.normal) > 1e-9

    def plane_homography(self, cam: CameraModel, extr: Extrinsics) -> FloatArray:
        """3x3 map from plane (a, b, 1) to pixel (u, v, 1), up to scale."""
        cols = [extr.r_cw @ self.axis_a, extr.r_cw @ self.axis_b, extr.to_camera(self.origin_m)[0]]
        return cam.k @ np.column_stack(cols)


def box_faces(
    box: BoxSettings, px_per_m: float, rng: np.random.Generator, color: bool
) -> list[Face]:
    """Top and four side faces of a box, each with its own seeded texture (sides shaded)."""
    x0, x1, y0, y1, h = box.x_min_m, box.x_max_m, box.y_min_m, box.y_max_m, box.height_m
    ex, ey, ez = np.eye(3)
    specs = [  # origin, axis_a, axis_b, outward normal, size
        ((x0, y0, h), ex, ey, ez, (x1 - x0, y1 - y0)),
        ((x1, y0, 0.0), ey, ez, ex, (y1 - y0, h)),
        ((x0, y0, 0.0), ey, ez, -ex, (y1 - y0, h)),
        ((x0, y1, 0.0), ex, ez, ey, (x1 - x0, h)),
        ((x0, y0, 0.0), ex, ez, -ey, (x1 - x0, h)),
    ]
    faces = []
    for i, (origin, ea, eb, n, size) in enumerate(specs):
        tex = make_texture("procedural", size, px_per_m, (0.0, 0.0), rng, color)
        if i > 0:
            shaded = tuple((lvl * SIDE_SHADE).astype(np.uint8) for lvl in tex.levels)
            tex = PlaneTexture(shaded, tex.px_per_m, tex.a0_m, tex.b0_m)
        faces.append(Face(tex, np.array(origin, dtype=np.float64), ea, eb, n, size))
    return faces


def _clip_near(points_cam: FloatArray, z_min: float) -> FloatArray:
    """Sutherland-Hodgman clip of a convex polygon (N, 3) to the half-space z >= z_min."""
    out = []
    n = len(points_cam)
    for i in range(n):
        p, q = points_cam[i], points_cam[(i + 1) % n]
        p_in, q_in = p[2] >= z_min, q[2] >= z_min
        if p_in:
            out.append(p)
        if p_in != q_in:
            s = (z_min - p[2]) / (q[2] - p[2])
            out.append(p + s * (q - p))
    return np.array(out).reshape(-1, 3)


def _clip_halfplane(poly: FloatArray, coef: FloatArray) -> FloatArray:
    """Clip a convex 2-D polygon (N, 2) to coef[0] u + coef[1] v + coef[2] >= 0."""
    vals = poly @ coef[:2] + coef[2]
    out = []
    n = len(poly)
    for i in range(n):
        j = (i + 1) % n
        if vals[i] >= 0:
            out.append(poly[i])
        if (vals[i] >= 0) != (vals[j] >= 0):
            s = vals[i] / (vals[i] - vals[j])
            out.append(poly[i] + s * (poly[j] - poly[i]))
    return np.array(out).reshape(-1, 2)


def _gaussian_lut(std: float) -> NDArray[np.int16]:
    """256 integer quantiles of N(0, std^2): a uniform byte through it is discretised noise."""
    return np.round(std * ndtri((np.arange(256) + 0.5) / 256.0)).astype(np.int16)


def pinhole_canvas(
    lens_camera: CameraModel,
) -> tuple[CameraModel, tuple[NDArray[np.float32], NDArray[np.float32]] | None]:
    """The ideal pinhole to render before the lens distorts it, and the cv2.remap maps from
    its pixels to the lens's image (None without distortion).

    The canvas has the lens's K shifted to cover every ideal pixel the lens image sees
    (barrel distortion sees beyond the pinhole's frame), at most MAX_CANVAS_SCALE times the
    image size; lens pixels beyond it get SKY_GRAY.
    """
    if not lens_camera.distorted:
        return lens_camera, None
    w, h = lens_camera.width_px, lens_camera.height_px
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    ideal = lens_camera.undistort_px(np.column_stack([u.ravel(), v.ravel()]))
    limit = np.array([w, h]) * (MAX_CANVAS_SCALE - 1) / 2
    low = np.maximum(np.floor(np.nanmin(ideal, axis=0)) - 2, -limit)
    high = np.minimum(np.ceil(np.nanmax(ideal, axis=0)) + 2, np.array([w, h]) + limit)
    size = (high - low).astype(int)
    k = lens_camera.k
    canvas_lens = LensCalibration(
        int(size[0]), int(size[1]), k[0, 0], k[1, 1], k[0, 2] - low[0], k[1, 2] - low[1]
    )
    canvas = dataclasses.replace(
        lens_camera, width_px=int(size[0]), height_px=int(size[1]), lens=canvas_lens
    )
    maps = (ideal - low).astype(np.float32)
    return canvas, (maps[:, 0].reshape(h, w), maps[:, 1].reshape(h, w))


class Renderer:
    """Renders grayscale (H, W) or BGR (H, W, 3) uint8 frames; seeded noise, optional blur.

    Same seed and same sequence of calls -> bit-identical frames.
    """

    def __init__(
        self, camera: CameraSettings, world: WorldSettings, seed: int | np.random.SeedSequence
    ) -> None:
        self.settings = camera
        self.lens_camera = CameraModel.from_settings(camera)
        self.cam, self._lens_maps = pinhole_canvas(self.lens_camera)
        self.color = camera.color == "bgr"
        root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        tex_seed, box_seed, noise_seed = root.spawn(3)
        half = world.texture_size_m / 2.0
        self.floor = make_texture(
            world.floor_texture,
            (world.texture_size_m, world.texture_size_m),
            world.texture_px_per_m,
            (-half, -half),
            np.random.default_rng(tex_seed),
            self.color,
        )
        box_rng = np.random.default_rng(box_seed)
        self.boxes = [
            (box, box_faces(box, world.texture_px_per_m, box_rng, self.color))
            for box in world.boxes
        ]
        self._noise_rng = np.random.default_rng(noise_seed)
        self._noise_lut = _gaussian_lut(camera.noise_std) if camera.noise_std > 0 else None
        h, w = self.cam.height_px, self.cam.width_px
        self._image_rect = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float)

    def render_state(self, state: object) -> Image:
        """Render from any object with pos_m, q_body_to_world and (optionally) vel_m_s."""
        return self.render(
            state.pos_m,  # type: ignore[attr-defined]
            state.q_body_to_world,  # type: ignore[attr-defined]
            getattr(state, "vel_m_s", None),
        )

    def render(
        self, pos_m: ArrayLike, q_body_to_world: ArrayLike, vel_m_s: ArrayLike | None = None
    ) -> Image:
        """One frame from the body pose (world z up); vel_m_s drives the motion blur."""
        pos = np.asarray(pos_m, dtype=np.float64).reshape(3).copy()
        extr = self.cam.world_to_camera(pos, q_body_to_world)
        lift = MIN_CAMERA_HEIGHT_M - extr.centre_m[2]
        if lift > 0.0:
            pos[2] += lift
            extr = self.cam.world_to_camera(pos, q_body_to_world)
        img = self._render_floor(extr)
        centre = extr.centre_m
        order = sorted(
            self.boxes,
            key=lambda bf: -np.linalg.norm(_box_centre(bf[0]) - centre),
        )
        for _box, faces in order:
            for face in faces:
                if face.faces_point(centre):
                    self._paste_face(img, face, extr)
        if self.settings.motion_blur and vel_m_s is not None:
            img = self._motion_blur(img, extr, np.asarray(vel_m_s, dtype=np.float64))
        if self._lens_maps is not None:
            img = cv2.remap(img, *self._lens_maps, cv2.INTER_LINEAR, borderValue=SKY_GRAY)
        if self._noise_lut is not None:
            img = self._add_noise(img)
        return img

    def _level(self, tex: PlaneTexture, h_plane: FloatArray, uv: FloatArray) -> int:
        """Pyramid level whose texel is about one pixel at pixel uv (never magnified)."""
        h_img_to_tex0 = np.linalg.inv(h_plane @ tex.texel_to_plane(0))
        pts = uv + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        mapped = cv2.perspectiveTransform(pts.reshape(-1, 1, 2), h_img_to_tex0).reshape(-1, 2)
        du, dv = mapped[1] - mapped[0], mapped[2] - mapped[0]
        texels_per_px = math.sqrt(abs(du[0] * dv[1] - du[1] * dv[0]))
        if not math.isfinite(texels_per_px) or texels_per_px <= 1.0:
            return 0
        return min(int(math.log2(texels_per_px)), len(tex.levels) - 1)

    def _render_floor(self, extr: Extrinsics) -> Image:
        w, h = self.cam.width_px, self.cam.height_px
        floor_mask = self._below_horizon(extr)
        h_plane = np.column_stack(
            [extr.r_cw[:, 0], extr.r_cw[:, 1], extr.t_cw]
        )  # plane (x, y, 1) -> camera, z = 0
        h_plane = self.cam.k @ h_plane
        uv = self.cam.k[:2, 2] if floor_mask is None else floor_mask.mean(axis=0)
        level = self._level(self.floor, h_plane, uv)
        h_tex = h_plane @ self.floor.texel_to_plane(level)
        img = cv2.warpPerspective(
            self.floor.levels[level],
            h_tex,
            (w, h),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REFLECT_101,
        )
        if floor_mask is not None:
            mask = np.zeros((h, w), np.uint8)
            if len(floor_mask) >= 3:
                cv2.fillConvexPoly(mask, np.round(floor_mask).astype(np.int32), 1)
            img[mask == 0] = SKY_GRAY
        return img

    def _below_horizon(self, extr: Extrinsics) -> FloatArray | None:
        """None if every pixel sees the floor, else the image polygon (N, 2) that does."""
        # world z of the ray through (u, v) is linear: coef . (u, v, 1)
        coef = -(extr.r_cw.T @ np.linalg.inv(self.cam.k))[2]  # >= 0 where the ray goes down
        vals = self._image_rect @ coef[:2] + coef[2]
        if np.all(vals > 1e-9):
            return None
        return _clip_halfplane(self._image_rect, coef - [0.0, 0.0, 1e-9])

    def _paste_face(self, img: Image, face: Face, extr: Extrinsics) -> None:
        corners_cam = _clip_near(extr.to_camera(face.corners_m()), NEAR_PLANE_M)
        if len(corners_cam) < 3:
            return
        poly = self.cam.project_camera(corners_cam)
        h, w = img.shape[:2]
        x0, y0 = np.floor(poly.min(axis=0)).astype(int)
        x1, y1 = np.ceil(poly.max(axis=0)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w - 1), min(y1, h - 1)
        if x1 < x0 or y1 < y0:
            return
        roi_w, roi_h = x1 - x0 + 1, y1 - y0 + 1
        h_plane = face.plane_homography(self.cam, extr)
        level = self._level(face.texture, h_plane, poly.mean(axis=0))
        to_roi = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        h_tex = to_roi @ h_plane @ face.texture.texel_to_plane(level)
        patch = cv2.warpPerspective(
            face.texture.levels[level],
            h_tex,
            (roi_w, roi_h),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        mask = np.zeros((roi_h, roi_w), np.uint8)
        shift = 4
        pts = np.round((poly - [x0, y0]) * (1 << shift)).astype(np.int32)
        cv2.fillConvexPoly(mask, pts, 1, cv2.LINE_8, shift)
        roi = img[y0 : y1 + 1, x0 : x1 + 1]
        np.copyto(roi, patch, where=(mask if patch.ndim == 2 else mask[..., None]).astype(bool))

    def _motion_blur(self, img: Image, extr: Extrinsics, vel: FloatArray) -> Image:
        """Linear blur along the image motion of the central floor point during exposure."""
        centre_px = self.cam.k[:2, 2]
        ground, _ = self.cam.intersect_plane(centre_px, extr)
        if not np.all(np.isfinite(ground)):
            return img
        moved = Extrinsics(extr.r_cw, extr.t_cw - extr.r_cw @ (vel * self.settings.exposure_s))
        uv0, _ = self.cam.project(ground, extr)
        uv1, _ = self.cam.project(ground, moved)
        d = (uv1 - uv0)[0]
        length = float(np.hypot(*d))
        if not math.isfinite(length) or length < 1.0:
            return img
        kernel = _line_kernel(d * min(1.0, MAX_BLUR_PX / length))
        return cv2.filter2D(img, -1, kernel, borderType=cv2.BORDER_REPLICATE)

    def _add_noise(self, img: Image) -> Image:
        """Add seeded, discretised Gaussian noise (std = settings.noise_std), saturating."""
        raw = np.frombuffer(self._noise_rng.bytes(img.size), dtype=np.uint8).reshape(img.shape)
        return cv2.add(img, cv2.LUT(raw, self._noise_lut), dtype=cv2.CV_8U)


def _line_kernel(d_px: FloatArray) -> NDArray[np.float32]:
    """Normalised blur kernel of a straight motion d_px (2,), centred, bilinearly splatted."""
    length = float(np.hypot(*d_px))
    n = math.ceil(length) + 2 | 1
    c = n // 2
    t = np.linspace(-0.5, 0.5, 4 * math.ceil(length) + 1)
    x, y = c + t * d_px[0], c + t * d_px[1]
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    kernel = np.zeros((n, n), np.float64)
    for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy)):
        np.add.at(kernel, (y0 + dy, x0 + dx), w)
    np.add.at(kernel, (y0 + 1, x0 + 1), fx * fy)
    return (kernel / kernel.sum()).astype(np.float32)


def _box_centre(box: BoxSettings) -> FloatArray:
    return np.array(
        [(box.x_min_m + box.x_max_m) / 2, (box.y_min_m + box.y_max_m) / 2, box.height_m / 2]
    )
