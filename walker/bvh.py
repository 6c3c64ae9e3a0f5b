"""BVH (Biovision hierarchy) export of a :class:`walker.Motion`, and the Euler-angle helpers it uses.

Skeleton. One BVH joint per segment, named as the segment, in the tree ``walker.PARENTS`` (root: the waist).
A segment's joint is its anchor point: p_k = centers[k] + rotations[k] @ anchors[k] in {W}. The BVH frame of
joint k is the segment's ellipsoid frame (``rotations[k]``), so an OFFSET is the constant position of a joint
in its parent's ellipsoid frame, and a joint's rotation channels hold the relative rotation
parent^-1 · child as intrinsic Euler angles in the order written on its CHANNELS line (e.g. ZXY:
R = Rz(a) · Rx(b) · Ry(c), the angles in the order of the channels). With ``euler_order="auto"`` (default)
each joint uses ZXY if its middle angle stays within +-45 deg over the motion, and otherwise the order whose
middle angle stays farthest from +-90 deg (gimbal lock): the model's segment frames put the thighs, upper
arms and hands exactly at the ZXY lock when standing. The root has three position channels (Xposition
Yposition Zposition, absolute) and its rotation relative to the file axes. Leaf segments end in an End Site
at the far side of the ellipsoid (the anchor mirrored through the centre).

Axes. ``up="y"`` (default) writes Y-up coordinates, as most BVH tools assume: file (x, y, z) =
{W} (x, z, -y), and every frame is relabelled the same way (R_file = C · R · C^T). Blender's importer with
its default options (Forward: -Z, Up: Y) then reproduces {W} exactly (z up, walking along +x).
``up="z"`` writes {W} axes unchanged; import it in Blender with Forward: Y, Up: Z.

Units. ``unit="m"`` (default; Blender import Scale 1.0) or ``unit="cm"`` (Scale 0.01). Angles in degrees,
as BVH requires. Frame Time is the spacing of ``motion.times`` in seconds.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Sequence

import numpy as np

from ._geometry import axis_rotations
from .validation import check_range, check_shape
from .files import write_atomic
from .skeleton import PARENTS, SEGMENTS, require_motion

__all__ = ["EULER_ORDERS", "UNITS", "matrices_from_euler", "euler_from_matrices", "joint_positions",
           "bvh_text", "write_bvh"]

#: Tait-Bryan orders accepted for the rotation channels (intrinsic: the first letter is applied first).
EULER_ORDERS: tuple[str, ...] = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
#: Length units: scale from metres.
UNITS: dict[str, float] = {"m": 1.0, "cm": 100.0}
#: {W} -> file axes for each ``up`` choice (proper rotations).
_AXES: dict[str, np.ndarray] = {
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
    "z": np.eye(3),
}
#: A joint offset may vary over frames by this much (metres) before the skeleton is called non-rigid.
RIGID_TOL_M = 1e-6
_DECIMALS = 9
#: Below this |cos(middle angle)| the decomposition is treated as gimbal-locked (last angle set to 0).
_LOCK_EPS = 1e-12
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


def _check_order(order: str, name: str = "euler_order") -> str:
    up = str(order).upper()
    if up not in EULER_ORDERS:
        raise ValueError(f"{name} must be one of {', '.join(EULER_ORDERS)} (or 'auto' for exports), got {order!r}")
    return up


def matrices_from_euler(angles_rad, order: str = "ZXY") -> np.ndarray:
    """Rotation matrices from intrinsic Euler angles, the BVH convention.

    ``R = R_a(angles[..., 0]) @ R_b(angles[..., 1]) @ R_c(angles[..., 2])`` for ``order = "abc"``; each
    R_axis is a right-handed rotation about that coordinate axis.

    Parameters
    ----------
    angles_rad : array-like, shape (..., 3), radians, in the order of ``order``.
    order : one of ``EULER_ORDERS``.

    Returns
    -------
    (..., 3, 3) rotation matrices.
    """
    order = _check_order(order, "order")
    a = check_shape(angles_rad, (3,), "angles_rad")
    R = axis_rotations(a[..., 0], _AXIS_INDEX[order[0]])
    for n in (1, 2):
        R = R @ axis_rotations(a[..., n], _AXIS_INDEX[order[n]])
    return R


def euler_from_matrices(R, order: str = "ZXY") -> np.ndarray:
    """Intrinsic Euler angles (inverse of :func:`matrices_from_euler`), radians, shape (..., 3).

    The middle angle is in [-pi/2, pi/2], the others in (-pi, pi]. At gimbal lock (middle angle at
    +-pi/2, |cos| < 1e-12) the last angle is set to 0 and the first carries the whole remaining rotation.
    Near and at the lock ``matrices_from_euler(euler_from_matrices(R))`` still equals R to ~1e-12.

    Raises
    ------
    ValueError
        ``R`` is not of shape (..., 3, 3) or not finite, or ``order`` is unknown.
    """
    order = _check_order(order, "order")
    R = check_shape(R, (3, 3), "R")
    a, b, c = (_AXIS_INDEX[ax] for ax in order)
    # s = +1 for cyclic orders (XYZ, YZX, ZXY), -1 for the others.
    s = 1.0 if (b - a) % 3 == 1 else -1.0
    mid = np.arctan2(s * R[..., a, c], np.hypot(R[..., a, a], R[..., a, b]))
    first = np.arctan2(-s * R[..., b, c], R[..., c, c])
    # The last angle from the residual R_b(mid)^T R_a(first)^T R = R_c(last), not from its own two entries:
    # near the lock `first` is ill-conditioned, and this way its error is absorbed, so the angles still
    # reproduce R to rounding.
    N = np.swapaxes(axis_rotations(mid, b), -1, -2) @ np.swapaxes(axis_rotations(first, a), -1, -2) @ R
    last = np.arctan2(s * N[..., b, a], N[..., a, a])
    locked = np.hypot(R[..., a, a], R[..., a, b]) < _LOCK_EPS
    if np.any(locked):
        # With last = 0: R @ R_b(mid)^T = R_a(first).
        M = R @ np.swapaxes(axis_rotations(mid, b), -1, -2)
        first = np.where(locked, np.arctan2(s * M[..., c, b], M[..., b, b]), first)
        last = np.where(locked, 0.0, last)
    return np.stack([first, mid, last], axis=-1)


def joint_positions(motion) -> np.ndarray:
    """(F, S, 3) world positions of the segments' joints, p_k = centers[k] + rotations[k] @ anchors[k], metres.

    Raises
    ------
    ValueError
        ``motion.anchors`` is None or not of shape (S, 3).
    """
    S = len(motion.segments)
    if motion.anchors is None:
        raise ValueError("motion.anchors must be given (shape (S, 3), metres) to locate the joints, got None")
    anchors = np.asarray(motion.anchors, dtype=np.float64)
    if anchors.shape != (S, 3):
        raise ValueError(f"motion.anchors must have shape ({S}, 3), got {anchors.shape}")
    return motion.centers + np.einsum("fsij,sj->fsi", motion.rotations, anchors)


def _tree(parents: Sequence[int], S: int) -> tuple[int, list[list[int]]]:
    """Root index and children lists of a parent array; ValueError unless it is one tree over S nodes."""
    if isinstance(parents, (str, bytes)) or not isinstance(parents, (Sequence, np.ndarray)):
        raise ValueError(f"parents must be a sequence of segment indices (-1 for the root), got {parents!r:.80}")
    if not all(isinstance(p, (int, np.integer)) and not isinstance(p, (bool, np.bool_)) for p in parents):
        raise ValueError(f"parents entries must be integers (-1 or a segment index), got {list(parents)!r:.80}")
    parents = [int(p) for p in parents]
    if len(parents) != S:
        raise ValueError(f"parents must have one entry per segment ({S}), got {len(parents)}")
    roots = [k for k, p in enumerate(parents) if p == -1]
    if len(roots) != 1:
        raise ValueError(f"parents must have exactly one root (-1), got {len(roots)}")
    if any(not (-1 <= p < S) or p == k for k, p in enumerate(parents)):
        raise ValueError(f"parents entries must be -1 or another segment's index in [0, {S - 1}], got {parents}")
    children: list[list[int]] = [[] for _ in range(S)]
    for k, p in enumerate(parents):
        if p >= 0:
            children[p].append(k)
    seen, stack = set(), [roots[0]]
    while stack:
        k = stack.pop()
        seen.add(k)
        stack.extend(children[k])
    if len(seen) != S:
        raise ValueError("parents must form a tree: some segments are not reachable from the root (a cycle)")
    return roots[0], children


#: The longest frame time accepted, seconds (one frame an hour).
MAX_FRAME_TIME_S = 3600.0


def _frame_time(times: np.ndarray, frame_time_s: float | None) -> float:
    if frame_time_s is not None:
        return check_range(frame_time_s, 0.0, MAX_FRAME_TIME_S, "frame_time_s", unit="s", lo_open=True)
    if len(times) < 2:
        raise ValueError("frame_time_s must be given (seconds, > 0) for a motion with fewer than 2 frames")
    dt = np.diff(np.asarray(times, dtype=np.float64))
    mean = float(dt.mean())
    if not (np.all(dt > 0) and np.abs(dt - mean).max() <= 1e-6 * mean):
        raise ValueError("motion.times must be increasing and uniformly spaced (within 1e-6 relative) for BVH, "
                         f"got spacings in [{dt.min():.6g}, {dt.max():.6g}] s")
    return mean


#: Candidates for ``euler_order="auto"``, most conventional first (ties go to the earlier one).
_AUTO_PREFERENCE = ("ZXY", "ZYX", "YXZ", "YZX", "XYZ", "XZY")
#: ``"auto"`` keeps ZXY for a joint whose ZXY middle angle stays within this many degrees of zero.
_AUTO_KEEP_DEG = 45.0


def _pick_orders(E: np.ndarray) -> list[str]:
    """Per joint: ZXY if its middle angle stays within +-45 deg over all frames, else the order whose middle
    angle stays farthest from +-90 deg (gimbal lock)."""
    best = []
    for k in range(E.shape[1]):
        margins = np.round([np.min(np.cos(euler_from_matrices(E[:, k], order)[:, 1]))
                            for order in _AUTO_PREFERENCE], 6)
        keep = margins[0] >= np.cos(np.radians(_AUTO_KEEP_DEG))
        best.append(_AUTO_PREFERENCE[0 if keep else int(np.argmax(margins))])
    return best


def _fmt(values) -> str:
    return " ".join(f"{v:.{_DECIMALS}f}" for v in _clean(np.asarray(values, dtype=np.float64)).ravel())


def _clean(x: np.ndarray) -> np.ndarray:
    """Round to the written precision and turn -0.0 into 0.0 (so the text shows no '-0.000')."""
    return np.round(x, _DECIMALS) + 0.0


def bvh_text(motion, *, unit: str = "m", up: str = "y", euler_order: str = "auto",
             parents: Sequence[int] | None = None, frame_time_s: float | None = None) -> str:
    """The BVH file contents for ``motion`` (conventions in the module docstring).

    Parameters
    ----------
    motion : a ``walker.Motion`` with ``anchors``.
    unit : ``"m"`` or ``"cm"``, the length unit of the file.
    up : ``"y"`` (Y-up file axes, Blender defaults Forward -Z / Up Y) or ``"z"`` ({W} axes).
    euler_order : ``"auto"`` (default): per joint, ZXY if its middle angle stays within +-45 deg over the
        motion, else the order whose middle angle stays farthest from +-90 deg (gimbal lock); or one of
        ``EULER_ORDERS`` for every joint.
    parents : parent index per segment (-1 for the root); default ``walker.PARENTS``, which requires
        ``motion.segments == walker.SEGMENTS``.
    frame_time_s : seconds per frame; default the (uniform) spacing of ``motion.times``.

    Raises
    ------
    ValueError
        Bad option; anchors missing; non-uniform times; rotations not proper rotations; a joint offset not
        constant in its parent's frame within 1e-6 m (a non-rigid skeleton).
    """
    auto, euler_order, parents = _check_options(require_motion(motion), unit, up, euler_order, parents)
    root, children = _tree(parents, len(motion.segments))
    dt = _frame_time(motion.times, frame_time_s)
    R = _proper_rotations(motion)
    p = joint_positions(motion)
    offsets = _offsets(motion.segments, parents, R, p)
    C = _AXES[up]
    # relative rotations parent^-1 . child, relabelled to file axes: C E C^T (C R for the root)
    E = np.empty_like(R)
    par = np.array([int(q) for q in parents])
    nonroot = par >= 0
    E[:, nonroot] = np.einsum("fsji,fsjk->fsik", R[:, par[nonroot]], R[:, nonroot])
    E[:, root] = R[:, root]
    E = C @ E @ C.T
    orders = _pick_orders(E) if auto else [euler_order] * len(motion.segments)
    lines, columns = _hierarchy(motion, root, children, orders, offsets, p, E, C, UNITS[unit])
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {dt:.{_DECIMALS}f}"]
    buf = io.StringIO()
    np.savetxt(buf, _clean(np.concatenate(columns, axis=1)), fmt=f"%.{_DECIMALS}f", delimiter=" ")
    return "\n".join(lines) + "\n" + buf.getvalue()


def _check_options(motion, unit, up, euler_order, parents):
    """(auto, order, parents) for :func:`bvh_text`, checked against the motion's segment names."""
    if not isinstance(unit, str) or unit not in UNITS:
        raise ValueError(f"unit must be one of {', '.join(UNITS)}, got {unit!r}")
    if not isinstance(up, str) or up not in _AXES:
        raise ValueError(f"up must be one of {', '.join(_AXES)}, got {up!r}")
    auto = str(euler_order).lower() == "auto"
    if not auto:
        euler_order = _check_order(euler_order)
    names = tuple(motion.segments)
    if parents is None:
        if names != SEGMENTS:
            raise ValueError("parents must be given (one index per segment, -1 for the root) when "
                             "motion.segments differ from walker.SEGMENTS")
        parents = PARENTS
    for name in names:
        if not name or any(ch.isspace() for ch in name):
            raise ValueError(f"motion.segments names must be non-empty without spaces for BVH, got {name!r}")
    return auto, euler_order, parents


