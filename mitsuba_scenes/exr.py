"""Write and read the EXR frames of a rendered walk (OpenEXR package, ZIP compression, atomic writes).

Channels, named so Nuke and Blender map them without renaming (``LAYOUTS``):

============  =========================  ===============================  =========================
content       "standard" (default)       "blender"                        type
============  =========================  ===============================  =========================
colour        ``R, G, B, A``             ``ViewLayer.Combined.R/G/B/A``   float32 (half: float16)
depth         ``depth.Z``                ``ViewLayer.Depth.Z``            float32
segment ids   ``IndexOB.X``              ``ViewLayer.IndexOB.X``          uint32
Cryptomatte   ``CryptoObject00.R/G/B/A`` ``ViewLayer.CryptoObject00.*``   float32
============  =========================  ===============================  =========================

Why: Blender reads an EXR as multi-layer (the Image node gets a socket per pass) only if some channel name
has a layer prefix (``ChannelList::layers`` non-empty); it splits a name into layer.pass.channel, takes bare
``R, G, B, A`` as the "Combined" pass (the Image and Alpha sockets) and ``depth.Z`` as a pass "depth" of the
unnamed layer, and its Cryptomatte node accepts passes of an unnamed layer (Blender source:
imbuf/intern/openexr/openexr_api.cc ``imb_exr_split_channel_name``, compositor Cryptomatte node). Nuke takes
bare R, G, B, A as ``rgba`` and ``depth.Z`` is its reserved depth channel. The "blender" layout is exactly
what Blender itself writes (every channel under the view layer "ViewLayer"), for tools that expect that; the
first layout keeps a plain RGBA image that every EXR viewer shows. Files of the earlier layout (``R, G, B``,
``Z``, ``segment_id``) are still read by :func:`read_exr`.

Cryptomatte (``mitsuba_scenes.cryptomatte``, Psyop Cryptomatte specification 1.2.0) stays float32 and the
ids uint32 when ``half=True`` halves only the colour.

Header attributes carry the frame description: ``frame`` (int), ``time_s`` (float; EXR stores a scalar float
attribute as 32-bit), ``camera_eye``, ``camera_target``, ``camera_up`` (float64 3-vectors in {W}, metres),
``camera_fov_deg`` (horizontal field of view, degrees, float64 1-vector), ``view`` (str), ``walker_version``
(str), and the OpenEXR standard optional attributes (OpenEXR "Standard Attributes" documentation)
``worldToCamera``, ``worldToNDC`` (M44f, :func:`world_to_camera`, :func:`world_to_ndc`),
``framesPerSecond`` (Rational, :func:`frames_per_second`), ``comments`` and ``owner`` (strings).
"""

from __future__ import annotations

import errno
import math
import os
import struct
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from walker.files import check_target, write_atomic
from walker.validation import check_int, check_range

from . import _exr_deflate
from . import cryptomatte as crypto
from ._exr_attributes import _RESERVED, check_attributes
from ._exr_deflate import ZIP_LEVEL, ZIP_LEVEL_ENV, zip_level, zip_level_supported
from ._exr_input import checked_path, decode_exr

__all__ = ["EXRImage", "COMPRESSIONS", "LAYOUTS", "write_exr", "read_exr", "camera_attributes",
           "check_compression", "check_layout", "check_far_depth", "check_attributes", "world_to_camera", "world_to_ndc",
           "frames_per_second", "expected_frame_bytes", "ZIP_LEVEL", "ZIP_LEVEL_ENV", "zip_level",
           "zip_level_supported"]

#: EXR compressions accepted by ``write_exr`` (lossless ones only). ZIP is the default and readable
#: everywhere (written at zlib level ``ZIP_LEVEL``); ZSTD (OpenEXR >= 3.4 to read) writes ~2x faster and
#: 2.5x smaller in float32; "none" writes 5x faster, 2.1x larger (bench/render.py).
COMPRESSIONS: tuple[str, ...] = ("zip", "zips", "zstd", "piz", "rle", "none")

#: Channel names per layout: colour prefix (+ "R", "G", "B", "A"), depth, segment ids, Cryptomatte type.
LAYOUTS: Mapping[str, Mapping[str, str]] = MappingProxyType({
    "standard": MappingProxyType({"color": "", "depth": "depth.Z", "ids": "IndexOB.X",
                                  "cryptomatte": crypto.TYPE_NAME}),
    "blender": MappingProxyType({"color": "ViewLayer.Combined.", "depth": "ViewLayer.Depth.Z",
                                 "ids": "ViewLayer.IndexOB.X", "cryptomatte": f"ViewLayer.{crypto.TYPE_NAME}"}),
})

