"""Write and read the EXR frames of a rendered walk (OpenEXR package, ZIP compression, atomic writes).

Channels: ``R, G, B`` float32 linear radiance (written as the 'RGB' group), optionally ``Z`` float32
depth in metres and ``segment_id`` uint32. Header attributes carry the frame description: ``frame`` (int),
``time_s`` (float; EXR stores a scalar float attribute as 32-bit), ``camera_eye``, ``camera_target``,
``camera_up`` (float64 3-vectors in {W}, metres), ``camera_fov_deg`` (horizontal field of view, degrees,
float64 1-vector), ``view`` (str) and ``walker_version`` (str).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from walker.files import check_target, write_atomic

__all__ = ["EXRImage", "COMPRESSIONS", "write_exr", "read_exr", "camera_attributes", "check_compression"]

#: EXR compressions accepted by ``write_exr`` (lossless ones only). ZIP is the default and readable
#: everywhere; ZSTD (OpenEXR >= 3.4) writes ~3x faster and smaller (bench/render.py).
COMPRESSIONS: tuple[str, ...] = ("zip", "zips", "zstd", "piz", "rle", "none")

#: Attribute names written by ``write_exr`` and never overridden by ``attributes``.
_RESERVED = ("channels", "compression", "dataWindow", "displayWindow", "lineOrder", "pixelAspectRatio",
             "screenWindowCenter", "screenWindowWidth", "type")


@dataclass(frozen=True, eq=False)
class EXRImage:
    """The content of one EXR frame as read back by ``read_exr``.

    Attributes
    ----------
    rgb : (H, W, 3) float32 linear radiance.
    depth : (H, W) float32 or None, the 'Z' channel (metres).
    segment_id : (H, W) uint32 or None.
    attributes : the header attributes that are not structural (frame, time_s, camera_*, view, ...).
    """

    rgb: np.ndarray
    depth: np.ndarray | None
    segment_id: np.ndarray | None
    attributes: Mapping[str, object]


def camera_attributes(camera) -> dict:
    """EXR header attributes describing a ``scene.Camera`` (eye/target/up in {W} metres, fov in degrees)."""
    return {
        "camera_eye": np.asarray(camera.eye, dtype=np.float64).reshape(3).copy(),
        "camera_target": np.asarray(camera.target, dtype=np.float64).reshape(3).copy(),
        "camera_up": np.asarray(camera.up, dtype=np.float64).reshape(3).copy(),
        "camera_fov_deg": np.array([float(camera.fov_deg)], dtype=np.float64),
    }


def check_compression(compression: str) -> str:
    """``compression`` if it is one of ``COMPRESSIONS``; ValueError otherwise."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(repr(c) for c in COMPRESSIONS)}, "
                         f"got {compression!r}")
    return compression


def _compression_flag(OpenEXR, compression: str):
    name = "NO_COMPRESSION" if compression == "none" else f"{compression.upper()}_COMPRESSION"
    return getattr(OpenEXR, name)


def _contiguous(arr, dtype, shape_tail: tuple[int, ...], name: str, hw: tuple[int, int] | None):
    a = np.asarray(arr)
    if a.ndim != 2 + len(shape_tail) or a.shape[2:] != shape_tail:
        want = "(H, W" + "".join(f", {t}" for t in shape_tail) + ")"
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")
    if hw is not None and a.shape[:2] != hw:
        raise ValueError(f"{name} must have the image size {hw}, got {a.shape[:2]}")
    if a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"{name} must not be empty, got shape {a.shape}")
    if np.issubdtype(dtype, np.integer):
        if not np.issubdtype(a.dtype, np.integer) and not np.issubdtype(a.dtype, np.bool_):
            raise ValueError(f"{name} must hold integers, got dtype {a.dtype}")
        if a.size and (a.min() < 0 or a.max() > np.iinfo(np.uint32).max):
            raise ValueError(f"{name} must be in [0, 2**32 - 1], got values in [{a.min()}, {a.max()}]")
    # OpenEXR writes garbage (or an empty file) for non-C-contiguous input without complaint (test_exr.py).
    return np.ascontiguousarray(a, dtype=dtype)


def write_exr(path, rgb, *, depth=None, segment_id=None, attributes: Mapping[str, object] | None = None,
              overwrite: bool = False, compression: str = "zip") -> Path:
    """Write one frame to an EXR file atomically (``walker.files.write_atomic``: a temporary file in the same
    folder, moved into place).

    Parameters
    ----------
    path : file to write (str or Path).
    rgb : (H, W, 3) linear radiance, stored as float32 channels R, G, B.
    depth : optional (H, W) depth in metres, stored as float32 channel 'Z'.
    segment_id : optional (H, W) non-negative integer ids, stored as uint32 channel 'segment_id'.
    attributes : extra header attributes (int, float, str, float64 3-vectors...); structural names such as
        'channels' or 'compression' are refused.
    overwrite : replace an existing file; otherwise FileExistsError.
    compression : one of ``COMPRESSIONS`` (lossless), default "zip".

    Returns
    -------
    The Path written.

    Raises
    ------
    ValueError for bad shapes/dtypes or reserved attribute names; FileExistsError, FileNotFoundError,
    PermissionError, ... from ``walker.files.check_target``.
    """
    import OpenEXR

    check_compression(compression)
    path = check_target(path, overwrite)
    rgb = _contiguous(rgb, np.float32, (3,), "rgb", None)
    hw = rgb.shape[:2]
    channels = {"RGB": rgb}
    if depth is not None:
        channels["Z"] = _contiguous(depth, np.float32, (), "depth", hw)
    if segment_id is not None:
        channels["segment_id"] = _contiguous(segment_id, np.uint32, (), "segment_id", hw)
    header = {"compression": _compression_flag(OpenEXR, compression), "type": OpenEXR.scanlineimage}
    for key, value in (attributes or {}).items():
        if key in _RESERVED:
            raise ValueError(f"attributes must not set the structural EXR attribute {key!r} "
                             f"(reserved: {', '.join(_RESERVED)})")
        header[key] = np.ascontiguousarray(value) if isinstance(value, np.ndarray) else value
    threads = OpenEXR.global_thread_count()  # use the OpenEXR pool if the caller enabled it
    return write_atomic(path, lambda tmp: OpenEXR.File(header, channels, num_threads=threads).write(tmp),
                        overwrite=overwrite, to_path=True)


def read_exr(path) -> EXRImage:
    """Read an EXR written by ``write_exr`` (or any file with R, G, B and optional Z / segment_id channels).

    Raises
    ------
    FileNotFoundError if ``path`` does not exist; ValueError if it has no R, G, B channels.
    """
    import OpenEXR

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no EXR file at {str(path)!r}")
    with OpenEXR.File(str(path), separate_channels=True) as f:
        chans = {name: np.array(c.pixels) for name, c in f.channels().items()}
        header = dict(f.header())
    missing = [c for c in "RGB" if c not in chans]
    if missing:
        raise ValueError(f"{str(path)!r} has no {', '.join(missing)} channel(s); channels: {sorted(chans)}")
    rgb = np.stack([chans["R"], chans["G"], chans["B"]], axis=-1).astype(np.float32, copy=False)
    attrs = {k: v for k, v in header.items() if k not in _RESERVED}
    return EXRImage(rgb=rgb, depth=chans.get("Z"), segment_id=chans.get("segment_id"), attributes=attrs)
