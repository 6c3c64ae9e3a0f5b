"""Rendering benchmark: per-frame time split at 640x480, a 100-frame walk to EXR end to end against the
floor (bare renders of the same frames), Mitsuba against the NumPy reference tracer, and the cost of depth /
segment-id channels.

    python bench/render.py [--frames 100] [--size 640x480] [--repeat 7] [--seq-repeat 3] [--quick]

Prints medians in milliseconds. Goals: render_sequence with its defaults within 1.20x of the floor, and an
option within 1.05x; 100 frames at 640x480 to EXR within 10 s (scalar_rgb); a reference frame within 0.5 s.

The floor: a warmed pool of 2 spawn processes with 1 drjit thread each (``dr.set_thread_count(1)``, as
render_sequence's workers), each task ``mi.load_dict`` + ``mi.render`` + ``np.array`` of one of the same frames
(the scene dict is built in the worker from the picklable FrameScene: ~1 ms; Mitsuba's dicts do not pickle).
render_sequence's wall time includes what a caller waits for: describing the frames, starting its pool
(~0.3-0.4 s), writing the files and the previews. The cold row is a process's first render (the command
line); the defaults row follows it with the pool that call kept warm (``mitsuba_scenes._pool``: any later
render in the process, a batch, a notebook). Every run is taken between two runs of the floor, and its ratio
is against their mean: this shared machine's speed drifts by up to 10-15 % over minutes. A second floor runs
with the render workers' malloc settings (``worker.reuse_freed_memory``, ~5 % faster here): the "like"
column is against it, like for like. Rows are medians over ``--seq-repeat`` rounds, every setup once per
round, each run listed. ``--quick``: 3 repeats per split, 1 round, no aov and no workers-1-vs-2 sweep (~4
min); the full run ~12 min.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import walker  # noqa: E402
from mitsuba_scenes import reference  # noqa: E402
from mitsuba_scenes.exr import ZIP_LEVEL, ZIP_LEVEL_ENV, write_exr, zip_level_supported  # noqa: E402
from mitsuba_scenes.mitsuba import ensure_variant, render_frame, scene_dict_from, to_half  # noqa: E402
from mitsuba_scenes.preview import thumbnail  # noqa: E402
from mitsuba_scenes._pool import close_pool  # noqa: E402
from mitsuba_scenes.render import aux_channels, default_workers, render_sequence  # noqa: E402
from mitsuba_scenes.scene import describe  # noqa: E402
from mitsuba_scenes.worker import reuse_freed_memory  # noqa: E402


def _median_ms(fn, repeat: int, clock=time.perf_counter) -> float:
    """Median milliseconds of ``repeat`` calls of ``fn`` on ``clock`` (wall; ``time.process_time``: this
    process's CPU)."""
    ts = []
    for _ in range(repeat):
        t = clock()
        fn()
        ts.append(clock() - t)
    return 1e3 * statistics.median(ts)


def _row(label: str, ms: float, note: str = "") -> None:
    print(f"  {label:<50s} {ms:9.1f} ms  {note}")


class _env:
    """Set (value) or unset (None) an environment variable for a block; spawn workers started in it inherit it."""

    def __init__(self, name: str, value: str | None):
        self.name, self.value = name, value

    def __enter__(self):
        self.old = os.environ.get(self.name)
        if self.value is None:
            os.environ.pop(self.name, None)
        else:
            os.environ[self.name] = self.value

    def __exit__(self, *exc):
        if self.old is None:
            os.environ.pop(self.name, None)
        else:
            os.environ[self.name] = self.old


def _floor_init() -> None:
    """Floor pool worker: the scalar_rgb variant and 1 drjit thread, as render_sequence's workers."""
    import drjit as dr

    ensure_variant()
    dr.set_thread_count(1)


def _floor_init_malloc() -> None:
    """As ``_floor_init``, with the render pool workers' malloc settings (``worker.reuse_freed_memory``)."""
    _floor_init()
    reuse_freed_memory()


def _floor_task(fs) -> tuple:
    """One floor task: load, render and convert one frame; nothing big travels back."""
    import mitsuba as mi

    return np.array(mi.render(mi.load_dict(scene_dict_from(fs))), dtype=np.float32).shape


def _floor(pool, scenes) -> float:
    """Seconds for the warmed floor pool to do every task of ``scenes``."""
    t = time.perf_counter()
    for _ in pool.map(_floor_task, scenes):
        pass
    return time.perf_counter() - t


def _in_process(scenes) -> float:
    """Seconds for load_dict + render + np.array of ``scenes`` in this process (drjit's own threads)."""
    import mitsuba as mi

    t = time.perf_counter()
    for fs in scenes:
        np.array(mi.render(mi.load_dict(scene_dict_from(fs))), dtype=np.float32)
    return time.perf_counter() - t


#: The floor's row with the render pool workers' malloc settings (``worker.reuse_freed_memory``).
MALLOC_FLOOR = "floor, render workers' malloc settings"

#: The defaults with the render pool started inside the call (a process's first render; the command line).
COLD = "defaults, cold (pool started in the call)"

#: render_sequence setups against the floor: (label, keyword arguments, $WALKER_EXR_ZIP_LEVEL or None).
_SETUPS = (
    (COLD, {}, None),
    ("defaults (half, zip level 1)", {}, None),  # with the pool the call before kept warm (``_pool``)
    ("half=False (float32 zip level 1)", {"half": False}, None),
    ("float32, zip level 4 (before)", {"half": False}, "-1"),
    ("compression='zstd'", {"compression": "zstd"}, None),
    ("compression='none'", {"compression": "none"}, None),
    ("compression='none', float32", {"compression": "none", "half": False}, None),
    ("preview=False", {"preview": False}, None),
    ("compression='none', preview=False", {"compression": "none", "preview": False}, None),
    ("workers=1 (in-process, 2 drjit threads)", {"workers": 1}, None),
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--skip-aov", action="store_true", help="skip the slow Mitsuba aov measurement")
    ap.add_argument("--seq-repeat", type=int, default=None,
                    help="runs per sequence setup and of the floor (median); default 3, 1 with --quick")
    ap.add_argument("--quick", action="store_true",
                    help="fewer repeats: --repeat 3 --seq-repeat 1 --skip-aov, no workers-1-vs-2 sweep")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeat, args.skip_aov = min(args.repeat, 3), True
    if args.seq_repeat is None:
        args.seq_repeat = 1 if args.quick else 3
    width, height = (int(v) for v in args.size.split("x"))
    n = args.frames
    mi = ensure_variant()
    import drjit as dr

    print(f"machine: {dr.thread_count()} drjit threads, mitsuba {mi.__version__}, variant {mi.variant()}, "
          f"{width}x{height}, {n} frames")

    model = walker.HumanModel()
    steps = 4
    sps = -(-n // steps)
    t = time.perf_counter()
    motion = walker.walk(model, 1.3, steps, samples_per_step=sps)
    t_motion = time.perf_counter() - t
    frames = list(range(min(n, motion.n_frames)))
    n = len(frames)
    print(f"\nper-frame split (median of {args.repeat} over frames 0..{n - 1} in turn):")
    _row("motion: walker.walk per frame", 1e3 * t_motion / motion.n_frames, f"({motion.n_frames} frames)")

    k = iter(range(10**9))
    _row("describe (FrameScene)", _median_ms(lambda: describe(motion, frames[next(k) % n], "45", width, height),
                                             args.repeat))
    fs = describe(motion, frames[n // 2], "45", width, height)
    _row("scene dict (scene_dict_from)", _median_ms(lambda: scene_dict_from(fs), args.repeat))
    d = scene_dict_from(fs)
    _row("mi.load_dict", _median_ms(lambda: mi.load_dict(d), args.repeat))
    scene = mi.load_dict(d)
    mi.render(scene)
    bare = _median_ms(lambda: mi.render(scene), args.repeat)
    _row("mi.render (bare, 2 threads)", bare)
    img = mi.render(scene)
    _row("np.array(image)", _median_ms(lambda: np.array(img, dtype=np.float32), args.repeat))
    tmp = Path(tempfile.mkdtemp(prefix="walker_bench_"))
    try:
        rgba = render_frame(fs, alpha=True)  # the RGBA frame render_sequence writes
        print(f"  (EXR writes: CPU time of this process, median; zip level = {ZIP_LEVEL_ENV} or exr.ZIP_LEVEL; "
              f"level settable here: {zip_level_supported()})")
        for comp, half, level in (("zip", False, None), ("zip", False, "-1"), ("zips", False, None),
                                  ("zips", False, "-1"), ("zip", True, None), ("zip", True, "-1"),
                                  ("zstd", False, None), ("zstd", True, None), ("none", False, None)):
            f = tmp / f"f_{comp}_{half}.exr"
            lvl = "" if comp not in ("zip", "zips") else \
                (", level 4 (library default)" if level else f", level {ZIP_LEVEL}")
            with _env(ZIP_LEVEL_ENV, level):
                _row(f"EXR write ({comp}{', half' if half else ''}{lvl})",
                     _median_ms(lambda: write_exr(f, rgba, overwrite=True, compression=comp, half=half),
                                max(args.repeat, 5), time.process_time), f"{f.stat().st_size / 1e6:.3f} MB")
        f = tmp / "f_rgb.exr"
        _row(f"EXR write (zip, level {ZIP_LEVEL}, RGB without A)",
             _median_ms(lambda: write_exr(f, rgba[..., :3], overwrite=True), max(args.repeat, 5), time.process_time),
             f"{f.stat().st_size / 1e6:.3f} MB")
        _row("float16 colour: numpy astype", _median_ms(lambda: rgba.astype(np.float16), args.repeat))
        _row("float16 colour: mitsuba.to_half [used]", _median_ms(lambda: to_half(rgba), args.repeat),
             "(bit-identical)")
        rgba16 = to_half(rgba)
        _row("GIF thumbnail (preview.thumbnail, 2x2)", _median_ms(lambda: thumbnail(rgba16, 2), args.repeat))
        dr.set_thread_count(1)
        mi.render(scene)
        _row("mi.render, 1 drjit thread", _median_ms(lambda: mi.render(scene), args.repeat))
        dr.set_thread_count(2)

        print("\nreference tracer (NumPy, float64) on the same frame:")
        _row("reference.render (shading + shadow rays)", _median_ms(lambda: reference.render(fs), 3))
        _row("reference.render(shadows=False)", _median_ms(lambda: reference.render(fs, shadows=False), 3))
        _row("reference.hits (primary hits only)", _median_ms(lambda: reference.hits(fs), 3))

        print("\ndepth and segment-id channels (choice: the analytic tracer, see render.aux_channels):")
        _row("aux_channels(depth, segment_ids) [used]", _median_ms(lambda: aux_channels(fs, True, True), 3))
        depth_dict = scene_dict_from(fs, integrator={"type": "depth"})
        s_depth = mi.load_dict(depth_dict)
        mi.render(s_depth)
        _row("Mitsuba 'depth' integrator (depth only)", _median_ms(lambda: mi.render(s_depth), 3))
        if not args.skip_aov:
            aov = {"type": "aov", "aovs": "dd:depth,si:shape_index",
                   "img": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}}
            s_aov = mi.load_dict(scene_dict_from(fs, integrator=aov))
            mi.render(s_aov)
            _row("Mitsuba 'aov' (direct + depth + shape_index)", _median_ms(lambda: mi.render(s_aov), 3),
                 "(replaces the direct render)")

        scenes = [describe(motion, f, "45", width, height) for f in frames]
        loaded = [mi.load_dict(scene_dict_from(fs_)) for fs_ in scenes]

        def bare_sequence() -> float:
            t0 = time.perf_counter()
            for sc in loaded:
                mi.render(sc)
            return time.perf_counter() - t0

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(2, mp_context=ctx, initializer=_floor_init) as floor_pool, \
                ProcessPoolExecutor(2, mp_context=ctx, initializer=_floor_init_malloc) as malloc_pool:
            _floor(floor_pool, scenes[:4])  # starts and warms both workers
            _floor(malloc_pool, scenes[:4])

            def sequence(kwargs, level, cold):
                def run():
                    out = tmp / "seq"
                    shutil.rmtree(out, ignore_errors=True)
                    tm: dict = {}
                    if cold:
                        close_pool()  # the pool the previous setup left warm
                    with _env(ZIP_LEVEL_ENV, level):
                        t = time.perf_counter()
                        render_sequence(motion, out, "45", width, height, frames, progress=False, timings=tm,
                                        **kwargs)
                        return time.perf_counter() - t, tm
                return run

            items = {MALLOC_FLOOR: lambda: (_floor(malloc_pool, scenes), None),
                     "1x2": lambda: (_in_process(scenes), None), "1x2 preloaded": lambda: (bare_sequence(), None)}
            items.update({label: sequence(kwargs, level, label == COLD) for label, kwargs, level in _SETUPS})
            # each run between two runs of the floor: wall / their mean follows the machine's drift
            rows: dict[str, list] = {"floor": [], **{label: [] for label in items}}
            for _ in range(args.seq_repeat):  # rounds: every setup once per round
                before = _floor(floor_pool, scenes)
                rows["floor"].append((before, None, before))
                for label, run in items.items():
                    wall, tm = run()
                    after = _floor(floor_pool, scenes)
                    rows[label].append((wall, tm, 0.5 * (before + after)))
                    before = after
        del loaded
        print(f"\n{n}-frame sequence end to end against the floor (bare: 2 spawn processes x 1 drjit thread, warmed, "
              f"load_dict + render + np.array of the same {n} frames), median of {args.seq_repeat} rounds; ratio = "
              "median of wall / the mean\n  of the floor runs just before and after it (the machine's speed drifts); "
              "like = that ratio / the same round's ratio of the floor\n  with the render workers' malloc settings "
              "(like for like):")
        print(f"  {'setup':<42s} {'wall':>7s} {'ratio':>6s} {'like':>6s}  runs; [frames s, previews s; per frame and "
              f"worker: render, EXR+PNG, preview ms]")
        notes = {"floor": "2 spawn x 1 thread", MALLOC_FLOOR: "the same, worker.reuse_freed_memory()",
                 "1x2": "in-process, 2 drjit threads, load_dict + render + np.array",
                 "1x2 preloaded": "in-process, 2 threads, mi.render only of preloaded scenes"}
        malloc = [r[0] / r[2] for r in rows[MALLOC_FLOOR]]
        for label, runs in rows.items():
            total = statistics.median(r[0] for r in runs)
            tm = min(runs, key=lambda r: abs(r[0] - total))[1]  # the median run's split
            split = notes.get(label, "")
            if tm:
                split = (f"[{tm['workers']} worker(s); {tm['frames_wall']:.2f} s, {tm['previews']:.2f} s; "
                         f"{1e3 * tm['sum_render'] / n:.0f}, {1e3 * tm['sum_exr'] / n:.0f}, "
                         f"{1e3 * tm['sum_preview'] / n:.1f} ms]")
            ratio = statistics.median(r[0] / r[2] for r in runs)
            like = statistics.median(r[0] / r[2] / m for r, m in zip(runs, malloc))
            listed = ", ".join(f"{r[0]:.2f}" for r in runs)
            print(f"  {label:<42s} {total:6.2f}s {ratio:5.2f}x {like:5.2f}x  ({listed}) {split}")
        if args.quick:
            return 0
        print("\nworkers=1 vs 2 by sequence length (zip, previews on) -> render.default_workers threshold:")
        for w_, h_ in ((320, 240), (width, height)):
            for count in (8, 16, 32):
                row = []
                for workers in (1, 2):
                    out = tmp / "cross"
                    shutil.rmtree(out, ignore_errors=True)
                    t = time.perf_counter()
                    render_sequence(motion, out, "45", w_, h_, frames[:count], workers=workers, progress=False)
                    row.append(time.perf_counter() - t)
                print(f"  {w_}x{h_} {count:3d} frames: workers=1 {row[0]:6.2f} s, workers=2 {row[1]:6.2f} s, "
                      f"default picks {default_workers(count, w_, h_)}")
        print("\npool start-up (2 spawn workers importing mitsuba, 2 frames):")
        out = tmp / "startup"
        t = time.perf_counter()
        render_sequence(motion, out, "45", 16, 12, frames[:2], workers=2, preview=False, progress=False)
        _row("render_sequence 2 tiny frames, workers=2", 1e3 * (time.perf_counter() - t))
        shutil.rmtree(out)
        t = time.perf_counter()
        render_sequence(motion, out, "45", 16, 12, frames[:2], workers=1, preview=False, progress=False)
        _row("render_sequence 2 tiny frames, workers=1", 1e3 * (time.perf_counter() - t))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
