"""walker.testing: the assertion helpers must pass on equal data and raise on every kind of difference."""

import numpy as np
import pytest

from walker._geometry import pose, rot_x, rot_z
from walker.testing import CONSTRAINT_WALKS, assert_angles_equal, assert_pose_equal, axis_angle_matrices


def _poses(n=4, seed=0):
    rng = np.random.default_rng(seed)
    return pose(rot_z(rng.uniform(-3, 3, n)) @ rot_x(rng.uniform(-3, 3, n)), rng.normal(size=(n, 3)))


def test_assert_pose_equal_passes_within_tolerance():
    T = _poses()
    assert_pose_equal(T, T)
    moved = T.copy()
    moved[1, 0, 3] += 0.5e-9
    assert_pose_equal(moved, T)  # 0.5 nm < 1 nm
    assert_pose_equal(np.stack([T[2]] * 3), T[2])  # broadcasting


def test_assert_pose_equal_raises_on_position():
    T = _poses()
    moved = T.copy()
    moved[2, 1, 3] += 1e-6
    with pytest.raises(AssertionError, match=r"flat index 2 of 4: position error 1e-06 m"):
        assert_pose_equal(moved, T, err_msg="(case A)")
    with pytest.raises(AssertionError, match=r"case A"):
        assert_pose_equal(moved, T, err_msg="(case A)")
    assert_pose_equal(moved, T, atol_m=2e-6)


def test_assert_pose_equal_raises_on_rotation():
    T = _poses()
    turned = T.copy()
    turned[3, :3, :3] = turned[3, :3, :3] @ axis_angle_matrices([1.0, 2.0, -1.0], 1e-6)
    with pytest.raises(AssertionError, match=r"flat index 3 .* rotation error 1e-06 rad"):
        assert_pose_equal(turned, T)
    assert_pose_equal(turned, T, atol_rad=2e-6)


def test_assert_pose_equal_raises_on_bottom_row_and_shape():
    T = _poses()
    bad = T.copy()
    bad[0, 3, 0] = 1e-3
    with pytest.raises(AssertionError, match="1 poses differ"):
        assert_pose_equal(bad, T)
    with pytest.raises(AssertionError, match=r"shape \(\.\.\., 4, 4\)"):
        assert_pose_equal(T[..., :3, :3], T[..., :3, :3])


def test_assert_angles_equal_is_modulo_two_pi():
    a = np.array([0.1, -3.1, 3.1, 1.0])
    assert_angles_equal(a + 2 * np.pi * np.array([1, -1, 3, 0]), a)
    assert_angles_equal(np.pi, -np.pi)
    with pytest.raises(AssertionError, match=r"up to 1e-06 rad at flat index 3"):
        assert_angles_equal(a + np.array([0, 0, 0, 1e-6]), a)
    with pytest.raises(AssertionError, match="up to 0.2"):
        assert_angles_equal(np.pi - 0.1, -np.pi + 0.1)  # across the wrap, 0.2 apart
    assert_angles_equal(a + 1e-6, a, atol_rad=2e-6)


def test_assert_angles_equal_compares_nan_patterns():
    a = np.array([0.5, np.nan, 1.0])
    assert_angles_equal(a, a)
    with pytest.raises(AssertionError, match="NaN pattern differs"):
        assert_angles_equal(a, np.array([0.5, 0.2, 1.0]))
    with pytest.raises(AssertionError, match="differ mod 2 pi"):
        assert_angles_equal(a, np.array([0.5, np.nan, 1.1]))


def test_axis_angle_matrices_is_a_rotation_oracle():
    R = axis_angle_matrices([0.0, 0.0, 2.0], np.array([0.0, np.pi / 2]))
    np.testing.assert_allclose(R[1] @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)  # right-handed about +z
    np.testing.assert_allclose(R[0], np.eye(3))
    Q = axis_angle_matrices([1.0, -2.0, 0.5], np.linspace(-3, 3, 9))
    np.testing.assert_allclose(np.swapaxes(Q, -1, -2) @ Q, np.broadcast_to(np.eye(3), Q.shape), atol=1e-15)


def test_constraint_walks_cover_the_tested_range():
    heights = [w[0] for w in CONSTRAINT_WALKS.values()]
    speeds = [w[1] for w in CONSTRAINT_WALKS.values()]
    assert min(heights) <= 1.5 and max(heights) >= 1.95 and min(speeds) <= 0.8 and max(speeds) >= 1.8
    assert sum(w[3] is None for w in CONSTRAINT_WALKS.values()) >= 3  # straight walks for the symmetry shortcut
