"""The render pool kept warm between ``render_sequence`` calls of a process (``render._run_pool``).

Starting a spawn pool costs each worker a Python start-up and the import of Mitsuba: 0.6-0.7 s a call on the
2-core machine, 7-8 % of a 100-frame 640x480 sequence (``bench/render.py``). A pool that finished its work
cleanly is kept for the next call with the same number of workers and the same umask, working folder,
environment and ``sys.path`` (what its workers took from this process when they started), for
:data:`POOL_IDLE_S` seconds; after
that, at interpreter exit, or through :func:`close_pool`, its workers are shut down. A pool whose render
failed or was interrupted is never kept. The workers still die with this process (``_spawn.init_worker``).
"""

from __future__ import annotations

import atexit
import os
import sys
import threading

__all__ = ["POOL_IDLE_S", "take", "give_back", "close_pool", "spawn_state"]

#: Seconds an idle pool is kept for the next render.
POOL_IDLE_S = 30.0

_lock = threading.Lock()
_kept: tuple | None = None  # (pool, context, (workers, spawn state), owner pid)
_timer: threading.Timer | None = None


def spawn_state() -> tuple:
    """What a spawn worker took from this process when it started and keeps: the umask (its files' mode),
    the working folder (relative paths), the environment (e.g. ``WALKER_EXR_ZIP_LEVEL``) and ``sys.path``."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask, os.getcwd(), tuple(sorted(os.environ.items())), tuple(sys.path)


def take(workers: int, make) -> tuple:
    """(pool, context, key): the kept pool if it has ``workers`` workers, belongs to this process, all of them
    live and the process is as it was when they started (``spawn_state``); else ``make()``'s (the kept one, if
    any, shut down). ``key`` goes back with the pool to :func:`give_back`."""
    global _kept
    key = (workers, spawn_state())
    with _lock:
        _cancel_timer()
        kept, _kept = _kept, None
    if kept is not None:
        pool, ctx, kept_key, pid = kept
        if kept_key == key and pid == os.getpid() and _alive(pool):
            return pool, ctx, key
        _shutdown(kept)
    return (*make(), key)


def give_back(pool, ctx, key: tuple) -> None:
    """Keep ``pool`` (which finished its work; ``key`` from :func:`take`) for the next render, for
    ``POOL_IDLE_S`` seconds."""
    global _kept, _timer
    with _lock:
        _cancel_timer()
        old, _kept = _kept, (pool, ctx, key, os.getpid())
        _timer = threading.Timer(POOL_IDLE_S, close_pool)
        _timer.daemon = True
        _timer.start()
    if old is not None:
        _shutdown(old)


def close_pool() -> None:
    """Shut the kept pool's workers down now (if there is one)."""
    global _kept
    with _lock:
        _cancel_timer()
        kept, _kept = _kept, None
    if kept is not None:
        _shutdown(kept)


def _alive(pool) -> bool:
    """Not broken, and every worker process still running (none killed from outside meanwhile)."""
    procs = getattr(pool, "_processes", None) or {}
    return not getattr(pool, "_broken", False) and bool(procs) and all(p.is_alive() for p in procs.values())


def _cancel_timer() -> None:
    global _timer
    if _timer is not None:
        _timer.cancel()
        _timer = None


def _shutdown(kept: tuple) -> None:
    if kept[3] == os.getpid():  # a forked child does not own its parent's workers
        kept[0].shutdown(wait=True)


atexit.register(close_pool)
