"""The ``walker`` command line: render a walk to EXR frames, play a camera sweep, plot joint profiles, export BVH.

    walker render --speed 1.3 --steps 4 --view 45 --size 640x480 --out frames/
    walker render --from-standing --view side --fixed --out frames/
    walker sweep shots.toml --out sweep/
    walker plot --out joint_profiles.png
    walker plot --clinical --out clinical.png
    walker export --bvh walk.bvh --csv angles.csv

Bad input (unknown view, bad size, unusable output folder, an existing output without ``--overwrite``) prints
ONE line ``walker: error: ...`` on stderr and exits with code 2 before anything is written.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

__all__ = ["main", "build_parser", "parse_size"]

#: Exit code for bad input (argparse's own convention).
EXIT_USAGE = 2

_VIEWS = ("45", "side", "front")

#: Largest image the CLI renders (pixels): a frame's film, EXR and depth/id buffers stay within a few GB.
MAX_PIXELS = 8192 * 4096


class _UsageError(Exception):
    """Bad command-line input: reported as one line on stderr, exit code 2."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line (no usage dump) so scripts can parse stderr."""

    def error(self, message):
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480); ValueError naming ``--size`` and the allowed form otherwise."""
    parts = str(text).lower().split("x")
    try:
        w, h = (int(p) for p in parts)
    except ValueError:
        raise ValueError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 640x480), got {text!r}") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise ValueError(f"--size must have width and height in [1, 16384] pixels, got {text!r}")
    if w * h > MAX_PIXELS:
        raise ValueError(f"--size must have at most {MAX_PIXELS:,} pixels (e.g. 8192x4096), got {text!r} "
                         f"({w * h:,})")
    return w, h


def _add_motion_args(p: argparse.ArgumentParser, steps_default: int = 4) -> None:
    g = p.add_argument_group("walk")
    g.add_argument("--speed", type=float, default=1.3, help="walking speed, m/s (default 1.3)")
    g.add_argument("--steps", type=int, default=steps_default, help=f"number of steps (default {steps_default})")
    g.add_argument("--samples-per-step", type=int, default=25, metavar="N",
                   help="frames per step (default 25)")
    g.add_argument("--height-m", type=float, default=1.75, help="stature of the walker, metres (default 1.75)")
    g.add_argument("--start", default="steady", help="steady (default: in mid-stride) or standing (from quiet "
                   "standing, one extra short first step)")
    g.add_argument("--stop", default="steady", help="steady (default) or standing (slow down and stand still)")
    g.add_argument("--from-standing", action="store_true", help="shorthand for --start standing --stop standing")


def _add_render_args(p: argparse.ArgumentParser, out_default: str) -> None:
    g = p.add_argument_group("rendering")
    g.add_argument("--size", default="640x480", help="image size WIDTHxHEIGHT in pixels (default 640x480)")
    g.add_argument("--out", default=out_default, help=f"output folder (default {out_default})")
    g.add_argument("--workers", type=int, default=None,
                   help="render processes (default: the fastest for this machine)")
    g.add_argument("--overwrite", action="store_true", help="replace existing output files")
    g.add_argument("--depth", action="store_true", help="add a depth channel Z (metres) to the EXR frames")
    g.add_argument("--segment-ids", action="store_true", help="add a segment_id channel (uint32) to the EXRs")
    g.add_argument("--no-preview", action="store_true", help="skip preview.png, sequence.gif and strobe.png")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("--no-floor", action="store_true", help="leave out the floor plane")
    g.add_argument("--compression", default="zip", help="EXR compression: zip (default), zstd, piz, rle, none")


def build_parser() -> argparse.ArgumentParser:
    """The ``walker`` argument parser with the subcommands render, sweep, plot and export."""
    parser = _Parser(prog="walker", description="Walk a kinematic human model (Emiris et al.) and render it "
                     "with Mitsuba 3.")
    sub = parser.add_subparsers(dest="command", metavar="{render,sweep,plot,export}", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("render", help="render a walk to EXR frames and previews",
                       description="Render a straight walk to EXR frames (frame_0000.exr ...), preview.png, "
                       "sequence.gif and strobe.png.")
    _add_motion_args(p)
    p.add_argument("--view", default="45", help="camera view: 45, side or front (default 45)")
    p.add_argument("--fixed", action="store_true", help="a fixed camera framing the whole walk "
                   "(default: the camera follows the walker)")
    _add_render_args(p, "frames")

    p = sub.add_parser("sweep", help="render a walk along a scripted camera sweep (TOML)",
                       description="Render a walk with the camera following a sweep of shots from a TOML "
                       "file (or a built-in sweep name: 45, side). The walk gets enough frames for the sweep.")
    p.add_argument("shots", help="sweep TOML file, or a built-in sweep name (45, side)")
    _add_motion_args(p)
    _add_render_args(p, "sweep")

    p = sub.add_parser("plot", help="plot joint-angle profiles over a gait cycle (needs matplotlib)",
                       description="Plot joint-angle profiles over one gait cycle (like the paper's Figures 9 "
                       "and 10) to an image file. Needs the optional extra: pip install \"walker[plot]\".")
    _add_motion_args(p)
    p.add_argument("--out", default=None, help="image file, .png/.pdf/.svg (default joint_profiles.png, or "
                   "clinical.png with --clinical)")
    p.add_argument("--clinical", action="store_true", help="the clinical gait report instead: pelvis, hip, knee, "
                   "ankle and foot progression angles over the gait cycle against adult norms")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")

    p = sub.add_parser("export", help="export the walk as BVH motion capture or clinical angles (CSV)",
                       description="Export the walk's skeleton motion as a BVH file (Blender, MotionBuilder...) "
                       "and/or its per-frame clinical gait angles as CSV.")
    _add_motion_args(p)
    p.add_argument("--bvh", default=None, help="BVH file to write")
    p.add_argument("--csv", default=None, help="CSV file of per-frame clinical angles (degrees) to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    return parser


def _make_motion(args, min_frames: int = 1):
    """The walk described by the motion arguments (``walker.walk`` on a ``walker.HumanModel``)."""
    import walker

    if args.steps < 1:
        raise ValueError(f"--steps must be an integer >= 1, got {args.steps}")
    sps = args.samples_per_step
    if sps < 2:
        raise ValueError(f"--samples-per-step must be an integer >= 2, got {sps}")
    needed = math.ceil(min_frames / args.steps)
    if needed > sps:
        print(f"walker: note: --samples-per-step raised from {sps} to {needed} so the walk has the sweep's "
              f"{min_frames} frames", file=sys.stderr)
        sps = needed
    try:
        model = walker.HumanModel(height=args.height_m)
    except ValueError as exc:
        raise ValueError(f"--height-m: {exc}") from None
    start, stop = ("standing", "standing") if args.from_standing else (args.start, args.stop)
    for flag, value in (("--start", start), ("--stop", stop)):
        if value not in ("steady", "standing"):
            raise ValueError(f"{flag} must be steady or standing, got {value!r}")
    try:
        return walker.walk(model, args.speed, args.steps, samples_per_step=sps, start=start, stop=stop)
    except ValueError as exc:
        raise ValueError(f"--speed/--steps: {exc}") from None


def _check_new_file(path: Path, overwrite: bool, flag: str) -> None:
    from walker.files import check_target

    try:
        check_target(path, overwrite)
    except FileExistsError:
        raise FileExistsError(f"{flag} {str(path)!r} already exists; add --overwrite to replace it") from None
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError, ValueError) as exc:
        raise type(exc)(f"{flag}: {exc}") from None


def _summary(files: list[Path], out_dir: Path, stream) -> None:
    frames = [p for p in files if p.suffix == ".exr"]
    others = [p for p in files if p.suffix != ".exr"]
    total = sum(p.stat().st_size for p in files)
    if frames:
        span = frames[0].name if len(frames) == 1 else f"{frames[0].name} .. {frames[-1].name}"
        print(f"wrote {len(frames)} EXR frame(s) to {out_dir}/: {span}", file=stream)
    for p in others:
        print(f"wrote {p}", file=stream)
    print(f"{len(files)} file(s), {total / 1e6:.1f} MB", file=stream)


def _cmd_render(args, sweep=None) -> int:
    from .exr import check_compression
    from .render import render_sequence

    width, height = parse_size(args.size)
    check_compression(args.compression)
    view = sweep
    options = {}
    if sweep is None:
        if args.view not in _VIEWS:
            raise ValueError(f"--view must be one of {', '.join(_VIEWS)}, got {args.view!r}")
        view = args.view
        if args.fixed:
            options["track"] = False
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {args.workers}")
    if not args.out.strip():
        raise ValueError("--out must name a folder, got an empty string")
    _check_out(Path(args.out))
    motion = _make_motion(args, min_frames=sweep.fixed_frames + 1 if sweep is not None else 1)
    with _os_errors("--out", args.out):
        files = render_sequence(motion, Path(args.out), view, width, height, workers=args.workers,
                                depth=args.depth, segment_ids=args.segment_ids, overwrite=args.overwrite,
                                preview=not args.no_preview, progress=not args.no_progress,
                                floor=not args.no_floor, compression=args.compression, **options)
    _summary(files, Path(args.out), sys.stdout)
    return 0


def _check_out(out: Path) -> None:
    """Fail early (before computing the walk) on an output folder that cannot be used."""
    import os

    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"--out {str(out)!r} exists and is not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"--out {str(out)!r} is not writable")


def _cmd_sweep(args) -> int:
    from .sweeps import load_sweep

    try:
        sweep = load_sweep(args.shots)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"shots: {exc}") from None
    return _cmd_render(args, sweep=sweep)


def _cmd_plot(args) -> int:
    if args.out is None:
        args.out = "clinical.png" if args.clinical else "joint_profiles.png"
    if not args.out.strip():
        raise ValueError("--out must name a file, got an empty string")
    least = 3 if args.clinical else 2
    if args.steps < least:
        raise ValueError(f"--steps must be >= {least} for a plot over one gait cycle of "
                         f"{'each side' if args.clinical else 'the right side'} (a cycle is two steps), "
                         f"got {args.steps}")
    out = Path(args.out)
    _check_new_file(out, args.overwrite, "--out")
    try:
        from walker.plot import plot_clinical, plot_joint_profiles
    except ImportError as exc:
        raise ImportError(f"walker plot is not available: {exc}") from None
    motion = _make_motion(args)
    draw = plot_clinical if args.clinical else plot_joint_profiles
    try:
        with _os_errors("--out", out):
            draw(motion, out, overwrite=args.overwrite)
    except ImportError as exc:
        raise ImportError(f"walker plot needs matplotlib: pip install \"walker[plot]\" ({exc})") from None
    print(f"wrote {out}")
    return 0


def _cmd_export(args) -> int:
    targets = [(flag, value) for flag, value in (("--bvh", args.bvh), ("--csv", args.csv)) if value is not None]
    if not targets:
        raise ValueError("give --bvh FILE and/or --csv FILE to say what to export")
    for flag, value in targets:
        if not value.strip():
            raise ValueError(f"{flag} must name a file, got an empty string")
        _check_new_file(Path(value), args.overwrite, flag)
    motion = _make_motion(args)
    from walker.clinical import write_csv

    for flag, value in targets:
        out = Path(value)
        with _os_errors(flag, out):
            if flag == "--bvh":
                motion.to_bvh(out, overwrite=args.overwrite)
            else:
                write_csv(motion, out, overwrite=args.overwrite)
        print(f"wrote {out} ({motion.n_frames} frames)")
    return 0


@contextlib.contextmanager
def _os_errors(flag: str, path):
    """Report an operating-system error while writing as ``flag 'path': reason`` (one line, exit 2)."""
    try:
        yield
    except FileExistsError:
        raise
    except OSError as exc:
        raise _OutputError(f"{flag} {str(path)!r}: {exc.strerror or exc}") from None


class _OutputError(Exception):
    """An output could not be written (disk full, a special file system...): one line, exit 2."""


_COMMANDS = {"render": _cmd_render, "sweep": _cmd_sweep, "plot": _cmd_plot, "export": _cmd_export}

#: Exceptions that mean bad input or environment: one line on stderr, exit code 2.
_USER_ERRORS = (_UsageError, _OutputError, ValueError, FileExistsError, FileNotFoundError, NotADirectoryError,
                IsADirectoryError, PermissionError, ImportError)


def main(argv=None) -> int:
    """Run the ``walker`` command line with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    0 on success (and for ``--help``), 2 for bad input with one ``walker: error: ...`` line on stderr.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return _COMMANDS[args.command](args)
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE
    except _USER_ERRORS as exc:
        message = " ".join(str(exc).split())
        print(f"walker: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("walker: interrupted", file=sys.stderr)
        return 130
    except (MemoryError, BrokenProcessPool) as exc:
        print(f"walker: error: rendering failed ({type(exc).__name__}: a worker ran out of memory or died); "
              "try a smaller --size or --workers 1", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
