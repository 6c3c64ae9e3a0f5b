"""Closed-form pieces shared by the elbow (arm) and dual-elbow (leg) IK solvers: not API.

Branch assembly, the Z-X-Z-X-Z decomposition of a spherical joint, and the two-link elbow/knee angle, on
contiguous (n,) columns. Radians, metres.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi

#: |cos| of the elbow/knee angle may exceed 1 by this much from rounding at full reach before a pose is
#: declared unreachable (1e-12 in cos is ~1e-13 m of position at human limb lengths).
REACH_TOL = 1e-12
#: A decoupled point closer than this (metres) to the axis it must be rotated about counts as on the axis
#: (the angle is then set by convention; the pose error this causes is below this distance).
AXIS_TOL_M = 1e-12
#: Below this |sin| of the middle angle, the outer two axes of a Z-X-Z-X-Z triple are treated as aligned.
ALIGNED_TOL = 1e-12


def wrap_near(x: np.ndarray) -> np.ndarray:
    """``wrap_angle`` for x in (-3 pi, 3 pi] (sums of two wrapped angles); cheaper than np.mod."""
    return np.where(x > np.pi, x - TWO_PI, np.where(x <= -np.pi, x + TWO_PI, x))


def flip_pi(x: np.ndarray) -> np.ndarray:
    """x + pi wrapped to (-pi, pi], for x in (-pi, pi]."""
    return np.where(x > 0.0, x - np.pi, x + np.pi)


def decompose_zpzpz(m00, m10, m20, m02, m12, m22):
    """Angles (a, b, c) with M = Rz(a) Rx(-pi/2) Rz(b) Rx(-pi/2) Rz(c), the solution with sin b >= 0.

    Takes the first and third columns of M (broadcast arrays). The other solution is the flip
    (a + pi, -b, c + pi). Third column of M = (-cos a sin b, -sin a sin b, -cos b). Where sin b ~ 0 (outer
    axes aligned; only a -+ c is determined) a = 0 by convention. c comes from the residual rotation
    X(a, b)^T M = Rz(c), so the product reproduces M to rounding even when sin b is small.
    """
    n = np.hypot(m02, m12)
    b = np.arctan2(n, -m22)
    big = n > ALIGNED_TOL
    safe = np.where(big, n, 1.0)
    ca = np.where(big, -m02 / safe, 1.0)
    sa = np.where(big, -m12 / safe, 0.0)
    a = np.arctan2(sa, ca)
    cb, sb = -m22, n
    # X = Rz(a) Rx(-pi/2) Rz(b) Rx(-pi/2): col0 = (ca cb, sa cb, -sb), col1 = (sa, -ca, 0).
    n00 = cb * (ca * m00 + sa * m10) - sb * m20
    n10 = sa * m00 - ca * m10
    return a, b, np.arctan2(n10, n00)


def assemble_branches(cols, out: np.ndarray) -> None:
    """Write six joint arrays, each broadcastable to (2, 2, 2, n) = (s, e, w, pose), into out (n, 8, 6).

    Branch index 4 s + 2 e + w. Values of -pi (atan2 of a negative zero) are mapped to pi.
    """
    n = out.shape[0]
    G = np.empty((6, 2, 2, 2, n))
    for k, c in enumerate(cols):
        G[k] = np.where(c <= -np.pi, c + TWO_PI, c)
    out[...] = G.reshape(6, 8, n).transpose(2, 1, 0)


def pose_columns(T: np.ndarray) -> tuple[np.ndarray, ...]:
    """The 12 entries r00 r01 r02 px r10 r11 r12 py r20 r21 r22 pz of poses T (n, 4, 4), each a contiguous (n,)."""
    return tuple(np.ascontiguousarray(T.reshape(T.shape[0], 16)[:, :12].T))


def unit_or_x(x: np.ndarray, y: np.ndarray, norm: np.ndarray, tol: float):
    """(x, y) / norm, or (1, 0) where norm <= tol (the angle convention on a singular axis)."""
    small = norm <= tol
    inv = 1.0 / np.where(small, 1.0, norm)
    return np.where(small, 1.0, x * inv), np.where(small, 0.0, y * inv)


def elbow_angle(dist2: np.ndarray, L1: float, L2: float):
    """(cos, sin >= 0) of the relative angle of two links L1, L2 whose far ends are sqrt(dist2) apart.

    The sine comes from the product form sqrt((d^2 - (L1 - L2)^2) ((L1 + L2)^2 - d^2)) / (2 L1 L2) rather
    than sqrt(1 - cos^2), so it stays accurate when the limb is almost folded (d ~ |L1 - L2|). NaN where the
    distance is outside [|L1 - L2|, L1 + L2] beyond ``REACH_TOL`` in the cosine (never clamped further).
    """
    k = 1.0 / (2.0 * L1 * L2)
    c = (dist2 - L1 * L1 - L2 * L2) * k
    ok = np.abs(c) <= 1.0 + REACH_TOL
    prod = (dist2 - (L1 - L2) ** 2) * ((L1 + L2) ** 2 - dist2)
    c = np.where(ok, np.clip(c, -1.0, 1.0), np.nan)
    s = np.sqrt(np.maximum(prod, 0.0)) * k + 0.0 * c
    return c, s
