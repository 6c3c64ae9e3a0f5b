"""Dask's side of the executors (``mitsuba_scenes.executors``): the worker plugin, the executor of a client, and
a local cluster for the command line. Imported only when Dask is used (the optional extra ``walker[dask]``)."""

from __future__ import annotations

import contextlib
import logging
import shutil
import tempfile

from distributed import Client, LocalCluster, WorkerPlugin

from walker.validation import check_bool

__all__ = ["WalkerWorkerPlugin", "executor", "task_slots", "local_client", "connect"]

#: Host that the clusters this package starts listen on: this machine only.
LOCAL_HOST = "127.0.0.1"


class WalkerWorkerPlugin(WorkerPlugin):
    """Sets up each worker process for rendering (``worker.prepare_worker``): scalar_rgb, one drjit thread; with
    ``reuse_freed_memory`` also glibc's malloc settings of the local render pool (``worker.reuse_freed_memory``:
    each frame reuses the previous one's memory instead of faulting in fresh pages), which override the nanny's
    ``MALLOC_TRIM_THRESHOLD_`` for the worker's life. Off unless asked (a shared cluster's workers run other
    tasks too); on for the clusters this package starts (``local_client``). To choose it for a cluster of your
    own: ``client.register_plugin(WalkerWorkerPlugin(reuse_freed_memory=True))`` (``executors.dask_plugin``)."""

    name = "walker-render"

    def __init__(self, reuse_freed_memory: bool = False):
        self.reuse_freed_memory = check_bool(reuse_freed_memory, "reuse_freed_memory")
        # the default registered again (each render) keeps the plugin the workers run; an explicit
        # reuse_freed_memory=True replaces it, also on workers already set up (Scheduler.register_worker_plugin)
        self.idempotent = not self.reuse_freed_memory

    def setup(self, worker):
        from . import worker as render_worker

        render_worker.prepare_worker()
        if self.reuse_freed_memory:
            render_worker.reuse_freed_memory()


def executor(client: Client):
    """A ``concurrent.futures`` executor submitting to ``client`` (every task distinct: ``pure=False``), after the
    plugin is registered on its workers (also on workers that join later)."""
    client.register_plugin(WalkerWorkerPlugin())
    return client.get_executor(pure=False)


def task_slots(client: Client) -> int:
    """Tasks the cluster runs at once: the worker threads, at least 1."""
    workers = client.scheduler_info(n_workers=-1).get("workers", {}) if _takes_n_workers(client) else \
        client.scheduler_info().get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))


def _takes_n_workers(client: Client) -> bool:
    import inspect

    return "n_workers" in inspect.signature(client.scheduler_info).parameters


@contextlib.contextmanager
def local_client(n_workers: int, *, host: str = LOCAL_HOST):
    """A ``LocalCluster`` of ``n_workers`` processes with one thread each, listening on ``host`` only, its scratch
    folder a temporary one (removed afterwards), its HTTP server on a free port of ``host``, its workers set up
    with ``WalkerWorkerPlugin(reuse_freed_memory=True)``; yields its client.
    Closed on the way out, also after an error or Ctrl-C."""
    scratch = tempfile.mkdtemp(prefix="walker-dask-")
    try:
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host=host,
                          dashboard_address=f"{host}:0", local_directory=scratch,
                          silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
            client.register_plugin(WalkerWorkerPlugin(reuse_freed_memory=True))  # its workers render only
            yield client
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def connect(address: str, timeout_s: float = 20.0) -> Client:
    """A client of the scheduler at ``address`` (e.g. ``tcp://host:8786``); OSError naming it if it does not answer."""
    try:
        return Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        raise OSError(f"could not connect to the Dask scheduler at {address!r} within {timeout_s:g} s: {exc}") from None
