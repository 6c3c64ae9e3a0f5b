"""Clinical gait angles of a Motion, as a gait lab reports them (the conventions of Vicon's Plug-in Gait).

Segments get anatomical frames with x anterior, y to the left and z up (proximal) in quiet standing:

- the pelvis: the waist ellipsoid's frame tilted anteriorly by ``STANDING_PELVIC_TILT_DEG``. The waist is
  level in standing, while the clinical pelvis is the marker-defined ASIS-PSIS one, whose line lies about
  12 deg below the horizontal in quiet standing (Preece et al. 2008, J Man Manip Ther 16:113: 13 +- 5 deg
  over 30 pelves in the anatomical position; most of 120 standing adults tilt anteriorly, Herrington 2011,
  Man Ther 16:646);
- thigh and shank: z from the distal joint to the proximal one, y along the knee axis pointing left;
- the foot: the foot frame {F} (x along the sole to the toes, z up from the sole);
- the progression frame: x along the walking direction ({B}'s heading), z up.

Angles are Cardan angles of the distal segment in the proximal one, flexion about the lateral axis first,
then ab/adduction about the (rotated) anterior axis, then rotation about the long axis (YXZ); the ankle
YZX. Pelvis and foot progression are taken in the progression frame, the hip in the pelvis, the knee in the
thigh, the ankle in the shank (0 in quiet standing). The left side is computed on the motion mirrored
through the sagittal plane, so both sides read the same: flexion, adduction, internal rotation, upward
obliquity of that side and internal foot progression (toe in) are positive. Degrees; times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from ._geometry import rot_y
from .bvh import euler_from_matrices
from .files import write_atomic
from .motion import require_motion
from .validation import check_int

__all__ = ["ANGLES", "PANELS", "STANDING_PELVIC_TILT_DEG", "NORMS", "STEP_WIDTH_NORM_M", "ClinicalAngles",
           "GaitEvents", "CycleStats", "Feature", "FeatureValue", "angles", "events", "cycles", "features",
           "step_widths", "csv_text", "write_csv"]

#: The marker pelvis' anterior tilt in quiet standing, degrees (see the module docstring).
STANDING_PELVIC_TILT_DEG = 12.0

#: The clinical angles of each side, in order.
ANGLES: tuple[str, ...] = (
    "pelvic_tilt", "pelvic_obliquity", "pelvic_rotation",
    "hip_flexion", "hip_adduction", "hip_rotation",
    "knee_flexion", "knee_adduction", "knee_rotation",
    "ankle_dorsiflexion", "foot_progression",
)

#: The nine standard panels of a gait report (the knee's ab/adduction and rotation are 0 for this model).
PANELS: tuple[str, ...] = ("pelvic_tilt", "pelvic_obliquity", "pelvic_rotation", "hip_flexion", "hip_adduction",
                           "hip_rotation", "knee_flexion", "ankle_dorsiflexion", "foot_progression")

_S = np.diag([1.0, -1.0, 1.0])
#: Clinical axes of a thigh or shank from its ellipsoid's (x distal, y anterior, z along the knee axis to
#: the right, for the right leg): x_c = y_e, y_c = -z_e, z_c = -x_e.
_LIMB_AXES = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class ClinicalAngles:
    """Clinical angles per frame: ``right`` and ``left`` map each name of ``ANGLES`` to (F,) degrees."""

    times: np.ndarray
    right: Mapping[str, np.ndarray]
    left: Mapping[str, np.ndarray]

    def side(self, side: str) -> Mapping[str, np.ndarray]:
        """The angles of ``side`` ("right" or "left")."""
        if side not in ("right", "left"):
            raise ValueError(f"side must be 'right' or 'left', got {side!r}")
        return self.right if side == "right" else self.left


def _progression_frames(motion) -> np.ndarray:
    """(F, 3, 3) x along {B}'s horizontal heading, z up."""
    fwd = np.array(motion.body[:, :3, 0], dtype=np.float64)
    fwd[:, 2] = 0.0
    norm = np.linalg.norm(fwd, axis=1)
    if np.any(norm < 1e-9):
        raise ValueError("motion.body must have a horizontal forward axis (x of {B}) in every frame")
    fwd /= norm[:, None]
    up = np.broadcast_to([0.0, 0.0, 1.0], fwd.shape)
    return np.stack([fwd, np.cross(up, fwd), up], axis=-1)


