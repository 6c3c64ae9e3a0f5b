"""Rendering benchmark: per-frame time split at 640x480, a 100-frame walk to EXR end to end,
Mitsuba against the NumPy reference tracer, and the cost of depth / segment-id channels.

    python bench/render.py [--frames 100] [--size 640x480] [--repeat 7]

Prints medians in milliseconds. Goals: overhead of render_sequence over a bare ``mi.render`` of the same
scenes <= 20 %; 100 frames at 640x480 to EXR within 10 s (scalar_rgb); a reference frame within 0.5 s.
Timings depend on what else runs on the machine: run it on an idle one (sequence rows show every run and
use the fastest).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import walker  # noqa: E402
from mitsuba_scenes import reference  # noqa: E402
from mitsuba_scenes.exr import write_exr  # noqa: E402
from mitsuba_scenes.mitsuba import ensure_variant, render_frame, scene_dict_from  # noqa: E402
from mitsuba_scenes.preview import to_srgb8  # noqa: E402
from mitsuba_scenes.render import _box_downscale, aux_channels, default_workers, render_sequence  # noqa: E402
from mitsuba_scenes.scene import describe  # noqa: E402


def _median_ms(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts)


def _row(label: str, ms: float, note: str = "") -> None:
    print(f"  {label:<44s} {ms:9.1f} ms  {note}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--skip-aov", action="store_true", help="skip the slow Mitsuba aov measurement")
    ap.add_argument("--seq-repeat", type=int, default=2, help="runs per sequence setup (the fastest is shown)")
    args = ap.parse_args(argv)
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
    rgb = np.array(img, dtype=np.float32)
    tmp = Path(tempfile.mkdtemp(prefix="walker_bench_"))
    try:
        rgba = render_frame(fs, alpha=True)  # the RGBA frame render_sequence writes
        for comp, half in (("zip", False), ("zip", True), ("zstd", False), ("zstd", True), ("none", False)):
            f = tmp / f"f_{comp}_{half}.exr"
            _row(f"EXR write ({comp}{', half' if half else ''})",
                 _median_ms(lambda: write_exr(f, rgba, overwrite=True, compression=comp, half=half), args.repeat),
                 f"{f.stat().st_size / 1e6:.2f} MB")
        _row("preview (tone map GIF thumbnail)", _median_ms(lambda: to_srgb8(_box_downscale(rgb, 2)), args.repeat))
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

        loaded = [mi.load_dict(scene_dict_from(describe(motion, f, "45", width, height))) for f in frames]

        def bare_sequence() -> float:
            t0 = time.perf_counter()
            for sc in loaded:
                mi.render(sc)
            return time.perf_counter() - t0

        bare_runs = [bare_sequence() for _ in range(2)]
        bare_total = min(bare_runs)
        runs_txt = ", ".join(f"{b:.2f}" for b in bare_runs)
        print(f"\n{n}-frame sequence end to end (render_sequence); baseline: bare mi.render of the same {n} "
              f"preloaded scenes, 2 threads = {bare_total:.2f} s (runs {runs_txt}):")
        for workers, comp, preview in ((1, "zip", True), (2, "zip", True), (None, "zip", True),
                                       (1, "zstd", True), (2, "zstd", True), (2, "zip", False)):
            runs = []
            for _ in range(args.seq_repeat):
                out = tmp / "seq"
                shutil.rmtree(out, ignore_errors=True)
                tm: dict = {}
                t = time.perf_counter()
                render_sequence(motion, out, "45", width, height, frames, workers=workers, compression=comp,
                                preview=preview, progress=False, timings=tm)
                runs.append((time.perf_counter() - t, tm))
            total, tm = min(runs, key=lambda r: r[0])
            over = total / bare_total - 1.0
            label = f"workers={workers} ({tm['workers']}), {comp}, previews={'on' if preview else 'off'}"
            print(f"  {label:<40s} {total:6.2f} s (runs {', '.join(f'{r[0]:.2f}' for r in runs)})  "
                  f"overhead {100 * over:+4.0f} %  [frames {tm['frames_wall']:.2f} s, previews "
                  f"{tm['previews']:.2f} s; per frame and worker: render {1e3 * tm['sum_render'] / n:.0f} ms, "
                  f"EXR {1e3 * tm['sum_exr'] / n:.0f} ms]")
        print(f"  (baseline again after the runs: {bare_sequence():.2f} s)")
        del loaded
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
