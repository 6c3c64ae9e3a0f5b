"""Batch jobs: many walks x views rendered into one folder tree with one manifest (``walker batch jobs.toml``).

A batch is a list of sequences, each one ``render_sequence`` job in its own folder (so each resumes by itself),
described by a TOML file or the equivalent dict::

    [defaults]              # every sequence: walk, view and render keys (below)
    size = "320x240"
    fps = 30
    ground_truth = true

    [grid]                  # lists: every combination is a sequence
    height_m = [1.60, 1.85]
    speed = [1.0, 1.4]
    view = ["45", "side"]

    [[walk]]                # optional: named walks, each combined with the grid
    name = "turn"
    waypoints = [[0, 0], [3, 0], [5, 2]]
    start = "standing"
    stop = "standing"

Keys (units in the names or below): walk ``height_m`` (stature, m), ``speed`` (m/s), ``steps``, ``fps`` or
``samples_per_step``, ``waypoints`` ([[x, y], ...] m), ``speeds`` (m/s, one or one per segment), ``start`` and
``stop`` ("steady" | "standing"); view ``view`` ("45", "side", "front"), ``sweep`` (a built-in sweep name or a
TOML file, relative to the batch file) and ``fixed`` (camera framing the whole walk); render ``size``
("WxH" or [W, H] pixels), ``depth``, ``segment_ids``, ``cryptomatte``, ``half``, ``compression``, ``preview``,
``floor``, ``png``, and ``ground_truth`` (``ground_truth.json`` per sequence, ``mitsuba_scenes.ground_truth``).

Outputs in ``out_dir``: one folder per sequence (its ``name``, or the grid values, e.g.
``turn_height_m-1.6_speed-1_view-45``) and ``walker_batch.json``: the batch's format, every sequence's
parameters, frame files with SHA-256 checksums and sizes, ground truth file, timings and status, and the
software versions. Every walk is made and every parameter checked before anything renders; a second run
keeps what is complete and renders the rest.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import os
import platform
import re
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

from walker.files import write_atomic

from .sweeps import BUILTIN_SWEEPS

__all__ = ["batch", "load_batch", "plan_batch", "SequenceSpec", "BATCH_MANIFEST", "FORMAT", "KEYS"]

#: The batch manifest's name, in the batch folder.
BATCH_MANIFEST = "walker_batch.json"

#: Its ``format`` entry.
FORMAT = "walker batch 1"

#: Every key a sequence accepts, with its type and default (None: the function's own default).
KEYS = {
    "height_m": (float, 1.75), "speed": (float, 1.3), "steps": (int, 4), "fps": (float, None),
    "samples_per_step": (int, None), "waypoints": (list, None), "speeds": ((float, list), None),
    "start": (str, "steady"), "stop": (str, "steady"),
    "view": (str, "45"), "sweep": (str, None), "fixed": (bool, False),
    "size": ((str, list), "640x480"), "depth": (bool, False), "segment_ids": (bool, False),
    "cryptomatte": (bool, False), "half": (bool, True), "compression": (str, "zip"), "preview": (bool, True),
    "floor": (bool, True), "png": (bool, False), "ground_truth": (bool, False),
}

_SECTIONS = ("defaults", "grid", "walk", "name")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._\-]{0,120}")
_DEFAULT_FPS = 30.0


@dataclasses.dataclass(frozen=True)
class SequenceSpec:
    """One sequence of a batch: its folder name and every parameter (``KEYS``, defaults filled in)."""

    name: str
    params: dict


def _check_value(where: str, key: str, value):
    if key not in KEYS:
        raise ValueError(f"{where}: unknown key {key!r}; keys: {', '.join(KEYS)}")
    kind = KEYS[key][0]
    kinds = kind if isinstance(kind, tuple) else (kind,)
    ok = any(isinstance(value, k) and not (k in (int, float) and isinstance(value, bool)) for k in kinds)
    ok = ok or (float in kinds and isinstance(value, int) and not isinstance(value, bool))
    if not ok:
        names = " or ".join({float: "a number", int: "an integer", str: "a string", bool: "true or false",
                             list: "a list"}[k] for k in kinds)
        raise ValueError(f"{where}: {key} must be {names}, got {value!r}")
    return float(value) if kinds[0] is float and not isinstance(value, list) else value


def _table(where: str, table) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table of keys, got {type(table).__name__}")
    return {k: _check_value(where, k, v) for k, v in table.items() if k != "name"}


def _slug(value) -> str:
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9.\-]+", "-", text).strip("-") or "x"


def load_batch(source, *, base: Path | None = None) -> list[SequenceSpec]:
    """The sequences of a batch: ``source`` is a TOML file (str or Path) or its parsed dict; ``base`` the folder
    that relative sweep files are read from (default: the TOML file's). ValueError naming the section and key."""
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if not path.is_file():
            raise FileNotFoundError(f"no batch file at {str(path)!r}")
        from .sweeps import tomllib  # tomli on Python 3.10

        try:
            doc = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"{str(path)!r} is not valid UTF-8 TOML: {exc}") from None
        base = path.parent if base is None else base
    elif isinstance(source, dict):
        doc = source
    else:
        raise ValueError(f"source must be a batch TOML file or a dict, got {type(source).__name__}")
    unknown = [k for k in doc if k not in _SECTIONS]
    if unknown:
        raise ValueError(f"batch: unknown section {unknown[0]!r}; sections: defaults, grid, walk (and name)")
    defaults = _table("defaults", doc.get("defaults", {}))
    grid_doc = doc.get("grid", {})
    if not isinstance(grid_doc, dict):
        raise ValueError(f"grid must be a table of lists, got {type(grid_doc).__name__}")
    grid = {}
    for key, values in grid_doc.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"grid: {key} must be a non-empty list of values, got {values!r}")
        grid[key] = [_check_value(f"grid.{key}[{i}]", key, v) for i, v in enumerate(values)]
    walks = doc.get("walk", [{}])
    if not isinstance(walks, list) or not walks:
        raise ValueError("walk must be a list of tables ([[walk]] sections)")
    specs, seen = [], {}
    for i, w in enumerate(walks):
        table = _table(f"walk[{i}]", w)
        both = sorted(set(table) & set(grid))
        if both:
            raise ValueError(f"walk[{i}]: {both[0]} is also a grid key; give it in one place")
        name = w.get("name") if isinstance(w, dict) else None
        if name is not None and (not isinstance(name, str) or not _NAME.fullmatch(name)):
            raise ValueError(f"walk[{i}]: name must be a folder name of letters, digits, '.', '_' and '-' "
                             f"(starting with a letter or digit, up to 121 characters), got {name!r}")
        for combo in itertools.product(*grid.values()):
            values = dict(zip(grid, combo))
            parts = ([name] if name else []) + [f"{k}-{_slug(v)}" for k, v in values.items()]
            label = "_".join(parts) or (f"walk-{i}" if len(walks) > 1 else "sequence")
            if label in seen:
                raise ValueError(f"walk[{i}] and walk[{seen[label]}] make the same sequence folder {label!r}; "
                                 "give them different names")
            seen[label] = i
            params = {k: v for k, (_, v) in KEYS.items()}
            params.update(defaults, **table, **values)
            if params["sweep"] is not None and base is not None and params["sweep"] not in BUILTIN_SWEEPS \
                    and not Path(params["sweep"]).is_absolute():
                params["sweep"] = str(Path(base) / params["sweep"])
            specs.append(SequenceSpec(label, params))
    return specs


