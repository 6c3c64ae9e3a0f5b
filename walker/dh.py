"""Denavit-Hartenberg kinematics in the paper's convention, and the shared 6R chain machinery.

The paper (Section 2, Tables 1 and 2) writes the link transform as

    A_i = Rz(theta_i + theta_offset_i) . Tz(r_i) . Tx(d_i) . Rx(alpha_i)

with **r the joint offset** (along z_{i-1}) and **d the link length** (along x_i). In the usual textbook
letters (Craig, Spong, Robotics Toolbox ``RevoluteDH(d=, a=, alpha=)``) the paper's r is *d* and the paper's
d is *a*. This package keeps the paper's letters and order: a DH table is a (6, 4) array with columns
(theta offset rad, r = joint offset m, d = link length m, alpha = twist rad).

Joint i rotates about z_{i-1}; frame 0 is the limb base, frame 6 the end-effector (tool).
Angles are radians, lengths metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .rate_control import ChainTrack, track
from .validation import as_float_array, check_shape, check_transform

__all__ = ["LIMIT_TOL_RAD", "wrap_angle", "link_transforms", "DHChain", "ChainTrack"]

_TWO_PI = 2.0 * np.pi
#: Tolerance (radians) used when testing joint values against limit windows.
LIMIT_TOL_RAD = 1e-12

#: Poses per block in ``ik`` (the solver is memory-bound; blocks of a few thousand stay in cache).
IK_CHUNK = 8192

_FULL = np.array([[-np.pi, np.pi]] * 6)


def wrap_angle(x):
    """Angles (radians, any shape) wrapped to (-pi, pi]; ValueError for complex or non-numeric input."""
    x = as_float_array(x, "angles")
    return np.pi - np.mod(np.pi - x, _TWO_PI)


def _angle_diff_sq(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum over the last axis of squared wrapped differences a - b (radians^2); cheap form of wrap_angle."""
    d = a - b
    d -= _TWO_PI * np.rint(d * (1.0 / _TWO_PI))
    return np.einsum("...i,...i->...", d, d)


