"""Plane textures for the rendered world: procedural (seeded) or loaded from an image file.

A :class:`PlaneTexture` covers a rectangle of a plane with 2-D coordinates (a, b) in metres:
level-0 texel (col, row) has its centre at a = a0 + (col + 0.5) / px_per_m,
b = b0 + (row + 0.5) / px_per_m (texel rows run along +b). It keeps a Gaussian pyramid
(``cv2.pyrDown``: level-L texel c sits on level-0 texel 2^L c) so a distant view samples a
pre-filtered level, not an aliased one. For the floor (a, b) = world (x, y) and the texture
starts at (-size/2, -size/2). An image file is laid down as it reads seen from above (z up, x to
the right): its columns run along +x, its top row lies at the largest y.

The procedural texture is a "dead leaves" image (random overlapping polygons and discs whose
sizes follow a 1/r^3 law, i.e. statistically scale invariant: ORB finds corners at every
pyramid scale and every height) over smooth multi-octave blobs. Its edges are soft
(anti-aliased, then a light blur) to keep the JPEG size within the link budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

Image = NDArray[np.uint8]
FloatArray = NDArray[np.float64]

SMALLEST_LEAF_M = 0.01  # raised to SMALLEST_LEAF_TEXELS at coarse texture resolutions
SMALLEST_LEAF_TEXELS = 4.0
LARGEST_LEAF_M = 0.30
LEAF_COVERAGE = 1.6  # mean number of leaves covering a point
BLOB_OCTAVES_M = (1.0, 0.35, 0.12)
BLOB_AMPLITUDE = 40.0  # gray levels of the coarsest octave (halved per octave)


@dataclass(frozen=True, slots=True)
class PlaneTexture:
    """A texture pyramid on a plane rectangle starting at (a0_m, b0_m)."""

    levels: tuple[Image, ...]
    px_per_m: float
    a0_m: float
    b0_m: float

    @classmethod
    def build(
        cls, image: Image, px_per_m: float, a0_m: float, b0_m: float, max_levels: int = 5
    ) -> PlaneTexture:
        """Wrap a level-0 image and compute its pyramid (stops below 16 texels a side)."""
        levels = [np.ascontiguousarray(image)]
        while len(levels) < max_levels and min(levels[-1].shape[:2]) >= 32:
            levels.append(cv2.pyrDown(levels[-1]))
        return cls(levels=tuple(levels), px_per_m=px_per_m, a0_m=a0_m, b0_m=b0_m)

    @property
    def size_m(self) -> tuple[float, float]:
        """Extent (along a, along b) covered by level 0."""
        rows, cols = self.levels[0].shape[:2]
        return cols / self.px_per_m, rows / self.px_per_m

    def texel_to_plane(self, level: int) -> FloatArray:
        """3x3 affine map from level-``level`` texel (col, row, 1) to plane (a, b, 1)."""
        s = 2.0**level / self.px_per_m
        half = 0.5 / self.px_per_m
        return np.array([[s, 0.0, self.a0_m + half], [0.0, s, self.b0_m + half], [0.0, 0.0, 1.0]])


def procedural_texture(
    rows: int, cols: int, px_per_m: float, rng: np.random.Generator, color: bool = False
) -> Image:
    """A seeded dead-leaves texture (rows, cols) or (rows, cols, 3), uint8."""
    channels = 3 if color else 1
    img = _blobs(rows, cols, px_per_m, channels, rng)
    _draw_leaves(img, px_per_m, rng)
    return cv2.GaussianBlur(img, (0, 0), sigmaX=0.7)


def _blobs(rows: int, cols: int, px_per_m: float, channels: int, rng: np.random.Generator) -> Image:
    """Smooth random variation (rows, cols[, 3]): bicubic-upsampled random grids per octave."""
    acc = np.full((rows, cols, channels), 128.0, dtype=np.float32)
    for i, scale_m in enumerate(BLOB_OCTAVES_M):
        step_px = max(scale_m * px_per_m, 2.0)
        grid = rng.uniform(
            -1.0, 1.0, (math.ceil(rows / step_px) + 2, math.ceil(cols / step_px) + 2)
        )
        grid = grid[..., None] * rng.uniform(0.6, 1.0, channels)  # mildly tinted in colour
        up = cv2.resize(
            grid.astype(np.float32),
            (int(grid.shape[1] * step_px), int(grid.shape[0] * step_px)),
            interpolation=cv2.INTER_CUBIC,
        ).reshape(-1, int(grid.shape[1] * step_px), channels)
        acc += (BLOB_AMPLITUDE / 2.0**i) * up[:rows, :cols]
    img = np.clip(acc, 0, 255).astype(np.uint8)
    return img if channels == 3 else img[:, :, 0].copy()


def _leaf_radii_m(n: int, lo_m: float, hi_m: float, rng: np.random.Generator) -> FloatArray:
    """n radii with density ~ r^-3 on [lo_m, hi_m] (inverse CDF)."""
    lo, hi = lo_m**-2, hi_m**-2
    return (lo - rng.uniform(0.0, 1.0, n) * (lo - hi)) ** -0.5


def _draw_leaves(img: Image, px_per_m: float, rng: np.random.Generator) -> None:
    """Draw overlapping random triangles, quadrilaterals and discs in place."""
    rows, cols = img.shape[:2]
    lo = max(SMALLEST_LEAF_M, SMALLEST_LEAF_TEXELS / px_per_m)
    hi = max(LARGEST_LEAF_M, 2.0 * lo)
    mean_r2 = math.log(hi / lo) / (0.5 * (lo**-2 - hi**-2))
    area_m2 = rows * cols / px_per_m**2
    n = int(LEAF_COVERAGE * area_m2 / (math.pi * mean_r2 * 0.6))
    radii_px = _leaf_radii_m(n, lo, hi, rng) * px_per_m
    centres = rng.uniform([0.0, 0.0], [cols, rows], (n, 2))
    kinds = rng.integers(0, 3, n)  # 0 disc, 1 triangle, 2 quadrilateral
    gray = rng.uniform(10.0, 245.0, n)
    tint = rng.uniform(0.5, 1.0, (n, 3))
    angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, (n, 4)), axis=1)
    shift = 4  # sub-pixel vertex precision for cv2 drawing
    scale = 1 << shift
    channels = 1 if img.ndim == 2 else img.shape[2]
    for i in range(n):
        colour = (gray[i] * tint[i, :channels]).tolist() if channels == 3 else [gray[i]]
        c = centres[i]
        r = radii_px[i]
        if kinds[i] == 0:
            centre = (int(c[0] * scale), int(c[1] * scale))
            cv2.circle(img, centre, int(r * scale), colour, -1, cv2.LINE_AA, shift)
            continue
        k = 3 if kinds[i] == 1 else 4
        a = angles[i, :k]
        pts = np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])
        cv2.fillConvexPoly(img, (pts * scale).astype(np.int32), colour, cv2.LINE_AA, shift)


def load_texture_image(path: str | Path, rows: int, cols: int, color: bool = False) -> Image:
    """Read an image file and resize it to (rows, cols) texels; clear error if unreadable."""
    flag = cv2.IMREAD_COLOR if color else cv2.IMREAD_GRAYSCALE
    img = cv2.imread(str(path), flag)
    if img is None:
        raise ValueError(f"floor texture {str(path)!r}: file missing or not an image OpenCV reads")
    shrinking = img.shape[0] > rows or img.shape[1] > cols
    interp = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return cv2.resize(img, (cols, rows), interpolation=interp)


def make_texture(
    source: str,
    size_m: tuple[float, float],
    px_per_m: float,
    origin_m: tuple[float, float],
    rng: np.random.Generator,
    color: bool = False,
) -> PlaneTexture:
    """A PlaneTexture covering size_m from origin_m: 'procedural' (seeded by rng) or a file."""
    cols = max(1, round(size_m[0] * px_per_m))
    rows = max(1, round(size_m[1] * px_per_m))
    if source == "procedural":
        img = procedural_texture(rows, cols, px_per_m, rng, color)
    else:
        img = load_texture_image(source, rows, cols, color)[::-1]  # top row at the largest b
    return PlaneTexture.build(img, px_per_m, origin_m[0], origin_m[1])
