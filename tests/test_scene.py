"""The renderer-neutral frame description and the package's lazy imports."""

import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

from mitsuba_scenes.cameras import walk_direction
from mitsuba_scenes.cameras import Camera
from mitsuba_scenes.scene import DEFAULT_COLORS, FLOOR_COLOR, Floor, FrameScene, describe
from walker import SEGMENTS


@pytest.fixture(scope="module")
def walk(short_walk):
    return short_walk


def test_describe_copies_the_frame(walk):
    f = walk.n_frames - 1
    s = describe(walk, f, "side", 64, 48)
    assert s.names == tuple(walk.segments) and s.n_shapes == 16
    assert np.array_equal(s.centers, walk.centers[f]) and np.array_equal(s.rotations, walk.rotations[f])
    assert np.array_equal(s.semi_axes, walk.frame_semi_axes(f))
    assert (s.frame, s.time_s, s.view) == (f, float(walk.times[f]), "side")
    assert (s.camera.width, s.camera.height) == (64, 48)
    assert np.array_equal(s.light_position, s.camera.eye)
    dist = np.linalg.norm(s.camera.eye - s.camera.target)
    assert np.allclose(s.light_intensity, math.pi * dist ** 2)
    for arr in (s.centers, s.semi_axes, s.rotations, s.colors, s.light_intensity):
        assert arr.dtype == np.float64


def test_ellipsoid_transform(walk):
    """to_world = [R diag(a) | c] maps the unit sphere onto {p : |diag(1/a) R^T (p - c)| = 1}."""
    s = describe(walk, 1, "45", 32, 24)
    T = s.to_world()
    u = np.random.default_rng(3).normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    for k in range(s.n_shapes):
        p = u @ T[k, :3, :3].T + T[k, :3, 3]
        local = (p - s.centers[k]) @ s.rotations[k] / s.semi_axes[k]
        assert np.allclose(np.linalg.norm(local, axis=1), 1.0, atol=1e-12)
    assert np.array_equal(T[:, 3], np.tile([0, 0, 0, 1.0], (16, 1)))


def test_colors_default_and_override(walk):
    assert set(DEFAULT_COLORS) == set(SEGMENTS)
    vals = np.array(list(DEFAULT_COLORS.values()))
    assert np.all((vals > 0) & (vals < 1))
    s = describe(walk, 0, "45", 16, 12)
    assert np.array_equal(s.colors, np.array([DEFAULT_COLORS[n] for n in SEGMENTS]))
    s = describe(walk, 0, "45", 16, 12, colors={"head": (0.9, 0.1, 0.2), "left_foot": 0.3})
    assert np.allclose(s.colors[SEGMENTS.index("head")], [0.9, 0.1, 0.2])
    assert np.allclose(s.colors[SEGMENTS.index("left_foot")], [0.3, 0.3, 0.3])
    assert np.allclose(s.colors[SEGMENTS.index("chest")], DEFAULT_COLORS["chest"])
    with pytest.raises(ValueError, match=r"colors has unknown segment names \['nose'\]"):
        describe(walk, 0, "45", 16, 12, colors={"nose": (1, 0, 0)})
    with pytest.raises(ValueError, match=r"colors\['head'\] must be an RGB triple .* \[0, 1\]"):
        describe(walk, 0, "45", 16, 12, colors={"head": (1.5, 0, 0)})
    with pytest.raises(ValueError, match=r"light_intensity must be an RGB triple"):
        describe(walk, 0, "45", 16, 12, light_intensity=-1.0)


def test_floor(walk):
    s = describe(walk, 0, "45", 16, 12)
    assert isinstance(s.floor, Floor) and s.floor.center[2] == 0.0
    assert np.allclose(s.floor.color, FLOOR_COLOR)
    origins = walk.body[:, :2, 3]
    dist = np.linalg.norm(s.camera.eye - s.camera.target)
    # the floor extends under the whole walk and well past the camera
    assert np.all(np.abs(origins - s.floor.center[:2]) + 2 * dist < s.floor.half_size_m)
    assert describe(walk, 0, "45", 16, 12, floor=False).floor is None
    s = describe(walk, 0, "45", 16, 12, floor_half_size_m=3.0, floor_color=(0.2, 0.3, 0.4))
    assert s.floor.half_size_m == 3.0 and np.allclose(s.floor.color, [0.2, 0.3, 0.4])
    with pytest.raises(ValueError, match="floor=False"):
        describe(walk, 0, "45", 16, 12, floor=False, floor_color=0.5)


def test_frame_scene_pickles_small(walk):
    s = describe(walk, 2, "45", 64, 48)
    blob = pickle.dumps(s)
    assert len(blob) < 10_000
    t = pickle.loads(blob)
    for name in ("centers", "semi_axes", "rotations", "colors", "light_position", "light_intensity"):
        assert np.array_equal(getattr(t, name), getattr(s, name))
    assert np.array_equal(t.camera.eye, s.camera.eye) and t.camera.fov_deg == s.camera.fov_deg
    assert t.floor.half_size_m == s.floor.half_size_m


