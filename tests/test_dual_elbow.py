"""Dual-elbow chain (leg model): Definition 2.2.1 geometry, singularity measures, conventions (Section 2.2)."""

import numpy as np
import pytest

import walker
from walker.testing import assert_pose_equal

IDEAL = walker.dual_elbow(0.42, 0.42, 0.12)
REALISTIC = walker.dual_elbow(0.43, 0.41, 0.14)

#: the named configuration at which Definition 2.2.1 is checked (q2 = 90 deg makes z0, z1, z2 orthogonal)
Q_DEF = np.array([0.3, np.pi / 2, 0.6, -0.8, 0.5, -0.2])


def _frames(chain, q):
    F = chain.fk_all(q)
    return F[:, :3, 2], F[:, :3, 3]


@pytest.mark.parametrize("chain", [IDEAL, REALISTIC], ids=["ideal", "realistic"])
def test_definition_2_2_1_axes(chain):
    z, o = _frames(chain, Q_DEF)
    B, H = o[0], o[4]
    # z0, z1, z2 are mutually orthogonal and co-intersect at B (the spherical hip)
    np.testing.assert_allclose(o[1], B, atol=1e-15)
    np.testing.assert_allclose(o[2], B, atol=1e-15)
    for i, j in ((0, 1), (1, 2), (0, 2)):
        assert abs(z[i] @ z[j]) < 1e-15
    # z4 and z5 intersect perpendicularly at H
    np.testing.assert_allclose(o[5], H, atol=1e-15)
    assert abs(z[4] @ z[5]) < 1e-15
    # z3 is parallel to z4, and z4 is perpendicular to BH
    assert np.linalg.norm(np.cross(z[3], z[4])) < 1e-15
    assert abs(z[4] @ (H - B)) < 1e-15
    # the tool (foot tip) is L3 along z5 from H
    np.testing.assert_allclose(o[6], H + chain.L3 * z[5], atol=1e-15)


def test_definition_2_2_1_bisector_holds_only_for_equal_lengths():
    """z3 (through the knee o3) is the perpendicular bisector of BH exactly when L1 == L2."""
    for chain, holds in ((IDEAL, True), (REALISTIC, False)):
        z, o = _frames(chain, Q_DEF)
        B, H = o[0], o[4]
        assert abs(z[3] @ (H - B)) < 1e-15
        assert (abs((o[3] - 0.5 * (B + H)) @ (H - B)) < 1e-12) == holds


def test_measure_is_distance_of_B_from_z5_axis():
    """Second measure L2 cos q5 + L1 cos(q4 + q5) equals (up to sign) the distance of the hip centre B from
    the z5 axis (through H), for unequal lengths too: the form derived for the realistic leg."""
    q = np.random.default_rng(30).uniform(-np.pi, np.pi, (200, 6))
    for chain in (IDEAL, REALISTIC):
        F = chain.fk_all(q)
        H, z5 = F[:, 5, :3, 3], F[:, 5, :3, 2]
        r = -H                                             # B is the base origin
        dist = np.linalg.norm(r - np.sum(r * z5, axis=-1)[:, None] * z5, axis=-1)
        np.testing.assert_allclose(np.abs(chain.singularity_measures(q)[:, 1]), dist, atol=1e-15)


def test_ideal_measure_matches_paper_form():
    """For L1 = L2 = L the measure is L (cos q5 + cos(q4 + q5)), the paper's second singularity."""
    q = np.random.default_rng(31).uniform(-np.pi, np.pi, (50, 6))
    m = IDEAL.singularity_measures(q)
    np.testing.assert_allclose(m[:, 1], IDEAL.L1 * (np.cos(q[:, 4]) + np.cos(q[:, 3] + q[:, 4])), atol=1e-15)
    np.testing.assert_allclose(m[:, 0], np.sin(q[:, 3]), atol=0)
    np.testing.assert_allclose(m[:, 2], np.sin(q[:, 1]), atol=0)


def test_hip_aligned_convention_q1_zero():
    """At sin q2 = 0 only q1 + q3 is determined; the solver reports q1 = 0 (s = 0) and pi (s = 1)."""
    q = np.array([0.7, 0.0, 0.2, -0.9, 0.5, 0.2])
    Q = REALISTIC.ik(REALISTIC.fk(q))
    np.testing.assert_allclose(Q[:4, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(Q[4:, 0]), np.pi, atol=1e-12)
    assert_pose_equal(REALISTIC.fk(Q), REALISTIC.fk(q), atol_m=1e-12, atol_rad=1e-12)


def test_hip_on_ankle_axis_convention_q6_zero():
    q4 = -0.9
    L1, L2 = REALISTIC.L1, REALISTIC.L2
    q = np.array([0.3, 1.4, 0.2, q4, np.arctan2(L2 + L1 * np.cos(q4), L1 * np.sin(q4)), 0.6])
    Q = REALISTIC.ik(REALISTIC.fk(q))
    np.testing.assert_allclose(Q[0::2, 5], 0.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(Q[1::2, 5]), np.pi, atol=1e-9)
    assert_pose_equal(REALISTIC.fk(Q), REALISTIC.fk(q), atol_m=1e-9, atol_rad=1e-9)


def test_knee_straight_has_coincident_knee_branches():
    """At q4 = 0 (fully stretched, heel strike) the two knee branches coincide."""
    q = np.array([0.3, 1.4, 0.2, 0.0, 0.5, 0.2])
    Q = REALISTIC.ik(REALISTIC.fk(q))
    np.testing.assert_allclose(Q[:, 3], 0.0, atol=1e-7)
    np.testing.assert_allclose(Q[0], Q[2], atol=1e-7)


def test_hip_seen_from_the_foot_depends_on_q4_to_q6_only():
    """Section 2.2: the hip joints z0, z1, z2 do not move B as seen from the end-effector (b = -R^T p)."""
    rng = np.random.default_rng(32)
    q = rng.uniform(-np.pi, np.pi, (100, 6))
    q2 = q.copy()
    q2[:, :3] = rng.uniform(-np.pi, np.pi, (100, 3))
    for chain in (IDEAL, REALISTIC):
        T1, T2 = chain.fk(q), chain.fk(q2)
        b1 = -np.einsum("nji,nj->ni", T1[:, :3, :3], T1[:, :3, 3])
        b2 = -np.einsum("nji,nj->ni", T2[:, :3, :3], T2[:, :3, 3])
        np.testing.assert_allclose(b1, b2, atol=1e-15)
        assert np.abs(T1[:, :3, 3] - T2[:, :3, 3]).max() > 0.1      # while the foot itself moves
