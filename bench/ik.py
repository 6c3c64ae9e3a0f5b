"""Benchmark of the limb kinematics: batched closed-form IK vs a per-pose loop vs rate control (Table 3).

Prints a table (or JSON with ``--json``): solves per second for batched ``chain.ik`` (a solve = one pose,
all eight branches, float64), a per-pose Python loop over the same solver (a smaller sample, extrapolated),
``chain.ik_nearest`` along a gait-length trajectory, and one ``chain.track`` step per pose (the
singularity-robust decoupled Jacobian scheme); then the paper's Table 3 question, closed-form IK per time
instant vs the singularity-robust Jacobian scheme, as measured ratios. Times are medians of repeats after a
warm-up call, ``time.perf_counter``.

Usage: ``python bench/ik.py [--json] [--repeats 7] [--big]`` (``--big`` adds a 10^6-pose batch).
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

#: Table 3 of the paper: operations per time instant (additions, multiplications, trigonometric calls).
PAPER_TABLE_3 = {
    "Arm Inverse Kinematics": (31, 45, 26),
    "Leg Inverse Kinematics": (32, 38, 29),
    "Singularity-Robust Arm Jacobian": (28, 66, 12),
    "Singularity-Robust Leg Jacobian": (28, 66, 12),
    "Inverse Arm Jacobian": (12, 24, 11),
    "Inverse Leg Jacobian": (12, 24, 11),
}


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def random_poses(chain, n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))
    return chain.fk(q)


def smooth_path(chain, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth joint path away from singularities and its tool poses (a gait-like periodic motion)."""
    w = np.linspace(0.0, 2 * np.pi, n)
    if isinstance(chain, walker.ElbowChain):
        q = np.stack([0.4 * np.sin(w), 0.3 + 0.3 * np.cos(w), 0.6 + 0.2 * np.sin(2 * w),
                      -0.9 + 0.3 * np.sin(w), 0.7 + 0.2 * np.cos(w), 0.3 * np.sin(w)], -1)
    else:
        q = np.stack([0.4 * np.sin(w), 1.1 + 0.3 * np.cos(w), 0.6 + 0.2 * np.sin(2 * w),
                      -0.9 + 0.3 * np.sin(w), 0.7 + 0.2 * np.cos(w), 0.3 * np.sin(w)], -1)
    return q, chain.fk(q)


def bench_chain(name: str, chain, repeats: int, big: bool) -> dict:
    out: dict = {"chain": name, "L_m": [chain.L1, chain.L2, chain.L3]}
    sizes = [1, 1000, 100_000] + ([1_000_000] if big else [])
    batched = {}
    for n in sizes:
        T = random_poses(chain, n, seed=n)
        t = median_time(lambda: chain.ik(T), repeats if n < 1_000_000 else max(3, repeats // 2))
        batched[n] = {"seconds": t, "solves_per_s": n / t}
    out["batched"] = batched

    n_loop = 2000
    T = random_poses(chain, n_loop, seed=1)

    def loop():
        for i in range(n_loop):
            chain.ik(T[i])
    t_loop = median_time(loop, max(3, repeats // 2))
    out["loop"] = {"poses": n_loop, "seconds": t_loop, "solves_per_s": n_loop / t_loop,
                   "extrapolated_1e5_s": t_loop * 1e5 / n_loop}

    n_traj = 5000
    q, Tp = smooth_path(chain, n_traj)
    t_near = median_time(lambda: chain.ik_nearest(Tp, q[0]), repeats)
    out["ik_nearest"] = {"poses": n_traj, "seconds": t_near, "poses_per_s": n_traj / t_near}

    n_track = 2000
    q, Tp = smooth_path(chain, n_track)
    t_track = median_time(lambda: chain.track(Tp, q[0], dt=1e-3, gain=100.0), max(3, repeats // 2))
    out["track"] = {"steps": n_track, "seconds": t_track, "steps_per_s": n_track / t_track,
                    "seconds_per_step": t_track / n_track}

    per_pose_batched = batched[100_000]["seconds"] / 100_000
    per_pose_loop = t_loop / n_loop
    per_step = t_track / n_track
    out["table3_measured"] = {
        "track_step_over_batched_ik": per_step / per_pose_batched,
        "track_step_over_loop_ik": per_step / per_pose_loop,
        "loop_ik_over_batched_ik": per_pose_loop / per_pose_batched,
    }
    return out


def machine() -> dict:
    return {"nproc": os.cpu_count(), "platform": platform.platform(), "machine": platform.machine(),
            "python": platform.python_version(), "numpy": np.__version__}


def print_table(res: dict) -> None:
    m = res["machine"]
    print(f"machine: nproc={m['nproc']} {m['machine']} {m['platform']}; python {m['python']}, "
          f"numpy {m['numpy']}; medians of {res['repeats']} repeats after warm-up, float64")
    print()
    print(f"{'chain':<12} {'measurement':<44} {'time':>12} {'rate':>16}")
    print("-" * 88)
    for c in res["chains"]:
        for n, b in c["batched"].items():
            print(f"{c['chain']:<12} {'ik batched, %d poses (8 branches each)' % int(n):<44} "
                  f"{b['seconds'] * 1e3:>9.3f} ms {b['solves_per_s']:>11.3g} /s")
        lp = c["loop"]
        print(f"{c['chain']:<12} {'ik per-pose Python loop, %d poses' % lp['poses']:<44} "
              f"{lp['seconds'] * 1e3:>9.3f} ms {lp['solves_per_s']:>11.3g} /s")
        print(f"{c['chain']:<12} {'  (extrapolated to 1e5 poses)':<44} {lp['extrapolated_1e5_s']:>10.3f} s")
        nr = c["ik_nearest"]
        print(f"{c['chain']:<12} {'ik_nearest, trajectory of %d poses' % nr['poses']:<44} "
              f"{nr['seconds'] * 1e3:>9.3f} ms {nr['poses_per_s']:>11.3g} /s")
        tr = c["track"]
        print(f"{c['chain']:<12} {'track (SR decoupled DLS), %d steps' % tr['steps']:<44} "
              f"{tr['seconds'] * 1e3:>9.3f} ms {tr['steps_per_s']:>11.3g} /s")
        print()
    print("Table 3 question: is closed-form IK per time instant cheaper than the singularity-robust Jacobian?")
    print(f"{'chain':<12} {'track step / batched IK':>26} {'track step / looped IK':>24} "
          f"{'looped / batched IK':>22}")
    for c in res["chains"]:
        r = c["table3_measured"]
        print(f"{c['chain']:<12} {r['track_step_over_batched_ik']:>25.1f}x {r['track_step_over_loop_ik']:>23.2f}x "
              f"{r['loop_ik_over_batched_ik']:>21.1f}x")
    print()
    print("Paper, Table 3 (operations per time instant: additions, multiplications, trig calls):")
    for k, (a, mm, t) in PAPER_TABLE_3.items():
        print(f"  {k:<34} a={a:<3} m={mm:<3} t={t:<3} total={a + mm + t}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print machine-readable JSON instead of a table")
    ap.add_argument("--repeats", type=int, default=7, help="timed repeats per measurement (median)")
    ap.add_argument("--big", action="store_true", help="also time a batch of 10^6 poses")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    chains = {"arm/elbow": walker.elbow(0.186, 0.146, 0.10), "leg/dual": walker.dual_elbow(0.43, 0.42, 0.12)}
    res = {"machine": machine(), "repeats": args.repeats,
           "chains": [bench_chain(k, c, args.repeats, args.big) for k, c in chains.items()]}
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print_table(res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