def _size(name: str, size) -> tuple[int, int]:
    try:
        w, h = (size.lower().split("x") if isinstance(size, str) else size)
        w, h = int(w), int(h)
        if not (1 <= w <= 16384 and 1 <= h <= 16384):
            raise ValueError
    except (ValueError, TypeError):
        raise ValueError(f"sequence {name!r}: size must be 'WxH' or [W, H] pixels, each in [1, 16384], "
                         f"got {size!r}") from None
    return w, h


def _motion(spec: SequenceSpec, min_frames: int):
    """The walk of ``spec`` (``walker.walk``), with at least ``min_frames`` frames (more steps, as the CLI)."""
    import numpy as np

    import walker

    p = spec.params
    try:
        model = walker.HumanModel(height=p["height_m"])
        path = None
        if p["waypoints"] is not None:
            path = walker.Path(np.asarray(p["waypoints"], dtype=np.float64), p["speeds"])
        elif p["speeds"] is not None:
            raise ValueError("speeds needs waypoints (use speed for a straight walk)")
        if p["fps"] is not None and p["samples_per_step"] is not None:
            raise ValueError("give fps or samples_per_step, not both")
        sampling = {"samples_per_step": p["samples_per_step"]} if p["samples_per_step"] is not None else \
            {"fps": p["fps"] if p["fps"] is not None else _DEFAULT_FPS}
        steps = p["steps"]
        while True:
            motion = walker.walk(model, p["speed"], steps, path=path, start=p["start"], stop=p["stop"], **sampling)
            if motion.n_frames >= min_frames:
                return motion
            steps = max(steps + 1, math.ceil(steps * min_frames / motion.n_frames))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"sequence {spec.name!r}: {exc}") from None


