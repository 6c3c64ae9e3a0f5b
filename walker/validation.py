"""Input validators shared by the public API: they convert, check and return, or raise ValueError.

Every message names the parameter and what was allowed, e.g.
``speed_m_s must be in (0, 2.5] m/s, got 4.2``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["as_float_array", "check_finite", "check_shape", "check_vector3", "check_range", "check_int",
           "check_transform"]


def as_float_array(x, name: str) -> np.ndarray:
    """``x`` as a float64 ndarray; ValueError naming ``name`` if it is not numeric."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    return arr


def check_finite(arr: np.ndarray, name: str) -> np.ndarray:
    """Raise ValueError if ``arr`` holds NaN or infinite values."""
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return arr


def check_shape(x, trailing: tuple[int, ...], name: str, *, finite: bool = True) -> np.ndarray:
    """``x`` as float64 with shape ``(..., *trailing)``; optionally finite."""
    arr = as_float_array(x, name)
    n = len(trailing)
    if arr.ndim < n or arr.shape[arr.ndim - n:] != tuple(trailing):
        want = "(..., " + ", ".join(str(t) for t in trailing) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if finite:
        check_finite(arr, name)
    return arr


def check_vector3(x, name: str) -> np.ndarray:
    """``x`` as a finite float64 vector of shape exactly (3,) (a copy)."""
    arr = check_shape(x, (3,), name)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    return arr.copy()


def check_range(x, lo: float, hi: float, name: str, *, unit: str = "",
                lo_open: bool = False, hi_open: bool = False) -> float:
    """``x`` as a finite float inside [lo, hi] (open ends as asked); ValueError otherwise."""
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {x!r}") from exc
    left, right = ("(" if lo_open else "["), (")" if hi_open else "]")
    u = f" {unit}" if unit else ""
    ok = np.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise ValueError(f"{name} must be in {left}{lo:g}, {hi:g}{right}{u}, got {x!r}")
    return v


def check_int(x, lo: int, name: str, hi: int | None = None) -> int:
    """``x`` as an int >= lo (and <= hi); ValueError otherwise (bools are refused)."""
    if isinstance(x, bool) or not isinstance(x, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {x!r}")
    v = int(x)
    if v < lo or (hi is not None and v > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be an integer {rng}, got {v}")
    return v


def check_transform(T, name: str = "T", *, tol: float = 1e-6) -> np.ndarray:
    """``T`` as float64 (..., 4, 4) homogeneous rigid transforms (R orthonormal, det +1, last row 0 0 0 1)."""
    arr = check_shape(T, (4, 4), name)
    R = arr[..., :3, :3]
    err_orth = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if err_orth > tol:
        raise ValueError(f"{name} must be a rigid transform: rotation part is not orthonormal "
                         f"(max |R^T R - I| = {err_orth:.3g} > {tol:g})")
    # det R = x . (y x z) for the columns; orthonormal columns make it +-1.
    x, y, z = R[..., :, 0], R[..., :, 1], R[..., :, 2]
    det = (x[..., 0] * (y[..., 1] * z[..., 2] - y[..., 2] * z[..., 1])
           - x[..., 1] * (y[..., 0] * z[..., 2] - y[..., 2] * z[..., 0])
           + x[..., 2] * (y[..., 0] * z[..., 1] - y[..., 1] * z[..., 0]))
    if np.any(det <= 0):
        raise ValueError(f"{name} must be a rigid transform: rotation part has det <= 0 (a reflection)")
    if np.abs(arr[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(initial=0.0) > tol:
        raise ValueError(f"{name} must be a rigid transform: last row must be [0, 0, 0, 1]")
    return arr
