"""Task-level walking (Section 4): Boulic's global walking laws, foot and pelvis trajectories, limb IK.

The gait is planned in Cartesian space (Sections 1, 4.2) and the limbs follow by closed-form IK:

1. Boulic, Magnenat-Thalmann & Thalmann (1990) give the cycle length and duration from the normalised speed
   rv = v / Ht (Ht = ``model.hip_height``, floor to hip joint centre, the 0.530 H of C3 in gait.md), the
   stance and double-support durations, and the pelvis motion as functions of the normalised cycle time
   t in [0, 1) (t = 0 at the right heel strike). The laws are restated from the transcriptions of
   ``../shared/notes/gait.md`` §1 with its known bugs fixed (continuous amplitudes at rv = 0.5, regime c with
   rv - 1.3, list amplitude 1.66 rv, Dc = RLc / rv).
2. Progression: frames are uniform in gait phase (one step = ``samples_per_step`` frames); along the path
   the phase advances by one cycle per stride of the local speed, and time by ds / v.
3. {B}: the path's centre line and heading plus Boulic's lateral and fore/aft oscillations; the pelvic list
   is a roll of {B}; the body joints are waist yaw = pelvic torsion, waist pitch = tilt (forward lean) and
   back yaw = thorax torsion - pelvic torsion (the thorax counter-rotates); the head cancels the trunk's
   rotations and looks along the path.
4. Feet: footprints hip_width apart, the flat foot's ankle under the hip's mean track at t = 0.2 (later at
   long strides). Stance phases (Section 4.1): heel strike -> foot flat rolls the foot ellipsoid without
   slip from toe-up to flat; foot flat is fixed on the floor; heel off -> toe off rolls it onto its tip,
   its pitch solved (bisection) so that the knee follows a smooth monotone target (``push_off_knee``, ~36 deg
   at toe off) with the ankle within its dorsiflexion limit, pivoting towards the path's heading on curves.
   Swing: the planar forward kinematics of Boulic's hip and knee curves from the hip, corrected at the ends
   so angles and rates join the stance poses, Boulic's ankle curve for the foot pitch, and a smooth lift
   where the foot would come closer to the floor than its clearance.
5. Height of {B}: *not* Boulic's vertical law (its 0.03 rv m excursion leaves this model's stance knees bent
   30-40 deg) but planned from the stance legs, step by step (``_Plan.height``): the leading leg reaches
   its foot with the knee of ``stance_knee`` (5 deg at heel strike, a loading-response bump), then its heel
   rise keeps the body up in terminal stance, and a C1 bridge meets the next leg's heel strike with the
   slope its loading response needs; the landing knee thus starts at 5 deg without a jump in rate, and at
   the usual speed the trailing knee rises monotonically from heel off to its swing peak (no double hump,
   tests/test_walk_constraints.py). On long strides a soft cap lowers
   the body in double support where the trailing leg, on its toe, could not keep its knee target
   (``meta["pelvis_height_min_m"]``, ``_max_m``).
6. Legs: ``chain.ik_nearest`` of the dual-elbow chains on the foot poses; arms: of the elbow chains on the
   hand arcs of Figure 10 (``walker.arms``). In uniform straight walking only the right limbs are solved,
   over one cycle; the left ones are their half-cycle shift through ``mirror_joints`` (Sections 3.2, 3.3)
   and the periodic figure is repeated along the path.

Sign conventions chosen here (the transcriptions' axes are not documented): the pelvis shifts over the
stance leg, its forward speed is lowest at mid-stance (inverted pendulum), the hip of the swing leg turns
forward (waist yaw > 0 at the right heel strike, so the right hip is forward), the thorax counter-rotates,
the trunk leans forward by 0-2 A1, and the pelvis drops on the swing side.

Units: metres, seconds, radians (degrees only inside the tabulated laws).
"""

from __future__ import annotations

import numpy as np

from .._curves import end_blend, grid_interpolant, pchip_periodic, pchip_rows, smooth_max, smooth_max0, smootherstep, smoothstep
from .._geometry import inverse, lowest_point_z, mirror_frame, pose, rot_x, rot_y, rot_z
from .._validation import check_int, check_range
from ..arms import arm_arcs, hand_targets
from ..body import HumanModel
from ..dh import wrap_angle
from ..motion import SEGMENTS, Motion
from ..path import Path
from .knee import (KNEE_MIN_FLEXION_RAD, KNEE_TOE_OFF_RAD, LOADING_END, LOADING_KNEE_RAD, PUSH_OFF_SMOOTH_RAD, push_off_knee,
                   stance_knee)
from .pelvis import PelvisPlan, head_joints
from .progression import Progression
from .boulic import (RV_RANGE, CycleLaws, cycle_laws, pelvis_rotation, pelvis_translation, sagittal_angles, speed_range,
                     thorax_torsion)

__all__ = [
    "PHASES", "RV_RANGE", "KNEE_MIN_FLEXION_RAD", "speed_range", "cycle_laws", "pelvis_translation",
    "pelvis_rotation", "thorax_torsion", "sagittal_angles", "pchip_periodic", "stance_knee", "push_off_knee",
    "walk",
]

#: The four leg phases of Section 4.1, in label order 0..3.
PHASES = ("heel_strike", "foot_flat", "push_off", "swing")

#: Normalised time of foot flat (end of phase 0): Boulic's ankle control point at 8 % (gait.md §2.2).
T_FOOT_FLAT = 0.08

#: Phase at which the flat stance foot's ankle lies below the hip's mean track (places the footprints), and
#: its growth per unit rv above rv = 1.5 (``_t_over_ankle``). Early enough that the landing leg is not too
#: steep at heel strike (the pelvis would have to drop before it), later at long strides so the trailing
#: foot keeps its reach at toe off.
T_OVER_ANKLE = 0.2
T_OVER_ANKLE_SLOPE = 0.025

#: Height of {B} in a step (``_Plan.height``, local time since the leading heel strike): the leading leg's
#: loading response until LOADING_END, blended (smootherstep) into its heel-rise construction by TRAIL_START
#: (knee ``push_off_knee``, ankle dorsiflexion PUSH_OFF_DORSIFLEXION_RAD: the heel rise keeps the body up in
#: terminal stance), and from BRIDGE_START a cubic Hermite bridge into the next leg's heel strike.
TRAIL_START = 0.38
PUSH_OFF_DORSIFLEXION_RAD = np.deg2rad(12.0)
BRIDGE_START = 0.44
#: The heel-rise construction only raises the height (C1 smooth maximum of this width, metres): where the
#: hip is not yet far enough ahead for it, the flat foot's height stays.
TRAIL_SMOOTH_M = 0.01