@dataclasses.dataclass
class _Planned:
    spec: SequenceSpec
    motion: object
    view: object
    size: tuple[int, int]
    kwargs: dict  # render_sequence's frame-file keywords
    options: dict  # scene.describe options (the render's and the ground truth's)


def _plan(spec: SequenceSpec) -> _Planned:
    from .cameras import VIEWS
    from .sweeps import load_sweep

    p = spec.params
    size = _size(spec.name, p["size"])
    if p["sweep"] is not None:
        try:
            view = load_sweep(p["sweep"])
        except (ValueError, FileNotFoundError) as exc:
            raise type(exc)(f"sequence {spec.name!r}: sweep: {exc}") from None
        min_frames = view.fixed_frames + 1
    else:
        if p["view"] not in VIEWS:
            raise ValueError(f"sequence {spec.name!r}: view must be one of {', '.join(VIEWS)}, got {p['view']!r}")
        view, min_frames = p["view"], 1
    from .exr import check_compression

    try:
        check_compression(p["compression"])
    except ValueError as exc:
        raise ValueError(f"sequence {spec.name!r}: {exc}") from None
    kwargs = {k: p[k] for k in ("depth", "segment_ids", "cryptomatte", "half", "compression", "preview", "floor",
                                "png")}
    return _Planned(spec, _motion(spec, min_frames), view, size, kwargs, {"track": False} if p["fixed"] else {})


def plan_batch(specs) -> list[tuple[str, int, tuple[int, int]]]:
    """(name, frames, (width, height) pixels) of every sequence, after making every walk and checking every
    key (the errors ``batch`` would raise before rendering)."""
    return [(p.spec.name, _n_frames(p), p.size) for p in [_plan(s) for s in specs]]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _file_entry(path: Path, root: Path, previous: dict) -> dict:
    """``{"file", "bytes", "sha256"}`` of ``path``; the checksum from ``previous`` if size and mtime agree."""
    st = path.stat()
    rel = path.relative_to(root).as_posix()
    old = previous.get(rel)
    digest = old["sha256"] if old and old.get("bytes") == st.st_size and old.get("mtime_ns") == st.st_mtime_ns \
        else _sha256(path)
    return {"file": rel, "bytes": st.st_size, "mtime_ns": st.st_mtime_ns, "sha256": digest}


def _versions(dask: bool) -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("walker", "mitsuba", "drjit", "numpy", "OpenEXR", *(["distributed"] if dask else [])):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


class _SharedBar:
    """One progress bar over every sequence's frames, safe across threads; raises KeyboardInterrupt in a
    sequence's thread once the batch is stopping (so its job records what it finished and ends)."""

    def __init__(self, bar, stop: threading.Event):
        self._bar, self._stop, self._lock = bar, stop, threading.Lock()

    def update(self, n: int = 1) -> None:
        if self._stop.is_set():
            raise KeyboardInterrupt("batch stopping")
        if self._bar is not None:
            with self._lock:
                self._bar.update(n)


