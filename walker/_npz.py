"""Reading a ``.npz`` archive that may be hostile: every size is bounded before anything is decompressed.

:class:`NpzReader` opens the zip itself (no ``np.load``, so no pickles and no lazy surprises) and refuses,
with ValueError, anything that is not a plain archive of ``.npy`` arrays:

- a file that is empty, truncated or not a zip (``zipfile`` errors, ``EOFError``, ``struct.error`` ...);
- a central directory of more than ``MAX_MEMBERS`` (64) members or ``MAX_DIRECTORY_BYTES`` (64 KiB), read
  from the end records before ``zipfile`` parses it; a repeated member name, a member that is not
  ``<name>.npy``, an encrypted one or one compressed otherwise than stored or deflated;
- members whose declared (uncompressed) sizes add up to more than ``MAX_TOTAL_BYTES`` (1 GiB) or to more
  than ``MAX_RATIO`` (1000) times the file's size: a zip bomb is refused from its central directory, before
  one byte is inflated (deflate packs zeros about 1030:1; ``Motion.save`` stores arrays 1:1);
- a ``.npy`` header that is not format 1.0 or 2.0, longer than 10,000 bytes, of an object, structured or
  zero-size dtype, or whose shape times item size is not what the member declares;
- a member that ends before its declared size or fails its CRC. Members are inflated in chunks and never
  beyond their declared size (``zipfile`` stops there; one byte more must not come).

Arrays come back as written (dtype, byte order, C or Fortran order); what they must hold is the caller's
business (``walker.motion`` checks the Motion contract).
"""

from __future__ import annotations

import math
import os
import stat
import struct
import tokenize
import zipfile
import zlib
from contextlib import contextmanager
from typing import Callable

import numpy as np
from numpy.lib import format as npy_format

__all__ = ["NpzReader", "MAX_TOTAL_BYTES", "MAX_RATIO", "MAX_MEMBERS"]

#: Largest total of the members' declared sizes, bytes (1 GiB). A saved 16-segment motion takes about
#: 1.9 kB a frame, so this allows some 500,000 frames (5.5 hours at 25 fps).
MAX_TOTAL_BYTES = 1 << 30
#: Largest ratio of the members' declared total to the file's size.
MAX_RATIO = 1000
#: Largest number of members.
MAX_MEMBERS = 64
#: Largest central directory, bytes (a motion's 22 members take about 2.5 kB).
MAX_DIRECTORY_BYTES = 1 << 16
#: Largest ``.npy`` header, bytes (numpy's own default limit).
MAX_HEADER_BYTES = 10_000
#: Bytes inflated at a time.
_CHUNK = 1 << 22

#: What the zip and zlib layers raise for broken archives.
_ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, struct.error, zlib.error, OSError,
               RuntimeError, NotImplementedError, ValueError, KeyError, OverflowError)


class _Refused(ValueError):
    """A refusal already worded (not to be wrapped again)."""


