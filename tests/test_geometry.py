"""walker._geometry: rotation builders, poses, inverses, the left/right mirror and the lowest point of an ellipsoid."""

import numpy as np
import pytest

from walker._geometry import (MIRROR_Y, axis_rotations, inverse, lowest_point_z, mirror_frame, pose, rot_x, rot_y,
                              rot_z, translation)
from walker.testing import assert_pose_equal, axis_angle_matrices

E = np.eye(3)


@pytest.mark.parametrize("axis, builder", [(0, rot_x), (1, rot_y), (2, rot_z)])
@pytest.mark.parametrize("shape", [(), (7,), (2, 3)])
def test_rotations_are_right_handed_about_their_axis(axis, builder, shape):
    """Against Rodrigues' formula, batched, 3x3 and homogeneous."""
    a = np.random.default_rng(axis).uniform(-4, 4, shape)
    want = axis_angle_matrices(E[axis], a)
    np.testing.assert_allclose(builder(a), want, atol=1e-15)
    np.testing.assert_array_equal(axis_rotations(a, axis), builder(a))
    H = builder(a, homogeneous=True)
    assert H.shape == shape + (4, 4)
    np.testing.assert_array_equal(H[..., :3, :3], builder(a))
    np.testing.assert_array_equal(H[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], shape + (4,)))
    np.testing.assert_array_equal(H[..., :3, 3], 0.0)


def test_pose_inverse_and_translation():
    rng = np.random.default_rng(4)
    R = rot_z(rng.uniform(-3, 3, 5)) @ rot_x(rng.uniform(-3, 3, 5))
    p = rng.normal(size=(5, 3))
    T = pose(R, p)
    assert_pose_equal(T @ inverse(T), np.eye(4), atol_m=1e-15, atol_rad=1e-15)
    assert_pose_equal(inverse(T) @ T, np.eye(4), atol_m=1e-15, atol_rad=1e-15)
    np.testing.assert_array_equal(translation(1.0, -2.0, 0.5)[:3, 3], [1.0, -2.0, 0.5])
    assert pose(R[0], p).shape == (5, 4, 4)  # R and p broadcast


def test_mirror_is_the_reflection_through_the_xz_plane():
    T = pose(rot_z(0.3) @ rot_y(0.2), np.array([0.1, 0.4, -0.2]))
    M = mirror_frame(T)
    np.testing.assert_allclose(M[:3, 3], [0.1, -0.4, -0.2])
    np.testing.assert_allclose(mirror_frame(M), T, atol=1e-16)
    assert not MIRROR_Y.flags.writeable


def test_lowest_point_of_an_ellipsoid():
    """The closed form against a dense sampling of the surface."""
    rng = np.random.default_rng(7)
    R = rot_z(0.7) @ rot_y(-0.4) @ rot_x(1.1)
    a = np.array([0.12, 0.05, 0.03])
    c = np.array([0.2, -0.1, 0.15])
    u = rng.normal(size=(200000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    sampled = (c + (u * a) @ R.T)[:, 2].min()
    exact = lowest_point_z(c, R, a)
    assert exact <= sampled and sampled - exact < 1e-5
    np.testing.assert_allclose(lowest_point_z(np.stack([c, c]), np.stack([R, E]), np.stack([a, a])),
                               [exact, c[2] - a[2]])
