"""The dual-elbow 6R manipulator (the legs): DH table (Table 2), closed-form IK, singularities, rate control.

Frames (paper Section 2.2, Definition 2.2.1): joint i rotates about z_{i-1}; B, the base origin, is the centre
of the spherical hip (z0, z1, z2 co-intersect there); z3 (knee) is parallel to z4; H, the ankle, is the common
origin of frames 4 and 5 where z4 and z5 intersect; the tool (foot-tip) frame 6 is L3 along z5 from H.
Lengths metres, angles radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._closed_form import (AXIS_TOL_M, assemble_branches, decompose_zpzpz, elbow_angle, flip_pi, pose_columns,
                           unit_or_x, wrap_near)
from .dh import DHChain
from .validation import check_shape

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
    branch_bits = "s: sin q2 >= 0 for s = 0, e: q4 >= 0 for e = 0, w: cos q6 >= 0 for w = 0"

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
        """``ik`` on validated (n, 4, 4) poses, written into out (n, 8, 6).

        Works on contiguous (n,) columns with the branch axes leading, (e, w, n), and forms the cosines
        and sines of sums of angles algebraically, so the only transcendental calls are the output atan2s.
        """
        L1, L2, L3 = self.L1, self.L2, self.L3
        r00, r01, r02, px, r10, r11, r12, py, r20, r21, r22, pz = pose_columns(T)
        bx = -(r00 * px + r10 * py + r20 * pz)                       # hip centre B in frame 6: -R^T p
        by = -(r01 * px + r11 * py + r21 * pz)
        v = L3 - (r02 * px + r12 * py + r22 * pz)                    # ... in frame 5 axes: z + L3
        nxy = np.sqrt(bx * bx + by * by)
        d2 = nxy * nxy + v * v
        c4, s4 = elbow_angle(d2, L1, L2)
        nan0 = 0.0 * c4                                              # NaN where out of reach, else 0
        sg = np.where(bx >= 0.0, 1.0, -1.0)
        c6, s6 = unit_or_x(sg * bx, -sg * by, nxy, AXIS_TOL_M)       # cos q6 >= 0; B on z5: q6 = 0
        q6a = np.arctan2(s6, c6) + nan0
        q4a = np.arctan2(s4, c4)
        r = np.sqrt(d2)
        sgn = np.array([1.0, -1.0])[:, None, None]                   # leading branch axis: +-1
        # Rz(q6) (b + L3 z) = (u, 0, v) with u = +-sg nxy (w); (u, v) = Rz(-q5) (X, Y) where
        # (X, Y) = (-L1 c4 - L2, L1 s4) is B in frame 4: q5 = gamma_e - delta_w, gamma = atan2(Y, X),
        # delta = atan2(v, u); then q4 + q5 by the angle-sum formulas.
        X, Y = -L1 * c4 - L2, L1 * s4                                # |(X, Y)| = r, up to rounding
        cg, sg_ = unit_or_x(X, Y, np.sqrt(X * X + Y * Y), AXIS_TOL_M)
        cd, sd = unit_or_x(sg * nxy, v, r, AXIS_TOL_M)
        sg_e = sgn * sg_                                             # (e, 1, n)
        s4_e = sgn * s4
        cd_w = np.swapaxes(sgn, 0, 1) * cd                           # (1, w, n)
        cq5 = cg * cd_w + sg_e * sd                                  # (e, w, n)
        sq5 = sg_e * cd_w - cg * sd
        cp = c4 * cq5 - s4_e * sq5                                   # cos(q4 + q5)
        sp = s4_e * cq5 + c4 * sq5
        # M = R R36^T, R36 = Rz(q4 + q5) Rx(-pi/2) Rz(q6): first column cp g - sp R[:, 2], third column k,
        # with g = c6 R[:, 0] - s6 R[:, 1], k = -s6 R[:, 0] - c6 R[:, 1] (both change sign with w).
        sw = np.swapaxes(sgn, 0, 1)
        g0, g1, g2 = (sw * (c6 * r00 - s6 * r01), sw * (c6 * r10 - s6 * r11), sw * (c6 * r20 - s6 * r21))
        k0, k1, k2 = (sw * (-s6 * r00 - c6 * r01), sw * (-s6 * r10 - c6 * r11), sw * (-s6 * r20 - c6 * r21))
        q1, q2, q3 = decompose_zpzpz(cp * g0 - sp * r02, cp * g1 - sp * r12, cp * g2 - sp * r22,
                                     k0, k1, k2)                     # (e, w, n), sin q2 >= 0
        q1, q2 = q1 + nan0, q2 + nan0
        assemble_branches((
            np.stack([q1, flip_pi(q1)]), np.stack([q2, wrap_near(-q2)]), np.stack([q3, flip_pi(q3)]),
            np.stack([q4a, wrap_near(-q4a)])[None, :, None, :],
            np.arctan2(sq5, cq5)[None],
            np.stack([q6a, flip_pi(q6a)])[None, None, :, :],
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
    print(dual_elbow(0.42, 0.42, 0.12))
    print()
    # realistic right leg: the limits Section 3.2 gives (q2 in [-130, -70] deg, q4 in [-140, 0] deg),
    # the other joints unrestricted here (the body model sets them all)
    lim = np.radians([[-180, 180], [-130, -70], [-180, 180], [-140, 0], [-180, 180], [-180, 180]])
    print(dual_elbow(0.43, 0.42, 0.12, limits=lim))
