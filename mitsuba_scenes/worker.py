"""What runs in a worker process: set the process up (``prepare_worker``), render and write one frame
(``render_job``), render the strobe (``render_strobe``), and the executor tasks around them (``remote_frame``,
``remote_strobe``), whose errors come back as one picklable line naming the worker (``FrameError``).

The render pool (``render``), any ``concurrent.futures`` executor and a Dask cluster (``executors``) run these;
nothing here imports them. Optional depth and segment-id channels come from the analytic NumPy tracer
(``mitsuba_scenes.reference``) rather than Mitsuba's ``aov`` integrator (see :func:`aux_channels`).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import socket
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .exr import write_exr
from .frame_jobs import FrameJob, FrameResult
from .preview import thumbnail, to_srgb8, write_png
from .scene import FrameScene

__all__ = ["prepare_worker", "reuse_freed_memory", "render_job", "render_strobe", "aux_channels", "remote_frame",
           "remote_frames", "remote_strobe", "FrameError"]


def prepare_worker() -> None:
    """In a worker process: Mitsuba's scalar_rgb variant (``mitsuba.ensure_variant``) and one drjit thread, so
    that one worker per core does not oversubscribe the cores. For a ``ProcessPoolExecutor`` of your own, pass
    ``initializer=prepare_worker``; the Dask plugin calls it in every worker."""
    import drjit as dr

    from .mitsuba import ensure_variant

    ensure_variant()
    dr.set_thread_count(1)


#: glibc malloc settings of the render pool's own workers (``reuse_freed_memory``): blocks under 32 MiB (glibc's
#: largest threshold on 64-bit) come from the heap, and up to 256 MiB of freed heap stays mapped.
MALLOC_MMAP_THRESHOLD_BYTES = 32 << 20
MALLOC_TRIM_THRESHOLD_BYTES = 256 << 20
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc malloc.h


def reuse_freed_memory() -> bool:
    """In a render worker this package owns: let each frame reuse the previous frame's memory. By default
    glibc gives blocks over its (adaptive, at most 32 MiB) threshold their own mapping and returns them when
    freed, so every frame's images (Mitsuba's film and image block, ~6 MB at 640x480, and the arrays made from
    them) fault in fresh pages: ~3,000 page faults a frame, 8-15 ms of system time against a 140 ms render on
    the 2-core machine (``bench/render.py`` measures a floor with and without these settings). With
    :data:`MALLOC_MMAP_THRESHOLD_BYTES` and :data:`MALLOC_TRIM_THRESHOLD_BYTES` (``mallopt``) blocks under 32
    MiB come from the heap and up to 256 MiB of them stay mapped while the worker lives (pool workers end with
    their pool; a 3840x2160 RGBA float32 image, 133 MB, is still mapped afresh each frame). Dask workers get it
    only when asked (``_dask.WalkerWorkerPlugin``): their nanny sets its own malloc trimming. True if set
    (glibc on Linux), False elsewhere."""
    import ctypes

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # noqa: B018 -- glibc only: another C library's mallopt takes other codes
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MALLOC_MMAP_THRESHOLD_BYTES)) and \
        bool(mallopt(_M_TRIM_THRESHOLD, MALLOC_TRIM_THRESHOLD_BYTES))


class FrameError(RuntimeError):
    """A frame failed on a worker: ``where`` (host and pid) and the worker's error, as one line."""

    def __init__(self, message: str):
        super().__init__(message)

    def __reduce__(self):
        return type(self), (str(self),)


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


def render_job(job: FrameJob) -> FrameResult:
    from .mitsuba import render_frame

    t0 = time.perf_counter()
    # R, G, B bit-identical to an RGB film; A = ray hit 1 / miss 0. Half floats are what the EXR stores: the PNG
    # and the previews show the same values (also when the frame is kept and they are made from its file)
    rgba = render_frame(job.scene, alpha=True, half=job.half and job.exr)
    t1 = time.perf_counter()
    aux = aux_channels(job.scene, job.depth, job.segment_ids or job.cryptomatte)
    t2 = time.perf_counter()
    ids = aux.get("segment_id")
    names = [*job.scene.names, *(["floor"] if job.scene.floor is not None else [])]
    new_exr = job.exr and not os.path.lexists(job.path)
    if job.exr:
        write_exr(job.path, rgba, depth=aux.get("depth"), segment_id=ids if job.segment_ids else None,
                  cryptomatte=(ids, names) if job.cryptomatte else None, attributes=job.attributes,
                  overwrite=job.overwrite, compression=job.compression, half=job.half, far_depth=job.far_depth,
                  layout=job.layout, durable=False)  # no fsync: a frame a system crash cut short fails the
        # job's completeness check (outputs.is_complete) and is rendered again; the manifest is fsync'ed
    if job.png_path is not None:
        try:
            write_png(job.png_path, rgba, overwrite=job.overwrite, durable=False)
        except BaseException:
            if new_exr:  # the frame is one unit: no EXR this call created stays without its PNG
                Path(job.path).unlink(missing_ok=True)
            raise
    t3 = time.perf_counter()
    full = to_srgb8(rgba[..., :3]) if job.keep_full else None
    thumb = None if job.thumb_factor is None else thumbnail(rgba, job.thumb_factor)
    t4 = time.perf_counter()
    return FrameResult(job.path if job.exr else None, thumb, full,
                       {"render": t1 - t0, "aux": t2 - t1, "exr": t3 - t2, "preview": t4 - t3}, job.png_path)


def render_strobe(scene: FrameScene) -> np.ndarray:
    from .mitsuba import render_frame

    return render_frame(scene)


def _where() -> str:
    return f"{socket.gethostname()} pid {os.getpid()}"


def remote_frame(job, send_bytes: bool):
    """A worker's task: render and write ``job`` (:func:`render_job`); with ``send_bytes`` into a private
    temporary folder, returning the files' bytes too. Returns (FrameResult, {suffix: bytes} or None, where)."""
    from .mitsuba import ensure_variant

    try:
        ensure_variant()
        if not send_bytes:
            return render_job(job), None, _where()  # a module global, looked up now: tests replace it
        tmp = Path(tempfile.mkdtemp(prefix="walker-frame-"))
        try:
            local = dataclasses.replace(job, path=str(tmp / Path(job.path).name), overwrite=True,
                                        png_path=None if job.png_path is None else str(tmp / Path(job.png_path).name))
            result = render_job(local)
            data = {Path(p).suffix: p.read_bytes() for p in result.files}
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return dataclasses.replace(result, path=job.path if job.exr else None, png_path=job.png_path), data, _where()
    except Exception as exc:  # one line, picklable, naming the worker
        raise FrameError(f"on {_where()}: {type(exc).__name__}: {exc}".replace("\n", " ")) from None


def remote_frames(jobs, send_bytes: bool) -> list:
    """A worker's task of several frames: :func:`remote_frame` of each of ``jobs``, in order; a frame that fails
    gives its ``FrameError`` in its place (the others are still rendered)."""
    out = []
    for job in jobs:
        try:
            out.append(remote_frame(job, send_bytes))
        except FrameError as exc:
            out.append(exc)
    return out


def remote_strobe(scene):
    """A worker's task: the strobe image (linear RGB) of ``scene``."""
    from .mitsuba import ensure_variant

    ensure_variant()
    return render_strobe(scene)
