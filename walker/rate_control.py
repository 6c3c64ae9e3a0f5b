"""Singularity-robust resolved-motion-rate control of the 6R chains (Section 4.2): ``DHChain.track``.

The paper's alternative to closed-form IK at every instant: a kinematic control scheme that stays smooth near
singularities (Emiris & Tourassis, "Singularity-robust decoupled control of dual-elbow manipulators",
J. Intelligent and Robotic Systems, 1993; the paper's ref. [24]). A positional 3x3 block moves the decoupled
point (elbow: the wrist centre H in the base frame, with q1..q3; dual-elbow: the hip centre B seen from the
tool frame, which depends on q4..q6 only), then an orientational 3x3 block solves the remaining three rates
for the tool's angular velocity. Each block is inverted by damped least squares J^T (J J^T + lambda^2 I)^-1
with the variable damping of Nakamura-Hanafusa / Chiaverini: lambda^2 = (1 - (sigma_min / eps)^2)
lambda_max^2 when the smallest singular value sigma_min < eps, else 0 (the exact inverse). The commanded
velocity is the path's feed-forward (finite difference) plus a gain times the pose error (closed-loop IK),
integrated by explicit Euler steps. A chain provides its DH table (``dh``), unchecked forward kinematics of
all frames (``_frames``), its decoupled task point (``_task_point``, ``_task_point_desired``) and the joints
of each block (``position_joints``, ``orientation_joints``). Radians, metres, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .validation import check_bool, check_range, check_shape, check_transform

__all__ = ["ChainTrack", "track"]


@dataclass(frozen=True, eq=False)
class ChainTrack:
    """Result of ``chain.track``: a resolved-motion-rate (CLIK) run along a pose trajectory.

    Attributes
    ----------
    q : (N, 6) joint values, radians, one row per pose of the path (row 0 is ``q0``).
    qdot : (N, 6) commanded joint rates, rad/s (row k moves from q[k] to q[k+1]; the last row is zero).
    damping : (N, 2) damping lambda (position block in m, orientation block) used at each step
        (0 = exact inverse).
    sigma_min : (N, 2) smallest singular value of the positional (m) and orientational 3x3 blocks.
    position_error_m : (N,) distance between the tracked and the desired tool-frame origin, metres.
    orientation_error_rad : (N,) rotation angle between the tracked and the desired tool frame, radians.
    dt : time step, seconds.
    """

    q: np.ndarray
    qdot: np.ndarray
    damping: np.ndarray
    sigma_min: np.ndarray
    position_error_m: np.ndarray
    orientation_error_rad: np.ndarray
    dt: float


def track(chain, T_path, q0, *, dt: float = 0.01, gain: float = 20.0,
          sigma_eps: tuple[float, float] = (0.04, 0.10),
          damping_max: tuple[float, float] = (0.04, 0.10), damped: bool = True) -> ChainTrack:
    """``chain.track(T_path, q0, ...)``: the parameters, result and errors are documented there."""
    T_path, q, dt, gain, eps, lmax = _checked(T_path, q0, dt, gain, sigma_eps, damping_max)
    damped = check_bool(damped, "damped")
    N = T_path.shape[0]
    pj, oj = list(chain.position_joints), list(chain.orientation_joints)
    x_d = chain._task_point_desired(T_path)                       # (N, 3)
    R_d = T_path[:, :3, :3]
    v_ff = np.zeros((N, 3))
    w_ff = np.zeros((N, 3))
    v_ff[:-1] = np.diff(x_d, axis=0) / dt
    w_ff[:-1] = rotation_vector(R_d[1:] @ np.swapaxes(R_d[:-1], -1, -2)) / dt

    qs = np.empty((N, 6))
    qdot = np.zeros((N, 6))
    lam = np.zeros((N, 2))
    smin = np.zeros((N, 2))
    e_p = np.empty(N)
    e_o = np.empty(N)
    for k in range(N):  # a rate controller is sequential in time
        qs[k] = q
        F = chain._frames(q)
        T = F[6]
        x, Jp = chain._task_point(F)
        rot_err = rotation_vector(R_d[k] @ T[:3, :3].T)
        e_p[k] = np.linalg.norm(T_path[k, :3, 3] - T[:3, 3])
        e_o[k] = np.linalg.norm(rot_err)
        Z = F[:6, :3, 2].T                                       # joint axes z0..z5 as columns
        smin[k, 0] = np.linalg.svd(Jp, compute_uv=False)[-1]
        smin[k, 1] = np.linalg.svd(Z[:, oj], compute_uv=False)[-1]
        if k == N - 1:
            break
        v = v_ff[k] + gain * (x_d[k] - x)
        qd_p, lam[k, 0], _ = _dls(Jp, v, eps[0], lmax[0], damped)
        w = w_ff[k] + gain * rot_err - Z[:, pj] @ qd_p
        qd_o, lam[k, 1], _ = _dls(Z[:, oj], w, eps[1], lmax[1], damped)
        qdot[k, pj] = qd_p
        qdot[k, oj] = qd_o
        q = q + dt * qdot[k]
    return ChainTrack(q=qs, qdot=qdot, damping=lam, sigma_min=smin, position_error_m=e_p,
                      orientation_error_rad=e_o, dt=dt)


def _checked(T_path, q0, dt, gain, sigma_eps, damping_max):
    """The validated arguments of :func:`track`."""
    T_path = check_transform(T_path, "T_path")
    if T_path.ndim != 3 or T_path.shape[0] < 2:
        raise ValueError(f"T_path must have shape (N, 4, 4) with N >= 2, got {T_path.shape}")
    q = check_shape(q0, (6,), "q0").copy()
    if q.shape != (6,):
        raise ValueError(f"q0 must have shape (6,), got {q.shape}")
    dt = check_range(dt, 0.0, np.inf, "dt", unit="s", lo_open=True, hi_open=True)
    gain = check_range(gain, 0.0, 1.0 / dt, "gain", unit="1/s (gain * dt <= 1)")
    eps = [check_range(e, 0.0, np.inf, "sigma_eps", lo_open=True, hi_open=True)
           for e in _pair(sigma_eps, "sigma_eps")]
    lmax = [check_range(e, 0.0, np.inf, "damping_max", hi_open=True) for e in _pair(damping_max, "damping_max")]
    return T_path, q, dt, gain, eps, lmax


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) (axis times angle, radians) of rotation matrices R (..., 3, 3).

    Accurate for angles well below pi (used for small tracking errors and per-step rotations).
    """
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                        R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    ang = np.arctan2(s, c)
    scale = np.where(s > 1e-12, ang / np.where(s > 1e-12, s, 1.0), 1.0)
    return v * scale[..., None]


def _pair(x, name: str):
    try:
        a, b = x
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (position, orientation), got {x!r}") from exc
    return a, b


def _dls(J: np.ndarray, v: np.ndarray, eps: float, lam_max: float, damped: bool):
    """Damped least-squares solution of J x = v with variable damping; returns (x, lambda, sigma_min)."""
    U, S, Vt = np.linalg.svd(J)
    smin = S[-1]
    lam2 = (1.0 - (smin / eps) ** 2) * lam_max ** 2 if (damped and smin < eps) else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        x = Vt.T @ ((S / (S * S + lam2)) * (U.T @ v))
    return x, np.sqrt(lam2), smin
