"""Renderer against geometry: an independent ray caster, a marker, occlusion, seeds, noise, blur."""

import math

import cv2
import numpy as np
import pytest

from core.camera.model import CameraModel
from core.vehicle_settings import BoxSettings, CameraSettings, WorldSettings
from sitl.camera.renderer import SKY_GRAY, Renderer
from sitl.camera.texture import PlaneTexture
from sitl.state import euler_to_quat

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])
BOX = BoxSettings(x_min_m=0.1, x_max_m=0.6, y_min_m=-0.3, y_max_m=0.2, height_m=0.4)


def clean_camera(**kw: object) -> CameraSettings:
    """Camera settings without sensor noise."""
    return CameraSettings(noise_std=0.0, **kw)


@pytest.fixture(scope="module")
def box_renderer() -> Renderer:
    return Renderer(clean_camera(), WorldSettings(texture_size_m=3.0, boxes=[BOX]), seed=3)


@pytest.fixture(scope="module")
def floor_renderer() -> Renderer:
    return Renderer(clean_camera(), WorldSettings(texture_size_m=3.0), seed=3)


def sample(tex: PlaneTexture, a: float, b: float) -> float:
    """Bilinear sample of level 0 at plane coordinates (a, b)."""
    col = (a - tex.a0_m) * tex.px_per_m - 0.5
    row = (b - tex.b0_m) * tex.px_per_m - 0.5
    m = np.array([[col]], np.float32), np.array([[row]], np.float32)
    img = tex.levels[0].astype(np.float32)
    return float(
        cv2.remap(img, m[0], m[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)[0, 0]
    )


def ray_cast(
    renderer: Renderer, uv: np.ndarray, pos: np.ndarray, q: np.ndarray
) -> tuple[float, int]:
    """Independent reference: nearest hit of the pixel ray among the floor and box faces.

    Returns (expected gray value, index of the surface hit: 0 floor, 1.. box faces).
    """
    cam = renderer.cam
    extr = cam.world_to_camera(pos, q)
    centre = extr.centre_m
    ray = extr.r_cw.T @ cam.rays_camera(uv)[0]
    ex, ey, ez = np.eye(3)
    surfaces = [(np.zeros(3), ex, ey, ez, None, renderer.floor)]
    for _box, faces in renderer.boxes:
        surfaces += [(f.origin_m, f.axis_a, f.axis_b, f.normal, f.size_m, f.texture) for f in faces]
    best_s, best = math.inf, (math.nan, -1)
    for i, (origin, ea, eb, normal, size, tex) in enumerate(surfaces):
        denom = ray @ normal
        if abs(denom) < 1e-12:
            continue
        s = ((origin - centre) @ normal) / denom
        if s <= 0 or s >= best_s:
            continue
        hit = centre + s * ray
        a, b = (hit - origin) @ ea, (hit - origin) @ eb
        if size is None or (0 <= a <= size[0] and 0 <= b <= size[1]):
            best_s, best = s, (sample(tex, a, b), i)
    return best


POSES = [
    (np.array([0.35, -0.05, 0.9]), LEVEL),  # above the box top
    (np.array([-0.15, -0.35, 0.6]), euler_to_quat(0.05, -0.4, 0.3)),  # box ahead, two sides visible
    (np.array([0.85, 0.3, 0.6]), euler_to_quat(-0.1, -0.35, 3.5)),  # behind the box, looking back
]


@pytest.mark.parametrize("pose", POSES, ids=["top", "front", "back"])
def test_renderer_matches_an_independent_ray_caster(box_renderer: Renderer, pose) -> None:
    pos, q = pose
    img = box_renderer.render(pos, q).astype(float)
    rng = np.random.default_rng(0)
    errors, on_box = [], 0
    for u, v in rng.integers([3, 3], [317, 237], (400, 2)):
        expected, surface = ray_cast(box_renderer, np.array([u, v]), pos, q)
        around = [(u + du, v + dv) for du in (-1.5, 1.5) for dv in (-1.5, 1.5)]
        if any(ray_cast(box_renderer, np.array(p), pos, q)[1] != surface for p in around):
            continue  # silhouette edge: the renderer's hard mask may go either way
        on_box += surface > 0
        errors.append(abs(img[v, u] - expected))
    errors = np.array(errors)
    assert len(errors) > 300 and on_box > 50
    # the same bilinear texture lookup as the reference, up to uint8 rounding
    assert np.max(errors) < 1.0


def test_box_hides_the_floor_and_changes_only_its_silhouette(
    box_renderer: Renderer, floor_renderer: Renderer
) -> None:
    pos, q = POSES[1]
    with_box = box_renderer.render(pos, q)
    without = floor_renderer.render(pos, q)
    cam = box_renderer.cam
    extr = cam.world_to_camera(pos, q)
    corners = [
        (x, y, z)
        for x in (BOX.x_min_m, BOX.x_max_m)
        for y in (BOX.y_min_m, BOX.y_max_m)
        for z in (0.0, BOX.height_m)
    ]
    uv, depth = cam.project(np.array(corners, float), extr)
    assert np.all(depth > 0)
    hull = cv2.convexHull(uv.astype(np.float32))
    silhouette = np.zeros((240, 320), np.uint8)
    cv2.fillConvexPoly(silhouette, np.round(hull).astype(np.int32), 1)
    inside = cv2.erode(silhouette, np.ones((5, 5), np.uint8)).astype(bool)
    outside = ~cv2.dilate(silhouette, np.ones((5, 5), np.uint8)).astype(bool)
    assert inside.sum() > 2000 and outside.sum() > 2000
    np.testing.assert_array_equal(with_box[outside], without[outside])
    diff = np.abs(with_box.astype(int) - without.astype(int))
    assert np.mean(diff[inside] > 10) > 0.5  # box texture, not the floor, inside


def test_marker_on_the_floor_is_drawn_where_the_model_projects_it(tmp_path) -> None:
    """An image-file texture with one dark dot at a known world point (the image as seen from
    above: column along +x, top row at the largest y)."""
    size_m, ppm = 2.0, 400.0
    n = int(size_m * ppm)
    tex = np.full((n, n), 220, np.uint8)
    marker_xy = np.array([0.37, -0.21])
    col = (marker_xy[0] + size_m / 2) * ppm - 0.5
    row = (size_m / 2 - marker_xy[1]) * ppm - 0.5
    cv2.circle(tex, (round(col * 16), round(row * 16)), 16 * 6, 20, -1, cv2.LINE_AA, 4)
    path = tmp_path / "marker.png"
    cv2.imwrite(str(path), tex)
    world = WorldSettings(floor_texture=str(path), texture_size_m=size_m, texture_px_per_m=ppm)
    renderer = Renderer(clean_camera(), world, seed=0)
    cam = CameraModel()
    for pos, q in [
        (np.array([0.3, -0.2, 0.8]), LEVEL),
        (np.array([0.2, -0.1, 0.5]), euler_to_quat(0.1, -0.05, 0.7)),
        (np.array([0.5, -0.3, 1.2]), euler_to_quat(-0.1, 0.15, -1.2)),
    ]:
        img = renderer.render(pos, q)
        dark = (img < 120).astype(np.float64)
        assert dark.sum() > 10
        vv, uu = np.nonzero(dark)
        centroid = np.array([uu.mean(), vv.mean()])
        expected, _ = cam.project([[*marker_xy, 0.0]], cam.world_to_camera(pos, q))
        assert np.linalg.norm(centroid - expected[0]) < 0.5


def test_same_seed_same_frames_different_seed_different_texture() -> None:
    world = WorldSettings(texture_size_m=2.0)
    cam = CameraSettings(noise_std=2.0)
    a, b, c = (Renderer(cam, world, s) for s in (5, 5, 6))
    pose = (np.array([0.1, 0.0, 0.8]), LEVEL)
    for _ in range(2):
        fa, fb, fc = a.render(*pose), b.render(*pose), c.render(*pose)
        np.testing.assert_array_equal(fa, fb)
        assert np.mean(np.abs(fa.astype(int) - fc.astype(int))) > 20


def test_noise_has_the_configured_std_and_changes_every_frame(floor_renderer: Renderer) -> None:
    noisy = Renderer(CameraSettings(noise_std=4.0), WorldSettings(texture_size_m=3.0), seed=3)
    pose = (np.array([0.0, 0.0, 1.0]), LEVEL)
    clean = floor_renderer.render(*pose).astype(float)
    n1 = noisy.render(*pose).astype(float) - clean
    n2 = noisy.render(*pose).astype(float) - clean
    mid = (clean > 20) & (clean < 235)  # away from saturation
    assert abs(n1[mid].std() - 4.0) < 0.3 and abs(n1[mid].mean()) < 0.1
    assert np.corrcoef(n1[mid], n2[mid])[0, 1] < 0.05


def test_motion_blur_smears_along_the_motion() -> None:
    world = WorldSettings(texture_size_m=3.0)
    r = Renderer(clean_camera(motion_blur=True, exposure_s=0.03), world, seed=1)
    pos = np.array([0.0, 0.0, 0.6])
    still = r.render(pos, LEVEL, np.zeros(3)).astype(float)
    np.testing.assert_array_equal(still, r.render(pos, LEVEL).astype(float))

    def energy_ratios(vel: list[float]) -> tuple[float, float]:
        """Gradient energy (along image rows v, along columns u) of moving / still."""
        moving = r.render(pos, LEVEL, np.array(vel)).astype(float)
        e = [
            float(np.mean(np.diff(moving, axis=a) ** 2) / np.mean(np.diff(still, axis=a) ** 2))
            for a in (0, 1)
        ]
        return e[0], e[1]

    along_v, along_u = energy_ratios([1.0, 0.0, 0.0])  # forward: the image moves along v
    assert along_v < 0.5 and along_v < 0.7 * along_u
    along_v, along_u = energy_ratios([0.0, 1.0, 0.0])  # left: the image moves along u
    assert along_u < 0.5 and along_u < 0.7 * along_v


def test_sky_above_the_horizon(floor_renderer: Renderer) -> None:
    q = euler_to_quat(0.0, -1.1, 0.0)  # nose up by 63 deg: the horizon enters the image
    img = floor_renderer.render(np.array([0.0, 0.0, 1.0]), q)
    assert np.all(img[0] == SKY_GRAY)
    assert np.mean(img[-1] == SKY_GRAY) < 0.1


def test_camera_on_the_floor_still_renders(floor_renderer: Renderer) -> None:
    img = floor_renderer.render(np.array([0.0, 0.0, 0.0]), LEVEL)
    assert img.shape == (240, 320) and img.std() > 1.0


def test_bgr_output_and_bad_texture_file(tmp_path) -> None:
    r = Renderer(CameraSettings(color="bgr"), WorldSettings(texture_size_m=1.0), seed=0)
    img = r.render(np.array([0.0, 0.0, 0.5]), LEVEL)
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    missing = tmp_path / "nope.png"
    with pytest.raises(ValueError, match=r"nope\.png"):
        Renderer(CameraSettings(), WorldSettings(floor_texture=str(missing)), seed=0)