def link_transforms(dh: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The six link transforms A_i (..., 6, 4, 4) for joint values q (..., 6), in the paper's DH convention.

    ``dh`` is (6, 4): columns (theta offset rad, r = joint offset m, d = link length m, alpha rad).
    """
    theta = q + dh[:, 0]
    ct, st = np.cos(theta), np.sin(theta)
    r, d = dh[:, 1], dh[:, 2]
    ca, sa = np.cos(dh[:, 3]), np.sin(dh[:, 3])
    A = np.zeros(q.shape + (4, 4), dtype=np.float64)
    # Rz(t) Tz(r) Tx(d) Rx(a) = [[ct, -st ca,  st sa, d ct],
    #                            [st,  ct ca, -ct sa, d st],
    #                            [0,   sa,     ca,    r   ],
    #                            [0,   0,      0,     1   ]]
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = d * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = d * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = r
    A[..., 3, 3] = 1.0
    return A


def _fk_all(dh: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Frames 0..6 in the base, (..., 7, 4, 4); frame 0 is the identity."""
    A = link_transforms(dh, q)
    out = np.empty(q.shape[:-1] + (7, 4, 4), dtype=np.float64)
    out[..., 0, :, :] = np.eye(4)
    out[..., 1, :, :] = A[..., 0, :, :]
    for i in range(1, 6):  # six links, not a loop over poses
        out[..., i + 1, :, :] = out[..., i, :, :] @ A[..., i, :, :]
    return out


def _fk(dh: np.ndarray, q: np.ndarray) -> np.ndarray:
    """End-effector pose (..., 4, 4) in the base frame."""
    A = link_transforms(dh, q)
    T = A[..., 0, :, :]
    for i in range(1, 6):
        T = T @ A[..., i, :, :]
    return T


def _jacobian(dh: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (..., 6, 6) in the base frame: rows (v of the frame-6 origin; omega)."""
    F = _fk_all(dh, q)
    z = F[..., :6, :3, 2]
    o = F[..., :6, :3, 3]
    p = F[..., 6, None, :3, 3]
    J = np.empty(q.shape[:-1] + (6, 6), dtype=np.float64)
    J[..., :3, :] = np.swapaxes(np.cross(z, p - o), -1, -2)
    J[..., 3:, :] = np.swapaxes(z, -1, -2)
    return J


def _check_limits(limits, name: str = "limits") -> np.ndarray:
    """Validate joint-limit windows: (6, 2) radians, finite, lower <= upper, width <= 2 pi.

    ``None`` means no limits: [-pi, pi] for every joint. Returns a read-only float64 copy.
    """
    if limits is None:
        arr = _FULL.copy()
    else:
        arr = as_float_array(limits, name)
        if arr.shape != (6, 2):
            raise ValueError(f"{name} must have shape (6, 2) (lower, upper per joint, radians), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        bad = np.nonzero(arr[:, 0] > arr[:, 1])[0]
        if bad.size:
            raise ValueError(f"{name} must have lower <= upper for every joint; joint {bad[0] + 1} has "
                             f"[{arr[bad[0], 0]:g}, {arr[bad[0], 1]:g}] rad")
        wide = np.nonzero(arr[:, 1] - arr[:, 0] > _TWO_PI + LIMIT_TOL_RAD)[0]
        if wide.size:
            raise ValueError(f"{name} windows must be at most 2 pi rad wide; joint {wide[0] + 1} spans "
                             f"{arr[wide[0], 1] - arr[wide[0], 0]:g} rad")
        arr = arr.copy()
    arr.setflags(write=False)
    return arr


def _check_length(x, name: str) -> float:
    if isinstance(x, (bool, complex)) or getattr(getattr(x, "dtype", None), "kind", "") in ("b", "c"):
        raise ValueError(f"{name} must be a real positive finite length in metres, got {x!r}")
    try:
        v = float(x)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive finite length in metres, got {x!r}") from exc
    if not (np.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite length in metres (> 0 m), got {x!r}")
    return v


@dataclass(frozen=True, eq=False)
class DHChain:
    """A 6R chain with lengths L1, L2, L3 (metres) and joint-limit windows (radians); base class.

    Subclasses give the DH table (``_dh_rows``), the closed-form ``ik``, the mirror offsets and the
    singularity measures. Joint limits are windows [lower, upper] (lower <= upper, width <= 2 pi); angles
    are equivalent mod 2 pi and a window may extend past +-pi.
    """

    L1: float
    L2: float
    L3: float
    limits: np.ndarray | None = field(default=None)

    #: Offsets c of the left/right mirror q' = c - q (radians); set by subclasses.
    mirror_offsets: ClassVar[np.ndarray] = np.zeros(6)
    singularity_names: ClassVar[tuple[str, str, str]] = ("", "", "")
    table_name: ClassVar[str] = ""
    branch_bits: ClassVar[str] = ""

    def __post_init__(self):
        for name in ("L1", "L2", "L3"):
            object.__setattr__(self, name, _check_length(getattr(self, name), name))
        object.__setattr__(self, "limits", _check_limits(self.limits, "limits"))

    # ---- data -------------------------------------------------------------------------------------
    @property
    def dh(self) -> np.ndarray:
        """(6, 4) DH table, columns (theta offset rad, r = joint offset m, d = link length m, alpha rad)."""
        return self._dh_rows()

    def _dh_rows(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def ideal(self) -> bool:
        """True for the ideal geometry of Section 2: L1 == L2 and no joint limits."""
        return self.L1 == self.L2 and bool(np.all(self.limits == _FULL))

    # ---- kinematics -------------------------------------------------------------------------------
    def fk(self, q) -> np.ndarray:
        """Pose of the end-effector frame 6 in the limb base frame 0.

        Parameters
        ----------
        q : array-like, shape (..., 6), joint values in radians.

        Returns
        -------
        T : (..., 4, 4) homogeneous transform (metres).

        Raises
        ------
        ValueError naming ``q`` for a wrong shape or non-finite values.
        """
        return _fk(self.dh, check_shape(q, (6,), "q"))

    def fk_all(self, q) -> np.ndarray:
        """Frames 0..6 in the base frame, (..., 7, 4, 4), for q (..., 6) radians; frame 0 is the identity."""
        return _fk_all(self.dh, check_shape(q, (6,), "q"))

    def jacobian(self, q) -> np.ndarray:
        """Geometric Jacobian (..., 6, 6) in the base frame for q (..., 6) radians.

        Rows 0..2: linear velocity of the frame-6 origin (m/s per rad/s); rows 3..5: angular velocity.
        Column i is [z_{i-1} x (p6 - o_{i-1}); z_{i-1}] with z, o from ``fk_all``.
        """
        return _jacobian(self.dh, check_shape(q, (6,), "q"))

    def ik(self, T) -> np.ndarray:
        """All eight closed-form IK branches (..., 8, 6) of tool poses T (..., 4, 4); see the subclass."""
        T = check_shape(T, (4, 4), "T", finite=False)
        batch = T.shape[:-2]
        flat = T.reshape(-1, 4, 4)
        out = np.empty((flat.shape[0], 8, 6), dtype=np.float64)
        for s in range(0, flat.shape[0], IK_CHUNK):  # chunks of poses keep the temporaries in cache
            block = check_transform(flat[s:s + IK_CHUNK], "T")
            self._ik_kernel(block, out[s:s + IK_CHUNK])
        return out.reshape(batch + (8, 6))

    def _ik_kernel(self, T: np.ndarray, out: np.ndarray) -> None:
        """Write the branches of validated poses T (n, 4, 4) into out (n, 8, 6)."""
        raise NotImplementedError

    def singularity_measures(self, q) -> np.ndarray:
        raise NotImplementedError

    # ---- joint limits -----------------------------------------------------------------------------
    def within_limits(self, q) -> np.ndarray:
        """(...,) bool: every joint of q (..., 6) lies in its window (mod 2 pi, tolerance 1e-12 rad).

        NaN joint values are never within limits.
        """
        q = check_shape(q, (6,), "q", finite=False)
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        return np.all(_rel_to_window(q, lo) <= (hi - lo) + LIMIT_TOL_RAD, axis=-1)

    def in_window(self, q) -> np.ndarray:
        """(..., 6) the representative (mod 2 pi) of each angle of q inside its limit window, radians.

        An angle outside its window maps to the window's start plus its excess (use ``within_limits``).
        """
        return self._in_window(check_shape(q, (6,), "q", finite=False))

    def _in_window(self, q: np.ndarray) -> np.ndarray:
        """The representative of each angle in q (..., 6) inside its limit window (start of window if out)."""
        lo = self.limits[:, 0]
        return lo + _rel_to_window(q, lo)

    # ---- mirror -----------------------------------------------------------------------------------
    def mirror_joints(self, q) -> np.ndarray:
        """Joint values of the mirror-image limb, (..., 6) radians wrapped to (-pi, pi].

        With S = diag(1, -1, 1) (reflection through the base x-z plane), fk(q') = S fk(q) S.
        """
        q = check_shape(q, (6,), "q", finite=False)
        return wrap_angle(self.mirror_offsets - q)

    def mirrored(self):
        """The mirror-image limb: same DH table, limit windows mapped through q' = c - q."""
        lo = self.mirror_offsets - self.limits[:, 1]
        hi = self.mirror_offsets - self.limits[:, 0]
        full = (self.limits[:, 1] - self.limits[:, 0]) >= _TWO_PI - LIMIT_TOL_RAD
        shift = wrap_angle(lo) - lo
        lim = np.stack([lo + shift, hi + shift], axis=-1)
        lim[full] = _FULL[full]
        return type(self)(self.L1, self.L2, self.L3, limits=lim)

    # ---- trajectory IK ----------------------------------------------------------------------------
    def ik_nearest(self, T, q_prev):
        """Along a trajectory, the admissible IK branch nearest the previous joint vector (Section 2.1).

        Parameters
        ----------
        T : array-like, shape (..., N, 4, 4), N >= 1 poses of the tool in the base frame (the N axis is
            required, even for one pose).
        q_prev : array-like, shape (..., 6), radians: the joint vector before the first pose.

        Returns
        -------
        q : (..., N, 6) radians. At each pose, among the branches of ``ik`` that are real and
            ``within_limits``, the one with the smallest sum of squared wrapped angle differences to the
            previously chosen q. Each angle is given as its representative inside its limit window; for a
            full-circle window, the representative nearest the previous value (so trajectories are
            continuous). A pose with no admissible branch gives a NaN row, and the next pose is compared with
            the last chosen valid q.
        ok : (..., N) bool, False where no admissible branch exists.

        Raises
        ------
        ValueError naming ``T`` or ``q_prev``.
        """
        T = check_transform(T, "T")
        if T.ndim < 3 or T.shape[-3] < 1:
            raise ValueError(f"T must have shape (..., N, 4, 4) with N >= 1, got {T.shape}")
        q_prev = check_shape(q_prev, (6,), "q_prev")
        batch = np.broadcast_shapes(T.shape[:-3], q_prev.shape[:-1])
        N = T.shape[-3]
        T = np.broadcast_to(T, batch + (N, 4, 4)).reshape(-1, 4, 4)
        qp = np.broadcast_to(q_prev, batch + (6,)).reshape(-1, 6)
        B = qp.shape[0]

        Q = np.empty((B * N, 8, 6))
        for s in range(0, B * N, IK_CHUNK):                       # T is validated already
            self._ik_kernel(T[s:s + IK_CHUNK], Q[s:s + IK_CHUNK])
        Q = Q.reshape(B, N, 8, 6)
        adm = self._admissible(Q)                                 # (B, N, 8)
        valid = adm.any(axis=-1)                                  # (B, N)

        # The branch chosen at pose n depends only on the one chosen at the last valid pose before n, through
        # a map of the 8 branch indices ("successor table"); the maps are composed by a parallel prefix scan
        # (log2 N vectorised steps) instead of a loop over poses.
        pos = np.where(valid, np.arange(N), -1)
        last = np.maximum.accumulate(pos, axis=1)
        pv = np.concatenate([np.full((B, 1), -1), last[:, :-1]], axis=1)   # last valid pose before n
        maps = np.broadcast_to(np.arange(8), (B, N, 8)).copy()             # identity where not valid
        linked = valid & (pv >= 0)
        bi, ni = np.nonzero(linked)
        maps[bi, ni] = _successors(Q[bi, pv[bi, ni]], Q[bi, ni], adm[bi, ni])
        bi, ni = np.nonzero(valid & (pv < 0))                             # first valid pose of each row
        maps[bi, ni] = _nearest_admissible(Q[bi, ni], adm[bi, ni], qp[bi])[:, None]
        step = 1
        while step < N:
            maps[:, step:] = np.take_along_axis(maps[:, step:], maps[:, :-step], axis=-1)
            step *= 2
        ok = valid
        idx = maps[:, :, 0]

        q = np.take_along_axis(Q, idx[:, :, None, None], axis=2)[:, :, 0, :]
        full = self._full_circle()
        if not np.all(full):
            q[..., ~full] = self._in_window(q)[..., ~full]
        if np.any(full):
            q[..., full] = self._unwrap_full(q, ok, qp)[..., full]
        q = np.where(ok[..., None], q, np.nan)
        return q.reshape(batch + (N, 6)), ok.reshape(batch + (N,))

    def _full_circle(self) -> np.ndarray:
        """(6,) bool: joints whose limit window is the full circle."""
        return (self.limits[:, 1] - self.limits[:, 0]) >= _TWO_PI - LIMIT_TOL_RAD

    def _admissible(self, Q: np.ndarray) -> np.ndarray:
        """(...,) bool for branches Q (..., 6): real (not NaN) and within the limits (only the joints with
        a restricted window are tested)."""
        ok = ~np.isnan(Q[..., 0])
        part = ~self._full_circle()
        if np.any(part):
            lo, hi = self.limits[part, 0], self.limits[part, 1]
            ok &= np.all(_rel_to_window(Q[..., part], lo) <= (hi - lo) + LIMIT_TOL_RAD, axis=-1)
        return ok

    @staticmethod
    def _unwrap_full(raw, ok, qp):
        """Continuous representatives along the valid rows of raw (B, N, 6), starting from qp (B, 6)."""
        B, N, _ = raw.shape
        pos = np.where(ok, np.arange(N)[None, :], -1)
        last = np.maximum.accumulate(pos, axis=1)                 # last valid index <= n
        prev = np.concatenate([np.full((B, 1), -1), last[:, :-1]], axis=1)
        ref = np.where((prev >= 0)[..., None],
                       np.take_along_axis(raw, np.maximum(prev, 0)[..., None], axis=1), qp[:, None, :])
        step = np.where(ok[..., None], wrap_angle(raw - ref), 0.0)
        return qp[:, None, :] + np.cumsum(step, axis=1)

    # ---- singularity-robust rate control ---------------------------------------------------------------
    #: Joints (indices) of the positional and the orientational 3x3 block; set by subclasses.
    position_joints: ClassVar[tuple[int, int, int]] = (0, 1, 2)
    orientation_joints: ClassVar[tuple[int, int, int]] = (3, 4, 5)

    def _task_point(self, F: np.ndarray):
        """The decoupled task point of frames F (7, 4, 4) and its 3x3 Jacobian on ``position_joints``."""
        raise NotImplementedError

    def _task_point_desired(self, T: np.ndarray) -> np.ndarray:
        """The decoupled task point (..., 3) of tool poses T (..., 4, 4)."""
        raise NotImplementedError

    def _frames(self, q: np.ndarray) -> np.ndarray:
        """Frames 0..6 (..., 7, 4, 4) of validated joints q (..., 6): ``fk_all`` without the checks."""
        return _fk_all(self.dh, q)

    def track(self, T_path, q0, *, dt: float = 0.01, gain: float = 20.0,
              sigma_eps: tuple[float, float] = (0.04, 0.10),
              damping_max: tuple[float, float] = (0.04, 0.10), damped: bool = True) -> ChainTrack:
        """Follow a tool-pose path by singularity-robust resolved-motion-rate control (CLIK), decoupled.

        The decoupled form of Emiris & Tourassis ("Singularity-robust decoupled control of dual-elbow
        manipulators", paper ref. [24]; Section 4.2): a positional 3x3 block moves the decoupled point
        (elbow: the wrist centre H in the base frame with q1..q3; dual-elbow: the hip centre B seen from the
        tool frame, which depends on q4..q6 only), then an orientational 3x3 block solves the remaining
        three rates for the tool angular velocity. Each block is inverted by damped least squares
        J^T (J J^T + lambda^2 I)^-1 with the variable damping of Nakamura-Hanafusa / Chiaverini:
        lambda^2 = (1 - (sigma_min / eps)^2) lambda_max^2 when the smallest singular value sigma_min < eps,
        and 0 (the exact inverse) otherwise. Commanded velocity = path feed-forward (finite difference)
        + ``gain`` x pose error (closed-loop IK), integrated with explicit Euler steps of ``dt``.

        Parameters
        ----------
        T_path : array-like, shape (N, 4, 4), N >= 2: desired tool poses in the base frame, one per step.
        q0 : array-like, shape (6,): initial joint values, radians.
        dt : step, seconds (> 0).
        gain : error feedback, 1/s; gain * dt must be in [0, 1].
        sigma_eps : (position m, orientation 1) thresholds on sigma_min below which damping starts.
        damping_max : (position m, orientation 1) lambda at sigma_min = 0.
        damped : False for the plain (undamped) inverse of both blocks, for comparison.

        Returns
        -------
        ChainTrack (frozen): q, qdot, damping, sigma_min, position_error_m, orientation_error_rad, dt.

        Raises
        ------
        ValueError naming ``T_path``, ``q0``, ``dt``, ``gain``, ``sigma_eps``, ``damping_max`` or ``damped``
        (True or False only: a string such as "False" is refused).
        """
        return track(self, T_path, q0, dt=dt, gain=gain, sigma_eps=sigma_eps, damping_max=damping_max,
                     damped=damped)

    # ---- printing ---------------------------------------------------------------------------------
    def __str__(self) -> str:
        dh = self.dh
        head = (f"{type(self).__name__}: {self.table_name}; L1 = {self.L1:g} m, L2 = {self.L2:g} m, "
                f"L3 = {self.L3:g} m{' (ideal)' if self.ideal else ''}")
        cols = ("j", "theta", "r (m)", "d (m)", "alpha", "q-", "q+")
        rows = []
        for i in range(6):
            off = np.degrees(dh[i, 0])
            theta = f"q{i + 1}" + (f" {off:+g}°" if off else "")
            rows.append((str(i + 1), theta, f"{dh[i, 1]:g}", f"{dh[i, 2]:g}", f"{np.degrees(dh[i, 3]):g}°",
                         f"{np.degrees(self.limits[i, 0]):g}°", f"{np.degrees(self.limits[i, 1]):g}°"))
        w = [max(len(c), *(len(r[k]) for r in rows)) for k, c in enumerate(cols)]
        line = "+" + "+".join("-" * (x + 2) for x in w) + "+"
        fmt = "| " + " | ".join("{:>%d}" % x for x in w) + " |"
        out = [head, line, fmt.format(*cols), line, *(fmt.format(*r) for r in rows), line]
        out.append("IK branches b = 4 s + 2 e + w: " + self.branch_bits)
        out.append("singularities: " + ", ".join(self.singularity_names))
        return "\n".join(out)


def _rel_to_window(q: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """Angle of q past the window start lo, in [-tol, 2 pi - tol) (tol = LIMIT_TOL_RAD); NaN stays NaN."""
    x = q - lo + LIMIT_TOL_RAD
    return x - _TWO_PI * np.floor(x * (1.0 / _TWO_PI)) - LIMIT_TOL_RAD


def _successors(prev: np.ndarray, nxt: np.ndarray, adm_n: np.ndarray, chunk: int = 256) -> np.ndarray:
    """For each branch i of prev (K, 8, 6), the admissible branch j of nxt (K, 8, 6) nearest it; (K, 8) int.

    adm_n (K, 8) marks the admissible branches of nxt. Distances are sums over joints of squared wrapped
    differences, accumulated joint by joint on a joint-major copy, in chunks of poses so the (chunk, 8, 8)
    temporaries stay in cache (these 8 x 8 pairwise distances dominate ``ik_nearest``).
    """
    P = np.ascontiguousarray(np.moveaxis(prev, -1, 0))          # (6, K, 8)
    X = np.ascontiguousarray(np.moveaxis(nxt, -1, 0))
    out = np.empty(prev.shape[:2], dtype=np.int64)
    for s in range(0, prev.shape[0], chunk):  # chunks of poses, for cache locality
        e = s + chunk
        D = np.zeros((min(e, prev.shape[0]) - s, 8, 8))
        for j in range(6):
            d = X[j, s:e, None, :] - P[j, s:e, :, None]         # d[k, i, j']: branch i before, j' after
            d -= _TWO_PI * np.rint(d * (1.0 / _TWO_PI))
            d *= d
            D += d
        out[s:e] = np.argmin(np.where(adm_n[s:e, None, :], D, np.inf), axis=-1)
    return out


def _nearest_admissible(Qn: np.ndarray, adm_n: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Index of the admissible branch of Qn (..., 8, 6) nearest ref (..., 6)."""
    d = _angle_diff_sq(Qn, ref[..., None, :])
    return np.argmin(np.where(adm_n, d, np.inf), axis=-1)
