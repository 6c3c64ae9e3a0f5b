"""The NumPy reference tracer against closed forms, independent of Mitsuba."""

import math
import subprocess
import sys

import numpy as np
import pytest

from mitsuba_scenes import reference
from mitsuba_scenes.cameras import Camera
from mitsuba_scenes.scene import Floor, FrameScene, describe


def _scene(centers, semi_axes, rotations=None, *, camera, light=None, intensity=10.0, floor=None, colors=None):
    centers = np.atleast_2d(np.asarray(centers, dtype=float))
    n = len(centers)
    if rotations is None:
        rotations = np.tile(np.eye(3), (n, 1, 1))
    return FrameScene(names=tuple(f"s{k}" for k in range(n)), centers=centers,
                      semi_axes=np.atleast_2d(semi_axes), rotations=rotations,
                      colors=np.full((n, 3), 0.8) if colors is None else colors, camera=camera,
                      light_position=camera.eye if light is None else light, light_intensity=intensity, floor=floor)


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_sphere_on_axis_closed_form():
    """Sphere radius rs at distance D: centre pixel depth D - rs and radiance rho/pi I/(D - rs)^2;
    a pixel is covered iff its ray is within asin(rs / D) of the centre direction."""
    D, rs, I, rho = 5.0, 0.7, 12.0, 0.8
    cam = Camera((0, 0, 0), (1, 0, 0), (0, 0, 1), 30.0, 41, 31)
    img = reference.render(_scene([(D, 0, 0)], [(rs, rs, rs)], camera=cam, intensity=I))
    assert img.depth[15, 20] == pytest.approx(D - rs, rel=1e-14)
    assert np.allclose(img.radiance[15, 20], rho / math.pi * I / (D - rs) ** 2, rtol=1e-13)
    angle = np.arccos(np.clip(cam.rays() @ np.array([1.0, 0, 0]), -1, 1))
    inside = angle < math.asin(rs / D)
    assert np.array_equal(img.segment_id == 0, inside)
    assert np.all(img.segment_id[~inside] == reference.BACKGROUND_ID)
    assert np.all(np.isinf(img.depth[~inside])) and np.all(img.radiance[~inside] == 0)


def test_rotated_ellipsoid_hits_normals_and_shading():
    """Every hit lies on the ellipsoid, its normal is the normalised gradient of the implicit function,
    shading is Lambert with 1/r^2, and every missed ray passes outside the ellipsoid."""
    R = _rot((1, 2, 0.5), 0.9)
    a = np.array([0.15, 0.4, 0.08])
    c = np.array([3.0, 0.4, 1.1])
    cam = Camera((0, 0, 1.0), c, (0, 0, 1), 20.0, 80, 60)
    I = 7.0
    img = reference.render(_scene([c], [a], R[None], camera=cam, intensity=I))
    hit = img.segment_id == 0
    assert 100 < hit.sum() < hit.size
    d = cam.rays()
    p = cam.eye + img.depth[..., None] * d
    Minv = np.diag(1 / a) @ R.T
    local = (p[hit] - c) @ Minv.T
    assert np.allclose(np.linalg.norm(local, axis=1), 1.0, atol=1e-12)
    grad = (p[hit] - c) @ (Minv.T @ Minv)
    grad /= np.linalg.norm(grad, axis=1, keepdims=True)
    assert np.allclose(img.normal[hit], grad, atol=1e-12)
    cos = np.einsum("ij,ij->i", grad, -d[hit])
    r = img.depth[hit]
    assert np.allclose(img.radiance[hit][:, 0], 0.8 / math.pi * I * cos / r ** 2, rtol=1e-12)
    # misses: min over t of |Minv (o + t d - c)| > 1
    o_l = Minv @ (cam.eye - c)
    d_l = d[~hit] @ Minv.T
    t_star = -(d_l @ o_l) / np.einsum("ij,ij->i", d_l, d_l)
    closest = np.linalg.norm(o_l + t_star[:, None] * d_l, axis=1)
    assert np.all(closest > 1.0)


def test_floor_closed_form_and_bounds():
    """Floor z = 0 seen with the light at the eye: L = rho/pi I cos / t^2, cos = -d_z; outside the square,
    background."""
    cam = Camera((0, 0, 2.0), (4, 0, 0), (0, 0, 1), 60.0, 64, 48)
    floor = Floor(3.0, (2.0, 0.0, 0.0), (0.5, 0.6, 0.7))
    img = reference.render(_scene([(50, 0, 50)], [(0.1, 0.1, 0.1)], camera=cam, intensity=20.0, floor=floor))
    d = cam.rays()
    t = -2.0 / d[..., 2]
    p = cam.eye + t[..., None] * d
    on = (d[..., 2] < 0) & (np.abs(p[..., 0] - 2) <= 3) & (np.abs(p[..., 1]) <= 3)
    assert 0 < on.sum() < on.size
    assert np.array_equal(img.segment_id == 1, on)
    want = np.array([0.5, 0.6, 0.7]) / math.pi * 20.0 * (-d[on][:, 2:3]) / t[on][:, None] ** 2
    assert np.allclose(img.radiance[on], want, rtol=1e-12)
    assert np.allclose(img.depth[on], t[on], rtol=1e-12)


