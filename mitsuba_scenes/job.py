"""A render as a job: what it renders (its identity), its manifest and lock in the output folder, and which of
its frames are on disk already.

A job folder holds the files of one job: its frames, its previews and ``walker_job.json``, the manifest. The
manifest records the job's identity (a hash of the walk, the view, the size, the frames and every option that
changes the files), which files are the job's and whether it finished; it is written (atomically) when the job
starts, when it ends and when it is interrupted, never per frame: which frames are done is read from the folder
(a frame is done when its files are complete, ``outputs.is_complete``), so a job of 100,000 frames keeps a
manifest of a few KB.

- The same job again resumes: complete frames are kept, the others (missing or damaged) rendered.
- Another job is refused while the old job's files are in the folder, with one line naming the difference;
  with ``overwrite`` the old job's files (those its manifest lists) are removed first, so two sequences never
  mix, not even after an interruption. Files no manifest lists are never removed: existing files at this
  job's names are replaced only with ``overwrite``, and other frame files (of no job, e.g. written by an earlier
  version) make the job refuse, since the folder would then hold two sequences.
- ``walker_job.lock`` (held with ``flock``; the pid and host of its owner inside) makes a second render into the
  folder fail at once; the kernel frees the lock of a process that ended in any way, so it is taken over.
- Leftover temporaries of the job's files (``.<name>.<8 hex>.tmp`` of a killed run) are removed; an
  interrupted or failed job keeps its finished frames and removes only its temporaries.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import socket
import stat
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from walker.files import check_target, write_atomic

from .outputs import FRAME_FILE, PREVIEW_NAMES, TEMPORARY, is_complete

__all__ = ["MANIFEST_NAME", "LOCK_NAME", "Job", "JobFiles", "FolderLockedError", "identity"]

MANIFEST_NAME = "walker_job.json"
LOCK_NAME = "walker_job.lock"
_FORMAT = "walker render job 1"


class FolderLockedError(FileExistsError):
    """Another render holds the output folder's lock."""


class JobFiles(list):
    """The job's files, a list of Paths (per frame its EXR and/or PNG, then the previews). ``kept``: those of
    them that an earlier run wrote (kept, not written again); ``manifest``: the job's manifest."""

    def __init__(self, files, kept=(), manifest: Path | None = None):
        super().__init__(files)
        self.kept = list(kept)
        self.manifest = manifest


