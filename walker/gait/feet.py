"""The per-frame track of a foot: its pose, its leg phase of Section 4.1 and whether it touches the floor.

A foot's local phase is phi (right foot) or phi - 1/2 (left foot) of the global phase; its stance index
k = floor(local phase) and normalised time t = local phase - k. Phases (labels 0..3, ``PHASES``): heel
strike until foot flat (none for a foot set down flat, at rest), foot flat, push-off while the heel is up
(until toe off), swing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .footprints import PHASE_OFFSET, T_FOOT_FLAT
from .stance import Stance
from .swing import Swing

__all__ = ["PHASES", "FootTrack"]

#: The four leg phases of Section 4.1, in label order 0..3.
PHASES = ("heel_strike", "foot_flat", "push_off", "swing")


@dataclass(frozen=True, eq=False)
class FootTrack:
    """Stance and swing of one foot, joined over the gait phase."""

    stance: Stance
    swing: Swing

    def at(self, phi) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Foot poses T_F2W (..., 4, 4), phase labels (...) int and floor contact (...) bool at global phases
        phi (...)."""
        phi = np.asarray(phi, dtype=np.float64)
        local = phi - PHASE_OFFSET[self.stance.side]
        k = np.floor(local)
        t = local - k
        t_toe_off = self.stance.footprints.timing(k)[1]
        T_st, push = self.stance.solve(k, np.minimum(t, t_toe_off))
        rolling = self.stance.footprints.timing(k)[3] > 0.0  # a foot set down flat (at rest) has no heel strike
        label = np.where((t < T_FOOT_FLAT) & rolling, 0, np.where(t >= t_toe_off, 3, np.where(push, 2, 1)))
        T = np.where((label < 3)[..., None, None], T_st, self.swing.pose(k, np.maximum(t, t_toe_off)))
        return T, label, label < 3
