"""``walk()``: validate, plan the walk, solve the limbs (the symmetry shortcut or directly), make the Motion."""

from __future__ import annotations

import numpy as np

from ..body import HumanModel
from ..motion import SEGMENTS, Motion
from ..path import Path
from ..validation import check_int, check_range
from .boulic import RV_RANGE, cycle_laws, speed_range
from .limbs import SolvedFrames, solve_direct
from .plan import GaitPlan
from .symmetry import solve_symmetric

__all__ = ["walk"]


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
    speed, steps, sps, path, symmetric = _validate(model, speed, steps, samples_per_step, path, symmetric)
    plan = GaitPlan.build(model, path, speed, steps, periodic=path.is_straight and path.is_uniform)
    n_frames = steps * sps + 1
    phi = np.arange(n_frames) / (2 * sps)
    solved = solve_symmetric(plan, n_frames, sps) if symmetric else solve_direct(plan, phi)
    return _motion(plan, solved, phi, symmetric=symmetric, steps=steps, samples_per_step=sps)


def _validate(model, speed, steps, samples_per_step, path, symmetric):
    """The checked arguments of :func:`walk`: (speed m/s, steps, samples per step, Path, symmetric)."""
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
    return speed, steps, sps, path, symmetric


def _motion(plan: GaitPlan, solved: SolvedFrames, phi: np.ndarray, *, symmetric: bool, steps: int,
            samples_per_step: int) -> Motion:
    """The Motion of a solved walk, with its meta (Boulic's values at the start of the walk)."""
    model, prog = plan.model, plan.progression
    height = plan.pelvis.height(phi)
    rv0 = float(prog.rv_at_phi(0.0))
    laws = cycle_laws(rv0)
    stride = float(laws.rel_stride) * model.hip_height
    meta = {
        "speed_m_s": float(prog.speed_at_phi(0.0)), "height_m": model.height, "leg_height_m": model.hip_height,
        "rv": rv0, "cycle_s": float(laws.cycle_s), "stride_m": stride, "step_m": stride / 2,
        "cadence_steps_per_min": 120.0 / float(laws.cycle_s),
        "stance_fraction": float(laws.stance_fraction),
        "double_support_fraction": float(laws.double_support_fraction),
        "pelvis_height_min_m": float(height.min()), "pelvis_height_max_m": float(height.max()),
        "symmetric": bool(symmetric),
        "uniform_time": bool(prog.path.is_uniform),
        "steps": steps, "samples_per_step": samples_per_step,
    }
    return Motion(times=prog.time_of_phi(phi), segments=SEGMENTS, centers=solved.centers,
                  semi_axes=model.semi_axes, rotations=solved.rotations, joints=solved.joints, body=solved.body,
                  phase=solved.phase, contact={side: solved.phase[side] < 3 for side in ("right", "left")},
                  anchors=model.anchors, meta=meta)
