"""Command-line side of rendering on a cluster: ``--scheduler``, ``--dask-local`` and ``--write-on`` (shared by
``walker render``, ``walker sweep`` and ``walker batch``), the executor they name for the length of a command, and
``walker batch`` itself (``mitsuba_scenes.batch``)."""

from __future__ import annotations

import argparse
import contextlib
import re

from .executors import WRITE_ON

__all__ = ["add_cluster_args", "check_cluster_args", "cluster_executor", "add_batch_parser", "cmd_batch",
           "MAX_LOCAL_WORKERS"]

#: Most worker processes ``--dask-local`` starts on this machine.
MAX_LOCAL_WORKERS = 256

_ADDRESS = re.compile(r"(tcp|tls|ucx|inproc)://\S+|[A-Za-z0-9_.\-\[\]:]+:\d+")


def add_cluster_args(p: argparse.ArgumentParser) -> None:
    """The cluster flags, in their own help group."""
    g = p.add_argument_group("cluster (needs the optional extra: pip install \"walker[dask]\")")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="render on the Dask cluster whose scheduler is at ADDRESS (e.g. tcp://host:8786)")
    g.add_argument("--dask-local", type=int, default=None, metavar="N",
                   help="render on a Dask LocalCluster of N single-threaded worker processes started here "
                        "(listening on 127.0.0.1 only, its scratch folder a temporary one)")
    g.add_argument("--write-on", default="workers", choices=WRITE_ON,
                   help="who writes the frames: the workers, into --out, which they must all see (default), or "
                        "this machine, from the bytes the workers send back (a cluster without a shared folder)")


def check_cluster_args(args) -> None:
    """ValueError naming the flag for contradicting or out-of-range cluster flags."""
    if args.scheduler is not None and args.dask_local is not None:
        raise ValueError("pass --scheduler ADDRESS or --dask-local N, not both")
    if args.dask_local is not None and not 1 <= args.dask_local <= MAX_LOCAL_WORKERS:
        raise ValueError(f"--dask-local must be an integer in [1, {MAX_LOCAL_WORKERS}], got {args.dask_local}")
    if args.scheduler is not None and not _ADDRESS.fullmatch(args.scheduler.strip()):
        raise ValueError(f"--scheduler must be a Dask scheduler address such as tcp://host:8786, "
                         f"got {args.scheduler!r}")
    remote = args.scheduler is not None or args.dask_local is not None
    if remote and getattr(args, "workers", None) is not None:
        raise ValueError("--workers sizes the local pool: leave it out with --scheduler or --dask-local")
    if args.write_on != "workers" and not remote:
        raise ValueError("--write-on only applies with --scheduler or --dask-local")


@contextlib.contextmanager
def cluster_executor(args):
    """The Dask client the flags name (None without them), closed afterwards; a LocalCluster is started and
    stopped with it. ImportError naming the extra if Dask is not installed."""
    check_cluster_args(args)
    if args.scheduler is None and args.dask_local is None:
        yield None
        return
    try:
        from . import _dask
    except ImportError:
        raise ImportError("--scheduler and --dask-local need Dask: pip install \"walker[dask]\"") from None
    if args.dask_local is not None:
        with _dask.local_client(args.dask_local) as client:
            yield client
        return
    client = _dask.connect(args.scheduler.strip())
    try:
        yield client
    finally:
        client.close()


def add_batch_parser(sub) -> None:
    """The ``walker batch`` subcommand."""
    p = sub.add_parser("batch", help="render a batch of walks x views (TOML) into one folder tree with a manifest",
                       description="Render every sequence of a batch file (a grid and/or list of walks x views, "
                       "see mitsuba_scenes.batch) into its own folder under --out, with one manifest "
                       "walker_batch.json (parameters, frame checksums, timings, software versions) and, with "
                       "ground_truth = true, a COCO-style ground_truth.json per sequence. Run it again to resume.")
    p.add_argument("jobs", help="batch TOML file")
    p.add_argument("--out", default="batch", help="output folder (default batch)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes, kept warm across the "
                   "batch (default: one per core; 1 renders in this process)")
    p.add_argument("--overwrite", action="store_true", help="replace other jobs' files in the sequence folders")
    p.add_argument("--list", action="store_true", help="print the sequences and their frame counts; render nothing")
    g = p.add_argument_group("messages")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary (errors only)")
    add_cluster_args(p)


def cmd_batch(args) -> int:
    """``walker batch``: check everything, then render (or ``--list``); one summary line per sequence."""
    import sys
    from pathlib import Path

    from . import batch as batch_mod

    if args.workers is not None and not 1 <= args.workers <= 64:
        raise ValueError(f"--workers must be an integer in [1, 64], got {args.workers}")
    check_cluster_args(args)
    try:
        specs = batch_mod.load_batch(args.jobs)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"jobs: {exc}") from None
    if args.list:
        for name, n, (w, h) in batch_mod.plan_batch(specs):
            print(f"{name}: {n} frames, {w}x{h}")
        return 0
    with cluster_executor(args) as executor:
        doc = batch_mod.batch(specs, Path(args.out), executor=executor, write_on=args.write_on,
                              workers=args.workers, overwrite=args.overwrite,
                              progress=not (args.no_progress or args.quiet))
    if not args.quiet:
        size = sum(f["bytes"] for s in doc["sequences"] for f in s.get("frames", []))
        print(f"wrote {len(doc['sequences'])} sequence(s), {doc['frames_done']} frames ({size / 1e6:.1f} MB) to "
              f"{args.out}/ in {doc['wall_s']:.1f} s; manifest {Path(args.out) / batch_mod.BATCH_MANIFEST}",
              file=sys.stdout)
    return 0
