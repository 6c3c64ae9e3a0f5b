"""Render frames on an executor the caller owns: a ``dask.distributed.Client`` or any ``concurrent.futures.Executor``.

What crosses the wire is the renderer-neutral frame job (``frame_jobs.FrameJob``: NumPy arrays, names and
flags; Mitsuba objects do not pickle); the worker builds the Mitsuba scene, renders it and writes the frame.
Where the files are written is the job's choice (``write_on``):

- ``"workers"``: each worker writes its frames into the output folder, which all workers must see at the same
  path (a shared folder, or a cluster on this machine). The client checks every frame it is told about; a
  frame it cannot see there fails the job at once, naming ``write_on="client"``.
- ``"client"``: each worker encodes its frame into a private temporary folder and sends the bytes back; the
  client writes them (atomically, as everywhere). For clusters without a shared folder; costs the transfer
  (about 0.19 MB a 640x480 half-float ZIP frame, 2.3 MB float32).

On a Dask cluster a plugin (:func:`dask_plugin`) selects the variant and one drjit thread in each worker
process (drjit sizes its pool from the core count and ignores ``OMP_NUM_THREADS``); a worker that dies
mid-frame has its tasks rescheduled by Dask (its half-written frame is a temporary the job removes). A frame
that fails twice (an exception both times, or a worker lost three times, Dask's ``allowed-failures``) fails the
job with :class:`FrameFailedError`: one line naming the frame, the worker and its error.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import os

from walker.files import write_atomic
from walker.validation import check_int

from .worker import FrameError, prepare_worker, remote_frames, remote_strobe

__all__ = ["FrameFailedError", "FrameError", "WRITE_ON", "MAX_ATTEMPTS", "Remote", "remote", "is_dask_client",
           "dask_plugin", "prepare_worker", "run_executor", "check_write_on", "frames_per_task", "TASK_SLOTS",
           "where_to_render"]

#: Where the frames of an executor job are written: by the workers (shared folder) or by the client.
WRITE_ON: tuple[str, ...] = ("workers", "client")

#: A frame is submitted at most this often before its failure fails the job.
MAX_ATTEMPTS = 2

#: Slots up to which each task renders one frame (``frames_per_task``).
TASK_SLOTS = 8

#: Jobs queued per executor thread: enough that none waits for the next scene, few enough that a long job
#: never holds its scenes in memory (each is described when it is submitted).
QUEUE_PER_THREAD = 4


class FrameFailedError(RuntimeError):
    """A frame failed ``MAX_ATTEMPTS`` times on the executor: the job stops (its finished frames stay)."""

    __module__ = "mitsuba_scenes.render"  # its public home


def check_write_on(write_on: str) -> str:
    """``write_on`` if it is one of :data:`WRITE_ON`; ValueError naming it otherwise."""
    if not isinstance(write_on, str) or write_on not in WRITE_ON:
        raise ValueError(f"write_on must be one of {', '.join(map(repr, WRITE_ON))}, got {write_on!r}")
    return write_on


def is_dask_client(obj) -> bool:
    """Whether ``obj`` is a ``distributed.Client`` (read off its class, without importing Dask)."""
    return any(c.__name__ == "Client" and c.__module__.startswith("distributed") for c in type(obj).__mro__)


def dask_plugin(*, reuse_freed_memory: bool = False):
    """The Dask worker plugin that sets each worker up for rendering (``_dask.WalkerWorkerPlugin``: scalar_rgb,
    one drjit thread; with ``reuse_freed_memory`` the local render pool's malloc settings too,
    ``worker.reuse_freed_memory``: 143-149 instead of 169 ms a 640x480 frame on a LocalCluster worker).
    Rendering registers it with the default, which keeps a plugin already registered;
    ``client.register_plugin(dask_plugin(reuse_freed_memory=True))`` sets the workers of a cluster that only
    renders, also workers already running. Needs ``walker[dask]``."""
    from . import _dask

    return _dask.WalkerWorkerPlugin(reuse_freed_memory=reuse_freed_memory)


@dataclasses.dataclass(frozen=True)
class Remote:
    """Where a render's frames go: a ``concurrent.futures`` executor, the tasks it runs at once, where frames
    are written (:data:`WRITE_ON`) and whether it is a Dask cluster's."""

    pool: cf.Executor
    slots: int
    write_on: str
    dask: bool
    in_process: bool = False  # its tasks run in this process (threads): Mitsuba's variant is set here


def remote(executor, write_on: str = "workers") -> Remote:
    """The :class:`Remote` of ``executor``: a Dask client gets the worker plugin and its ``get_executor``;
    any ``concurrent.futures.Executor`` is used as it is. ValueError naming ``executor`` or ``write_on``."""
    check_write_on(write_on)
    if is_dask_client(executor):
        from . import _dask

        return Remote(_dask.executor(executor), _dask.task_slots(executor), write_on, True)
    if isinstance(executor, cf.Executor):
        return Remote(executor, int(getattr(executor, "_max_workers", 0) or os.cpu_count() or 1), write_on, False,
                      isinstance(executor, cf.ThreadPoolExecutor))
    raise ValueError("executor must be a dask.distributed.Client or a concurrent.futures.Executor "
                     f"(e.g. ProcessPoolExecutor), got {type(executor).__name__}")


