"""Both chains: IK round trips, branch structure, named special poses, singularities, bad input, ik_nearest.

Parametrized over the ideal (L1 == L2, no limits) and a realistic (unequal lengths) geometry of each limb.
"""

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import walker
from walker.dh import wrap_angle
from walker.testing import assert_angles_equal, assert_pose_equal

DEG = np.pi / 180.0
CHAINS = {
    "elbow_ideal": walker.elbow(0.3, 0.3, 0.08),
    "elbow_realistic": walker.elbow(0.186, 0.146, 0.10),
    "dual_ideal": walker.dual_elbow(0.42, 0.42, 0.12),
    "dual_realistic": walker.dual_elbow(0.43, 0.41, 0.14),
}
NAMES = sorted(CHAINS)
joint_vectors = arrays(np.float64, (6,), elements=st.floats(-np.pi, np.pi, allow_nan=False))


def is_elbow(chain):
    return isinstance(chain, walker.ElbowChain)


def special_poses(chain):
    """Named joint vectors in the spirit of numpy-quaternion's make_Qs (style sheet item 10).

    Elbow: arm stretched (q3 = 0), folded (q3 = pi), H on the z0 axis, wrist aligned (q5 = 0), zero pose.
    Dual-elbow: knee straight (q4 = 0), folded (q4 = pi), B on the z5 axis, hip axes aligned (q2 = 0), zero.
    "at_reach" is a stretched limb: the target lies exactly at the maximum reach L1 + L2.
    """
    L1, L2 = chain.L1, chain.L2
    if is_elbow(chain):
        q3 = 0.9
        return {
            "zero": np.zeros(6),
            "stretched": np.array([0.3, 0.4, 0.0, 0.5, 0.8, 0.2]),
            "at_reach": np.array([-1.0, -0.7, 0.0, 1.2, -0.6, 2.0]),
            "folded": np.array([0.3, 0.4, np.pi, 0.5, 0.8, 0.2]),
            "on_axis": np.array([0.3, np.arctan2(L1 + L2 * np.cos(q3), L2 * np.sin(q3)), q3, 0.5, 0.8, 0.2]),
            "wrist_aligned": np.array([0.3, 0.4, 0.9, 0.5, 0.0, 0.2]),
        }
    q4 = -0.9
    return {
        "zero": np.zeros(6),
        "stretched": np.array([0.3, 1.4, 0.2, 0.0, 0.5, 0.2]),
        "at_reach": np.array([-1.0, -1.2, 0.7, 0.0, 1.2, -0.6]),
        "folded": np.array([0.3, 1.4, 0.2, np.pi, 0.5, 0.2]),
        "on_axis": np.array([0.3, 1.4, 0.2, q4, np.arctan2(L2 + L1 * np.cos(q4), L1 * np.sin(q4)), 0.2]),
        "wrist_aligned": np.array([0.3, 0.0, 0.2, -0.9, 0.5, 0.2]),
    }


#: which singularity measure (index) vanishes at each special pose
SINGULAR = {"stretched": 0, "at_reach": 0, "folded": 0, "on_axis": 1, "wrist_aligned": 2, "zero": 0}
SPECIAL = sorted(SINGULAR)


def beyond_reach(chain, T, by_m):
    """T with the tool moved by_m further along the line from B (the base origin) to H = p - L3 z6
    (for both chains H is L3 back along the tool axis, and B is the base origin)."""
    H = T[:3, 3] - chain.L3 * T[:3, 2]
    out = T.copy()
    out[:3, 3] += by_m * H / np.linalg.norm(H)
    return out


def generic_joints(chain, n, seed, margin=0.05):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (4 * n, 6))
    m = np.abs(chain.singularity_measures(q))
    keep = np.all(m > margin, axis=-1)
    return q[keep][:n]


