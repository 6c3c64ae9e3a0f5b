"""The render pool's spawn workers and a script without the ``if __name__ == "__main__":`` guard.

Python's ``spawn`` start method prepares each worker by running the caller's main script again (as
``__mp_main__``) before the worker takes any work. A script that calls ``render_sequence(..., workers=2)``
from its top-level code without the guard therefore calls it again in every worker, where multiprocessing
refuses to start processes ("An attempt has been made to start a new process before the current process has
finished its bootstrapping phase"): each worker used to die with a long traceback and the parent's pool
broke (``BrokenProcessPool``). Now such a worker exits quietly with :data:`EXIT_UNGUARDED_MAIN`
(:func:`exit_if_preparing`), and the parent, finding that exit code among its workers after the pool broke
(:class:`RecordingSpawnContext`), raises :class:`MainGuardError` saying what to change.

The workers live and die with the parent:

- A worker dies with its parent, even when the parent is killed with SIGKILL and can clean up nothing
  (:func:`init_worker`): on Linux by ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, elsewhere by a thread that
  polls the parent every :data:`PARENT_POLL_S` seconds. They used to live on for minutes after
  ``kill``, rendering and holding the parent's stdout open (``walker render ... | cat`` never ended).
  Multiprocessing's resource tracker exits by itself once the parent and the workers are gone (it
  reads until the last of them closes its pipe).
- A worker ignores SIGINT and SIGHUP, which the terminal sends to the whole foreground process group
  (Ctrl-C, a closed terminal): the parent alone handles them, cancels the queued frames and shuts the
  pool down, so no worker prints a KeyboardInterrupt traceback. They are blocked from before the worker
  is spawned until it ignores them (:class:`WorkerProcess`). SIGTERM keeps its default action in the
  workers: the pool itself stops a broken pool's workers with it.
- While a pool renders (and for the whole ``walker`` command line), SIGTERM and SIGHUP raise
  :class:`Terminated`, a KeyboardInterrupt, in the main thread, so they take the same clean way out as
  Ctrl-C (:func:`terminating_signals`). Only signals that would have terminated the process are taken
  (not under ``nohup``, not where the program set its own handler); a second one terminates at once.
  While the pool submits its jobs (and starts its processes), signals wait (:func:`deferred_signals`).
- :func:`fitting_workers` caps the workers to the cores and to the memory available.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import multiprocessing.context
import os
import signal
import sys
import threading
import time

from walker.validation import available_memory

__all__ = ["MainGuardError", "EXIT_UNGUARDED_MAIN", "exit_if_preparing", "RecordingSpawnContext",
           "unguarded_main_error", "Terminated", "terminating_signals", "init_worker", "WorkerProcess",
           "deferred_signals", "fitting_workers", "capped_workers", "worker_bytes", "available_memory"]

#: Exit code of a worker that found its parent gone (sysexits.h's EX_UNAVAILABLE).
EXIT_ORPHANED = 69

#: Seconds between a worker's checks that its parent still lives (where no death signal is available).
PARENT_POLL_S = 0.5

#: The signals a worker ignores: the terminal sends them to the whole foreground process group.
GROUP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGHUP") if hasattr(signal, name))

#: The signals the command line and a rendering pool turn into :class:`Terminated`.
TERMINATING_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))

_PR_SET_PDEATHSIG = 1  # linux/prctl.h

#: Exit code of a worker that found itself re-running the caller's script (sysexits.h's EX_CONFIG).
EXIT_UNGUARDED_MAIN = 78


class MainGuardError(RuntimeError):
    """The pool's workers re-ran the calling script's top-level code: it needs the main guard, or workers=1."""

    __module__ = "mitsuba_scenes.render"  # its public home (tracebacks name it so; pickle finds it there)


def preparing() -> bool:
    """True in a spawn worker while it runs the main script again, before it takes any work: the flag that
    ``multiprocessing.spawn`` sets for that phase and tests itself before refusing to start a process."""
    return bool(getattr(multiprocessing.current_process(), "_inheriting", False))


def exit_if_preparing() -> None:
    """In a spawn worker re-running the caller's script: exit at once and quietly (SystemExit with
    :data:`EXIT_UNGUARDED_MAIN`); the parent reports it. Elsewhere: nothing."""
    if preparing():
        raise SystemExit(EXIT_UNGUARDED_MAIN)


class RecordingSpawnContext(multiprocessing.context.SpawnContext):
    """The spawn context, keeping every process it makes (``ProcessPoolExecutor`` makes its workers with
    ``mp_context.Process``) so that their exit codes can be read after the pool broke."""

    def __init__(self):
        super().__init__()
        self.processes: list = []
        _start_resource_tracker()  # before the pool's queues need it

    def Process(self, *args, **kwargs):  # noqa: N802 -- multiprocessing's name
        process = WorkerProcess(*args, **kwargs)
        self.processes.append(process)
        return process


def unguarded_main_error(ctx: RecordingSpawnContext, workers: int) -> MainGuardError | None:
    """The error to raise when a worker of ``ctx`` (joined) exited with :data:`EXIT_UNGUARDED_MAIN`, else None."""
    if not any(p.exitcode == EXIT_UNGUARDED_MAIN for p in ctx.processes):
        return None
    script = getattr(sys.modules.get("__main__"), "__file__", None)
    script = repr(script) if script else "the main script"
    return MainGuardError(
        f"render_sequence(workers={workers}) could not start its worker processes: Python's 'spawn' start "
        f"method runs {script} again in each worker, and its top-level code calls render_sequence again there. "
        'Put that code under `if __name__ == "__main__":` (the multiprocessing docs\' "Safe importing of main '
        'module"), or pass workers=1 to render in this process.')


class WorkerProcess(multiprocessing.context.SpawnProcess):
    """A spawn process that starts with :data:`GROUP_SIGNALS` blocked (the signal mask survives fork and exec),
    so a Ctrl-C while it imports Python and Mitsuba stays pending until :func:`init_worker` ignores it. In the
    parent they are blocked only in the starting thread, for the fork and exec: a signal then goes to another
    thread or waits, and is not lost."""

    def start(self):
        _start_resource_tracker()  # starting it unblocks SIGINT: start it first
        with _blocked(GROUP_SIGNALS):
            super().start()


@contextlib.contextmanager
def _blocked(signals):
    """Block ``signals`` in this thread while inside (where threads have signal masks); restore the mask."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _start_resource_tracker() -> None:
    """Start multiprocessing's resource tracker (if it is not running) with :data:`GROUP_SIGNALS` blocked: it
    ignores SIGINT and SIGTERM itself but would die of the terminal's SIGHUP, and the one started after it would
    print a traceback for each semaphore it never saw."""
    if os.name != "posix":  # no resource tracker elsewhere
        return
    from multiprocessing import resource_tracker

    with _blocked(GROUP_SIGNALS):
        resource_tracker.ensure_running()


