"""walker.clinical: clinical gait angles on hand-built poses with known angles, left/right symmetry, gait events,
time-normalised cycles and the normative features."""

import numpy as np
import pytest

import walker
from walker.gait.foot_roll import FootRoll
from walker.gait.footprints import STEP_WIDTH_PER_M, TOE_OUT_RAD
from walker import clinical
from walker._geometry import rot_x, rot_y, rot_z

LEG = ("thigh", "shank", "foot")


@pytest.fixture(scope="module")
def standing():
    """The model standing: joints, {B} pose, segment rotations and centres (one frame)."""
    model = walker.HumanModel(1.75)
    joints = {k: v[None] for k, v in model.standing_joints().items()}
    body = model.standing_body()[None]
    centers, rotations = model.segment_poses(joints, body)
    return model, joints, body, centers, rotations


def _motion(standing, rotations, body=None):
    model, joints, body0, centers, _ = standing
    one = {"right": np.array([1]), "left": np.array([1])}
    return walker.Motion(times=np.array([0.0]), segments=walker.SEGMENTS, centers=centers,
                         semi_axes=model.semi_axes, rotations=rotations, joints=joints,
                         body=body0 if body is None else body, phase=one,
                         contact={"right": np.array([True]), "left": np.array([True])})


def _turned(standing, parts, R):
    """The standing rotations with the named segments turned by the world rotation R (3, 3)."""
    rot = standing[4].copy()
    for name in parts:
        k = walker.SEGMENTS.index(name)
        rot[0, k] = R @ rot[0, k]
    return rot


def _read(m, side="right"):
    return {k: float(v[0]) for k, v in clinical.angles(m).side(side).items()}


def test_quiet_standing(standing):
    """Standing: the marker pelvis tilts 12 deg anteriorly, so the hip reads 12 deg of flexion; all else 0."""
    for side in ("right", "left"):
        a = _read(_motion(standing, standing[4]), side)
        assert a.pop("pelvic_tilt") == pytest.approx(clinical.STANDING_PELVIC_TILT_DEG)
        assert a.pop("hip_flexion") == pytest.approx(clinical.STANDING_PELVIC_TILT_DEG)
        assert max(abs(v) for v in a.values()) < 1e-9


@pytest.mark.parametrize("side, sign", [("right", 1.0), ("left", -1.0)])
def test_sagittal_angles_of_known_poses(standing, side, sign):
    """Knee forward by 30 deg (hip flexion), the shank back by 40 deg (knee flexion), toes up by 10 deg
    (dorsiflexion): rotations about the lateral axis (world y), read the same on both sides."""
    legs = [f"{side}_{p}" for p in LEG]
    a = _read(_motion(standing, _turned(standing, legs, rot_y(np.radians(-30.0)))), side)
    assert a["hip_flexion"] == pytest.approx(42.0) and abs(a["knee_flexion"]) < 1e-9
    assert abs(a["ankle_dorsiflexion"]) < 1e-9 and abs(a["hip_adduction"]) < 1e-9
    a = _read(_motion(standing, _turned(standing, legs[1:], rot_y(np.radians(40.0)))), side)
    assert a["knee_flexion"] == pytest.approx(40.0) and a["hip_flexion"] == pytest.approx(12.0)
    a = _read(_motion(standing, _turned(standing, legs[2:], rot_y(np.radians(-10.0)))), side)
    assert a["ankle_dorsiflexion"] == pytest.approx(10.0) and abs(a["knee_flexion"]) < 1e-9


@pytest.mark.parametrize("side, out", [("right", -1.0), ("left", 1.0)])
def test_frontal_and_transverse_angles_of_known_poses(standing, side, out):
    """The leg turned toes-out by 8 deg about the vertical (world z: clockwise for the right leg), abducted
    by 6 deg (the foot away from the midline, about world x): external rotation and toe-out read negative,
    abduction negative, on both sides."""
    legs = [f"{side}_{p}" for p in LEG]
    a = _read(_motion(standing, _turned(standing, legs, rot_z(np.radians(8.0 * out)))), side)
    assert a["hip_rotation"] == pytest.approx(-8.0) and a["foot_progression"] == pytest.approx(-8.0)
    a = _read(_motion(standing, _turned(standing, legs, rot_x(np.radians(6.0 * out)))), side)
    assert a["hip_adduction"] == pytest.approx(-6.0) and abs(a["hip_rotation"]) < 1e-9


