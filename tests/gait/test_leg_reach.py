"""walker.gait.leg_reach: the planner's two-link leg from the hip to the ankle."""

import numpy as np
import pytest

from walker.gait.leg_reach import LegReach

LEG = LegReach(0.43, 0.42)


def test_distance_and_knee_are_inverse():
    knee = np.linspace(0.0, 2.5, 101)
    np.testing.assert_allclose(LEG.knee(LEG.distance(knee)), knee, atol=1e-7)
    assert LEG.distance(0.0) == pytest.approx(0.85)
    assert LEG.knee(0.86) < 0.0  # beyond full reach: a negative knee, not a clamp


def test_planar_angles_reach_the_ankle():
    rng = np.random.default_rng(5)
    fwd, up = rng.uniform(-0.4, 0.4, 50), rng.uniform(-0.7, -0.5, 50)  # within reach
    a_th, knee = np.moveaxis(LEG.planar(fwd, up), -1, 0)
    a_sh = a_th - knee
    np.testing.assert_allclose(LEG.L1 * np.sin(a_th) + LEG.L2 * np.sin(a_sh), fwd, atol=1e-12)
    np.testing.assert_allclose(-LEG.L1 * np.cos(a_th) - LEG.L2 * np.cos(a_sh), up, atol=1e-12)
    assert np.all(knee >= 0)  # the knee in front
    a_th, knee = LEG.planar(0.6, -0.8)  # 1 m away: full reach, straight knee, in the ankle's direction
    assert knee == pytest.approx(0.0, abs=1e-7) and a_th == pytest.approx(np.arctan2(0.6, 0.8))


def test_hip_ceiling():
    """Hips computed with {B} at height 0 (here 0.05 m above its origin): the {B} height that reaches."""
    hips = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, 0.05]])
    ankles = np.array([[0.3, 0.05, 0.07], [1.0, 0.0, 0.07]])
    c = LEG.hip_ceiling(hips, ankles, 0.1)
    d = LEG.distance(0.1)
    assert c[0] == pytest.approx(0.07 - 0.05 + np.sqrt(d * d - 0.3 ** 2 - 0.05 ** 2))
    assert np.isnan(c[1])  # out of horizontal reach
