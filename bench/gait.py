"""Benchmark of walk(): full-body frames per second (issue 3 §6).

A 100-step walk at 50 samples per step (5001 frames): four limbs, body and head joints and the 16 ellipsoid
poses, vectorised over frames. Goal: >= 100,000 frames/s on the 2-core machine, i.e. the whole ``walk()`` in
<= 50 ms. Reported, as medians of repeats after a warm-up call (``time.perf_counter``):

- ``walk`` on the default straight path (the symmetry shortcut of Sections 3.2-3.3: one cycle of the right
  limbs is solved and the periodic figure repeated along the path);
- the same walk with ``symmetric=False`` (every limb solved over every frame) and the share of it spent in
  ``HumanModel.segment_poses`` over all frames;
- a turning walk of the same length (a polyline, solved directly).

Usage: ``python bench/gait.py [--json] [--repeats 7] [--steps 100] [--sps 50]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import walker  # noqa: E402


def median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--sps", type=int, default=50, help="samples per step")
    args = ap.parse_args(argv)

    model = walker.HumanModel(1.75)
    speed = 1.3
    turn = walker.Path([[0, 0], [20, 0], [35, 15], [35, 60]], speed)
    F = args.steps * args.sps + 1
    motion = walker.walk(model, speed, args.steps, args.sps, symmetric=False)
    cases = {
        "walk straight (symmetry shortcut)": lambda: walker.walk(model, speed, args.steps, args.sps),
        "walk straight, symmetric=False": lambda: walker.walk(model, speed, args.steps, args.sps,
                                                              symmetric=False),
        "  of which segment_poses (all frames)": lambda: model.segment_poses(motion.joints, motion.body),
        "walk with turns (solved directly)": lambda: walker.walk(model, speed, args.steps, args.sps, path=turn),
    }
    rows = []
    for name, fn in cases.items():
        reps = args.repeats if "shortcut" in name or "segment" in name else max(3, args.repeats // 2)
        t = median_time(fn, reps)
        rows.append({"case": name, "frames": F, "median_ms": 1e3 * t, "frames_per_s": F / t})

    info = {"machine": platform.machine(), "nproc": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "steps": args.steps, "samples_per_step": args.sps, "frames": F,
            "goal_frames_per_s": 100_000}
    if args.json:
        print(json.dumps({"info": info, "results": rows}, indent=2))
        return 0
    print(f"walk() benchmark: {F} frames ({args.steps} steps x {args.sps} samples + 1), "
          f"nproc={info['nproc']}, numpy {info['numpy']}, median of repeats after warm-up")
    print(f"{'case':42s} {'median ms':>10s} {'frames/s':>12s}")
    for r in rows:
        print(f"{r['case']:42s} {r['median_ms']:10.1f} {r['frames_per_s']:12,.0f}")
    best = rows[0]["frames_per_s"]
    print(f"goal >= 100,000 frames/s (walk <= {1e3 * F / 100_000:.0f} ms): "
          f"{'met' if best >= 100_000 else 'NOT met'} by the default straight walk")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