def test_pelvic_obliquity_and_rotation_of_known_poses(standing):
    """The marker pelvis at tilt 12, the right side 5 deg up (about the walking direction) and 6 deg forward
    (about the vertical), in the Cardan order: +5 / +6 on the right, -5 / -6 on the left."""
    tilt = rot_y(np.radians(clinical.STANDING_PELVIC_TILT_DEG))
    waist = tilt @ rot_x(np.radians(-5.0)) @ rot_z(np.radians(6.0)) @ tilt.T  # the waist under that pelvis
    rot = _turned(standing, ["waist"], waist)
    r, left = _read(_motion(standing, rot), "right"), _read(_motion(standing, rot), "left")
    assert r["pelvic_obliquity"] == pytest.approx(5.0) and left["pelvic_obliquity"] == pytest.approx(-5.0)
    assert r["pelvic_rotation"] == pytest.approx(6.0) and left["pelvic_rotation"] == pytest.approx(-6.0)
    assert r["pelvic_tilt"] == pytest.approx(12.0) and left["pelvic_tilt"] == pytest.approx(12.0)


def test_progression_is_the_walking_direction(standing):
    """Turning the whole figure and {B} about the vertical changes nothing."""
    R = rot_z(np.radians(70.0))
    rot = np.einsum("ij,fsjk->fsik", R, standing[4])
    body = standing[2].copy()
    body[0, :3, :3] = R @ body[0, :3, :3]
    a, b = _read(_motion(standing, rot, body)), _read(_motion(standing, standing[4]))
    assert a == pytest.approx(b, abs=1e-9)


@pytest.fixture(scope="module")
def walk():
    return walker.walk(walker.HumanModel(1.75), 1.3, 8, 20)


def test_both_sides_read_the_same_in_symmetric_walking(walk):
    r, left = clinical.cycles(walk, "right"), clinical.cycles(walk, "left")
    for name in clinical.ANGLES:
        np.testing.assert_allclose(r.mean[name], left.mean[name], atol=1e-9, err_msg=name)
    np.testing.assert_allclose(r.mean["knee_adduction"], 0.0, atol=1e-9)  # a hinge knee


def test_events_and_cycles_of_a_known_walk(walk):
    sps = 20
    ev = clinical.events(walk)
    np.testing.assert_array_equal(ev.heel_strikes["right"], np.arange(0, 161, 2 * sps))
    np.testing.assert_array_equal(ev.heel_strikes["left"], np.arange(sps, 161, 2 * sps))
    toe = 100 * walk.meta["stance_fraction"]
    st = clinical.cycles(walk, "right")
    assert st.n_cycles == 4 and abs(st.toe_off_percent - toe) <= 100 / (2 * sps)
    np.testing.assert_allclose(np.diff(ev.toe_offs["right"]), 2 * sps)
    assert clinical.cycles(walk, "right", skip=(1, 1)).n_cycles == 2
    with pytest.raises(ValueError, match="no complete right gait cycle"):
        clinical.cycles(walk, "right", skip=(2, 2))


def test_features_of_a_known_curve(walk):
    st = clinical.cycles(walk, "right")
    pct = st.percent
    fake = dict(st.mean)
    fake["knee_flexion"] = 30.0 * np.exp(-((pct - 72.0) / 8.0) ** 2) + 15.0 * np.exp(-((pct - 14.0) / 5.0) ** 2)
    stats = clinical.CycleStats("right", pct, fake, st.sd, 1, 60.0)
    got = {f.feature.name: f for f in clinical.features(stats)}
    assert got["knee swing peak"].value == pytest.approx(30.0, abs=0.01) and got["knee swing peak"].percent == 72.0
    assert got["knee loading peak"].value == pytest.approx(15.0, abs=0.05) and got["knee loading peak"].ok
    assert not got["knee swing peak"].ok  # 30 deg is far below the 56-67 deg norm


def test_step_width_is_measured_across_the_walking_direction(walk):
    w = clinical.step_widths(walk)
    assert len(w) == 8  # 9 heel strikes, alternating feet
    # the ankles are STEP_WIDTH_PER_M x stature apart; each heel centre lies behind its ankle along the foot,
    # which toes out by TOE_OUT_RAD, so the heels are closer by about twice that distance times sin(toe-out)
    # (the toe-up foot at heel strike shortens it a little: within 3 mm)
    model = walker.HumanModel(1.75)
    roll = FootRoll.of_model(model)
    behind = roll.ankle_m[0] - (roll.centre_m[0] - roll.semi_axes_m[0])  # heel centre behind the ankle, metres
    expected = STEP_WIDTH_PER_M * model.height - 2.0 * behind * np.sin(TOE_OUT_RAD)
    assert np.ptp(w) < 1e-9  # the same at every step
    assert abs(w[0] - expected) < 0.003
    assert clinical.STEP_WIDTH_NORM_M[0] <= w[0] <= clinical.STEP_WIDTH_NORM_M[1]


