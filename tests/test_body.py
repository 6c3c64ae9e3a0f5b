"""walker.body: the anthropometric human model (paper Section 3, Section 5)."""

import numpy as np
import pytest

from walker import PARENTS, SEGMENTS
from walker.body import PROPORTION_BOUNDS, PROPORTIONS, HumanModel

DEG = np.pi / 180


def lowest_z(centers, rotations, semi_axes):
    """Analytic lowest point of each ellipsoid: z_c - sqrt(sum_k (R_zk a_k)^2)."""
    return centers[..., 2] - np.sqrt(((rotations[..., 2, :] * semi_axes) ** 2).sum(-1))


def random_joints(model, rng, n):
    """Joint vectors drawn inside every limit window, (n, 6) per limb."""
    def draw(limits):
        return rng.uniform(limits[:, 0], limits[:, 1], size=(n, len(limits)))
    return {
        "right_leg": draw(model.right_leg.limits), "left_leg": draw(model.left_leg.limits),
        "right_arm": draw(model.right_arm.limits), "left_arm": draw(model.left_arm.limits),
        "body": draw(model.body_limits), "head": draw(model.head_limits),
    }


@pytest.fixture(scope="module")
def model():
    return HumanModel(1.75)


def test_lengths_are_drillis_contini_fractions_of_stature():
    """Winter Fig. 4.1 (Drillis & Contini 1966): thigh 0.245 H, shank 0.246 H, upper arm 0.186 H, ..."""
    m = HumanModel(1.80)
    assert m.thigh == pytest.approx(0.245 * 1.80)
    assert m.shank == pytest.approx(0.246 * 1.80)
    assert m.upper_arm == pytest.approx(0.186 * 1.80)
    assert m.forearm == pytest.approx(0.146 * 1.80)
    assert m.hip_height == pytest.approx(0.530 * 1.80)
    for name, fraction in PROPORTIONS.items():
        assert getattr(m, name) == pytest.approx(fraction * 1.80)
    assert m.right_leg.dh[2, 2] == pytest.approx(m.thigh)
    assert m.right_leg.dh[3, 2] == pytest.approx(m.shank)
    assert m.right_leg.dh[5, 1] == pytest.approx(m.foot)
    assert m.right_arm.dh[1, 2] == pytest.approx(m.upper_arm)
    assert m.right_arm.dh[2, 2] == pytest.approx(m.forearm)
    assert m.right_arm.dh[5, 1] == pytest.approx(m.hand)


def test_overrides_replace_one_length():
    m = HumanModel(1.75, thigh=0.50)
    assert m.thigh == 0.50
    assert m.shank == pytest.approx(0.246 * 1.75)
    assert m.right_leg.dh[2, 2] == 0.50


@pytest.mark.parametrize("kwargs, match", [
    ({"height": 0.3}, "height"), ({"height": float("nan")}, "height"), ({"height": 3.0}, "height"),
    ({"thigh": -0.1}, "thigh"), ({"thigh": float("inf")}, "thigh"), ({"knee": 0.4}, "unknown"),
    ({"heel_to_ankle": 0.5}, "heel_to_ankle"),
])
def test_bad_model_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HumanModel(**kwargs)


@pytest.mark.parametrize("name, value", [("upper_arm", 1.5), ("forearm", 1.2), ("hand", 1.0),
                                         ("ankle_height", 1e-6), ("hip_width", 2.4), ("thigh", 0.1),
                                         ("shoulder_height", 1.7), ("neck_height", 1.2)])
def test_impossible_segments_are_refused_by_name_with_their_bounds(name, value):
    """Overrides outside the ANSUR II (2012) population range, widened, are refused (they walked before, the
    hands 0.54 m below the floor with upper_arm=1.5)."""
    lo, hi = PROPORTION_BOUNDS[name]
    with pytest.raises(ValueError, match=(rf"^{name} must be in \[{lo * 1.75:g}, {hi * 1.75:g}\] m "
                                          rf"\({lo:g}-{hi:g} of stature, after ANSUR II 2012: "
                                          rf"walker.body.PROPORTION_BOUNDS\) for height 1.75 m, got {value!r}$")):
        HumanModel(1.75, **{name: value})