#: Largest ankle dorsiflexion (radians) the planner gives a flat or push-off foot (AAOS limit 20 deg): the heel
#: rises at the latest there.
PUSH_OFF_DORSIFLEXION_MAX_RAD = np.deg2rad(17.0)

#: Largest push-off foot pitch (heel up, radians): the ellipsoid foot nearly on its tip.
PUSH_OFF_PITCH_MAX_RAD = np.deg2rad(82.0)

#: Double support after a heel strike: where the trailing leg, at the pitch PUSH_OFF_PITCH_CAP_RAD, could keep
#: its knee target only with the body lower (long strides), the height is lowered towards that cap by a C1
#: soft minimum (width CAP_SMOOTH_M) by at most CAP_MAX_DROP_M (the landing knee flexes more); after toe off
#: the cap rises by CAP_GROWTH (metres per cycle^2) so the release is smooth. The drop is weighted by a
#: smoothstep in the trailing cycle's rv over CAP_RV (none at slow speed, where the landing knee keeps its
#: loading-response norm; all of it on long strides).
PUSH_OFF_PITCH_CAP_RAD = np.deg2rad(78.0)
CAP_SMOOTH_M = 0.05
CAP_GROWTH = 40.0
CAP_MAX_DROP_M = 0.06
CAP_RV = (1.0, 2.0)
#: Window (cycles before heel off, after toe off) where the cap is evaluated; outside it lies far above the
#: body (checked: the heights are the same as with the cap everywhere).
CAP_BEFORE_HEEL_OFF = 0.05
CAP_AFTER_TOE_OFF = 0.2

#: Push-off turn of the stance foot towards the path's heading on curves (``_pivot``): the share of the
#: heading change made (less than all of it, so the foot on its toe does not roll out of the ankle's
#: eversion limit) and the push-off progress by which it is made.
PIVOT_GAIN = 0.75
PIVOT_END = 1.0

#: Phase grid (samples per cycle) on which the height of {B} is planned (then C1-interpolated), and the
#: bisection steps of the foot-pitch solves (82 deg / 2^16: 0.001 deg).
HEIGHT_GRID_PER_CYCLE = 400
BISECTIONS = 16

#: Largest toe-up foot pitch at heel strike, radians.
HEEL_STRIKE_PITCH_MAX_RAD = np.deg2rad(15.0)

#: Horizontal lead of the hip over the flat foot's ankle at which the push-off knee target starts to rise, in
#: units of Ht (~12 deg of shank lean).
HEEL_OFF_LEAD = 0.17

#: Least height of the swing foot's lowest point at mid-swing per metre of stature (a sine bump along
#: the swing): ~1.5 cm minimum toe clearance at 1.75 m.
SWING_CLEARANCE_PER_M = 0.015 / 1.75

#: Order n of the end-blending functions (1 - u)^n (1 + n u): how fast an end correction fades along the
#: swing (n = 6: to 33 % at u = 0.3).
BLEND_ORDER = 6

#: Width (metres) of the smooth maximum that raises the swing foot above its clearance.
CLEARANCE_SMOOTH_M = 0.01


def _pivot(u):
    """Share (0..1) of the push-off turn of the stance foot towards the path's heading at push-off progress u
    in [0, 1]: complete by u = PIVOT_END (C1), while the heel is still low, so the turn does not become an
    ankle roll when the foot stands on its tip."""
    v = np.clip(u / PIVOT_END, 0.0, 1.0)
    return PIVOT_GAIN * v * (2.0 - v)


def _t_over_ankle(rv):
    """Normalised time at which the flat stance foot's ankle lies below the hip's mean track: T_OVER_ANKLE,
    later above rv = 1.5 by T_OVER_ANKLE_SLOPE per unit rv (long strides: the trailing foot nearer)."""
    return T_OVER_ANKLE + T_OVER_ANKLE_SLOPE * np.clip(np.asarray(rv, dtype=np.float64) - 1.5, 0.0, None)