def test_frame_scene_validation(walk):
    s = describe(walk, 0, "45", 16, 12)
    base = dict(names=s.names, centers=s.centers, semi_axes=s.semi_axes, rotations=s.rotations, colors=s.colors,
                camera=s.camera, light_position=s.light_position, light_intensity=s.light_intensity)
    for field, value, match in [
        ("centers", s.centers[:3], r"centers must have shape \(16, 3\)"),
        ("semi_axes", -s.semi_axes, r"semi_axes must be > 0"),
        ("rotations", s.rotations[..., :2], r"rotations must have shape"),
        ("colors", s.colors + 1.0, r"colors must be linear RGB albedos in \[0, 1\]"),
        ("camera", "45", r"camera must be a Camera"),
        ("names", ("a", "a"), r"names must be a non-empty tuple of distinct"),
    ]:
        with pytest.raises(ValueError, match=match):
            FrameScene(**{**base, field: value})
    with pytest.raises(ValueError, match=r"center must lie on the floor z = 0"):
        Floor(1.0, (0, 0, 0.1), (0.5, 0.5, 0.5))


def test_camera_is_frozen():
    cam = Camera((1, 0, 0), (0, 0, 0), (0, 0, 1), 40, 8, 8)
    with pytest.raises(AttributeError):
        cam.fov_deg = 30


def test_walk_direction_of_a_real_walk(walk):
    d = walk_direction(walk)
    assert d[2] == 0.0 and np.isclose(np.linalg.norm(d), 1.0)
    assert d @ (walk.body[-1, :3, 3] - walk.body[0, :3, 3]) > 0


