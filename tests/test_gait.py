"""walker.gait: Boulic's global walking laws, the PCHIP curves, walk() validation, the Motion contract and
the symmetry shortcut of Sections 3.2-3.3.

Reference numbers are the [C] values of ../shared/notes/gait.md §1.1 and §1.6 (computed there from the
published formulas); the laws are restated in walker/gait.py with the transcription bugs of §4 fixed.
"""

import numpy as np
import pytest

import walker
from walker import gait
from walker.dh import wrap_angle


@pytest.fixture(scope="module")
def model():
    return walker.HumanModel(1.75)


# ----------------------------------------------------------------------------------------------- laws
@pytest.mark.parametrize("rv, dc, stance, rlc", [(1.0, 1.35, 0.646, 1.35), (1.5, 1.10, 0.622, 1.65),
                                                 (2.0, 0.95, 0.602, 1.90), (2.3, 0.89, 0.591, 2.04)])
def test_cycle_laws_match_gait_notes_table(rv, dc, stance, rlc):
    """gait.md §1.1 derived table: Dc, stance % and RLc at RV 1.0 / 1.5 / 2.0 / 2.3 (rounded there)."""
    laws = gait.cycle_laws(rv)
    assert laws.cycle_s == pytest.approx(dc, abs=0.006)
    assert laws.stance_fraction == pytest.approx(stance, abs=0.0006)
    assert laws.rel_stride == pytest.approx(rlc, abs=0.006)
    # Dc = RLc / rv has units of seconds (gait.md pitfall 4), double support = 2 (Ds/Dc - 1/2)
    assert laws.cycle_s == pytest.approx(laws.rel_stride / rv)
    assert laws.double_support_fraction == pytest.approx(2 * (laws.stance_fraction - 0.5))
    assert laws.stance_s + laws.swing_s == pytest.approx(laws.cycle_s)


def test_pelvis_translation_laws():
    t = np.linspace(0, 1, 2001)
    for rv in (0.8, 1.5, 2.2):
        fwd, left, up = gait.pelvis_translation(t, rv).T
        assert up.max() <= 1e-15  # never above the mean height (gait.md pitfall 6)
        assert np.ptp(up) == pytest.approx(0.03 * rv, rel=1e-4)
        # over the right stance leg (to the right, -y) at t = 0.35
        assert t[np.argmin(left)] == pytest.approx(0.35, abs=1e-3)
        assert left.min() == pytest.approx(-0.032, rel=1e-6)
        assert np.abs(fwd).max() == pytest.approx(0.021, rel=1e-4)
        # lowest twice per cycle, in the double supports (t ~ 0.05 and 0.55)
        assert t[np.argmin(up[t < 0.5])] == pytest.approx(0.05, abs=1e-3)


def test_translation_amplitudes_continuous_at_rv_half():
    """gait.md pitfall 1: the transcriptions flip the sign of the lateral and fore/aft amplitudes at rv = 0.5."""
    t = np.linspace(0, 1, 101)
    a = gait.pelvis_translation(t, 0.5 - 1e-9)
    b = gait.pelvis_translation(t, 0.5 + 1e-9)
    np.testing.assert_allclose(a, b, atol=1e-8)


def test_pelvis_rotation_laws():
    t = np.linspace(0, 1, 4001)
    rv = 1.5
    torsion, tilt, lst = np.rad2deg(gait.pelvis_rotation(t, rv)).T
    assert torsion[0] == pytest.approx(4 * rv)  # right hip forward at the right heel strike
    assert torsion.min() == pytest.approx(-4 * rv, rel=1e-6)
    assert tilt.min() >= -1e-12 and tilt.max() == pytest.approx(4.0, rel=1e-5)
    # list: 3.32 rv deg (pitfall 3: not 0.01 rv), the left side dropping in the right stance at t = 0.15
    assert lst.min() == pytest.approx(-3.32 * rv, rel=1e-6)
    assert t[np.argmin(lst)] == pytest.approx(0.15, abs=1e-3)
    assert t[np.argmax(lst)] == pytest.approx(0.65, abs=1e-3)
    assert np.abs(np.diff(lst)).max() < 0.05  # continuous


def test_thorax_counter_rotates_against_pelvis():
    t = np.array([0.1, 0.4, 0.6, 0.9])
    pelvis = gait.pelvis_rotation(t, 1.2)[:, 0]
    thorax = gait.thorax_torsion(t, 1.2)
    assert np.all(np.sign(pelvis) == -np.sign(thorax))
    np.testing.assert_allclose(np.rad2deg(np.abs(thorax)), [1.6, 1.8, 1.6, 1.8], atol=1e-12)


@pytest.mark.parametrize("rv, hip_max, knee_peak, knee_peak_t", [(1.0, 25.0, 70.0, 0.75), (1.5, 25.7, 69.0, 0.74),
                                                                  (2.3, 28.5, 67.0, 0.72)])
