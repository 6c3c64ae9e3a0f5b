"""Render a walk to EXR frames plus previews: ``render_sequence``, with frame-level parallelism.

Pipeline: every frame is described up front (``scene.describe`` -> picklable ``FrameScene``) and every output
checked BEFORE anything renders; then each frame is rendered by Mitsuba (``mitsuba.render_frame``, scalar_rgb)
in this process or in a spawn process pool (one drjit thread per worker: two such workers beat one process
with two threads, ``bench/render.py``), written as
EXR atomically, and tone mapped for the previews. Optional depth and segment-id channels come from the
analytic NumPy tracer (``mitsuba_scenes.reference``) rather than Mitsuba's ``aov`` integrator, which costs
about ten times a direct render in 3.9.1 (it runs the inner integrator twice and allocates per sample,
src/integrators/aov.cpp; numbers in ``bench/render.py``).

Outputs in ``out_dir``: ``frame_0000.exr`` ... (named by the motion frame index), ``preview.png`` (the middle
frame, sRGB), ``sequence.gif`` (the frames, animated in real time) and ``strobe.png`` (several poses of the walk in one
image, seen by one fixed camera, as in the paper's Figures 11-12), and ``walker_job.json``: the folder holds one
job (``mitsuba_scenes.job``), which the same call resumes after an interruption.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from . import _pool, _spawn, worker
from ._spawn import MainGuardError
from .executors import FrameFailedError, where_to_render
from .exr import expected_frame_bytes
from .frame_jobs import GIF_MAX_WIDTH, FrameJobs
from .frame_jobs import FrameJob as _Job
from .frame_jobs import FrameResult as _Result
from .job import Job, identity
from .outputs import (PREVIEW_NAMES, check_arguments, check_out_dir, frame_digits, frame_filename, plan_outputs,
                      stored_rgb)
from .outputs import check_numbers as _check_numbers
from .outputs import resolve_frames as _resolve_frames
from .preview import gif_timing, thumbnail, to_srgb8, write_gif, write_png
from .scene import FrameScene
from .strobe import held_frames, strobe_frames, strobe_scene, strobe_view
from .sweeps import load_sweep

__all__ = ["render_sequence", "strobe_scene", "frame_filename", "PREVIEW_NAMES", "GIF_MAX_WIDTH", "GIF_MAX_FRAMES",
           "default_workers", "aux_channels", "MainGuardError", "FrameFailedError"]


#: Most frames in the GIF: longer sequences keep every k-th frame (each shown until the next one's time, so the
#: animation still runs in real time), which bounds the preview's memory and size.
GIF_MAX_FRAMES = 250

#: Jobs queued per pool worker: enough that no worker waits for the next scene, few enough that a
#: 100,000-frame job never holds its scenes in memory (they are described as they are submitted).
POOL_QUEUE_PER_WORKER = 4

#: A pool pays off above about this many 640x480-frame equivalents of work. Measured with bench/render.py on
#: the 2-core machine (ZIP, previews on): starting 2 spawn workers costs ~0.4 s; 640x480: 16 frames 1.6 s
#: in-process vs 1.8 s pooled, 32 frames 3.3 vs 3.0 s, 100 frames 8.9 vs 7.9 s; 320x240, 32 frames: 1.2 vs 1.1 s.
_POOL_MIN_WORK = 30 * 640 * 480


def default_workers(n_frames: int, width: int, height: int) -> int:
    """Worker processes that render ``n_frames`` fastest here: 1 (in-process, drjit's threads) for little
    work, else one single-threaded worker per core (2 x 1 beats 1 x 2 on two cores, ``bench/render.py``), as
    many as fit into the available memory (``_spawn.fitting_workers``)."""
    cores = os.cpu_count() or 1
    if cores < 2 or n_frames * width * height < _POOL_MIN_WORK:
        return 1
    return _spawn.fitting_workers(min(cores, n_frames), width, height, extra_channels=True)[0]  # and the memory


aux_channels = worker.aux_channels  # public here too (bench/render.py, ground_truth's tests)


def _init_worker(parent: int | None = None) -> None:
    """Pool initializer: die with the process ``parent`` (pid) and leave the terminal's SIGINT and SIGHUP to it
    (``_spawn.init_worker``); then the scalar_rgb variant and one drjit thread per worker process, so the workers
    do not oversubscribe the cores (drjit sizes its thread pool from the core count, not OMP_NUM_THREADS);
    and freed memory kept for the next frame (``worker.reuse_freed_memory``)."""
    _spawn.init_worker(parent)
    worker.prepare_worker()
    worker.reuse_freed_memory()  # no page faults per frame; our own process, so not in prepare_worker


def spawn_pool(workers: int) -> tuple[ProcessPoolExecutor, _spawn.RecordingSpawnContext]:
    """(a spawn pool of ``workers`` render workers, its context): they die with this process, leave SIGINT and
    SIGHUP to it and render with one drjit thread each (``_init_worker``)."""
    ctx = _spawn.RecordingSpawnContext()
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                               initargs=(os.getpid(),)), ctx


def _run_pool(jobs: list[_Job], strobe: FrameScene | None, workers: int, results: list, bar) -> np.ndarray | None:
    """Render ``jobs`` in a spawn pool, filling ``results`` in place; return the strobe image (or None).

    At most one worker per core and as many as fit into the available memory (``_spawn.capped_workers``
    warns when that is fewer than ``workers``). The workers die with this process, even on SIGKILL, and leave
    SIGINT and SIGHUP to it; meanwhile SIGTERM and SIGHUP raise ``_spawn.Terminated`` (a KeyboardInterrupt)
    here, unless the program handles or ignores them (``_spawn.terminating_signals``).
    A pool that finishes cleanly is kept warm for the next call (``_pool``). On the first failure or
    interruption the queued jobs are cancelled and the pool shut down; jobs that still finished are recorded in
    ``results`` (so the caller can remove their files) before the error propagates. Workers that could not
    start because they re-ran the caller's unguarded script turn the BrokenProcessPool into a MainGuardError.
    """
    first = jobs[0]
    workers = _spawn.capped_workers(workers, first.scene.camera.width, first.scene.camera.height,
                                    first.depth or first.segment_ids or first.cryptomatte)
    workers = min(workers, len(jobs) + 1)
    with _spawn.terminating_signals():
        pool, ctx, key = _pool.take(workers, lambda: spawn_pool(workers))  # the last render's, if still warm
        futures, queue = {}, iter(range(len(jobs)))

        def submit(count: int) -> set:
            """Submit the next ``count`` jobs (made now: see FrameJobs), each recorded with its future."""
            new = set()
            with _spawn.deferred_signals():  # a signal here waits until the submitted jobs are recorded
                for k in itertools.islice(queue, count):
                    fut = pool.submit(worker.render_job, jobs[k])
                    futures[fut] = k
                    new.add(fut)
            return new

        try:
            with _spawn.deferred_signals():  # the longest task first: it does not end the job on one worker
                strobe_future = pool.submit(worker.render_strobe, strobe) if strobe is not None else None
            active = submit(POOL_QUEUE_PER_WORKER * workers)
            while active:
                done, active = wait(active, return_when=FIRST_COMPLETED)
                for fut in done:
                    results[futures[fut]] = fut.result()  # re-raises a worker's exception
                    if bar is not None:
                        bar.update(1)
                active |= submit(len(done))
            strobe_rgb = None if strobe_future is None else strobe_future.result()
            _pool.give_back(pool, ctx, key)  # kept warm for the next render (``_pool.POOL_IDLE_S``)
            return strobe_rgb
        except BaseException as exc:
            pool.shutdown(wait=True, cancel_futures=True)
            for fut, k in futures.items():
                if fut.done() and not fut.cancelled() and fut.exception() is None:
                    results[k] = fut.result()
            if isinstance(exc, BrokenProcessPool) and (error := _spawn.unguarded_main_error(ctx, workers)):
                raise error from exc
            raise


def render_sequence(motion, out_dir, view="45", width: int = 640, height: int = 480, frames=None, *,
                    workers: int | None = None, depth: bool = False, segment_ids: bool = False,
                    overwrite: bool = False, preview: bool = True, progress: bool = True, floor: bool = True,
                    strobe_poses: int = 6, gif_fps: float | None = None, compression: str = "zip", half=None,
                    far_depth: float | None = None, cryptomatte: bool = False, layout: str = "standard",
                    owner: str | None = None, exr: bool = True, png: bool = False, timings: dict | None = None,
                    executor=None, write_on: str = "workers", **options) -> list[Path]:
    """Render frames of ``motion`` to RGBA EXR files in ``out_dir`` (created if missing), plus previews, as a
    job that resumes (``mitsuba_scenes.job``: the manifest ``walker_job.json`` and the lock ``walker_job.lock``).

    Parameters
    ----------
    motion : walker.Motion
    out_dir : output folder (str or Path); its nearest existing ancestor must be writable.
    view : "45", "side", "front", a ``scene.Camera``, ``(eye, target, up, fov_deg)``, a ``Sweep`` or its TOML Path.
    width, height : image size in pixels, in [1, 16384].
    frames : motion frame indices to render (distinct); None = every frame (a sweep: as many as it covers).
    workers : processes: None picks the fastest here (``default_workers``), 1 renders in this process, N a spawn pool.
    executor, write_on : instead a ``dask.distributed.Client`` or ``concurrent.futures.Executor`` (``executors``);
        its workers write into ``out_dir`` ("workers": a shared folder) or send the bytes here ("client").
    depth, segment_ids : add the 'depth.Z' (float32 metres along the optical axis, inf = no hit) and
        'IndexOB.X' (uint32: 0 background, k + 1 segment k, N + 1 floor) channels, from the analytic tracer.
    overwrite : replace another job's files and existing files at this job's names; otherwise they raise
        FileExistsError before rendering. The same job again (same walk, view, size, frames and options)
        resumes either way: its complete frames are kept, the rest rendered.
    preview : also write ``preview.png``, ``sequence.gif`` and ``strobe.png`` (``PREVIEW_NAMES``).
    progress, floor : a tqdm progress bar on stderr (or frames counted on this object's ``update(n)``, e.g. one
        tqdm over many calls); include the floor plane (else alpha is the figure's).
    strobe_poses : poses in the stroboscopic still, >= 1.
    gif_fps : None: the GIF plays in real time (the motion's frame times in 10 ms steps without drift; every k-th
        frame kept so they are >= 20 ms apart and <= ``GIF_MAX_FRAMES``); a number: its frame rate (<= 50).
    compression : a key of ``exr.COMPRESSIONS`` ("zip" default, zlib level 1; "none": the fastest, the largest).
    half : None (default) or True: half-float R, G, B, A (0.19 MB a 640x480 ZIP frame); False: float32 (2.3 MB).
    far_depth, cryptomatte, layout, owner : as ``exr.write_exr``: the depth where nothing is hit (None: inf); a
        Cryptomatte of segments and floor; ``exr.LAYOUTS`` names; the ``owner`` (None: none).
    exr, png : write the EXR frames; also (or instead) an 8-bit sRGB RGBA PNG per frame (``frame_0000.png``).
    timings : None, or a dict to fill with seconds spent per stage and the frames kept / rendered (``bench/render.py``).
    **options : ``scene.describe`` options (colors, light_intensity, track, distance_m, fov_deg, ...).

    Returns
    -------
    The job's files (a ``job.JobFiles`` list): per frame its EXR and/or PNG, in order, then the previews (if
    any); its ``kept`` lists those an earlier run of the job wrote and this call kept.

    Raises
    ------
    ValueError for bad parameters (naming them); FileExistsError for another job's files or an existing output
    without ``overwrite``, or another render's lock (``job.FolderLockedError``); PermissionError /
    NotADirectoryError for an unusable ``out_dir``: all before any rendering. After a failure or Ctrl-C the
    finished frames stay (each written atomically) for the same call to resume.
    """
    t_start, (bar, progress, half) = time.perf_counter(), _defaults(progress, half, exr)
    check_arguments(motion, timings, depth=depth, segment_ids=segment_ids, overwrite=overwrite, preview=preview,
                    progress=progress, floor=floor, exr=exr, png=png, half=half, cryptomatte=cryptomatte)
    view = load_sweep(view) if isinstance(view, Path) else view
    exr_opts = dict(half=half, far_depth=far_depth, cryptomatte=cryptomatte, layout=layout, owner=owner)
    width, height, strobe_poses, gif_fps = _check_numbers(width, height, strobe_poses, gif_fps, compression,
                                                          depth=depth, exr=exr, **exr_opts)
    out = check_out_dir(out_dir)
    idx, per_frame = _resolve_frames(motion, view, frames)
    workers, remote = where_to_render(workers, executor, write_on)
    paths, previews = plan_outputs(out, motion, idx, preview, exr, png)
    gif_step, gif_durations = _gif_timing(motion, idx, gif_fps)
    jobs = FrameJobs(motion, idx, per_frame, paths, width, height, floor, options, gif_step, depth=depth,
                      segment_ids=segment_ids, overwrite=overwrite, compression=compression, preview=preview,
                      **exr_opts)
    width, height = jobs.width, jobs.height
    strobe = None if not preview else strobe_scene(motion, strobe_frames(idx, strobe_poses, held_frames(motion, idx)),
                                                   strobe_view(view), width, height, floor, **options)
    t_describe = time.perf_counter()
    settings = {"strobe_poses": strobe_poses, "gif_fps": gif_fps, "gif_max_frames": GIF_MAX_FRAMES} if preview else None
    with _open_job(out, motion, view, idx, jobs, previews, overwrite, settings, floor=floor, exr=exr, png=png,
                   options=options, exr_options=dict(depth=depth, segment_ids=segment_ids, compression=compression,
                                                     **exr_opts)) as job:
        results, written, t_render, workers = _execute(jobs, job, strobe, workers, progress if bar is None else bar,
                                                       f"render {out}", previews, (gif_step, gif_durations), remote)
    if timings is not None:
        _fill_timings(timings, results, workers, t_start, t_describe, t_render, len(job.kept))
    return job.files(written)


def _defaults(progress, half, exr: bool):
    """(the caller's progress bar or None, ``progress`` as a flag, ``half``: half-float colour unless asked
    for float32 or no EXR is written); first of all, a spawn worker re-running an unguarded script exits."""
    _spawn.exit_if_preparing()  # a spawn worker re-running an unguarded script: quiet, the parent reports it
    bar, progress = (progress, True) if hasattr(progress, "update") else (None, progress)  # a bar of ``batch``
    return bar, progress, (bool(exr) if half is None else half)


def _size_note(n_frames: int, width: int, height: int, depth: bool, segment_ids: bool, compression: str,
               exr_opts: dict) -> str:
    """`` (EXR up to ~230 MB)``: the expected size of the frames (``exr.expected_frame_bytes``, an upper
    estimate), shown in the progress bar before the first frame renders."""
    size = n_frames * expected_frame_bytes(width, height, half=exr_opts["half"], depth=depth, segment_ids=segment_ids,
                                           cryptomatte=exr_opts["cryptomatte"], compression=compression)
    return f" (EXR up to ~{size / 1e6:,.0f} MB)" if size >= 10e6 else f" (EXR up to ~{size / 1e6:.1f} MB)"


def _open_job(out, motion, view, idx, jobs, previews, overwrite, settings, **identity_args) -> Job:
    """The ``job.Job`` of the frame jobs ``jobs`` (to enter), identified by ``job.identity``."""
    files = [[Path(p)] * e + ([Path(g)] if g is not None else []) for p, e, g in jobs._paths]
    return Job(out, identity(motion, view, jobs.width, jobs.height, idx, **identity_args), idx,
               frame_digits(motion.n_frames), files, previews, overwrite=overwrite, preview_settings=settings)


def _execute(jobs, job, strobe, workers, progress, label, previews, gif, remote=None):
    """Render the job's pending frames (``workers``: None picks; or on ``remote``, an ``executors.Remote``)
    and, if the job needs them, the previews:
    (every frame's result, preview files written, time the frames were done, workers used). Kept frames feed
    the previews from their files. On any failure or interruption the finished frames stay; ``job.Job``
    removes temporaries and records them."""
    n, first = len(job.pending), jobs.light(0)
    if remote is not None:
        workers = remote.slots
    else:
        workers = (default_workers(n, jobs.width, jobs.height) if workers is None else workers) if n else 1
    label += (f" ({len(job.kept)} kept)" if job.kept else "") + (_size_note(
        n, jobs.width, jobs.height, first.depth, first.segment_ids, first.compression,
        {"half": first.half, "cryptomatte": first.cryptomatte}) if first.exr else "")
    previews, strobe = (previews, strobe) if job.previews_needed else ({}, None)
    results: list[_Result | None] = [None] * len(jobs)
    for k in job.kept:
        results[k] = _kept_result(jobs.light(k), bool(previews))
    todo: list[_Result | None] = [None] * n
    strobe_rgb = None
    try:
        if todo or strobe is not None:
            strobe_rgb = _run(jobs.subset(job.pending), strobe, remote or workers, todo, progress if n else False,
                              label)
    finally:
        for k, r in zip(job.pending, todo):
            results[k] = r
    t_render = time.perf_counter()
    written: list[Path] = []
    if previews:  # the job's own (or none): replaced
        _write_previews(previews, results, strobe_rgb, *gif, True, written)
    return results, written, t_render, workers


def _kept_result(job: _Job, previews: bool) -> _Result:
    """The result of a frame kept from an earlier run; with ``previews`` (if it feeds one) its thumbnail and
    full image, from its file."""
    thumb = full = None
    if previews and (job.thumb_factor is not None or job.keep_full):
        rgb = stored_rgb(job.path if job.exr else None, job.png_path)
        full = to_srgb8(rgb) if job.keep_full else None
        thumb = None if job.thumb_factor is None else thumbnail(rgb, job.thumb_factor)
    return _Result(job.path if job.exr else None, thumb, full, {}, job.png_path)


def _gif_timing(motion, idx: list[int], gif_fps: float | None) -> tuple[int, list[float]]:
    """(GIF frame step, each GIF frame's duration in ms) from the motion times of the frames ``idx``
    (``preview.gif_timing``); frames out of time order (e.g. ``frames=[3, 0]``) count as spaced by the
    motion's median frame interval."""
    times = np.asarray(motion.times, dtype=np.float64)[idx]
    if len(idx) > 1 and np.any(np.diff(times) <= 0):
        times = np.arange(len(idx)) * float(np.median(np.diff(motion.times)))
    return gif_timing(times, max_frames=GIF_MAX_FRAMES, fps=gif_fps)


def _run(jobs: list[_Job], strobe: FrameScene | None, workers, results: list, progress: bool,
         label: str) -> np.ndarray | None:
    """Render ``jobs`` (filling ``results`` in place) and the strobe scene, in this process, a pool of
    ``workers`` processes or on an ``executors.Remote``, with an optional progress bar; return the strobe image
    (or None). In this process, the caller's Mitsuba variant and log level are restored afterwards."""
    from .mitsuba import variant_scope

    bar, own_bar = (progress, False) if hasattr(progress, "update") else (None, bool(progress))
    if own_bar:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="frame", desc=label, leave=True)
    try:
        if not isinstance(workers, int):
            from .executors import run_executor

            # an executor of threads renders in this process; else no Mitsuba here (``batch`` runs side by side)
            with variant_scope() if workers.in_process else contextlib.nullcontext():
                return run_executor(jobs, strobe, workers, results, bar)
        if workers > 1:
            return _run_pool(jobs, strobe, workers, results, bar)
        import OpenEXR

        exr_threads = OpenEXR.global_thread_count()
        OpenEXR.set_global_thread_count(os.cpu_count() or 1)  # ZIP-compress line blocks in parallel
        try:
            with variant_scope():  # one switch for the whole sequence, not one per frame
                for k, job in enumerate(jobs):
                    results[k] = worker.render_job(job)
                    if bar is not None:
                        bar.update(1)
                return None if strobe is None else worker.render_strobe(strobe)
        finally:
            OpenEXR.set_global_thread_count(exr_threads)
    finally:
        if own_bar:
            bar.close()


def _write_previews(previews, results, strobe_rgb, gif_step, gif_durations, overwrite, written: list) -> None:
    """preview.png (the middle frame), sequence.gif (every ``gif_step``-th frame, each shown for its
    ``gif_durations`` ms) and strobe.png, appended to ``written`` as each is finished."""
    written.append(write_png(previews["preview"], results[len(results) // 2].full, overwrite=overwrite))
    thumbs = [r.thumb for r in results[::gif_step]]
    written.append(write_gif(previews["gif"], thumbs, durations_ms=gif_durations, max_width=None,
                             overwrite=overwrite))
    written.append(write_png(previews["strobe"], strobe_rgb, overwrite=overwrite))


def _fill_timings(timings: dict, results, workers: int, t_start: float, t_describe: float, t_render: float,
                  kept: int = 0):
    t_end = time.perf_counter()
    per = [r.seconds for r in results if r.seconds]
    timings.update({
        "describe": t_describe - t_start,
        "frames_wall": t_render - t_describe,
        "previews": t_end - t_render,
        "total": t_end - t_start,
        "workers": workers,
        "frames_kept": kept,
        "frames_rendered": len(per),
        **{f"sum_{k}": float(sum(s[k] for s in per)) for k in (per[0] if per else ("render", "aux", "exr", "preview"))},
    })