# ---- round trip --------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@given(q=joint_vectors)
@example(q=np.array([2.0, 0.0, 2.0, 2.0, 2.0, 2.0]))   # shrunk counterexample: atan2 returned -pi
@example(q=np.zeros(6))
def test_round_trip_every_branch_and_q_among_them(name, q):
    chain = CHAINS[name]
    T = chain.fk(q)
    Q = chain.ik(T)
    valid = ~np.isnan(Q[:, 0])
    assert valid.all()                      # fk(q) is reachable, so no branch is lost for the elbow/dual
    assert_pose_equal(chain.fk(Q), T, atol_m=1e-9, atol_rad=1e-9)
    assert np.all(Q > -np.pi) and np.all(Q <= np.pi)
    # q itself is among the branches, unless q is within 1e-6 of a singularity where IK picks a convention
    m = chain.singularity_measures(q)
    if np.all(np.abs(m) > 1e-6):
        dist = np.abs(wrap_angle(Q - q)).max(axis=-1)
        assert dist.min() < 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_generically_eight_distinct_branches(name):
    chain = CHAINS[name]
    q = generic_joints(chain, 300, seed=5)
    Q = chain.ik(chain.fk(q))
    d = np.abs(wrap_angle(Q[:, :, None, :] - Q[:, None, :, :])).max(axis=-1)
    d[:, np.arange(8), np.arange(8)] = np.inf
    assert d.min() > 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_branch_bits_follow_documented_joints(name):
    """b = 4 s + 2 e + w; elbow: s by the side of H (L1 c2 + L2 c23 >= 0), e = sign q3, w = sign sin q5;
    dual-elbow: s = sign sin q2, e = sign q4, w = sign cos q6."""
    chain = CHAINS[name]
    q = generic_joints(chain, 200, seed=6)
    Q = chain.ik(chain.fk(q))
    b = np.arange(8)
    s, e, w = b // 4, (b // 2) % 2, b % 2
    m = chain.singularity_measures(Q)
    if is_elbow(chain):
        side, elbow_sign, wrist = m[..., 1], Q[..., 2], np.sin(Q[..., 4])
    else:
        side, elbow_sign, wrist = np.sin(Q[..., 1]), Q[..., 3], np.cos(Q[..., 5])
    np.testing.assert_array_equal(side > 0, np.broadcast_to(s == 0, side.shape))
    np.testing.assert_array_equal(elbow_sign > 0, np.broadcast_to(e == 0, side.shape))
    np.testing.assert_array_equal(wrist > 0, np.broadcast_to(w == 0, side.shape))


# ---- special poses --------------------------------------------------------------------------------------

@pytest.mark.parametrize("pose", SPECIAL)
@pytest.mark.parametrize("name", NAMES)
def test_special_poses_are_solved_exactly(name, pose):
    chain = CHAINS[name]
    q = special_poses(chain)[pose]
    T = chain.fk(q)
    Q = chain.ik(T)
    valid = ~np.isnan(Q[:, 0])
    assert valid.any(), pose
    assert_pose_equal(chain.fk(Q[valid]), T, atol_m=1e-9, atol_rad=1e-9, err_msg=pose)


@pytest.mark.parametrize("pose", SPECIAL)
@pytest.mark.parametrize("name", NAMES)
def test_jacobian_loses_rank_on_each_singularity(name, pose):
    chain = CHAINS[name]
    q = special_poses(chain)[pose]
    assert abs(chain.singularity_measures(q)[SINGULAR[pose]]) < 1e-12
    s = np.linalg.svd(chain.jacobian(q), compute_uv=False)
    assert s[-1] < 1e-12 * s[0]


@pytest.mark.parametrize("name", NAMES)
def test_jacobian_determinant_is_product_of_the_three_measures(name):
    """det J = +-L1 L2 m1 m2 m3: the Jacobian is singular exactly where one of the three measures vanishes
    (elbow +, dual-elbow -), so it loses rank on the three singularities and nowhere else."""
    chain = CHAINS[name]
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (500, 6))
    det = np.linalg.det(chain.jacobian(q))
    sign = 1.0 if is_elbow(chain) else -1.0
    np.testing.assert_allclose(det, sign * chain.L1 * chain.L2 * chain.singularity_measures(q).prod(-1),
                               rtol=1e-9, atol=1e-15)
    away = generic_joints(chain, 200, seed=8, margin=0.1)
    assert np.linalg.svd(chain.jacobian(away), compute_uv=False)[:, -1].min() > 1e-4