#: The sensor's far clip distance (``mitsuba.scene_dict_from``), metres: the z row of ``world_to_ndc``.
_FAR_CLIP_M = 1e5


@dataclass(frozen=True, eq=False)
class EXRImage:
    """The content of one EXR frame as read back by ``read_exr``.

    Attributes
    ----------
    rgb : (H, W, 3) float32 linear radiance (half-float files are widened exactly).
    depth : (H, W) float32 or None, metres along the optical axis.
    segment_id : (H, W) uint32 or None.
    attributes : the header attributes that are not structural (frame, time_s, camera_*, view, ...).
    alpha : (H, W) float32 or None.
    cryptomatte : ``cryptomatte.CryptomatteLayer`` or None (``.matte(name)``, ``.names()``).
    """

    rgb: np.ndarray
    depth: np.ndarray | None
    segment_id: np.ndarray | None
    attributes: Mapping[str, object]
    alpha: np.ndarray | None = None
    cryptomatte: crypto.CryptomatteLayer | None = None


def _camera_matrix(camera) -> np.ndarray:
    """(4, 4) float64 world -> camera space (x right, y up, z forward) for column vectors."""
    f, r, v = camera.basis()
    C = np.eye(4)
    C[:3, :3] = np.stack([r, v, f])
    C[:3, 3] = -C[:3, :3] @ np.asarray(camera.eye, dtype=np.float64)
    return C


def world_to_camera(camera) -> np.ndarray:
    """OpenEXR's ``worldToCamera`` of a ``scene.Camera``: (4, 4) float32 M with ``[x y z 1] @ M`` = the point
    in camera space (Imath's row-vector convention, translation in the last row).

    Camera space as the OpenEXR standard attributes define it (RenderMan's): origin at the eye, +x to the
    image's right, +y image-up, +z along the view direction (points in front have z > 0); left-handed. In
    terms of ``Camera.basis()`` (f, r, v): x = r . (p - eye), y = v . (p - eye), z = f . (p - eye), so z is
    the depth of the ``depth`` channel.
    """
    return np.ascontiguousarray(_camera_matrix(camera).T, dtype=np.float32)


def world_to_ndc(camera) -> np.ndarray:
    """OpenEXR's ``worldToNDC``: (4, 4) float32 M; ``[x y z 1] @ M`` = (X, Y, Z, W) and (X/W, Y/W) is the
    point in NDC: (0, 0) the top-left and (1, 1) the bottom-right corner of the image, y down, so pixel
    (column i, row j) covers [i/width, (i+1)/width) x [j/height, (j+1)/height), as in RenderMan and
    ``Camera.project`` (xy = NDC x (width, height)). Z/W runs from 0 at ``near_clip`` to 1 at the far clip
    (1e5 m), which keeps the matrix invertible.
    """
    tx, ty = camera.tan_half_fov()
    n, far = float(camera.near_clip), _FAR_CLIP_M
    P = np.array([[0.5 / tx, 0.0, 0.5, 0.0],
                  [0.0, -0.5 / ty, 0.5, 0.0],
                  [0.0, 0.0, far / (far - n), -far * n / (far - n)],
                  [0.0, 0.0, 1.0, 0.0]])
    return np.ascontiguousarray((P @ _camera_matrix(camera)).T, dtype=np.float32)


def camera_attributes(camera) -> dict:
    """EXR header attributes describing a ``scene.Camera``: eye/target/up in {W} metres, fov in degrees, and
    the standard ``worldToCamera`` / ``worldToNDC`` matrices."""
    return {
        "camera_eye": np.asarray(camera.eye, dtype=np.float64).reshape(3).copy(),
        "camera_target": np.asarray(camera.target, dtype=np.float64).reshape(3).copy(),
        "camera_up": np.asarray(camera.up, dtype=np.float64).reshape(3).copy(),
        "camera_fov_deg": np.array([float(camera.fov_deg)], dtype=np.float64),
        "worldToCamera": world_to_camera(camera),
        "worldToNDC": world_to_ndc(camera),
    }