def test_csv_has_a_documented_header_and_the_angles(walk, tmp_path):
    path = clinical.write_csv(walk, tmp_path / "angles.csv")
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    assert any("degrees" in c for c in comments) and any("Cardan YXZ" in c for c in comments)
    header = lines[len(comments)].split(",")
    assert header[:4] == ["frame", "time_s", "right_phase", "left_phase"]
    assert len(header) == 4 + 2 * len(clinical.ANGLES) and "left_knee_flexion_deg" in header
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[len(comments) + 1:]])
    assert rows.shape == (walk.n_frames, len(header))
    a = clinical.angles(walk)
    np.testing.assert_allclose(rows[:, header.index("right_hip_flexion_deg")], a.right["hip_flexion"], atol=5e-5)
    np.testing.assert_allclose(rows[:, 1], walk.times, atol=5e-7)
    with pytest.raises(FileExistsError):
        clinical.write_csv(walk, path)


def test_events_of_a_walk_from_and_into_standing():
    """No heel strike at the first frame (both feet already down, flat), one at every landing after a swing,
    including the closing step that sets the trailing foot down flat beside the other: 7 landings for the
    first step and 6 more."""
    m = walker.walk(walker.HumanModel(1.75), 1.3, 6, 10, start="standing", stop="standing")
    ev = clinical.events(m)
    strikes = sorted(int(i) for side in ("right", "left") for i in ev.heel_strikes[side])
    assert len(strikes) == 7 and strikes[0] > m.meta["held_frames_start"]
    assert strikes[-1] < m.n_frames - m.meta["held_frames_stop"]
    last = "right" if strikes[-1] in ev.heel_strikes["right"] else "left"
    assert m.phase[last][strikes[-1]] == 1  # the closing foot lands flat
    assert sum(len(v) for v in ev.toe_offs.values()) == 7


BAD_MOTIONS = [None, "walk.npz", {}, 5, [None]]


@pytest.mark.parametrize("bad", BAD_MOTIONS, ids=repr)
@pytest.mark.parametrize("fn", ["angles", "events", "step_widths", "csv_text", "cycles", "write_csv"])
def test_hostile_inputs_are_refused_naming_the_parameter(walk, tmp_path, fn, bad):
    """Hostile inputs: a ValueError naming the parameter, before anything is written."""
    bad = [walk] if bad == [None] else bad
    args = (bad, tmp_path / "a.csv") if fn == "write_csv" else (bad,)
    with pytest.raises(ValueError, match="motion must be a walker.Motion"):
        getattr(clinical, fn)(*args)
    assert not (tmp_path / "a.csv").exists()


@pytest.mark.parametrize("kwargs, name", [
    *[({"clinical": c}, "clinical must be a ClinicalAngles") for c in ("x", {}, 5)],
    *[({"points": p}, r"points must be an integer( in \[2, 100000\])?") for p in
      (10**12, 0, 1, True, None, "abc", 1.5, float("nan"))],
    *[({"skip": s}, r"skip(\[\d\])? must be") for s in ((0,), (-1, 0), (0, -1), "ab", None, 5, (1.5, 0), (True, 0))],
], ids=repr)
def test_hostile_cycle_arguments_are_refused(walk, kwargs, name):
    with pytest.raises(ValueError, match=name):
        clinical.cycles(walk, "right", **kwargs)


@pytest.mark.parametrize("stats, norms, name", [
    (None, clinical.NORMS, "stats must be a CycleStats"), ("x", clinical.NORMS, "stats must be a CycleStats"),
    ("ok", ["x"], "norms must be a sequence of Feature"), ("ok", None, "norms must be a sequence of Feature"),
    ("ok", 5, "norms must be a sequence of Feature"), ("ok", "abc", "norms must be a sequence of Feature"),
], ids=repr)
def test_hostile_feature_arguments_are_refused(walk, stats, norms, name):
    stats = clinical.cycles(walk, "right") if stats == "ok" else stats
    with pytest.raises(ValueError, match=name):
        clinical.features(stats, norms)


def test_step_widths_name_a_missing_foot_segment(walk):
    keep = [i for i, n in enumerate(walk.segments) if n != "left_foot"]
    try:
        m = walker.Motion(times=walk.times, segments=tuple(walk.segments[i] for i in keep),
                          centers=walk.centers[:, keep], semi_axes=walk.semi_axes[keep],
                          rotations=walk.rotations[:, keep], joints=walk.joints, body=walk.body,
                          phase=walk.phase, contact=walk.contact)
    except ValueError:
        pytest.skip("a Motion must hold every segment")
    with pytest.raises(ValueError, match="left_foot"):
        clinical.step_widths(m)