def _cardan(R: np.ndarray, order: str = "YXZ") -> np.ndarray:
    return np.degrees(euler_from_matrices(R, order))


def _side_angles(P, pelvis, thigh, shank, foot) -> dict[str, np.ndarray]:
    """Right-side conventions from the frames (F, 3, 3) of progression, pelvis, thigh, shank and foot."""
    T = np.swapaxes
    pel = _cardan(T(P, -1, -2) @ pelvis)
    hip = _cardan(T(pelvis, -1, -2) @ thigh)
    knee = _cardan(T(thigh, -1, -2) @ shank)
    ankle = _cardan(T(shank, -1, -2) @ foot, "YZX")
    prog = _cardan(T(P, -1, -2) @ foot)
    return {"pelvic_tilt": pel[:, 0], "pelvic_obliquity": -pel[:, 1], "pelvic_rotation": pel[:, 2],
            "hip_flexion": -hip[:, 0], "hip_adduction": hip[:, 1], "hip_rotation": hip[:, 2],
            "knee_flexion": knee[:, 0], "knee_adduction": knee[:, 1], "knee_rotation": knee[:, 2],
            "ankle_dorsiflexion": -ankle[:, 0], "foot_progression": prog[:, 2]}


def angles(motion) -> ClinicalAngles:
    """The clinical angles of both sides at every frame of ``motion`` (a ``walker.Motion`` with the 16
    segments of ``walker.SEGMENTS``), degrees; see the module docstring for the conventions.

    Raises
    ------
    ValueError
        The motion lacks the waist, thigh, shank or foot segments, or {B} has no horizontal heading.
    """
    names = tuple(require_motion(motion).segments)
    need = ["waist"] + [f"{s}_{p}" for s in ("right", "left") for p in ("thigh", "shank", "foot")]
    missing = [n for n in need if n not in names]
    if missing:
        raise ValueError(f"motion.segments must include {missing} for clinical angles")
    R = np.asarray(motion.rotations, dtype=np.float64)
    seg = {n: R[:, names.index(n)] for n in need}
    P = _progression_frames(motion)
    tilt = rot_y(np.radians(STANDING_PELVIC_TILT_DEG))
    out = {}
    for side in ("right", "left"):
        frames = [P, seg["waist"], seg[f"{side}_thigh"], seg[f"{side}_shank"], seg[f"{side}_foot"]]
        if side == "left":  # the mirror image of the left side is a right side: read it as one
            frames = [_S @ F @ _S for F in frames]
        P_s, waist, thigh, shank, foot = frames
        out[side] = MappingProxyType(_side_angles(P_s, waist @ tilt, thigh @ _LIMB_AXES, shank @ _LIMB_AXES, foot))
    return ClinicalAngles(times=np.asarray(motion.times, dtype=np.float64), right=out["right"], left=out["left"])


@dataclass(frozen=True, eq=False)
class GaitEvents:
    """Frames of each side's heel strikes and toe offs (``heel_strikes[side]``, ``toe_offs[side]``, int)."""

    heel_strikes: Mapping[str, np.ndarray]
    toe_offs: Mapping[str, np.ndarray]


def events(motion) -> GaitEvents:
    """Heel strikes (initial contacts: the frames where a foot's phase label turns from swing to stance, and
    frame 0 if it starts at heel strike) and toe offs (where it turns to swing) of both feet, from
    ``motion.phase`` (``walker.PHASES``; a foot set down flat at the end of a walk into standing lands on its
    whole sole, label foot flat)."""
    require_motion(motion)
    hs, to = {}, {}
    for side in ("right", "left"):
        p = np.asarray(motion.phase[side])
        starts = np.flatnonzero((p[1:] < 3) & (p[:-1] == 3)) + 1
        hs[side] = np.concatenate([[0], starts]) if len(p) and p[0] == 0 else starts
        to[side] = np.flatnonzero((p[1:] == 3) & (p[:-1] != 3)) + 1
    return GaitEvents(MappingProxyType(hs), MappingProxyType(to))


