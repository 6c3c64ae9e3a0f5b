"""Elbow chain (arm model): Definition 2.1.1 geometry, singularity measures, branch conventions (Section 2.1)."""

import numpy as np
import pytest

import walker
from walker.testing import assert_pose_equal

IDEAL = walker.elbow(0.3, 0.3, 0.08)
REALISTIC = walker.elbow(0.186, 0.146, 0.10)

#: the named configuration at which Definition 2.1.1 is checked (q5 = 90 deg makes z3, z4, z5 orthogonal)
Q_DEF = np.array([0.3, 0.7, 1.1, 0.4, np.pi / 2, -0.2])


def _frames(chain, q):
    F = chain.fk_all(q)
    return F[:, :3, 2], F[:, :3, 3]        # z_i and o_i of frames 0..6


def _line_point_distance(point, origin, direction):
    d = direction / np.linalg.norm(direction)
    r = point - origin
    return np.linalg.norm(r - (r @ d) * d)


@pytest.mark.parametrize("chain", [IDEAL, REALISTIC], ids=["ideal", "realistic"])
def test_definition_2_1_1_axes(chain):
    z, o = _frames(chain, Q_DEF)
    B, H = o[0], o[3]
    # z0 and z1 intersect perpendicularly at B
    np.testing.assert_allclose(o[1], B, atol=1e-15)
    assert abs(z[0] @ z[1]) < 1e-15
    # z1 is parallel to z2
    assert np.linalg.norm(np.cross(z[1], z[2])) < 1e-15
    # z3, z4, z5 are mutually orthogonal and co-intersect at H
    np.testing.assert_allclose(o[4], H, atol=1e-15)
    np.testing.assert_allclose(o[5], H, atol=1e-15)
    for i, j in ((3, 4), (4, 5), (3, 5)):
        assert abs(z[i] @ z[j]) < 1e-15
    # z1 is perpendicular to BH
    assert abs(z[1] @ (H - B)) < 1e-15
    # the tool is L3 along z5 from H, and z6 = z5
    np.testing.assert_allclose(o[6], H + chain.L3 * z[5], atol=1e-15)
    np.testing.assert_allclose(z[6], z[5], atol=1e-15)


def test_definition_2_1_1_bisector_holds_only_for_equal_lengths():
    """z2 (through the elbow o2) is the perpendicular bisector of BH exactly when L1 == L2."""
    for chain, holds in ((IDEAL, True), (REALISTIC, False)):
        z, o = _frames(chain, Q_DEF)
        B, H = o[0], o[3]
        mid = 0.5 * (B + H)
        assert abs(z[2] @ (H - B)) < 1e-15                  # z2 is perpendicular to BH ...
        on_bisector = abs((o[2] - mid) @ (H - B)) < 1e-12    # ... and lies in its bisecting plane
        assert on_bisector == holds


def test_measure_is_distance_of_H_from_z0_axis():
    """Second measure L1 cos q2 + L2 cos(q2 + q3) equals (up to sign) the distance of H from z0."""
    q = np.random.default_rng(20).uniform(-np.pi, np.pi, (200, 6))
    for chain in (IDEAL, REALISTIC):
        F = chain.fk_all(q)
        H = F[:, 3, :3, 3]
        dist = np.hypot(H[:, 0], H[:, 1])                    # z0 is the base z axis through B
        np.testing.assert_allclose(np.abs(chain.singularity_measures(q)[:, 1]), dist, atol=1e-15)


def test_ideal_measure_matches_paper_form():
    """For L1 = L2 = L the measure is L (cos q2 + cos(q2 + q3)), the paper's second singularity."""
    q = np.random.default_rng(21).uniform(-np.pi, np.pi, (50, 6))
    m = IDEAL.singularity_measures(q)
    np.testing.assert_allclose(m[:, 1], IDEAL.L1 * (np.cos(q[:, 1]) + np.cos(q[:, 1] + q[:, 2])), atol=1e-15)
    np.testing.assert_allclose(m[:, 0], np.sin(q[:, 2]), atol=0)
    np.testing.assert_allclose(m[:, 2], np.sin(q[:, 4]), atol=0)


def test_wrist_aligned_convention_q4_zero():
    """At q5 = 0 only q6 - q4 is determined; the solver reports q4 = 0 (w = 0) and pi (w = 1)."""
    q = np.array([0.3, 0.4, 0.9, 0.7, 0.0, 0.2])
    Q = REALISTIC.ik(REALISTIC.fk(q))
    np.testing.assert_allclose(Q[0::2, 3], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(Q[1::2, 3]), np.pi, atol=1e-12)
    np.testing.assert_allclose(Q[0, 5], 0.2 - 0.7, atol=1e-9)     # q6 - q4 carried by q6
    assert_pose_equal(REALISTIC.fk(Q), REALISTIC.fk(q), atol_m=1e-12, atol_rad=1e-12)


def test_wrist_centre_on_base_axis_convention_q1_zero():
    q3 = 0.9
    L1, L2 = REALISTIC.L1, REALISTIC.L2
    q = np.array([0.8, np.arctan2(L1 + L2 * np.cos(q3), L2 * np.sin(q3)), q3, 0.5, 0.8, 0.2])
    Q = REALISTIC.ik(REALISTIC.fk(q))
    np.testing.assert_allclose(Q[:4, 0], 0.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(Q[4:, 0]), np.pi, atol=1e-9)
    assert_pose_equal(REALISTIC.fk(Q), REALISTIC.fk(q), atol_m=1e-9, atol_rad=1e-9)


def test_wrist_centre_depends_on_q1_to_q3_only():
    """Section 2.1: the wrist joints z3, z4, z5 do not move H, so positioning decouples from orienting."""
    rng = np.random.default_rng(22)
    q = rng.uniform(-np.pi, np.pi, (100, 6))
    q2 = q.copy()
    q2[:, 3:] = rng.uniform(-np.pi, np.pi, (100, 3))
    for chain in (IDEAL, REALISTIC):
        H1 = chain.fk_all(q)[:, 3, :3, 3]
        H2 = chain.fk_all(q2)[:, 3, :3, 3]
        np.testing.assert_allclose(H1, H2, atol=1e-15)
        T = chain.fk(q2)
        np.testing.assert_allclose(T[:, :3, 3] - chain.L3 * T[:, :3, 2], H1, atol=1e-15)