def _proper_rotations(motion) -> np.ndarray:
    """``motion.rotations`` as float64 (F, S, 3, 3), checked to be proper rotations."""
    R = np.asarray(motion.rotations, dtype=np.float64)
    err = np.abs(np.einsum("fsji,fsjk->fsik", R, R) - np.eye(3)).max(initial=0.0)
    if err > 1e-6 or np.any(np.linalg.det(R) <= 0):
        raise ValueError(f"motion.rotations must be proper rotations (max |R^T R - I| = {err:.3g}, "
                         "allowed 1e-6, and det +1)")
    return R


def _offsets(names, parents, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(S, 3) constant offset of each joint in its parent's frame (metres, {W} axes of the parent frame);
    ValueError if one moves by more than RIGID_TOL_M over the frames."""
    S = len(names)
    offsets = np.zeros((S, 3))
    for k in range(S):
        j = int(parents[k])
        if j < 0:
            continue
        local = np.einsum("fji,fj->fi", R[:, j], p[:, k] - p[:, j])
        offsets[k] = local.mean(axis=0)
        dev = np.abs(local - offsets[k]).max(initial=0.0)
        if dev > RIGID_TOL_M:
            raise ValueError(f"motion is not a rigid skeleton: the joint of {names[k]!r} moves by {dev:.3g} m "
                             f"in the frame of its parent {names[j]!r} (allowed {RIGID_TOL_M:g} m)")
    return offsets


def _end_sites(motion, children) -> dict[int, np.ndarray]:
    """Per leaf segment, its End Site in its own frame: the anchor mirrored through the centre (or the tip
    of its longest semi-axis when the anchor is the centre)."""
    ends = {}
    for k in range(len(motion.segments)):
        if not children[k]:
            a = np.asarray(motion.anchors, dtype=np.float64)[k]
            if np.linalg.norm(a) > 1e-9:
                ends[k] = -2.0 * a
            else:
                semi = motion.frame_semi_axes(0)[k]
                i = int(np.argmax(semi))
                ends[k] = np.eye(3)[i] * semi[i]
    return ends


def _hierarchy(motion, root, children, orders, offsets, p, E, C, scale):
    """The HIERARCHY lines and the per-joint channel columns (F, n) of the MOTION table, depth first."""
    names = tuple(motion.segments)
    ends = _end_sites(motion, children)
    lines = ["HIERARCHY"]
    columns = []

    def emit(k: int, depth: int) -> None:
        pad = "  " * depth
        rot = " ".join(f"{ax}rotation" for ax in orders[k])
        if k == root:
            lines.extend([f"{pad}ROOT {names[k]}", f"{pad}{{", f"{pad}  OFFSET {_fmt(np.zeros(3))}",
                          f"{pad}  CHANNELS 6 Xposition Yposition Zposition {rot}"])
            columns.append(p[:, k] @ C.T * scale)
        else:
            lines.extend([f"{pad}JOINT {names[k]}", f"{pad}{{", f"{pad}  OFFSET {_fmt(C @ offsets[k] * scale)}",
                          f"{pad}  CHANNELS 3 {rot}"])
        columns.append(np.degrees(np.unwrap(euler_from_matrices(E[:, k], orders[k]), axis=0)))
        for child in children[k]:
            emit(child, depth + 1)
        if not children[k]:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {_fmt(C @ ends[k] * scale)}",
                          f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(root, 0)
    return lines, columns


def write_bvh(motion, path, *, overwrite: bool = False, unit: str = "m", up: str = "y",
              euler_order: str = "auto", parents: Sequence[int] | None = None,
              frame_time_s: float | None = None) -> Path:
    """Write :func:`bvh_text` of ``motion`` to ``path`` atomically; returns the path.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    ValueError
        As :func:`bvh_text`, or ``path`` is not a regular file (a device, FIFO or link is never replaced).
    FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError
        As ``walker.files.check_target``.
    """
    text = bvh_text(require_motion(motion), unit=unit, up=up, euler_order=euler_order, parents=parents,
                    frame_time_s=frame_time_s)
    return write_atomic(path, lambda f: f.write(text.encode("ascii")), overwrite=overwrite)
