"""Camera model (Mitsuba's ``perspective`` pixel -> ray mapping, src/sensors/perspective.cpp) and named views."""

import math

import numpy as np
import pytest

from mitsuba_scenes.cameras import VIEWS, figure_bounds, figure_height, floor_extent, view_camera, walk_direction
from mitsuba_scenes.cameras import Camera
from mitsuba_scenes.scene import describe


def _ground_angle_deg(camera: Camera, direction: np.ndarray) -> float:
    """Angle in the ground plane between the target->eye direction and ``direction``, degrees."""
    h = camera.eye - camera.target
    h[2] = 0.0
    return math.degrees(math.atan2(np.linalg.norm(np.cross(h, direction)), h @ direction))


@pytest.fixture(scope="module")
def walk(short_walk):
    return short_walk


@pytest.mark.parametrize("heading", [0.0, 0.6, -2.0])
@pytest.mark.parametrize("view, angle", [("45", 45.0), ("side", 90.0), ("front", 0.0)])
def test_view_angle_to_walking_direction(synthetic_figure, view, angle, heading):
    motion = synthetic_figure(10, heading_rad=heading)
    heading_dir = np.array([math.cos(heading), math.sin(heading), 0.0])
    assert np.allclose(walk_direction(motion), heading_dir, atol=1e-12)
    for track in (True, False):
        cam = view_camera(motion, 4, view, 160, 120, track=track)
        assert _ground_angle_deg(cam, heading_dir) == pytest.approx(angle, abs=1e-9)


def test_views_cross_left_to_right_and_elevations(walk):
    lo, hi = figure_bounds(walk)
    for view in ("45", "side"):
        cam = view_camera(walk, 0, view, 160, 120, track=False)
        xy, depth = cam.project(walk.body[[0, -1], :3, 3])
        assert np.all(depth > 0)
        assert xy[1, 0] > xy[0, 0], f"{view}: the walker must move to the image right"
    height = figure_height(walk)
    assert height == pytest.approx(hi[:, 2].max())
    side = view_camera(walk, 0, "side", 160, 120)
    assert side.eye[2] == pytest.approx(side.target[2]) and 0.4 * height < side.eye[2] < 0.6 * height
    c45 = view_camera(walk, 0, "45", 160, 120)
    elev = math.degrees(math.atan2(c45.eye[2] - c45.target[2], np.linalg.norm((c45.eye - c45.target)[:2])))
    assert elev == pytest.approx(VIEWS["45"].elevation_deg) and 5.0 <= elev <= 35.0


def test_tracking_follows_body_fixed_stays(walk):
    F = walk.n_frames
    tracked = [view_camera(walk, f, "45", 160, 120, track=True) for f in range(F)]
    fixed = [view_camera(walk, f, "45", 160, 120, track=False) for f in range(F)]
    for f, cam in enumerate(tracked):
        assert np.allclose(cam.target[:2], walk.body[f, :2, 3])
        assert np.allclose(cam.eye - cam.target, tracked[0].eye - tracked[0].target)
    for cam in fixed:
        assert np.array_equal(cam.eye, fixed[0].eye) and np.array_equal(cam.target, fixed[0].target)
    assert not np.allclose(tracked[0].eye, tracked[-1].eye)


@pytest.mark.parametrize("view", ["45", "side", "front"])
def test_default_framing(synthetic_figure, walk, view):
    """Tracking: the figure fills about 60 % of the image height. Fixed: every frame's figure is in view."""
    cam = view_camera(walk, 2, view, 160, 120)
    top = np.array([cam.target[0], cam.target[1], figure_height(walk)])
    bottom = np.array([cam.target[0], cam.target[1], 0.0])
    # the figure's vertical axis through the target spans about 60 % of the image height
    xy, _ = cam.project(np.stack([top, bottom]))
    frac = (xy[1, 1] - xy[0, 1]) / cam.height
    assert 0.5 < frac < 0.75
    long_walk = synthetic_figure(60)
    cam = view_camera(long_walk, 0, view, 160, 120, track=False)
    lo, hi = figure_bounds(long_walk)
    pts = np.concatenate([lo, hi])
    xy, depth = cam.project(pts)
    assert np.all(depth > cam.near_clip)
    assert np.all((xy >= 0) & (xy <= [cam.width, cam.height]))


def test_pixel_rays_match_notes_formula():
    """d = normalize(f + (2a-1) tx r + (1-2b) ty v), a = (i+.5)/W, b = (j+.5)/H, row 0 at the top."""
    W, H, fov = 7, 5, 60.0
    cam = Camera(eye=(0, 0, 0), target=(2, 0, 0), up=(0, 0, 1), fov_deg=fov, width=W, height=H)
    f, r, v = cam.basis()
    # looking along +x with z up: image right is -y, image up is +z
    assert np.allclose(f, [1, 0, 0]) and np.allclose(r, [0, -1, 0]) and np.allclose(v, [0, 0, 1])
    tx = math.tan(math.radians(fov) / 2)
    ty = tx * H / W
    rays = cam.rays()
    assert rays.shape == (H, W, 3)
    assert np.allclose(np.linalg.norm(rays, axis=-1), 1.0)
    assert np.allclose(rays[2, 3], [1, 0, 0])  # centre pixel of an odd-sized image
    for i, j in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1), (5, 1)]:
        a, b = (i + 0.5) / W, (j + 0.5) / H
        want = np.array([1.0, -(2 * a - 1) * tx, (1 - 2 * b) * ty])
        assert np.allclose(rays[j, i], want / np.linalg.norm(want), atol=1e-15), (i, j)
    assert rays[0, 0, 2] > 0 and rays[0, 0, 1] > 0  # top-left pixel looks up and to the left (+y)