def test_imports_stay_free_of_mitsuba():
    """`import walker` and `import mitsuba_scenes` (and its NumPy parts) must not import mitsuba."""
    code = (
        "import sys\n"
        "import walker, mitsuba_scenes\n"
        "assert 'mitsuba' not in sys.modules and 'drjit' not in sys.modules, 'package import'\n"
        "mitsuba_scenes.describe, mitsuba_scenes.Camera, mitsuba_scenes.FrameScene, mitsuba_scenes.reference\n"
        "import mitsuba_scenes.cameras\n"
        "assert 'mitsuba' not in sys.modules and 'drjit' not in sys.modules, 'lazy names'\n"
        "mitsuba_scenes.scene_dict\n"
        "assert 'mitsuba' not in sys.modules, 'scene_dict attribute'\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=_repo_root())
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def _repo_root():
    import pathlib

    return str(pathlib.Path(__file__).resolve().parents[1])


def test_describe_rejects_what_is_not_a_motion_or_a_flag(walk):
    with pytest.raises(ValueError, match="motion must be a walker.Motion"):
        describe("walk.npz", 0)
    with pytest.raises(ValueError, match="floor must be True or False"):
        describe(walk, 0, floor="no")


def test_view_45_may_be_given_as_a_number(walk):
    a, b = describe(walk, 3, view=45), describe(walk, 3, view="45")
    assert a.view == b.view == "45"
    np.testing.assert_array_equal(a.camera.eye, b.camera.eye)
    with pytest.raises(ValueError, match="view"):
        describe(walk, 3, view=30)


class _WholeWalkCounter(np.ndarray):
    """A Motion array that counts the NumPy operations reading it whole (all F frames at once)."""

    calls = 0
    frames = 0  # F of the motion under test

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        plain = [np.asarray(x) if isinstance(x, _WholeWalkCounter) else x for x in inputs]
        if any(isinstance(x, _WholeWalkCounter) and x.ndim and len(x) == x.frames for x in inputs):
            type(self).calls += 1
        return getattr(ufunc, method)(*plain, **kwargs)


def _counted_motion(walk):
    import dataclasses

    _WholeWalkCounter.frames = walk.n_frames
    return dataclasses.replace(walk, **{name: getattr(walk, name).view(_WholeWalkCounter)
                                        for name in ("centers", "rotations", "body")})


def test_describing_a_frame_does_not_read_the_whole_walk(walk, monkeypatch):
    """Describing frames is O(1) each: the walk-wide framing (direction, height, bounds, floor) is computed once
    per motion, for every view and option, then no frame's description reads all frames again."""
    import dataclasses

    from mitsuba_scenes import cameras

    motion = _counted_motion(walk)
    computed = []
    half_extents = cameras._half_extents
    monkeypatch.setattr(cameras, "_half_extents", lambda m: computed.append(m) or half_extents(m))
    describe(motion, 0)
    assert len(computed) == 1 and _WholeWalkCounter.calls > 0
    _WholeWalkCounter.calls = 0
    views = [("45", {}), ("side", {"track": False}), ("front", {}), ("45", {"azimuth_deg": 10.0})]
    for f in range(0, motion.n_frames, 7):
        for view, opts in views:
            describe(motion, f, view, 32, 24, **opts)
    assert _WholeWalkCounter.calls == 0 and len(computed) == 1
    describe(dataclasses.replace(walk), 0)
    assert len(computed) == 2  # another Motion: its own framing


def test_walk_framing_cache_follows_the_motion(walk):
    """The cache holds a motion weakly and redoes an entry whose arrays were replaced."""
    import dataclasses
    import gc
    import weakref

    from mitsuba_scenes import cameras

    moved = dataclasses.replace(walk, body=walk.body.copy())
    before = describe(moved, 0, "45", 32, 24, track=False)
    assert moved in cameras._FRAMING
    body = walk.body.copy()
    body[:, 0, 3] += 5.0
    object.__setattr__(moved, "body", body)  # a frozen field swapped: the cached framing must not be reused
    after = describe(moved, 0, "45", 32, 24, track=False)
    assert after.floor.center[0] == pytest.approx(before.floor.center[0] + 5.0)
    ref = weakref.ref(moved)
    del moved
    gc.collect()
    assert ref() is None  # the cache did not keep the motion alive


def test_a_figure_beyond_the_coordinate_bound_is_refused_naming_the_frame():
    """A Motion moved to 1e20 m used to fail deep in the camera code ("up must be non-zero ...")."""
    import dataclasses

    import walker
    from mitsuba_scenes.scene import describe

    m = walker.walk(walker.HumanModel(), 1.3, 1, 4)
    far = dataclasses.replace(m, centers=m.centers + np.array([1e20, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"motion frame 2 lies 1e\+20 m from the origin; positions must be within "
                                         r"1e\+07 m"):
        describe(far, 2)
    near = dataclasses.replace(m, centers=m.centers + np.array([9e6, 0.0, 0.0]))
    assert describe(near, 2).frame == 2  # 9e6 m: still inside


def test_strobe_scene_refuses_what_is_not_a_motion_or_frames():
    import walker
    from mitsuba_scenes.strobe import strobe_scene

    m = walker.walk(walker.HumanModel(), 1.3, 1, 4)
    with pytest.raises(ValueError, match="motion must be a walker.Motion, got NoneType"):
        strobe_scene(None, [0])
    for bad in (3, {0: 1}, "01"):
        with pytest.raises(ValueError, match="frames must be a sequence of frame indices"):
            strobe_scene(m, bad)


def test_scene_consumers_refuse_what_is_not_a_scene_and_bad_flags():
    import walker
    from mitsuba_scenes import reference
    from mitsuba_scenes.mitsuba import scene_dict_from

    m = walker.walk(walker.HumanModel(), 1.3, 1, 4)
    for bad in (None, "x", {}, m):
        with pytest.raises(ValueError, match="scene must be a FrameScene"):
            scene_dict_from(bad)
        with pytest.raises(ValueError, match="scene must be a FrameScene"):
            reference.render(bad)
    fs = describe(m, 0, "45", 16, 12)
    for bad in ("yes", "False", 1, None):
        with pytest.raises(ValueError, match="alpha must be True or False"):
            scene_dict_from(fs, alpha=bad)
        with pytest.raises(ValueError, match="shadows must be True or False"):
            reference.render(fs, shadows=bad)
    with pytest.raises(ValueError, match="integrator must be a Mitsuba integrator dict or None"):
        scene_dict_from(fs, integrator="direct")


def test_frame_scene_refuses_scaled_rotations_and_bad_times_and_intensities():
    import dataclasses

    import walker

    fs = describe(walker.walk(walker.HumanModel(), 1.3, 1, 4), 0, "45", 16, 12)
    for R in (2 * fs.rotations, -fs.rotations):
        with pytest.raises(ValueError, match="rotations must be proper rotations"):
            dataclasses.replace(fs, rotations=R)
    with pytest.raises(ValueError, match="time_s must be"):
        dataclasses.replace(fs, time_s=float("nan"))
    for bad in (True, 1e300, "grey"):
        with pytest.raises(ValueError, match="light_intensity must be an RGB triple"):
            dataclasses.replace(fs, light_intensity=bad)


@pytest.mark.parametrize("kw, match", [({"floor_half_size_m": -1}, r"floor_half_size_m must be in \(0"),
                                       ({"floor_color": "grey"}, "floor_color must be an RGB triple")])
def test_floor_options_are_named_as_passed(kw, match):
    import walker

    with pytest.raises(ValueError, match=match):
        describe(walker.walk(walker.HumanModel(), 1.3, 1, 4), 0, **kw)


def test_names_with_a_nul_character_are_refused_naming_the_parameter(tmp_path):
    import walker
    from mitsuba_scenes.exr import read_exr
    from mitsuba_scenes.render import render_sequence

    with pytest.raises(ValueError, match="path must be a file name"):
        walker.Motion.load("bad\0name")
    with pytest.raises(ValueError, match="path must name an EXR file"):
        read_exr("bad\0name")
    with pytest.raises(ValueError, match="out_dir must be a folder name"):
        render_sequence(walker.walk(walker.HumanModel(), 1.3, 1, 4), "bad\0dir")
