"""The swing foot (Section 4.1, phase 3): from toe off of stance k to the heel strike of stance k + 1.

In the body's heading frame the ankle follows the planar forward kinematics of Boulic's hip and knee
flexion curves from the hip, each corrected by an end blend (``_curves.end_blend``) so that angles and rates
match the stance poses at toe off (u = 0) and heel strike (u = 1); the lateral offset is such a blend of the
two ends. The foot pitch gives Boulic's ankle flexion relative to that shank, with the same kind of end
correction; the heading blends between the footprints; the ankle is raised where the foot would come closer
to the floor than its clearance. u = (t - toe off) / (1 - toe off) is the swing's progress; metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._curves import end_blend, smooth_max, smoothstep
from .._geometry import lowest_point_z, pose, rot_y, rot_z
from ..dh import wrap_angle
from .boulic import sagittal_angles
from .footprints import PHASE_OFFSET
from .stance import Stance

__all__ = ["Swing", "SWING_CLEARANCE_PER_M"]

#: Least height of the swing foot's lowest point at mid-swing per metre of stature (a sine bump along the
#: swing): ~1.5 cm minimum toe clearance at 1.75 m (adult minimum toe clearance 1-2 cm; Winter 1992,
#: "Foot trajectory in human gait", Physiotherapy Canada 44:145).
SWING_CLEARANCE_PER_M = 0.015 / 1.75

#: Order n of the end-blending functions (1 - u)^n (1 + n u): how fast an end correction fades along the
#: swing (n = 6: to 33 % at u = 0.3).
BLEND_ORDER = 6

#: Width (metres) of the smooth maximum that raises the swing foot above its clearance.
CLEARANCE_SMOOTH_M = 0.01

#: The clearance lift fades in and out as 1 - (1 - sin^2(pi u))^n with this n: zero slope at both ends, so
#: the foot lands and leaves without a vertical speed, and full lift away from them.
CLEARANCE_FADE_ORDER = 8

#: Step (normalised cycle time) of the one-sided differences that give the stance poses' rates at toe off and
#: heel strike.
END_RATE_STEP = 1e-5


@dataclass(frozen=True, eq=False)
class Swing:
    """The swing foot of ``stance.side``, joining that foot's stance poses."""

    stance: Stance

    def _local(self, k, t, T_F2W):
        """Ankle relative to the hip in the body heading frame (..., 3) = (forward, left, up), metres, and the
        planar two-link angles (thigh from the vertical, knee flexion) of its sagittal part."""
        st = self.stance
        phi = np.asarray(k, dtype=np.float64) + PHASE_OFFSET[st.side] + np.asarray(t, dtype=np.float64)
        T_B2W, q_body, psi = st.pelvis.body(phi)
        v = st.foot_roll.ankle_of(T_F2W) - st.reach.hip(st.model, st.side, T_B2W, q_body)
        c, s_ = np.cos(psi), np.sin(psi)
        loc = np.stack([c * v[..., 0] + s_ * v[..., 1], -s_ * v[..., 0] + c * v[..., 1], v[..., 2]], -1)
        # the planar leg spans the 3-D hip-ankle distance (the swing keeps that distance when it adds the
        # lateral offset), so its knee is the true knee
        scale = np.linalg.norm(loc, axis=-1) / np.hypot(loc[..., 0], loc[..., 2])
        return loc, st.reach.planar(loc[..., 0] * scale, loc[..., 2] * scale)

    def _ends(self, k, t_toe_off, dur):
        """The stance poses at both ends and their rates: (end poses (..., 4, 4, 4), local ankles (..., 4, 3),
        planar angles (..., 4, 2), d/du); ends 0: toe off, 1: just before it, 2: heel strike, 3: just after."""
        eps = END_RATE_STEP
        te = np.stack([t_toe_off, t_toe_off - eps, 1.0 + 0 * k, 1.0 + eps + 0 * k], -1)
        ke = np.stack([k, k, k + 1, k + 1], -1)
        Te = self.stance.pose(ke, te - np.floor(te))
        loc, ang = self._local(k[..., None] + 0 * te, te, Te)
        return Te, loc, ang, dur[..., None] / eps

    def pose(self, k, t) -> np.ndarray:
        """Foot poses T_F2W (..., 4, 4) during the swing from stance k to k + 1, at t (...) in [toe off, 1]."""
        k = np.asarray(k, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        k, t = np.broadcast_arrays(k, t)
        rv, t_toe_off, _, _ = self.stance.footprints.timing(k)
        dur = 1.0 - t_toe_off
        u = np.clip((t - t_toe_off) / dur, 0.0, 1.0)
        Te, loc, ang, d_du = self._ends(k, t_toe_off, dur)
        fwd, lat, up, pitch = self._sagittal(u, rv, t_toe_off, dur, loc, ang, self.stance.foot_roll.pitch_of(Te), d_du)
        st = self.stance
        T_B2W, q_body, psi = st.pelvis.body(k + PHASE_OFFSET[st.side] + t_toe_off + u * dur)
        hip = st.reach.hip(st.model, st.side, T_B2W, q_body)
        c, s_ = np.cos(psi), np.sin(psi)
        ankle = hip + np.stack([c * fwd - s_ * lat, s_ * fwd + c * lat, up], -1)
        psi0 = np.arctan2(Te[..., 0, 1, 0], Te[..., 0, 0, 0])
        psi1 = np.arctan2(Te[..., 2, 1, 0], Te[..., 2, 0, 0])
        R = rot_z(psi0 + smoothstep(u, wrap_angle(psi1 - psi0))) @ rot_y(pitch)
        ankle = self._clear(ankle, R, u)
        return pose(R, ankle - np.einsum("...ij,...j->...i", R, st.foot_roll.ankle_m))

    def _sagittal(self, u, rv, t_toe_off, dur, loc, ang, pitch_e, d_du):
        """Ankle (forward, lateral, up) from the hip in the heading frame and the foot pitch along the swing:
        Boulic's curves with the end corrections."""
        eps = END_RATE_STEP
        v0, v1 = loc[..., 0, :], loc[..., 2, :]
        dv0, dv1 = (v0 - loc[..., 1, :]) * d_du, (loc[..., 3, :] - v1) * d_du
        g0, g1 = ang[..., 0, :], ang[..., 2, :]
        dg0, dg1 = (g0 - ang[..., 1, :]) * d_du, (ang[..., 3, :] - g1) * d_du
        # Boulic's angles along the swing (index 0) and at its ends (1: toe-off, 2: +eps, 3: 1 - eps, 4: 1)
        one = 1.0 + 0 * t_toe_off
        tb = np.stack([t_toe_off + u * dur, t_toe_off, t_toe_off + eps, 1.0 - eps + 0 * t_toe_off, one], -1)
        sag = sagittal_angles(tb, rv[..., None], t_toe_off[..., None])  # (..., 5, 3) hip, knee, ankle
        bo = sag[..., :2]
        db0 = (bo[..., 2, :] - bo[..., 1, :]) * d_du
        db1 = (bo[..., 4, :] - bo[..., 3, :]) * d_du
        corr = end_blend(u, g0 - bo[..., 1, :], g1 - bo[..., 4, :], dg0 - db0, dg1 - db1, BLEND_ORDER)
        a_th = bo[..., 0, 0] + corr[..., 0]
        knee = bo[..., 0, 1] + corr[..., 1]
        a_sh = a_th - knee
        L1, L2 = self.stance.reach.L1, self.stance.reach.L2
        fwd = L1 * np.sin(a_th) + L2 * np.sin(a_sh)
        up = -L1 * np.cos(a_th) - L2 * np.cos(a_sh)
        lat = end_blend(u, v0[..., 1], v1[..., 1], dv0[..., 1], dv1[..., 1], BLEND_ORDER)
        # keep the hip-ankle distance of the planar leg when adding the lateral offset
        d_p = np.hypot(fwd, up)
        shrink = np.sqrt(np.maximum(d_p * d_p - lat * lat, 0.0)) / d_p
        # foot pitch (toe down) from Boulic's ankle flexion on this shank, corrected at the ends
        ank = sag[..., 2]
        raw = -(a_sh + ank[..., 0])
        raw0 = -(g0[..., 0] - g0[..., 1] + ank[..., 1])
        raw1 = -(g1[..., 0] - g1[..., 1] + ank[..., 4])
        dr0 = -((dg0[..., 0] - dg0[..., 1]) + (ank[..., 2] - ank[..., 1]) * d_du[..., 0])
        dr1 = -((dg1[..., 0] - dg1[..., 1]) + (ank[..., 4] - ank[..., 3]) * d_du[..., 0])
        dP0 = (pitch_e[..., 0] - pitch_e[..., 1]) * d_du[..., 0]
        dP1 = (pitch_e[..., 3] - pitch_e[..., 2]) * d_du[..., 0]
        pitch = raw + end_blend(u, pitch_e[..., 0] - raw0, pitch_e[..., 2] - raw1, dP0 - dr0, dP1 - dr1,
                                BLEND_ORDER)
        return fwd * shrink, lat, up * shrink, pitch

    def _clear(self, ankle, R, u):
        """The ankle (..., 3) raised so the foot's lowest point is at least SWING_CLEARANCE_PER_M x stature x
        sin(pi u) above the floor: a smooth maximum on the ankle height, faded out at both ends, where the
        stance poses are kept (the smooth maximum exceeds the ankle by up to CLEARANCE_SMOOTH_M / 2 even where
        no lift is needed, and a fade with a slope there would make the foot land with a vertical speed)."""
        foot = self.stance.foot_roll
        low = lowest_point_z(ankle + np.einsum("...ij,...j->...i", R, foot.centre_m - foot.ankle_m), R,
                             foot.semi_axes_m)
        a = ankle[..., 2]
        need = a - low + SWING_CLEARANCE_PER_M * self.stance.model.height * np.sin(np.pi * u)
        fade = 1.0 - (1.0 - np.sin(np.pi * u) ** 2) ** CLEARANCE_FADE_ORDER
        out = ankle.copy()
        out[..., 2] = a + fade * (smooth_max(a, need, CLEARANCE_SMOOTH_M) - a)
        return out
