"""walker._closed_form: the pieces of the elbow and dual-elbow IK (spherical-joint decomposition, two-link angle)."""

import numpy as np
import pytest

from walker._closed_form import ALIGNED_TOL, REACH_TOL, decompose_zpzpz, elbow_angle, flip_pi, wrap_near
from walker._geometry import rot_x, rot_z


def _zpzpz(a, b, c):
    return rot_z(a) @ rot_x(-np.pi / 2) @ rot_z(b) @ rot_x(-np.pi / 2) @ rot_z(c)


def test_decompose_zpzpz_inverts_the_triple_and_its_flip():
    rng = np.random.default_rng(2)
    a, b, c = rng.uniform(-np.pi, np.pi, (3, 200))
    M = _zpzpz(a, b, c)
    a2, b2, c2 = decompose_zpzpz(M[:, 0, 0], M[:, 1, 0], M[:, 2, 0], M[:, 0, 2], M[:, 1, 2], M[:, 2, 2])
    assert np.all(np.sin(b2) >= 0)
    np.testing.assert_allclose(_zpzpz(a2, b2, c2), M, atol=1e-13)
    np.testing.assert_allclose(_zpzpz(flip_pi(a2), -b2, flip_pi(c2)), M, atol=1e-13)  # the other branch


def test_decompose_zpzpz_at_the_aligned_singularity():
    """sin b ~ 0: the outer axes are aligned, a = 0 by convention and c takes the whole rotation."""
    M = _zpzpz(0.7, 0.0, -0.2)
    a, b, c = decompose_zpzpz(M[0, 0], M[1, 0], M[2, 0], M[0, 2], M[1, 2], M[2, 2])
    assert a == 0.0 and abs(np.sin(b)) <= ALIGNED_TOL
    np.testing.assert_allclose(_zpzpz(a, b, c), M, atol=1e-14)


def test_elbow_angle_is_accurate_near_folding_and_nan_out_of_reach():
    L1, L2 = 0.3, 0.25
    q = np.array([0.3, 2.0, np.pi - 1e-7, np.pi - 1e-9])  # the product form keeps the folded end accurate
    d2 = L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * np.cos(q)
    c, s = elbow_angle(d2, L1, L2)
    np.testing.assert_allclose(np.arctan2(s, c), q, rtol=1e-6)
    c, s = elbow_angle(np.array([(L1 + L2) ** 2 * (1 + 1e-9), (L1 - L2) ** 2 * (1 - 1e-6)]), L1, L2)
    assert np.all(np.isnan(c)) and np.all(np.isnan(s))
    c, _ = elbow_angle(np.array((L1 + L2) ** 2 * (1 + 0.1 * REACH_TOL)), L1, L2)
    assert c == 1.0  # rounding at full reach is not "unreachable"


@pytest.mark.parametrize("x", [-3 * np.pi + 1e-9, -np.pi, 0.4, np.pi, 3 * np.pi])
def test_wrap_near(x):
    w = wrap_near(np.array(x))
    assert -np.pi < w <= np.pi and np.isclose(np.cos(w), np.cos(x)) and np.isclose(np.sin(w), np.sin(x))