def init_worker(parent: int | None) -> None:
    """In a pool worker, before it takes work: ignore :data:`GROUP_SIGNALS` and die with the process ``parent``
    (its pid; None: the current parent). Exits at once (:data:`EXIT_ORPHANED`) if the parent is already gone."""
    for signum in GROUP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)  # discards one that is pending
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, GROUP_SIGNALS)
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        try:  # SIGKILL when the thread that spawned this process ends: it lives as long as the pool
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # died before the death signal was set: it will not come
        os._exit(EXIT_ORPHANED)
    threading.Thread(target=_watch_parent, args=(parent,), name="walker-parent-watch", daemon=True).start()


def _watch_parent(parent: int) -> None:
    """Exit this process once its parent ``parent`` is gone (an orphan is re-parented, so its ppid changes)."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(EXIT_ORPHANED)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived (``signum``): raised in the main thread like KeyboardInterrupt for Ctrl-C, so
    ``except KeyboardInterrupt`` cleanup runs the same way. The exit code to report is ``128 + signum``."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Caught:
    """The first signal :func:`terminating_signals` turned into :class:`Terminated` (None: none yet)."""

    signum: int | None = None


@contextlib.contextmanager
def terminating_signals(signals=TERMINATING_SIGNALS):
    """Inside, each of ``signals`` whose action is the default (terminate) raises :class:`Terminated` in the main
    thread; a second one of them terminates the process at once, by the default action (a cleanup that hangs
    can still be stopped). Yields a :class:`_Caught` naming the first. Outside the main thread, and for signals
    that are ignored (``nohup``) or have the program's own handler, nothing changes. The handlers are
    restored on the way out."""
    caught = _Caught()

    def handler(signum, frame):
        if caught.signum is not None:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        caught.signum = signum
        raise Terminated(signum)

    previous = {}
    if threading.current_thread() is threading.main_thread():
        previous = {s: signal.signal(s, handler) for s in signals if signal.getsignal(s) == signal.SIG_DFL}
    try:
        yield caught
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)


@contextlib.contextmanager
def deferred_signals(signals=GROUP_SIGNALS + TERMINATING_SIGNALS):
    """Inside, the Python handlers of ``signals`` wait: a signal that arrives is raised again
    (``signal.raise_signal``) on the way out, when its handler is back. For steps that must not stop half-way:
    a pool interrupted while it submits may have started a worker it does not know yet (which would then keep
    the interpreter from exiting), and the futures it returned are not recorded for the cleanup. Outside the
    main thread, and for ignored or default signals, nothing changes."""
    pending, previous = [], {}
    if threading.current_thread() is threading.main_thread():
        for signum in dict.fromkeys(signals):
            if callable(signal.getsignal(signum)):
                previous[signum] = signal.signal(signum, lambda s, frame: pending.append(s))
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
        for signum in dict.fromkeys(pending):
            signal.raise_signal(signum)


#: A worker's memory, measured as the peak resident size (VmHWM) of a spawn worker rendering one frame
#: (scalar_rgb, ZIP, previews on, Mitsuba 3.9.1): ~111 MB after importing Mitsuba, ~128 MB after a first 64x48
#: frame; the peak grows by 68-75 B per pixel from 1920x1080 to 8192x4096 (2.4 GB there), by 112-119 B with
#: depth, ids and a Cryptomatte (3.9 GB). Rounded up: a base and bytes per pixel, without and with those channels.
WORKER_BASE_BYTES = 150_000_000
WORKER_PIXEL_BYTES = (72, 120)

#: The part of the available memory the workers may take (the rest: the parent, the page cache's floor).
MEMORY_SHARE = 0.8


def worker_bytes(width: int, height: int, extra_channels: bool = False) -> int:
    """Estimated peak memory (bytes) of one worker rendering ``width`` x ``height`` frames; ``extra_channels``:
    with depth, segment ids or a Cryptomatte."""
    return WORKER_BASE_BYTES + width * height * WORKER_PIXEL_BYTES[bool(extra_channels)]


def fitting_workers(requested: int, width: int, height: int, extra_channels: bool = False) -> tuple[int, str | None]:
    """(workers to start, why that is fewer than ``requested`` or None): at most one per core (more only
    share the cores, each paying its start and its memory: `walker render --workers 64` on the 2-core machine
    peaked at 7.9 GB resident and took 3x as long as 2 workers, at 0.35 GB) and as many as :func:`worker_bytes`
    fits into :data:`MEMORY_SHARE` of :func:`available_memory`; at least one."""
    cores = os.cpu_count() or 1
    need, free = worker_bytes(width, height, extra_channels), available_memory()
    by_memory = requested if free is None else max(1, int(free * MEMORY_SHARE // need))
    n = min(requested, cores, by_memory)
    if n == requested:
        return n, None
    if by_memory < min(requested, cores):
        return n, (f"each needs ~{need / 1e9:.2f} GB for {width}x{height} frames and {free / 1e9:.1f} GB of "
                   "memory is available")
    return n, f"this machine has {cores} core{'s' if cores > 1 else ''}"


def capped_workers(requested: int, width: int, height: int, extra_channels: bool = False) -> int:
    """:func:`fitting_workers`, with a RuntimeWarning when that is fewer than ``requested``."""
    n, why = fitting_workers(requested, width, height, extra_channels)
    if why is not None:
        import warnings

        warnings.warn(f"render_sequence: rendering with {n} worker{'s' if n > 1 else ''}, not workers={requested}: "
                      f"{why}", RuntimeWarning, stacklevel=_outside_stacklevel())
    return n


def _outside_stacklevel() -> int:
    """The ``stacklevel`` for a warning raised in this package's caller's call (the first frame outside it)."""
    package = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(1), 1  # the function that warns (stacklevel 1), in this package
    while frame is not None and os.path.dirname(os.path.abspath(frame.f_code.co_filename)) == package:
        frame, level = frame.f_back, level + 1
    return level