def test_sagittal_curves_match_gait_notes_extrema(rv, hip_max, knee_peak, knee_peak_t):
    """gait.md §1.6 evaluated extrema of Boulic's hip and knee curves."""
    t = np.linspace(0, 1, 20001)
    sf = gait.cycle_laws(rv).stance_fraction
    hip, knee, ankle = np.rad2deg(gait.sagittal_angles(t, rv, sf)).T
    assert hip.max() == pytest.approx(hip_max, abs=0.15)
    assert hip.min() == pytest.approx(-15.0, abs=0.05)
    assert knee.max() == pytest.approx(knee_peak, abs=0.6)
    assert t[np.argmax(knee)] == pytest.approx(knee_peak_t, abs=0.006)


def test_sagittal_curves_continuous_across_regimes():
    t = np.linspace(0, 1, 201)
    for rv in (1.3,):
        a = gait.sagittal_angles(t, rv - 1e-9, gait.cycle_laws(rv).stance_fraction)
        b = gait.sagittal_angles(t, rv + 1e-9, gait.cycle_laws(rv).stance_fraction)
        np.testing.assert_allclose(a, b, atol=1e-7)


def test_pchip_periodic_properties():
    x = np.array([0.1, 0.4, 0.6, 0.9])
    y = np.array([1.0, -2.0, -1.5, 2.0])
    np.testing.assert_allclose(gait.pchip_periodic(x, y, x), y, atol=1e-14)  # interpolates
    # periodic, with a continuous slope across t = 0
    eps = 1e-7
    assert gait.pchip_periodic(x, y, 1.0) == pytest.approx(gait.pchip_periodic(x, y, 0.0), abs=1e-14)
    d_lo = (gait.pchip_periodic(x, y, 1.0) - gait.pchip_periodic(x, y, 1.0 - eps)) / eps
    d_hi = (gait.pchip_periodic(x, y, eps) - gait.pchip_periodic(x, y, 0.0)) / eps
    assert d_lo == pytest.approx(d_hi, rel=1e-4)
    # shape preserving: no overshoot between control points
    t = np.linspace(0, 1, 10001)
    v = gait.pchip_periodic(x, y, t)
    assert v.max() <= 2.0 + 1e-12 and v.min() >= -2.0 - 1e-12
    seg = (t > 0.1) & (t < 0.4)
    assert np.all(np.diff(v[seg]) <= 0)  # monotone where the data are
    # control points may differ per sample (leading dimensions broadcast)
    yy = np.stack([y, 2 * y])
    np.testing.assert_allclose(gait.pchip_periodic(x, yy, np.array([0.25, 0.25])),
                               [gait.pchip_periodic(x, y, 0.25), 2 * gait.pchip_periodic(x, y, 0.25)])


def test_speed_range_scales_with_leg_height(model):
    lo, hi = gait.speed_range(model)
    assert lo == pytest.approx(gait.RV_RANGE[0] * model.hip_height)
    assert hi == pytest.approx(gait.RV_RANGE[1] * model.hip_height)
    assert lo < 0.8 and hi > 1.8  # covers the tested walks at 1.75 m


# -------------------------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kw, match", [
    ({"speed": 0.0}, r"speed must be in \[0\.4\d+, 2\.1\d+\] m/s"),
    ({"speed": -1.0}, r"speed must be in \["),
    ({"speed": 3.0}, r"speed must be in \["),
    ({"speed": np.nan}, "speed must be in"),
    ({"speed": "fast"}, "speed must be a number"),
    ({"steps": 0}, r"steps must be an integer in \[1,"),
    ({"steps": 2.5}, "steps must be an integer"),
    ({"samples_per_step": 1}, r"samples_per_step must be an integer in \[2,"),
    ({"samples_per_step": True}, "samples_per_step must be an integer"),
    ({"path": [[0, 0], [1, 0]]}, "path must be a walker.Path"),
    ({"symmetric": "yes"}, "symmetric must be"),
])
def test_walk_rejects_bad_input(model, kw, match):
    args = {"speed": 1.3, "steps": 2, "samples_per_step": 10, **kw}
    with pytest.raises(ValueError, match=match):
        walker.walk(model, **args)


def test_walk_rejects_bad_model_and_path_speeds(model):
    with pytest.raises(ValueError, match="model must be a walker.HumanModel"):
        walker.walk("model", 1.3, 2)
    with pytest.raises(ValueError, match=r"path speeds must be in \["):
        walker.walk(model, 1.3, 2, path=walker.Path([[0, 0], [5, 0], [9, 0]], [1.3, 2.9]))
    with pytest.raises(ValueError, match="symmetric must be False or None"):
        walker.walk(model, 1.3, 2, path=walker.Path([[0, 0], [5, 0], [9, 3]], 1.3), symmetric=True)