def frames_per_second(times, fps=None) -> Fraction | None:
    """The ``framesPerSecond`` attribute (a Rational) of a sequence sampled at ``times`` (seconds).

    ``fps`` (e.g. a Motion's ``meta["fps"]``) wins when given; else 1 / the median frame step. The rate is
    the closest fraction with denominator <= 1001, so 25, 30000/1001 (NTSC) and 24000/1001 come out exact.
    None for a single frame without ``fps`` (readers then assume 24). The file numbers are motion frame
    indices, so this is the motion's rate even when only every k-th frame is rendered.
    """
    if fps is None:
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        if not (step > 0 and math.isfinite(step)):
            return None
        fps = 1.0 / step
    fps = check_range(fps, 0.0, 1e6, "fps", lo_open=True)
    return Fraction(fps).limit_denominator(1001)


def check_compression(compression: str) -> str:
    """``compression`` if it is one of ``COMPRESSIONS``; ValueError otherwise."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(repr(c) for c in COMPRESSIONS)}, "
                         f"got {compression!r}")
    return compression


def check_layout(layout: str) -> str:
    """``layout`` if it is a key of ``LAYOUTS``; ValueError otherwise."""
    if not isinstance(layout, str) or layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {', '.join(repr(k) for k in LAYOUTS)}, got {layout!r}")
    return layout


def check_far_depth(far_depth) -> float | None:
    """None (background depth stays inf) or a finite depth in metres > 0, as a float; ValueError otherwise."""
    if far_depth is None:
        return None
    if isinstance(far_depth, (bool, np.bool_)):
        raise ValueError(f"far_depth must be None or a number of metres > 0, got {far_depth!r}")
    return check_range(far_depth, 0.0, float(np.finfo(np.float32).max), "far_depth", unit="m", lo_open=True)


def _compression_flag(OpenEXR, compression: str):
    name = "NO_COMPRESSION" if compression == "none" else f"{compression.upper()}_COMPRESSION"
    return getattr(OpenEXR, name)


def _contiguous(arr, dtype, shape_tail: tuple[int, ...], name: str, hw: tuple[int, int] | None):
    try:
        a = np.asarray(arr)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise ValueError(f"{name} must be an array of numbers, got {type(arr).__name__}") from exc
    if not np.issubdtype(dtype, np.integer):
        if a.dtype.kind == "c" or (a.dtype.kind == "O" and any(isinstance(v, complex) for v in a.flat)):
            raise ValueError(f"{name} must be real (not complex), got dtype {a.dtype}")
        if a.dtype.kind not in "biuf":
            try:
                a = a.astype(np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must hold numbers, got dtype {a.dtype}") from None
    if a.ndim != 2 + len(shape_tail) or a.shape[2:] != shape_tail:
        want = "(H, W" + "".join(f", {t}" for t in shape_tail) + ")" + (" or (H, W, 4)" if name == "rgb" else "")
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


def _channels(rgb, alpha, depth, segment_id, cryptomatte, *, half: bool, far_depth, layout: str):
    """(channels dict for ``OpenEXR.File``, Cryptomatte header attributes), validated."""
    names = LAYOUTS[layout]
    color_type = np.float16 if half else np.float32
    n_color = 4 if np.ndim(rgb) == 3 and np.shape(rgb)[-1] == 4 else 3
    if n_color == 4 and alpha is not None:
        raise ValueError("alpha must be None when rgb has 4 channels (R, G, B, A)")
    with np.errstate(over="ignore"):  # half floats: beyond 65504 is inf, as in any EXR writer
        rgb = _contiguous(rgb, color_type, (n_color,), "rgb", None)  # (H, W, 4) float32 C-order: no copy
        hw = rgb.shape[:2]
        if alpha is not None:
            rgb = np.concatenate([rgb, _contiguous(alpha, color_type, (), "alpha", hw)[..., None]], axis=-1)
    channels = {names["color"].rstrip(".") or ("RGB" if rgb.shape[-1] == 3 else "RGBA"): rgb}
    if depth is not None:
        d = _contiguous(depth, np.float32, (), "depth", hw)
        if far_depth is not None:
            d = np.where(np.isposinf(d), np.float32(far_depth), d)
        channels[names["depth"]] = d
    if segment_id is not None:
        channels[names["ids"]] = _contiguous(segment_id, np.uint32, (), "segment_id", hw)
    attrs = {}
    if cryptomatte is not None:
        if not isinstance(cryptomatte, tuple) or len(cryptomatte) != 2:
            raise ValueError("cryptomatte must be a tuple (ids, names): ids (H, W) with 0 = nothing and "
                             f"k = names[k - 1], got {type(cryptomatte).__name__}")
        ids = _contiguous(cryptomatte[0], np.int64, (), "cryptomatte ids", hw)
        obj = cryptomatte[1]
        if not isinstance(obj, (list, tuple, np.ndarray)) or not all(isinstance(n, str) for n in obj):
            raise ValueError("cryptomatte names must be a sequence (list or tuple) of str, one per object id, "
                             f"not a single string; got {obj!r:.80}")
        layers, attrs = crypto.encode(ids, list(obj), type_name=names["cryptomatte"])
        channels.update(layers)
    return channels, attrs


def write_exr(path, rgb, *, alpha=None, depth=None, segment_id=None, cryptomatte=None,
              attributes: Mapping[str, object] | None = None, overwrite: bool = False, compression: str = "zip",
              half: bool = False, far_depth: float | None = None, layout: str = "standard",
              durable: bool = True) -> Path:
    """Write one frame to an EXR file atomically (``walker.files.write_atomic``: a temporary file in the same
    folder, moved into place).

    Parameters
    ----------
    path : file to write (str or Path).
    rgb : (H, W, 3) linear radiance: channels R, G, B (names per ``layout``), float32 or, ``half``, float16;
        or (H, W, 4) with alpha as the 4th channel (``mitsuba.render_frame(alpha=True)``; written without a
        copy when it is C-contiguous float32).
    alpha : optional (H, W) coverage in [0, 1] (with a 3-channel ``rgb``): channel A, same type as R, G, B
        (premultiplied: radiance is 0 where alpha is 0).
    depth : optional (H, W) depth in metres: float32 channel ``depth.Z`` ("blender": ``ViewLayer.Depth.Z``).
    segment_id : optional (H, W) non-negative integer ids: uint32 channel ``IndexOB.X``.
    cryptomatte : optional ``(ids, names)``: ids (H, W) integers, 0 = nothing, k = ``names[k - 1]``; writes
        the float32 layer ``CryptoObject00`` and its ``cryptomatte/<key>/...`` header (``cryptomatte.encode``).
    attributes : extra header attributes, as ``check_attributes`` accepts (int32, float, str, list of str,
        float 2-/3-vectors, (3, 3) / (4, 4) matrices, fractions.Fraction = Rational...); structural names such
        as 'channels' or 'compression' are refused.
    overwrite : replace an existing file; otherwise FileExistsError.
    durable : fsync the file and its folder (``walker.files.write_atomic``); render frames skip it (they are
        checked when a job resumes).
    compression : one of ``COMPRESSIONS`` (lossless), default "zip". "zip" and "zips" deflate at ``zip_level()``
        (``ZIP_LEVEL`` = 1 unless ``$WALKER_EXR_ZIP_LEVEL`` says otherwise; the library default 4 where
        ``zip_level_supported()`` is False): lossless at any level, see ``ZIP_LEVEL``.
    half : store R, G, B, A as half floats (11 significant bits, finite up to 65504, inf beyond; a 640x480
        ZIP frame is 0.16 MB instead of 2.3 MB and written 2.5x faster); depth, ids and Cryptomatte keep
        their types.
    far_depth : None (pixels without a hit keep depth inf) or a finite depth in metres > 0 written there
        instead (Blender uses 1e10).
    layout : a key of ``LAYOUTS``: "standard" (default) or "blender".

    Returns
    -------
    The Path written.

    Raises
    ------
    ValueError for bad shapes/dtypes, options or reserved attribute names; FileExistsError,
    FileNotFoundError, PermissionError, ... from ``walker.files.check_target``.
    """
    import OpenEXR

    check_compression(compression)
    check_layout(layout)
    if not isinstance(half, (bool, np.bool_)):
        raise ValueError(f"half must be True or False, got {half!r}")
    far_depth = check_far_depth(far_depth)
    if far_depth is not None and depth is None:
        raise ValueError("far_depth sets the background of depth: pass depth too (or far_depth=None)")
    extra = check_attributes(attributes)
    path = check_target(path, overwrite)
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError(f"path {str(path)!r} must be valid UTF-8 text (the OpenEXR library takes only such "
                         "names)") from None
    channels, crypto_attrs = _channels(rgb, alpha, depth, segment_id, cryptomatte, half=bool(half),
                                       far_depth=far_depth, layout=layout)
    header = {"compression": _compression_flag(OpenEXR, compression), "type": OpenEXR.scanlineimage}
    header.update({**extra, **crypto_attrs})
    threads = OpenEXR.global_thread_count()  # use the OpenEXR pool if the caller enabled it
    level = zip_level() if compression in ("zip", "zips") else -1

    def write(tmp: str) -> None:
        with _exr_deflate.DEFLATE.scope(level):  # the headers, made in File.write, take the level: see _DeflateDefault
            _write_file(OpenEXR.File(header, channels, num_threads=threads), tmp, path)

    return write_atomic(path, write, overwrite=overwrite, to_path=True, durable=durable)


def _write_file(exr_file, tmp: str, path: Path) -> None:
    """``exr_file.write(tmp)``, its failures as OSError naming ``path``: the OpenEXR binding reports a full
    disk, a file-size limit or an I/O error as RuntimeError ("Failed to write pixel data ... File too large")."""
    try:
        exr_file.write(tmp)
    except RuntimeError as exc:
        reason = str(exc).rstrip(".").rsplit(". ", 1)[-1] or str(exc)
        code = next((c for c in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS) if os.strerror(c) in str(exc)),
                    errno.EIO)
        raise OSError(code, f"could not write the EXR file: {reason}", str(path)) from exc


def _find(chans: Mapping[str, np.ndarray], exact: tuple[str, ...], suffix: str) -> str | None:
    """The first of ``exact`` present in ``chans``, else the first channel name ending in ``suffix``."""
    for name in exact:
        if name in chans:
            return name
    return next((c for c in sorted(chans) if c.endswith(suffix)), None)


def read_exr(path) -> EXRImage:
    """Read an EXR written by ``write_exr`` in any layout (or any file with R, G, B channels, bare or as
    ``<layer>.Combined.R/G/B``; depth as ``depth.Z``, ``<layer>.Depth.Z`` or ``Z``; ids as ``IndexOB.X``,
    ``<layer>.IndexOB.X`` or ``segment_id``), decoding its first Cryptomatte type if it has one.

    The file is checked before its pixels are decoded: a regular file starting with the OpenEXR magic
    number, whose header (read alone first) declares a data window of at most 4 GiB at 4 bytes a channel
    sample (``_exr_input.MAX_READ_BYTES``). Every channel read must cover the whole data window; depth
    comes back as float32, ids as uint32.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    IsADirectoryError
        ``path`` is a folder.
    ValueError
        Naming ``path``: not a regular file, empty, not an EXR file, truncated or corrupt (whatever the
        OpenEXR library reports, as RuntimeError or otherwise, is wrapped), a frame too big, no R, G, B
        channels, channels of other sizes or types than above, a corrupt Cryptomatte manifest.
    """
    path = checked_path(path)
    chans, header = decode_exr(path)
    red = _find(chans, ("R",), ".Combined.R")
    prefix = "" if red is None else red[:-1]
    missing = [c for c in "RGB" if prefix + c not in chans]
    if missing:
        raise ValueError(f"{str(path)!r} has no {', '.join(missing)} channel(s); channels: {sorted(chans)}")
    hw = chans[prefix + "R"].shape
    bad = sorted(name for name, c in chans.items() if c.shape != hw)
    if bad:
        raise ValueError(f"{str(path)!r} has channels {bad} of another size than R's {hw} (subsampled?)")
    rgb = np.stack([chans[prefix + c] for c in "RGB"], axis=-1).astype(np.float32, copy=False)
    alpha = chans.get(prefix + "A")
    depth = _find(chans, ("depth.Z",), ".Depth.Z") or ("Z" if "Z" in chans else None)
    ids = _find(chans, ("IndexOB.X",), ".IndexOB.X") or ("segment_id" if "segment_id" in chans else None)
    for name, kind in ((depth, "f"), (ids, "u")):
        if name is not None and chans[name].dtype.kind != kind:
            raise ValueError(f"{str(path)!r} has channel {name!r} of type {chans[name].dtype}, expected "
                             f"{'float' if kind == 'f' else 'uint32'}")
    attrs = {k: v for k, v in header.items() if k not in _RESERVED}
    try:
        matte = crypto.decode(chans, attrs)
    except (ValueError, TypeError, AttributeError, KeyError, struct.error) as exc:
        raise ValueError(f"{str(path)!r} has a corrupt Cryptomatte layer: {exc}") from exc
    return EXRImage(rgb=rgb, depth=None if depth is None else chans[depth].astype(np.float32, copy=False),
                    segment_id=None if ids is None else chans[ids], attributes=attrs,
                    alpha=None if alpha is None else alpha.astype(np.float32, copy=False),
                    cryptomatte=matte)


#: Compressed bytes per pixel of a frame per (compression, half): (beta, colour, depth, ids, Cryptomatte),
#: each part (a, b) meaning a + b x coverage bytes a pixel (coverage: the fraction of pixels showing the
#: figure or the floor; background compresses to almost nothing), all times (pixels / 640x480)^-beta (bigger
#: images compress better). Fits to real frames 0, 50, 100 of the default walk
#: (``walker.walk(HumanModel(height=1.75), 1.3, 4, samples_per_step=25)``) in the views "45", "side",
#: "front" with and without floor (coverage 1.0, 0.49, 0.77, 0.04) at 320x240, 640x480 and 1280x960;
#: "colour" is the RGBA file, the others what adding that channel adds to it.
_BYTES_PER_PIXEL: Mapping[tuple[str, bool], tuple] = {
    ("zip", False): (0.053, (0.29, 7.20), (0.195, 0.103), (0.012, 0.147), (0.054, 0.434)),
    ("zip", True): (0.163, (0.206, 0.319), (0.206, 0.019), (0.017, 0.027), (0.066, 0.052)),
    ("zips", False): (0.074, (0.349, 7.91), (0.203, 0.006), (0.025, 0.035), (0.087, 0.096)),
    ("zips", True): (0.21, (0.298, 0.329), (0.206, 0.015), (0.028, 0.033), (0.107, 0.065)),
    ("zstd", False): (0.195, (0.442, 2.61), (0.133, 0.009), (0.030, 0.027), (0.077, 0.101)),
    ("zstd", True): (0.267, (0.281, 0.374), (0.139, 0.014), (0.031, 0.007), (0.080, 0.029)),
    ("piz", False): (0.117, (0.543, 8.52), (0.117, 1.02), (0.019, 0.263), (0.082, 1.22)),
    ("piz", True): (0.238, (0.261, 1.54), (0.336, 0.775), (0.055, 0.023), (0.304, 0.082)),
    ("rle", False): (0.007, (0.315, 13.85), (2.05, 1.95), (0.065, 1.98), (0.268, 5.94)),
    ("rle", True): (0.01, (0.311, 2.24), (2.05, 1.95), (0.066, 1.99), (0.269, 5.94)),
}

#: Header bytes of a ``render_sequence`` frame: attributes, channel list, Cryptomatte manifest (measured 0.9-1.9 KB).
_HEADER_BYTES = 2000


def expected_frame_bytes(width: int, height: int, *, half: bool = False, depth: bool = False,
                         segment_ids: bool = False, cryptomatte: bool = False, compression: str = "zip",
                         coverage: float = 1.0) -> int:
    """Expected size in bytes of one RGBA frame as ``render_sequence`` writes it, for a size estimate
    before a long render (times the number of frames).

    ``compression="none"`` is exact up to the header: 16 (half: 8) bytes a pixel for R, G, B, A, 4 for
    depth, 4 for ids, 16 for Cryptomatte, plus 16 bytes a scanline (offset table and block header). The
    others use the bytes per pixel measured on frames of the default walk (``_BYTES_PER_PIXEL``) at
    ``coverage``, the fraction of pixels showing the figure or the floor (the background compresses to
    almost nothing): 1.0 (the default, an upper estimate) for the "45" view, about 0.5 for "side" and 0.05
    with ``floor=False``; ``reference.hits`` of the middle frame at a small size gives it (ids >= 0). With
    the right coverage, the calibration frames (320x240 to 1280x960) came out within 6 % for ZIP (float32
    and half) and ZSTD half, 10 % for ZIPS and ZSTD float32, 3 % for RLE, 30 % for PIZ. Example, ZIP,
    "45" view, 640x480: 2.3 MB float32 and 0.16 MB half, about 0.2 MB more with depth, ids and Cryptomatte.
    """
    check_compression(compression)
    px = check_int(width, 1, "width") * check_int(height, 1, "height")
    coverage = check_range(coverage, 0.0, 1.0, "coverage")
    parts = [k for k, on in enumerate((True, depth, segment_ids, cryptomatte)) if on]  # colour, depth, ids, crypto
    if compression == "none":
        return _HEADER_BYTES + 16 * height + px * sum((8 if half else 16, 4, 4, 16)[k] for k in parts)
    beta, *table = _BYTES_PER_PIXEL[(compression, bool(half))]
    per_pixel = sum(table[k][0] + table[k][1] * coverage for k in parts) * (px / (640 * 480)) ** -beta
    return int(round(_HEADER_BYTES + px * per_pixel))
