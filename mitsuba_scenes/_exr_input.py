"""Opening an EXR file that may be hostile, for ``exr.read_exr``: what the OpenEXR binding would raise or
allocate is checked first.

- :func:`checked_path`: FileNotFoundError for a missing path, IsADirectoryError for a folder, ValueError for a
  device, FIFO or socket (never opened, so never blocks), an empty file or one without the OpenEXR magic
  number;
- :func:`decode_exr`: the header is read alone first and a data window of more than ``MAX_READ_BYTES``
  (counting 4 bytes a channel sample) is refused before any pixel is decoded; what the binding raises for a
  truncated or corrupt file (RuntimeError "Unable to open", ValueError "file has 0 parts" when decoding
  failed, UnicodeDecodeError, TypeError ...) becomes a ValueError naming the path. (The binding also prints
  its own warnings for such files; they are not errors.)
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np

__all__ = ["checked_path", "decode_exr", "MAX_READ_BYTES", "EXR_MAGIC"]

#: Largest frame ``read_exr`` decodes, bytes, counting 4 bytes a channel sample (4 GiB: an 8192 x 8192
#: frame with colour, alpha, depth, ids and Cryptomatte takes 2.7 GB).
MAX_READ_BYTES = 1 << 32
EXR_MAGIC = b"\x76\x2f\x31\x01"


def checked_path(path) -> Path:
    """``path`` as a Path if it is a regular file that starts with the OpenEXR magic number; else
    FileNotFoundError, IsADirectoryError or ValueError naming it."""
    if not isinstance(path, (str, os.PathLike)) or "\0" in os.fspath(path) or not str(os.fspath(path)).strip():
        raise ValueError(f"path must name an EXR file, got {path!r}")
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):
        raise FileNotFoundError(f"no EXR file at {str(path)!r}") from None
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(f"{str(path)!r} is a folder, not an EXR file")
    if not stat.S_ISREG(mode):
        raise ValueError(f"{str(path)!r} is not a regular file (a device, FIFO or socket), not an EXR file")
    with open(path, "rb") as f:
        magic = f.read(4)
    if magic != EXR_MAGIC:
        raise ValueError(f"{str(path)!r} is not an EXR file "
                         f"({'it is empty' if not magic else 'it does not start with the OpenEXR magic number'})")
    return path


def decode_exr(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(channels of the first part, its header) of the EXR at ``path``, its size checked from the header
    first; what the OpenEXR binding raises for a file it cannot read (RuntimeError, ValueError "file has 0
    parts", UnicodeDecodeError, ...) becomes a ValueError naming ``path``."""
    import OpenEXR

    errors = (RuntimeError, ValueError, TypeError, KeyError, IndexError, OverflowError)
    try:
        with OpenEXR.File(str(path), header_only=True) as f:
            (x0, y0), (x1, y1) = (np.asarray(v, dtype=np.int64).tolist() for v in f.header()["dataWindow"])
            w, h = x1 - x0 + 1, y1 - y0 + 1
            samples = sum(-(-w // max(int(c.xSampling), 1)) * -(-h // max(int(c.ySampling), 1))
                          for c in f.header()["channels"])
    except errors as exc:
        raise ValueError(f"{str(path)!r} is not a readable EXR file ({type(exc).__name__}: {exc})") from exc
    if w < 1 or h < 1 or 4 * samples > MAX_READ_BYTES:
        raise ValueError(f"{str(path)!r} declares a data window of {w} x {h} pixels, {4 * samples} bytes for "
                         f"its channels; at most {MAX_READ_BYTES} are read")
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            chans = {str(name): np.array(c.pixels) for name, c in f.channels().items()}
            header = dict(f.header())
    except errors as exc:
        raise ValueError(f"{str(path)!r} is not a readable EXR file ({type(exc).__name__}: {exc})") from exc
    return chans, header
