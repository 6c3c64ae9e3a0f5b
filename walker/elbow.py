"""The elbow 6R manipulator (the arms): DH table (Table 1), closed-form IK, singularities, rate control.

Frames (paper Section 2.1, Definition 2.1.1): joint i rotates about z_{i-1}; B = base origin; z1 and z2 are
parallel (shoulder, elbow); H, the wrist centre, is the common origin of frames 3, 4, 5 where z3, z4, z5
co-intersect; the tool (hand) frame 6 is L3 along z5 from H. Lengths metres, angles radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_shape
from .dh import AXIS_TOL_M, DHChain, assemble_branches, decompose_zpzpz, elbow_angle, flip_pi, wrap_near

__all__ = ["ElbowChain", "elbow"]

_HALF_PI = 0.5 * np.pi


@dataclass(frozen=True, eq=False)
class ElbowChain(DHChain):
    """An elbow manipulator (paper Table 1). Build with ``walker.elbow(L1, L2, L3, limits=None)``.

    IK branch index b = 4 s + 2 e + w:

    * s (theta1, "left/right arm"): s = 0 puts the wrist centre H on the +x1 side,
      L1 cos q2 + L2 cos(q2 + q3) >= 0, with q1 = atan2(Hy, Hx); s = 1 is q1 + pi.
    * e (elbow up/down): e = 0 has q3 >= 0, e = 1 has q3 <= 0.
    * w (wrist flip): w = 0 has sin q5 >= 0; w = 1 is (q4 + pi, -q5, q6 + pi).

    Singular conventions: H on the z0 axis gives q1 = 0 (s = 0) / pi (s = 1); the wrist aligned
    (sin q5 = 0) gives q4 = 0 for w = 0 (pi for w = 1).
    """

    mirror_offsets = np.array([np.pi, np.pi, 0.0, np.pi, 0.0, np.pi])
    singularity_names = ("sin q3 (arm stretched/folded)",
                         "L1 cos q2 + L2 cos(q2+q3) (H on z0)",
                         "sin q5 (wrist axes z3, z5 aligned)")
    table_name = "elbow manipulator, paper Table 1"

    def _dh_rows(self) -> np.ndarray:
        # Transcribed from Table 1 (Section 2.1): theta offset, r, d, alpha.
        return np.array([
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, 0.0, self.L1, 0.0],
            [0.0, 0.0, self.L2, 0.0],
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, self.L3, 0.0, 0.0],
        ])

    def ik(self, T) -> np.ndarray:
        """All eight closed-form IK branches of a tool pose, ignoring joint limits (Section 2.1).

        The wrist centre H = p - L3 z6 fixes q1..q3 (the arm); q4..q6 then solve
        R03(q1..q3)^T R = Rz(q4) Rx(-pi/2) Rz(q5) Rx(-pi/2) Rz(q6) (the wrist).

        Parameters
        ----------
        T : array-like, shape (..., 4, 4): pose of the tool frame 6 in the base frame 0 (metres).

        Returns
        -------
        q : (..., 8, 6) radians wrapped to (-pi, pi]; branch order 4 s + 2 e + w (see the class docstring).
            All NaN where the wrist centre is out of reach (never clamped).

        Raises
        ------
        ValueError naming ``T`` for a wrong shape, NaN/inf or a non-rigid transform.
        """
        return super().ik(T)

    def _ik_kernel(self, T: np.ndarray, out: np.ndarray) -> None:
        """``ik`` on validated (n, 4, 4) poses, written into out (n, 8, 6)."""
        L1, L2, L3 = self.L1, self.L2, self.L3
        R = T[..., :3, :3]
        H = T[..., :3, 3] - L3 * R[..., :, 2]                       # wrist centre, base frame
        hx, hy, hz = H[..., 0], H[..., 1], H[..., 2]
        rxy = np.hypot(hx, hy)
        c3, s3 = elbow_angle(rxy * rxy + hz * hz, L1, L2)
        nan0 = 0.0 * c3                                              # NaN where out of reach, else 0
        q1a = np.where(rxy > AXIS_TOL_M, np.arctan2(hy, hx), 0.0) + nan0   # H on z0: q1 = 0
        c1, s1 = np.cos(q1a), np.sin(q1a)
        q3a = np.arctan2(s3, c3)
        beta = np.arctan2(L2 * s3, L1 + L2 * c3)
        sign = np.array([1.0, -1.0])                                 # s = 0, 1 (H . x1 = +-rxy) and e = 0, 1
        alpha = np.arctan2(-hz[..., None], sign * rxy[..., None])    # (..., s)
        q1 = np.stack([q1a, flip_pi(q1a)], axis=-1)                  # (..., s)
        q3 = np.stack([q3a, wrap_near(-q3a)], axis=-1)               # (..., e)
        q2 = wrap_near(alpha[..., :, None] - sign * beta[..., None, None])   # (..., s, e)
        phi = q2 + q3[..., None, :]
        cp, sp = np.cos(phi), np.sin(phi)
        # M = R03^T R with R03 = Rz(q1) Rx(-pi/2) Rz(q2 + q3); rows of M: x3.R, y3.R, z3.R where
        # x3 = cp x1 - sp(-z0)... written with u = c1 R0 + s1 R1, w = -s1 R0 + c1 R1 (R_i = row i of R).
        R0, R1, R2 = R[..., 0, :], R[..., 1, :], R[..., 2, :]
        u = c1[..., None] * R0 + s1[..., None] * R1
        w = c1[..., None] * R1 - s1[..., None] * R0
        su = sign[:, None]                                           # (s, 1): u, w change sign with s
        m02 = cp * (su * u[..., 2, None, None]) - sp * R2[..., 2, None, None]
        m12 = -sp * (su * u[..., 2, None, None]) - cp * R2[..., 2, None, None]
        m22 = su * w[..., 2, None, None]
        m00 = cp * (su * u[..., 0, None, None]) - sp * R2[..., 0, None, None]
        m10 = -sp * (su * u[..., 0, None, None]) - cp * R2[..., 0, None, None]
        m20 = su * w[..., 0, None, None]
        q4, q5, q6 = decompose_zpzpz(m00, m10, m20, m02, m12, m22)   # (..., s, e), sin q5 >= 0
        q4 = q4 + nan0[..., None, None]
        assemble_branches((
            q1[..., :, None, None], q2[..., None], q3[..., None, :, None],
            np.stack([q4, flip_pi(q4)], axis=-1),
            np.stack([q5, wrap_near(-q5)], axis=-1),
            np.stack([q6, flip_pi(q6)], axis=-1),
        ), out)

    position_joints = (0, 1, 2)
    orientation_joints = (3, 4, 5)

    def _task_point(self, F):
        # wrist centre H (origin of frame 3) and its Jacobian on q1..q3: z_{i-1} x (H - o_{i-1})
        H = F[3, :3, 3]
        J = np.cross(F[:3, :3, 2], H - F[:3, :3, 3]).T
        return H, J

    def _task_point_desired(self, T):
        return T[..., :3, 3] - self.L3 * T[..., :3, 2]

    def singularity_measures(self, q) -> np.ndarray:
        """(..., 3) measures that vanish on the three singularities of Section 2.1.

        [sin q3, L1 cos q2 + L2 cos(q2 + q3), sin q5]: arm stretched or folded; wrist centre H on the z0
        axis (the paper's cos q2 + cos(q2 + q3) times L for L1 = L2 = L; it is the x1 coordinate of H,
        whose distance from z0 it equals up to sign); wrist axes z3 and z5 aligned.
        """
        q = check_shape(q, (6,), "q")
        return np.stack([np.sin(q[..., 2]),
                         self.L1 * np.cos(q[..., 1]) + self.L2 * np.cos(q[..., 1] + q[..., 2]),
                         np.sin(q[..., 4])], axis=-1)


def elbow(L1: float, L2: float, L3: float, limits=None) -> ElbowChain:
    """An elbow manipulator (arm model, Table 1) with upper arm L1, forearm L2 and hand L3 (metres).

    ``limits``: (6, 2) joint windows [lower, upper] in radians, or None for none ([-pi, pi] each).
    L1 == L2 with no limits is the ideal geometry of Section 2.1.

    Raises
    ------
    ValueError naming ``L1``, ``L2``, ``L3`` (must be finite and > 0 m) or ``limits``.
    """
    return ElbowChain(L1, L2, L3, limits=limits)


if __name__ == "__main__":
    print(elbow(0.186, 0.146, 0.10))