def batch(spec, out_dir, *, executor=None, write_on: str = "workers", workers: int | None = None,
          overwrite: bool = False, progress: bool = True, side_by_side: int | None = None) -> dict:
    """Render a batch (``load_batch``'s ``spec``: a TOML file, a dict or a list of ``SequenceSpec``) into
    ``out_dir``; return the manifest written to ``out_dir/walker_batch.json``.

    executor, write_on : as ``render_sequence`` (a ``dask.distributed.Client`` or any ``concurrent.futures``
        executor); default: one local spawn pool of ``workers`` processes (default: one per core) kept warm across
        every sequence, or in this process with ``workers=1``.
    overwrite : as ``render_sequence``, for every sequence (another job's files in a sequence folder).
    progress : one tqdm bar over every frame of the batch.
    side_by_side : sequences rendered at once (default 2; on Dask, one more per 8 worker threads, at most 8), so
        one sequence's last frames and previews overlap the next one's first frames.

    Raises ValueError (naming the sequence and key) before anything renders; after a failure or Ctrl-C what is
    complete stays and the same call resumes.
    """
    from ._spawn import capped_workers, terminating_signals
    from .executors import where_to_render
    from .job import _lock, _unlock
    from .outputs import check_out_dir

    specs = list(spec) if isinstance(spec, (list, tuple)) else load_batch(spec)
    if not specs or not all(isinstance(s, SequenceSpec) for s in specs):
        raise ValueError("spec must be a batch TOML file, its dict, or a non-empty list of SequenceSpec")
    out = check_out_dir(out_dir)
    planned = [_plan(s) for s in specs]  # every walk and parameter checked before anything renders
    workers, remote = where_to_render(workers, executor, write_on)
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        manifest_path = out / BATCH_MANIFEST
        previous = _previous(manifest_path)
        record = {"format": FORMAT, "status": "rendering", "created": previous.get("created") or _now(),
                  "software": _versions(remote is not None and remote.dask), "sequences": []}
        entries = {p.spec.name: {"name": p.spec.name, "folder": p.spec.name, "params": p.spec.params,
                                 "frames_total": _n_frames(p), "status": "pending"} for p in planned}
        old_files = {f["file"]: f for s in previous.get("sequences", []) for f in s.get("frames", [])}
        t0 = time.perf_counter()
        with contextlib.ExitStack() as stack:
            if executor is None and workers != 1:  # one pool for the whole batch: started once, kept warm
                widest = max(planned, key=lambda p: p.size[0] * p.size[1])
                n = capped_workers(workers or os.cpu_count() or 1, *widest.size, True)
                if n > 1:
                    stack.enter_context(terminating_signals())
                    executor = stack.enter_context(_pool_of(n))
                    write_on = "workers"
            if executor is None or (remote is not None and remote.in_process):  # Mitsuba here: one at a time
                k = 1
            else:
                slots = remote.slots if remote is not None else 2
                k = side_by_side or (min(8, 2 + slots // 8) if remote is not None and remote.dask else 2)
            stop = threading.Event()
            bar = None
            if progress:
                from tqdm import tqdm

                total = sum(e["frames_total"] for e in entries.values())
                bar = stack.enter_context(tqdm(total=total, unit="frame", desc=f"batch {out}", leave=True))
            shared = _SharedBar(bar, stop)
            try:
                _run_all(planned, out, executor, write_on, overwrite, shared, stop, k, entries, old_files,
                         lambda status: _write(manifest_path, record, entries, status))
            except BaseException as exc:  # for the caller's "N of M frames kept in out/" (cli.main)
                with contextlib.suppress(AttributeError, OSError):
                    exc.frames_kept, exc.frames_total, exc.out_dir = _frames_on_disk(out, planned), \
                        sum(e["frames_total"] for e in entries.values()), out
                raise
        record["wall_s"] = time.perf_counter() - t0
        return _write(manifest_path, record, entries, "complete")
    finally:
        _unlock(lock)


def _frames_on_disk(out: Path, planned) -> int:
    """EXR frames in the sequence folders (each complete: written atomically)."""
    from .outputs import FRAME_FILE

    names = [p.spec.name for p in planned if (out / p.spec.name).is_dir()]
    return sum(sum(1 for n in os.listdir(out / name) if FRAME_FILE.fullmatch(n) and n.endswith(".exr"))
               for name in names)


def _n_frames(p: _Planned) -> int:
    from .sweeps import Sweep

    return p.view.n_frames(p.motion.n_frames) if isinstance(p.view, Sweep) else p.motion.n_frames


@contextlib.contextmanager
def _pool_of(n: int):
    """The batch's one spawn pool of ``n`` render workers (``render.spawn_pool``), shut down afterwards."""
    from .render import spawn_pool

    pool = spawn_pool(n)[0]
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_all(planned, out, executor, write_on, overwrite, bar, stop, side_by_side, entries, old_files, save):
    """Render every planned sequence, ``side_by_side`` at once in threads; record each in ``entries`` and save
    the manifest after each. The first error stops the others (their jobs record what they finished)."""
    from .render import render_sequence

    def one(p: _Planned) -> None:
        entry = entries[p.spec.name]
        folder = out / p.spec.name
        timings: dict = {}
        entry["status"] = "rendering"
        try:
            files = render_sequence(p.motion, folder, p.view, *p.size, executor=executor, write_on=write_on,
                                    workers=1 if executor is None else None, overwrite=overwrite, progress=bar,
                                    timings=timings, **p.kwargs, **p.options)
        except BaseException as exc:
            entry["status"] = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
            entry["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            raise
        kept_frames = len({f.stem for f in files.kept if f.name.startswith("frame_")})  # EXR + PNG: one frame
        if kept_frames:
            bar.update(kept_frames)
        entry.pop("error", None)
        entry["frames"] = [_file_entry(f, out, old_files) for f in files if f.name.startswith("frame_")]
        entry["previews"] = [f.relative_to(out).as_posix() for f in files if not f.name.startswith("frame_")]
        entry["timings_s"] = {k: v for k, v in timings.items() if isinstance(v, (int, float))}
        if p.spec.params["ground_truth"]:
            gt = _write_ground_truth(p, folder)
            entry["ground_truth"] = _file_entry(gt, out, {})
        entry["status"] = "complete"

    queue = iter(planned)
    with ThreadPoolExecutor(max_workers=side_by_side, thread_name_prefix="walker-batch") as threads:
        active = {threads.submit(one, p) for p in itertools.islice(queue, side_by_side)}
        try:
            while active:
                done, active = wait(active, return_when=FIRST_COMPLETED)
                for fut in done:
                    fut.result()
                save("rendering")
                active |= {threads.submit(one, p) for p in itertools.islice(queue, len(done))}
        except BaseException as exc:
            stop.set()  # the other sequences stop at their next frame
            wait(active)
            save("interrupted" if isinstance(exc, KeyboardInterrupt) else "failed")
            raise


def _write_ground_truth(p: _Planned, folder: Path) -> Path:
    """``ground_truth.json`` of a rendered sequence (``mitsuba_scenes.ground_truth``), replaced each run."""
    from . import ground_truth
    from .frame_jobs import frame_scene
    from .outputs import frame_filename, resolve_frames

    idx, per_frame = resolve_frames(p.motion, p.view, None)
    scenes = [frame_scene(p.motion, f, v, *p.size, p.spec.params["floor"], p.options) for f, v in zip(idx, per_frame)]
    doc = ground_truth.sequence_ground_truth(p.motion, scenes, [frame_filename(f, p.motion.n_frames) for f in idx])
    path = folder / ground_truth.GROUND_TRUTH_NAME
    ground_truth.write_ground_truth(path, doc, overwrite=True)
    return path


def _previous(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) and doc.get("format") == FORMAT else {}


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def _write(path: Path, record: dict, entries: dict, status: str) -> dict:
    doc = {**record, "status": status, "updated": _now(), "sequences": list(entries.values())}
    doc["frames_total"] = sum(e.get("frames_total") or 0 for e in entries.values())
    doc["frames_done"] = sum(len(e.get("frames", [])) for e in entries.values() if e["status"] == "complete")
    text = json.dumps(doc, indent=1) + "\n"
    write_atomic(path, lambda f: f.write(text.encode("utf-8")), overwrite=True)
    return doc
