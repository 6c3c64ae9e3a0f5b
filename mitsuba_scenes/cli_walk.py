"""The walk a ``walker`` command works on: its arguments (stature, speed, steps, path, sampling, ends, or a
saved motion), how they are checked, and the frame range of a render.

Every error is a ValueError (or FileNotFoundError) that names the flag and what it accepts; ``cli.main`` prints
it as one line and exits with code 2.
"""

from __future__ import annotations

import argparse
import math
import sys
import zipfile
from pathlib import Path

__all__ = ["add_motion_args", "make_motion", "parse_waypoints", "parse_speeds", "parse_frames", "WALK_DEFAULTS"]

#: Defaults of the walk flags (applied when neither they nor ``--motion`` are given).
WALK_DEFAULTS = {"speed": 1.3, "steps": 4, "height_m": 1.75}

#: Frame rate of walks that a person watches (render, sweep, export), frames per second.
DEFAULT_FPS = 30.0

_WALK_FLAGS = ("speed", "steps", "samples_per_step", "fps", "height_m", "waypoints", "speeds")


def add_motion_args(p: argparse.ArgumentParser, *, fps_default: float | None = DEFAULT_FPS,
                    steps_default: int = WALK_DEFAULTS["steps"]) -> None:
    """The walk flags of a subcommand; ``fps_default`` None samples uniformly in gait phase by default."""
    g = p.add_argument_group("walk")
    g.add_argument("--speed", type=float, default=None,
                   help=f"walking speed, m/s (default {WALK_DEFAULTS['speed']})")
    g.add_argument("--steps", type=int, default=None, help=f"number of steps (default {steps_default})")
    rate = f"default {fps_default:g}" if fps_default else "default: --samples-per-step 25"
    g.add_argument("--fps", type=float, default=None,
                   help=f"frames per second, frames uniform in time ({rate}); 24, 25, 30, 60, ...")
    g.add_argument("--samples-per-step", type=int, default=None, metavar="N",
                   help="frames per step instead, uniform in gait phase (the paper's sampling)")
    g.add_argument("--height-m", type=float, default=None,
                   help=f"stature of the walker, metres (default {WALK_DEFAULTS['height_m']})")
    g.add_argument("--waypoints", default=None, metavar='"X,Y X,Y ..."',
                   help='walk along a path through these floor points, metres (e.g. "0,0 4,0 6,3"); '
                   "default: straight along +x")
    g.add_argument("--speeds", default=None, metavar="V[,V...]",
                   help="with --waypoints: the speed on each segment, m/s (e.g. 1.3,1.0), or one for all")
    g.add_argument("--start", default="steady", help="steady (default: in mid-stride) or standing (from quiet "
                   "standing, one extra short first step)")
    g.add_argument("--stop", default="steady", help="steady (default) or standing (slow down and stand still)")
    g.add_argument("--from-standing", action="store_true", help="shorthand for --start standing --stop standing")
    g.add_argument("--motion", default=None, metavar="FILE.npz",
                   help="use a walk saved with walker.Motion.save instead of these flags")
    p.set_defaults(fps_default=fps_default, steps_default=steps_default)


def parse_waypoints(text: str):
    """``"0,0 4,0 6,3"`` -> (N, 2) float array of floor points (metres); ValueError naming ``--waypoints``."""
    import numpy as np

    try:
        pts = [[float(v) for v in pair.split(",")] for pair in str(text).replace(";", " ").split()]
        arr = np.array(pts, dtype=np.float64)
    except ValueError:
        raise ValueError(f'--waypoints must be "X,Y X,Y ..." in metres (e.g. "0,0 4,0 6,3"), got {text!r}') from None
    if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f'--waypoints must be at least two finite points "X,Y X,Y ..." in metres, got {text!r}')
    return arr


def parse_speeds(text: str, n_segments: int):
    """``"1.3,1.0"`` -> one speed per segment (m/s), or one for all; ValueError naming ``--speeds``."""
    try:
        speeds = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise ValueError(f"--speeds must be comma-separated speeds in m/s (e.g. 1.3,1.0), got {text!r}") from None
    if len(speeds) not in (1, n_segments):
        raise ValueError(f"--speeds must give one speed or one per segment ({n_segments} for these --waypoints), "
                         f"got {len(speeds)}")
    return speeds[0] if len(speeds) == 1 else speeds


def parse_frames(text: str | None, n_frames: int) -> list[int] | None:
    """``--frames`` as Python slice ``START:STOP:STEP`` (any part optional, e.g. ``0:100:2``, ``::4``, ``50:``) or
    one frame ``N`` (negative from the end) -> the motion frame indices (None: all); ValueError naming
    ``--frames`` otherwise."""
    if text is None:
        return None
    parts = str(text).split(":")
    try:
        if len(parts) == 1:
            k = int(parts[0])
            idx = [k % n_frames] if -n_frames <= k < n_frames else []  # -1: the last frame, as in Python
        elif len(parts) <= 3:
            nums = [int(p) if p.strip() else None for p in parts]
            if len(nums) == 3 and nums[2] is not None and nums[2] <= 0:
                raise ValueError
            idx = list(range(n_frames))[slice(*nums)]
        else:
            raise ValueError
    except ValueError:
        raise ValueError(f"--frames must be START:STOP:STEP (a Python slice, STEP >= 1; e.g. 0:100:2) or one frame "
                         f"index, got {text!r}") from None
    if not idx:
        raise ValueError(f"--frames {text!r} selects no frame of the walk's {n_frames} (0 .. {n_frames - 1})")
    return idx


