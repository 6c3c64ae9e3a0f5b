"""``walk()``: validate, plan the walk, solve the limbs (the symmetry shortcut or directly), make the Motion."""

from __future__ import annotations

import numpy as np

from ..body import HumanModel
from ..motion import SEGMENTS, Motion
from ..path import Path
from ..validation import available_memory, check_int, check_range
from .boulic import RV_RANGE, cycle_laws, speed_range
from .limbs import SolvedFrames, solve_direct
from .plan import GaitPlan
from .symmetry import solve_symmetric
from .transitions import ENDS, HOLD_S, SpeedEnvelope, ramp_cycles

__all__ = ["walk", "min_steps", "estimated_bytes"]


#: Frames per step when neither ``samples_per_step`` nor ``fps`` is given.
DEFAULT_SAMPLES_PER_STEP = 50

#: Frame rates ``walk(fps=...)`` accepts, frames per second.
FPS_RANGE = (1.0, 1000.0)

#: Bytes a Motion holds per frame: times, centers (16, 3), rotations (16, 3, 3), body (4, 4), 30 joint values
#: and 2 phases (float64 / int64), 2 contact flags (bool).
MOTION_BYTES_PER_FRAME = 8 * (1 + 16 * 3 + 16 * 9 + 16 + 30 + 2) + 2

#: Peak memory of ``walk`` over the size of the Motion it returns: measured with tracemalloc at 1,000 to 85,000
#: frames, 1.1-1.5 with the symmetry shortcut and 3.0-3.3 with the limbs solved directly; with a margin.
PEAK_FACTOR = 3.6

#: Peak memory of ``walk`` that does not grow with the frames (the plan, the solver's tables), bytes.
BASE_BYTES = 2 ** 20


