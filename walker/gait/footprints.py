"""Where each foot is put down, and the timing of each stance (Section 4.1).

Stance k of a foot starts at its k-th heel strike: global phase phi = k (right foot) or k + 1/2 (left foot).
For every stance the plan fixes, once: Boulic's speed of that cycle, its toe-off time (Boulic's Ds / Dc),
the time the push-off knee starts to rise (heel off), the toe-up pitch of the foot at heel strike, and the
footprint: the floor point under the flat foot ellipsoid and its heading. The ankles are ``STEP_WIDTH_PER_M``
of stature apart across the path's centre line, and each foot toes out by ``TOE_OUT_RAD``; the flat foot's
ankle is under the hip's mean track at t = ``t_over_ankle(rv)`` of the stance.

Times are normalised cycle times of the foot (t = 0 at its heel strike); metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .boulic import cycle_laws, sagittal_angles
from .foot_roll import FootRoll
from .progression import Progression
from .transitions import low_speed_amplitude

__all__ = ["Footprints", "t_over_ankle", "PHASE_OFFSET", "T_FOOT_FLAT", "HEEL_STRIKE_PITCH_MAX_RAD", "STEP_WIDTH_PER_M",
           "TOE_OUT_RAD"]

#: Global phase of each foot's heel strike within a cycle: the left foot half a cycle after the right.
PHASE_OFFSET: Mapping[str, float] = MappingProxyType({"right": 0.0, "left": 0.5})

#: End of the heel-strike phase (foot flat): Boulic's ankle control point at 8 % (norm 8-12 %).
T_FOOT_FLAT = 0.08

#: Stance time at which the flat foot's ankle lies below the hip's mean track (places the footprints), and
#: its growth per unit rv above rv = T_OVER_ANKLE_RV. Early enough that the landing leg is not too steep at
#: heel strike (the pelvis would have to drop before it), later at long strides so the trailing foot keeps
#: its reach at toe off.
T_OVER_ANKLE = 0.2
T_OVER_ANKLE_SLOPE = 0.025
T_OVER_ANKLE_RV = 1.5  # 1/s

#: Horizontal lead of the hip over the flat foot's ankle at which the push-off knee target starts to rise,
#: in units of Ht (~12 deg of shank lean).
HEEL_OFF_LEAD = 0.17

#: Least time the foot stays flat between foot flat and heel off (normalised cycle time).
MIN_FLAT_FOOT_T = 0.1

#: Distance between the two feet's ankle centres across the walking direction, per metre of stature: heel
#: centres 0.07-0.10 m apart at 1.5-1.95 m with the toe-out below (adult step width 0.07-0.12 m, Perry &
#: Burnfield 2010).
STEP_WIDTH_PER_M = 0.06

#: Toe-out of each foot from the walking direction (adult foot progression -5 to -10 deg through stance).
TOE_OUT_RAD = np.deg2rad(7.0)

#: A stance down at a standing hold keeps its heel down this long after it (normalised cycle time).
HOLD_HEEL_MARGIN = 0.02

#: Largest toe-up foot pitch at heel strike (clinical foot-floor angles at initial contact are 15-25 deg).
HEEL_STRIKE_PITCH_MAX_RAD = np.deg2rad(22.0)


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only float64 copy of ``a``."""
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


def t_over_ankle(rv) -> np.ndarray:
    """Stance time at which the flat foot's ankle lies below the hip's mean track: T_OVER_ANKLE, later
    above T_OVER_ANKLE_RV by T_OVER_ANKLE_SLOPE per unit rv (long strides: the trailing foot nearer)."""
    rv = np.asarray(rv, dtype=np.float64)
    return T_OVER_ANKLE + T_OVER_ANKLE_SLOPE * np.clip(rv - T_OVER_ANKLE_RV, 0.0, None)


