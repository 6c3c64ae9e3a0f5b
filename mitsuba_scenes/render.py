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
frame, sRGB), ``sequence.gif`` (all frames, animated) and ``strobe.png`` (several poses of the walk in one
image, seen by one fixed camera, as in the paper's Figures 11-12).
"""

from __future__ import annotations

import dataclasses
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from walker.files import check_target
from walker.validation import check_int, check_range

from .exr import camera_attributes, check_compression, write_exr
from .preview import to_srgb8, write_gif, write_png
from .scene import FrameScene, describe
from .strobe import held_frames, strobe_frames, strobe_scene, strobe_view
from .sweeps import Sweep, load_sweep

__all__ = ["render_sequence", "strobe_scene", "frame_filename", "PREVIEW_NAMES", "GIF_MAX_WIDTH", "GIF_MAX_FRAMES",
           "default_workers", "aux_channels"]

#: File names of the previews written next to the frames.
PREVIEW_NAMES: Mapping[str, str] = MappingProxyType({"preview": "preview.png", "gif": "sequence.gif",
                                                    "strobe": "strobe.png"})

#: Largest width of the GIF frames: wider frames are box-averaged by an integer factor (aspect kept), so
#: the animation stays small and quick to encode.
GIF_MAX_WIDTH = 320

#: Most frames in the GIF: longer sequences keep every k-th frame (and play at 1/k of the frame rate, so the
#: animation still runs in real time), which bounds the preview's memory and size.
GIF_MAX_FRAMES = 250

#: A pool pays off above about this many 640x480-frame equivalents of work. Measured with bench/render.py on
#: the 2-core machine (ZIP, previews on): starting 2 spawn workers costs ~0.4 s; 640x480: 16 frames 1.6 s
#: in-process vs 1.8 s pooled, 32 frames 3.3 vs 3.0 s, 100 frames 8.9 vs 7.9 s; 320x240, 32 frames: 1.2 vs 1.1 s.
_POOL_MIN_WORK = 30 * 640 * 480


def frame_filename(frame: int, n_frames: int) -> str:
    """``frame_0007.exr``: the motion frame index, zero-padded to at least 4 digits."""
    return f"frame_{frame:0{max(4, len(str(n_frames - 1)))}d}.exr"


def default_workers(n_frames: int, width: int, height: int) -> int:
    """Worker processes that render ``n_frames`` fastest here: 1 (in-process, drjit's threads) for little
    work, else one single-threaded worker per core (2 x 1 beats 1 x 2 on two cores, ``bench/render.py``)."""
    cores = os.cpu_count() or 1
    if cores < 2 or n_frames * width * height < _POOL_MIN_WORK:
        return 1
    return min(cores, n_frames)


def aux_channels(scene: FrameScene, depth: bool, segment_ids: bool) -> dict:
    """Exact depth and segment-id channels of ``scene`` from the analytic NumPy tracer.

    Why not Mitsuba: at 640x480 on the 2-core machine (bench/render.py) the ``aov`` integrator
    (direct + depth + shape_index) took 395-465 ms per frame against 55 ms for the direct render alone
    (it runs the inner integrator twice and allocates per sample, src/integrators/aov.cpp), and the ``depth`` integrator
    gives no ids (22-48 ms, depth from the near plane). ``reference.hits`` gives both exactly (float64,
    ray-ellipsoid in closed form; silhouettes match Mitsuba's, tests/test_render_regression.py) in
    35-65 ms, plus ~10 ms here for the conversion.

    Returns a dict with ``depth`` (H, W) float32 metres along the camera's optical axis from the eye
    (inf where no surface is hit) and/or ``segment_id`` (H, W) uint32: 0 = background, k + 1 =
    ``scene.names[k]``, N + 1 = floor.
    """
    from . import reference

    out = {}
    if not (depth or segment_ids):
        return out
    distance, ids = reference.hits(scene)  # primary hits only: no shading, no shadow rays
    if depth:
        cam = scene.camera
        tx, ty = cam.tan_half_fov()
        # cosine to the optical axis of the pixel-centre ray d = normalize(f + x r + y v): 1 / sqrt(1 + x^2 + y^2)
        x = (2.0 * (np.arange(cam.width) + 0.5) / cam.width - 1.0) * tx
        y = (1.0 - 2.0 * (np.arange(cam.height) + 0.5) / cam.height) * ty
        cos = 1.0 / np.sqrt(1.0 + x[None, :] ** 2 + y[:, None] ** 2)
        out["depth"] = np.where(np.isfinite(distance), distance * cos, np.inf).astype(np.float32)
    if segment_ids:
        out["segment_id"] = (ids.astype(np.int64) + 1).astype(np.uint32)
    return out


@dataclasses.dataclass(frozen=True)
class _Job:
    """One frame for a worker: the scene and where/how to write it (all picklable)."""

    scene: FrameScene
    path: str
    attributes: dict
    depth: bool
    segment_ids: bool
    overwrite: bool
    thumb_factor: int | None
    compression: str
    keep_full: bool


@dataclasses.dataclass(frozen=True)
class _Result:
    path: str
    thumb: np.ndarray | None
    full: np.ndarray | None
    seconds: dict


def _init_worker() -> None:
    """Pool initializer: the scalar_rgb variant and one drjit thread per worker process, so the workers do
    not oversubscribe the cores (drjit sizes its thread pool from the core count, not OMP_NUM_THREADS)."""
    import drjit as dr

    from .mitsuba import ensure_variant

    ensure_variant()
    dr.set_thread_count(1)


def _box_downscale(rgb: np.ndarray, factor: int) -> np.ndarray:
    """Average ``factor`` x ``factor`` pixel blocks of a linear (H, W, 3) image (the ragged edge is cropped)."""
    if factor == 1:
        return rgb
    h, w = rgb.shape[0] // factor, rgb.shape[1] // factor
    acc = np.zeros((h, w, 3), dtype=np.float32)
    for dy in range(factor):  # strided sums: ~5x faster than reshape(...).mean() here
        for dx in range(factor):
            acc += rgb[dy:h * factor:factor, dx:w * factor:factor]
    return acc * np.float32(1.0 / (factor * factor))


def _render_job(job: _Job) -> _Result:
    from .mitsuba import render_frame

    t0 = time.perf_counter()
    rgb = render_frame(job.scene)
    t1 = time.perf_counter()
    aux = aux_channels(job.scene, job.depth, job.segment_ids)
    t2 = time.perf_counter()
    write_exr(job.path, rgb, depth=aux.get("depth"), segment_id=aux.get("segment_id"),
              attributes=job.attributes, overwrite=job.overwrite, compression=job.compression)
    t3 = time.perf_counter()
    full = to_srgb8(rgb) if job.keep_full else None
    thumb = None if job.thumb_factor is None else to_srgb8(_box_downscale(rgb, job.thumb_factor))
    t4 = time.perf_counter()
    return _Result(job.path, thumb, full, {"render": t1 - t0, "aux": t2 - t1, "exr": t3 - t2, "preview": t4 - t3})


def _run_pool(jobs: list[_Job], strobe: FrameScene | None, workers: int, results: list, bar) -> np.ndarray | None:
    """Render ``jobs`` in a spawn pool, filling ``results`` in place; return the strobe image (or None).

    On the first failure the queued jobs are cancelled; jobs that still finished are recorded in
    ``results`` (so the caller can remove their files) before the error propagates.
    """
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs) + 1), mp_context=ctx, initializer=_init_worker)
    futures = {}
    try:
        futures = {pool.submit(_render_job, job): k for k, job in enumerate(jobs)}
        strobe_future = pool.submit(_render_strobe, strobe) if strobe is not None else None
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()  # re-raises a worker's exception
            if bar is not None:
                bar.update(1)
        return None if strobe_future is None else strobe_future.result()
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        for fut, k in futures.items():
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                results[k] = fut.result()
        raise
    finally:
        pool.shutdown(wait=True)


def _render_strobe(scene: FrameScene) -> np.ndarray:
    from .mitsuba import render_frame

    return render_frame(scene)


def _resolve_frames(motion, view, frames) -> tuple[list[int], list]:
    """Motion frame indices and the per-frame (view, options, label) of the sequence."""
    n_motion = motion.n_frames
    if frames is None:
        count = view.n_frames(n_motion) if isinstance(view, Sweep) else n_motion
        idx = list(range(count))
    else:
        if isinstance(frames, (str, bytes)) or not hasattr(frames, "__iter__"):
            raise ValueError(f"frames must be None or a sequence of frame indices, got {frames!r}")
        idx = [check_int(f, 0, "frames", n_motion - 1) for f in frames]
        if not idx:
            raise ValueError("frames must hold at least one frame index, got none")
        if len(set(idx)) != len(idx):
            raise ValueError("frames must not repeat a frame index (each frame is one file)")
    if isinstance(view, Sweep):
        views = view.frame_views(len(idx))
        if len(views) != len(idx):
            raise ValueError(f"frames has {len(idx)} entries but sweep {view.name!r} covers {len(views)} "
                             "frames; pass frames=None or as many frames as the sweep")
        return idx, [(v.view, dict(v.options), v.label) for v in views]
    return idx, [(view, {}, None)] * len(idx)


def _check_out_dir(out_dir) -> Path:
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"out_dir {str(out)!r} exists and is not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"out_dir {str(out)!r} is not writable (folder {str(probe)!r})")
    return out


def render_sequence(motion, out_dir, view="45", width: int = 640, height: int = 480, frames=None, *,
                    workers: int | None = None, depth: bool = False, segment_ids: bool = False,
                    overwrite: bool = False, preview: bool = True, progress: bool = True, floor: bool = True,
                    strobe_poses: int = 6, gif_fps: float | None = None, compression: str = "zip",
                    timings: dict | None = None, **options) -> list[Path]:
    """Render frames of ``motion`` to EXR files in ``out_dir`` (created if missing), plus previews.

    Parameters
    ----------
    motion : walker.Motion
    out_dir : output folder (str or Path); its nearest existing ancestor must be writable.
    view : "45", "side", "front", a ``scene.Camera``, ``(eye, target, up, fov_deg)``, a ``sweeps.Sweep`` or
        the ``pathlib.Path`` of a sweep TOML file.
    width, height : image size in pixels, in [1, 16384].
    frames : motion frame indices to render (distinct); None = every frame (a sweep: as many as it covers).
    workers : processes rendering frames; None picks the fastest for this machine (``default_workers``);
        1 renders in this process; N > 1 uses a spawn pool with one drjit thread per worker.
    depth, segment_ids : add the 'Z' (float32 metres along the optical axis, inf = no hit) and 'segment_id'
        (uint32: 0 background, k + 1 segment k, N + 1 floor) channels, from the analytic NumPy tracer.
    overwrite : replace existing files; otherwise an existing output raises FileExistsError before rendering.
    preview : also write ``preview.png``, ``sequence.gif`` and ``strobe.png`` (``PREVIEW_NAMES``).
    progress : show a tqdm progress bar (on stderr).
    floor : include the floor plane.
    strobe_poses : poses in the stroboscopic still, >= 1.
    gif_fps : GIF frame rate; None = the motion's frame rate (over the GIF's frame step), capped to [1, 50].
        The GIF holds at most ``GIF_MAX_FRAMES`` frames (every k-th frame of a longer sequence).
    compression : EXR compression, a key of ``exr.COMPRESSIONS`` ("zip" default; "zstd" is ~3x faster to
        write and smaller, but needs OpenEXR >= 3.4 to read).
    timings : if a dict is given, it is filled with seconds spent per stage (for ``bench/render.py``).
    **options : ``scene.describe`` options (colors, light_intensity, track, distance_m, fov_deg, ...).

    Returns
    -------
    The files written: the EXR frames in order, then the previews (if any).

    Raises
    ------
    ValueError for bad parameters (naming them); FileExistsError for an existing output without
    ``overwrite``; PermissionError / NotADirectoryError for an unusable ``out_dir``. All are raised before
    any rendering; if rendering fails midway, the files this call created are removed again.
    """
    t_start = time.perf_counter()
    if isinstance(view, Path):
        view = load_sweep(view)
    _check_flags(depth=depth, segment_ids=segment_ids, overwrite=overwrite, preview=preview, progress=progress,
                 floor=floor)
    width, height, strobe_poses, gif_fps = _check_numbers(width, height, strobe_poses, gif_fps, compression)
    out = _check_out_dir(out_dir)
    idx, per_frame = _resolve_frames(motion, view, frames)
    workers = check_int(default_workers(len(idx), width, height) if workers is None else workers, 1, "workers", 64)
    scenes = _describe_frames(motion, idx, per_frame, width, height, floor, options)
    width, height = scenes[0].camera.width, scenes[0].camera.height  # an explicit Camera's own size wins
    strobe = None
    if preview:
        strobe = strobe_scene(motion, strobe_frames(idx, strobe_poses, held_frames(motion, idx)), strobe_view(view),
                              width, height, floor, **options)
    t_describe = time.perf_counter()

    paths, previews, existing = _plan_outputs(out, motion, idx, preview, overwrite)
    gif_step = -(-len(idx) // GIF_MAX_FRAMES)
    gif_fps = _gif_fps(motion, gif_step) if gif_fps is None else gif_fps
    jobs = _make_jobs(motion, scenes, paths, gif_step, depth=depth, segment_ids=segment_ids, overwrite=overwrite,
                      compression=compression, preview=preview)
    results: list[_Result | None] = [None] * len(jobs)
    written: list[Path] = []
    try:
        strobe_rgb = _run(jobs, strobe, workers, results, progress, f"render {out}")
        t_render = time.perf_counter()
        if preview:
            _write_previews(previews, results, strobe_rgb, gif_step, gif_fps, overwrite, written)
    except BaseException:
        # remove the files this call created; a file it replaced (overwrite=True) is complete and stays
        before = set(existing)
        for p in [Path(r.path) for r in results if r is not None] + written:
            if p not in before:
                p.unlink(missing_ok=True)
        raise
    if timings is not None:
        _fill_timings(timings, results, workers, t_start, t_describe, t_render)
    return [Path(r.path) for r in results] + written


def _check_numbers(width, height, strobe_poses, gif_fps, compression):
    """(width, height, strobe poses, GIF fps or None) of :func:`render_sequence`, checked."""
    check_compression(compression)
    return (check_int(width, 1, "width", 16384), check_int(height, 1, "height", 16384),
            check_int(strobe_poses, 1, "strobe_poses"),
            None if gif_fps is None else check_range(gif_fps, 0.0, 100.0, "gif_fps", lo_open=True))


def _check_flags(**flags) -> None:
    for name, flag in flags.items():
        if not isinstance(flag, (bool, np.bool_)):
            raise ValueError(f"{name} must be True or False, got {flag!r}")


def _gif_fps(motion, gif_step: int) -> float:
    """The motion's frame rate over the GIF's frame step, in [1, 50] (25 for a single frame)."""
    dt = float(np.median(np.diff(motion.times))) * gif_step if motion.n_frames > 1 else 0.0
    return min(50.0, max(1.0, 1.0 / dt)) if dt > 0 else 25.0


def _describe_frames(motion, idx, per_frame, width, height, floor, options) -> list[FrameScene]:
    """The FrameScene of every frame to render; ValueError unless they all have one image size."""
    scenes = []
    for f, (v, opts, label) in zip(idx, per_frame):
        fs = describe(motion, f, v, width, height, floor, **{**options, **opts})
        scenes.append(fs if label is None else dataclasses.replace(fs, view=label))
    sizes = sorted({(fs.camera.width, fs.camera.height) for fs in scenes})
    if len(sizes) > 1:
        raise ValueError(f"all frames must have one image size, got {', '.join(f'{w}x{h}' for w, h in sizes)}: "
                         f"an explicit Camera view must match width x height = {width}x{height}")
    return scenes


def _plan_outputs(out: Path, motion, idx, preview: bool, overwrite: bool):
    """(frame paths, preview paths by kind, the outputs that exist already), checked before anything renders;
    creates ``out``."""
    paths = [out / frame_filename(f, motion.n_frames) for f in idx]
    previews = {k: out / name for k, name in PREVIEW_NAMES.items()} if preview else {}
    existing = [p for p in [*paths, *previews.values()] if p.exists()]
    if existing and not overwrite:
        more = f" and {len(existing) - 1} more" if len(existing) > 1 else ""
        raise FileExistsError(f"{str(existing[0])!r}{more} already exist(s); pass overwrite=True "
                              "(CLI: --overwrite) to replace")
    out.mkdir(parents=True, exist_ok=True)
    for p in [*paths, *previews.values()]:
        check_target(p, overwrite)
    return paths, previews, existing


def _make_jobs(motion, scenes, paths, gif_step: int, *, depth, segment_ids, overwrite, compression,
               preview) -> list[_Job]:
    """One job per frame: where to write it, its header attributes and which previews it feeds."""
    import walker

    width, height = scenes[0].camera.width, scenes[0].camera.height
    base_attrs = {"walker_version": str(getattr(walker, "__version__", "unknown")), "motion_frames": motion.n_frames}
    if segment_ids:
        base_attrs["segment_names"] = [*scenes[0].names, "floor"]
    thumb_factor = min(-(-width // GIF_MAX_WIDTH), height) if preview else None
    mid = len(scenes) // 2
    return [_Job(fs, str(p), {**base_attrs, "frame": fs.frame, "time_s": float(fs.time_s), "view": fs.view,
                              **camera_attributes(fs.camera)},
                 depth, segment_ids, overwrite, thumb_factor if k % gif_step == 0 else None, compression,
                 preview and k == mid)
            for k, (fs, p) in enumerate(zip(scenes, paths))]


def _run(jobs: list[_Job], strobe: FrameScene | None, workers: int, results: list, progress: bool,
         label: str) -> np.ndarray | None:
    """Render ``jobs`` (filling ``results`` in place) and the strobe scene, in this process or a pool, with
    an optional progress bar; return the strobe image (or None)."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="frame", desc=label, leave=True)
    try:
        if workers > 1:
            return _run_pool(jobs, strobe, workers, results, bar)
        import OpenEXR

        from .mitsuba import ensure_variant

        ensure_variant()
        exr_threads = OpenEXR.global_thread_count()
        OpenEXR.set_global_thread_count(os.cpu_count() or 1)  # ZIP-compress line blocks in parallel
        try:
            for k, job in enumerate(jobs):
                results[k] = _render_job(job)
                if bar is not None:
                    bar.update(1)
            return None if strobe is None else _render_strobe(strobe)
        finally:
            OpenEXR.set_global_thread_count(exr_threads)
    finally:
        if bar is not None:
            bar.close()


def _write_previews(previews, results, strobe_rgb, gif_step, gif_fps, overwrite, written: list) -> None:
    """preview.png (the middle frame), sequence.gif (every ``gif_step``-th frame) and strobe.png, appended to
    ``written`` as each is finished."""
    written.append(write_png(previews["preview"], results[len(results) // 2].full, overwrite=overwrite))
    thumbs = [r.thumb for r in results[::gif_step]]
    written.append(write_gif(previews["gif"], thumbs, fps=gif_fps, max_width=None, overwrite=overwrite))
    written.append(write_png(previews["strobe"], strobe_rgb, overwrite=overwrite))


def _fill_timings(timings: dict, results, workers: int, t_start: float, t_describe: float, t_render: float):
    t_end = time.perf_counter()
    per = [r.seconds for r in results]
    timings.update({
        "describe": t_describe - t_start,
        "frames_wall": t_render - t_describe,
        "previews": t_end - t_render,
        "total": t_end - t_start,
        "workers": workers,
        **{f"sum_{k}": float(sum(s[k] for s in per)) for k in per[0]},
    })