@pytest.mark.parametrize("name", NAMES)
def test_one_mm_beyond_reach_is_all_nan(name):
    chain = CHAINS[name]
    T = chain.fk(special_poses(chain)["at_reach"])
    assert not np.isnan(chain.ik(T)).any()
    Q = chain.ik(beyond_reach(chain, T, 1e-3))
    assert Q.shape == (8, 6) and np.isnan(Q).all()
    far = T.copy()
    far[:3, 3] += 10.0
    assert np.isnan(chain.ik(far)).all()


@pytest.mark.parametrize("name", NAMES)
def test_unreachable_pose_in_a_batch_is_nan_only_there(name):
    chain = CHAINS[name]
    q = generic_joints(chain, 5, seed=9)
    T = chain.fk(q)
    T[2, :3, 3] += 5.0
    Q = chain.ik(T)
    assert np.isnan(Q[2]).all()
    assert not np.isnan(np.delete(Q, 2, axis=0)).any()


def _bad_transforms():
    good = np.eye(4)
    good[:3, 3] = (0.1, 0.2, 0.3)
    out = {}
    out["shape_3x4"] = good[:3]
    out["shape_4"] = good[0]
    t = good.copy()
    t[0, 3] = np.nan
    out["nan"] = t
    t = good.copy()
    t[1, 1] = np.inf
    out["inf"] = t
    t = good.copy()
    t[:3, :3] *= 1.01
    out["scaled"] = t
    t = good.copy()
    t[:3, 0] *= -1
    out["reflection"] = t
    t = good.copy()
    t[3] = (0, 0, 1, 1)
    out["last_row"] = t
    return out


@pytest.mark.parametrize("kind", sorted(_bad_transforms()))
@pytest.mark.parametrize("name", NAMES)
def test_bad_transform_raises_naming_T(name, kind):
    chain = CHAINS[name]
    with pytest.raises(ValueError, match="^T "):
        chain.ik(_bad_transforms()[kind])
    if _bad_transforms()[kind].shape == (4, 4):
        with pytest.raises(ValueError, match="^T "):
            chain.ik_nearest(_bad_transforms()[kind][None], np.zeros(6))


# ---- mirror ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
@given(q=joint_vectors)
def test_mirror_identity(name, q):
    """fk(q') = S fk(q) S with S = diag(1, -1, 1): the left limb is the mirror image of the right."""
    chain = CHAINS[name]
    S = np.diag([1.0, -1.0, 1.0, 1.0])
    qm = chain.mirror_joints(q)
    assert_pose_equal(chain.fk(qm), S @ chain.fk(q) @ S, atol_m=1e-12, atol_rad=1e-12)
    assert_angles_equal(chain.mirror_joints(qm), q, atol_rad=1e-12)
    assert np.all(qm > -np.pi) and np.all(qm <= np.pi)


def test_mirror_matches_paper_sign_relations():
    """Section 3.2/3.3: theta3^L = -theta3^R (arms); theta4^L = -theta4^R, sin theta2^L = -sin theta2^R,
    cos theta6^L = -cos theta6^R (legs)."""
    q = np.random.default_rng(10).uniform(-np.pi, np.pi, (50, 6))
    arm, leg = CHAINS["elbow_realistic"], CHAINS["dual_realistic"]
    qa, ql = arm.mirror_joints(q), leg.mirror_joints(q)
    np.testing.assert_allclose(qa[:, 2], -q[:, 2], atol=1e-12)
    np.testing.assert_allclose(ql[:, 3], -q[:, 3], atol=1e-12)
    np.testing.assert_allclose(np.sin(ql[:, 1]), -np.sin(q[:, 1]), atol=1e-12)
    np.testing.assert_allclose(np.cos(ql[:, 5]), -np.cos(q[:, 5]), atol=1e-12)