def _transition_footprints(progression: Progression, phi_hs, rv, t_over, t_toe_off) -> np.ndarray:
    """Arc length (metres) of the footprints of a walk from or into standing, for heel strikes at phi_hs of
    stances of speed rv (their t_over_ankle t_over, toe off t_toe_off).

    The steady place is t_over ahead of the hip at heel strike at the path's speed; elsewhere a foot goes
    half way between it and t_over ahead of where the hip actually is at t_over (the same place at a steady
    speed). Speeding up from standing, a foot goes no further than the speed at its heel strike carries the
    hip by t_over, nor than leaves its stance's distance behind the hip at toe off (so the first step is
    short and the trailing leg not cramped), and never behind the hip at heel strike (so the feet start side
    by side). Slowing down into standing, no foot goes beyond where the walk comes to rest (so they end side
    by side).
    """
    env, ht = progression.envelope, progression.leg_height_m
    s_hs = progression.s_of_phi(phi_hs)
    stride_ss = cycle_laws(progression.path.speed_at(s_hs, progression.speed_m_s) / ht).rel_stride * ht
    # slowing down, the steady place alone is too far for the trailing leg at the next heel strike, the
    # actual hip's alone too near for the landing leg
    s = 0.5 * (s_hs + stride_ss * t_over + progression.s_of_phi(phi_hs + t_over))
    if env.start:
        stride_hs = cycle_laws(progression.rv_at_phi(phi_hs)).rel_stride * ht
        behind = progression.s_of_phi(phi_hs + t_toe_off) - cycle_laws(rv).rel_stride * ht * (t_toe_off - t_over)
        early = np.maximum(s_hs, np.minimum(s_hs + stride_hs * t_over, behind))
        s = np.where(phi_hs < env.start_ramp_end, early, s)
    if env.stop:
        s = np.minimum(s, progression.s_of_phi(env.phi_end + 1.0))
    return s


