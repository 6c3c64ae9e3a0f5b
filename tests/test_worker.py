"""Render workers (mitsuba_scenes.worker): the pool's workers reuse freed memory instead of faulting in fresh pages."""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor

import pytest

from mitsuba_scenes import worker
from mitsuba_scenes.render import spawn_pool
from mitsuba_scenes.scene import describe

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc settings")


def test_render_pool_workers_reuse_freed_memory(short_walk, render_page_faults):
    """A spawn worker with glibc's defaults faults in fresh pages for every frame (Mitsuba's film and image
    block: about 3,000 a 640x480 frame); the render pool's workers (``worker.reuse_freed_memory`` in their
    initializer) reuse the previous frame's."""
    scene = describe(short_walk, 3, "45", 640, 480)
    pages = 2 * 640 * 480 * 4 * 4 // 4096  # one float32 RGBA image per frame, in pages
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as plain:
        default = render_page_faults(plain.submit, scene)
        assert plain.submit(worker.reuse_freed_memory).result() is True  # glibc here
        later = render_page_faults(plain.submit, scene)  # the same process, now set
    pool, _ = spawn_pool(1)
    try:
        pooled = render_page_faults(pool.submit, scene)
    finally:
        pool.shutdown()
    assert default > pages  # measured: 6,800
    assert later < default / 5 and pooled < default / 5, (default, later, pooled)  # measured: 0-1,000
