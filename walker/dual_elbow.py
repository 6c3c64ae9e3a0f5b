"""The dual-elbow 6R manipulator (the legs): DH table (Table 2), closed-form IK, singularities, rate control.

Frames (paper Section 2.2, Definition 2.2.1): joint i rotates about z_{i-1}; B, the base origin, is the centre
of the spherical hip (z0, z1, z2 co-intersect there); z3 (knee) is parallel to z4; H, the ankle, is the common
origin of frames 4 and 5 where z4 and z5 intersect; the tool (foot-tip) frame 6 is L3 along z5 from H.
Lengths metres, angles radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_shape
from .dh import AXIS_TOL_M, DHChain, assemble_branches, decompose_zpzpz, elbow_angle, flip_pi, wrap_near

__all__ = ["DualElbowChain", "dual_elbow"]

_HALF_PI = 0.5 * np.pi


@dataclass(frozen=True, eq=False)
class DualElbowChain(DHChain):
    """A dual-elbow manipulator (paper Table 2). Build with ``walker.dual_elbow(L1, L2, L3, limits=None)``.

    IK branch index b = 4 s + 2 e + w:

    * s (theta2 sign, "left/right"): s = 0 has sin q2 >= 0; s = 1 is (q1 + pi, -q2, q3 + pi).
    * e (knee): e = 0 has q4 >= 0, e = 1 has q4 <= 0.
    * w (ankle flip, theta6): w = 0 has cos q6 >= 0, w = 1 is q6 + pi.

    Singular conventions: B on the z5 axis gives q6 = 0 (w = 0) / pi (w = 1); the hip axes z0, z2 aligned
    (sin q2 = 0) gives q1 = 0 for s = 0 (pi for s = 1).
    """

    mirror_offsets = np.array([np.pi, 0.0, np.pi, 0.0, np.pi, np.pi])
    singularity_names = ("sin q4 (leg stretched/folded)",
                         "L2 cos q5 + L1 cos(q4+q5) (B on z5)",
                         "sin q2 (hip axes z0, z2 aligned)")
    table_name = "dual-elbow manipulator, paper Table 2"

    def _dh_rows(self) -> np.ndarray:
        # Transcribed from Table 2 (Section 2.2): theta offset, r, d, alpha.
        return np.array([
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, 0.0, self.L1, 0.0],
            [0.0, 0.0, self.L2, 0.0],
            [0.0, 0.0, 0.0, -_HALF_PI],
            [0.0, self.L3, 0.0, 0.0],
        ])

    def ik(self, T) -> np.ndarray:
        """All eight closed-form IK branches of a tool pose, ignoring joint limits (Section 2.2).

        Seen from the end-effector, the hip centre B (b = -R^T p in frame 6) depends on q4..q6 only:
        Rz(q6) (b + L3 z) = (u, 0, v) with (u, v) = Rz(-q5) (-L1 cos q4 - L2, L1 sin q4). Then q1..q3 solve
        R R36(q4..q6)^T = Rz(q1) Rx(-pi/2) Rz(q2) Rx(-pi/2) Rz(q3) (the spherical hip).

        Parameters
        ----------
        T : array-like, shape (..., 4, 4): pose of the tool frame 6 in the base frame 0 (metres).

        Returns
        -------
        q : (..., 8, 6) radians wrapped to (-pi, pi]; branch order 4 s + 2 e + w (see the class docstring).
            All NaN where the hip centre is out of reach of the ankle (never clamped).

        Raises
        ------
        ValueError naming ``T`` for a wrong shape, NaN/inf or a non-rigid transform.
        """
        return super().ik(T)

    def _ik_kernel(self, T: np.ndarray, out: np.ndarray) -> None:
        """``ik`` on validated (n, 4, 4) poses, written into out (n, 8, 6)."""
        L1, L2, L3 = self.L1, self.L2, self.L3
        R = T[..., :3, :3]
        b = -np.einsum("...ji,...j->...i", R, T[..., :3, 3])           # hip centre B in frame 6
        bx, by, v = b[..., 0], b[..., 1], b[..., 2] + L3
        nxy = np.hypot(bx, by)
        c4, s4 = elbow_angle(nxy * nxy + v * v, L1, L2)
        nan0 = 0.0 * c4                                              # NaN where out of reach, else 0
        sg = np.where(bx >= 0.0, 1.0, -1.0)
        q6a = np.where(nxy > AXIS_TOL_M, np.arctan2(-sg * by, sg * bx), 0.0) + nan0   # cos q6 >= 0
        c6, s6 = np.cos(q6a), np.sin(q6a)
        sign = np.array([1.0, -1.0])                                 # e = 0, 1 and w = 0, 1
        u = sign * (sg * nxy)[..., None]                             # (..., w): x5 coordinate of B
        q4a = np.arctan2(s4, c4)
        q4 = np.stack([q4a, wrap_near(-q4a)], axis=-1)               # (..., e)
        q6 = np.stack([q6a, flip_pi(q6a)], axis=-1)                  # (..., w)
        gam = np.arctan2(sign * (L1 * s4)[..., None], (-L1 * c4 - L2)[..., None])      # (..., e)
        q5 = wrap_near(gam[..., :, None] - np.arctan2(v[..., None], u)[..., None, :])  # (..., e, w)
        psi = q4[..., :, None] + q5
        cp, sp = np.cos(psi), np.sin(psi)
        # M = R R36^T with R36 = Rz(q4 + q5) Rx(-pi/2) Rz(q6); its first and third columns are
        # M[:, 0] = cp g - sp R[:, 2] and M[:, 2] = k, with g = c6 R[:, 0] - s6 R[:, 1] and
        # k = -s6 R[:, 0] - c6 R[:, 1]; g and k change sign with the flip w.
        Rc0, Rc1, Rc2 = R[..., :, 0], R[..., :, 1], R[..., :, 2]
        g = c6[..., None] * Rc0 - s6[..., None] * Rc1
        k = -s6[..., None] * Rc0 - c6[..., None] * Rc1
        sw = sign                                                    # (w,)
        m00 = cp * (sw * g[..., 0, None, None]) - sp * Rc2[..., 0, None, None]
        m10 = cp * (sw * g[..., 1, None, None]) - sp * Rc2[..., 1, None, None]
        m20 = cp * (sw * g[..., 2, None, None]) - sp * Rc2[..., 2, None, None]
        m02 = sw * k[..., 0, None, None]
        m12 = sw * k[..., 1, None, None]
        m22 = sw * k[..., 2, None, None]
        q1, q2, q3 = decompose_zpzpz(m00, m10, m20, m02, m12, m22)   # (..., e, w), sin q2 >= 0
        q1 = q1 + nan0[..., None, None]
        assemble_branches((
            np.stack([q1, flip_pi(q1)], axis=-3),
            np.stack([q2, wrap_near(-q2)], axis=-3),
            np.stack([q3, flip_pi(q3)], axis=-3),
            q4[..., None, :, None], q5[..., None, :, :], q6[..., None, None, :],
        ), out)

    position_joints = (3, 4, 5)
    orientation_joints = (0, 1, 2)

    def _task_point(self, F):
        # hip centre B (the base origin) in the tool frame, b = -R^T p, and its Jacobian on q4..q6:
        # moving joint i at unit rate moves b by R^T (z_{i-1} x o_{i-1}) (B is the base origin).
        R = F[6, :3, :3]
        b = -R.T @ F[6, :3, 3]
        J = R.T @ np.cross(F[3:6, :3, 2], F[3:6, :3, 3]).T
        return b, J

    def _task_point_desired(self, T):
        return -np.einsum("...ji,...j->...i", T[..., :3, :3], T[..., :3, 3])

    def singularity_measures(self, q) -> np.ndarray:
        """(..., 3) measures that vanish on the three singularities of Section 2.2.

        [sin q4, L2 cos q5 + L1 cos(q4 + q5), sin q2]: leg stretched or folded; hip centre B on the z5 axis
        (minus the x5 coordinate of B; the paper's cos q5 + cos(q4 + q5) times L for L1 = L2 = L); hip axes
        z0 and z2 aligned.
        """
        q = check_shape(q, (6,), "q")
        return np.stack([np.sin(q[..., 3]),
                         self.L2 * np.cos(q[..., 4]) + self.L1 * np.cos(q[..., 3] + q[..., 4]),
                         np.sin(q[..., 1])], axis=-1)


def dual_elbow(L1: float, L2: float, L3: float, limits=None) -> DualElbowChain:
    """A dual-elbow manipulator (leg model, Table 2) with thigh L1, shank L2 and foot L3 (metres).

    ``limits``: (6, 2) joint windows [lower, upper] in radians, or None for none ([-pi, pi] each).
    L1 == L2 with no limits is the ideal geometry of Section 2.2.

    Raises
    ------
    ValueError naming ``L1``, ``L2``, ``L3`` (must be finite and > 0 m) or ``limits``.
    """
    return DualElbowChain(L1, L2, L3, limits=limits)


if __name__ == "__main__":
    print(dual_elbow(0.43, 0.42, 0.12))
