"""Camera sweeps (mitsuba_scenes.sweeps): Python and TOML shots, built-ins, frame bookkeeping, clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mitsuba_scenes import cameras
from mitsuba_scenes.cameras import Camera
from mitsuba_scenes.scene import describe
from mitsuba_scenes.sweeps import (BUILTIN_SWEEPS, OrbitShot, Sweep, ViewShot, builtin_sweep, load_sweep,
                                   sweep_from_dict)

TOUR = """
name = "tour"
description = "a test sweep"

[[shots]]
kind = "view"
view = "45"
frames = 2
track = false

[[shots]]
kind = "orbit"
azimuth_from_deg = 0
azimuth_to_deg = 90
elevation_deg = 10
distance_m = 5.0
frames = 4

[[shots]]
kind = "view"
camera = { eye = [6.0, -4.0, 2.0], target = [1.0, 0.0, 0.9], up = [0.0, 0.0, 1.0], fov_deg = 35.0 }
"""


def _tour_python():
    return Sweep((ViewShot("45", frames=2, options={"track": False}),
                  OrbitShot(0, 90, elevation_deg=10, distance_m=5.0, frames=4),
                  ViewShot(((6.0, -4.0, 2.0), (1.0, 0.0, 0.9), (0.0, 0.0, 1.0), 35.0))), name="tour")


def test_toml_equals_python(tmp_path):
    p = tmp_path / "tour.toml"
    p.write_text(TOUR)
    assert load_sweep(p) == _tour_python()


def test_frame_views_and_open_last_shot():
    sw = _tour_python()
    assert sw.fixed_frames == 6 and sw.open_ended
    views = sw.frame_views(9)
    assert [v.label for v in views] == ["45"] * 2 + ["orbit"] * 4 + ["custom"] * 3
    assert [v.options.get("azimuth_deg") for v in views[2:6]] == [0.0, 30.0, 60.0, 90.0]
    assert all(v.options["distance_m"] == 5.0 and v.options["elevation_deg"] == 10.0 for v in views[2:6])
    assert dict(views[0].options) == {"track": False}


def test_closed_sweep_has_a_fixed_length():
    sw = Sweep((ViewShot("side", frames=3), OrbitShot(90, 45, frames=1)))
    assert sw.n_frames(100) == 4
    assert sw.frame_views(100)[-1].options["azimuth_deg"] == 90.0  # a 1-frame orbit sits at its start


def test_too_few_frames_is_an_error():
    with pytest.raises(ValueError, match="needs 7 frames but only 6 are available"):
        _tour_python().frame_views(6)
    with pytest.raises(ValueError, match="needs 4 frames but only 3"):
        Sweep((ViewShot("side", frames=4),)).n_frames(3)


@pytest.mark.parametrize("name, view", [("45", "45"), ("side", "side")])
def test_builtin_sweeps_are_the_fixed_paper_views(name, view):
    sw = builtin_sweep(name)
    assert load_sweep(name) == sw and name in BUILTIN_SWEEPS
    (shot,) = sw.shots
    assert isinstance(shot, ViewShot) and shot.view == view and shot.frames is None
    assert dict(shot.options) == {"track": False}
    assert len(sw.frame_views(17)) == 17


def _walking_motion(n=6):
    import walker
    from walker import JOINT_GROUPS, SEGMENTS, Motion

    m = walker.HumanModel()
    j = m.standing_joints()
    body = np.repeat(m.standing_body()[None], n, axis=0)
    body[:, 0, 3] = np.linspace(0.0, 1.0, n)
    c, R = m.segment_poses(j, body)
    return Motion(times=np.arange(n) * 0.1, segments=SEGMENTS, centers=c, semi_axes=np.asarray(m.semi_axes),
                  rotations=R, joints={k: np.repeat(np.asarray(j[k])[None], n, 0) for k in JOINT_GROUPS},
                  body=body, phase={"right": np.zeros(n, int), "left": np.zeros(n, int)},
                  contact={"right": np.ones(n, bool), "left": np.ones(n, bool)})


def test_orbit_places_the_camera_at_the_azimuth_elevation_and_distance():
    motion = _walking_motion()
    walk_dir = cameras.walk_direction(motion)
    right = np.cross(walk_dir, [0.0, 0.0, 1.0])  # azimuth turns toward the walker's right (cameras.py)
    shot = OrbitShot(0, 90, elevation_deg=10, distance_m=5.0, frames=4)
    for k, v in enumerate(shot.views(4)):
        cam = describe(motion, k, v.view, 64, 48, **v.options).camera
        off = cam.eye - cam.target
        assert math.isclose(np.linalg.norm(off), 5.0, rel_tol=1e-12)
        assert math.isclose(math.degrees(math.asin(off[2] / 5.0)), 10.0, abs_tol=1e-9)
        az = math.degrees(math.atan2(off @ right, off @ walk_dir))
        assert math.isclose(az, 30.0 * k, abs_tol=1e-9)
        # tracking: the target stays above this frame's {B} origin
        np.testing.assert_allclose(cam.target[:2], motion.body[k, :2, 3], atol=1e-12)


def test_explicit_camera_shot_is_used_as_given():
    sw = _tour_python()
    v = sw.frame_views(7)[-1]
    cam = describe(_walking_motion(), 0, v.view, 32, 24, **v.options).camera
    np.testing.assert_array_equal(cam.eye, [6.0, -4.0, 2.0])
    assert cam.fov_deg == 35.0 and (cam.width, cam.height) == (32, 24)


def test_a_camera_object_is_accepted():
    cam = Camera([4, 4, 2], [0, 0, 1], [0, 0, 1], 40, 16, 12)
    assert ViewShot(cam, frames=2).views(2)[0].view is cam


@pytest.mark.parametrize("shot, match", [
    ({"kind": "pan"}, r"shots\[0\]\.kind must be one of 'view', 'orbit', got 'pan'"),
    ({"view": "45"}, r"shots\[0\]\.kind must be one of 'view', 'orbit', got None"),
    ({"kind": "view", "view": "top"}, r"shots\[0\]: view must be one of '45', 'side', 'front'"),
    ({"kind": "view", "view": "45", "zoom": 2}, r"unknown key\(s\) \['zoom'\] for kind 'view'; allowed: kind"),
    ({"kind": "view"}, "exactly one of 'view'"),
    ({"kind": "view", "view": "45", "frames": 0}, "frames must be an integer >= 1"),
    ({"kind": "view", "view": "45", "track": "yes"}, "track must be true or false"),
    ({"kind": "view", "camera": {"eye": [1, 0, 0], "target": [0, 0, 0]}},
     "camera must be a table with exactly the keys eye, target, up, fov_deg"),
    ({"kind": "view", "camera": {"eye": [0, 0, 0], "target": [0, 0, 0], "up": [0, 0, 1], "fov_deg": 40}},
     "target must differ from eye"),
    ({"kind": "orbit", "azimuth_to_deg": 90}, "azimuth_from_deg is required for kind 'orbit'"),
    ({"kind": "orbit", "azimuth_from_deg": 0, "azimuth_to_deg": 90, "elevation_deg": 95},
     r"elevation_deg must be in \[-89, 89\] degrees"),
    ({"kind": "orbit", "azimuth_from_deg": 0, "azimuth_to_deg": 90, "distance_m": -1},
     r"distance_m must be in \(0, 100000\] m"),
    ({"kind": "orbit", "azimuth_from_deg": 0, "azimuth_to_deg": 90, "view": "45"},
     r"unknown key\(s\) \['view'\] for kind 'orbit'"),
])
def test_bad_shot_content_names_the_key(shot, match):
    with pytest.raises(ValueError, match=match):
        sweep_from_dict({"shots": [shot]})


@pytest.mark.parametrize("data, match", [
    ({}, r"shots must be a non-empty array of tables"),
    ({"shots": []}, r"shots must be a non-empty array of tables"),
    ({"shots": [{"kind": "view", "view": "45"}], "camera": 1}, r"unknown top-level key\(s\) \['camera'\]"),
    ({"shots": [{"kind": "view", "view": "45"}, {"kind": "view", "view": "side", "frames": 2}]},
     r"shots\[0\]\.frames must be set"),
    ({"shots": ["45"]}, r"shots\[0\] must be a table"),
])
def test_bad_sweep_structure(data, match):
    with pytest.raises(ValueError, match=match):
        sweep_from_dict(data)


def test_bad_toml_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[[shots]\nkind = ")
    with pytest.raises(ValueError, match="is not valid TOML"):
        load_sweep(p)
    p.write_text('[[shots]]\nkind = "orbit"\nazimuth_from_deg = 0\n')
    with pytest.raises(ValueError, match=r"bad\.toml'?: shots\[0\]: azimuth_to_deg is required"):
        load_sweep(p)


def test_missing_file_and_unknown_builtin(tmp_path):
    with pytest.raises(FileNotFoundError, match="built-in sweeps: 45, side"):
        load_sweep(tmp_path / "none.toml")
    with pytest.raises(ValueError, match="name must be one of '45', 'side'"):
        builtin_sweep("front")


def test_python_shot_validation():
    with pytest.raises(ValueError, match="options has unknown key"):
        ViewShot("45", options={"colour": 1})
    with pytest.raises(ValueError, match="only apply to a named view"):
        ViewShot(((5, 0, 1), (0, 0, 1), (0, 0, 1), 40), options={"track": True})
    with pytest.raises(ValueError, match=r"shots\[1\] must be a ViewShot or OrbitShot"):
        Sweep((ViewShot("45", frames=1), "side"))
    with pytest.raises(ValueError, match="shots must hold at least one shot"):
        Sweep(())


@pytest.mark.parametrize("bad", [None, 3, ["45"]])
def test_load_sweep_refuses_what_is_not_a_name_or_path(bad):
    from mitsuba_scenes.sweeps import load_sweep

    with pytest.raises(ValueError, match="source must be a built-in sweep name .* or the path of a TOML file"):
        load_sweep(bad)


@pytest.mark.parametrize("bad", [None, 3, "45"])
def test_sweep_refuses_shots_that_are_not_a_sequence(bad):
    from mitsuba_scenes.sweeps import Sweep

    with pytest.raises(ValueError, match="shots must be a sequence of ViewShot / OrbitShot"):
        Sweep(bad)


@pytest.mark.parametrize("options, match", [({"fov_deg": -5}, "fov_deg must be in"), ({"fill": 9}, "fill must be in"),
                                            ({"distance_m": float("nan")}, "distance_m must be in"),
                                            ({"azimuth_deg": "x"}, "azimuth_deg must be a number")])
def test_a_shots_camera_options_are_checked_when_it_is_made(options, match):
    from mitsuba_scenes.sweeps import ViewShot

    with pytest.raises(ValueError, match=match):
        ViewShot("45", options=options)


def test_shot_options_must_be_a_mapping():
    from mitsuba_scenes.sweeps import ViewShot

    with pytest.raises(ValueError, match="options must be a mapping of camera options, got str"):
        ViewShot("45", options="abc")
