"""Scaling benchmark: frames/s against workers on this machine (the local spawn pool, a Dask LocalCluster writing
on the workers or on the client), the per-task overhead of each, and a projection to many machines.

    python bench/scale.py [--frames 60] [--size 640x480] [--repeat 3] [--quick]
        [--project-walks 1000] [--project-frames 200] [--project-workers 10,50,200]
        [--bandwidth-gbit 1] [--fs-gbit 10] [--client-write-mb-s MEASURED]

1. Scaling: render_sequence of one walk (``--frames`` frames at ``--size``, previews on unless stated), each run
   into a fresh temporary folder (nothing kept or resumed), median of ``--repeat`` rounds, the setups of a group
   taken in turn in every round. Groups: the local pool (``workers=1`` renders in this process with drjit's own
   threads, ``workers=2`` starts a spawn pool of 2 x 1 drjit thread inside the call, so its wall includes that
   start-up), then per worker count (1, 2) one Dask LocalCluster (``_dask.local_client``: processes x 1 thread,
   127.0.0.1), started once and warmed by a small render of both write modes before timing.
2. Overhead per task: (a) the slope of wall time against frame count for tiny frames (16x12, previews off; the
   frames at ``n_small`` and ``n_small + n_extra``), times the task slots, minus the in-task time the workers
   report (``timings``): what each frame costs beyond its own work (submit, describe, pickle, scheduler, result,
   check or write on the client); start-up cancels in the difference. (b) The same at full size:
   frames-stage wall x slots / frames - in-task time per frame. (c) The bare executor: a no-op task with the
   same queue depth (4 per slot), per task and per slot. Head CPU: CPU seconds of this process (client, and for
   a LocalCluster also the scheduler, which runs in it) per frame, the describe and preview stages' wall
   subtracted.
3. Projection to N worker slots (one per core, elsewhere): the model is printed with the table; it uses this
   run's in-task time, overhead, head CPU, fixed client cost, strobe task, cluster start-up and frame bytes.

``--quick``: 16 frames, 1 round, fewer tiny frames (~1 min). Defaults: ~5 min on 2 cores.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import multiprocessing
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import walker  # noqa: E402
from mitsuba_scenes import _dask  # noqa: E402
from mitsuba_scenes.executors import QUEUE_PER_THREAD, frames_per_task  # noqa: E402
from mitsuba_scenes.worker import prepare_worker  # noqa: E402
from mitsuba_scenes.render import render_sequence  # noqa: E402
from mitsuba_scenes.scene import describe  # noqa: E402
from mitsuba_scenes.strobe import held_frames, strobe_frames, strobe_scene  # noqa: E402

#: Dask's own statement of its per-task cost (https://distributed.dask.org/en/latest/, "Motivation").
DASK_DOC_TASK_MS = 1.0


def _identity(x):
    return x


def _task_cost(scenes, strobe) -> tuple:
    """In a worker: medians over ``scenes`` of (wall, CPU) seconds of one frame's own work as ``worker.render_job``
    does it (RGBA render, ZIP EXR write, GIF thumbnail), then (wall, CPU) of the strobe still. CPU is this
    process's (drjit's thread included), so that the projection's cores are not slowed by this machine's load."""
    import os as _os
    import statistics as _st
    import tempfile as _tf
    import time as _time

    from mitsuba_scenes.exr import write_exr
    from mitsuba_scenes.mitsuba import render_frame
    from mitsuba_scenes.preview import to_srgb8

    walls, cpus = [], []
    with _tf.TemporaryDirectory(prefix="walker-cost-") as d:
        for k, fs in enumerate(scenes):
            t, c = _time.perf_counter(), _time.process_time()
            rgba = render_frame(fs, alpha=True)
            write_exr(_os.path.join(d, f"f{k}.exr"), rgba)
            rgb = rgba[..., :3]
            to_srgb8(0.25 * (rgb[0::2, 0::2] + rgb[1::2, 0::2] + rgb[0::2, 1::2] + rgb[1::2, 1::2]))  # 2x2 thumbnail
            walls.append(_time.perf_counter() - t)
            cpus.append(_time.process_time() - c)
    t, c = _time.perf_counter(), _time.process_time()
    render_frame(strobe)  # as render_sequence's strobe task
    return _st.median(walls), _st.median(cpus), _time.perf_counter() - t, _time.process_time() - c


class _Run:
    """One render_sequence call: wall, CPU of this process, stage timings, frame bytes."""

    def __init__(self, wall: float, cpu: float, tm: dict, n: int, frame_bytes: float):
        self.wall, self.cpu, self.tm, self.n, self.frame_bytes = wall, cpu, tm, n, frame_bytes

    @property
    def task(self) -> float:
        """In-task seconds per frame (render + aux + EXR + preview thumbnails), as the workers measured."""
        tm = self.tm
        return sum(tm.get(f"sum_{k}", 0.0) for k in ("render", "aux", "exr", "preview")) / self.n

    @property
    def head_cpu(self) -> float:
        """CPU seconds of this process per frame, the (CPU-bound, single-threaded) describe and previews stages
        subtracted."""
        return max(0.0, self.cpu - self.tm["describe"] - self.tm["previews"]) / self.n

    def overhead(self, slots: int) -> float:
        """Frames-stage wall x slots / frames - in-task time: the per-frame cost beyond the frame's own work."""
        return self.tm["frames_wall"] * slots / self.n - self.task


