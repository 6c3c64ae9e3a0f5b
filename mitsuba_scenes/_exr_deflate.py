"""The zlib level of the ZIP / ZIPS EXR frames ``exr.write_exr`` writes (the OpenEXR Python binding has no
option for it): the level, its environment override, and the OpenEXR library's process-wide default set
around each write through the library's C API."""

from __future__ import annotations

import ctypes
import os
import threading
import warnings
from contextlib import contextmanager

__all__ = ["ZIP_LEVEL", "ZIP_LEVEL_ENV", "zip_level", "zip_level_supported", "DeflateDefault", "DEFLATE"]

#: zlib (deflate) level of the "zip" and "zips" frames ``write_exr`` writes: 1, the fastest. Deflate is lossless at
#: every level (the pixels read back bit for bit; any zlib-based EXR reader opens the file, RFC 1950/1951), so
#: the level trades only CPU time against size: on RGBA float32 640x480 frames of the default walk, level 1
#: compresses in ~25 % less CPU than OpenEXR's default 4 for a 0.8 % larger file (2.32 vs 2.30 MB; half floats:
#: 0.19 vs 0.16 MB), bench/render.py. The OpenEXR Python binding has no option for it (a header key such as
#: "zipCompressionLevel" is only stored as an attribute); see :func:`zip_level`.
ZIP_LEVEL = 1

#: Environment variable overriding ``ZIP_LEVEL`` for a process and the processes it starts (spawn workers
#: inherit it): an integer 1..9, or -1 for the OpenEXR library's default (4 in OpenEXR 3.x).
ZIP_LEVEL_ENV = "WALKER_EXR_ZIP_LEVEL"


def zip_level() -> int:
    """The zlib level of ZIP/ZIPS writes in this process: ``$WALKER_EXR_ZIP_LEVEL`` (``ZIP_LEVEL_ENV``) if it is
    an integer in 1..9 or -1 (the library's default), else ``ZIP_LEVEL``; a malformed value is named in a warning
    and ignored. Level 0 ("stored" deflate blocks) is refused: as large as ``compression="none"`` (4.9 MB a
    640x480 RGBA float32 frame) and slower to write than it."""
    raw = os.environ.get(ZIP_LEVEL_ENV)
    if raw is None or not raw.strip():
        return ZIP_LEVEL
    try:
        level = int(raw)
    except ValueError:
        level = None
    if level is None or not (level == -1 or 1 <= level <= 9):
        warnings.warn(f"{ZIP_LEVEL_ENV}={raw!r} is not an integer in 1..9 or -1; using {ZIP_LEVEL}", stacklevel=2)
        return ZIP_LEVEL
    return level


class DeflateDefault:
    """The process-wide default zlib level of the OpenEXR library the ``OpenEXR`` module runs on, through its C
    core's ``exr_set_default_zip_compression_level`` / ``exr_get_default_zip_compression_level`` (OpenEXRCore
    ``openexr_base.h``, OpenEXR >= 3.1; exported by the Python extension, which links the library in, or by the
    shared OpenEXRCore library it loads). Each header the C++ writer makes takes that default
    (``Imf::Header::zipCompressionLevel``, ImfHeader.cpp), and the binding's ``File.write`` makes its headers
    during the write, so the level set around a write is the level of that file.

    Process-global state: while any ``write_exr`` of this process runs, the library default is ``level``;
    the previous value is restored when the last concurrent one returns (a count under a lock, so threads
    writing at once neither serialize nor leave the default changed). Another thread writing EXR files through
    the OpenEXR module at the same moment also compresses at that level (still lossless). ``api`` is None
    (and nothing is changed: the library default applies) if the symbols cannot be found.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._api, self._resolved, self._count, self._saved = None, False, 0, -1

    def api(self):
        """(set, get) ctypes functions, or None; resolved once."""
        if not self._resolved:
            with self._lock:
                if not self._resolved:
                    self._api, self._resolved = _find_deflate_api(), True
        return self._api

    @contextmanager
    def scope(self, level: int):
        api = self.api() if level != -1 else None
        if api is None:
            yield
            return
        set_level, get_level = api
        with self._lock:
            if not self._count:
                got = ctypes.c_int(-1)
                get_level(ctypes.byref(got))
                self._saved = got.value
                set_level(level)
            self._count += 1  # a concurrent write asking another level gets the first one's: lossless either way
        try:
            yield
        finally:
            with self._lock:
                self._count -= 1
                if not self._count:
                    set_level(self._saved)


def _find_deflate_api():
    """The (set, get) default-zip-level functions of the loaded OpenEXR module's library, checked to round-trip
    a value; None if not found (an OpenEXR build without them, a module that is no shared object)."""
    try:
        import OpenEXR

        lib = ctypes.CDLL(OpenEXR.__file__)  # the module already loaded: dlopen returns its handle
        set_level, get_level = lib.exr_set_default_zip_compression_level, lib.exr_get_default_zip_compression_level
    except (ImportError, OSError, AttributeError, TypeError):
        return None
    set_level.argtypes, set_level.restype = [ctypes.c_int], None
    get_level.argtypes, get_level.restype = [ctypes.POINTER(ctypes.c_int)], None
    before, probe = ctypes.c_int(-2), ctypes.c_int(-2)
    get_level(ctypes.byref(before))
    set_level(3)
    get_level(ctypes.byref(probe))
    set_level(before.value)
    return (set_level, get_level) if probe.value == 3 and -1 <= before.value <= 9 else None


DEFLATE = DeflateDefault()


def zip_level_supported() -> bool:
    """Whether ``write_exr`` can set the zlib level here (else ZIP files get the library default, 4)."""
    return DEFLATE.api() is not None
