"""The elbow 6R manipulator (the arms): DH table (Table 1), closed-form IK, singularities, rate control.

Frames (paper Section 2.1, Definition 2.1.1): joint i rotates about z_{i-1}; B = base origin; z1 and z2 are
parallel (shoulder, elbow); H, the wrist centre, is the common origin of frames 3, 4, 5 where z3, z4, z5
co-intersect; the tool (hand) frame 6 is L3 along z5 from H. Lengths metres, angles radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._closed_form import (AXIS_TOL_M, assemble_branches, decompose_zpzpz, elbow_angle, flip_pi, pose_columns,
                           unit_or_x, wrap_near)
from .dh import DHChain
from .validation import check_shape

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
    branch_bits = "s: H side (L1 c2 + L2 c23 >= 0 for s = 0), e: q3 >= 0 for e = 0, w: sin q5 >= 0 for w = 0"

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
        """``ik`` on validated (n, 4, 4) poses, written into out (n, 8, 6).

        Works on contiguous (n,) columns with the branch axes leading, (s, e, n), and forms the cosines
        and sines of sums of angles algebraically, so the only transcendental calls are the output atan2s.
        """
        L1, L2, L3 = self.L1, self.L2, self.L3
        r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = pose_columns(T)
        hx, hy, hz = px - L3 * r02, py - L3 * r12, pz - L3 * r22      # wrist centre H, base frame
        rxy = np.sqrt(hx * hx + hy * hy)
        d2 = rxy * rxy + hz * hz
        c3, s3 = elbow_angle(d2, L1, L2)
        nan0 = 0.0 * c3                                              # NaN where out of reach, else 0
        c1, s1 = unit_or_x(hx, hy, rxy, AXIS_TOL_M)                  # H on z0: q1 = 0 by convention
        q1a = np.arctan2(s1, c1) + nan0
        q3a = np.arctan2(s3, c3)
        r = np.sqrt(d2)
        # alpha_s = atan2(-hz, +-rxy) (direction of H in the arm plane), beta_e = atan2(+-L2 s3, L1 + L2 c3)
        # (elbow offset); q2 = alpha - beta and q2 + q3 via the angle-sum formulas.
        ca, sa = unit_or_x(rxy, -hz, r, AXIS_TOL_M)
        xb, yb = L1 + L2 * c3, L2 * s3                                # |(xb, yb)| = r, up to rounding
        cb, sb = unit_or_x(xb, yb, np.sqrt(xb * xb + yb * yb), AXIS_TOL_M)
        sgn = np.array([1.0, -1.0])[:, None, None]                   # leading branch axis: +-1
        ca_s = sgn * ca                                              # (s, 1, n)
        sb_e = np.swapaxes(sgn, 0, 1) * sb                           # (1, e, n)
        s3_e = np.swapaxes(sgn, 0, 1) * s3
        cq2 = ca_s * cb + sa * sb_e                                  # (s, e, n)
        sq2 = sa * cb - ca_s * sb_e
        cp = cq2 * c3 - sq2 * s3_e                                   # cos(q2 + q3)
        sp = sq2 * c3 + cq2 * s3_e
        # M = R03^T R, R03 = Rz(q1) Rx(-pi/2) Rz(q2 + q3): with u = c1 R0 + s1 R1, w = c1 R1 - s1 R0 (rows
        # R_i of R; both change sign with s) its first column is (cp u0 - sp r20, -sp u0 - cp r20, w0) and
        # its third (cp u2 - sp r22, -sp u2 - cp r22, w2).
        u0 = sgn * (c1 * r00 + s1 * r10)
        u2 = sgn * (c1 * r02 + s1 * r12)
        w0 = sgn * (c1 * r10 - s1 * r00)
        w2 = sgn * (c1 * r12 - s1 * r02)
        q4, q5, q6 = decompose_zpzpz(cp * u0 - sp * r20, -sp * u0 - cp * r20, w0,
                                     cp * u2 - sp * r22, -sp * u2 - cp * r22, w2)   # (s, e, n), sin q5 >= 0
        q4 = q4 + nan0
        assemble_branches((
            np.stack([q1a, flip_pi(q1a)])[:, None, None, :],
            np.arctan2(sq2, cq2)[:, :, None, :],
            np.stack([q3a, wrap_near(-q3a)])[None, :, None, :],
            np.stack([q4, flip_pi(q4)], axis=2),
            np.stack([q5, wrap_near(-q5)], axis=2),
            np.stack([q6, flip_pi(q6)], axis=2),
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
    print(elbow(0.30, 0.30, 0.08))
    print()
    # realistic right arm: anthropometric lengths, the limits Section 3.3 gives (q3 in [0, 150] deg,
    # q5 in [20, 150] deg), the other joints unrestricted here (the body model sets them all)
    lim = np.radians([[-180, 180], [-180, 180], [0, 150], [-180, 180], [20, 150], [-180, 180]])
    print(elbow(0.186, 0.146, 0.10, limits=lim))
