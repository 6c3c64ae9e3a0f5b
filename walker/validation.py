"""Input validators shared by the public API: they convert, check and return, or raise ValueError.

Every message names the parameter and what was allowed, e.g.
``speed_m_s must be in (0, 2.5] m/s, got 4.2``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["as_float_array", "check_finite", "check_shape", "check_vector3", "check_range", "check_int",
           "check_bool", "check_transform", "available_memory"]


def as_float_array(x, name: str) -> np.ndarray:
    """``x`` as a float64 ndarray; ValueError naming ``name`` if it is None, not numeric or complex (NumPy
    would drop the imaginary part with only a warning)."""
    try:
        raw = np.asarray(x)
        if x is not None and not _is_complex(raw):
            return raw.astype(np.float64, copy=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {type(x).__name__}") from exc
    if x is None:
        raise ValueError(f"{name} must be a numeric array, got None")
    raise ValueError(f"{name} must be real (not complex), got complex values")


def _is_complex(arr: np.ndarray) -> bool:
    if arr.dtype.kind == "c":
        return True
    return arr.dtype.kind == "O" and any(isinstance(v, (complex, np.complexfloating)) for v in arr.flat)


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
    """``x`` as a finite float inside [lo, hi] (open ends as asked); ValueError otherwise (bools and complex
    numbers are refused)."""
    if isinstance(x, (bool, complex)) or getattr(getattr(x, "dtype", None), "kind", "") in ("b", "c"):
        raise ValueError(f"{name} must be a real number, got {x!r}")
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


def check_bool(x, name: str) -> bool:
    """``x`` as a bool; ValueError unless it is True or False (a string such as "False" is refused)."""
    if not isinstance(x, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {x!r}")
    return bool(x)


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


#: cgroup memory files: (limit, usage, the memory.stat key of the reclaimable page cache), v2 then v1.
_CGROUPS = (("memory.max", "memory.current", "inactive_file"),
            ("memory/memory.limit_in_bytes", "memory/memory.usage_in_bytes", "total_inactive_file"))


def available_memory() -> int | None:
    """Bytes this process can still allocate: /proc/meminfo's MemAvailable (else the free physical pages), or
    less under the memory limit of the cgroup mounted at /sys/fs/cgroup (a container's: the limit less the
    usage, not counting the inactive page cache, which the kernel reclaims); None where unknown."""
    found = []
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            found += [int(line.split()[1]) * 1024 for line in f if line.startswith("MemAvailable:")]
    except (OSError, ValueError, IndexError):
        pass
    if not found:
        try:
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (AttributeError, OSError, ValueError):
            pass
    for limit, usage, cache in _CGROUPS:
        try:
            values = [int(Path("/sys/fs/cgroup", name).read_text(encoding="ascii")) for name in (limit, usage)]
        except (OSError, ValueError):  # no such cgroup, or "max": no limit
            continue
        stat = Path("/sys/fs/cgroup", usage).with_name("memory.stat")
        try:
            reclaimable = next((int(v) for k, v in (line.split() for line in stat.read_text(encoding="ascii")
                                                    .splitlines()) if k == cache), 0)
        except (OSError, ValueError):
            reclaimable = 0
        found.append(values[0] - values[1] + reclaimable)
    return max(0, min(found)) if found else None