def test_project_inverts_pixel_directions():
    cam = Camera(eye=(1, -4, 2), target=(0.3, 0.2, 0.9), up=(0, 0, 1), fov_deg=35, width=64, height=48)
    j, i = np.mgrid[0:48:5, 0:64:7]
    d = cam.pixel_directions(i, j)
    xy, depth = cam.project(cam.eye + 3.7 * d)
    assert np.allclose(xy[..., 0], i + 0.5) and np.allclose(xy[..., 1], j + 0.5)
    assert np.allclose(depth, 3.7 * (d @ cam.basis()[0]))


def test_explicit_camera_views(walk):
    cam = Camera(eye=(3, 3, 2), target=(0, 0, 1), up=(0, 0, 1), fov_deg=50, width=32, height=24)
    s = describe(walk, 0, cam, width=640, height=480)
    assert s.camera is cam and s.view == "custom"
    s = describe(walk, 0, ((3, 3, 2), (0, 0, 1), (0, 0, 1), 50.0), width=40, height=30)
    assert np.allclose(s.camera.eye, [3, 3, 2]) and (s.camera.width, s.camera.height) == (40, 30)
    with pytest.raises(ValueError, match=r"options \['distance_m'\] only apply to a named view"):
        describe(walk, 0, cam, distance_m=3.0)
    s = describe(walk, 0, ((3, 3, 2), (0, 0, 1), (0, 0, 1), 50.0), width=40, height=30, near_clip=0.5)
    assert s.camera.near_clip == 0.5
    s = describe(walk, 0, "45", 40, 30, azimuth_deg=-90, elevation_deg=0, distance_m=4.0)
    assert np.linalg.norm(s.camera.eye - s.camera.target) == pytest.approx(4.0)
    assert _ground_angle_deg(s.camera, walk_direction(walk)) == pytest.approx(90.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(view="top"), r"view must be one of '45', 'side', 'front'"),
    (dict(view=("a", "b")), r"view as a tuple"),
    (dict(width=0), r"width must be an integer in \[1, 16384\]"),
    (dict(height=20000), r"height must be an integer in \[1, 16384\]"),
    (dict(width=64.0), r"width must be an integer"),
    (dict(frame=10_000), r"frame must be an integer in \[0, "),
    (dict(frame=-1), r"frame must be an integer in \[0, "),
    (dict(fov_deg=180), r"fov_deg must be in \(0, 180\)"),
    (dict(distance_m=-1.0), r"distance_m must be in \(0"),
    (dict(elevation_deg=95), r"elevation_deg must be in \[-89, 89\]"),
    (dict(fill=0.0), r"fill must be in \(0, 1\]"),
    (dict(track="yes"), r"track must be True or False"),
    (dict(zoom=2), r"unknown option\(s\) \['zoom'\]"),
])
def test_validation_names_parameter(walk, kwargs, match):
    args = dict(frame=0, view="45", width=64, height=48)
    args.update(kwargs)
    frame = args.pop("frame")
    with pytest.raises(ValueError, match=match):
        describe(walk, frame, **args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(target=(1, 2, 3)), r"target must differ from eye"),
    (dict(up=(0, 0, 2), target=(1, 2, 9)), r"up must be non-zero and not parallel"),
    (dict(eye=(1, 2)), r"eye must have shape"),
    (dict(near_clip=0.0), r"near_clip must be in \(0"),
])
def test_camera_validation(kwargs, match):
    args = dict(eye=(1, 2, 3), target=(0, 0, 0), up=(0, 0, 1), fov_deg=40, width=8, height=8)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Camera(**args)


@pytest.mark.parametrize("call", [
    lambda m: view_camera(m, 0, "45", 64, 48), lambda m: floor_extent(m, 3.0), lambda m: walk_direction(m),
    lambda m: figure_bounds(m), lambda m: figure_height(m), lambda m: describe(m, 0),
])
@pytest.mark.parametrize("motion", [None, "walk.npz", {"body": np.eye(4)[None]}])
def test_what_is_not_a_motion_is_refused_by_name(call, motion):
    with pytest.raises(ValueError, match="motion must be a walker.Motion, got"):
        call(motion)


def test_view_camera_checks_the_frame(walk):
    with pytest.raises(ValueError, match=r"frame must be an integer in \[0, 100\], got 101"):
        view_camera(walk, walk.n_frames, "45", 64, 48)
