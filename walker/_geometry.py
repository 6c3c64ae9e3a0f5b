"""Rigid-body helpers shared by the model, the gait and the exports: batched NumPy, one definition each.

Rotations are right-handed about a coordinate axis; ``angle`` may have any shape (...) and the result is
(..., 3, 3), or (..., 4, 4) homogeneous with ``homogeneous=True``. Poses are (..., 4, 4) homogeneous
transforms [R | p; 0 0 0 1]. Angles in radians, lengths in metres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_rotations", "rot_x", "rot_y", "rot_z", "pose", "inverse", "translation", "MIRROR_Y",
           "mirror_frame", "lowest_point_z"]

#: Reflection through the x-z plane (y -> -y) as a homogeneous matrix: the left/right mirror of the body.
MIRROR_Y = np.diag([1.0, -1.0, 1.0, 1.0])
MIRROR_Y.setflags(write=False)


def axis_rotations(angle, axis: int, *, homogeneous: bool = False) -> np.ndarray:
    """Rotations by ``angle`` (..., radians) about coordinate axis ``axis`` (0 = x, 1 = y, 2 = z)."""
    c, s = np.cos(angle), np.sin(angle)
    n = 4 if homogeneous else 3
    R = np.zeros(np.shape(angle) + (n, n))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    if homogeneous:
        R[..., 3, 3] = 1.0
    return R


def rot_x(angle, *, homogeneous: bool = False) -> np.ndarray:
    """Rotations about x by ``angle`` (..., radians)."""
    return axis_rotations(angle, 0, homogeneous=homogeneous)


def rot_y(angle, *, homogeneous: bool = False) -> np.ndarray:
    """Rotations about y by ``angle`` (..., radians)."""
    return axis_rotations(angle, 1, homogeneous=homogeneous)


def rot_z(angle, *, homogeneous: bool = False) -> np.ndarray:
    """Rotations about z by ``angle`` (..., radians)."""
    return axis_rotations(angle, 2, homogeneous=homogeneous)


def pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transforms (..., 4, 4) from rotations R (..., 3, 3) and translations p (..., 3), broadcast."""
    T = np.zeros(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]) + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverses (..., 4, 4) of rigid transforms T (..., 4, 4): [R^T | -R^T p]."""
    R = np.swapaxes(T[..., :3, :3], -1, -2)
    return pose(R, -np.einsum("...ij,...j->...i", R, T[..., :3, 3]))


def translation(x: float, y: float, z: float) -> np.ndarray:
    """The (4, 4) pure translation by (x, y, z) metres."""
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def mirror_frame(T: np.ndarray) -> np.ndarray:
    """The mirror image S T S (S = ``MIRROR_Y``) of frames T (..., 4, 4) through the x-z plane."""
    return MIRROR_Y @ T @ MIRROR_Y


def lowest_point_z(centres: np.ndarray, rotations: np.ndarray, semi_axes: np.ndarray) -> np.ndarray:
    """Height of the lowest point of ellipsoids {c + R diag(a) u : |u| = 1}: z_c - sqrt(sum_k (R_zk a_k)^2).

    ``centres`` (..., 3) metres, ``rotations`` (..., 3, 3) (columns = local axes in the world),
    ``semi_axes`` (..., 3) metres; returns (...) metres.
    """
    return centres[..., 2] - np.sqrt(np.sum((rotations[..., 2, :] * semi_axes) ** 2, axis=-1))