@dataclass(frozen=True, eq=False)
class CycleStats:
    """One side's gait cycles, time-normalised from heel strike (0 %) to the next (100 %).

    Attributes
    ----------
    side : "right" or "left".
    percent : (N,) the common abscissa, % of the gait cycle.
    mean, sd : name of ``ANGLES`` -> (N,) degrees, over the cycles (sd 0 for a single cycle).
    n_cycles : cycles averaged.
    toe_off_percent : mean toe off, % of the cycle.
    """

    side: str
    percent: np.ndarray
    mean: Mapping[str, np.ndarray]
    sd: Mapping[str, np.ndarray]
    n_cycles: int
    toe_off_percent: float


def cycles(motion, side: str = "right", *, clinical: ClinicalAngles | None = None, points: int = 101,
           skip: tuple[int, int] = (0, 0)) -> CycleStats:
    """Mean and SD of ``side``'s clinical angles over its complete gait cycles (heel strike to heel strike),
    each time-normalised to ``points`` samples from 0 to 100 %; ``skip`` leaves out that many cycles at the
    start and at the end (gait initiation and termination are not steady gait).

    Raises
    ------
    ValueError
        ``side`` unknown, or no complete cycle is left.
    """
    require_motion(motion)
    if clinical is not None and not isinstance(clinical, ClinicalAngles):
        raise ValueError(f"clinical must be a ClinicalAngles (walker.clinical.angles(motion)) or None, got "
                         f"{type(clinical).__name__}")
    points = check_int(points, 2, "points", 100_000)
    skip = _check_skip(skip)
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    clinical = angles(motion) if clinical is None else clinical
    values = clinical.side(side)
    ev = events(motion)
    hs, to = ev.heel_strikes[side], ev.toe_offs[side]
    pairs = list(zip(hs[:-1], hs[1:]))
    pairs = pairs[skip[0]:len(pairs) - skip[1]]
    if not pairs:
        raise ValueError(f"motion has no complete {side} gait cycle (two heel strikes) to average"
                         + (f" after skipping {skip}" if any(skip) else ""))
    t = clinical.times
    pct = np.linspace(0.0, 100.0, points)
    stack = {name: [] for name in ANGLES}
    toe = []
    for a, b in pairs:
        x = (t[a:b + 1] - t[a]) / (t[b] - t[a]) * 100.0
        for name in ANGLES:
            stack[name].append(np.interp(pct, x, values[name][a:b + 1]))
        inside = to[(to > a) & (to < b)]
        if len(inside):
            toe.append((t[inside[0]] - t[a]) / (t[b] - t[a]) * 100.0)
    mean = {n: np.mean(v, axis=0) for n, v in stack.items()}
    sd = {n: np.std(v, axis=0) for n, v in stack.items()}
    return CycleStats(side=side, percent=pct, mean=MappingProxyType(mean), sd=MappingProxyType(sd),
                      n_cycles=len(pairs), toe_off_percent=float(np.mean(toe)) if toe else float("nan"))


def _check_skip(skip) -> tuple[int, int]:
    """``skip`` as a pair of non-negative ints; ValueError naming skip otherwise."""
    if isinstance(skip, (str, bytes)) or not isinstance(skip, Sequence) or len(skip) != 2:
        raise ValueError(f"skip must be a pair (start, end) of non-negative integers, got {skip!r}")
    return (check_int(skip[0], 0, "skip[0]"), check_int(skip[1], 0, "skip[1]"))


@dataclass(frozen=True)
class Feature:
    """A normative feature of a time-normalised angle curve.

    Attributes
    ----------
    name : e.g. "knee loading peak".
    angle : a name of ``ANGLES``.
    kind : "at" (the value at ``window[0]`` %, or at toe off for window None), "max" or "min" over ``window``
        (% of the cycle), "range" (max - min over the cycle), "amplitude" (half the range), "stance_mean"
        (mean from heel strike to toe off), "slope_at_toe_off" (degrees per % of the cycle).
    window : (start %, end %) or None.
    value : (low, high) allowed, degrees (or degrees per %).
    timing : (low, high) allowed % of the cycle for "max" / "min", or None.
    """

    name: str
    angle: str
    kind: str
    window: tuple[float, float] | None
    value: tuple[float, float]
    timing: tuple[float, float] | None = None