def walk(model: HumanModel, speed, steps, samples_per_step=None, path=None, *, symmetric=None, start="steady",
         stop="steady", fps=None) -> Motion:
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
    samples_per_step : int >= 2, optional
        Frames per step (default ``DEFAULT_SAMPLES_PER_STEP`` = 50 unless ``fps`` is given): frames uniform in
        gait phase, so one step is exactly ``samples_per_step`` frames (times are uniform too unless the speed
        changes). F = steps * samples_per_step + 1 frames (the end frame, the heel strike closing the last
        step, is included).
    fps : float in ``FPS_RANGE``, optional
        Instead of ``samples_per_step``: frames uniform in time, ``times = k / fps`` seconds exactly (24, 25,
        30, 60, ... for film and video), the phase advancing by the local speed. The walk covers the same
        steps; its last frame is the last one at or before the closing heel strike. Not with ``symmetric=True``
        (the shortcut needs a whole number of frames per step).
    path : Path, optional
        Default: straight along +Wx from the origin.
    symmetric : bool, optional
        Solve only the right leg and arm and derive the left ones by the half-cycle shift and
        ``mirror_joints`` (Sections 3.2, 3.3). Default: True exactly for uniform straight walking from and
        into steady gait; True otherwise raises ValueError (the symmetry does not hold there).
    start, stop : "steady" or "standing"
        "steady" (default): the walk starts at a right heel strike / ends at a heel strike in steady gait.
        "standing": it starts from quiet standing (feet side by side at the step width, knees near straight,
        arms at the sides, still for ``transitions.HOLD_S``), the right foot taking one extra, short step
        that lands at the first heel strike and the gait steady after the second; or it decelerates over the
        last two steps, the last one bringing the trailing foot beside the other, and stands still for
        HOLD_S (``walker.gait.transitions``). The held frames repeat the standing pose at the same frame
        interval; they are double support.

    Returns
    -------
    Motion
        ``meta`` holds speed_m_s, height_m, leg_height_m (Ht), rv, cycle_s, stride_m, step_m,
        cadence_steps_per_min, stance_fraction, double_support_fraction (Boulic's values at the path's
        speed at its start), pelvis_height_min_m / pelvis_height_max_m (height of {B} over the walk),
        symmetric (the symmetry shortcut was used), uniform_time (frames evenly spaced in time), fps (the rate
        of such frames, 1 / s, else None), steps, samples_per_step (None with ``fps``), start, stop,
        held_frames_start / held_frames_stop (frames of quiet standing held); all plain Python scalars.

    Raises
    ------
    ValueError
        Naming ``model``, ``speed`` (with the allowed range in m/s), ``steps``, ``samples_per_step``, ``fps``,
        ``path`` / ``speeds`` or ``symmetric``; naming ``steps`` and ``samples_per_step`` (or ``fps``) if the
        walk's estimated peak memory (``estimated_bytes``, about 7 kB a frame) exceeds the memory available,
        before anything is allocated; or if a pose is infeasible for the model.
    """
    sps, fps, symmetric = _sampling(samples_per_step, fps, symmetric)
    speed, steps, sps, path, symmetric, envelope = _validate(model, speed, steps, sps, path, symmetric,
                                                             start, stop)
    _check_memory(model, speed, steps, sps, fps, path, envelope)
    periodic = path.is_straight and path.is_uniform and envelope is None
    plan = GaitPlan.build(model, path, speed, steps, periodic=periodic, envelope=envelope)
    phi0 = 0.0 if envelope is None else envelope.phi_first
    if fps is None:
        n_frames = int(round((steps / 2 - phi0) * 2 * sps)) + 1
        phi = phi0 + np.arange(n_frames) / (2 * sps)
    else:
        phi = _phases_at_fps(plan.progression, phi0, steps / 2, fps, envelope is not None and envelope.stop)
    solved = solve_symmetric(plan, len(phi), sps) if symmetric else solve_direct(plan, phi)
    times = plan.progression.time_of_phi(phi) if fps is None else np.arange(len(phi)) / fps
    holds = (0, 0)
    if envelope is not None:
        solved, times, holds = _held(solved, times, envelope)
    if fps is not None:
        times = np.arange(len(times)) / fps  # exact multiples of the frame interval, held frames included
    return _motion(plan, solved, phi, times, symmetric=symmetric, steps=steps,
                   samples_per_step=None if fps is not None else sps, fps=fps, start=start, stop=stop, holds=holds)


def _sampling(samples_per_step, fps, symmetric) -> tuple[int, float | None, bool | None]:
    """(samples per step, fps or None, symmetric) of :func:`walk`: one of the two samplings, checked; no
    symmetry shortcut with fps."""
    if fps is None:
        return (DEFAULT_SAMPLES_PER_STEP if samples_per_step is None else samples_per_step), None, symmetric
    if samples_per_step is not None:
        raise ValueError("pass samples_per_step (frames uniform in phase) or fps (frames uniform in time), not both")
    if isinstance(fps, (bool, np.bool_)):
        raise ValueError(f"fps must be a number of frames per second, got {fps!r}")
    fps = check_range(fps, *FPS_RANGE, "fps", unit="frames per second")
    if symmetric is True:
        raise ValueError("symmetric must be False or None with fps (frames uniform in time do not fall on the "
                         "same phases in every cycle)")
    return DEFAULT_SAMPLES_PER_STEP, fps, False


def estimated_bytes(model, speed, steps, sps, fps, path, envelope) -> tuple[float, float]:
    """(frames, peak bytes) of a walk with checked arguments, before it is planned: the frames from the steps and
    ``sps`` (exact but for the held frames, counted at the steady frame rate) or, with ``fps``, at the fastest
    of the path's speeds (the fewest the walk can have); bytes = BASE_BYTES + frames x MOTION_BYTES_PER_FRAME x
    PEAK_FACTOR."""
    v = speed if path.speeds is None else float(np.max(path.speeds))
    cycle_s = float(cycle_laws(v / model.hip_height).cycle_s)
    phi0, ends = (0.0, 0) if envelope is None else (envelope.phi_first, int(envelope.start) + int(envelope.stop))
    rate = 2 * sps / cycle_s if fps is None else fps  # frames per second in steady gait
    if fps is None:
        frames = (steps / 2 - phi0) * 2 * sps + 1 + ends * HOLD_S * rate
    else:
        frames = ((steps / 2 - phi0) * cycle_s + ends * HOLD_S) * rate
    return frames, BASE_BYTES + frames * MOTION_BYTES_PER_FRAME * PEAK_FACTOR


def _check_memory(model, speed, steps, sps, fps, path, envelope) -> None:
    """ValueError naming ``steps`` and ``samples_per_step`` (or ``fps``) if the walk cannot fit in memory."""
    free = available_memory()
    frames, need = estimated_bytes(model, speed, steps, sps, fps, path, envelope)
    if free is None or need <= free:
        return
    what = f"steps x samples_per_step = {steps} x {sps}" if fps is None else f"steps = {steps} at fps = {fps:g}"
    raise ValueError(f"{what} make {frames:.3g} frames, which need about {_bytes(need)} "
                     f"({MOTION_BYTES_PER_FRAME * PEAK_FACTOR / 1e3:.1f} kB a frame), more than the {_bytes(free)} "
                     f"of memory available: use fewer steps or {'samples_per_step' if fps is None else 'a lower fps'}")


def _bytes(n: float) -> str:
    for unit, size in (("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n / 2 ** 10:.1f} KiB"


def _phases_at_fps(prog, phi0: float, phi_end: float, fps: float, stop: bool) -> np.ndarray:
    """Phases of the frames at times t0 + k / fps from the first frame (phase ``phi0``) to the last at or
    before phase ``phi_end``; with ``stop`` (a walk into standing) one more frame, the first after the end,
    shows the standing pose of ``phi_end`` (the figure stands from then on; the hold repeats it). ValueError
    unless that makes at least 2 frames."""
    t0, t_end = (float(t) for t in prog.time_of_phi([phi0, phi_end]))
    n = int(np.floor((t_end - t0) * fps * (1.0 + 1e-12))) + 1  # 1e-12: an end on the grid is kept
    if n < 2:
        raise ValueError(f"fps must give at least 2 frames over the walk's {t_end - t0:.3f} s, got {fps:g}")
    phi = prog.phi_of_time(t0 + np.arange(n) / fps)
    if stop and phi[-1] < phi_end:
        phi = np.append(phi, phi_end)
    return phi


def _envelope(model, speed, path, steps, start, stop) -> SpeedEnvelope | None:
    """The speed envelope of a walk from or into standing (None if steady at both ends): ramps sized by the
    steady speed and cycle where the path starts and where it ends (``transitions.ramp_cycles``)."""
    if "standing" not in (start, stop):
        return None
    ramps = []
    for s in (0.0, path.length_m):
        v = float(path.speed_at(s, speed))
        ramps.append(ramp_cycles(v, float(cycle_laws(v / model.hip_height).cycle_s)))
    return SpeedEnvelope(start == "standing", stop == "standing", steps / 2, *ramps)


def min_steps(model: HumanModel, speed, path=None, *, start="steady", stop="steady") -> int:
    """The fewest ``steps`` :func:`walk` accepts for these ends: 1 in steady gait; from or into standing, enough
    for the speed ramps not to overlap (more at fast walking, ``transitions.ramp_cycles``)."""
    speed, _, _, path, _, env = _validate(model, speed, 100_000, 2, path, None, start, stop)
    return 1 if env is None else _envelope(model, speed, path, 1, start, stop).min_steps


def _held(solved: SolvedFrames, times: np.ndarray, envelope: SpeedEnvelope):
    """The frames with the standing pose held for HOLD_S before a start and after a stop, at the frame
    interval of the adjacent frames; times from 0. Returns (frames, times, (frames held before, after))."""
    before = int(round(HOLD_S / (times[1] - times[0]))) if envelope.start else 0
    after = int(round(HOLD_S / (times[-1] - times[-2]))) if envelope.stop else 0
    idx = np.r_[np.zeros(before, dtype=int), np.arange(len(times)), np.full(after, len(times) - 1)]

    def pick(a):
        return a[idx]

    held = SolvedFrames(body=pick(solved.body), joints={k: pick(v) for k, v in solved.joints.items()},
                        phase={k: pick(v) for k, v in solved.phase.items()}, centers=pick(solved.centers),
                        rotations=pick(solved.rotations))
    t = np.r_[times[0] - (times[1] - times[0]) * np.arange(before, 0, -1), times,
              times[-1] + (times[-1] - times[-2]) * np.arange(1, after + 1)]
    return held, t - t[0], (before, after)


def _validate(model, speed, steps, samples_per_step, path, symmetric, start, stop):
    """The checked arguments of :func:`walk`: (speed m/s, steps, samples per step, Path, symmetric, the speed
    envelope or None)."""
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
    for name, value in (("start", start), ("stop", stop)):
        if value not in ENDS:
            raise ValueError(f"{name} must be one of {', '.join(map(repr, ENDS))}, got {value!r}")
    envelope = _envelope(model, speed, path, steps, start, stop)
    if envelope is not None and steps < envelope.min_steps:
        raise ValueError(f"steps must be at least {envelope.min_steps} for start={start!r} and stop={stop!r} at "
                         f"{speed:g} m/s (the speed ramps over {envelope.start_cycles:.2f} and "
                         f"{envelope.stop_cycles:.2f} cycles), got {steps}")
    uniform_straight = path.is_straight and path.is_uniform
    if symmetric is None:
        symmetric = uniform_straight and envelope is None
    elif not isinstance(symmetric, bool):
        raise ValueError(f"symmetric must be True, False or None, got {symmetric!r}")
    elif symmetric and not uniform_straight:
        raise ValueError("symmetric must be False or None on a path with turns or speed changes")
    elif symmetric and envelope is not None:
        raise ValueError("symmetric must be False or None for a walk with start or stop 'standing'")
    return speed, steps, sps, path, symmetric, envelope


def _motion(plan: GaitPlan, solved: SolvedFrames, phi: np.ndarray, times: np.ndarray, *, symmetric: bool,
            steps: int, samples_per_step: int | None, fps: float | None, start: str, stop: str,
            holds: tuple[int, int]) -> Motion:
    """The Motion of a solved walk, with its meta (Boulic's values at the path's speed at its start)."""
    model, prog = plan.model, plan.progression
    height = plan.pelvis.height(phi)
    rv0 = float(prog.path.speed_at(0.0, prog.speed_m_s)) / model.hip_height
    laws = cycle_laws(rv0)
    stride = float(laws.rel_stride) * model.hip_height
    meta = {
        "speed_m_s": rv0 * model.hip_height, "height_m": model.height, "leg_height_m": model.hip_height,
        "rv": rv0, "cycle_s": float(laws.cycle_s), "stride_m": stride, "step_m": stride / 2,
        "cadence_steps_per_min": 120.0 / float(laws.cycle_s),
        "stance_fraction": float(laws.stance_fraction),
        "double_support_fraction": float(laws.double_support_fraction),
        "pelvis_height_min_m": float(height.min()), "pelvis_height_max_m": float(height.max()),
        "symmetric": bool(symmetric),
        "uniform_time": bool(fps is not None or prog.path.is_uniform),
        "fps": None if fps is None else float(fps),
        "steps": steps, "samples_per_step": samples_per_step,
        "start": start, "stop": stop, "held_frames_start": holds[0], "held_frames_stop": holds[1],
    }
    return Motion(times=times, segments=SEGMENTS, centers=solved.centers,
                  semi_axes=model.semi_axes, rotations=solved.rotations, joints=solved.joints, body=solved.body,
                  phase=solved.phase, contact={side: solved.phase[side] < 3 for side in ("right", "left")},
                  anchors=model.anchors, meta=meta)
