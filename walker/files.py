"""Output files written whole or not at all, and only where the caller allowed it: the project's one writer.

:func:`write_atomic` writes to a temporary file in the target's folder (created with the usual permissions,
0666 less the umask), flushes it to disk, moves it into place and then flushes the folder, so a reader sees
the old file or the new one, never a part, also after a crash. Without ``overwrite`` an existing file is
never replaced, not even one that appears while the new one is written: the final move is a hard link, which
fails if the name exists (on a file system without hard links the name is checked just before an
``os.replace``, which leaves a short race). With ``overwrite`` only a regular file is replaced: never a
folder, a device, a FIFO, a socket or a symbolic link. A failed write leaves nothing behind. Each file is
flushed with ``fsync`` unless ``durable=False`` (render frames, which a resumed job checks: the flush
cost a worker 4-10 ms of waiting per 640x480 frame on the development machine).
"""

from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["check_target", "write_atomic"]


def _exists_message(path: Path) -> str:
    return f"{str(path)!r} already exists; pass overwrite=True (CLI: --overwrite) to replace it"


def check_target(path, overwrite: bool = False) -> Path:
    """``path`` as a Path, if a file can be written there; raise otherwise.

    Raises
    ------
    FileNotFoundError
        The folder of ``path`` does not exist.
    NotADirectoryError
        The folder of ``path`` is not a folder.
    PermissionError
        The folder is not writable.
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    IsADirectoryError
        ``path`` is a folder.
    ValueError
        ``path`` exists but is not a regular file (a device, FIFO, socket or symbolic link).
    """
    if not isinstance(overwrite, (bool, np.bool_)):  # "False" is truthy: never let it replace a file
        raise ValueError(f"overwrite must be True or False, got {overwrite!r}")
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path must be a file name (str or os.PathLike), got {type(path).__name__}")
    path = Path(path)
    if not str(path).strip() or path.name in ("", ".", ".."):
        raise ValueError(f"path must name a file, got {str(path)!r}")
    if "\0" in str(path):
        raise ValueError(f"path must not contain a NUL character, got {str(path)!r}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.exists():
        raise FileNotFoundError(f"folder {str(folder)!r} of {str(path)!r} does not exist")
    if not folder.is_dir():
        raise NotADirectoryError(f"{str(folder)!r} (the folder of {str(path)!r}) is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise PermissionError(f"output folder {str(folder)!r} is not writable")
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(f"{str(path)!r} is a folder; cannot write a file there")
    if not stat.S_ISREG(mode):
        raise ValueError(f"{str(path)!r} exists and is not a regular file (a device, FIFO, socket or link): "
                         "only regular files are replaced")
    if not overwrite:
        raise FileExistsError(_exists_message(path))
    return path


def write_atomic(path, write: Callable, *, overwrite: bool = False, to_path: bool = False,
                 durable: bool = True) -> Path:
    """Call ``write`` on a temporary file next to ``path``, then move the finished file to ``path``.

    Parameters
    ----------
    path : the file to write (str or Path).
    write : called with the temporary file open for binary writing (a binary file object), or with its name.
    overwrite : replace an existing regular file.
    to_path : pass ``write`` the temporary file's name (str) instead of an open file, for writers that open
        files themselves (OpenEXR); the file exists, empty, when ``write`` is called.
    durable : flush the file and its folder to disk (``fsync``) so that it survives a power loss or a crash of
        the system; False leaves that to the operating system (the file is still complete or absent for every
        process, also after this one is killed), for files whose reader checks them after a crash (render frames:
        a resumed job renders a frame again that its completeness check finds short).

    Returns
    -------
    The Path written. Raises what :func:`check_target` raises, and whatever ``write`` raises (after removing
    the temporary file).
    """
    path = check_target(path, overwrite)
    tmp, fd = _temporary(path)
    try:
        if to_path:
            os.close(fd)
            write(str(tmp))
            if durable:
                fd = os.open(tmp, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
        else:
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                if durable:
                    os.fsync(f.fileno())
        _publish(tmp, path, overwrite)
    finally:
        tmp.unlink(missing_ok=True)
    if durable:
        _fsync_folder(path.parent if str(path.parent) else Path("."))
    return path


def _temporary(path: Path) -> tuple[Path, int]:
    """A new hidden file ``.<name>.<8 hex>.tmp`` next to ``path`` (as long a suffix as mkstemp's), open."""
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            return tmp, os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name next to {str(path)!r}")


def _fsync_folder(folder: Path) -> None:
    """Flush a folder's entries (the rename) to disk; skipped where the file system cannot."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _publish(tmp: Path, path: Path, overwrite: bool) -> None:
    """Move the finished ``tmp`` to ``path`` atomically; without ``overwrite`` never clobber a file."""
    if overwrite:
        check_target(path, overwrite=True)  # still a regular file (or gone) just before the move
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)  # atomic and fails if path exists, unlike os.replace
    except FileExistsError:
        raise FileExistsError(_exists_message(path)) from None
    except OSError:  # a file system without hard links
        if os.path.lexists(path):
            raise FileExistsError(_exists_message(path)) from None
        os.replace(tmp, path)