#: Adult normative features at self-selected speed (Perry & Burnfield, *Gait Analysis*, 2nd ed. 2010;
#: Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. 2009; Kadaba et al. 1990,
#: J Orthop Res 8:383), hip flexion measured in the marker pelvis. The printed values are approximate
#: ("about 30-35 deg"); the ranges below widen them by about 2 deg and 2 % of the cycle.
NORMS: tuple[Feature, ...] = (
    Feature("hip at heel strike", "hip_flexion", "at", (0.0, 0.0), (28.0, 37.0)),
    Feature("hip peak extension", "hip_flexion", "min", (30.0, 70.0), (-15.0, -5.0), (48.0, 57.0)),
    Feature("hip flexing at toe off", "hip_flexion", "slope_at_toe_off", None, (0.0, np.inf)),
    Feature("hip peak flexion", "hip_flexion", "max", (70.0, 100.0), (28.0, 37.0), (83.0, 92.0)),
    Feature("knee at heel strike", "knee_flexion", "at", (0.0, 0.0), (-2.0, 7.0)),
    Feature("knee loading peak", "knee_flexion", "max", (3.0, 25.0), (13.0, 22.0), (10.0, 17.0)),
    Feature("knee stance minimum", "knee_flexion", "min", (25.0, 55.0), (-5.0, 8.0), (33.0, 47.0)),
    Feature("knee at toe off", "knee_flexion", "at", None, (33.0, 42.0)),
    Feature("knee swing peak", "knee_flexion", "max", (60.0, 90.0), (56.0, 67.0), (68.0, 75.0)),
    Feature("knee before heel strike", "knee_flexion", "at", (98.0, 98.0), (-5.0, 7.0)),
    Feature("ankle at heel strike", "ankle_dorsiflexion", "at", (0.0, 0.0), (-3.0, 3.0)),
    Feature("ankle loading plantarflexion", "ankle_dorsiflexion", "min", (0.0, 15.0), (-9.0, -3.0), (4.0, 12.0)),
    Feature("ankle peak dorsiflexion", "ankle_dorsiflexion", "max", (25.0, 60.0), (7.0, 14.0), (43.0, 53.0)),
    Feature("ankle peak plantarflexion", "ankle_dorsiflexion", "min", (50.0, 80.0), (-22.0, -13.0), (59.0, 67.0)),
    Feature("ankle at mid swing", "ankle_dorsiflexion", "at", (82.0, 82.0), (-6.0, 4.0)),
    Feature("pelvic tilt range", "pelvic_tilt", "range", None, (2.5, 5.5)),
    Feature("pelvic obliquity amplitude", "pelvic_obliquity", "amplitude", None, (3.0, 6.0)),
    Feature("pelvic rotation amplitude", "pelvic_rotation", "amplitude", None, (3.0, 6.0)),
    Feature("foot progression in stance", "foot_progression", "stance_mean", None, (-11.0, -4.0)),
)

#: Distance between the heel centres of successive heel strikes, across the walking direction, metres.
STEP_WIDTH_NORM_M = (0.07, 0.12)


@dataclass(frozen=True)
class FeatureValue:
    """A measured feature: its value (degrees), its timing (% of the cycle, or None) and whether both are
    inside the norm."""

    feature: Feature
    value: float
    percent: float | None
    ok: bool


def features(stats: CycleStats, norms: tuple[Feature, ...] = NORMS) -> list[FeatureValue]:
    """The normative features measured on one side's mean cycle."""
    if not isinstance(stats, CycleStats):
        raise ValueError(f"stats must be a CycleStats (walker.clinical.cycles(motion)), got {type(stats).__name__}")
    if (isinstance(norms, (str, bytes)) or not isinstance(norms, Sequence)
            or not all(isinstance(f, Feature) for f in norms)):
        raise ValueError(f"norms must be a sequence of Feature (e.g. walker.clinical.NORMS), got {norms!r:.80}")
    pct = stats.percent
    out = []
    for f in norms:
        y = stats.mean[f.angle]
        at = None
        if f.kind == "at":
            x = stats.toe_off_percent if f.window is None else f.window[0]
            value = float(np.interp(x, pct, y))
        elif f.kind in ("max", "min"):
            sel = (pct >= f.window[0]) & (pct <= f.window[1])
            i = int(np.argmax(y[sel]) if f.kind == "max" else np.argmin(y[sel]))
            value, at = float(y[sel][i]), float(pct[sel][i])
        elif f.kind == "range":
            value = float(y.max() - y.min())
        elif f.kind == "amplitude":
            value = float(y.max() - y.min()) / 2.0
        elif f.kind == "stance_mean":
            value = float(np.mean(y[pct <= stats.toe_off_percent]))
        elif f.kind == "slope_at_toe_off":
            value = float(np.interp(stats.toe_off_percent, pct, np.gradient(y, pct)))
        else:
            raise ValueError(f"feature kind must be at, max, min, range, amplitude, stance_mean or "
                             f"slope_at_toe_off, got {f.kind!r}")
        ok = f.value[0] <= value <= f.value[1] and (f.timing is None or f.timing[0] <= at <= f.timing[1])
        out.append(FeatureValue(f, value, at, bool(ok)))
    return out