def _render(tmp: Path, motion, frames, width, height, **kwargs) -> _Run:
    out = Path(tempfile.mkdtemp(prefix="seq_", dir=tmp))  # fresh: nothing kept or resumed
    tm: dict = {}
    c, t = time.process_time(), time.perf_counter()
    render_sequence(motion, out, "45", width, height, frames, progress=False, timings=tm, **kwargs)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    exrs = list(out.glob("frame_*.exr"))
    size = sum(p.stat().st_size for p in exrs) / max(1, len(exrs))
    shutil.rmtree(out, ignore_errors=True)
    return _Run(wall, cpu, tm, len(frames), size)


def _median_run(runs: list[_Run]) -> _Run:
    wall = statistics.median(r.wall for r in runs)
    return min(runs, key=lambda r: abs(r.wall - wall))


def _med(runs, attr):
    return statistics.median(getattr(r, attr) for r in runs)


def _noop_per_task(pool: cf.Executor, slots: int, count: int) -> tuple[float, float]:
    """(wall, CPU of this process) seconds per no-op task through ``pool``, ``QUEUE_PER_THREAD`` per slot in
    flight (as run_executor)."""
    t, c = time.perf_counter(), time.process_time()
    active = {pool.submit(_identity, k) for k in range(min(count, QUEUE_PER_THREAD * slots))}
    left = count - len(active)
    while active:
        done, active = cf.wait(active, return_when=cf.FIRST_COMPLETED)
        for f in done:
            f.result()
        k = min(left, len(done))
        active |= {pool.submit(_identity, i) for i in range(k)}
        left -= k
    return (time.perf_counter() - t) / count, (time.process_time() - c) / count


def _noop_median(pool, slots, count) -> tuple[float, float]:
    """Medians of 3 ``_noop_per_task`` after a warm-up."""
    _noop_per_task(pool, slots, 8)
    ms = [_noop_per_task(pool, slots, count) for _ in range(3)]
    return statistics.median(m[0] for m in ms), statistics.median(m[1] for m in ms)


def _tiny_slope(tmp, motion, n_small, n_extra, repeat, slots, **kwargs) -> tuple[float, float, float]:
    """Tiny frames (16x12, previews off): (wall seconds per extra frame, in-task seconds per frame, head CPU
    seconds per extra frame), medians of ``repeat`` pairs."""
    small, large = list(range(n_small)), list(range(n_small + n_extra))
    slopes, tasks, cpus = [], [], []
    for _ in range(repeat):
        a = _render(tmp, motion, small, 16, 12, preview=False, **kwargs)
        b = _render(tmp, motion, large, 16, 12, preview=False, **kwargs)
        slopes.append((b.tm["frames_wall"] - a.tm["frames_wall"]) / n_extra)
        tasks.append(b.task)
        cpus.append((b.cpu - a.cpu) / n_extra)
    return statistics.median(slopes), statistics.median(tasks), statistics.median(cpus)


def _scaling_row(label, runs: list[_Run], slots, base_fps=None, head=True) -> float:
    r = _median_run(runs)
    fps = r.n / r.wall
    rel = f"{fps / base_fps:5.2f}x" if base_fps else "     "
    hd = f"{1e3 * r.head_cpu:5.1f}" if head else "    -"
    print(f"  {label:<44s} {r.wall:6.2f}s {fps:6.1f} {rel} {r.n / r.tm['frames_wall']:6.1f}  "
          f"{1e3 * r.task:5.0f} {1e3 * r.overhead(slots):6.0f} {hd}  "
          f"({', '.join(f'{x.wall:.2f}' for x in runs)})")
    return fps


