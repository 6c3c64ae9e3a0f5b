"""The Motion contract, checked: what ``Motion.__post_init__`` requires of every field, so of every motion
built and of every file ``Motion.load`` reads.

With F = ``len(times)`` frames and S = ``len(segments)`` segments:

- ``times``: (F,) real numbers, finite, strictly increasing, F >= 1;
- ``segments``: S >= 1 distinct non-empty strings;
- ``centers``: (F, S, 3) finite; ``anchors``: None or (S, 3) finite;
- ``semi_axes``: (S, 3) or (F, S, 3), finite and > 0;
- ``rotations``: (F, S, 3, 3) finite proper rotations: max |R^T R - I| <= ``TOL`` and det R > 0;
- ``body``: (F, 4, 4) finite rigid transforms: rotation part as above, last row (0, 0, 0, 1) within ``TOL``;
- ``joints``: a mapping of ``JOINT_GROUPS`` names (any subset) to (F, n) finite reals, n = ``JOINT_SIZES``;
- ``phase``: a mapping of "right"/"left" (any subset) to (F,) integers in 0..3 (``walker.gait.PHASES``);
- ``contact``: a mapping of "right"/"left" (any subset) to (F,) bools;
- ``meta``: a mapping with string keys.

Arrays must be NumPy arrays of the right kind (real numbers: float or integer dtypes; never bool, complex or
object). Each failure is a ValueError naming the field, what was expected and where it failed, e.g.
``motion.times must be strictly increasing, got a decrease at frame 17 (0.68 s after 0.72 s)``.

Cost: vectorised, the rotations in cache-sized blocks of 4096: about 0.1 s for a 100,000-frame motion of
16 segments (1.6 million rotations, two thirds of the time), against 0.12 s for ``np.load`` to read it.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

import numpy as np

from .skeleton import JOINT_GROUPS

__all__ = ["check_motion", "TOL", "JOINT_SIZES", "SIDES", "N_PHASES"]

#: Tolerance of the rotation and rigid-transform checks.
TOL = 1e-6
#: Joint variables of each ``JOINT_GROUPS`` name: 6R arms and legs, 3 angles for the body and the head.
JOINT_SIZES: Mapping[str, int] = MappingProxyType(
    {"right_leg": 6, "left_leg": 6, "right_arm": 6, "left_arm": 6, "body": 3, "head": 3})
#: Keys of ``phase`` and ``contact``.
SIDES = ("right", "left")
#: Number of leg-phase labels, ``len(walker.gait.PHASES)`` (walker.gait imports this package's motion).
N_PHASES = 4
_REAL, _INT, _BOOL = "fiu", "iu", "b"
_KIND_TEXT = {_REAL: "real numbers (a float or integer dtype)", _INT: "integers", _BOOL: "bools"}
_BLOCK = 4096


def check_motion(m) -> None:
    """Raise ValueError (naming the field) if Motion ``m`` breaks the contract of the module docstring."""
    F = _check_times(m.times)
    S = _check_segments(m.segments)
    names = tuple(m.segments)
    _finite(_array(m.centers, "centers", ((F, S, 3),), _REAL), "centers", "fs", names)
    semi = _array(m.semi_axes, "semi_axes", ((S, 3), (F, S, 3)), _REAL)
    if not (np.all(semi > 0) and np.all(np.isfinite(semi))):
        bad = ~(np.isfinite(semi) & (semi > 0))
        raise ValueError("motion.semi_axes must be finite and positive (metres), got "
                         f"{_first(semi, bad, 'fs'[3 - semi.ndim:], names)}")
    rot = _finite(_array(m.rotations, "rotations", ((F, S, 3, 3),), _REAL), "rotations", "fs", names)
    _proper(rot, "rotations", names)
    body = _finite(_array(m.body, "body", ((F, 4, 4),), _REAL), "body", "f")
    _proper(body[:, :3, :3], "body", names)
    row = np.abs(body[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1, initial=0.0)
    if not np.all(row <= TOL):
        f = int(np.argmax(~(row <= TOL)))
        raise ValueError(f"motion.body must be rigid transforms with last row [0, 0, 0, 1], got "
                         f"{body[f, 3].tolist()} at frame {f}")
    if m.anchors is not None:
        _finite(_array(m.anchors, "anchors", ((S, 3),), _REAL), "anchors", "s", names)
    _check_mappings(m, F)
    if not isinstance(m.meta, Mapping) or not all(isinstance(k, str) for k in m.meta):
        raise ValueError(f"motion.meta must be a mapping with string keys, got {type(m.meta).__name__}")


def _check_times(times) -> int:
    t = _array(times, "times", None, _REAL)
    if t.ndim != 1 or len(t) < 1:
        raise ValueError(f"motion.times must have shape (F,) with F >= 1 frames, got {t.shape}")
    _finite(t, "times", "f")
    d = np.diff(t)
    if not np.all(d > 0):
        f = int(np.argmax(~(d > 0))) + 1
        what = "a repeat" if t[f] == t[f - 1] else "a decrease"
        raise ValueError(f"motion.times must be strictly increasing, got {what} at frame {f} "
                         f"({t[f].item()!r} s after {t[f - 1].item()!r} s)")
    return len(t)


def _check_segments(segments) -> int:
    if isinstance(segments, (str, bytes)) or not hasattr(segments, "__len__"):
        raise ValueError(f"motion.segments must be a sequence of names, got {type(segments).__name__}")
    bad = [s for s in segments if not isinstance(s, str) or not s]
    if not len(segments) or bad:
        raise ValueError(f"motion.segments must be one or more non-empty strings, got {list(segments)[:4]!r}")
    if len(set(segments)) != len(segments):
        raise ValueError(f"motion.segments must be distinct, got {sorted(segments)!r}")
    return len(segments)


def _check_mappings(m, F: int) -> None:
    for group, allowed in (("joints", JOINT_GROUPS), ("phase", SIDES), ("contact", SIDES)):
        mapping = getattr(m, group)
        if not isinstance(mapping, Mapping):
            raise ValueError(f"motion.{group} must be a mapping, got {type(mapping).__name__}")
        for key, value in mapping.items():
            if key not in allowed:
                raise ValueError(f"motion.{group} keys must be among {', '.join(allowed)}, got {key!r}")
            name = f"{group}[{key!r}]"
            if group == "joints":
                _finite(_array(value, name, ((F, JOINT_SIZES[key]),), _REAL), name, "f")
            elif group == "phase":
                p = _array(value, name, ((F,),), _INT)
                if not np.all((p >= 0) & (p < N_PHASES)):
                    f = int(np.argmax(~((p >= 0) & (p < N_PHASES))))
                    raise ValueError(f"motion.{name} must hold leg-phase labels 0..{N_PHASES - 1}, got "
                                     f"{p[f]} at frame {f}")
            else:
                _array(value, name, ((F,),), _BOOL)


def _array(x, name: str, shapes, kinds: str) -> np.ndarray:
    """``x`` if it is an ndarray of ``kinds`` with one of ``shapes`` (None: any); ValueError otherwise."""
    if not isinstance(x, np.ndarray):
        raise ValueError(f"motion.{name} must be a NumPy array, got {type(x).__name__}")
    if x.dtype.kind not in kinds or x.dtype.fields is not None:
        raise ValueError(f"motion.{name} must hold {_KIND_TEXT[kinds]}, got dtype {x.dtype}")
    if shapes is not None and x.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise ValueError(f"motion.{name} must have shape {want}, got {x.shape}")
    return x


def _finite(x: np.ndarray, name: str, axes: str, names: tuple[str, ...] = ()) -> np.ndarray:
    """``x`` if it holds no NaN or inf; ValueError naming the first bad entry otherwise."""
    if x.dtype.kind == "f" and not np.all(np.isfinite(x)):
        raise ValueError(f"motion.{name} must be finite (no NaN or inf), got "
                         f"{_first(x, ~np.isfinite(x), axes, names)}")
    return x


def _first(x: np.ndarray, bad: np.ndarray, axes: str, names: tuple[str, ...]) -> str:
    """"<value> at frame f, segment '<name>', index [i]" for the first True of ``bad``."""
    idx = np.unravel_index(int(np.argmax(bad)), x.shape)
    return f"{x[idx].item()!r} at {_where(idx, axes, names)}"


def _where(idx, axes: str, names: tuple[str, ...]) -> str:
    """The place of ``idx`` whose leading axes are ``axes`` ("f" frame, "s" segment), the rest an index."""
    idx = [int(i) for i in idx]
    parts = [f"frame {i}" if a == "f" else f"segment {names[i]!r}" for a, i in zip(axes, idx)]
    if idx[len(axes):]:
        parts.append(f"index {idx[len(axes):]}")
    return ", ".join(parts)


def _proper(R: np.ndarray, name: str, names: tuple[str, ...]) -> None:
    """Refuse the first of rotations R (..., 3, 3) that is not proper (checked in cache-sized blocks)."""
    flat = R.reshape(-1, 9)
    for a in range(0, len(flat), _BLOCK):
        err, det = _rotation_errors(flat[a:a + _BLOCK])
        ok = (err <= TOL) & (det > 0)
        if not np.all(ok):
            k = int(np.argmax(~ok))
            idx = np.unravel_index(a + k, R.shape[:-2])
            raise ValueError(f"motion.{name} must be rotation matrices (orthonormal columns, det +1), got "
                             f"max |R^T R - I| = {err[k]:.3g}, det = {det[k]:.3g} at "
                             f"{_where(idx, 'fs'[:len(idx)], names)}")


def _rotation_errors(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(max |R^T R - I|, det R) of each row of ``flat`` (N, 9) (R00 R01 ... R22), from the columns' dot
    products on contiguous rows (cheap on many)."""
    m = np.ascontiguousarray(flat.T, dtype=np.float64)
    x, y, z = m[0::3], m[1::3], m[2::3]  # the three columns, each (3, N)
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: inf or nan errors, refused all the same
        err = np.abs((x * x).sum(0) - 1.0)
        for v in ((y * y).sum(0) - 1.0, (z * z).sum(0) - 1.0, (x * y).sum(0), (x * z).sum(0), (y * z).sum(0)):
            np.maximum(err, np.abs(v), out=err)
        det = (z[0] * (x[1] * y[2] - x[2] * y[1]) + z[1] * (x[2] * y[0] - x[0] * y[2])
               + z[2] * (x[0] * y[1] - x[1] * y[0]))
    return err, det