def where_to_render(workers, executor, write_on: str) -> tuple[int | None, Remote | None]:
    """(``workers`` checked: None or in [1, 64], the :class:`Remote` of ``executor`` or None) for
    ``render_sequence`` and ``batch``; ValueError for both given or a bad ``write_on``."""
    workers = None if workers is None else check_int(workers, 1, "workers", 64)
    if executor is not None and workers is not None:
        raise ValueError(f"pass workers (a local pool) or executor, not both (got workers={workers})")
    check_write_on(write_on)
    return workers, None if executor is None else remote(executor, write_on)


def _deliver(job, outcome) -> object:
    """The frame's result on the client: write the bytes a worker sent, or check that the files a worker
    wrote are there (a worker without the shared folder wrote them elsewhere)."""
    result, data, where = outcome
    if data is not None:
        for path in result.files:
            payload = data[path.suffix]
            # the job's name, freed for it; no fsync, as a worker's frame (worker.render_job)
            write_atomic(path, lambda f: f.write(payload), overwrite=True, durable=False)
        return result
    missing = [p for p in result.files if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"frame {job.scene.frame} was written by the worker on {where} to {str(missing[0])!r}, "
                                "which this machine does not see: the workers do not share the output folder; "
                                "render with write_on='client' (CLI: --write-on client)")
    return result


def frames_per_task(n_frames: int, slots: int) -> int:
    """Frames each task renders: 1 up to ``TASK_SLOTS`` slots; beyond, ceil(slots / TASK_SLOTS), so that one
    client keeps many workers busy (it spends ~15-20 ms of CPU on each Dask task, ``bench/scale.py``), but
    never so many that a sequence has fewer tasks than twice the slots."""
    if slots <= TASK_SLOTS:
        return 1
    return max(1, min(-(-slots // TASK_SLOTS), n_frames // (2 * slots)))


def run_executor(jobs, strobe, where: Remote, results: list, bar):
    """Render ``jobs`` (a sequence of ``FrameJob``, each made when submitted) on ``where``, filling
    ``results`` in place; return the strobe image (or None). The strobe goes first (it is the longest task).
    Frames go in tasks of ``frames_per_task``, at most ``QUEUE_PER_THREAD`` tasks per executor thread queued.
    A failed frame is submitted again once, alone. On a second failure or any other error the tasks already
    submitted are finished first (so no worker writes into the folder after the job has ended) and recorded,
    then the error propagates; on Ctrl-C they are cancelled at once (a task already running on a worker still
    completes its frames, atomically)."""
    pool, slots, send_bytes = where.pool, where.slots, where.write_on == "client"
    per_task = frames_per_task(len(jobs), slots)
    queue, futures, failures = iter(range(len(jobs))), {}, {}

    def submit(ks: list[int]) -> cf.Future:
        batch = [dataclasses.replace(jobs[k], overwrite=True) for k in ks]  # the job's names: a rerun replaces
        fut = pool.submit(remote_frames, batch, send_bytes)
        futures[fut] = (ks, batch)
        return fut

    def failed(k: int, job, error) -> cf.Future:
        failures[k] = failures.get(k, 0) + 1
        if failures[k] >= MAX_ATTEMPTS:
            raise FrameFailedError(f"frame {job.scene.frame} failed {failures[k]} times; last error {_one_line(error)}")
        return submit([k])

    strobe_future, active = None, set()
    try:
        strobe_future = None if strobe is None else pool.submit(remote_strobe, strobe)
        while len(active) < max(2, QUEUE_PER_THREAD * slots) and (ks := _take(queue, per_task)):
            active.add(submit(ks))
        while active:
            done, active = cf.wait(active, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                ks, batch = futures.pop(fut)
                exc = fut.exception()
                outcomes = [exc] * len(ks) if exc is not None else fut.result()
                for k, job, outcome in zip(ks, batch, outcomes):
                    if isinstance(outcome, BaseException):
                        active.add(failed(k, job, outcome))
                        continue
                    results[k] = _deliver(job, outcome)
                    if bar is not None:
                        bar.update(1)
                if ks := _take(queue, per_task):
                    active.add(submit(ks))
        return None if strobe_future is None else strobe_future.result()
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):  # at once: tasks running on workers finish in the background
            for fut in [*futures, *([strobe_future] if strobe_future is not None else [])]:
                fut.cancel()
        else:  # the queued frames first (at most QUEUE_PER_THREAD per thread): none writes after the job ends
            cf.wait([*futures, *([strobe_future] if strobe_future is not None else [])])
        for fut, (ks, batch) in list(futures.items()):
            if fut.done() and not fut.cancelled() and fut.exception() is None:
                for k, job, outcome in zip(ks, batch, fut.result()):
                    if results[k] is None and not isinstance(outcome, BaseException):
                        with contextlib.suppress(Exception):
                            results[k] = _deliver(job, outcome)
        raise


def _take(queue, count: int) -> list[int]:
    out = []
    for k in queue:
        out.append(k)
        if len(out) == count:
            break
    return out


def _one_line(exc: BaseException) -> str:
    text = str(exc) if isinstance(exc, FrameError) else f"(on the executor): {type(exc).__name__}: {exc}"
    return " ".join(text.split())