def step_widths(motion) -> np.ndarray:
    """Distances (metres) between the heel centres of successive heel strikes of opposite feet, across the
    walking direction. The heel centre is the rearmost point of the foot ellipsoid's long axis."""
    names = tuple(require_motion(motion).segments)
    missing = [f"{side}_foot" for side in ("right", "left") if f"{side}_foot" not in names]
    if missing:
        raise ValueError(f"motion.segments must include {missing} for step widths")
    ev = events(motion)
    P = _progression_frames(motion)
    strikes = sorted((int(i), side) for side in ("right", "left") for i in ev.heel_strikes[side])
    heels = []
    for i, side in strikes:
        k = names.index(f"{side}_foot")
        R = motion.rotations[i, k]
        a = motion.frame_semi_axes(i)[k]
        heels.append(motion.centers[i, k] - R[:, 0] * a[0])
    out = []
    for (i, s0), (j, s1), h0, h1 in zip(strikes[:-1], strikes[1:], heels[:-1], heels[1:]):
        if s0 != s1:
            out.append(abs(float((h1 - h0) @ P[j][:, 1])))
    return np.asarray(out)


def csv_text(motion) -> str:
    """Per-frame clinical angles as CSV: a header of ``#`` lines naming the units and conventions, then
    columns frame, time_s, right_phase, left_phase (``walker.PHASES`` labels 0-3) and, for each side and
    each name of ``ANGLES``, ``<side>_<angle>_deg``."""
    a = angles(require_motion(motion))
    names = [f"{side}_{n}_deg" for side in ("right", "left") for n in ANGLES]
    head = [
        "# walker clinical gait angles, degrees, per frame",
        "# Plug-in Gait conventions: Cardan YXZ (flexion about the lateral axis, then ab/adduction, then rotation",
        "# about the long axis; the ankle YZX). Pelvis and foot progression in the progression frame (walking",
        "# direction), hip = thigh in pelvis, knee = shank in thigh, ankle = foot in shank (0 in quiet standing).",
        f"# The marker pelvis is tilted {STANDING_PELVIC_TILT_DEG:g} deg anteriorly from the model's level waist.",
        "# Positive: flexion, dorsiflexion, adduction, internal rotation, anterior tilt, upward obliquity of the",
        "# side, internal (toe-in) foot progression; the left side is mirrored to read like the right.",
        ",".join(["frame", "time_s", "right_phase", "left_phase", *names]),
    ]
    cols = [a.right[n] for n in ANGLES] + [a.left[n] for n in ANGLES]
    table = np.round(np.stack(cols, axis=-1), 4) + 0.0  # + 0.0: no "-0.0000"
    rows = [",".join([str(i), f"{a.times[i]:.6f}", str(int(motion.phase["right"][i])),
                      str(int(motion.phase["left"][i])), *(f"{x:.4f}" for x in table[i])])
            for i in range(len(a.times))]
    return "\n".join(head + rows) + "\n"


def write_csv(motion, path, *, overwrite: bool = False):
    """Write :func:`csv_text` of ``motion`` to ``path`` atomically; returns the path (``walker.files``
    errors: FileExistsError without ``overwrite``, ...)."""
    text = csv_text(require_motion(motion))
    return write_atomic(path, lambda f: f.write(text.encode("utf-8")), overwrite=overwrite)