# ------------------------------------------------------------------------------------------- contract
def test_motion_contract(model):
    steps, sps = 3, 12
    m = walker.walk(model, 1.3, steps, sps)
    F = steps * sps + 1
    assert m.n_frames == F
    assert m.segments == walker.SEGMENTS
    assert m.centers.shape == (F, 16, 3) and m.rotations.shape == (F, 16, 3, 3)
    assert m.body.shape == (F, 4, 4)
    for k in ("right_leg", "left_leg", "right_arm", "left_arm"):
        assert m.joints[k].shape == (F, 6)
    assert m.joints["body"].shape == (F, 3) and m.joints["head"].shape == (F, 3)
    assert gait.PHASES == ("heel_strike", "foot_flat", "push_off", "swing")
    for side in ("right", "left"):
        assert m.phase[side].shape == (F,) and set(np.unique(m.phase[side])) == {0, 1, 2, 3}
        np.testing.assert_array_equal(m.contact[side], m.phase[side] < 3)
    # times: seconds, uniform for a uniform walk, one cycle = meta cycle_s
    dt = np.diff(m.times)
    np.testing.assert_allclose(dt, m.meta["cycle_s"] / (2 * sps), rtol=1e-12)
    assert m.meta["symmetric"] is True and m.meta["uniform_time"] is True
    # rotations are proper rotations
    RtR = np.einsum("...ji,...jk->...ik", m.rotations, m.rotations)
    np.testing.assert_allclose(RtR, np.broadcast_to(np.eye(3), RtR.shape), atol=1e-12)
    # the ellipsoids are the model's
    np.testing.assert_array_equal(m.semi_axes, model.semi_axes)
    np.testing.assert_array_equal(m.anchors, model.anchors)
    # consistent with the model's forward kinematics
    c, R = model.segment_poses(m.joints, m.body)
    np.testing.assert_allclose(m.centers, c, atol=1e-9)
    np.testing.assert_allclose(m.rotations, R, atol=1e-9)


def test_walk_advances_one_stride_per_cycle_along_the_path(model):
    m = walker.walk(model, 1.3, 4, 10)
    stride = m.meta["stride_m"]
    np.testing.assert_allclose(m.body[20, :3, 3] - m.body[0, :3, 3], [stride, 0, 0], atol=1e-12)
    assert m.meta["step_m"] == pytest.approx(stride / 2)
    # heading of {B}: along +x on the default path
    np.testing.assert_allclose(m.body[:, :3, 0][:, 1], 0.0, atol=1e-12)


def test_phase_sequence_and_half_cycle_offset(model):
    """Phases run 0 -> 1 -> 2 -> 3 -> 0 for each foot, and the left foot is half a cycle behind (Section 4.1)."""
    sps = 20
    m = walker.walk(model, 1.3, 4, sps)
    for side in ("right", "left"):
        p = m.phase[side]
        change = p[1:] != p[:-1]
        assert np.all((p[1:][change] - p[:-1][change]) % 4 == 1)
    np.testing.assert_array_equal(m.phase["left"][:-sps], m.phase["right"][sps:])
    assert m.phase["right"][0] == 0  # the walk starts at a right heel strike


# ------------------------------------------------------------------------------------------- symmetry
@pytest.mark.parametrize("height, speed, sps", [(1.75, 1.3, 20), (1.55, 1.7, 15), (1.9, 0.9, 16)])
def test_symmetry_shortcut_equals_solving_the_left_limbs(height, speed, sps):
    """Sections 3.2/3.3: the left leg and arm from the right profile shifted by half a cycle with the mirror
    sign conventions (walk's default on a uniform straight path) equal the left limbs' own closed-form IK
    on their own foot and hand targets (symmetric=False), to 1e-9 rad."""
    model = walker.HumanModel(height)
    a = walker.walk(model, speed, 5, sps)
    b = walker.walk(model, speed, 5, sps, symmetric=False)
    assert a.meta["symmetric"] is True and b.meta["symmetric"] is False
    for k in ("left_leg", "left_arm", "right_leg", "right_arm", "body", "head"):
        assert np.abs(wrap_angle(a.joints[k] - b.joints[k])).max() < 1e-9, k
    np.testing.assert_allclose(a.centers, b.centers, atol=1e-9)
    # and the shift really is the mirror of the right limb half a cycle earlier
    q_r = a.joints["right_leg"][:-sps]
    q_l = a.joints["left_leg"][sps:]
    assert np.abs(wrap_angle(model.right_leg.mirror_joints(q_r) - q_l)).max() < 1e-12


def test_turning_walk_solves_limbs_directly(model):
    m = walker.walk(model, 1.3, 4, 10, path=walker.Path([[0, 0], [2, 0], [4, 2]], 1.3))
    assert m.meta["symmetric"] is False
    # on the turn the left leg is not the mirrored, shifted right leg
    q_r, q_l = m.joints["right_leg"][:-10], m.joints["left_leg"][10:]
    assert np.abs(wrap_angle(model.right_leg.mirror_joints(q_r) - q_l)).max() > 1e-3


def test_an_infeasible_zigzag_path_says_what_to_change():
    """A 0.3 m zigzag needs turns no leg can make: a ValueError that names the remedy, not a traceback."""
    zigzag = walker.Path(np.c_[np.arange(10) * 0.3, 0.2 * (np.arange(10) % 2)])
    with pytest.raises(ValueError, match="not feasible.*corner_radius"):
        walker.walk(walker.HumanModel(), 1.3, 10, path=zigzag)
