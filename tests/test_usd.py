"""USD export: read back with pxr, compose each segment's local-to-world transform and compare it to the
Motion's ellipsoid pose [R diag(a) | c] (metres, {W}); time codes, stage metadata, floor, camera, writing."""

from __future__ import annotations

import inspect
import os
import subprocess
import sys
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

pxr = pytest.importorskip("pxr")
from pxr import Gf, Sdf, Usd, UsdGeom  # noqa: E402

import walker  # noqa: E402
from walker import usd as wusd  # noqa: E402
from walker.testing import axis_angle_matrices as rodrigues  # noqa: E402

#: {W} -> file axes for up="y": file (x, y, z) = W (x, z, -y).
C_YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
TOL_M = 1e-6


@pytest.fixture(scope="module")
def small_walk():
    """Two steps at 1.3 m/s, 10 frames per step (21 frames, uniform in time)."""
    return walker.walk(walker.HumanModel(1.75), 1.3, 2, 10)


@pytest.fixture(scope="module")
def changing_speed_walk():
    """A walk that speeds up: frames uniform in gait phase, so not uniform in time."""
    path = walker.Path([[0, 0], [3, 0], [7, 0]], [1.0, 1.5], transition_m=1.5)
    return walker.walk(walker.HumanModel(1.75), 1.0, 8, 10, path=path)


def SEG(name: str) -> int:
    return walker.SEGMENTS.index(name)


def ellipsoid_poses(motion, C=None) -> np.ndarray:
    """(F, S, 4, 4) [C R diag(a) | C c] per frame and segment, from the Motion's fields (C: {W} -> file axes)."""
    C = np.eye(3) if C is None else C
    F, S = motion.n_frames, len(motion.segments)
    a = np.broadcast_to(motion.semi_axes, (F, S, 3))
    T = np.zeros((F, S, 4, 4))
    T[..., :3, :3] = C @ motion.rotations * a[..., None, :]
    T[..., :3, 3] = motion.centers @ C.T
    T[..., 3, 3] = 1.0
    return T


def composed(stage, name: str, code: float) -> np.ndarray:
    """The (4, 4) column-vector local-to-world matrix of a segment's unit sphere at time code ``code``."""
    prim = stage.GetPrimAtPath(f"/walker/figure/{name}/ellipsoid")
    assert prim.IsA(UsdGeom.Sphere) and prim.GetAttribute("radius").Get() == 1.0
    return np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(code))).T  # Gf: row vectors


def unit_sphere_points(n: int = 50) -> np.ndarray:
    rng = np.random.default_rng(3)
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def assert_stage_matches(stage, motion, codes, frames, C=None) -> float:
    """Composed transforms at ``codes`` equal the poses of ``frames`` to TOL_M (matrices and sphere points)."""
    want = ellipsoid_poses(motion, C)
    u = np.c_[unit_sphere_points(), np.ones(50)]
    worst = 0.0
    for code, f in zip(codes, frames):
        for k, name in enumerate(motion.segments):
            M = composed(stage, name, code)
            worst = max(worst, np.abs(M - want[f, k]).max(), np.abs(u @ M.T - u @ want[f, k].T).max())
    assert worst <= TOL_M, worst
    return worst


@pytest.mark.parametrize("suffix, magic", [(".usda", b"#usda 1.0"), (".usdc", b"PXR-USDC"), (".usd", b"PXR-USDC")])
def test_composed_transforms_equal_the_motion(small_walk, tmp_path, suffix, magic):
    out = small_walk.to_usd(tmp_path / f"walk{suffix}")
    assert out.read_bytes().startswith(magic)
    stage = Usd.Stage.Open(str(out))
    frames = [0, 3, 10, 17, small_walk.n_frames - 1]
    assert assert_stage_matches(stage, small_walk, frames, frames) <= 1e-12  # double precision ops: exact
    assert sorted(os.listdir(tmp_path)) == [f"walk{suffix}"]  # no temporary file left behind


