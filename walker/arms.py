"""Arm swing of Section 4.1 (Figure 10): the hand's two circular arcs in the arm base frame {A}.

The hand (the elbow chain's tool point, L3 beyond the wrist centre) first follows an arc of radius R1 about
the shoulder with the arm almost stretched (behind the body, at most 30 deg), then an arc of radius R2 about
the middle of the upper arm (in front, the elbow bending, 30-45 deg). We take R2 = R1 - L1/2, so the two
arcs touch at the lowest point (both centres lie on the vertical through the shoulder) and the range
L1 + L2 < R1 < L1 + L2 + L3 of the paper maps exactly onto L1/2 + L2 < R2 < L1/2 + L2 + L3.

Timing and amplitude follow Boulic et al. (1990) (``shoulder_swing``): most extended at the same-side heel
strike, most flexed half a cycle later, so each arm swings with the opposite leg.
{A} (Section 3.3): origin at the shoulder joint centre, x0 up, z0 forward (y0 = z0 x x0 points to the right
for the right arm). Lengths in metres, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._geometry import rot_y

__all__ = ["ArmArcs", "arm_arcs", "hand_targets", "shoulder_swing"]

#: Elbow flexion with the hand at the lowest point of the arcs (Boulic's minimum elbow flexion is
#: 11-13 deg at normal speeds, Boulic et al. 1990 as transcribed by Chen 2011).
ELBOW_MIN_RAD = np.deg2rad(12.0)


@dataclass(frozen=True)
class ArmArcs:
    """Radii of the two arcs of Figure 10 for an elbow chain with lengths L1, L2, L3 (metres).

    Attributes
    ----------
    R1 : radius about the shoulder, chosen so that with the hand in line with the forearm the elbow is
        flexed by ``ELBOW_MIN_RAD`` at the lowest point (then L1 + L2 < R1 < L1 + L2 + L3).
    R2 : radius about the middle of the upper arm, R1 - L1/2.
    """

    L1: float
    L2: float
    L3: float
    R1: float = field(init=False)
    R2: float = field(init=False)

    def __post_init__(self):
        r1 = self.L3 + float(np.sqrt(self.L1 ** 2 + self.L2 ** 2 + 2 * self.L1 * self.L2 * np.cos(ELBOW_MIN_RAD)))
        object.__setattr__(self, "R1", r1)
        object.__setattr__(self, "R2", r1 - self.L1 / 2)


def arm_arcs(chain) -> ArmArcs:
    """The arc radii for an elbow chain (uses its L1, L2, L3)."""
    return ArmArcs(float(chain.L1), float(chain.L2), float(chain.L3))


def shoulder_swing(t, rv) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalised arm swing g(t) in [-1, 1] and the backward / forward arc angles for normalised speed rv.

    Parameters
    ----------
    t : array-like, normalised cycle time of the same-side leg (0 = its heel strike).
    rv : array-like, normalised speed v / Ht (1/s), broadcast with ``t``.

    Returns
    -------
    g : -cos(2 pi t): -1 fully back (same-side heel strike), +1 fully forward. This is the shape of Boulic's
        shoulder law 3 - As/2 - As cos(2 pi t) (As = 9.88 rv deg).
    back : the backward arc angle about the shoulder, radians: Boulic's maximum extension 1.5 As - 3 deg,
        at most 30 deg (Section 4.1).
    fwd : the forward arc angle about the mid upper arm, radians: 30 deg at rv = 0.5 growing to 45 deg at
        rv = 2.3 (the paper's 30-45 deg; Boulic's arc also grows with speed).
    """
    t = np.asarray(t, dtype=np.float64)
    rv = np.asarray(rv, dtype=np.float64)
    g = -np.cos(2 * np.pi * t)
    As = 9.88 * rv
    back = np.deg2rad(np.clip(1.5 * As - 3.0, 5.0, 30.0))
    fwd = np.deg2rad(30.0 + 15.0 * np.clip((rv - 0.5) / 1.8, 0.0, 1.0))
    return g, back, fwd


def hand_targets(arcs: ArmArcs, R6_rest: np.ndarray, t, rv, amplitude=1.0) -> np.ndarray:
    """Poses of the right arm's tool frame 6 in {A} along the two arcs, (..., 4, 4).

    Parameters
    ----------
    arcs : the radii (``arm_arcs``).
    R6_rest : (3, 3) orientation of frame 6 in {A} with the arm hanging (the standing pose); the hand is
        turned from it about y0 by the hand's angle, so it stays in line with the swing.
    t, rv : normalised cycle time (0 = same-side heel strike) and normalised speed, broadcast together.
    amplitude : 0-1, broadcast with t: scales the swing g (0: the arm hangs as in standing).

    Notes
    -----
    With g = -cos(2 pi t), the hand's angle from the downward vertical is a = back * g behind (g < 0, arc
    about the shoulder, radius R1) and b = k g + (fwd - k) g^2 in front (arc about the mid upper arm, radius
    R2), with k = back R1 / R2 so that the hand's speed is continuous where the arcs meet. The hand's
    orientation angle follows back * g behind and back * g + (fwd - back) g^2 in front (C1 at g = 0).
    """
    g, back, fwd = shoulder_swing(t, rv)
    g = g * amplitude
    k = back * arcs.R1 / arcs.R2
    behind = g < 0
    angle = np.where(behind, back * g, k * g + np.maximum(fwd - k, 0.0) * g * g)
    turn = np.where(behind, back * g, back * g + (fwd - back) * g * g)
    radius = np.where(behind, arcs.R1, arcs.R2)
    centre_x = np.where(behind, 0.0, -arcs.L1 / 2)  # the mid upper arm hangs L1/2 below the shoulder
    shape = np.broadcast_shapes(g.shape, np.shape(back))
    T = np.zeros(shape + (4, 4))
    T[..., 0, 3] = centre_x - radius * np.cos(angle)  # x0 up
    T[..., 2, 3] = radius * np.sin(angle)  # z0 forward
    T[..., :3, :3] = rot_y(turn) @ np.asarray(R6_rest, dtype=np.float64)
    T[..., 3, 3] = 1.0
    return T