@dataclass(frozen=True, eq=False)
class Footprints:
    """The stances ``first_cycle`` .. ``first_cycle + K - 1`` of one foot; build with :meth:`plan`.

    Attributes
    ----------
    side : "right" or "left".
    first_cycle : index k of the first stance held.
    rv : (K,) Boulic's normalised speed of each cycle (at its middle), 1/s.
    t_toe_off : (K,) toe-off time, Boulic's Ds / Dc at that speed.
    t_heel_off : (K,) time at which the push-off knee target starts to rise: the hip ``HEEL_OFF_LEAD`` Ht
        ahead of the flat foot's ankle, at least ``MIN_FLAT_FOOT_T`` after foot flat, at most 1 - toe off (so
        the knee's rise to toe off lasts at least the cycle's double support, 2 t_toe_off - 1); later where a
        standing hold needs the heel down.
    heel_strike_toe_up_rad : (K,) toe-up pitch of the foot at heel strike: Boulic's hip - knee + ankle angle at
        t = 0, at most ``HEEL_STRIKE_PITCH_MAX_RAD``, faded by ``low_speed_amplitude`` at the heel strike's
        speed (0 for a foot set down at rest); a walk's plan replaces it by the pitch that lands the ankle
        near neutral (``stance.neutral_heel_strike_pitch``, through :meth:`with_heel_strike_pitch`).
    contact_m : (K, 3) floor point under the flat foot ellipsoid, {W} metres.
    heading : (K,) the footprint's heading (the foot's long axis, toes out), radians from Wx.
    toe_out_yaw_rad : the foot's heading less the walking direction: -TOE_OUT_RAD for the right foot, +TOE_OUT_RAD
        for the left (both turned outwards).
    heel_strike_fade : (K,) the ``low_speed_amplitude`` factor of each heel strike's toe-up pitch (None: 1).
    """

    side: str
    first_cycle: int
    rv: np.ndarray
    t_toe_off: np.ndarray
    t_heel_off: np.ndarray
    heel_strike_toe_up_rad: np.ndarray
    contact_m: np.ndarray
    heading: np.ndarray
    toe_out_yaw_rad: float = 0.0
    heel_strike_fade: np.ndarray | None = None

    @classmethod
    def plan(cls, side: str, progression: Progression, step_width_m: float, foot_roll: FootRoll,
             cycles: range, toe_out_rad: float = TOE_OUT_RAD, holds: tuple[float, ...] = ()) -> "Footprints":
        """The stances ``cycles`` of foot ``side``, its ankle ``step_width_m`` from the other foot's across
        the walking direction, toeing out by ``toe_out_rad``. At the phases ``holds`` the figure stands still
        (``transitions``): a stance spanning one keeps its heel down until HOLD_HEEL_MARGIN after it."""
        off = PHASE_OFFSET[side]
        k = np.asarray(cycles, dtype=np.float64)
        rv = progression.rv_at_phi(k + off + 0.5)  # the cycle's speed at its middle
        laws = cycle_laws(rv)
        t_toe_off = laws.stance_fraction
        ang = sagittal_angles(0.0, rv, t_toe_off)
        pitch = np.minimum(ang[..., 0] - ang[..., 1] + ang[..., 2], HEEL_STRIKE_PITCH_MAX_RAD)
        fade = low_speed_amplitude(progression.rv_at_phi(k + off))
        pitch = pitch * fade  # a foot set down at rest is flat
        with np.errstate(divide="ignore"):
            lead = HEEL_OFF_LEAD / laws.rel_stride
        t_heel_off = np.clip(t_over_ankle(rv) + lead, T_FOOT_FLAT + MIN_FLAT_FOOT_T, 1.0 - t_toe_off)
        for h in holds:
            spans = (k + off <= h) & (h < k + off + 1.0)
            t_heel_off = np.where(spans, np.maximum(t_heel_off, h - (k + off) + HOLD_HEEL_MARGIN), t_heel_off)
        if progression.envelope is None:
            s = progression.s_of_phi(k + off + t_over_ankle(rv))
        else:
            s = _transition_footprints(progression, k + off, rv, t_over_ankle(rv), t_toe_off)
        xy, psi = progression.path.pose_at(s)
        left = np.stack([-np.sin(psi), np.cos(psi)], -1)
        sgn = -1.0 if side == "right" else 1.0
        ankle = xy + sgn * step_width_m / 2 * left
        back = foot_roll.ankle_m[0] - foot_roll.centre_m[0]  # the ankle relative to the ellipsoid centre
        contact = np.zeros(np.shape(psi) + (3,))
        yaw = psi + sgn * toe_out_rad
        contact[..., :2] = ankle - back * np.stack([np.cos(yaw), np.sin(yaw)], -1)
        return cls(side=side, first_cycle=int(cycles[0]), rv=_frozen(rv), t_toe_off=_frozen(t_toe_off),
                   t_heel_off=_frozen(t_heel_off), heel_strike_toe_up_rad=_frozen(pitch), contact_m=_frozen(contact),
                   heading=_frozen(yaw), toe_out_yaw_rad=float(sgn * toe_out_rad),
                   heel_strike_fade=_frozen(fade + 0 * k))

    def with_heel_strike_pitch(self, pitch) -> "Footprints":
        """These footprints with the toe-up heel-strike pitches ``pitch`` (K,) radians, faded by
        ``low_speed_amplitude`` as at planning (kept: the fade factor of each stance)."""
        fade = 1.0 if self.heel_strike_fade is None else self.heel_strike_fade
        return replace(self, heel_strike_toe_up_rad=_frozen(np.asarray(pitch) * fade))

    def _index(self, k) -> np.ndarray:
        i = np.asarray(k, dtype=np.float64).astype(np.int64) - self.first_cycle
        if i.size and (i.min() < 0 or i.max() >= len(self.rv)):
            raise IndexError(f"{self.side} stance {int(i.min()) + self.first_cycle}..{int(i.max()) + self.first_cycle}"
                             f" outside the planned {self.first_cycle}..{self.first_cycle + len(self.rv) - 1}")
        return i

    def timing(self, k) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rv, toe-off time, heel-off time, heel-strike pitch) of stances k (..., whole numbers)."""
        i = self._index(k)
        return self.rv[i], self.t_toe_off[i], self.t_heel_off[i], self.heel_strike_toe_up_rad[i]

    def at(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Flat-foot floor contact point (..., 3) and heading (...) of stances k (..., whole numbers)."""
        i = self._index(k)
        return self.contact_m[i], self.heading[i]