def test_ops_are_translate_orient_scale_in_double_precision(small_walk, tmp_path):
    stage = Usd.Stage.Open(str(small_walk.to_usd(tmp_path / "walk.usda")))
    assert stage.GetDefaultPrim().GetPath() == Sdf.Path("/walker")
    for name in small_walk.segments:
        xf = UsdGeom.Xformable(stage.GetPrimAtPath(f"/walker/figure/{name}"))
        ops = xf.GetOrderedXformOps()
        assert [op.GetOpName() for op in ops] == ["xformOp:translate", "xformOp:orient", "xformOp:scale"]
        assert [str(op.GetTypeName()) for op in ops] == ["double3", "quatd", "double3"]
        assert ops[0].GetNumTimeSamples() == ops[1].GetNumTimeSamples() == small_walk.n_frames
        assert ops[2].GetNumTimeSamples() == 0  # the semi-axes are constant: one value
        q = np.array([[op.real, *op.imaginary] for op in (ops[1].Get(c) for c in ops[1].GetTimeSamples())])
        assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)  # no sign flips between frames


def test_stage_metadata_and_time_codes_of_a_uniform_walk(small_walk, tmp_path):
    stage = Usd.Stage.Open(str(small_walk.to_usd(tmp_path / "walk.usda")))
    dt = small_walk.times[1] - small_walk.times[0]
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetTimeCodesPerSecond() == pytest.approx(1.0 / dt, rel=1e-12)
    assert stage.GetFramesPerSecond() == stage.GetTimeCodesPerSecond()
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, small_walk.n_frames - 1.0)
    codes = stage.GetPrimAtPath("/walker/figure/waist").GetAttribute("xformOp:translate").GetTimeSamples()
    assert codes == list(range(small_walk.n_frames))  # whole numbers: uniform frames land on 0, 1, 2, ...
    np.testing.assert_allclose(np.array(codes) / stage.GetTimeCodesPerSecond(), small_walk.times, atol=1e-9)


