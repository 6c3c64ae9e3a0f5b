"""The ``walker`` command line: render a walk to EXR frames, play a camera sweep, plot joint profiles, export BVH.

    walker render --speed 1.3 --steps 4 --view 45 --size 640x480 --out frames/
    walker render --from-standing --view side --fixed --out frames/
    walker sweep shots.toml --out sweep/
    walker batch jobs.toml --out dataset/ [--dask-local 2 | --scheduler tcp://host:8786]
    walker plot --out joint_profiles.png
    walker plot --clinical --out clinical.png
    walker export --bvh walk.bvh --csv angles.csv

Bad input (unknown view, bad size, unusable output folder, an existing output without ``--overwrite``) prints
ONE line ``walker: error: ...`` on stderr and exits with code 2 before anything is written.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .cli_cluster import add_batch_parser, add_cluster_args, check_cluster_args, cluster_executor, cmd_batch
from .cli_walk import add_motion_args, make_motion, parse_frames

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

    def parse_args(self, args=None, namespace=None):
        parsed = super().parse_args(args, namespace)
        for flag in ("out", "bvh", "csv", "usd", "motion", "shots", "jobs"):
            value = getattr(parsed, flag, None)
            if isinstance(value, str):
                try:
                    value.encode("utf-8")
                except UnicodeEncodeError:  # undecodable bytes in the name (os.fsdecode's surrogate escapes)
                    raise _UsageError(f"--{flag} must be a UTF-8 file name, got {value!r}") from None
        return parsed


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


def _add_output_args(p: argparse.ArgumentParser) -> None:
    """``--no-progress`` and ``--quiet``, the same on every subcommand."""
    g = p.add_argument_group("messages")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary (errors only)")


def _add_render_args(p: argparse.ArgumentParser, out_default: str) -> None:
    g = p.add_argument_group("rendering")
    g.add_argument("--size", default="640x480", help="image size WIDTHxHEIGHT in pixels (default 640x480)")
    g.add_argument("--out", default=out_default, help=f"output folder (default {out_default})")
    g.add_argument("--workers", type=int, default=None,
                   help="render processes, 1-64 (default: the fastest for this machine)")
    g.add_argument("--overwrite", action="store_true", help="replace existing output files")
    g.add_argument("--depth", action="store_true", help="add a depth channel (depth.Z, float32 metres along the "
                   "optical axis) to the EXR frames")
    g.add_argument("--segment-ids", action="store_true", help="add a segment-id channel (IndexOB.X, uint32: 0 "
                   "background, k + 1 segment k, 17 the floor) to the EXR frames")
    g.add_argument("--no-preview", action="store_true", help="skip preview.png, sequence.gif and strobe.png")
    g.add_argument("--no-floor", action="store_true", help="leave out the floor plane")
    g.add_argument("--compression", default="zip", help="EXR compression: zip (default), zstd, piz, rle, none")
    g = p.add_argument_group("frame files")
    colour = g.add_mutually_exclusive_group()
    colour.add_argument("--float32", action="store_true", help="float32 colour, for renderer regression work "
                        "(2.3 MB a 640x480 ZIP frame, about twice the write time); default: half floats (0.19 MB; "
                        "depth and ids stay float32 / uint32)")
    colour.add_argument("--half", action="store_true", help="half-float colour (the default)")
    g.add_argument("--cryptomatte", action="store_true", help="add a Cryptomatte layer (CryptoObject00) of the "
                   "16 segments and the floor for the compositor's Cryptomatte node")
    g.add_argument("--layout", default="standard", help="EXR channel names: standard (R,G,B,A, depth.Z, "
                   "IndexOB.X; default) or blender (ViewLayer.Combined.R, ViewLayer.Depth.Z, ...)")
    g.add_argument("--far-depth", type=float, default=None, metavar="METRES",
                   help="depth where nothing is hit (default inf; Blender uses 1e10)")
    g.add_argument("--owner", default=None, help="the EXR 'owner' attribute (default: none)")
    g.add_argument("--png", action="store_true", help="also write an 8-bit sRGB RGBA PNG per frame "
                   "(frame_0000.png ...)")
    g.add_argument("--no-exr", action="store_true", help="with --png: PNG frames only, no EXR")
    add_cluster_args(p)
    _add_output_args(p)


def _version() -> str:
    """``walker X.Y.Z (mitsuba A.B.C, Python ...)``, without importing the renderer."""
    import platform
    from importlib import metadata

    def ver(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return "not installed"

    return f"walker {ver('walker')} (mitsuba {ver('mitsuba')}, OpenEXR {ver('OpenEXR')}, Python {platform.python_version()})"


def build_parser() -> argparse.ArgumentParser:
    """The ``walker`` argument parser with the subcommands render, sweep, plot and export."""
    parser = _Parser(prog="walker", description="Walk a kinematic human model (Emiris et al.) and render it "
                     "with Mitsuba 3.", epilog="Run 'walker COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="{render,sweep,batch,plot,export}", parser_class=_Parser)

    p = sub.add_parser("render", help="render a walk to EXR frames and previews",
                       description="Render a walk (straight, along --waypoints, or a saved --motion) to EXR "
                       "frames (frame_0000.exr ...), preview.png, sequence.gif and strobe.png.")
    add_motion_args(p)
    p.add_argument("--view", default="45", help="camera view: 45, side or front (default 45)")
    p.add_argument("--fixed", action="store_true", help="a fixed camera framing the whole walk "
                   "(default: the camera follows the walker)")
    p.add_argument("--frames", default=None, metavar="START:STOP:STEP",
                   help="render only these motion frames (a Python slice, e.g. 0:100:2, or one index)")
    _add_render_args(p, "frames")

    p = sub.add_parser("sweep", help="render a walk along a scripted camera sweep (TOML)",
                       description="Render a walk with the camera following a sweep of shots from a TOML "
                       "file (or a built-in sweep name: 45, side). The walk gets enough steps for the sweep.")
    p.add_argument("shots", help="sweep TOML file, or a built-in sweep name (45, side)")
    add_motion_args(p)
    _add_render_args(p, "sweep")

    add_batch_parser(sub)

    p = sub.add_parser("plot", help="plot joint-angle profiles over a gait cycle (needs matplotlib)",
                       description="Plot joint-angle profiles over one gait cycle (like the paper's Figures 9 "
                       "and 10) to an image file. Needs the optional extra: pip install \"walker[plot]\".")
    add_motion_args(p, fps_default=None)
    p.add_argument("--out", default=None, help="image file in any format matplotlib writes: .png, .pdf, .svg, "
                   ".jpg, .tif, ... (default joint_profiles.png, or clinical.png with --clinical)")
    p.add_argument("--clinical", action="store_true", help="the clinical gait report instead: pelvis, hip, knee, "
                   "ankle and foot progression angles over the gait cycle against adult norms")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    _add_output_args(p)

    p = sub.add_parser("export", help="export the walk as USD, BVH motion capture or clinical angles (CSV)",
                       description="Export the walk as a USD scene (the 16 ellipsoids animated, the floor and a "
                       "camera: Blender, Houdini, Omniverse, usdview), its skeleton motion as BVH (Blender, "
                       "MotionBuilder...) and/or its per-frame clinical gait angles as CSV.")
    add_motion_args(p)
    p.add_argument("--usd", default=None, help="USD file to write: .usda (text), .usdc or .usd (binary); "
                   "needs the optional extra: pip install \"walker[usd]\"")
    p.add_argument("--camera", default=None, help="with --usd: the fixed camera of this view (45, side, front; "
                   "default 45) or none")
    p.add_argument("--bvh", default=None, help="BVH file to write")
    p.add_argument("--csv", default=None, help="CSV file of per-frame clinical angles (degrees) to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    _add_output_args(p)
    return parser


def _check_new_file(path: Path, overwrite: bool, flag: str) -> None:
    from walker.files import check_target

    try:
        check_target(path, overwrite)
    except FileExistsError:
        raise FileExistsError(f"{flag} {str(path)!r} already exists; add --overwrite to replace it") from None
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError, ValueError) as exc:
        raise type(exc)(f"{flag}: {exc}") from None
    except OSError as exc:  # a name too long, a loop of links, ...
        raise _OutputError(f"{flag} {str(path)!r}: {exc.strerror or exc}") from None


def _summary(files: list[Path], out_dir: Path, stream) -> None:
    """The job's files (``render_sequence``'s list; its ``kept``: those an earlier run of the job wrote)."""
    kept = set(getattr(files, "kept", ()))
    is_frame = [p.name.startswith("frame_") for p in files]
    others = [p for p, f in zip(files, is_frame) if not f]
    total = sum(p.stat().st_size for p in files)
    for kind, suffix in (("EXR", ".exr"), ("PNG", ".png")):
        frames = [p for p, f in zip(files, is_frame) if f and p.suffix == suffix]
        if frames:
            span = frames[0].name if len(frames) == 1 else f"{frames[0].name} .. {frames[-1].name}"
            n_kept = sum(p in kept for p in frames)
            note = f" ({n_kept} kept from an earlier run)" if n_kept else ""
            print(f"wrote {len(frames)} {kind} frame(s) to {out_dir}/: {span}{note}", file=stream)
    for p in others:
        print(f"wrote {p}" + (" (kept from an earlier run)" if p in kept else ""), file=stream)
    print(f"{len(files)} file(s), {total / 1e6:.1f} MB", file=stream)


def _cmd_render(args, sweep=None) -> int:
    from .exr import check_compression
    from .render import render_sequence

    width, height = parse_size(args.size)
    args.compression = args.compression.lower()
    try:
        check_compression(args.compression)
    except ValueError as exc:
        raise ValueError(f"--{exc}") from None
    view = sweep
    options = {}
    if sweep is None:
        if args.view not in _VIEWS:
            raise ValueError(f"--view must be one of {', '.join(_VIEWS)}, got {args.view!r}")
        view = args.view
        if args.fixed:
            options["track"] = False
    if args.workers is not None and not 1 <= args.workers <= 64:
        raise ValueError(f"--workers must be an integer in [1, 64], got {args.workers}")
    if not args.out.strip():
        raise ValueError("--out must name a folder, got an empty string")
    _check_out(Path(args.out))
    files_opts = _frame_file_options(args)
    check_cluster_args(args)
    motion = make_motion(args, min_frames=sweep.fixed_frames + 1 if sweep is not None else 1)
    frames = parse_frames(getattr(args, "frames", None), motion.n_frames)
    args.workers = _fit_workers(args, width, height)
    with cluster_executor(args) as executor, _os_errors("--out", args.out):
        if executor is not None:
            options.update(executor=executor, write_on=args.write_on)
        files = render_sequence(motion, Path(args.out), view, width, height, frames, workers=args.workers,
                                depth=args.depth, segment_ids=args.segment_ids, overwrite=args.overwrite,
                                preview=not args.no_preview, progress=not (args.no_progress or args.quiet),
                                floor=not args.no_floor, compression=args.compression, **files_opts, **options)
    if not args.quiet:
        _summary(files, Path(args.out), sys.stdout)
    return 0


def _fit_workers(args, width: int, height: int) -> int | None:
    """``--workers`` capped to the cores and the memory here (``_spawn.fitting_workers``), with a one-line note
    on stderr (none with --quiet); the default (None) and 1 as they are."""
    if args.workers is None or args.workers == 1:
        return args.workers
    from ._spawn import fitting_workers

    n, why = fitting_workers(args.workers, width, height, args.depth or args.segment_ids or args.cryptomatte)
    if why is not None and not args.quiet:
        print(f"walker: note: rendering with {n} worker{'s' if n > 1 else ''}, not --workers {args.workers}: "
              f"{why}", file=sys.stderr)
    return n


def _frame_file_options(args) -> dict:
    """``render_sequence`` keywords of the frame-file flags, checked."""
    from .exr import LAYOUTS

    if args.layout not in LAYOUTS:
        raise ValueError(f"--layout must be one of {', '.join(LAYOUTS)}, got {args.layout!r}")
    if args.far_depth is not None and not (0.0 < args.far_depth < float("inf")):
        raise ValueError(f"--far-depth must be a finite depth > 0 in metres (e.g. 1e10), got {args.far_depth:g}")
    if args.no_exr and not args.png:
        raise ValueError("--no-exr needs --png (otherwise no frame would be written)")
    exr_only = [f for f, on in (("--half", args.half), ("--float32", args.float32),
                                ("--cryptomatte", args.cryptomatte), ("--depth", args.depth),
                                ("--segment-ids", args.segment_ids)) if on]
    exr_only += [f for f, on in (("--layout", args.layout != "standard"), ("--far-depth", args.far_depth is not None),
                                 ("--owner", args.owner is not None), ("--compression", args.compression != "zip"))
                 if on]
    if args.no_exr and exr_only:
        raise ValueError(f"{', '.join(exr_only)} only apply to EXR frames; leave them out with --no-exr")
    if args.far_depth is not None and not args.depth:
        raise ValueError("--far-depth sets the depth channel's background: it needs --depth")
    if args.owner is not None and not args.owner.strip():
        raise ValueError("--owner must name someone, got an empty string")
    return {"half": None if args.no_exr else not args.float32, "cryptomatte": args.cryptomatte,
            "layout": args.layout, "far_depth": args.far_depth,
            "owner": args.owner, "png": args.png, "exr": not args.no_exr}


def _check_out(out: Path) -> None:
    """Fail early (before computing the walk) on an output folder that cannot be used
    (``outputs.check_out_dir``, its message naming ``--out``)."""
    from .outputs import check_out_dir

    try:
        check_out_dir(out)
    except (NotADirectoryError, PermissionError) as exc:
        raise type(exc)(str(exc).replace("out_dir ", "--out ", 1)) from None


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
    steps = args.steps if args.steps is not None else args.steps_default
    if args.motion is None and steps < least:
        raise ValueError(f"--steps must be >= {least} for a plot over one gait cycle of "
                         f"{'each side' if args.clinical else 'the right side'} (a cycle is two steps), "
                         f"got {steps}")
    out = Path(args.out)
    _check_new_file(out, args.overwrite, "--out")
    try:
        from walker.plot import plot_clinical, plot_joint_profiles
    except ImportError as exc:
        raise ImportError(f"walker plot is not available: {exc}") from None
    motion = make_motion(args)
    draw = plot_clinical if args.clinical else plot_joint_profiles
    try:
        with _os_errors("--out", out):
            try:
                draw(motion, out, overwrite=args.overwrite)
            except ValueError as exc:  # the file's name: say which flag gave it
                raise ValueError(f"--out: {exc}" if str(exc).startswith("path ") else str(exc)) from None
    except ImportError as exc:
        raise ImportError(f"walker plot needs matplotlib: pip install \"walker[plot]\" ({exc})") from None
    if not args.quiet:
        print(f"wrote {out}")
    return 0


def _usd_camera(motion, view: str):
    """The fixed camera of ``view`` framing the whole walk (640x480, the render default), or None for "none"."""
    if view == "none":
        return None
    from .cameras import view_camera

    return view_camera(motion, motion.n_frames // 2, view, 640, 480, track=False)


def _cmd_export(args) -> int:
    outputs = (("--usd", args.usd), ("--bvh", args.bvh), ("--csv", args.csv))
    targets = [(flag, value) for flag, value in outputs if value is not None]
    if not targets:
        raise ValueError("give --usd FILE, --bvh FILE and/or --csv FILE to say what to export")
    if args.camera is not None and args.usd is None:
        raise ValueError("--camera is the camera of the USD file: it needs --usd")
    args.camera = "45" if args.camera is None else args.camera
    if args.camera not in (*_VIEWS, "none"):
        raise ValueError(f"--camera must be one of {', '.join(_VIEWS)}, none; got {args.camera!r}")
    import os

    seen = {}
    for flag, value in targets:
        if not value.strip():
            raise ValueError(f"{flag} must name a file, got an empty string")
        key = os.path.abspath(value)
        if key in seen:
            raise ValueError(f"{seen[key]} and {flag} name the same file {value!r}: give each output its own file")
        seen[key] = flag
        _check_new_file(Path(value), args.overwrite, flag)
    if args.usd is not None:
        from walker.usd import FORMATS

        if Path(args.usd).suffix.lower() not in FORMATS:
            raise ValueError(f"--usd must end in one of {', '.join(FORMATS)}, got {args.usd!r}")
    motion = make_motion(args)
    from walker.clinical import write_csv

    from .scene import DEFAULT_COLORS

    for flag, value in targets:
        out = Path(value)
        with _os_errors(flag, out):
            if flag == "--usd":
                motion.to_usd(out, overwrite=args.overwrite, camera=_usd_camera(motion, args.camera),
                              colors=dict(DEFAULT_COLORS))
            elif flag == "--bvh":
                motion.to_bvh(out, overwrite=args.overwrite)
            else:
                write_csv(motion, out, overwrite=args.overwrite)
        if not args.quiet:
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


_COMMANDS = {"render": _cmd_render, "sweep": _cmd_sweep, "batch": cmd_batch, "plot": _cmd_plot, "export": _cmd_export}

#: Exceptions that mean bad input or environment: one line on stderr, exit code 2.
_USER_ERRORS = (_UsageError, _OutputError, ValueError, FileExistsError, FileNotFoundError, NotADirectoryError,
                IsADirectoryError, PermissionError, ImportError)


def main(argv=None) -> int:
    """Run the ``walker`` command line with ``argv`` (default ``sys.argv[1:]``); return the exit code.

    0 on success (and for ``--help``), 2 for bad input with one ``walker: error: ...`` line on stderr.
    SIGTERM and SIGHUP stop it as Ctrl-C does (the same cleanup, one line on stderr; ``_spawn.terminating_signals``,
    not where they are ignored, e.g. under nohup), and the exit code is 128 + the signal's number: 130 for
    SIGINT, 143 for SIGTERM, 129 for SIGHUP. Render workers die with this process, even on SIGKILL.
    """
    from ._spawn import Terminated, terminating_signals

    code = 1
    with terminating_signals() as caught, contextlib.suppress(Terminated):  # one that arrives as _main returns
        code = _main(argv)
    return code if caught.signum is None else 128 + caught.signum


def _main(argv) -> int:
    from .executors import FrameFailedError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:  # bare `walker`: the overview, not an error
            parser.print_help()
            return 0
        return _COMMANDS[args.command](args)
    except SystemExit as exc:  # --help / --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_USAGE
    except _USER_ERRORS as exc:
        message = " ".join(str(exc).split())
        print(f"walker: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:  # a render's exception says what it kept (render_sequence)
        kept = getattr(exc, "frames_kept", None)
        where = "" if kept is None else (f": {kept} of {exc.frames_total} frames kept in {exc.out_dir}/; run the "
                                         "same command again to resume")
        print(f"walker: interrupted{where}", file=sys.stderr)
        return 130
    except FrameFailedError as exc:  # a cluster's frame failed twice: which, where, and what the job kept
        kept = getattr(exc, "frames_kept", None)
        where = "" if not kept else (f"; {kept} of {exc.frames_total} frames kept in {exc.out_dir}/, run the same "
                                     "command again to resume")
        print(f"walker: error: {exc}{where}", file=sys.stderr)
        return 1
    except (MemoryError, BrokenProcessPool) as exc:
        print(f"walker: error: rendering failed ({type(exc).__name__}: a worker ran out of memory or died); "
              "try a smaller --size or --workers 1", file=sys.stderr)
        return 1
    except OSError as exc:  # any other refusal of the system (name too long, read-only, ...): one line
        print(f"walker: error: {_os_error_text(exc)}", file=sys.stderr)
        return EXIT_USAGE


def _os_error_text(exc: OSError) -> str:
    """``'path': reason`` of an OSError, the path shown with Python's escapes (it may not be printable)."""
    where = next((f for f in (exc.filename, exc.filename2) if f is not None), None)
    reason = exc.strerror or str(exc)
    return f"{str(where)!r}: {reason}" if where is not None else reason


if __name__ == "__main__":
    sys.exit(main())
