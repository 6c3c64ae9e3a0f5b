"""Test helpers for code that uses the kinematic chains (public, importable from tests of any module)."""

from __future__ import annotations

import numpy as np

from .dh import wrap_angle
from .path import Path

__all__ = ["assert_pose_equal", "assert_angles_equal", "axis_angle_matrices", "CONSTRAINT_WALKS"]

_ARC = np.linspace(0.0, 1.6, 17)

#: Walks on which the gait constraints are tested and its smoothness benchmarked:
#: name -> (stature m, speed m/s, steps, path or None). 0.8-1.8 m/s, statures 1.5-1.95 m, straight,
#: corners, a right turn, a curve of many short segments and a speed change.
CONSTRAINT_WALKS = {
    "straight_175_13": (1.75, 1.3, 6, None),
    "straight_150_18": (1.50, 1.8, 6, None),
    "straight_195_08": (1.95, 0.8, 6, None),
    "corners_175_13": (1.75, 1.3, 10, Path([[0, 0], [3, 0], [5, 2], [5, 6]], 1.3)),
    "right_turn_150_17": (1.50, 1.7, 8, Path([[0, 0], [3, 0], [5, -2]], 1.7)),
    "curve_160_11": (1.60, 1.1, 10, Path(np.c_[3 * np.sin(_ARC), 3 - 3 * np.cos(_ARC)], 1.1)),
    "speed_change_185": (1.85, 1.0, 12, Path([[0, 0], [4, 0], [9, 0]], [1.0, 1.6], transition_m=2.0)),
}


def assert_pose_equal(actual, desired, *, atol_m: float = 1e-9, atol_rad: float = 1e-9, err_msg: str = ""):
    """Assert that homogeneous transforms (..., 4, 4) agree: positions within ``atol_m`` metres and
    rotations within ``atol_rad`` radians (angle of R_actual^T R_desired); shapes must broadcast.

    Raises AssertionError naming the worst pose (flat index) and its errors.
    """
    a = np.asarray(actual, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    a, d = np.broadcast_arrays(a, d)
    if a.shape[-2:] != (4, 4):
        raise AssertionError(f"poses must have shape (..., 4, 4), got {a.shape} {err_msg}")
    dp = np.linalg.norm(a[..., :3, 3] - d[..., :3, 3], axis=-1)
    Rrel = np.einsum("...ji,...jk->...ik", a[..., :3, :3], d[..., :3, :3])
    cos = np.clip(0.5 * (np.trace(Rrel, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    vee = 0.5 * np.stack([Rrel[..., 2, 1] - Rrel[..., 1, 2], Rrel[..., 0, 2] - Rrel[..., 2, 0],
                          Rrel[..., 1, 0] - Rrel[..., 0, 1]], axis=-1)
    ang = np.arctan2(np.linalg.norm(vee, axis=-1), cos)
    bad_last = np.abs(a[..., 3, :] - d[..., 3, :]).max(axis=-1) > atol_m
    bad = ~((dp <= atol_m) & (ang <= atol_rad) & ~bad_last)
    if np.any(bad):
        i = int(np.argmax(np.ravel(bad)))
        raise AssertionError(
            f"poses differ at flat index {i} of {bad.size}: position error {np.ravel(dp)[i]:.3g} m "
            f"(atol {atol_m:g}), rotation error {np.ravel(ang)[i]:.3g} rad (atol {atol_rad:g}); "
            f"{int(bad.sum())} poses differ {err_msg}")


def assert_angles_equal(actual, desired, *, atol_rad: float = 1e-9, err_msg: str = ""):
    """Assert that joint angles (radians) agree modulo 2 pi, within ``atol_rad``; NaN must match NaN."""
    a = np.asarray(actual, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    a, d = np.broadcast_arrays(a, d)
    nan_a, nan_d = np.isnan(a), np.isnan(d)
    if np.any(nan_a != nan_d):
        raise AssertionError(f"NaN pattern differs ({int((nan_a != nan_d).sum())} entries) {err_msg}")
    diff = np.abs(wrap_angle(np.where(nan_a, 0.0, a - d)))
    if np.any(diff > atol_rad):
        i = int(np.argmax(np.ravel(diff)))
        raise AssertionError(f"angles differ mod 2 pi by up to {np.ravel(diff)[i]:.3g} rad at flat index {i} "
                             f"(atol {atol_rad:g}) {err_msg}")


def axis_angle_matrices(axis, angle_rad) -> np.ndarray:
    """Rotations (..., 3, 3) by ``angle_rad`` (...) about the ``axis`` (3,) (normalised here), by Rodrigues'
    formula I + sin(a) K + (1 - cos(a)) K^2: an oracle independent of walker's own rotation builders."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    a = np.asarray(angle_rad, dtype=np.float64)[..., None, None]
    return np.eye(3) + np.sin(a) * K + (1.0 - np.cos(a)) * (K @ K)