def test_bounds_hold_the_drillis_contini_proportions_and_their_ends_are_accepted():
    assert set(PROPORTION_BOUNDS) == set(PROPORTIONS)
    for name, fraction in PROPORTIONS.items():
        lo, hi = PROPORTION_BOUNDS[name]
        assert 0 < lo < fraction < hi < 1, name
    for name in ("upper_arm", "forearm", "hand", "ankle_height", "foot_length", "hip_width", "shoulder_width"):
        for f in PROPORTION_BOUNDS[name]:
            assert getattr(HumanModel(1.75, **{name: f * 1.75}), name) == f * 1.75


def test_plausible_segments_that_make_an_impossible_body_are_refused():
    H = 1.75
    long_arms = {k: PROPORTION_BOUNDS[k][1] * H for k in ("upper_arm", "forearm", "hand")}
    with pytest.raises(ValueError, match=r"^upper_arm \+ forearm \+ hand must be at most shoulder_height - 0.269 H "
                                         r"= 0.\d+ m for height 1.75 m \(arms hanging straight .*fingertips at"):
        HumanModel(H, shoulder_height=0.76 * H, **long_arms)
    with pytest.raises(ValueError, match=r"^ankle_height \+ shank \+ thigh \(the hip height\) must be within "
                                         r"\[0.717, 1.095\] m"):
        HumanModel(H, thigh=0.31 * H, shank=0.31 * H)


@pytest.mark.parametrize("H", [1.2, 1.75, 2.2])
def test_bodies_at_the_bounds_walk_above_the_floor(H):
    """Every length at either end of its bounds (the others at their defaults): the model is built, or refused
    because the heights would not increase; a walk stays above the floor, or is refused as infeasible."""
    import walker

    walked = 0
    for name, ends in PROPORTION_BOUNDS.items():
        for f in ends:
            try:
                m = HumanModel(H, **{name: f * H})
            except ValueError as exc:
                assert "heights must increase" in str(exc)
                continue
            try:
                motion = walker.walk(m, 1.45 * m.hip_height, 2, samples_per_step=20)
            except ValueError as exc:
                assert "not feasible for this model" in str(exc)
                continue
            walked += 1
            low = lowest_z(motion.centers, motion.rotations, motion.semi_axes).min()
            assert low > -2e-3, (name, f, low)
    assert walked >= 20


def test_paper_joint_limits(model):
    """Section 3.2: theta4^R in [-140, 0], 70 <= |theta2| <= 130 with sin theta2^R < 0, cos theta6^R > 0;
    Section 3.3: theta3^R in [0, 150], 20 <= |theta5| <= 150 with sin theta5^R > 0; left mirrored."""
    leg_r = model.right_leg.limits / DEG
    np.testing.assert_allclose(leg_r[3], [-140, 0])
    np.testing.assert_allclose(leg_r[1], [-130, -70])
    assert np.all(np.cos(np.linspace(*model.right_leg.limits[5], 50)) > 0)
    grid = np.linspace(*model.left_leg.limits[3], 50) / DEG
    assert grid.min() == pytest.approx(0) and grid.max() == pytest.approx(140)
    assert np.all(np.sin(np.linspace(*model.left_leg.limits[1], 50)) > 0)
    assert np.all(np.cos(np.linspace(*model.left_leg.limits[5], 50)) < 0)
    arm_r = model.right_arm.limits / DEG
    np.testing.assert_allclose(arm_r[2], [0, 150])
    np.testing.assert_allclose(arm_r[4], [20, 150])
    assert np.all(np.sin(np.linspace(*model.left_arm.limits[4], 50)) < 0)
    assert np.all(np.sin(np.linspace(*model.left_arm.limits[2], 50)) <= 1e-12)


