"""The body frame {B} and the body and head joints over the gait phase (Sections 3.1, 4.2).

{B} follows the path's centre line and heading, displaced by Boulic's lateral and fore/aft oscillations
(``boulic.pelvis_translation``); the pelvic list is a roll of {B}. The three body joints (Section 3.1) are
waist yaw = pelvic torsion, waist pitch = the trunk's forward tilt, and back yaw = thorax torsion - pelvic
torsion (the thorax counter-rotates). The head cancels the trunk's rotations and looks along the path.
The height of {B} is not Boulic's vertical law but is planned from the stance legs
(``pelvis_height``): a plan is built level (height 0) for that planner, then with the planned height.
Metres and radians; {W} z up, the floor at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._geometry import pose, rot_x, rot_z
from .boulic import pelvis_rotation, pelvis_translation, thorax_torsion
from .progression import Progression

__all__ = ["PelvisPlan", "head_joints"]


@dataclass(frozen=True, eq=False)
class PelvisPlan:
    """Pose of {B} in {W} and the body joints as functions of the global phase phi.

    Attributes
    ----------
    progression : phase <-> arc length <-> time along the path.
    height : phi (...) -> height of {B} above the floor (...), metres; None for a level plan (height 0).
    """

    progression: Progression
    height: Callable[[np.ndarray], np.ndarray] | None = None

    def body(self, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """T_B2W (..., 4, 4), body joints q_body (..., 3) = (waist yaw, waist pitch, back yaw) radians, and
        the path heading psi (...) radians, at phases phi (...)."""
        phi = np.asarray(phi, dtype=np.float64)
        t = np.mod(phi, 1.0)
        prog = self.progression
        rv = prog.rv_at_phi(phi)
        xy, psi = prog.path.pose_at(prog.s_of_phi(phi))
        tr = pelvis_translation(t, rv)
        rot = pelvis_rotation(t, rv)
        fwd = np.stack([np.cos(psi), np.sin(psi)], -1)
        left = np.stack([-np.sin(psi), np.cos(psi)], -1)
        p = np.empty(phi.shape + (3,))
        p[..., :2] = xy + tr[..., 0:1] * fwd + tr[..., 1:2] * left
        p[..., 2] = 0.0 if self.height is None else self.height(phi)
        R = rot_z(psi) @ rot_x(rot[..., 2])
        q_body = np.stack([rot[..., 0], rot[..., 1], thorax_torsion(t, rv) - rot[..., 0]], axis=-1)
        return pose(R, p), q_body, psi


def head_joints(R_back_W: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Head joints (yaw, pitch, roll) (..., 3), radians, with Rz Ry Rx = R_back^T Rz(heading): the head level,
    looking along the path, whatever the trunk's rotation R_back_W (..., 3, 3) in {W}."""
    M = np.swapaxes(R_back_W, -1, -2) @ rot_z(heading)
    yaw = np.arctan2(M[..., 1, 0], M[..., 0, 0])
    pitch = np.arcsin(np.clip(-M[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(M[..., 2, 1], M[..., 2, 2])
    return np.stack([yaw, pitch, roll], axis=-1)