def _digest(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _canon(obj):
    """``obj`` as JSON data (dataclasses, arrays, mappings and sequences unfolded), for hashing."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"type": type(obj).__name__, **{f.name: _canon(getattr(obj, f.name)) for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray):
        return _canon(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Mapping):
        return {str(k): _canon(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_canon(v) for v in obj]
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


def _walk_text(motion) -> str:
    """``116 frames (sha256 <16 hex>)``: the motion's poses (times, centres, rotations, semi-axes), segment
    names and frame rate, hashed."""
    h = hashlib.sha256()
    for name in ("times", "centers", "rotations", "semi_axes"):
        a = np.ascontiguousarray(getattr(motion, name), dtype=np.float64)
        h.update(f"{name} {a.shape}".encode())
        h.update(a.tobytes())
    h.update(repr((tuple(motion.segments), (getattr(motion, "meta", None) or {}).get("fps"))).encode())
    return f"{motion.n_frames} frames (sha256 {h.hexdigest()[:16]})"


def _view_text(view) -> str:
    if isinstance(view, (str, int, np.integer)):
        return str(view)
    kind = type(view).__name__.lower()
    name = getattr(view, "name", None)
    return f"{kind}{'' if name is None else ' ' + repr(name)} (sha256 {_digest(_canon(view))})"


def _frames_text(idx: list[int]) -> str:
    """The frame list, short: ``0, 3, 1``, ``0:116`` or ``0:116:4``, else its count and hash."""
    if len(idx) <= 8:
        return ", ".join(map(str, idx))
    step = idx[1] - idx[0]
    if step > 0 and all(b - a == step for a, b in zip(idx, idx[1:])):
        return f"{idx[0]}:{idx[-1] + 1}" + ("" if step == 1 else f":{step}")
    return f"{len(idx)} frames (sha256 {_digest(idx)})"


def identity(motion, view, width: int, height: int, idx: list[int], *, floor: bool, exr: bool, png: bool,
             options: Mapping, exr_options: Mapping) -> dict:
    """The job's identity: one short JSON value per thing that changes its files (compared entry by entry, so
    a refusal names what differs): walk, view, size, frames, file kinds, floor, the ``scene.describe``
    options, the EXR options (``exr_options``: depth, segment_ids, cryptomatte, half, layout, compression,
    far_depth, owner) and the walker and Mitsuba versions."""
    from importlib import metadata

    import walker

    try:
        mitsuba = metadata.version("mitsuba")
    except metadata.PackageNotFoundError:
        mitsuba = "not installed"
    text = json.dumps(_canon(dict(options)), sort_keys=True)
    kinds = " + ".join(k for k, on in (("EXR", exr), ("PNG", png)) if on)
    entries = {"walk": _walk_text(motion), "view": _view_text(view), "size": f"{width}x{height}",
               "frames": _frames_text(list(idx)), "frame files": kinds, "floor": bool(floor),
               "scene options": text if len(text) <= 60 else f"(sha256 {_digest(text)})",
               **{k: _canon(v) for k, v in exr_options.items()},
               "walker": str(getattr(walker, "__version__", "unknown")), "mitsuba": mitsuba}
    return json.loads(json.dumps(entries))  # as read back from a manifest


def _difference(out: Path, there: dict, here: dict) -> str:
    keys = [k for k, v in here.items() if there.get(k) != v] or [k for k in there if k not in here]
    first = f"{keys[0]} {there.get(keys[0], '(unset)')} there, {here.get(keys[0], '(unset)')} here" if keys else "?"
    more = f"; also {', '.join(keys[1:])}" if len(keys) > 1 else ""
    return (f"folder {str(out)!r} holds files of another job ({first}{more}); use another out_dir or "
            "overwrite=True (CLI: another --out, or --overwrite) to replace that job")


# --- the folder lock ----------------------------------------------------------------------------------------------
def _lock_holder(path: Path) -> tuple[str, dict | None]:
    try:
        text = path.read_text(encoding="utf-8")
        holder = json.loads(text)
        return text, holder if isinstance(holder, dict) and isinstance(holder.get("pid"), int) else None
    except (OSError, ValueError):
        return "", None


def _lock(out: Path) -> tuple[Path, int]:
    """Hold ``out / LOCK_NAME`` locked (``flock``, exclusive): (its path, the open descriptor). The kernel drops
    the lock when its process ends, however it ends, so a killed render's lock is free again, also in a
    container where pids repeat; the file's pid and host only name the owner in the message.
    FolderLockedError if a live process holds it; ValueError if the name is not a regular file."""
    import fcntl

    path = out / LOCK_NAME
    for _ in range(10):
        if os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
            raise ValueError(f"{str(path)!r} exists and is not a regular file (a FIFO, device or link): remove it")
        fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            holder = _lock_holder(path)[1]
            who = "an unknown process" if holder is None else f"pid {holder['pid']} on {holder.get('host')}"
            raise FolderLockedError(f"folder {str(out)!r} is being rendered by another walker render ({who}; "
                                    f"lock file {LOCK_NAME}); wait for it, or use another out_dir (CLI: --out)") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino  # not a file its last owner unlinked meanwhile
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            continue
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname()}).encode("utf-8"))
        return path, fd
    raise FolderLockedError(f"folder {str(out)!r}: could not lock {LOCK_NAME} (it keeps being replaced)")


def _unlock(lock: tuple[Path, int]) -> None:
    """Remove the lock file, then release the lock (a waiting render finds the name free or relocks it)."""
    path, fd = lock
    try:
        path.unlink(missing_ok=True)
    finally:
        os.close(fd)


# --- the manifest -----------------------------------------------------------------------------------------------
def _runs(idx: list[int]) -> list[list[int]]:
    """``idx`` as runs ``[start, count, step]`` of equally spaced indices."""
    runs: list[list[int]] = []
    for f in idx:
        if runs and runs[-1][1] == 1 and f != runs[-1][0]:
            runs[-1][1:] = [2, f - runs[-1][0]]
        elif runs and runs[-1][1] > 1 and f == runs[-1][0] + runs[-1][1] * runs[-1][2]:
            runs[-1][1] += 1
        else:
            runs.append([f, 1, 1])
    return runs


def _read_manifest(path: Path, overwrite: bool) -> dict | None:
    """The manifest at ``path``; None if there is none, or it is unreadable and ``overwrite`` (it is then
    replaced); FileExistsError if it is unreadable otherwise."""
    try:
        if os.path.lexists(path) and not stat.S_ISREG(os.lstat(path).st_mode):
            raise ValueError("it is not a regular file")  # a FIFO would block the read
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != _FORMAT:
            raise ValueError(f"format {data.get('format')!r}, not {_FORMAT!r}")
        for key, kind in (("identity", dict), ("frames", list), ("digits", int), ("suffixes", list),
                          ("previews", list)):
            if not isinstance(data.get(key), kind):
                raise ValueError(f"no valid {key!r}")
        runs, counts = data["frames"], [r[1] if isinstance(r, list) and len(r) == 3 else -1 for r in data["frames"]]
        if not (all(type(v) is int for r in runs for v in r) and min(counts, default=1) >= 1  # noqa: E721
                and sum(counts) <= 10**7 and 4 <= data["digits"] <= 20
                and set(data["suffixes"]) <= {".exr", ".png"} and set(data["previews"]) <= set(PREVIEW_NAMES.values())):
            raise ValueError("its frames, digits, suffixes or previews are not those of a walker job")
        return data
    except FileNotFoundError:
        return None
    except (OSError, ValueError, AttributeError, TypeError) as exc:
        if overwrite:
            return None
        raise FileExistsError(f"{str(path)!r} is no job manifest this walker reads ({exc}); pass overwrite=True "
                              "(CLI: --overwrite) to replace it, or use another out_dir") from None


def _listed(manifest: dict) -> list[str]:
    """The names of the files a manifest lists: its frames (by its digits and suffixes) and its previews."""
    d = manifest["digits"]
    names = [f"frame_{start + k * step:0{d}d}{s}" for start, count, step in manifest["frames"] for k in range(count)
             for s in manifest["suffixes"]]
    return names + [str(p) for p in manifest["previews"]]


def _remove(out: Path, names) -> None:
    """Remove the regular files ``names`` in ``out`` (never a folder, link or special file)."""
    for n in names:
        p = out / n
        try:
            if os.lstat(p).st_mode & 0o170000 == 0o100000:
                p.unlink()
        except FileNotFoundError:
            pass


class Job:
    """One ``render_sequence`` call's job in the folder ``out``, a context manager.

    Entering locks the folder, refuses what must not be touched (another job's files without ``overwrite``,
    files at the job's names that no manifest gives it, frame files of no job), removes what the job
    replaces (another job's files with ``overwrite``, damaged frames of its own, leftover temporaries) and
    writes the manifest. Then ``pending`` holds the positions (in ``frame_files``) of the frames to render,
    ``kept`` those complete already, and ``previews_needed`` says whether the previews are (re)written.
    Leaving writes the final manifest and removes the lock; after an error or Ctrl-C the finished frames stay,
    and the exception gets ``frames_kept``, ``frames_total`` and ``out_dir`` (and a note saying so).
    """

    def __init__(self, out: Path, ident: dict, idx: list[int], digits: int, frame_files: list[tuple[Path, ...]],
                 previews: Mapping[str, Path], *, overwrite: bool, preview_settings: dict | None):
        self.out, self.identity, self.overwrite = Path(out), ident, overwrite
        self.frame_files, self.previews = list(frame_files), dict(previews)
        self._record = {"format": _FORMAT, "identity": ident, "frames": _runs(list(idx)), "digits": digits,
                        "suffixes": [p.suffix for p in self.frame_files[0]], "preview_settings": preview_settings}
        self.kept: list[int] = []
        self.pending: list[int] = []
        self.previews_needed = False
        self.kept_previews: list[Path] = []
        self._owned_previews: list[str] = []
        self._whose: set[str] = set()
        self._lock_path: tuple[Path, int] | None = None
        self._writes = False

    @property
    def manifest(self) -> Path:
        return self.out / MANIFEST_NAME

    def __enter__(self) -> Job:
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock_path = _lock(self.out)
        try:
            self._plan()
        except BaseException:
            self._release()
            raise
        return self

    def _plan(self) -> None:
        with os.scandir(self.out) as entries:  # one pass over the folder (with each entry's type, for free)
            kinds = {e.name: e.is_file(follow_symlinks=False) for e in entries}
        names = set(kinds)
        old = _read_manifest(self.manifest, self.overwrite) if MANIFEST_NAME in names else None
        same = old is not None and old["identity"] == self.identity
        listed = _listed(old) if old is not None else []
        remove = [] if same else [n for n in listed if n in names]
        if remove and not self.overwrite:
            raise FileExistsError(_difference(self.out, old["identity"], self.identity))
        foreign = self._check_targets(names, {n for n, regular in kinds.items() if not regular},
                                      set(listed) if same else set(), set(remove))
        self._whose = {p.name for files in self.frame_files for p in files} | {p.name for p in self.previews.values()}
        self._whose |= set(listed) | {MANIFEST_NAME}
        self._remove_temporaries(names)
        damaged = []
        for k, files in enumerate(self.frame_files):
            present = [p.name for p in files if p.name in names]
            if same and len(present) == len(files) and all(is_complete(p) for p in files):
                self.kept.append(k)
            else:
                self.pending.append(k)
                damaged += present if same else []
        _remove(self.out, remove + foreign + damaged)
        self._plan_previews(old if same else None, names - set(remove) - set(foreign))
        if self.pending or self.previews_needed:
            self._write("rendering", len(self.kept))

    def _check_targets(self, names: set, irregular: set, owned: set, removed: set) -> list[str]:
        """The existing files at the job's names that are not its own (only with ``overwrite``); raise for
        unusable targets (``irregular``: the names in the folder that are no regular files), those files
        without ``overwrite``, and frame files of no job."""
        mine = [p for files in self.frame_files for p in files] + list(self.previews.values())
        check_target(mine[0], overwrite=True)  # the folder is writable
        for p in [*mine, self.manifest]:
            if p.name in irregular:
                check_target(p, overwrite=True)  # raises: only regular files are replaced
        theirs = owned | removed
        foreign = [p.name for p in mine if p.name in names and p.name not in theirs]
        if foreign and not self.overwrite:
            more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
            raise FileExistsError(f"{str(self.out / foreign[0])!r}{more} already exist(s); pass overwrite=True "
                                  "(CLI: --overwrite) to replace")
        known = {p.name for p in mine} | removed
        extra = sorted(n for n in names if n not in known and FRAME_FILE.fullmatch(n))
        if extra:
            more = f" and {len(extra) - 1} more" if len(extra) > 1 else ""
            raise FileExistsError(f"folder {str(self.out)!r} holds frame files of no job there ({extra[0]}{more}) "
                                  "that this render would not replace, so it would mix two sequences; remove them "
                                  "or use another out_dir")
        return foreign

    def _remove_temporaries(self, names) -> None:
        """Remove the ``walker.files`` temporaries of the job's files (left by a killed run: the lock says no
        other render writes here)."""
        _remove(self.out, [n for n in names if (m := TEMPORARY.fullmatch(n)) and m["name"] in self._whose])

    def _plan_previews(self, previous: dict | None, names: set) -> None:
        """The previews are written unless the same job finished with the same preview settings and they are
        complete; previews of the job from an earlier run stay its own."""
        old = [n for n in (previous["previews"] if previous else []) if n in names]
        self._owned_previews = sorted(set(old) | {p.name for p in self.previews.values()})
        finished = (previous is not None and previous.get("status") == "complete"
                    and previous.get("preview_settings") == self._record["preview_settings"]
                    and all(p.name in names and is_complete(p) for p in self.previews.values()))
        self.previews_needed = bool(self.previews) and (bool(self.pending) or not finished)
        self.kept_previews = [] if self.previews_needed else list(self.previews.values())

    def _write(self, status: str, done: int) -> None:
        record = {**self._record, "previews": self._owned_previews, "status": status,
                  "frames_total": len(self.frame_files), "frames_done": done,
                  "updated": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        text = "{\n" + ",\n".join(f" {json.dumps(k)}: {json.dumps(v)}" for k, v in record.items()) + "\n}\n"
        write_atomic(self.manifest, lambda f: f.write(text.encode("utf-8")), overwrite=True)
        self._writes = True

    def files(self, written_previews) -> JobFiles:
        """The job's files (every frame's, then the previews written or kept) as a :class:`JobFiles`."""
        kept = [p for k in self.kept for p in self.frame_files[k]] + self.kept_previews
        frames = [p for files in self.frame_files for p in files]
        return JobFiles(frames + (list(written_previews) or self.kept_previews), kept, self.manifest)

    def __exit__(self, kind, exc, tb) -> bool:
        total = len(self.frame_files)
        try:
            if exc is None:
                if self._writes:
                    self._remove_temporaries(os.listdir(self.out))  # e.g. of a cluster worker killed mid-frame
                    self._write("complete", total)
                return False
            done = self._after_failure(isinstance(exc, KeyboardInterrupt))
        finally:
            self._release()
        try:  # for the caller's message (the command line's "interrupted: 42 of 116 frames kept ...")
            exc.frames_kept, exc.frames_total, exc.out_dir = done, total, self.out
        except AttributeError:
            pass
        if done and hasattr(exc, "add_note"):
            exc.add_note(f"{done} of {total} frames kept in {self.out}/; render again with the same arguments to "
                         "resume")
        return False

    def _after_failure(self, interrupted: bool) -> int:
        """Remove the job's temporaries; record the frames done (or remove the manifest if none is); return
        how many frames are complete."""
        try:
            names = set(os.listdir(self.out))
            self._remove_temporaries(names)
        except OSError:
            return 0
        done = sum(all(p.name in names for p in files) for files in self.frame_files)
        try:
            if done == 0 and not set(self._owned_previews) & names:
                if self._writes:
                    self.manifest.unlink(missing_ok=True)
            else:
                self._write("interrupted" if interrupted else "failed", done)
        except OSError:
            pass  # the manifest written at the start still names the job
        return done

    def _release(self) -> None:
        if self._lock_path is not None:
            _unlock(self._lock_path)
            self._lock_path = None