def make_motion(args, min_frames: int = 1):
    """The walk the flags describe (``walker.walk``), or the saved ``--motion``; at least ``min_frames`` frames
    (a sweep's): a walk gets more steps for them, never a denser sampling."""
    if args.motion is not None:
        return _load_motion(args, min_frames)
    import walker

    steps = args.steps if args.steps is not None else args.steps_default
    if steps < 1:
        raise ValueError(f"--steps must be an integer >= 1, got {steps}")
    sampling = _sampling(args)
    try:
        model = walker.HumanModel(height=args.height_m if args.height_m is not None else WALK_DEFAULTS["height_m"])
    except ValueError as exc:
        raise ValueError(f"--height-m: {exc}") from None
    start, stop = ("standing", "standing") if args.from_standing else (args.start, args.stop)
    for flag, value in (("--start", start), ("--stop", stop)):
        if value not in ("steady", "standing"):
            raise ValueError(f"{flag} must be steady or standing, got {value!r}")
    speed = args.speed if args.speed is not None else WALK_DEFAULTS["speed"]
    path = _path(args)

    def one(n_steps):
        try:
            return walker.walk(model, speed, n_steps, path=path, start=start, stop=stop, **sampling)
        except ValueError as exc:
            flags = "--speeds" if str(exc).startswith("path speeds") else "--speed/--steps/--samples-per-step/--fps"
            raise ValueError(f"{flags}: {exc}") from None

    motion = one(steps)
    if motion.n_frames < min_frames:
        more = steps
        while motion.n_frames < min_frames:
            more = max(more + 1, math.ceil(more * min_frames / motion.n_frames))
            motion = one(more)
        if not getattr(args, "quiet", False):
            print(f"walker: note: --steps raised from {steps} to {more} so the walk has the sweep's {min_frames} "
                  "frames", file=sys.stderr)
    return motion


def _sampling(args) -> dict:
    """``walk`` keywords of the sampling flags: fps (uniform in time) or samples_per_step (uniform in phase)."""
    if args.fps is not None and args.samples_per_step is not None:
        raise ValueError("give --fps (frames uniform in time) or --samples-per-step (uniform in phase), not both")
    if args.samples_per_step is not None:
        if args.samples_per_step < 2:
            raise ValueError(f"--samples-per-step must be an integer >= 2, got {args.samples_per_step}")
        return {"samples_per_step": args.samples_per_step}
    fps = args.fps if args.fps is not None else args.fps_default
    if fps is None:
        return {"samples_per_step": 25}
    if not (1.0 <= fps <= 1000.0):
        raise ValueError(f"--fps must be in [1, 1000] frames per second, got {fps:g}")
    return {"fps": fps}


def _path(args):
    """The ``walker.Path`` of ``--waypoints`` / ``--speeds`` (None: the default straight walk)."""
    import walker

    if args.waypoints is None:
        if args.speeds is not None:
            raise ValueError("--speeds needs --waypoints (use --speed for a straight walk)")
        return None
    pts = parse_waypoints(args.waypoints)
    speeds = None if args.speeds is None else parse_speeds(args.speeds, len(pts) - 1)
    try:
        return walker.Path(pts, speeds)
    except ValueError as exc:
        raise ValueError(f"--waypoints/--speeds: {exc}") from None


def _load_motion(args, min_frames: int):
    """The Motion saved in ``--motion``; ValueError if walk flags are also given or it is too short."""
    import walker

    given = [f"--{name.replace('_', '-')}" for name in _WALK_FLAGS if getattr(args, name, None) is not None]
    if args.from_standing or args.start != "steady" or args.stop != "steady":
        given.append("--start/--stop/--from-standing")
    if given:
        raise ValueError(f"--motion renders a saved walk as it is; leave out {', '.join(given)}")
    path = Path(args.motion)
    if path.is_dir():
        raise IsADirectoryError(f"--motion {str(path)!r} is a folder, not a saved walk (.npz)")
    if not path.is_file():
        raise FileNotFoundError(f"--motion {str(path)!r}: no such file")
    try:
        motion = walker.Motion.load(path)
    except (ValueError, KeyError, OSError, EOFError, zipfile.BadZipFile) as exc:  # damaged or not an npz
        raise ValueError(f"--motion {str(path)!r} is not a saved walker.Motion ({type(exc).__name__}: {exc})") from None
    if motion.n_frames < min_frames:
        raise ValueError(f"--motion {str(path)!r} has {motion.n_frames} frames; the sweep needs {min_frames}")
    return motion
