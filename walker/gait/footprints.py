"""Where each foot is put down, and the timing of each stance (Section 4.1).

Stance k of a foot starts at its k-th heel strike: global phase phi = k (right foot) or k + 1/2 (left foot).
For every stance the plan fixes, once: Boulic's speed of that cycle, its toe-off time (Boulic's Ds / Dc),
the time the push-off knee starts to rise (heel off), the toe-up pitch of the foot at heel strike, and the
footprint: the floor point under the flat foot ellipsoid and its heading. Footprints lie half the hip width
to the side of the path's centre line (the feet under the hip joint centres), where the flat foot's ankle
is under the hip's mean track at t = ``t_over_ankle(rv)`` of the stance.

Times are normalised cycle times of the foot (t = 0 at its heel strike); metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .boulic import cycle_laws, sagittal_angles
from .foot_roll import FootRoll
from .progression import Progression

__all__ = ["Footprints", "t_over_ankle", "PHASE_OFFSET", "T_FOOT_FLAT", "HEEL_STRIKE_PITCH_MAX_RAD"]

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

#: Largest toe-up foot pitch at heel strike (clinical foot-floor angles at initial contact are 15-25 deg).
HEEL_STRIKE_PITCH_MAX_RAD = np.deg2rad(15.0)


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
        the knee's rise to toe off lasts at least the cycle's double support, 2 t_toe_off - 1).
    heel_strike_toe_up_rad : (K,) toe-up pitch of the foot at heel strike: Boulic's hip - knee + ankle angle at
        t = 0, at most ``HEEL_STRIKE_PITCH_MAX_RAD``.
    contact_m : (K, 3) floor point under the flat foot ellipsoid, {W} metres.
    heading : (K,) the footprint's heading, radians from Wx.
    """

    side: str
    first_cycle: int
    rv: np.ndarray
    t_toe_off: np.ndarray
    t_heel_off: np.ndarray
    heel_strike_toe_up_rad: np.ndarray
    contact_m: np.ndarray
    heading: np.ndarray

    @classmethod
    def plan(cls, side: str, progression: Progression, step_width_m: float, foot_roll: FootRoll,
             cycles: range) -> "Footprints":
        """The stances ``cycles`` of foot ``side``, ``step_width_m`` apart from the other foot's."""
        off = PHASE_OFFSET[side]
        k = np.asarray(cycles, dtype=np.float64)
        rv = progression.rv_at_phi(k + off + 0.5)  # the cycle's speed at its middle
        laws = cycle_laws(rv)
        t_toe_off = laws.stance_fraction
        ang = sagittal_angles(0.0, rv, t_toe_off)
        pitch = np.minimum(ang[..., 0] - ang[..., 1] + ang[..., 2], HEEL_STRIKE_PITCH_MAX_RAD)
        t_heel_off = np.clip(t_over_ankle(rv) + HEEL_OFF_LEAD / laws.rel_stride, T_FOOT_FLAT + MIN_FLAT_FOOT_T,
                       1.0 - t_toe_off)
        xy, psi = progression.path.pose_at(progression.s_of_phi(k + off + t_over_ankle(rv)))
        left = np.stack([-np.sin(psi), np.cos(psi)], -1)
        sgn = -1.0 if side == "right" else 1.0
        ankle = xy + sgn * step_width_m / 2 * left
        back = foot_roll.ankle_m[0] - foot_roll.centre_m[0]  # the ankle relative to the ellipsoid centre
        contact = np.zeros(np.shape(psi) + (3,))
        contact[..., :2] = ankle - back * np.stack([np.cos(psi), np.sin(psi)], -1)
        return cls(side=side, first_cycle=int(cycles[0]), rv=_frozen(rv), t_toe_off=_frozen(t_toe_off),
                   t_heel_off=_frozen(t_heel_off), heel_strike_toe_up_rad=_frozen(pitch), contact_m=_frozen(contact),
                   heading=_frozen(psi))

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