def test_standing_pose_is_inside_limits_and_on_the_floor(model):
    joints = model.standing_joints()
    for limb in ("right_leg", "left_leg", "right_arm", "left_arm"):
        chain = getattr(model, limb)
        assert chain.within_limits(joints[limb]), limb
    centers, rotations = model.segment_poses(joints, model.standing_body())
    low = lowest_z(centers, rotations, model.semi_axes)
    feet = [SEGMENTS.index("right_foot"), SEGMENTS.index("left_foot")]
    np.testing.assert_allclose(low[feet], 0.0, atol=1e-12)
    assert np.all(np.delete(low, feet) > 0.03)
    # The head reaches the stature, the hips are at hip height.
    head = SEGMENTS.index("head")
    assert centers[head, 2] + model.semi_axes[head, 2] == pytest.approx(model.height)


def test_standing_foot_frame_is_level_and_forward(model):
    joints = model.standing_joints()
    T = model.leg_base("right", np.zeros(3)) @ model.right_leg.fk(joints["right_leg"]) @ model.foot_tool
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)
    assert T[2, 3] == pytest.approx(-model.hip_height)
    assert T[0, 3] == pytest.approx(model.foot_length - model.heel_to_ankle)


def test_segments_are_orthonormal_frames(model):
    rng = np.random.default_rng(3)
    joints = random_joints(model, rng, 20)
    body = np.broadcast_to(model.standing_body(), (20, 4, 4))
    centers, rotations = model.segment_poses(joints, body)
    assert centers.shape == (20, 16, 3) and rotations.shape == (20, 16, 3, 3)
    np.testing.assert_allclose(np.einsum("...ji,...jk->...ik", rotations, rotations),
                               np.broadcast_to(np.eye(3), rotations.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)


def test_left_side_is_the_mirror_of_the_right(model):
    """Figures 5b, 7b: the left limb's joints are the mirror map of the right's; the figure is mirrored."""
    rng = np.random.default_rng(7)
    joints = random_joints(model, rng, 10)
    joints["body"] = np.zeros((10, 3))
    joints["head"] = np.zeros((10, 3))
    joints["left_leg"] = model.right_leg.mirror_joints(joints["right_leg"])
    joints["left_arm"] = model.right_arm.mirror_joints(joints["right_arm"])
    centers, rotations = model.segment_poses(joints, np.eye(4))
    S = np.diag([1.0, -1.0, 1.0])
    for name in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"):
        r, l = SEGMENTS.index(f"right_{name}"), SEGMENTS.index(f"left_{name}")
        np.testing.assert_allclose(centers[:, l], centers[:, r] @ S, atol=1e-12)
        # Mirrored long axis; the mirror is a reflection, so compare axis lines, not frames.
        np.testing.assert_allclose(rotations[:, l, :, 0], rotations[:, r, :, 0] @ S, atol=1e-12)


def test_batched_poses_equal_the_loop(model):
    rng = np.random.default_rng(11)
    joints = random_joints(model, rng, 6)
    body = np.broadcast_to(model.standing_body(), (6, 4, 4))
    centers, rotations = model.segment_poses(joints, body)
    for i in range(6):
        c, r = model.segment_poses({k: v[i] for k, v in joints.items()}, body[i])
        np.testing.assert_allclose(c, centers[i], atol=1e-14)
        np.testing.assert_allclose(r, rotations[i], atol=1e-14)


def test_anchors_are_fixed_in_the_parent_segment(model):
    """A rigid skeleton: each segment's joint point (its anchor) stays put in its parent's local frame."""
    rng = np.random.default_rng(5)
    joints = random_joints(model, rng, 25)
    yaw = rng.uniform(-np.pi, np.pi, 25)
    body = np.zeros((25, 4, 4))
    body[:, 0, 0] = body[:, 1, 1] = np.cos(yaw)
    body[:, 0, 1], body[:, 1, 0] = -np.sin(yaw), np.sin(yaw)
    body[:, 2, 2] = body[:, 3, 3] = 1.0
    body[:, :3, 3] = rng.normal(size=(25, 3))
    centers, rotations = model.segment_poses(joints, body)
    joint_world = centers + np.einsum("fkij,kj->fki", rotations, model.anchors)
    for k, parent in enumerate(PARENTS):
        if parent < 0:
            np.testing.assert_allclose(joint_world[:, k], body[:, :3, 3], atol=1e-12)
            continue
        local = np.einsum("fji,fj->fi", rotations[:, parent], joint_world[:, k] - centers[:, parent])
        np.testing.assert_allclose(local, np.broadcast_to(local[0], local.shape), atol=1e-12,
                                   err_msg=SEGMENTS[k])


def test_limb_joints_sit_at_bone_ends(model):
    """The knee is the thigh's distal end and the shank's anchor; the wrist the forearm's end and hand's anchor."""
    rng = np.random.default_rng(9)
    joints = random_joints(model, rng, 8)
    centers, rotations = model.segment_poses(joints, np.eye(4))
    for side in ("right", "left"):
        for prox, dist, length in (("thigh", "shank", model.thigh), ("upper_arm", "forearm", model.upper_arm),
                                   ("forearm", "hand", model.forearm)):
            p, d = SEGMENTS.index(f"{side}_{prox}"), SEGMENTS.index(f"{side}_{dist}")
            end = centers[:, p] + rotations[:, p, :, 0] * (length / 2)
            anchor = centers[:, d] + np.einsum("fij,j->fi", rotations[:, d], model.anchors[d])
            np.testing.assert_allclose(end, anchor, atol=1e-12)


def test_segment_names_are_the_sixteen_of_section_5():
    assert len(SEGMENTS) == 16 and len(set(SEGMENTS)) == 16
    for side in ("right", "left"):
        for part in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"):
            assert f"{side}_{part}" in SEGMENTS
    assert {"head", "chest", "back", "waist"} <= set(SEGMENTS)


def test_segment_poses_validates_input(model):
    joints = model.standing_joints()
    with pytest.raises(ValueError, match="body"):
        model.segment_poses(joints, np.eye(3))
    bad = dict(joints, right_leg=np.zeros(5))
    with pytest.raises(ValueError, match="right_leg"):
        model.segment_poses(bad, np.eye(4))
    with pytest.raises(ValueError, match="missing"):
        model.segment_poses({"body": np.zeros(3)}, np.eye(4))
    with pytest.raises(ValueError, match="joints must be a mapping of joint group -> joint values, got NoneType"):
        model.segment_poses(None, np.eye(4))
    with pytest.raises(ValueError, match="body must be a numeric array, got None"):
        model.segment_poses(joints, None)
    with pytest.raises(ValueError, match=r"joints\['head'\] must be real \(not complex\)"):
        model.segment_poses(dict(joints, head=np.zeros(3) + 1j), np.eye(4))
    with pytest.raises(ValueError, match="height must be a real number"):
        HumanModel(np.complex128(1.75))
    with pytest.raises(ValueError, match="side"):
        model.leg_base("middle", np.zeros(3))


def test_base_frames_sit_where_the_segments_join(model):
    """{A} at the shoulder joint centres (z0 forward, x0 up), the head's joint on top of the neck, in {B};
    body joints move them with the back link (here a 20 deg back yaw turns the shoulders about Bz0)."""
    q = np.zeros(3)
    for side, sign in (("right", -1.0), ("left", 1.0)):
        T = model.arm_base(side, q)
        np.testing.assert_allclose(T[:3, 3], [0.0, sign * model.shoulder_width / 2,
                                              model.shoulder_height - model.hip_height], atol=1e-15)
        np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-15)  # z0 forward
        np.testing.assert_allclose(T[:3, 0], [0.0, 0.0, 1.0], atol=1e-15)  # x0 up
    np.testing.assert_allclose(model.head_frame(q, np.zeros(3)), model.head_base(q), atol=1e-15)
    np.testing.assert_allclose(model.head_base(q)[:3, 3], [0.0, 0.0, model.neck_height - model.hip_height])
    turned = model.arm_base("right", np.array([0.0, 0.0, np.deg2rad(20.0)]))[:3, 3]
    assert np.arctan2(turned[1], turned[0]) == pytest.approx(np.deg2rad(-90.0 + 20.0))
    H = model.head_frame(q, np.array([0.3, -0.2, 0.1]))[:3, :3]
    c = lambda a: np.cos(a)  # noqa: E731
    assert H[2, 2] == pytest.approx(c(-0.2) * c(0.1))  # Rz(yaw) Ry(pitch) Rx(roll)
