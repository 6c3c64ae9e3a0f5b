"""The dual-elbow 6R manipulator (the legs): DH table (Table 2), closed-form IK, singularities, rate control.

Frames (paper Section 2.2, Definition 2.2.1): joint i rotates about z_{i-1}; B, the base origin, is the centre
of the spherical hip (z0, z1, z2 co-intersect there); z3 (knee) is parallel to z4; H, the ankle, is the common
origin of frames 4 and 5 where z4 and z5 intersect; the tool (foot-tip) frame 6 is L3 along z5 from H.
Lengths metres, angles radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_shape, check_transform
from .dh import DHChain, decompose_zpzpz, elbow_angle, rot_zpz, wrap_angle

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
        T = check_transform(T, "T")
        L1, L2, L3 = self.L1, self.L2, self.L3
        R = T[..., :3, :3]
        p = T[..., :3, 3]
        b = -np.einsum("...ji,...j->...i", R, p)
        bx, by, v = b[..., 0], b[..., 1], b[..., 2] + L3
        nxy = np.hypot(bx, by)
        sg = np.where(bx >= 0.0, 1.0, -1.0)
        q6a = np.arctan2(-sg * by, sg * bx)
        q6 = np.stack([q6a, q6a + np.pi], axis=-1)                   # (..., w)
        u = np.stack([sg * nxy, -sg * nxy], axis=-1)
        c4, s4 = elbow_angle(nxy * nxy + v * v, L1, L2)
        s4e = np.stack([s4, -s4], axis=-1)                           # (..., e)
        q4 = np.arctan2(s4e, c4[..., None])
        X = -L1 * c4 - L2
        q5 = (np.arctan2(L1 * s4e, X[..., None])[..., :, None]
              - np.arctan2(v[..., None], u)[..., None, :])            # (..., e, w)
        R36 = rot_zpz(q4[..., :, None] + q5, q6[..., None, :])         # (..., e, w, 3, 3)
        M = R[..., None, None, :, :] @ np.swapaxes(R36, -1, -2)
        q1, q2, q3 = decompose_zpzpz(M)                              # (..., e, w, s)
        shp = q1.shape
        out = np.stack([q1, q2, q3,
                        np.broadcast_to(q4[..., :, None, None], shp),
                        np.broadcast_to(q5[..., None], shp),
                        np.broadcast_to(q6[..., None, :, None], shp)], axis=-1)
        out = np.moveaxis(out, -2, -4)                               # (..., s, e, w, 6)
        return wrap_angle(out.reshape(out.shape[:-4] + (8, 6)))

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
