"""Starting from and stopping into quiet standing: the walk's speed envelope and the low-speed amplitude.

A walk with ``start="standing"`` begins half a cycle before its first right heel strike (phase
``START_PHASE``): the left foot is down beside the right, both flat, the body still above them. The speed
is the path's speed times an envelope e(phi) that rises from 0 at ``START_RAMP_FROM`` to 1 a ramp later
(a smootherstep: speed and acceleration continuous; one cycle, longer for fast walks, ``ramp_cycles``),
while the cadence is the path's steady one. So the right foot first unloads (heel rise) as the body begins to
move, then takes a short first step (landing at phi = 0) and the left a longer second one; the gait is steady
after about two steps. A walk with ``stop="standing"`` is the mirror image: the envelope falls to 0 at
``phi_end + STOP_RAMP_TO``, and the last step (ending at phi_end) brings the trailing foot beside the other
(the closing step of gait termination). Adults reach a steady gait within the first step or two and stop
within about two (Breniere & Do 1986, J Biomech 19:1035; Jian, Winter, Ishac & Gilchrist 1993, Gait &
Posture 1:9).

Everything that swings with the gait fades with the normalised speed below Boulic's regime b
(``low_speed_amplitude``), so the standing figure has no loading-response knee, no toe-up heel strike and its
arms at its sides; at the walk's own speeds (rv >= ``RV_RANGE[0]``) nothing changes. Phases in right-leg
cycles (phi), times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._curves import smootherstep, smoothstep
from .boulic import RV_RANGE

__all__ = ["SpeedEnvelope", "low_speed_amplitude", "START_PHASE", "START_RAMP_FROM", "STOP_RAMP_TO",
           "RAMP_CYCLES_MIN", "RAMP_ACCEL_MAX_M_S2", "HOLD_S", "ENDS", "ramp_cycles"]

#: The allowed values of ``walk``'s ``start`` and ``stop``.
ENDS = ("steady", "standing")

#: Phase of the standing pose a walk from standing starts at: the left heel strike half a cycle before
#: the right's, which at zero speed puts the left foot down beside the right one.
START_PHASE = -0.5

#: The speed rises from 0 at this phase (relative to the first right heel strike, phi = 0) and falls to 0 at
#: this phase relative to the walk's end (phi_end = steps / 2), each over ``SpeedEnvelope.ramp_cycles``.
START_RAMP_FROM = -0.5
STOP_RAMP_TO = -0.1

#: Least duration of a ramp (cycles), and the largest acceleration of the body it allows (m/s^2):
#: a faster walk ramps over more cycles. Adults start and stop walking at about 1-2 m/s^2 (Jian et al. 1993).
RAMP_CYCLES_MIN = 1.0
RAMP_ACCEL_MAX_M_S2 = 2.0

#: Quiet standing held before a start and after a stop, seconds.
HOLD_S = 0.5


def low_speed_amplitude(rv) -> np.ndarray:
    """Amplitude (0-1) of the gait's swinging motions at normalised speed rv (1/s): a smoothstep from 0 at rest
    to 1 at ``RV_RANGE[0]`` (Boulic's regime a, below which his amplitudes also fade), 1 above."""
    return smoothstep(np.asarray(rv, dtype=np.float64) / RV_RANGE[0])


def ramp_cycles(speed_m_s: float, cycle_s: float) -> float:
    """Duration (cycles) of a start or stop ramp at a steady speed (m/s) and cycle duration (s): at least
    RAMP_CYCLES_MIN, longer where the smootherstep's peak acceleration, 1.875 v / (ramp x cycle), would exceed
    RAMP_ACCEL_MAX_M_S2."""
    return max(RAMP_CYCLES_MIN, 1.875 * speed_m_s / (cycle_s * RAMP_ACCEL_MAX_M_S2))


@dataclass(frozen=True)
class SpeedEnvelope:
    """The factor e(phi) in [0, 1] on the path's speed for a walk of ``steps`` steps (phi_end = steps / 2).

    Attributes
    ----------
    start, stop : True for "standing" at that end, False for "steady" (e = 1 there).
    phi_end : the walk's last phase, steps / 2.
    start_cycles, stop_cycles : the ramps' durations (``ramp_cycles``).
    """

    start: bool
    stop: bool
    phi_end: float
    start_cycles: float = RAMP_CYCLES_MIN
    stop_cycles: float = RAMP_CYCLES_MIN

    def __call__(self, phi) -> np.ndarray:
        phi = np.asarray(phi, dtype=np.float64)
        e = np.ones(phi.shape)
        if self.start:
            e = e * smootherstep((phi - START_RAMP_FROM) / self.start_cycles)
        if self.stop:
            e = e * (1.0 - smootherstep((phi - self.phi_end - STOP_RAMP_TO + self.stop_cycles) / self.stop_cycles))
        return np.clip(e, 0.0, 1.0)  # the polynomial rounds a hair past 1 near its end

    @property
    def min_steps(self) -> int:
        """The fewest steps for which the ramps do not overlap (a walk reaches its steady speed)."""
        lo = START_RAMP_FROM + self.start_cycles if self.start else 0.0
        hi = STOP_RAMP_TO - self.stop_cycles if self.stop else 0.0  # relative to phi_end
        return max(1, int(np.ceil(2.0 * (lo - hi) - 1e-9)))

    @property
    def start_ramp_end(self) -> float:
        """The phase by which a start has reached the steady speed."""
        return START_RAMP_FROM + self.start_cycles

    @property
    def phi_first(self) -> float:
        """The phase of the walk's first planned frame: START_PHASE from standing, else 0."""
        return START_PHASE if self.start else 0.0

    @property
    def holds(self) -> tuple[float, ...]:
        """Phases at which the figure stands still (the first frame of a start, the last of a stop)."""
        return ((START_PHASE,) if self.start else ()) + ((self.phi_end,) if self.stop else ())