@pytest.mark.parametrize("factory", [walker.elbow, walker.dual_elbow])
def test_mirrored_chain_maps_limits(factory):
    lim = np.array([[-30, 60], [20, 150], [0, 150], [-140, 0], [-80, 80], [120, 360]]) * DEG
    right = factory(0.4, 0.35, 0.1, limits=lim)
    left = right.mirrored()
    np.testing.assert_array_equal(left.dh, right.dh)
    assert np.all(left.limits[:, 0] <= left.limits[:, 1])
    np.testing.assert_allclose(left.limits[:, 1] - left.limits[:, 0], lim[:, 1] - lim[:, 0], atol=1e-12)
    np.testing.assert_allclose(left.mirrored().limits, lim, atol=1e-12)      # the mirror is an involution
    q = np.random.default_rng(11).uniform(-np.pi, np.pi, (2000, 6))
    np.testing.assert_array_equal(left.within_limits(right.mirror_joints(q)), right.within_limits(q))
    assert right.within_limits(q).sum() > 0


# ---- ik_nearest -----------------------------------------------------------------------------------------

def _smooth_path(chain, n=400, turns=1.0):
    """A smooth joint path away from all three singularities; q6 makes ``turns`` full turns."""
    t = np.linspace(0.0, 1.0, n)
    w = 2 * np.pi * t
    q2 = 0.3 + 0.3 * np.cos(w) if is_elbow(chain) else 1.1 + 0.3 * np.cos(w)
    return np.stack([0.4 * np.sin(w), q2, 0.6 + 0.2 * np.sin(2 * w), -0.9 + 0.3 * np.sin(w),
                     0.7 + 0.2 * np.cos(w), turns * w], axis=-1)


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_follows_the_continuous_branch(name):
    chain = CHAINS[name]
    q = _smooth_path(chain, turns=2.0)
    assert np.abs(chain.singularity_measures(q)).min() > 0.02
    Qn, ok = chain.ik_nearest(chain.fk(q), q[0])
    assert Qn.shape == q.shape and ok.shape == q.shape[:1] and ok.all()
    # full-circle windows: the continuous representative, so q6 comes out unwrapped (0 .. 4 pi)
    np.testing.assert_allclose(Qn, q, atol=1e-8)
    assert_pose_equal(chain.fk(Qn), chain.fk(q), atol_m=1e-9, atol_rad=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_respects_limits_and_reports_in_window(name):
    chain = CHAINS[name]
    q = _smooth_path(chain, turns=0.1)
    # windows that admit only the path's own branch (all three branch bits fixed); one window lies past pi
    # (elbow q4 in [200, 340] deg, dual-elbow q3 in [330, 420] deg) so its representatives exceed pi
    if is_elbow(chain):
        lim = [(-60, 60), (-180, 180), (0, 150), (200, 340), (20, 150), (0, 360)]
        past_pi, full = 3, 5
    else:
        lim = [(-60, 60), (20, 150), (330, 420), (-150, 0), (-180, 180), (-30, 60)]
        past_pi, full = 2, 4
    limited = type(chain)(chain.L1, chain.L2, chain.L3, limits=np.array(lim, float) * DEG)
    prev = limited.mirror_joints(q[0])       # start far from the admissible branch
    Qn, ok = limited.ik_nearest(limited.fk(q), prev)
    assert ok.all()
    assert limited.within_limits(Qn).all()
    part = [j for j in range(6) if j != full]
    lo, hi = limited.limits[part, 0], limited.limits[part, 1]
    assert np.all(Qn[:, part] >= lo - 1e-12) and np.all(Qn[:, part] <= hi + 1e-12)
    assert np.all(Qn[:, past_pi] > np.pi)
    assert_angles_equal(Qn, q, atol_rad=1e-8)
    # the full-circle joint is reported as the representative nearest the previous value
    assert abs(Qn[0, full] - prev[full]) <= np.pi
    assert np.abs(np.diff(Qn[:, full])).max() < 0.1
    # unconstrained, the nearest branch to prev is a different one
    Qfree, _ = chain.ik_nearest(chain.fk(q[:1]), prev)
    assert np.abs(wrap_angle(Qfree[0] - Qn[0])).max() > 0.1


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_unreachable_pose_gives_nan_and_false_then_resumes(name):
    chain = CHAINS[name]
    q = _smooth_path(chain, n=60)
    T = chain.fk(q)
    T[20:23, :3, 3] += 3.0
    Qn, ok = chain.ik_nearest(T, q[0])
    expect = np.ones(60, bool)
    expect[20:23] = False
    np.testing.assert_array_equal(ok, expect)
    assert np.isnan(Qn[~ok]).all()
    np.testing.assert_allclose(Qn[ok], q[ok], atol=1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_no_admissible_branch_by_limits(name):
    chain = CHAINS[name]
    lim = np.array([[-np.pi, np.pi]] * 6)
    lim[0] = (0.0, 0.1)
    limited = type(chain)(chain.L1, chain.L2, chain.L3, limits=lim)
    q = _smooth_path(chain, n=30)
    q[:, 0] = np.linspace(-0.3, 0.3, 30)    # the joint leaves and re-enters its window
    Qn, ok = limited.ik_nearest(limited.fk(q), q[15])
    inside = (q[:, 0] >= 0.0) & (q[:, 0] <= 0.1)
    np.testing.assert_array_equal(ok, inside)
    np.testing.assert_allclose(Qn[ok], q[ok], atol=1e-8)


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_batched_equals_loop(name):
    chain = CHAINS[name]
    base = _smooth_path(chain, n=25)
    qs = np.stack([base, chain.mirror_joints(base), base[::-1]])          # (3, 25, 6)
    T = chain.fk(qs)
    T[1, 5, :3, 3] += 4.0
    prev = qs[:, 0] + 0.01
    Qb, okb = chain.ik_nearest(T, prev)
    assert Qb.shape == (3, 25, 6) and okb.shape == (3, 25)
    for i in range(3):
        Qi, oki = chain.ik_nearest(T[i], prev[i])
        np.testing.assert_array_equal(Qi, Qb[i])
        np.testing.assert_array_equal(oki, okb[i])
    # a big batch takes the vectorised stepping path; it must agree too
    big = np.broadcast_to(T, (30, 3, 25, 4, 4))
    Qbig, okbig = chain.ik_nearest(big, prev)
    np.testing.assert_array_equal(Qbig, np.broadcast_to(Qb, (30, 3, 25, 6)))
    np.testing.assert_array_equal(okbig, np.broadcast_to(okb, (30, 3, 25)))


@pytest.mark.parametrize("name", NAMES)
def test_ik_nearest_input_validation(name):
    chain = CHAINS[name]
    T = chain.fk(np.zeros(6))
    with pytest.raises(ValueError, match="^T .*N"):
        chain.ik_nearest(T, np.zeros(6))                  # the N axis is required
    with pytest.raises(ValueError, match="^q_prev"):
        chain.ik_nearest(T[None], np.zeros(5))
    with pytest.raises(ValueError, match="^q_prev"):
        chain.ik_nearest(T[None], np.full(6, np.nan))


@pytest.mark.parametrize("name", ["elbow_ideal", "dual_ideal"])
def test_fully_folded_ideal_limb_round_trip(name):
    """Regression: with L1 == L2 nearly folded (|BH| ~ 1e-9 m, e.g. q3 = 3.14159265) the elbow/knee offset
    vector (L1 + L2 c, L2 s) loses its norm to cancellation; normalising it by |BH| once gave non-rotations
    and pose errors of order 1."""
    chain = CHAINS[name]
    q = np.random.default_rng(12).uniform(-np.pi, np.pi, (2000, 6))
    rng = np.random.default_rng(13)
    q[:, 2 if is_elbow(chain) else 3] = np.pi - rng.choice([0.0, 1e-10, 1e-9, 3.6e-9, 1e-8], size=2000)
    q[::3, 1 if is_elbow(chain) else 5] = 0.0
    T = chain.fk(q)
    Q = chain.ik(T)
    valid = ~np.isnan(Q[..., 0])
    assert valid.any(axis=-1).all()
    assert_pose_equal(chain.fk(Q[valid]), np.broadcast_to(T[:, None], Q.shape[:2] + (4, 4))[valid],
                      atol_m=1e-9, atol_rad=1e-9)