def test_frames_not_uniform_in_time_land_on_their_real_times(changing_speed_walk, tmp_path):
    m = changing_speed_walk
    dt = np.diff(m.times)
    assert dt.max() > 1.05 * dt.min()  # guards the fixture: really not uniform in time
    stage = Usd.Stage.Open(str(m.to_usd(tmp_path / "walk.usdc")))
    tcps = stage.GetTimeCodesPerSecond()
    assert tcps == pytest.approx(1.0 / np.median(dt), rel=1e-12)
    codes = np.array(stage.GetPrimAtPath("/walker/figure/head").GetAttribute("xformOp:orient").GetTimeSamples())
    np.testing.assert_allclose(codes / tcps, m.times, rtol=0, atol=1e-6 / tcps)
    assert stage.GetEndTimeCode() == pytest.approx(m.times[-1] * tcps)
    frames = [0, 1, m.n_frames // 2, m.n_frames - 2, m.n_frames - 1]
    assert_stage_matches(stage, m, codes[frames], frames)


def test_meta_fps_and_the_fps_argument_set_the_time_codes(small_walk, tmp_path):
    m = replace(small_walk, meta={**small_walk.meta, "fps": 25.0})
    stage = wusd.usd_stage(m)
    assert stage.GetTimeCodesPerSecond() == 25.0 == stage.GetFramesPerSecond()
    codes = stage.GetPrimAtPath("/walker/figure/chest").GetAttribute("xformOp:translate").GetTimeSamples()
    np.testing.assert_allclose(codes, small_walk.times * 25.0, atol=1e-6)
    assert_stage_matches(stage, m, codes[::5], range(0, m.n_frames, 5))
    assert wusd.usd_stage(m, fps=10.0).GetTimeCodesPerSecond() == 10.0  # the argument wins
    none = replace(small_walk, meta={**small_walk.meta, "fps": None})  # None: not sampled uniformly in time
    assert wusd.usd_stage(none).GetTimeCodesPerSecond() == pytest.approx(1.0 / np.diff(small_walk.times)[0])


def test_a_walk_at_a_frame_rate_gets_whole_time_codes(tmp_path):
    if "fps" not in inspect.signature(walker.walk).parameters:
        pytest.skip("walker.walk has no fps argument")
    m = walker.walk(walker.HumanModel(1.75), 1.3, 2, fps=24.0)
    stage = wusd.usd_stage(m)
    assert stage.GetTimeCodesPerSecond() == 24.0
    codes = stage.GetPrimAtPath("/walker/figure/waist").GetAttribute("xformOp:translate").GetTimeSamples()
    assert codes == list(range(m.n_frames))


def test_varying_semi_axes_are_time_sampled(synthetic_motion):
    m = synthetic_motion(n_frames=6)
    grow = 1.0 + 0.1 * np.arange(6)[:, None, None]
    varying = replace(m, semi_axes=m.semi_axes[None] * grow)
    stage = wusd.usd_stage(varying)
    scale = stage.GetPrimAtPath("/walker/figure/right_thigh").GetAttribute("xformOp:scale")
    assert scale.GetNumTimeSamples() == 6
    assert_stage_matches(stage, varying, wusd.time_codes(varying)[0], range(6))
    constant = replace(m, semi_axes=np.broadcast_to(m.semi_axes, (6, 16, 3)).copy())
    stage = wusd.usd_stage(constant)  # keep the stage alive: its prims expire with it
    scale = stage.GetPrimAtPath("/walker/figure/right_thigh").GetAttribute("xformOp:scale")
    assert scale.GetNumTimeSamples() == 0 and np.allclose(scale.Get(), m.semi_axes[SEG("right_thigh")])


def test_up_y_relabels_every_transform(small_walk, tmp_path):
    stage = Usd.Stage.Open(str(small_walk.to_usd(tmp_path / "walk.usda", up="y")))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert_stage_matches(stage, small_walk, [0, 7, 20], [0, 7, 20], C=C_YUP)
    points = np.array(UsdGeom.Mesh(stage.GetPrimAtPath("/walker/floor")).GetPointsAttr().Get())
    assert np.all(points[:, 1] == 0.0)  # the floor z = 0 of {W} is y = 0 in the file


def test_floor_lies_under_the_whole_walk(small_walk):
    stage = wusd.usd_stage(small_walk)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/walker/floor"))
    p = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
    assert list(mesh.GetFaceVertexCountsAttr().Get()) == [4] and np.all(p[:, 2] == 0.0)
    lo, hi = p.min(axis=0), p.max(axis=0)
    xy = small_walk.centers[..., :2].reshape(-1, 2)
    assert np.all(xy >= lo[:2] + 1.0) and np.all(xy <= hi[:2] - 1.0)
    face = p[np.array(mesh.GetFaceVertexIndicesAttr().Get())]
    area = 0.5 * np.sum(face[:, 0] * np.roll(face[:, 1], -1) - np.roll(face[:, 0], -1) * face[:, 1])
    assert area > 0  # counter-clockwise seen from above (USD's rightHanded orientation): the normal points up
    assert np.allclose(mesh.GetDisplayColorAttr().Get()[0], wusd.FLOOR_COLOR)
    bare = wusd.usd_stage(small_walk, floor=False)
    assert bare.GetPrimAtPath("/walker/figure/head").IsValid() and not bare.GetPrimAtPath("/walker/floor").IsValid()


def test_segment_colours_default_grey_or_given():
    m = walker.walk(walker.HumanModel(1.75), 1.3, 1, 4)
    stage = wusd.usd_stage(m, colors={"head": (0.6, 0.4, 0.3)})
    color = {n: tuple(UsdGeom.Sphere(stage.GetPrimAtPath(f"/walker/figure/{n}/ellipsoid")).GetDisplayColorAttr()
                      .Get()[0]) for n in m.segments}
    assert color["head"] == pytest.approx((0.6, 0.4, 0.3))
    assert all(color[n] == pytest.approx(wusd.SEGMENT_COLOR) for n in m.segments if n != "head")
    with pytest.raises(ValueError, match="colors has unknown segment names"):
        wusd.usd_stage(m, colors={"tail": (1, 0, 0)})
    with pytest.raises(ValueError, match=r"colors\['head'\] must be a linear RGB triple"):
        wusd.usd_stage(m, colors={"head": (2, 0, 0)})


def usd_pixels(stage, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """(column, row) pixel coordinates of {W} points through the USD camera: camera space looks down -Z,
    +Y up; the image plane spans the apertures at the focal length (row 0 = top)."""
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/walker/camera"))
    M = np.array(cam.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    p = (np.c_[points, np.ones(len(points))] @ np.linalg.inv(M).T)[:, :3]
    f = cam.GetFocalLengthAttr().Get()
    hx, hy = cam.GetHorizontalApertureAttr().Get() / 2, cam.GetVerticalApertureAttr().Get() / 2
    x, y = f * p[:, 0] / -p[:, 2] / hx, f * p[:, 1] / -p[:, 2] / hy
    return np.stack([(x + 1) / 2 * width, (1 - y) / 2 * height], axis=-1)


@pytest.mark.parametrize("up", ["z", "y"])
def test_camera_matches_the_pinhole_camera(small_walk, up):
    from mitsuba_scenes.cameras import view_camera

    camera = view_camera(small_walk, 5, "45", 640, 360, fov_deg=35.0)
    stage = wusd.usd_stage(small_walk, camera=camera, up=up)
    cam = UsdGeom.Camera(stage.GetPrimAtPath("/walker/camera"))
    gf = cam.GetCamera(Usd.TimeCode.Default())
    assert gf.GetFieldOfView(Gf.Camera.FOVHorizontal) == pytest.approx(35.0, abs=1e-4)
    assert gf.aspectRatio == pytest.approx(640 / 360, rel=1e-6)
    near, far = cam.GetClippingRangeAttr().Get()
    assert near == pytest.approx(camera.near_clip) and far > np.linalg.norm(camera.target - camera.eye)
    C = C_YUP if up == "y" else np.eye(3)
    pts = small_walk.centers[5]  # the ellipsoid centres of the frame the camera frames
    np.testing.assert_allclose(usd_pixels(stage, pts @ C.T, 640, 360), camera.project(pts)[0], atol=1e-3)


def test_camera_is_duck_typed_and_checked(small_walk):
    cam = SimpleNamespace(eye=[0.0, -5.0, 1.0], target=[0.0, 0.0, 1.0], up=[0, 0, 1], fov_deg=60, width=100,
                          height=50)
    stage = wusd.usd_stage(small_walk, camera=cam)
    M = np.array(UsdGeom.Xformable(stage.GetPrimAtPath("/walker/camera"))
                 .ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
    np.testing.assert_allclose(M[:3, 3], cam.eye, atol=1e-12)
    np.testing.assert_allclose(M[:3, :3] @ [0, 0, -1], [0, 1, 0], atol=1e-12)  # looks at the target
    np.testing.assert_allclose(M[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)  # image up is {W} up
    for bad, match in [({"fov_deg": 180}, r"camera.fov_deg must be in \(0, 180\)"),
                       ({"target": cam.eye}, "camera.target must differ"),
                       ({"up": [0, 1, 0]}, "camera.up must be non-zero and not parallel"),
                       ({"width": 0}, "camera.width must be an integer >= 1")]:
        with pytest.raises(ValueError, match=match):
            wusd.usd_stage(small_walk, camera=SimpleNamespace(**{**vars(cam), **bad}))
    with pytest.raises(ValueError, match="missing fov_deg"):
        wusd.usd_stage(small_walk, camera=SimpleNamespace(eye=cam.eye, target=cam.target, up=cam.up, width=1,
                                                          height=1))


def test_existing_files_are_never_replaced_without_overwrite(small_walk, tmp_path, monkeypatch):
    out = tmp_path / "walk.usda"
    out.write_text("old")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        small_walk.to_usd(out)
    with monkeypatch.context() as patch:  # refused before any stage is built
        patch.setattr(wusd, "usd_stage", lambda *a, **kw: pytest.fail("built a stage for a refused path"))
        with pytest.raises(FileExistsError):
            small_walk.to_usd(out)
    assert out.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["walk.usda"]
    small_walk.to_usd(out, overwrite=True)
    assert Usd.Stage.Open(str(out)).GetPrimAtPath("/walker/figure/head").IsValid()
    (tmp_path / "dir.usda").mkdir()
    with pytest.raises(IsADirectoryError):
        small_walk.to_usd(tmp_path / "dir.usda", overwrite=True)
    (tmp_path / "link.usdc").symlink_to(out)
    with pytest.raises(ValueError, match="not a regular file"):
        small_walk.to_usd(tmp_path / "link.usdc", overwrite=True)
    assert sorted(os.listdir(tmp_path)) == ["dir.usda", "link.usdc", "walk.usda"]


def test_a_failed_export_leaves_nothing_behind(small_walk, tmp_path, monkeypatch):
    layer = SimpleNamespace(Export=lambda name: False)
    monkeypatch.setattr(wusd, "usd_stage", lambda *a, **kw: SimpleNamespace(GetRootLayer=lambda: layer))
    with pytest.raises(OSError, match="USD could not write"):
        wusd.write_usd(small_walk, tmp_path / "walk.usdc")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kw, match", [
    ({"path": "walk.abc"}, r"path must end in \.usda, \.usdc, \.usd"),
    ({"path": "walk.usdz"}, r"path must end in \.usda, \.usdc, \.usd"),
    ({"up": "x"}, "up must be one of 'z', 'y', got 'x'"),
    ({"fps": 0}, r"fps must be in \(0, 10000\]"),
])
def test_bad_options_name_the_parameter(small_walk, tmp_path, kw, match):
    path = tmp_path / kw.pop("path", "walk.usda")
    with pytest.raises(ValueError, match=match):
        wusd.write_usd(small_walk, path, **kw)
    assert os.listdir(tmp_path) == []


def test_motion_checks(small_walk):
    with pytest.raises(ValueError, match="motion.meta\\['fps'\\] must be in"):
        wusd.usd_stage(replace(small_walk, meta={"fps": -1.0}))
    with pytest.raises(ValueError, match="fps must be given"):
        wusd.time_codes(SimpleNamespace(times=np.zeros(1), meta={}))
    with pytest.raises(ValueError, match="motion.times must be"):
        wusd.time_codes(SimpleNamespace(times=np.array([0.0, 0.1, 0.1]), meta={}))
    names = ("1head",) + small_walk.segments[1:]
    with pytest.raises(ValueError, match="motion.segments names must be USD identifiers"):
        wusd.usd_stage(replace(small_walk, segments=names))


def test_quaternions_reproduce_rotations_and_stay_sign_continuous():
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(40, 3))
    angles = np.r_[rng.uniform(-np.pi, np.pi, 36), np.pi, -np.pi, 1e-9, np.pi - 1e-9]
    R = np.stack([rodrigues(a, t) for a, t in zip(axes, angles)])
    q = wusd.quaternions_from_matrices(R)
    w, v = q[:, 0], q[:, 1:]
    K = np.stack([np.cross(np.eye(3), x) for x in v])  # [v]x, so R(q) = I + 2w[v]x + 2[v]x^2
    np.testing.assert_allclose(np.eye(3) + 2 * w[:, None, None] * K + 2 * K @ K, R, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    spin = wusd.quaternions_from_matrices(rodrigues([0, 0, 1], np.linspace(0, 4 * np.pi, 50)))
    smooth = wusd._sign_continuous(spin)
    assert np.all(np.sum(smooth[1:] * smooth[:-1], axis=1) > 0.9)


def test_missing_pxr_names_the_extra(small_walk, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pxr", None)
    with pytest.raises(ImportError, match=r'pip install "walker\[usd\]"'):
        small_walk.to_usd(tmp_path / "walk.usda")
    assert os.listdir(tmp_path) == []


def test_import_walker_and_a_walk_do_not_import_pxr():
    code = "import sys, walker; walker.walk(walker.HumanModel(), 1.3, 1, 4); assert 'pxr' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("kwargs, name", [
    *[({"motion": m}, "motion must be a walker.Motion") for m in (None, "walk.npz", {}, 5, [0])],
    *[({"fps": f}, r"fps must be (in \(0, 10000\]|a)") for f in (1e300, 1e4 + 1, 0.0, -1.0, float("nan"), "x", True)],
    *[({"floor": f}, "floor must be True or False") for f in ("no", "False", None, 1, 0.0)],
    *[({"up": u}, "up must be one of") for u in ([], {}, "x", None)],
], ids=repr)
@pytest.mark.parametrize("write", [False, True])
def test_hostile_inputs_are_refused_naming_the_parameter(small_walk, tmp_path, kwargs, name, write):
    """Hostile inputs: a ValueError naming the parameter, before anything is written."""
    kwargs = dict(kwargs)
    motion = kwargs.pop("motion", small_walk)
    target = tmp_path / "a.usda"
    with pytest.raises(ValueError, match=name):
        if write:
            wusd.write_usd(motion, target, **kwargs)
        else:
            wusd.usd_stage(motion, **kwargs)
    assert not target.exists()