class NpzReader:
    """An open ``.npz`` archive; use as a context manager. ``what`` names the expected content in errors
    (``"<path> is not a saved <what> (<reason>)"``).

    Raises
    ------
    FileNotFoundError, IsADirectoryError, PermissionError
        ``path`` does not exist, is a folder, cannot be read.
    ValueError
        Anything else (see the module docstring); the message names the path and the reason.
    """

    def __init__(self, path, what: str):
        self.path, self.what = str(path), what
        mode = os.stat(path).st_mode  # FileNotFoundError, PermissionError
        if stat.S_ISDIR(mode):
            raise IsADirectoryError(f"{self.path!r} is a folder, not a saved {what}")
        if not stat.S_ISREG(mode):
            raise _Refused(self.refuse("not a regular file"))
        self._file = open(path, "rb")
        try:
            size = os.fstat(self._file.fileno()).st_size
            if size == 0:
                raise _Refused(self.refuse("the file is empty"))
            self._check_directory(size)
            try:
                self._zip = zipfile.ZipFile(self._file)
                infos = self._zip.infolist()
            except _ZIP_ERRORS as exc:
                raise _Refused(self.refuse(f"not a zip archive or a truncated one: {exc}")) from exc
            self.members = self._check_members(infos, size)
        except BaseException:
            self._file.close()
            raise

    def refuse(self, reason: str) -> str:
        """The message of a refusal for ``reason``."""
        return f"{self.path!r} is not a saved {self.what} ({reason})"

    def _check_directory(self, size: int) -> None:
        """Refuse, from the end records alone, a central directory of more than ``MAX_MEMBERS`` entries or
        ``MAX_DIRECTORY_BYTES`` bytes: ``zipfile`` would parse all of it first (some 80 us and 560 bytes an
        entry). The records are found where ``zipfile`` looks for them (zip64 ones just before the end
        record); a file without them is left to ``zipfile`` to refuse."""
        n = min(size, 22 + 0xFFFF + 76)  # end record, the longest comment, zip64 record and locator
        self._file.seek(size - n)
        tail = self._file.read(n)
        i = len(tail) - 22 if tail[-22:-18] == b"PK\x05\x06" else tail.rfind(b"PK\x05\x06")
        if i < 0 or len(tail) - i < 22:
            return
        entries, directory = struct.unpack_from("<HI", tail, i + 10)
        if i >= 76 and tail[i - 20:i - 16] == b"PK\x06\x07" and tail[i - 76:i - 72] == b"PK\x06\x06":
            entries, directory = struct.unpack_from("<QQ", tail, i - 76 + 32)
        if entries > MAX_MEMBERS or directory > MAX_DIRECTORY_BYTES:
            raise _Refused(self.refuse(f"its central directory declares {entries} members in {directory} "
                                       f"bytes, at most {MAX_MEMBERS} in {MAX_DIRECTORY_BYTES}"))
        self._file.seek(0)

    def _check_members(self, infos: list[zipfile.ZipInfo], size: int) -> dict[str, zipfile.ZipInfo]:
        if len(infos) > MAX_MEMBERS:
            raise _Refused(self.refuse(f"{len(infos)} members, at most {MAX_MEMBERS}"))
        members: dict[str, zipfile.ZipInfo] = {}
        for info in infos:
            if not info.filename.endswith(".npy"):
                raise _Refused(self.refuse(f"member {info.filename!r} is not a .npy array"))
            key = info.filename[:-4]
            if key in members:
                raise _Refused(self.refuse(f"member {info.filename!r} appears twice"))
            if info.flag_bits & 0x1:
                raise _Refused(self.refuse(f"member {info.filename!r} is encrypted"))
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise _Refused(self.refuse(f"member {info.filename!r} uses compression method "
                                           f"{info.compress_type}; only stored or deflated are read"))
            members[key] = info
        total = sum(info.file_size for info in infos)
        bound = min(MAX_TOTAL_BYTES, MAX_RATIO * size)
        if total > bound:
            raise _Refused(self.refuse(
                f"its members declare {total} bytes uncompressed, more than {bound} (at most "
                f"{MAX_TOTAL_BYTES} bytes and {MAX_RATIO} times the file's {size} bytes): refused unread"))
        return members

    def __enter__(self) -> "NpzReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the archive and the file."""
        try:
            zf = getattr(self, "_zip", None)
            if zf is not None:
                zf.close()
        finally:
            self._file.close()

    def read(self, key: str, check: Callable[[tuple[int, ...], np.dtype], None]) -> np.ndarray:
        """The array of member ``key``.npy; ``check(shape, dtype)`` is called with its header before any
        data is read (it raises ValueError to refuse). KeyError if there is no such member."""
        info = self.members[key]
        with self._guard(info):
            fp = self._zip.open(info)
        try:
            with self._guard(info):
                shape, fortran, dtype = self._header(fp, info)
            check(shape, dtype)
            with self._guard(info):
                buf = self._data(fp, info, math.prod(shape) * dtype.itemsize)
        finally:
            fp.close()
        arr = np.frombuffer(buf, dtype=dtype)
        return arr.reshape(shape[::-1]).T if fortran else arr.reshape(shape)

    @contextmanager
    def _guard(self, info: zipfile.ZipInfo):
        """Turn the zip and zlib layers' errors into a refusal naming the member."""
        try:
            yield
        except _Refused:
            raise
        except _ZIP_ERRORS as exc:
            raise _Refused(self.refuse(f"member {info.filename!r} is unreadable: {exc}")) from exc

    def _data(self, fp, info: zipfile.ZipInfo, n: int) -> np.ndarray:
        """``n`` bytes of ``fp`` read in chunks (into an uninitialised array: 3x faster than a bytearray);
        refused if it ends sooner or holds more."""
        buf = np.empty(n, dtype=np.uint8)
        view, pos = memoryview(buf), 0
        while pos < n:
            got = fp.readinto(view[pos:pos + _CHUNK])
            if not got:
                raise _Refused(self.refuse(f"member {info.filename!r} ends after {pos} of {n} bytes"))
            pos += got
        if fp.read(1):
            raise _Refused(self.refuse(f"member {info.filename!r} holds more than it declares"))
        return buf

    def _header(self, fp, info: zipfile.ZipInfo) -> tuple[tuple[int, ...], bool, np.dtype]:
        name = info.filename
        try:
            version = npy_format.read_magic(fp)
            if version == (1, 0):
                shape, fortran, dtype = npy_format.read_array_header_1_0(fp, max_header_size=MAX_HEADER_BYTES)
            elif version == (2, 0):
                shape, fortran, dtype = npy_format.read_array_header_2_0(fp, max_header_size=MAX_HEADER_BYTES)
            else:
                raise ValueError(f".npy format {version[0]}.{version[1]}, only 1.0 and 2.0 are read")
        except (ValueError, SyntaxError, TypeError, struct.error, EOFError, tokenize.TokenError,
                RecursionError) as exc:  # numpy parses the header's dict literal with tokenize and ast
            raise _Refused(self.refuse(f"member {name!r} has no valid .npy header: {exc!r}")) from exc
        if any(d < 0 for d in shape):
            raise _Refused(self.refuse(f"member {name!r} declares the negative shape {shape}"))
        if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None or dtype.itemsize == 0:
            raise _Refused(self.refuse(f"member {name!r} holds dtype {dtype}; only plain numbers and "
                                       "strings are read (no objects, records or empty items)"))
        data = info.file_size - fp.tell()
        need = math.prod(shape) * dtype.itemsize
        if need != data:
            raise _Refused(self.refuse(f"member {name!r} declares shape {shape} of {dtype} ({need} bytes) "
                                       f"but holds {data} bytes after its header"))
        return shape, fortran, dtype
