"""Task-level walking (Section 4): Boulic's walking laws planned in Cartesian space, the limbs by closed-form IK.

The walk is planned at the task level (Sections 1, 4.2) and the limbs follow by inverse kinematics. One
concept per module, imports in this order only:

- ``boulic`` -- Boulic, Magnenat-Thalmann & Thalmann (1990): cycle length and duration, stance and double
  support from the normalised speed; the pelvis' translations and rotations, the thorax torsion and the
  sagittal joint curves over the normalised cycle time.
- ``transitions`` -- starting from and stopping into quiet standing: the speed envelope, the low-speed
  amplitude of the swinging motions.
- ``progression`` -- gait phase <-> arc length <-> time along the path (exactly linear at one speed).
- ``pelvis`` -- the body frame {B}, the body joints (waist yaw and pitch, back yaw) and the head joints;
  Boulic's pelvic torsion and list capped at the adult amplitudes.
- ``knee`` -- the stance legs' knee targets (loading response, convex push-off), from adult norms.
- ``foot_roll`` -- the foot ellipsoid rolling without slip; the push-off pivot on curves.
- ``footprints`` -- where each foot is put down (at the step width, toeing out), and each stance's timing.
- ``leg_reach`` -- thigh and shank as a two-link chain: reach, knee angle, highest hip.
- ``stance`` -- the stance foot: heel strike roll, foot flat, push-off heel rise (solved from the knee).
- ``pelvis_height`` -- the height of {B} planned from the stance legs (not Boulic's vertical law).
- ``swing`` -- the swing foot from the norms' thigh, knee and ankle curves, joined to the stance poses, with
  toe clearance.
- ``feet`` -- the per-frame foot track and its four leg phases (``PHASES``).
- ``plan`` -- all of the above for one walk, built in that order.
- ``limbs`` -- the four limbs by ``ik_nearest``: legs on the feet, arms on Figure 10's arcs.
- ``symmetry`` -- Sections 3.2-3.3: only the right limbs solved, the left ones by the half-cycle mirror.
- ``walk`` -- :func:`walk` itself.

Glossary (the symbols of Boulic's paper, and the planner's own):

- rv: Boulic's normalised speed RV = v / Ht, in 1/s (leg heights per second); u_c = (rv - 1.3) / 1.7 (at
  least 0), the progress into his regime c.
- Ht: Boulic's leg height, here ``HumanModel.hip_height`` (floor to hip joint centre).
- RLc = 1.346 sqrt(rv): the stride in units of Ht; Dc, Ds, Db: cycle, stance (support) and swing (balance)
  durations, seconds; A1, A2: the amplitudes of the pelvic tilt and list (degrees).
- phi: the global gait phase in right-leg cycles: phi = k at the right foot's k-th heel strike, k + 1/2 at
  the left foot's (``footprints.PHASE_OFFSET``); j: the step index, step j spanning phi in [j/2, (j+1)/2).
- t: a foot's normalised cycle time, 0 at its heel strike, 1 at the next; u: progress through a phase.
- t_toe_off (Boulic's Ds / Dc): when a stance ends; t_heel_off: when its push-off knee target starts to
  rise (the heel then lifts where that target exceeds the flat foot's knee, shortly after).
- heel_strike_toe_up_rad: the foot's toe-up angle at heel strike. Pitches are toe down positive.
- stance k: a foot's k-th stance; "own" stance: the one a foot is in at phi (used for its push-off cap).
- psi, heading: the walking direction, radians from Wx; list: the pelvis' roll about the walking direction.
- {W} world (z up, floor z = 0), {B} body, {L} leg base, {A} arm base, {F} foot (origin at the toe tip);
  T_B2W is the pose of {B} in {W}; q_body = (waist yaw, waist pitch, back yaw).

Sign conventions chosen here (the transcriptions' axes are not documented): the pelvis shifts over the
stance leg, its forward speed is lowest at mid-stance (inverted pendulum), the hip of the swing leg turns
forward (waist yaw > 0 at the right heel strike, so the right hip is forward), the thorax counter-rotates,
the pelvis and trunk tilt forward and back by A1 about the standing posture (Boulic's tilt less its mean),
and the pelvis drops on the swing side.

Units: metres, seconds, radians (degrees only inside the tabulated laws).
"""

from .._curves import pchip_periodic  # public here since the gait was one module
from .boulic import (RV_RANGE, CycleLaws, cycle_laws, pelvis_rotation, pelvis_translation, sagittal_angles,
                     speed_range, thorax_torsion)
from .feet import PHASES
from .knee import KNEE_MIN_FLEXION_RAD, push_off_knee, stance_knee
from .walk import min_steps, walk

__all__ = [
    "PHASES", "RV_RANGE", "KNEE_MIN_FLEXION_RAD", "CycleLaws", "speed_range", "cycle_laws", "pelvis_translation",
    "pelvis_rotation", "thorax_torsion", "sagittal_angles", "pchip_periodic", "stance_knee", "push_off_knee",
    "walk", "min_steps",
]