_HEADER = (f"  {'setup':<44s} {'wall':>7s} {'fr/s':>6s} {'vs 1':>6s} {'stage':>6s}  {'task':>5s} {'ovh':>6s} "
           f"{'head':>5s}  runs (s)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--repeat", type=int, default=3, help="rounds of the scaling runs (median)")
    ap.add_argument("--quick", action="store_true", help="--frames 16 --repeat 1, fewer tiny frames (~1 min)")
    ap.add_argument("--project-walks", type=int, default=1000)
    ap.add_argument("--project-frames", type=int, default=200)
    ap.add_argument("--project-workers", default="10,50,200", help="worker slots (cores), comma-separated")
    ap.add_argument("--bandwidth-gbit", type=float, default=1.0, help="the client's network link, Gbit/s")
    ap.add_argument("--fs-gbit", type=float, default=10.0,
                    help="the shared folder's bandwidth for write_on=workers, Gbit/s (assumed)")
    ap.add_argument("--client-write-mb-s", type=float, default=None,
                    help="the client's disk write rate, MB/s (default: measured here, into the temp folder)")
    ap.add_argument("--noop-tasks", type=int, default=200, help="no-op tasks per executor overhead measurement")
    args = ap.parse_args(argv)
    if args.quick:
        args.frames, args.repeat = min(args.frames, 16), 1
    n_small, n_extra, tiny_repeat = (8, 24, 1) if args.quick else (8, 96, 3)
    noops = 60 if args.quick else args.noop_tasks
    width, height = (int(v) for v in args.size.split("x"))
    model = walker.HumanModel()
    steps = 4
    motion = walker.walk(model, 1.3, steps, samples_per_step=-(-args.frames // steps))
    frames = list(range(min(args.frames, motion.n_frames)))
    n = len(frames)
    tiny_motion = walker.walk(model, 1.3, steps, samples_per_step=-(-(n_small + n_extra) // steps))
    strobe = strobe_scene(motion, strobe_frames(frames, 6, held_frames(motion, frames)), "45", width, height)
    print(f"{multiprocessing.cpu_count()} cores; {n} frames at {width}x{height}, view 45, half-float ZIP EXR "
          "(the defaults); "
          f"median of {args.repeat} round(s)")
    print("columns: wall = the call; fr/s = frames / wall; vs 1 = against the group's 1-slot row; stage = frames / "
          "frames-stage wall;\n  task = in-task ms per frame (render + EXR + thumbnail, on the worker); ovh = stage "
          "wall x slots / frames - task (ms);\n  head = CPU ms per frame of this process (client; with Dask also "
          "the scheduler), describe and previews subtracted")

    tmp = Path(tempfile.mkdtemp(prefix="walker_scale_"))
    res: dict = {}
    try:
        # ---- local pool -------------------------------------------------------------------------------------
        local = {"workers=1 (in-process, drjit's 2 threads)": (dict(workers=1), 1),
                 "workers=2 (spawn pool, started in the call)": (dict(workers=2), 2),
                 "workers=2, preview=False": (dict(workers=2, preview=False), 2)}
        runs = {k: [] for k in local}
        _render(tmp, motion, frames[:2], width, height, workers=1)  # imports, variant, caches
        for _ in range(args.repeat):
            for label, (kw, _s) in local.items():
                runs[label].append(_render(tmp, motion, frames, width, height, **kw))
        print(f"\n1. frames/s against workers, {n} frames {width}x{height}\n" + _HEADER)
        print("  local (this process / render_sequence's own spawn pool)")
        base = None
        for label, (kw, slots) in local.items():
            fps = _scaling_row(label, runs[label], slots, base, head=slots > 1)
            base = base or fps
        res["local"] = runs

        # tiny frames and no-op on the local pool
        ovh_rows = []
        s_pool, task_pool, cpu_pool = _tiny_slope(tmp, tiny_motion, n_small, n_extra, tiny_repeat, 2, workers=2)
        s_inproc, task_inproc, cpu_inproc = _tiny_slope(tmp, tiny_motion, n_small, n_extra, tiny_repeat, 1, workers=1)
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(2, mp_context=ctx, initializer=prepare_worker) as pool:
            noop_pool = _noop_median(pool, 2, noops)
            _render(tmp, tiny_motion, [0, 1, 2, 3], 16, 12, preview=False, executor=pool)  # warm
            s_ex, task_ex, cpu_ex = _tiny_slope(tmp, tiny_motion, n_small, n_extra, tiny_repeat, 2, executor=pool)
        ovh_rows.append(("local, workers=1 (in-process)", 1, s_inproc, task_inproc, cpu_inproc, None))
        ovh_rows.append(("local spawn pool, workers=2 (its start-up)", 2, s_pool, task_pool, cpu_pool, None))
        ovh_rows.append(("executor=ProcessPoolExecutor(2), warmed", 2, s_ex, task_ex, cpu_ex, noop_pool))

        # ---- Dask LocalCluster, 1 and 2 workers --------------------------------------------------------------
        dask_setups = {"write_on=workers": dict(write_on="workers"), "write_on=client": dict(write_on="client"),
                       "write_on=workers, preview=False": dict(write_on="workers", preview=False),
                       "write_on=client, preview=False": dict(write_on="client", preview=False)}
        for workers in (1, 2):
            t = time.perf_counter()
            with _dask.local_client(workers) as client:
                t_cluster = time.perf_counter() - t
                t = time.perf_counter()
                for mode in ("workers", "client"):  # warm: plugin, imports in the workers, both write modes
                    _render(tmp, motion, frames[:2 * workers], width, height, executor=client, write_on=mode)
                t_warm = time.perf_counter() - t
                setups = dask_setups
                runs = {k: [] for k in setups}
                for _ in range(args.repeat):
                    for label, kw in setups.items():
                        runs[label].append(_render(tmp, motion, frames, width, height, executor=client, **kw))
                res[f"dask{workers}"] = dict(runs=runs, t_cluster=t_cluster, t_warm=t_warm)
                for label, kw in list(dask_setups.items())[:2]:
                    s, task, cpu = _tiny_slope(tmp, tiny_motion, n_small, n_extra, tiny_repeat, workers,
                                               executor=client, **kw)
                    noop = None
                    if label == "write_on=workers":
                        noop = _noop_median(client.get_executor(pure=False), workers, noops)
                    ovh_rows.append((f"Dask {workers} worker(s), {label}", workers, s, task, cpu, noop))
                    if noop is not None:
                        res[f"noop_dask{workers}"] = noop
                if workers == 1:
                    scenes = [describe(motion, f, "45", width, height) for f in frames[::max(1, n // 6)][:6]]
                    res["cost"] = client.get_executor(pure=False).submit(_task_cost, scenes, strobe).result()
        for workers in (1, 2):
            d = res[f"dask{workers}"]
            print(f"  Dask LocalCluster, {workers} worker(s) x 1 thread (started in {d['t_cluster']:.2f} s, "
                  f"warm-up render {d['t_warm']:.2f} s)")
            for label, rs in d["runs"].items():
                one = res["dask1"]["runs"].get(label) if workers == 2 else None
                _scaling_row(label, rs, workers, None if one is None else _median_run(one).n / _median_run(one).wall)

        print(f"\n2. overhead per task. tiny frames 16x12, previews off: slope of the frames-stage wall between "
              f"{n_small} and {n_small + n_extra} frames\n   (median of {tiny_repeat}); per slot = slope x slots; "
              f"beyond = per slot - in-task; head = CPU of this process per extra frame; no-op = a bare\n   "
              f"executor task, {QUEUE_PER_THREAD} per slot in flight: wall x slots, and this process's CPU per task")
        print(f"  {'executor':<42s} {'slope':>7s} {'/slot':>7s} {'task':>6s} {'beyond':>7s} {'head':>6s} "
              f"{'no-op':>7s} {'head':>6s}  (ms)")
        tiny = {}
        for label, slots, s, task, cpu, noop in ovh_rows:
            tiny[label] = (s * slots - task, cpu)
            nz = f"{1e3 * noop[0] * slots:7.2f} {1e3 * noop[1]:6.2f}" if noop is not None else "      -      -"
            print(f"  {label:<42s} {1e3 * s:7.2f} {1e3 * s * slots:7.2f} {1e3 * task:6.2f} "
                  f"{1e3 * (s * slots - task):7.2f} {1e3 * cpu:6.2f} {nz}")
        c = time.process_time()
        for f in frames:
            describe(motion, f, "45", width, height)
        res["describe"] = (time.process_time() - c) / n
        print(f"  of the head CPU: scene.describe per frame (on the client, as each frame is submitted) "
              f"{1e3 * res['describe']:.2f} ms")
        print(f"  full size ({width}x{height}), frames-stage wall x slots / frames - in-task (includes the strobe "
              f"task when previews are on; for the spawn pool also its start-up):")
        for group, slots in (("local", 2), ("dask1", 1), ("dask2", 2)):
            rs = res[group] if group == "local" else res[group]["runs"]
            for label, r in rs.items():
                sl = 1 if "workers=1" in label else slots
                m = _median_run(r)
                print(f"    {group:<6s} {label:<44s} {1e3 * m.overhead(sl):6.0f} ms/frame   (task "
                      f"{1e3 * m.task:.0f} ms)")

        _project(args, res, tiny, width, height, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def _client_write_rate(tmp: Path, frame_bytes: int, count: int = 20) -> float:
    """MB/s of this process writing ``frame_bytes``-byte files atomically (walker.files.write_atomic, as the
    client does for write_on=client), each a new file in ``tmp``: median over ``count`` files."""
    from walker.files import write_atomic

    payload = bytes(bytearray(range(256))) * (frame_bytes // 256 + 1)
    payload = payload[:frame_bytes]
    d = Path(tempfile.mkdtemp(prefix="write_", dir=tmp))
    ts = []
    for k in range(count):
        t = time.perf_counter()
        write_atomic(d / f"f{k}.exr", lambda f: f.write(payload), overwrite=True)
        ts.append(time.perf_counter() - t)
    shutil.rmtree(d, ignore_errors=True)
    return frame_bytes / statistics.median(ts) / 1e6


def _hours(s: float) -> str:
    return f"{s / 3600:7.2f} h" if s >= 360 else f"{s / 60:6.1f} min"


def _project(args, res, tiny, width, height, tmp) -> None:
    d1 = res["dask1"]["runs"]
    W, F = args.project_walks, args.project_frames
    slots_list = [int(v) for v in args.project_workers.split(",")]
    frame_wall, t_frame, strobe_wall, t_strobe = res["cost"]  # CPU seconds: a core to itself elsewhere
    n_meas = d1["write_on=workers"][0].n
    cpu_on, cpu_off = _med(d1["write_on=workers"], "cpu"), _med(d1["write_on=workers, preview=False"], "cpu")
    fixed_meas = max(0.0, cpu_on - cpu_off)  # previews on the client: strobe scene, thumbnails, GIF, PNGs
    fixed = fixed_meas * max(1.0, F / n_meas)
    startup = res["dask1"]["t_cluster"] + res["dask1"]["t_warm"]
    bytes_f = statistics.median(r.frame_bytes for r in d1["write_on=client"])
    write_mb_s = args.client_write_mb_s or _client_write_rate(tmp, int(bytes_f))
    net, fs = args.bandwidth_gbit * 1e9 / 8, args.fs_gbit * 1e9 / 8
    modes = {}
    for mode in ("workers", "client"):
        ovh, head_tiny = tiny[f"Dask 1 worker(s), write_on={mode}"]
        head = max(_med(d1[f"write_on={mode}, preview=False"], "head_cpu"), head_tiny)
        modes[mode] = dict(ovh=max(0.0, ovh), head=head)
    print(f"\n3. projection: {W:,} walks x {F} frames at {width}x{height} = {W * F:,} frames on N worker slots "
          f"(1 core, 1 thread each), Dask")
    print(f"  measured here: t_frame = a frame's own work (render + EXR + thumbnail) {1e3 * t_frame:.0f} ms CPU "
          f"({1e3 * frame_wall:.0f} ms wall here: load x{frame_wall / t_frame:.2f}); t_strobe = strobe task "
          f"{1e3 * t_strobe:.0f} ms CPU;\n  t_ovh = per-task overhead (tiny-frame slope, 1 worker) write_on=workers "
          f"{1e3 * modes['workers']['ovh']:.1f} / client {1e3 * modes['client']['ovh']:.1f} ms;\n  t_head = CPU of "
          f"the head process (client + scheduler) per frame, previews off, max(full size, tiny): workers "
          f"{1e3 * modes['workers']['head']:.1f} / client {1e3 * modes['client']['head']:.1f} ms (a bare Dask no-op: "
          f"{1e3 * res['noop_dask1'][1]:.1f} ms);\n  t_fixed = the client's CPU for a walk's previews (previews on - off:"
          f" strobe scene, thumbnails, GIF, PNGs) {fixed_meas:.2f} s for {n_meas} frames, taken as linear in F (an "
          f"upper bound: part is per walk) -> {fixed:.2f} s for {F};\n  t_start = cluster start "
          f"{res['dask1']['t_cluster']:.1f} s + warm-up {res['dask1']['t_warm']:.1f} s; b = {bytes_f / 1e6:.2f} MB "
          f"per frame; B = {args.bandwidth_gbit:g} Gbit/s client link; D = {write_mb_s:,.0f} MB/s client disk "
          f"({'given' if args.client_write_mb_s else 'measured: write_atomic into the temp folder, page cache'});"
          f"\n  S = {args.fs_gbit:g} Gbit/s shared folder (assumed). Dask states ~{DASK_DOC_TASK_MS:g} ms per task "
          "(distributed.dask.org).")
    print("  model, per walk (one render_sequence call at a time, the client waits for each):\n"
          "    T_walk = t_fixed + max(compute, head, link, disk),  compute = max((F (t_frame + t_ovh) + t_strobe) / N, "
          "t_strobe, t_frame + t_ovh),\n    head = F t_head, link = F b / B (client) or F b / S (workers, the shared "
          "folder), disk = F b / D (client only);\n    T = t_start + W T_walk.  Overlapped walks (several calls in "
          "flight, e.g. one client process per batch; an upper bound on\n    throughput, not measured here): "
          "T = t_start + max(W (F (t_frame + t_ovh) + t_strobe) / N, W (t_fixed + F t_head), W F b / B|S, W F b / D)"
          "\n    (one head process: its CPU is the client's and the scheduler's, as in a LocalCluster).")
    print("  k = executors.frames_per_task(F, N) frames per Dask task divide the head's per-task cost: "
          "head = F t_head / k")
    print(f"  {'write_on':<8s} {'N':>5s} {'one walk at a time':>19s} {'dominant':>9s} {'overlapped':>12s} "
          f"{'dominant':>9s}  {'walk: compute':>13s} {'head':>6s} {'link':>6s} {'disk':>6s} {'fixed':>6s}  (s)")
    for mode in ("workers", "client"):
        ovh, head1 = modes[mode]["ovh"], modes[mode]["head"]
        u = t_frame + ovh
        link_rate = net if mode == "client" else fs
        for N in slots_list:
            head = head1 / frames_per_task(F, N)  # the head's cost is per Dask task; k frames a task from 9 slots
            terms = {"compute": max((F * u + t_strobe) / N, t_strobe, u), "head": F * head,
                     "link": F * bytes_f / link_rate, "disk": F * bytes_f / (write_mb_s * 1e6) if mode == "client" else 0}
            dom = max(terms, key=terms.get)
            t_walk = fixed + terms[dom]
            seq = startup + W * t_walk
            over = {"compute": W * (F * u + t_strobe) / N, "head": W * (fixed + F * head),
                    "link": W * F * bytes_f / link_rate, "disk": W * terms["disk"]}
            odom = max(over, key=over.get)
            dom_seq = "fixed" if fixed > terms[dom] else dom
            print(f"  {mode:<8s} {N:5d} {_hours(seq):>19s} {dom_seq:>9s} {_hours(startup + over[odom]):>12s} "
                  f"{odom:>9s}  {terms['compute']:13.2f} {terms['head']:6.2f} {terms['link']:6.2f} "
                  f"{terms['disk']:6.2f} {fixed:6.2f}")
    for mode in ("workers", "client"):
        u, head1 = t_frame + modes[mode]["ovh"], modes[mode]["head"]
        work = F * u + t_strobe  # core-seconds per walk
        rate = net if mode == "client" else fs

        def limits(n: int) -> dict:
            out = {"head CPU": fixed + F * head1 / frames_per_task(F, n),
                   "client link" if mode == "client" else "shared folder": F * bytes_f / rate}
            if mode == "client":
                out["client disk"] = F * bytes_f / (write_mb_s * 1e6)
            return out

        bound = next((n for n in range(1, 10001) if work / n < max(limits(n).values())), None)
        what = "no limit below 10,000 slots" if bound is None else \
            f"the {max(limits(bound), key=limits(bound).get)} limits from ~{bound} slots"
        print(f"  write_on={mode}: overlapped walks are compute-bound (k = frames_per_task frames a task), then "
              f"{what}")

if __name__ == "__main__":
    sys.exit(main())
