"""The stance foot rolling on its ellipsoid without slip (Section 4.1: heel strike, foot flat, push-off).

The foot is the model's foot ellipsoid (``HumanModel.foot_ellipsoid``) in the foot frame {F} (origin at the
toe tip on the sole, x towards the toes, z up from the sole). Pitching it by ``pitch`` (toe down positive)
from flat, it rolls along its footprint's heading: the contact point advances by the arc length of the
ellipse's sagittal section between the flat and the pitched contact, so the sole never slides. In push-off
the foot may also turn about its contact point towards the path's new heading (``pivot_share``).
Metres, radians; {W} z up, the floor at z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._geometry import pose, rot_y, rot_z

__all__ = ["FootRoll", "pivot_share", "PIVOT_GAIN", "PIVOT_END"]

#: Pitch samples over [-90, 90] deg of the table of rolled arc length (0.045 deg apart; the arc length is
#: interpolated linearly between them).
ROLL_TABLE_SAMPLES = 4001

#: Push-off turn of the stance foot towards the path's heading on curves: the share of the heading change
#: made (less than all of it, so the foot on its toe does not roll out of the ankle's eversion limit) and
#: the push-off progress by which it is made.
PIVOT_GAIN = 0.75
PIVOT_END = 1.0


def pivot_share(u) -> np.ndarray:
    """Share (0 .. PIVOT_GAIN) of the push-off turn made at push-off progress u in [0, 1]: C1, complete by
    u = PIVOT_END and three quarters of it by half that, while the heel is still low (so the turn does not
    become an ankle roll on the toe)."""
    v = np.clip(u / PIVOT_END, 0.0, 1.0)
    return PIVOT_GAIN * v * (2.0 - v)


@dataclass(frozen=True, eq=False)
class FootRoll:
    """The foot ellipsoid in {F} and its rolling table; build with :meth:`of_model`.

    Attributes
    ----------
    semi_axes_m : (3,) the ellipsoid's semi-axes along {F}'s axes.
    centre_m : (3,) its centre in {F}.
    ankle_m : (3,) the ankle joint centre in {F}.
    table_pitch_rad, table_arc_m : pitch samples and the contact point's advance along the footprint's heading
        at each (0 at pitch 0; negative for toe-up pitches, the heel rolling back).
    """

    semi_axes_m: np.ndarray
    centre_m: np.ndarray
    ankle_m: np.ndarray
    table_pitch_rad: np.ndarray
    table_arc_m: np.ndarray

    @classmethod
    def of_model(cls, model) -> "FootRoll":
        """The rolling foot of a ``walker.HumanModel``."""
        c_F, a_F = model.foot_ellipsoid
        centre, axes = np.asarray(c_F, float), np.asarray(a_F, float)
        ankle = np.array([-(model.foot_length - model.heel_to_ankle), 0.0, model.ankle_height])
        a, c = axes[0], axes[2]
        p = np.linspace(-np.pi / 2, np.pi / 2, ROLL_TABLE_SAMPLES)
        # radius of curvature of the sagittal ellipse at the contact whose normal is pitched by p
        rho = (a * c) ** 2 / (a * a * np.sin(p) ** 2 + c * c * np.cos(p) ** 2) ** 1.5
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(p))])
        arc = arc - np.interp(0.0, p, arc)
        for a_ in (axes, centre, ankle, p, arc):
            a_.setflags(write=False)
        return cls(semi_axes_m=axes, centre_m=centre, ankle_m=ankle, table_pitch_rad=p, table_arc_m=arc)

    def _advance(self, pitch, heading):
        """Contact-point advance (..., 3) in {W} of a foot rolled by ``pitch`` along ``heading``."""
        roll = np.interp(pitch, self.table_pitch_rad, self.table_arc_m)
        return roll[..., None] * np.stack([np.cos(heading), np.sin(heading), 0 * heading], -1)

    def pose(self, contact_flat, heading, pitch, yaw=None) -> np.ndarray:
        """Foot pose T_F2W (..., 4, 4) rolled without slip by ``pitch`` (toe down > 0) from flat.

        ``contact_flat`` (..., 3) is the floor point under the ellipsoid when flat; ``heading`` the footprint's
        heading (the rolling direction); ``yaw`` (default ``heading``) the foot's own heading, turned about
        the contact point.
        """
        a = self.semi_axes_m
        R = rot_z(heading if yaw is None else yaw) @ rot_y(pitch)
        sp, cp = np.sin(pitch), np.cos(pitch)
        h = np.sqrt((a[0] * sp) ** 2 + (a[2] * cp) ** 2)
        e = np.stack([a[0] ** 2 * sp / h, 0 * sp, -(a[2] ** 2) * cp / h], -1)  # lowest point - centre, in {F}
        contact = contact_flat + self._advance(pitch, heading)
        origin = contact - np.einsum("...ij,...j->...i", R, self.centre_m + e)
        return pose(R, origin)

    def ankle(self, contact_flat, heading, pitch, yaw=None) -> np.ndarray:
        """Ankle (..., 3) in {W} of the foot of :meth:`pose` (same arguments), without building the pose."""
        a = self.semi_axes_m
        sp, cp = np.sin(pitch), np.cos(pitch)
        h = np.sqrt((a[0] * sp) ** 2 + (a[2] * cp) ** 2)
        r = self.ankle_m - self.centre_m
        ex, ez = r[0] - a[0] ** 2 * sp / h, r[2] + a[2] ** 2 * cp / h  # ankle - lowest point, in {F}
        vx, vz = cp * ex + sp * ez, -sp * ex + cp * ez  # rotated by the pitch (about y)
        out = contact_flat + self._advance(pitch, heading)
        yaw = heading if yaw is None else yaw
        return out + np.stack([np.cos(yaw) * vx, np.sin(yaw) * vx, vz], -1)

    def ankle_of(self, T_F2W: np.ndarray) -> np.ndarray:
        """Ankle joint centres (..., 3) in {W} of foot poses T_F2W (..., 4, 4)."""
        return T_F2W[..., :3, 3] + np.einsum("...ij,...j->...i", T_F2W[..., :3, :3], self.ankle_m)

    @staticmethod
    def pitch_of(T_F2W: np.ndarray) -> np.ndarray:
        """Toe-down pitch (radians) of foot poses without roll: x_F = (cos psi cos p, sin psi cos p, -sin p)."""
        return np.arcsin(np.clip(-T_F2W[..., 2, 0], -1.0, 1.0))
