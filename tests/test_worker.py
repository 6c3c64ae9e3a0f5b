"""Render workers (mitsuba_scenes.worker): the pool's workers reuse freed memory instead of faulting in fresh pages."""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor

import pytest

from mitsuba_scenes import worker
from mitsuba_scenes.mitsuba import render_frame
from mitsuba_scenes.render import spawn_pool
from mitsuba_scenes.scene import describe

#: Evaluated in a worker (``eval`` is a builtin, so it pickles): the minor page faults of rendering ``scene``
#: twice, after one render to warm up.
_PROBE = ("(lambda r: [render(scene) for _ in range(1)] and (lambda before: [render(scene) for _ in range(2)] "
          "and r.getrusage(r.RUSAGE_SELF).ru_minflt - before)(r.getrusage(r.RUSAGE_SELF).ru_minflt))"
          "(__import__('resource'))")

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc settings")


def _faults(pool, scene) -> int:
    """The probe's page faults in ``pool``'s worker once its heap has settled (the last of 4 probes in a row)."""
    return [pool.submit(eval, _PROBE, {"render": render_frame, "scene": scene}).result() for _ in range(4)][-1]


def test_render_pool_workers_reuse_freed_memory(short_walk):
    """A spawn worker with glibc's defaults faults in fresh pages for every frame (Mitsuba's film and image
    block: about 3,000 a 640x480 frame); the render pool's workers (``worker.reuse_freed_memory`` in their
    initializer) reuse the previous frame's."""
    scene = describe(short_walk, 3, "45", 640, 480)
    pages = 2 * 640 * 480 * 4 * 4 // 4096  # one float32 RGBA image per frame, in pages
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as plain:
        default = _faults(plain, scene)
        assert plain.submit(worker.reuse_freed_memory).result() is True  # glibc here
        later = _faults(plain, scene)  # the same process, now set
    pool, _ = spawn_pool(1)
    try:
        pooled = _faults(pool, scene)
    finally:
        pool.shutdown()
    assert default > pages  # measured: 6,800
    assert later < default / 5 and pooled < default / 5, (default, later, pooled)  # measured: 0-1,000
