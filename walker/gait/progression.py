"""Progression along the path: gait phase <-> arc length <-> time (Section 4.2).

The global phase phi counts right-leg cycles (phi = k at the k-th right heel strike). Along the path the phase
advances by one cycle per stride of the local speed (Boulic's RLc Ht) and time by ds / v, so on a path with
speed changes step length and duration follow the speed. A walk at one speed is exactly linear, s = phi x
stride and time = phi x Dc, which makes its figure periodic to the last bit (the symmetry shortcut relies on
it). Metres, seconds, m/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..path import Path
from .boulic import cycle_laws

__all__ = ["Progression"]

#: Arc-length spacing of the phase and time tables of a walk with speed changes (trapezoidal integration of
#: dphi/ds = 1 / stride and dt/ds = 1 / v; the speed changes over metres, so 5 mm resolves it).
TABLE_SPACING_M = 0.005

#: The tables reach this many cycles before the start and after the end of the walk, where the planner
#: looks for the previous and next footprints.
TABLE_MARGIN_CYCLES = 3


@dataclass(frozen=True, eq=False)
class Progression:
    """Phase phi <-> arc length s (metres) <-> time (seconds) along ``path``; build with :meth:`along`.

    Attributes
    ----------
    path : the Path walked.
    speed_m_s : the walk's speed, used where the path has no speeds of its own.
    leg_height_m : Ht, Boulic's leg height (``HumanModel.hip_height``).
    uniform : True when the speed never changes: then s and time are exactly linear in phi.
    s_table_m, phi_table, time_table_s : the integrated tables (used when not ``uniform``): metres, cycles,
        seconds; phi = 0 and time = 0 at s = 0 (read-only).
    stride_m, cycle_s : stride and cycle duration at the start of the walk.
    """

    path: Path
    speed_m_s: float
    leg_height_m: float
    uniform: bool
    s_table_m: np.ndarray
    phi_table: np.ndarray
    time_table_s: np.ndarray
    stride_m: float
    cycle_s: float

    @classmethod
    def along(cls, path: Path, speed_m_s: float, leg_height_m: float, steps: int) -> "Progression":
        """The progression of a walk of ``steps`` steps on ``path`` for a leg height of ``leg_height_m``."""
        sp = path.speeds if path.speeds is not None else np.array([speed_m_s])
        v_hi, v_lo = float(np.max(sp)), float(np.min(sp))
        stride = lambda v: cycle_laws(v / leg_height_m).rel_stride * leg_height_m  # noqa: E731
        s_max = (steps / 2 + TABLE_MARGIN_CYCLES) * float(stride(v_hi)) + 2 * path.transition_m
        s_min = -TABLE_MARGIN_CYCLES * float(stride(v_lo))
        n = int(np.ceil((s_max - s_min) / TABLE_SPACING_M)) + 1
        s = np.linspace(s_min, s_max, n)
        i0 = int(np.searchsorted(s, 0.0))
        s = np.insert(s, i0, 0.0) if s[i0] != 0.0 else s
        v = path.speed_at(s, speed_m_s)
        ds = np.diff(s)
        dphi, dtime = 1.0 / stride(v), 1.0 / v
        phi = np.concatenate([[0.0], np.cumsum(0.5 * (dphi[1:] + dphi[:-1]) * ds)])
        tim = np.concatenate([[0.0], np.cumsum(0.5 * (dtime[1:] + dtime[:-1]) * ds)])
        i0 = int(np.searchsorted(s, 0.0))
        v0 = float(path.speed_at(0.0, speed_m_s))
        phi, tim = phi - phi[i0], tim - tim[i0]
        for table in (s, phi, tim):
            table.setflags(write=False)
        return cls(path=path, speed_m_s=float(speed_m_s), leg_height_m=float(leg_height_m),
                   uniform=path.is_uniform, s_table_m=s, phi_table=phi, time_table_s=tim,
                   stride_m=float(stride(v0)), cycle_s=float(cycle_laws(v0 / leg_height_m).cycle_s))

    def s_of_phi(self, phi) -> np.ndarray:
        """Arc length (metres) at phases phi (...)."""
        phi = np.asarray(phi, dtype=np.float64)
        if self.uniform:
            return phi * self.stride_m
        return np.interp(phi, self.phi_table, self.s_table_m)

    def time_of_phi(self, phi) -> np.ndarray:
        """Time (seconds) at phases phi (...)."""
        phi = np.asarray(phi, dtype=np.float64)
        if self.uniform:
            return phi * self.cycle_s
        return np.interp(phi, self.phi_table, self.time_table_s)

    def speed_at_phi(self, phi) -> np.ndarray:
        """Walking speed (m/s) at phases phi (...)."""
        return self.path.speed_at(self.s_of_phi(phi), self.speed_m_s)

    def rv_at_phi(self, phi) -> np.ndarray:
        """Boulic's normalised speed rv = v / Ht (1/s) at phases phi (...)."""
        return self.speed_at_phi(phi) / self.leg_height_m

    def heading_at_phi(self, phi) -> np.ndarray:
        """Heading of the path (radians from Wx) at phases phi (...)."""
        return self.path.pose_at(self.s_of_phi(phi))[1]