def test_shadow_of_a_sphere_on_the_floor():
    """With the light away from the camera, a floor point is dark iff the segment to the light passes
    within the sphere's radius of its centre (pixels within 1e-6 of the boundary are not judged)."""
    cam = Camera((-3, -3, 3.0), (0, 0, 0), (0, 0, 1), 50.0, 80, 60)
    light = np.array([0.5, 0.3, 2.5])
    c, rs = np.array([0.0, 0.0, 0.6]), 0.3
    floor = Floor(4.0, (0, 0, 0), (0.5, 0.5, 0.5))
    img = reference.render(_scene([c], [(rs, rs, rs)], camera=cam, light=light, floor=floor))
    on_floor = img.segment_id == 1
    p = cam.eye + img.depth[on_floor, None] * cam.rays()[on_floor]
    seg = light - p
    s = np.clip(np.einsum("ij,ij->i", c - p, seg) / np.einsum("ij,ij->i", seg, seg), 0, 1)
    dist = np.linalg.norm(p + s[:, None] * seg - c, axis=1)
    dark = img.radiance[on_floor][:, 0] == 0
    clear = np.abs(dist - rs) > 1e-6
    assert dark[dist < rs].sum() > 20
    assert np.array_equal(dark[clear], (dist < rs)[clear])
    assert not reference.render(_scene([c], [(rs, rs, rs)], camera=cam, light=light, floor=floor),
                                shadows=False).radiance[on_floor][dist < rs, 0].min() == 0


def test_nearest_hit_and_near_clip():
    cam = Camera((0, 0, 0), (1, 0, 0), (0, 0, 1), 40.0, 21, 21, near_clip=0.01)
    far, near = (4.0, 0, 0), (2.0, 0, 0)
    img = reference.render(_scene([far, near], [(0.5,) * 3, (0.2,) * 3], camera=cam))
    assert img.segment_id[10, 10] == 1 and img.depth[10, 10] == pytest.approx(1.8)
    assert img.segment_id[10, 7] == 0 and img.segment_id[10, 1] == reference.BACKGROUND_ID
    # a sphere entirely closer than the near plane (0.001-0.007 m) is clipped; with a nearer plane it shows
    tiny = reference.render(_scene([(0.004, 0, 0)], [(0.003,) * 3], camera=cam))
    assert np.all(tiny.segment_id == reference.BACKGROUND_ID)
    cam_fine = Camera((0, 0, 0), (1, 0, 0), (0, 0, 1), 40.0, 21, 21, near_clip=0.0005)
    assert reference.render(_scene([(0.004, 0, 0)], [(0.003,) * 3], camera=cam_fine)).segment_id[10, 10] == 0


def test_walk_frame_ids_and_outputs(short_walk):
    walk = short_walk
    s = describe(walk, 0, "45", 64, 48)
    img = reference.render(s)
    assert img.radiance.shape == (48, 64, 3) and img.depth.shape == (48, 64)
    assert img.segment_id.dtype == np.int32
    ids = set(np.unique(img.segment_id))
    assert s.n_shapes in ids and {0, 1} <= ids  # floor, head and chest visible
    assert np.all(img.radiance >= 0) and np.all(np.isfinite(img.radiance))
    assert np.all(np.isfinite(img.depth[img.segment_id >= 0]))
    depth, ids = reference.hits(s)
    assert np.array_equal(depth, img.depth) and np.array_equal(ids, img.segment_id)


def test_reference_does_not_import_mitsuba():
    code = ("import sys, walker\n"
            "from mitsuba_scenes import reference, describe\n"
            "from mitsuba_scenes.cameras import Camera\nfrom mitsuba_scenes.scene import FrameScene\n"
            "import numpy as np\n"
            "cam = Camera((0, 0, 0), (1, 0, 0), (0, 0, 1), 40.0, 8, 6)\n"
            "s = FrameScene(('a',), np.array([[3.0, 0, 0]]), np.array([[0.5, 0.5, 0.5]]), np.eye(3)[None],\n"
            "               np.array([[0.5, 0.5, 0.5]]), cam, cam.eye, 1.0)\n"
            "assert reference.render(s).segment_id.max() == 0\n"
            "assert not any(m.split('.')[0] in ('mitsuba', 'drjit') for m in sys.modules)\n"
            "print('ok')\n")
    import pathlib

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=str(pathlib.Path(__file__).resolve().parents[1]))
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