# ---------------------------------------------------------------------------------------------------------
# the planner
# ---------------------------------------------------------------------------------------------------------
class _Plan:
    """Cartesian plan of one walk: body pose and foot poses as functions of the global gait phase.

    The global phase ``phi`` counts right-leg cycles (phi = k at the k-th right heel strike); a foot's local
    phase is phi (right) or phi - 1/2 (left), its cycle k = floor and normalised time t = local - k.
    """

    def __init__(self, model: HumanModel, path: Path, speed: float, steps: int):
        self.model = model
        self.path = path
        self.speed = speed
        self.Ht = model.hip_height
        self.step_width = model.hip_width  # feet under the hip joint centres (gait.md §2.1: ~0.1 m)
        c_F, a_F = model.foot_ellipsoid
        self.c_F, self.a_F = np.asarray(c_F, float), np.asarray(a_F, float)
        self.ankle_F = np.array([-(model.foot_length - model.heel_to_ankle), 0.0, model.ankle_height])
        self.progression = Progression.along(path, speed, model.hip_height, steps)
        self._build_roll_table()
        self._cycle_cache = {}  # side -> {cycle k: (rv, t_to, t_ho, p_hs)}
        self.height_fn = None  # phi -> height of {B} (metres); None: Boulic's vertical law about 0

    # -- progression along the path ------------------------------------------------------------------
    def s_of_phi(self, phi):
        return self.progression.s_of_phi(phi)

    def time_of_phi(self, phi):
        return self.progression.time_of_phi(phi)

    def speed_at_phi(self, phi):
        return self.progression.speed_at_phi(phi)

    def rv_at_phi(self, phi):
        return self.progression.rv_at_phi(phi)

    # -- body ----------------------------------------------------------------------------------------
    def body(self, phi, level=False):
        return PelvisPlan(self.progression, None if level else self.height_fn).body(phi)

    # -- foot rolling on its ellipsoid ---------------------------------------------------------------
    def _build_roll_table(self) -> None:
        a, c = self.a_F[0], self.a_F[2]
        p = np.linspace(-np.pi / 2, np.pi / 2, 4001)
        rho = (a * c) ** 2 / (a * a * np.sin(p) ** 2 + c * c * np.cos(p) ** 2) ** 1.5
        arc = np.concatenate([[0.0], np.cumsum(0.5 * (rho[1:] + rho[:-1]) * np.diff(p))])
        self._roll_p, self._roll_s = p, arc - np.interp(0.0, p, arc)

    def _rolled(self, contact_flat, psi, pitch, yaw=None):
        """Foot pose T_F2W rolled without slip on its ellipsoid by ``pitch`` (toe down > 0) from flat.

        ``contact_flat`` (..., 3) is the floor point under the ellipsoid when flat; psi the footprint's
        heading (the rolling direction); ``yaw`` (default psi) the foot's heading, turned about the contact.
        """
        a = self.a_F
        R = rot_z(psi if yaw is None else yaw) @ rot_y(pitch)
        sp, cp = np.sin(pitch), np.cos(pitch)
        h = np.sqrt((a[0] * sp) ** 2 + (a[2] * cp) ** 2)
        e = np.stack([a[0] ** 2 * sp / h, 0 * sp, -(a[2] ** 2) * cp / h], -1)  # lowest point - centre, in {F}
        roll = np.interp(pitch, self._roll_p, self._roll_s)
        contact = contact_flat + roll[..., None] * np.stack([np.cos(psi), np.sin(psi), 0 * psi], -1)
        origin = contact - np.einsum("...ij,...j->...i", R, self.c_F + e)
        return pose(R, origin)

    # -- footprints and per-cycle parameters ---------------------------------------------------------
    def cycle_params(self, side, k):
        """Per-cycle parameters of a foot's cycle k (...): rv, toe-off time, heel-off time, heel-strike pitch."""
        k = np.asarray(k, dtype=np.float64)
        ku, inv = np.unique(k, return_inverse=True)  # a few cycles, many samples
        cache = self._cycle_cache.setdefault(side, {})
        new = [x for x in ku.tolist() if x not in cache]
        if new:
            off = 0.0 if side == "right" else 0.5
            kn = np.asarray(new)
            rv = self.rv_at_phi(kn + off + 0.5)
            t_to = cycle_laws(rv).stance_fraction
            ang = sagittal_angles(0.0, rv, t_to)
            # toe-up foot angle of Boulic's leg at heel strike, capped (clinical foot-floor angles 15-25 deg)
            p_hs = np.minimum(ang[..., 0] - ang[..., 1] + ang[..., 2], HEEL_STRIKE_PITCH_MAX_RAD)
            # Push-off knee rise once the hip is HEEL_OFF_LEAD x Ht ahead of the flat foot's ankle (earlier when
            # faster), at the latest 1 - toe-off.
            t_ho = np.clip(_t_over_ankle(rv) + HEEL_OFF_LEAD / cycle_laws(rv).rel_stride, T_FOOT_FLAT + 0.1,
                           1.0 - t_to)
            for i, x in enumerate(new):
                cache[x] = (rv[i], t_to[i], t_ho[i], p_hs[i])
        table = np.array([cache[x] for x in ku.tolist()]).reshape(-1, 4)[inv.reshape(-1)]
        rv, t_to, t_ho, p_hs = (table[:, i].reshape(k.shape) for i in range(4))
        return rv, t_to, t_ho, p_hs

    def footprint(self, side, k):
        """Flat-foot floor contact point (..., 3) and heading (...) of a foot's stance k."""
        off = 0.0 if side == "right" else 0.5
        sgn = -1.0 if side == "right" else 1.0
        rv = self.cycle_params(side, k)[0]
        s = self.s_of_phi(np.asarray(k, dtype=np.float64) + off + _t_over_ankle(rv))
        xy, psi = self.path.pose_at(s)
        left = np.stack([-np.sin(psi), np.cos(psi)], -1)
        ankle = xy + sgn * self.step_width / 2 * left
        back = self.ankle_F[0] - self.c_F[0]  # ellipsoid centre relative to the ankle, along the foot
        contact = np.zeros(np.shape(psi) + (3,))
        contact[..., :2] = ankle - back * np.stack([np.cos(psi), np.sin(psi)], -1)
        return contact, psi

    def _basepose(self, side, k, t):
        """Foot pose T_F2W of stance k at t (...) with the heel down: rolled from toe-up at heel strike to flat
        at T_FOOT_FLAT, flat after."""
        _, _, _, p_hs = self.cycle_params(side, k)
        contact, psi = self.footprint(side, k)
        t = np.asarray(t, dtype=np.float64)
        u0 = np.clip(1.0 - t / T_FOOT_FLAT, 0.0, 1.0)
        return self._rolled(contact, psi, smoothstep(u0, -p_hs))

    def _rolled_ankle(self, contact_flat, psi, yaw, pitch):
        """Ankle (..., 3) of the foot of ``_rolled`` (same arguments), without building the pose."""
        a = self.a_F
        sp, cp = np.sin(pitch), np.cos(pitch)
        h = np.sqrt((a[0] * sp) ** 2 + (a[2] * cp) ** 2)
        r = self.ankle_F - self.c_F
        ex, ez = r[0] - a[0] ** 2 * sp / h, r[2] + a[2] ** 2 * cp / h  # ankle - lowest point, in {F}
        vx, vz = cp * ex + sp * ez, -sp * ex + cp * ez  # rotated by the pitch (about y)
        roll = np.interp(pitch, self._roll_p, self._roll_s)
        out = contact_flat + roll[..., None] * np.stack([np.cos(psi), np.sin(psi), 0 * psi], -1)
        return out + np.stack([np.cos(yaw) * vx, np.sin(yaw) * vx, vz], -1)

    def _stance(self, side, k, t):
        """Foot pose T_F2W (..., 4, 4) during stance k at t in [0, toe-off] (phases 0-2) and the push-off
        mask (...) (phase 2: heel up).

        From LOADING_END on, the knee goal is the smooth maximum (width PUSH_OFF_SMOOTH_RAD) of the flat
        foot's knee under the planned hip and ``push_off_knee``; the foot pitch about its rolling toe is the
        smallest (bisection, at most PUSH_OFF_PITCH_MAX_RAD) at which the knee reaches that goal and the
        ankle's sagittal dorsiflexion is within PUSH_OFF_DORSIFLEXION_MAX_RAD. Where that pitch is 0 the heel
        stays down (``_base_pose``). So the trailing knee follows its smooth target instead of a fixed pitch
        profile. On curves the foot pivots on its toe towards the path's heading (``_pivot``).
        """
        k = np.asarray(k, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        k, t = np.broadcast_arrays(k, t)
        _, t_to, t_ho, _ = self.cycle_params(side, k)
        T = self._basepose(side, k, t)
        push = t >= LOADING_END
        if not np.any(push):
            return T, push
        kp, tp = k[push], t[push]
        contact, psi = self.footprint(side, kp)
        off = 0.0 if side == "right" else 0.5
        T_B2W, q_body, psi_b = self.body(kp + off + tp)
        hip = (T_B2W @ self.model.leg_base(side, q_body))[..., :3, 3]
        L1, L2 = self.model.thigh, self.model.shank
        d_flat = np.linalg.norm(self._ankle_of(T[push]) - hip, axis=-1)
        c = (d_flat * d_flat - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        k_flat = np.arccos(np.clip(c, -1.0, 1.0)) - np.sqrt(2.0 * np.maximum(c - 1.0, 0.0))
        knee = k_flat + smooth_max0(push_off_knee(tp, t_ho[push], t_to[push]) - k_flat, PUSH_OFF_SMOOTH_RAD)
        d_goal = np.sqrt(L1 * L1 + L2 * L2 + 2 * L1 * L2 * np.cos(knee))
        u2 = np.clip((tp - t_ho[push]) / (t_to[push] - t_ho[push]), 0.0, 1.0)
        _, heading = self.path.pose_at(self.s_of_phi(kp + off + tp))
        yaw = psi + _pivot(u2) * wrap_angle(heading - psi)
        cb, sb = np.cos(psi_b), np.sin(psi_b)

        def enough(pitch):
            # the heel is high enough: the knee at least at its target and the ankle's dorsiflexion
            # (shank lean minus foot pitch, sagittal) within PUSH_OFF_DORSIFLEXION_MAX_RAD
            v = self._rolled_ankle(contact, psi, yaw, pitch) - hip
            fwd, upw = cb * v[..., 0] + sb * v[..., 1], v[..., 2]
            a_th, kn = np.moveaxis(self._planar_ik(fwd, upw), -1, 0)
            return (np.linalg.norm(v, axis=-1) <= d_goal) & (kn - a_th - pitch <= PUSH_OFF_DORSIFLEXION_MAX_RAD)

        up = ~enough(np.zeros_like(tp))
        lo = np.zeros_like(tp)
        hi = np.full_like(tp, PUSH_OFF_PITCH_MAX_RAD)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = enough(mid)
            lo, hi = np.where(ok, lo, mid), np.where(ok, mid, hi)
        pitch = 0.5 * (lo + hi)
        pitch = np.where(up, pitch, 0.0)
        T = T.copy()
        T[push] = self._rolled(contact, psi, pitch, yaw)
        mask = np.zeros(t.shape, dtype=bool)
        mask[push] = up
        return T, mask

    def stancepose(self, side, k, t):
        """Foot pose T_F2W during stance k at normalised time t in [0, toe-off] (phases 0-2), ``_stance``."""
        return self._stance(side, k, t)[0]

    def _ankle_of(self, T):
        return T[..., :3, 3] + np.einsum("...ij,...j->...i", T[..., :3, :3], self.ankle_F)

    def _pitch_of(self, T):
        # toe-down pitch of a foot frame with no roll: x_F = (cos psi cos p, sin psi cos p, -sin p)
        return np.arcsin(np.clip(-T[..., 2, 0], -1.0, 1.0))

    def _local(self, side, k, t, T_F2W):
        """Ankle relative to the hip in the body heading frame (..., 3) = (forward, left, up), metres, and
        the planar two-link angles (thigh from the vertical, knee flexion) of its sagittal part."""
        off = 0.0 if side == "right" else 0.5
        phi = np.asarray(k, dtype=np.float64) + off + np.asarray(t, dtype=np.float64)
        T_B2W, q_body, psi = self.body(phi)
        hip = (T_B2W @ self.model.leg_base(side, q_body))[..., :3, 3]
        v = self._ankle_of(T_F2W) - hip
        c, s_ = np.cos(psi), np.sin(psi)
        loc = np.stack([c * v[..., 0] + s_ * v[..., 1], -s_ * v[..., 0] + c * v[..., 1], v[..., 2]], -1)
        # the planar leg spans the 3-D hip-ankle distance (the swing keeps that distance when it adds the
        # lateral offset), so its knee is the true knee
        scale = np.linalg.norm(loc, axis=-1) / np.hypot(loc[..., 0], loc[..., 2])
        return loc, self._planar_ik(loc[..., 0] * scale, loc[..., 2] * scale)

    def _planar_ik(self, fwd, up):
        L1, L2 = self.model.thigh, self.model.shank
        d = np.minimum(np.hypot(fwd, up), L1 + L2)
        alpha = np.arccos(np.clip((L1 * L1 + d * d - L2 * L2) / (2 * L1 * d), -1.0, 1.0))
        a_th = np.arctan2(fwd, -up) + alpha
        a_sh = np.arctan2(fwd - L1 * np.sin(a_th), -(up + L1 * np.cos(a_th)))
        return np.stack([a_th, a_th - a_sh], -1)

    def swingpose(self, side, k, t):
        """Foot pose T_F2W during the swing from stance k to stance k + 1, t in [toe-off, 1].

        In the body heading frame, the ankle follows the planar FK of Boulic's hip and knee flexion curves
        (gait.md §1.5) from the hip, each corrected by an end blend (``_end_blend``) so the angles and rates
        match the stance poses at toe-off (u = 0) and heel strike (u = 1); the lateral offset is such a
        blend of the ends. The foot pitch gives Boulic's ankle flexion relative to that shank, with the same
        kind of end correction; the heading blends between the footprints; the ankle is raised where the
        foot would come closer to the floor than its clearance.
        """
        k = np.asarray(k, dtype=np.float64)
        t = np.asarray(t, dtype=np.float64)
        k, t = np.broadcast_arrays(k, t)
        rv, t_to, _, _ = self.cycle_params(side, k)
        eps = 1e-5
        dur = 1.0 - t_to
        u = np.clip((t - t_to) / dur, 0.0, 1.0)
        # stance ends (toe-off of stance k, heel strike of stance k + 1) and their rates d/du
        te = np.stack([t_to, t_to - eps, 1.0 + 0 * k, 1.0 + eps + 0 * k], -1)
        ke = np.stack([k, k, k + 1, k + 1], -1)
        Te = self.stancepose(side, ke, te - np.floor(te))
        loc, ang = self._local(side, k[..., None] + 0 * te, te, Te)
        pitch_e = self._pitch_of(Te)
        d_du = dur[..., None] / eps
        v0, v1 = loc[..., 0, :], loc[..., 2, :]
        dv0, dv1 = (v0 - loc[..., 1, :]) * d_du, (loc[..., 3, :] - v1) * d_du
        g0, g1 = ang[..., 0, :], ang[..., 2, :]
        dg0, dg1 = (g0 - ang[..., 1, :]) * d_du, (ang[..., 3, :] - g1) * d_du
        # Boulic's angles along the swing (index 0) and at its ends (1: toe-off, 2: +eps, 3: 1 - eps, 4: 1)
        tb = np.stack([t_to + u * dur, t_to, t_to + eps, 1.0 - eps + 0 * k, 1.0 + 0 * k], -1)
        sag = sagittal_angles(tb, rv[..., None], t_to[..., None])  # (..., 5, 3) hip, knee, ankle
        bo = sag[..., :2]
        db0 = (bo[..., 2, :] - bo[..., 1, :]) * d_du
        db1 = (bo[..., 4, :] - bo[..., 3, :]) * d_du
        corr = end_blend(u, g0 - bo[..., 1, :], g1 - bo[..., 4, :], dg0 - db0, dg1 - db1, BLEND_ORDER)
        a_th = bo[..., 0, 0] + corr[..., 0]
        knee = bo[..., 0, 1] + corr[..., 1]
        a_sh = a_th - knee
        L1, L2 = self.model.thigh, self.model.shank
        fwd = L1 * np.sin(a_th) + L2 * np.sin(a_sh)
        up = -L1 * np.cos(a_th) - L2 * np.cos(a_sh)
        lat = end_blend(u, v0[..., 1], v1[..., 1], dv0[..., 1], dv1[..., 1], BLEND_ORDER)
        # keep the hip-ankle distance of the planar leg when adding the lateral offset
        d_p = np.hypot(fwd, up)
        shrink = np.sqrt(np.maximum(d_p * d_p - lat * lat, 0.0)) / d_p
        fwd, up = fwd * shrink, up * shrink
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
        # back to the world
        off = 0.0 if side == "right" else 0.5
        T_B2W, q_body, psi = self.body(k + off + t_to + u * dur)
        hip = (T_B2W @ self.model.leg_base(side, q_body))[..., :3, 3]
        c, s_ = np.cos(psi), np.sin(psi)
        ankle = hip + np.stack([c * fwd - s_ * lat, s_ * fwd + c * lat, up], -1)
        psi0 = np.arctan2(Te[..., 0, 1, 0], Te[..., 0, 0, 0])
        psi1 = np.arctan2(Te[..., 2, 1, 0], Te[..., 2, 0, 0])
        yaw = psi0 + smoothstep(u, wrap_angle(psi1 - psi0))
        R = rot_z(yaw) @ rot_y(pitch)
        # Clearance: the foot's lowest point at least SWING_CLEARANCE_PER_M * H * sin(pi u) above the floor,
        # by a smooth maximum on the ankle height, faded out at the ends where the stance poses are kept.
        rel = np.einsum("...ij,...j->...i", R, self.c_F - self.ankle_F)
        low = lowest_point_z(ankle + rel, R, self.a_F)
        need = ankle[..., 2] - low + SWING_CLEARANCE_PER_M * self.model.height * np.sin(np.pi * u)
        a, b = ankle[..., 2], need
        smax = smooth_max(a, b, CLEARANCE_SMOOTH_M)
        # Zero slope at both ends (sin^2): the smooth maximum exceeds the ankle height by up to
        # CLEARANCE_SMOOTH_M / 2 even where no lift is needed, and a fade with a slope there would make the
        # foot land with a vertical speed (a jump in the joint rates at heel strike and toe off).
        fade = 1.0 - (1.0 - np.sin(np.pi * u) ** 2) ** 8
        ankle = ankle.copy()
        ankle[..., 2] = a + fade * (smax - a)
        return pose(R, ankle - np.einsum("...ij,...j->...i", R, self.ankle_F))

    def foot(self, side, phi):
        """Foot poses T_F2W (..., 4, 4), phase labels (...) int and contact (...) bool at global phases."""
        phi = np.asarray(phi, dtype=np.float64)
        local = phi - (0.0 if side == "right" else 0.5)
        k = np.floor(local)
        t = local - k
        _, t_to, t_ho, _ = self.cycle_params(side, k)
        T_st, push = self._stance(side, k, np.minimum(t, t_to))
        label = np.where(t < T_FOOT_FLAT, 0, np.where(t >= t_to, 3, np.where(push, 2, 1)))
        T = np.where((label < 3)[..., None, None], T_st, self.swingpose(side, k, np.maximum(t, t_to)))
        return T, label, label < 3

    def hip_ceiling(self, hips, ankles, knee=KNEE_MIN_FLEXION_RAD) -> np.ndarray:
        """Per frame, the highest {B} height (metres, replacing the planned hip height) at which a hip at
        ``hips`` (..., 3) reaches its ankle (..., 3) with the knee flexed by ``knee`` (radians, broadcast);
        NaN where the ankle is out of horizontal reach."""
        L1, L2 = self.model.thigh, self.model.shank
        reach = np.sqrt(L1 * L1 + L2 * L2 + 2 * L1 * L2 * np.cos(knee))
        d = ankles - hips
        horiz2 = d[..., 0] ** 2 + d[..., 1] ** 2
        with np.errstate(invalid="ignore"):
            return d[..., 2] + np.sqrt(np.where(horiz2 < reach * reach, reach * reach - horiz2, np.nan))

    def _step_heights(self, j, t):
        """Candidate heights of {B} (metres) in step j (...) at local time t (...) since its heel strike, for
        the step's leading leg (its heel struck at j/2) and the other leg (its next heel strike at (j+1)/2):

        - ``land``: the leading leg reaches its stance foot (heel strike roll, then flat) with the knee of
          ``stance_knee`` (loading response);
        - ``trail``: the leading leg, heel up in its push-off, has the knee of ``push_off_knee`` and the ankle
          dorsiflexion PUSH_OFF_DORSIFLEXION_RAD (sagittal two-link construction from the rolling foot; the
          foot pitch is solved so the hip is where the body plan puts it);
        - ``next``: the other leg reaches its heel-strike foot pose with KNEE_MIN_FLEXION_RAD;
        - ``cap``: the other leg, in its push-off after this step's heel strike, reaches its foot at the pitch
          PUSH_OFF_PITCH_CAP_RAD with its knee target (continued C1 and rising by CAP_GROWTH after its toe
          off; +inf where out of reach).
        NaN where out of reach (land, trail, next).
        """
        phi = 0.5 * j + t
        T_B, qb, psi_b = self.body(phi, level=True)
        even = np.mod(j, 2.0) == 0.0
        L1, L2 = self.model.thigh, self.model.shank
        fwd_b = np.stack([np.cos(psi_b), np.sin(psi_b)], -1)
        land, trail, nxt = (np.zeros(np.shape(phi)) for _ in range(3))
        cap = np.full(np.shape(phi), np.inf)
        cap_w = np.zeros(np.shape(phi))
        for side, is_lead in (("right", even), ("left", ~even)):
            off = 0.0 if side == "right" else 0.5
            hip = (T_B @ self.model.leg_base(side, qb))[..., :3, 3]
            k = np.floor(0.5 * j) + np.where(is_lead, 0.0, np.where(even, 0.0, 1.0))
            ankle = self._ankle_of(self._basepose(side, k, np.where(is_lead, t, 0.0)))
            rv, t_to, t_ho, _ = self.cycle_params(side, k)
            c_land = self.hip_ceiling(hip, ankle, np.where(is_lead, stance_knee(t, rv), KNEE_MIN_FLEXION_RAD))
            land = np.where(is_lead, c_land, land)
            nxt = np.where(is_lead, nxt, c_land)
            # push-off construction of the leading leg (where it is used: after LOADING_END)
            sel = is_lead & (t >= LOADING_END)
            if np.any(sel):
                ks, ts = k[sel], t[sel]
                contact, psi = self.footprint(side, ks)
                u2 = np.clip((ts - t_ho[sel]) / (t_to[sel] - t_ho[sel]), 0.0, 1.0)
                _, heading = self.path.pose_at(self.s_of_phi(ks + off + ts))
                yaw = psi + _pivot(u2) * wrap_angle(heading - psi)
                knee = push_off_knee(ts, t_ho[sel], t_to[sel])
                fb = fwd_b[sel]
                goal = np.sum(hip[sel][..., :2] * fb, -1)

                def hip_of(pitch):
                    a = self._rolled_ankle(contact, psi, yaw, pitch)
                    lean = PUSH_OFF_DORSIFLEXION_RAD + pitch
                    f = np.sum(a[..., :2] * fb, -1) + L2 * np.sin(lean) + L1 * np.sin(lean - knee)
                    return f, a[..., 2] + L2 * np.cos(lean) + L1 * np.cos(lean - knee)

                lo = np.zeros(np.shape(ts))
                hi = np.full(np.shape(ts), PUSH_OFF_PITCH_MAX_RAD)
                for _ in range(BISECTIONS):
                    mid = 0.5 * (lo + hi)
                    ahead = hip_of(mid)[0] > goal
                    lo, hi = np.where(ahead, lo, mid), np.where(ahead, mid, hi)
                trail[sel] = hip_of(0.5 * (lo + hi))[1] - hip[sel][..., 2]
            # this leg in its push-off (its own stance cycle at phi, continued after toe off): the highest
            # height at which it keeps its knee target with the foot at PUSH_OFF_PITCH_CAP_RAD
            k_o = np.floor(phi - off)
            t_o = phi - off - k_o
            rv_o, to_o, ho_o, _ = self.cycle_params(side, k_o)
            c_o = np.full(np.shape(phi), np.inf)
            # the cap applies from heel off until shortly after toe off (then it is far above the body)
            sel = (t_o >= np.maximum(LOADING_END, ho_o - CAP_BEFORE_HEEL_OFF)) & (t_o <= to_o + CAP_AFTER_TOE_OFF)
            if np.any(sel):
                d = 1e-4

                def cap_at(kk, tt):
                    _, t_to_c, t_ho_c, _ = self.cycle_params(side, kk)
                    contact_c, psi_c = self.footprint(side, kk)
                    u_c = np.clip((tt - t_ho_c) / (t_to_c - t_ho_c), 0.0, 1.0)
                    _, heading_c = self.path.pose_at(self.s_of_phi(kk + off + tt))
                    yaw_c = psi_c + _pivot(u_c) * wrap_angle(heading_c - psi_c)
                    p_c = np.full(np.shape(tt), PUSH_OFF_PITCH_CAP_RAD)
                    a_c = self._rolled_ankle(contact_c, psi_c, yaw_c, p_c)
                    T_c, q_c, _ = self.body(kk + off + tt, level=True)
                    h_c = (T_c @ self.model.leg_base(side, q_c))[..., :3, 3]
                    with np.errstate(invalid="ignore"):
                        c = self.hip_ceiling(h_c, a_c, push_off_knee(tt, t_ho_c, t_to_c))
                    return np.where(np.isnan(c), np.inf, c)

                # after toe off the cap continues C1 and rises quadratically
                ks, ts = k_o[sel], t_o[sel]
                t_to_s = self.cycle_params(side, ks)[1]
                ku, inv = np.unique(ks, return_inverse=True)
                c_in = cap_at(ks, np.minimum(ts, t_to_s))
                c_end = cap_at(ku, self.cycle_params(side, ku)[1] - d)[inv.reshape(-1)]
                dt_o = np.maximum(ts - t_to_s, 0.0)
                with np.errstate(invalid="ignore"):
                    c_s = c_in + (c_in - c_end) / d * dt_o + CAP_GROWTH * dt_o * dt_o
                c_o[sel] = np.where(np.isnan(c_s), np.inf, c_s)
            u_w = np.clip((rv_o - CAP_RV[0]) / (CAP_RV[1] - CAP_RV[0]), 0.0, 1.0)
            cap_w = np.where(c_o < cap, smoothstep(u_w), cap_w)
            cap = np.minimum(cap, c_o)
        return land, trail, nxt, cap, cap_w

    def height(self, phi) -> np.ndarray:
        """Height of {B} (metres) at global phases phi (...), planned from the stance legs (``_step_heights``).

        Step j (phi in [j/2, (j+1)/2), local time t = phi - j/2) is led by the leg whose heel struck at j/2.
        Until LOADING_END the height is ``land`` (the leading leg's loading response); it then blends
        (smootherstep) into ``trail`` (that leg's heel rise with a set knee and dorsiflexion, keeping the body
        up in terminal stance); from BRIDGE_START a cubic Hermite bridge joins it, value and slope, to
        ``next`` at the next heel strike. So the height is C1, also across heel strikes, and the landing knee
        is KNEE_MIN_FLEXION_RAD at heel strike. Finally the soft cap of the trailing leg in double support
        (``cap``, PUSH_OFF_PITCH_CAP_RAD) lowers it by at most CAP_MAX_DROP_M. Raises ValueError where a
        stance foot is out of reach.
        """
        phi = np.asarray(phi, dtype=np.float64)
        j = np.floor(2.0 * phi)
        t = phi - 0.5 * j
        land, trail, nxt, cap, cap_w = self._step_heights(j, t)

        s1 = smootherstep((t - LOADING_END) / (TRAIL_START - LOADING_END))
        with np.errstate(invalid="ignore"):
            h = np.where(s1 > 0, land + s1 * smooth_max0(trail - land, TRAIL_SMOOTH_M), land)
        late = t > BRIDGE_START
        if np.any(late):
            # cubic Hermite bridge from the terminal-stance height (value and slope at BRIDGE_START) to the next
            # leading leg's heel-strike height (value and slope at t = 1/2)
            ju, inv = np.unique(j[late], return_inverse=True)
            tb = np.full(len(ju), BRIDGE_START)
            d = 1e-4
            tt = np.stack([tb - d, tb, tb + d, 0.5 - d + 0 * tb, 0.5 + 0 * tb, 0.5 + d + 0 * tb], -1)
            la, tr, nx, _, _ = self._step_heights(ju[:, None] + 0 * tt, tt)
            u1 = np.clip((tt[:, :3] - LOADING_END) / (TRAIL_START - LOADING_END), 0.0, 1.0)
            w1 = smootherstep(u1)
            y0s = la[:, :3] + w1 * smooth_max0(tr[:, :3] - la[:, :3], TRAIL_SMOOTH_M)
            L = 0.5 - tb
            y0, m0 = y0s[:, 1], (y0s[:, 2] - y0s[:, 0]) / (2 * d) * L
            y1, m1 = nx[:, 4], (nx[:, 4] - nx[:, 3]) / d * L
            inv = inv.reshape(-1)
            y0, m0, y1, m1, L, tb = y0[inv], m0[inv], y1[inv], m1[inv], L[inv], tb[inv]
            u = (t[late] - tb) / L
            h[late] = ((2 * u ** 3 - 3 * u * u + 1) * y0 + (u ** 3 - 2 * u * u + u) * m0
                       + (-2 * u ** 3 + 3 * u * u) * y1 + (u ** 3 - u * u) * m1)
        # C1 soft minimum with the trailing leg's cap: exactly h where the cap is CAP_SMOOTH_M above it
        with np.errstate(invalid="ignore"):
            drop = smooth_max0(h - cap, CAP_SMOOTH_M)
        h = h - cap_w * CAP_MAX_DROP_M * np.tanh(drop / CAP_MAX_DROP_M)
        if np.any(np.isnan(h)):
            raise ValueError("speed is too high for this model or path: a stance foot is out of the leg's "
                             "reach")
        return h


# ---------------------------------------------------------------------------------------------------------
# walk
# ---------------------------------------------------------------------------------------------------------
def _solve(chain, T, q0, what: str) -> np.ndarray:
    q, ok = chain.ik_nearest(T, q0)
    if not np.all(ok):
        i = int(np.argmin(ok))
        raise ValueError(f"speed/path not feasible for this model: no admissible {what} IK solution at "
                         f"sample {i} (joint limits or reach); turns tighter than about 1 m radius or speeds "
                         "near the top of the range can need more than the joints allow: use a larger Path "
                         "corner_radius, fewer sharp waypoints or a lower speed")
    return q


def walk(model: HumanModel, speed, steps, samples_per_step=50, path=None, *, symmetric=None) -> Motion:
    """Generate a walk: Boulic's laws planned in Cartesian space, limbs by closed-form IK (Section 4).

    Parameters
    ----------
    model : HumanModel
    speed : float
        Walking speed in m/s, in ``speed_range(model)`` (normalised speed v / Ht in ``RV_RANGE``, Ht =
        ``model.hip_height``, floor to hip joint centre). Used on the default path and on a path without
        speeds; a path's own speeds take precedence (they are checked against the same range).
    steps : int >= 1
        Number of steps (half cycles). The walk starts at a right heel strike in steady gait.
    samples_per_step : int >= 2
        Frames per step; frames are uniform in gait phase, so one step is exactly ``samples_per_step``
        frames (times are uniform too unless the speed changes). F = steps * samples_per_step + 1 frames
        (the end frame, the heel strike closing the last step, is included).
    path : Path, optional
        Default: straight along +Wx from the origin.
    symmetric : bool, optional
        Solve only the right leg and arm and derive the left ones by the half-cycle shift and
        ``mirror_joints`` (Sections 3.2, 3.3). Default: True exactly for uniform straight walking; True on
        other paths raises ValueError (the symmetry does not hold there).

    Returns
    -------
    Motion
        ``meta`` holds speed_m_s, height_m, leg_height_m (Ht), rv, cycle_s, stride_m, step_m,
        cadence_steps_per_min, stance_fraction, double_support_fraction (Boulic's values at the start of
        the walk), pelvis_height_min_m / pelvis_height_max_m (height of {B} over the walk), symmetric (the
        symmetry shortcut was used), uniform_time, steps, samples_per_step; all plain Python scalars.

    Raises
    ------
    ValueError
        Naming ``model``, ``speed`` (with the allowed range in m/s), ``steps``, ``samples_per_step``,
        ``path`` / ``speeds`` or ``symmetric``; or if a pose is infeasible for the model.
    """
    if not isinstance(model, HumanModel):
        raise ValueError(f"model must be a walker.HumanModel, got {type(model).__name__}")
    lo, hi = speed_range(model)
    speed = check_range(speed, lo, hi, "speed", unit=f"m/s (rv {RV_RANGE[0]:g}-{RV_RANGE[1]:g} times "
                        f"Ht = {model.hip_height:.3f} m for this model)")
    steps = check_int(steps, 1, "steps", hi=100_000)
    sps = check_int(samples_per_step, 2, "samples_per_step", hi=100_000)
    if path is None:
        path = Path.straight()
    elif not isinstance(path, Path):
        raise ValueError(f"path must be a walker.Path or None, got {type(path).__name__}")
    if path.speeds is not None:
        bad = (path.speeds < lo) | (path.speeds > hi)
        if np.any(bad):
            raise ValueError(f"path speeds must be in [{lo:.3f}, {hi:.3f}] m/s for this model, got "
                             f"{path.speeds[bad][0]:g}")
    uniform_straight = path.is_straight and path.is_uniform
    if symmetric is None:
        symmetric = uniform_straight
    elif not isinstance(symmetric, bool):
        raise ValueError(f"symmetric must be True, False or None, got {symmetric!r}")
    elif symmetric and not uniform_straight:
        raise ValueError("symmetric must be False or None on a path with turns or speed changes")

    plan = _Plan(model, path, speed, steps)
    F = steps * sps + 1
    n_cyc = 2 * sps
    phi = np.arange(F) / n_cyc
    q0 = model.standing_joints()
    R6_rest = model.right_arm.fk(q0["right_arm"])[:3, :3]
    arcs = arm_arcs(model.right_arm)
    # The height of {B} on a fixed phase grid (independent of the sampling; periodic for uniform straight
    # walking), interpolated C1 (cubic Hermite, central-difference slopes) to any phase.
    n_grid = HEIGHT_GRID_PER_CYCLE
    if uniform_straight:
        # the two steps of a cycle mirror each other: plan the first and repeat it
        half = plan.height(np.arange(n_grid // 2) / n_grid)
        plan.height_fn = grid_interpolant(0.0, n_grid, np.concatenate([half, half]), periodic=True)
        phi_c = np.arange(n_cyc) / n_cyc
        T_B_c, qb_c, psi_c = plan.body(phi_c)
        height = plan.height_fn(phi)
    else:
        g0 = -1.0
        grid = g0 + np.arange(int(np.ceil((phi[-1] + 2.5) * n_grid)) + 1) / n_grid
        plan.height_fn = grid_interpolant(g0, n_grid, plan.height(grid), periodic=False)
        height = plan.height_fn(phi)

    if symmetric:
        # Uniform straight walking is periodic up to a translation by one stride per cycle: solve the right
        # leg and arm over one cycle, take the left ones from the half-cycle shift and the mirror
        # (Sections 3.2, 3.3), pose the figure over that cycle and repeat it along the path.
        T_F_c, lab_c, _ = plan.foot("right", phi_c)
        T6 = inverse(T_B_c @ model.leg_base("right", qb_c)) @ T_F_c @ inverse(model.foot_tool)
        q_leg_c = _solve(model.right_leg, T6, q0["right_leg"], "right leg")
        T_A_c = hand_targets(arcs, R6_rest, phi_c, plan.rv_at_phi(phi_c))
        q_arm_c = _solve(model.right_arm, T_A_c, q0["right_arm"], "right arm")
        half = (np.arange(n_cyc) + sps) % n_cyc
        R_back_c = T_B_c[..., :3, :3] @ model.back_frame(qb_c)[..., :3, :3]
        # The mirror wraps to (-pi, pi]; the left windows may straddle pi (cos q6 < 0 for the left leg).
        q_left_leg = model.left_leg.in_window(model.right_leg.mirror_joints(q_leg_c[half]))
        q_left_arm = model.left_arm.in_window(model.right_arm.mirror_joints(q_arm_c[half]))
        joints_c = {"right_leg": q_leg_c, "left_leg": q_left_leg,
                    "right_arm": q_arm_c, "left_arm": q_left_arm,
                    "body": qb_c, "head": head_joints(R_back_c, psi_c)}
        centers_c, rotations_c = model.segment_poses(joints_c, T_B_c)
        idx = np.arange(F) % n_cyc
        _, heading = path.pose_at(0.0)
        shift = (np.arange(F) // n_cyc)[:, None] * (plan.s_of_phi(1.0) * np.array([np.cos(heading),
                                                                                      np.sin(heading), 0.0]))
        joints = {k: v[idx] for k, v in joints_c.items()}
        T_B2W = T_B_c[idx]
        T_B2W[..., :3, 3] += shift
        centers = centers_c[idx] + shift[:, None, :]
        rotations = rotations_c[idx]
        phase = {"right": lab_c[idx], "left": lab_c[half][idx]}
    else:
        T_B2W, q_body, psi = plan.body(phi)
        T_B2W[..., 2, 3] = height
        feet = {side: plan.foot(side, phi) for side in ("right", "left")}
        joints, phase = {}, {}
        rv = plan.rv_at_phi(phi)
        for side in ("right", "left"):
            T6 = inverse(T_B2W @ model.leg_base(side, q_body)) @ feet[side][0] @ inverse(model.foot_tool)
            leg = model.right_leg if side == "right" else model.left_leg
            joints[f"{side}_leg"] = _solve(leg, T6, q0[f"{side}_leg"], f"{side} leg")
            arm = model.right_arm if side == "right" else model.left_arm
            T_A = hand_targets(arcs, R6_rest, phi if side == "right" else phi - 0.5, rv)
            if side == "left":
                T_A = mirror_frame(T_A)  # the mirror image in the left arm's (mirrored) base
            joints[f"{side}_arm"] = _solve(arm, T_A, q0[f"{side}_arm"], f"{side} arm")
            phase[side] = feet[side][1]
        R_back = T_B2W[..., :3, :3] @ model.back_frame(q_body)[..., :3, :3]
        joints["body"] = q_body
        joints["head"] = head_joints(R_back, psi)
        centers, rotations = model.segment_poses(joints, T_B2W)
    contact = {side: phase[side] < 3 for side in ("right", "left")}
    times = plan.time_of_phi(phi)

    rv0 = float(plan.rv_at_phi(0.0))
    laws = cycle_laws(rv0)
    v0 = float(plan.speed_at_phi(0.0))
    stride = float(laws.rel_stride) * model.hip_height
    meta = {
        "speed_m_s": v0, "height_m": model.height, "leg_height_m": model.hip_height, "rv": rv0,
        "cycle_s": float(laws.cycle_s), "stride_m": stride, "step_m": stride / 2,
        "cadence_steps_per_min": 120.0 / float(laws.cycle_s),
        "stance_fraction": float(laws.stance_fraction),
        "double_support_fraction": float(laws.double_support_fraction),
        "pelvis_height_min_m": float(height.min()), "pelvis_height_max_m": float(height.max()),
        "symmetric": bool(symmetric),
        "uniform_time": bool(path.is_uniform),
        "steps": steps, "samples_per_step": sps,
    }
    return Motion(times=times, segments=SEGMENTS, centers=centers, semi_axes=model.semi_axes,
                  rotations=rotations, joints=joints, body=T_B2W, phase=phase, contact=contact,
                  anchors=model.anchors, meta=meta)
