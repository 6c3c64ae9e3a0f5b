"""The zlib level of ZIP/ZIPS frames (``exr.ZIP_LEVEL``, ``$WALKER_EXR_ZIP_LEVEL``): set around each write
through the OpenEXR C core's process-wide default, restored afterwards, lossless, and ignored safely where
the library does not export it.

The level is read from the file itself: every ZIP chunk is a zlib stream (RFC 1950) whose FLG byte carries
FLEVEL, the compressor's level class (libdeflate, which OpenEXR uses: 0 for levels 0-1, 1 for 2-5, 2 for
6-7, 3 for 8-9), and Python's own zlib must inflate it to the chunk's raw size.
"""

from __future__ import annotations

import ctypes
import struct
import threading
import warnings
import zlib

import numpy as np
import pytest

from mitsuba_scenes import _exr_deflate, exr
from mitsuba_scenes.exr import ZIP_LEVEL_ENV, read_exr, write_exr, zip_level, zip_level_supported

needs_level = pytest.mark.skipif(not zip_level_supported(), reason="this OpenEXR build does not export "
                                 "exr_set_default_zip_compression_level")


def _frame(h=48, w=64, channels=3) -> np.ndarray:
    """Smooth shading plus a noisy patch and the special values: compresses differently at each level."""
    yy, xx = np.mgrid[0:h, 0:w]
    rgb = np.stack([np.sin(xx / 7.0) * np.cos(yy / 5.0) + 1, xx / w, yy / h, (xx > w // 2) * 1.0][:channels], -1)
    rgb = rgb.astype(np.float32)
    rgb[10:30, 20:40] = np.random.default_rng(1).random((20, 20, channels))
    rgb[0, :4, 0] = [np.inf, -np.inf, np.nan, np.float32(1e-45)]
    return rgb


def _chunks(path) -> list[bytes]:
    """The compressed data of every scanline chunk of a single-part scanline EXR (OpenEXR file layout: magic,
    version, header attributes up to a null byte, the offset table, then chunks of y, size, data); the offset
    table ends where the first chunk starts."""
    b = open(path, "rb").read()
    i = 8
    while b[i] != 0:
        type_end = b.index(b"\0", b.index(b"\0", i) + 1)
        i = type_end + 5 + struct.unpack_from("<i", b, type_end + 1)[0]
    (first,) = struct.unpack_from("<Q", b, i + 1)
    offsets = struct.unpack_from(f"<{(first - i - 1) // 8}Q", b, i + 1)
    return [b[o + 8:o + 8 + struct.unpack_from("<i", b, o + 4)[0]] for o in offsets]


def _same_bits(a, b) -> bool:
    """Bit for bit equal float32 arrays (NaN payloads included)."""
    return np.array_equal(np.ascontiguousarray(a, np.float32).view(np.uint32),
                          np.ascontiguousarray(b, np.float32).view(np.uint32))


def _flevel(path) -> set[int]:
    return {c[1] >> 6 for c in _chunks(path)}


def _library_default() -> int:
    set_level, get_level = _exr_deflate.DEFLATE.api()
    got = ctypes.c_int(-2)
    get_level(ctypes.byref(got))
    return got.value


@needs_level
@pytest.mark.parametrize("compression", ["zip", "zips"])
@pytest.mark.parametrize("half", [False, True])
def test_default_level_is_1_lossless_and_standard_zlib(tmp_path, monkeypatch, compression, half):
    monkeypatch.delenv(ZIP_LEVEL_ENV, raising=False)
    rgb = _frame(channels=4)
    p = write_exr(tmp_path / "f.exr", rgb, compression=compression, half=half)
    assert _flevel(p) == {0}  # level 1: libdeflate's "fastest" class
    rows = 16 if compression == "zip" else 1
    raw = [zlib.decompress(c) for c in _chunks(p)]  # an independent inflater reads every chunk
    assert len(raw) == 48 // rows and {len(r) for r in raw} == {rows * 64 * 4 * (2 if half else 4)}
    img = read_exr(p)
    want = rgb.astype(np.float16).astype(np.float32) if half else rgb
    assert _same_bits(img.rgb, want[..., :3])
    assert _same_bits(img.alpha, want[..., 3])


@needs_level
def test_env_picks_the_level_and_every_level_reads_back_identically(tmp_path, monkeypatch):
    rgb = _frame()
    sizes = {}
    for env, flevel in (("-1", 1), ("4", 1), ("6", 2), ("9", 3), ("1", 0), (" 1 ", 0)):
        monkeypatch.setenv(ZIP_LEVEL_ENV, env)
        p = write_exr(tmp_path / f"f{env!r}.exr", rgb, half=True)
        assert _flevel(p) == {flevel}, env
        assert _same_bits(read_exr(p).rgb, rgb.astype(np.float16).astype(np.float32))
        sizes[env.strip()] = p.stat().st_size
    assert sizes["-1"] == sizes["4"]  # the library default is 4 (OpenEXRCore compression.c)
    assert sizes["9"] < sizes["-1"] < sizes["1"]


@pytest.mark.parametrize("bad", ["0", "10", "-2", "fast", "1.5"])
def test_a_malformed_env_value_warns_and_uses_the_default(monkeypatch, bad):
    monkeypatch.setenv(ZIP_LEVEL_ENV, bad)
    with pytest.warns(UserWarning, match=ZIP_LEVEL_ENV):
        assert zip_level() == exr.ZIP_LEVEL == 1
    monkeypatch.setenv(ZIP_LEVEL_ENV, "")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert zip_level() == 1


@needs_level
def test_the_library_default_is_restored_after_writes_and_failures(tmp_path, monkeypatch):
    monkeypatch.delenv(ZIP_LEVEL_ENV, raising=False)
    set_level, _ = _exr_deflate.DEFLATE.api()
    before = _library_default()
    set_level(7)  # as another user of the OpenEXR module in this process may have set it
    try:
        write_exr(tmp_path / "a.exr", _frame(), compression="zip")
        assert _library_default() == 7
        write_exr(tmp_path / "b.exr", _frame(), compression="none")
        assert _library_default() == 7

        def fail(*args):
            raise OSError(28, "no space left")

        monkeypatch.setattr(exr, "_write_file", fail)
        with pytest.raises(OSError):
            write_exr(tmp_path / "c.exr", _frame(), compression="zip")
        assert _library_default() == 7
    finally:
        set_level(before)


@needs_level
def test_concurrent_writes_all_get_the_level_and_restore_the_default(tmp_path, monkeypatch):
    monkeypatch.delenv(ZIP_LEVEL_ENV, raising=False)
    before = _library_default()
    rgb = _frame(96, 128, 4)
    errors: list = []

    def work(t):
        try:
            for k in range(6):
                p = write_exr(tmp_path / f"t{t}_{k}.exr", rgb, compression="zip")
                assert _flevel(p) == {0}
                assert _same_bits(read_exr(p).rgb, rgb[..., :3])
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert _library_default() == before and _exr_deflate.DEFLATE._count == 0


def test_without_the_symbols_writes_fall_back_to_the_library_default(tmp_path, monkeypatch):
    import OpenEXR

    monkeypatch.setattr(OpenEXR, "__file__", str(tmp_path / "missing.so"), raising=False)
    assert _exr_deflate._find_deflate_api() is None
    monkeypatch.setattr(_exr_deflate, "DEFLATE", _exr_deflate.DeflateDefault())  # resolves afresh, finds nothing
    monkeypatch.delenv(ZIP_LEVEL_ENV, raising=False)
    rgb = _frame()
    p = write_exr(tmp_path / "f.exr", rgb, half=True)
    assert not exr.zip_level_supported()
    assert _flevel(p) == {1}  # OpenEXR's own default, 4
    assert _same_bits(read_exr(p).rgb, rgb.astype(np.float16).astype(np.float32))
