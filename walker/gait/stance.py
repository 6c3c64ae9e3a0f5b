"""The stance foot (Section 4.1, phases 0-2): heel strike, foot flat and push-off with its heel rise.

- Heel strike -> foot flat: the foot rolls on its heel from its toe-up heel-strike pitch to flat by
  ``T_FOOT_FLAT`` (``heel_down_pose``).
- Foot flat: fixed on its footprint.
- Push-off: from ``LOADING_END`` on, the knee goal is the smooth maximum of the flat foot's knee under the
  planned hip and the trailing-knee target ``knee.push_off_knee``; the foot pitch about its rolling toe is
  the smallest (bisection) at which the knee reaches that goal and the ankle's sagittal dorsiflexion stays
  within ``PUSH_OFF_DORSIFLEXION_MAX_RAD``. Where that pitch is 0 the heel stays down. So the trailing knee
  follows a smooth target instead of a fixed pitch profile. On curves the foot pivots on its toe towards the
  path's heading (``foot_roll.pivot_share``).

t is the foot's normalised cycle time since its heel strike, k its stance index; metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._curves import smooth_max0, smoothstep
from ..body import HumanModel
from ..dh import wrap_angle
from .foot_roll import FootRoll, pivot_share
from .footprints import PHASE_OFFSET, T_FOOT_FLAT, Footprints
from .knee import LOADING_END, PUSH_OFF_SMOOTH_RAD, push_off_knee
from .leg_reach import LegReach
from .pelvis import PelvisPlan

__all__ = ["Stance", "heel_down_pose", "push_off_yaw", "PUSH_OFF_DORSIFLEXION_MAX_RAD",
           "PUSH_OFF_PITCH_MAX_RAD", "BISECTIONS"]

#: Largest ankle dorsiflexion the planner gives a flat or push-off foot (normal range 20 deg, AAOS 1965):
#: the heel rises at the latest there.
PUSH_OFF_DORSIFLEXION_MAX_RAD = np.deg2rad(17.0)

#: Largest push-off foot pitch (heel up): the ellipsoid foot nearly on its tip.
PUSH_OFF_PITCH_MAX_RAD = np.deg2rad(82.0)

#: Bisection steps of the foot-pitch solves: 82 deg / 2^16, 0.001 deg.
BISECTIONS = 16


def heel_down_pose(footprints: Footprints, foot_roll: FootRoll, k, t) -> np.ndarray:
    """Foot pose T_F2W (..., 4, 4) of stances k at t (...) with the heel down: rolled from its toe-up
    heel-strike pitch at t = 0 to flat at ``T_FOOT_FLAT`` (a smoothstep), flat after."""
    pitch_hs = footprints.timing(k)[3]
    contact, heading = footprints.at(k)
    t = np.asarray(t, dtype=np.float64)
    u0 = np.clip(1.0 - t / T_FOOT_FLAT, 0.0, 1.0)
    return foot_roll.pose(contact, heading, smoothstep(u0, -pitch_hs))


def push_off_yaw(footprint_heading, path_heading, t, t_heel_off, t_toe_off) -> np.ndarray:
    """Heading (radians) of a push-off foot turned on its toe towards ``path_heading``: the pivot share of the
    push-off progress u = (t - t_heel_off) / (t_toe_off - t_heel_off) in [0, 1]."""
    u = np.clip((t - t_heel_off) / (t_toe_off - t_heel_off), 0.0, 1.0)
    return footprint_heading + pivot_share(u) * wrap_angle(path_heading - footprint_heading)


@dataclass(frozen=True, eq=False)
class Stance:
    """The stance foot of leg ``side`` under a pelvis plan with its planned height."""

    side: str
    model: HumanModel
    footprints: Footprints
    foot_roll: FootRoll
    reach: LegReach
    pelvis: PelvisPlan

    def pose(self, k, t) -> np.ndarray:
        """Foot pose T_F2W (..., 4, 4) during stances k at t (...) in [0, toe off] (phases 0-2)."""
        return self.solve(k, t)[0]

    def solve(self, k, t) -> tuple[np.ndarray, np.ndarray]:
        """Foot poses T_F2W (..., 4, 4) during stances k at t (...) in [0, toe off], and the push-off mask
        (...) (phase 2: heel up)."""
        k = np.asarray(k, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        k, t = np.broadcast_arrays(k, t)
        T = heel_down_pose(self.footprints, self.foot_roll, k, t)
        late = t >= LOADING_END  # where the heel may rise
        if not np.any(late):
            return T, late
        pitch, up, yaw, contact, heading = self._push_off(k[late], t[late], T[late])
        T = T.copy()
        T[late] = self.foot_roll.pose(contact, heading, pitch, yaw)
        heel_up = np.zeros(t.shape, dtype=bool)
        heel_up[late] = up
        return T, heel_up

    def _push_off(self, k, t, T_flat):
        """Foot pitch (0 where the heel stays down), heel-up mask, yaw, footprint contact and heading of
        push-off samples k, t (n,) whose heel-down poses are T_flat (n, 4, 4)."""
        _, t_toe_off, t_heel_off, _ = self.footprints.timing(k)
        contact, heading = self.footprints.at(k)
        T_B2W, q_body, psi_b = self.pelvis.body(k + PHASE_OFFSET[self.side] + t)
        hip = self.reach.hip(self.model, self.side, T_B2W, q_body)
        k_flat = self.reach.knee(np.linalg.norm(self.foot_roll.ankle_of(T_flat) - hip, axis=-1))
        knee = k_flat + smooth_max0(push_off_knee(t, t_heel_off, t_toe_off) - k_flat, PUSH_OFF_SMOOTH_RAD)
        d_goal = self.reach.distance(knee)
        yaw = push_off_yaw(heading, psi_b, t, t_heel_off, t_toe_off)
        cb, sb = np.cos(psi_b), np.sin(psi_b)

        def enough(pitch):
            # the heel is high enough: the knee at least at its goal and the ankle's dorsiflexion (shank lean
            # minus foot pitch, sagittal) within PUSH_OFF_DORSIFLEXION_MAX_RAD
            v = self.foot_roll.ankle(contact, heading, pitch, yaw) - hip
            fwd, upw = cb * v[..., 0] + sb * v[..., 1], v[..., 2]
            a_th, kn = np.moveaxis(self.reach.planar(fwd, upw), -1, 0)
            return (np.linalg.norm(v, axis=-1) <= d_goal) & (kn - a_th - pitch <= PUSH_OFF_DORSIFLEXION_MAX_RAD)

        up = ~enough(np.zeros_like(t))
        lo = np.zeros_like(t)
        hi = np.full_like(t, PUSH_OFF_PITCH_MAX_RAD)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = enough(mid)
            lo, hi = np.where(ok, lo, mid), np.where(ok, mid, hi)
        pitch = np.where(up, 0.5 * (lo + hi), 0.0)
        return pitch, up, yaw, contact, heading
