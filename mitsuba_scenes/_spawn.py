"""The render pool's spawn workers and a script without the ``if __name__ == "__main__":`` guard.

Python's ``spawn`` start method prepares each worker by running the caller's main script again (as
``__mp_main__``) before the worker takes any work. A script that calls ``render_sequence(..., workers=2)``
from its top-level code without the guard therefore calls it again in every worker, where multiprocessing
refuses to start processes ("An attempt has been made to start a new process before the current process has
finished its bootstrapping phase"): each worker used to die with a long traceback and the parent's pool
broke (``BrokenProcessPool``). Now such a worker exits quietly with :data:`EXIT_UNGUARDED_MAIN`
(:func:`exit_if_preparing`), and the parent, finding that exit code among its workers after the pool broke
(:class:`RecordingSpawnContext`), raises :class:`MainGuardError` saying what to change.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.context
import sys

__all__ = ["MainGuardError", "EXIT_UNGUARDED_MAIN", "exit_if_preparing", "RecordingSpawnContext",
           "unguarded_main_error"]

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

    def Process(self, *args, **kwargs):  # noqa: N802 -- multiprocessing's name
        process = multiprocessing.context.SpawnProcess(*args, **kwargs)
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
