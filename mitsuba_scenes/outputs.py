"""Where a render's files go and what they hold: frame and preview names, the output folder, the frames and the
file options checked, every output planned; whether a file on disk is complete (a cheap look at its
structure, for resuming a job) and the radiance of a frame on disk.

Frame names: ``frame_0007.exr``, the motion frame index zero-padded to :func:`frame_digits` digits, which
depend on the motion's length only (4 digits up to 10,000 motion frames). A job folder holds the frames of
one job (``mitsuba_scenes.job``), so two widths never meet in it: a job of another motion is refused there,
or with ``overwrite`` first removes the old job's files.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Set
from pathlib import Path
from types import MappingProxyType

import numpy as np

from walker.motion import Motion
from walker.validation import check_int, check_range

from .exr import check_compression, check_far_depth, check_layout
from .sweeps import Sweep

__all__ = ["PREVIEW_NAMES", "FRAME_FILE", "TEMPORARY", "frame_digits", "frame_filename", "check_out_dir",
           "check_arguments", "check_numbers", "check_flags", "resolve_frames", "plan_outputs", "is_complete",
           "stored_rgb"]

#: File names of the previews written next to the frames.
PREVIEW_NAMES: Mapping[str, str] = MappingProxyType({"preview": "preview.png", "gif": "sequence.gif",
                                                    "strobe": "strobe.png"})

#: Names of frame files (of any job, any width).
FRAME_FILE = re.compile(r"frame_\d+\.(exr|png)")

#: ``walker.files`` temporaries: ``.<name>.<8 hex>.tmp`` next to the file ``name`` being written.
TEMPORARY = re.compile(r"\.(?P<name>.+)\.[0-9a-f]{8}\.tmp")

_EXR_MAGIC = b"\x76\x2f\x31\x01"
_EXR_UNSUPPORTED = 0x200 | 0x800 | 0x1000  # tiled, deep, multi-part: never written here
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def frame_digits(n_frames: int) -> int:
    """Digits of the frame numbers of a motion of ``n_frames`` frames: at least 4."""
    return max(4, len(str(n_frames - 1)))


def frame_filename(frame: int, n_frames: int, suffix: str = ".exr") -> str:
    """``frame_0007.exr``: the motion frame index, zero-padded to ``frame_digits(n_frames)`` digits."""
    return f"frame_{frame:0{frame_digits(n_frames)}d}{suffix}"


def check_out_dir(out_dir) -> Path:
    """``out_dir`` as a Path if it is (or can be created as) a writable folder; ValueError for an empty or
    missing name, NotADirectoryError or PermissionError otherwise."""
    if not isinstance(out_dir, (str, os.PathLike)) or "\0" in str(os.fspath(out_dir)):
        raise ValueError(f"out_dir must be a folder name (str or Path, no NUL character), got {out_dir!r}")
    if not str(os.fspath(out_dir)).strip():
        raise ValueError("out_dir must name a folder, got an empty string (use '.' for the current folder)")
    out = Path(out_dir)
    if os.path.lexists(out) and not out.is_dir():
        raise NotADirectoryError(f"out_dir {str(out)!r} exists and is not a folder"
                                 + (" (a link to nothing)" if out.is_symlink() and not out.exists() else ""))
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"out_dir {str(out)!r} is not writable (folder {str(probe)!r})")
    return out


def check_arguments(motion, timings, **flags) -> None:
    """``render_sequence``'s ``motion``, ``timings`` and True / False ``flags`` (with exr, png, half,
    cryptomatte, depth, segment_ids), checked."""
    if not isinstance(motion, Motion):
        raise ValueError(f"motion must be a walker.Motion, got {type(motion).__name__}")
    if timings is not None and not isinstance(timings, dict):
        raise ValueError(f"timings must be None or a dict (filled with seconds per stage), got {timings!r}")
    check_flags(**flags)
    if not (flags["exr"] or flags["png"]):
        raise ValueError("exr and png must not both be False (nothing would be written)")
    if not flags["exr"] and any(flags[k] for k in ("half", "cryptomatte", "depth", "segment_ids")):
        raise ValueError("half, cryptomatte, depth and segment_ids apply to EXR frames: leave them False with "
                         "exr=False")


def check_numbers(width, height, strobe_poses, gif_fps, compression, *, half=False, far_depth=None,
                  layout="standard", cryptomatte=False, owner=None, depth=True, exr=True):
    """(width, height, strobe poses, GIF fps or None) of :func:`render_sequence`, checked with its EXR
    options; an option that would be ignored (``far_depth`` without ``depth``, EXR options with ``exr=False``)
    is refused, as on the command line."""
    check_compression(compression)
    check_layout(layout)
    check_far_depth(far_depth)
    check_flags(half=half, cryptomatte=cryptomatte)
    if owner is not None and (not isinstance(owner, str) or not owner.strip()):
        raise ValueError(f"owner must be a non-empty string or None, got {owner!r}")
    if far_depth is not None and not depth:
        raise ValueError("far_depth sets the depth channel's background: it needs depth=True")
    ignored = [k for k, on in (("compression", compression != "zip"), ("layout", layout != "standard"),
                               ("owner", owner is not None), ("far_depth", far_depth is not None)) if on]
    if not exr and ignored:
        raise ValueError(f"{', '.join(ignored)} apply to EXR frames: leave them at their defaults with exr=False")
    return (check_int(width, 1, "width", 16384), check_int(height, 1, "height", 16384),
            check_int(strobe_poses, 1, "strobe_poses"),
            None if gif_fps is None else check_range(gif_fps, 0.0, 50.0, "gif_fps", lo_open=True))


def check_flags(**flags) -> None:
    """ValueError naming the first of ``flags`` (name=value) that is not True or False."""
    for name, flag in flags.items():
        if not isinstance(flag, (bool, np.bool_)):
            raise ValueError(f"{name} must be True or False, got {flag!r}")


def resolve_frames(motion, view, frames) -> tuple[list[int], list]:
    """Motion frame indices and the per-frame (view, options, label) of a sequence; ``frames`` is None (every
    frame; a sweep: as many as it covers) or an ordered sequence of distinct indices (not a set or a dict)."""
    n_motion = motion.n_frames
    if frames is None:
        count = view.n_frames(n_motion) if isinstance(view, Sweep) else n_motion
        idx = list(range(count))
    else:
        if isinstance(frames, (Mapping, Set)):
            raise ValueError(f"frames must be None or an ordered sequence of frame indices (a list, tuple or range), "
                             f"got a {type(frames).__name__}, which has no order")
        if isinstance(frames, (str, bytes)) or not hasattr(frames, "__iter__"):
            raise ValueError(f"frames must be None or a sequence of frame indices, got {frames!r}")
        idx = [check_int(f, 0, "frames", n_motion - 1) for f in frames]
        if not idx:
            raise ValueError("frames must hold at least one frame index, got none")
        if len(set(idx)) != len(idx):
            raise ValueError("frames must not repeat a frame index (each frame is one file)")
    if isinstance(view, Sweep):
        views = view.frame_views(len(idx))
        if len(views) != len(idx):
            raise ValueError(f"frames has {len(idx)} entries but sweep {view.name!r} covers {len(views)} "
                             "frames; pass frames=None or as many frames as the sweep")
        return idx, [(v.view, dict(v.options), v.label) for v in views]
    return idx, [(view, {}, None)] * len(idx)


def plan_outputs(out: Path, motion, idx, preview: bool, exr: bool = True, png: bool = False):
    """(per frame (EXR path, write the EXR, PNG path or None), preview paths by kind). Which of them may be
    written (existing files, other jobs) is the job's decision (``job.Job``)."""
    paths = [(p, exr, p.with_suffix(".png") if png else None)
             for p in (out / frame_filename(f, motion.n_frames) for f in idx)]
    previews = {k: out / name for k, name in PREVIEW_NAMES.items()} if preview else {}
    return paths, previews


def is_complete(path) -> bool:
    """Whether the EXR, PNG or GIF file ``path`` is whole: not empty, the right signature, and (EXR) the last
    pixel chunk ends at the end of the file, (PNG) the IEND chunk, (GIF) the trailer ends it. Reads a few KB."""
    path = Path(path)
    try:
        size = os.stat(path).st_size
        if size == 0:
            return False
        with open(path, "rb") as f:
            if path.suffix == ".exr":
                return _exr_complete(f, size)
            head = f.read(8)
            f.seek(max(0, size - 12))
            tail = f.read(12)
    except OSError:
        return False
    if path.suffix == ".png":
        return head == _PNG_SIGNATURE and tail == _PNG_END
    return path.suffix == ".gif" and head[:4] == b"GIF8" and tail.endswith(b";")


def _exr_complete(f, size: int) -> bool:
    """A single-part scanline EXR: header, offset table, and its last chunk (y, byte count, data) ending
    exactly at ``size``."""
    data = f.read(min(size, 1 << 16))
    while (end := _exr_header_end(data)) is None and len(data) < size:
        data += f.read(min(size - len(data), 1 << 20))
    if end is None or end < 0:
        return False
    f.seek(end)
    first = int.from_bytes(f.read(8), "little")
    n = (first - end) // 8
    if n < 1 or (first - end) % 8 or first >= size:
        return False
    f.seek(end)
    table = f.read(8 * n)
    if len(table) != 8 * n:
        return False
    last = max(int.from_bytes(table[k:k + 8], "little") for k in range(0, 8 * n, 8))
    if last + 8 > size:
        return False
    f.seek(last + 4)
    return last + 8 + int.from_bytes(f.read(4), "little", signed=True) == size


def _exr_header_end(data: bytes) -> int | None:
    """Offset after the header of EXR bytes ``data``; None if more bytes are needed; -1 if it is no
    single-part scanline EXR."""
    if len(data) < 8:
        return None
    if data[:4] != _EXR_MAGIC or int.from_bytes(data[4:8], "little") & _EXR_UNSUPPORTED:
        return -1
    pos = 8
    while pos < len(data):
        if data[pos] == 0:
            return pos + 1
        name_end = data.find(b"\0", pos)
        type_end = data.find(b"\0", name_end + 1) if name_end >= 0 else -1
        if type_end < 0 or type_end + 5 > len(data):
            return None
        n = int.from_bytes(data[type_end + 1:type_end + 5], "little", signed=True)
        if n < 0:
            return -1
        pos = type_end + 5 + n
    return None


def stored_rgb(exr_path, png_path) -> np.ndarray:
    """The linear (H, W, 3) radiance of a frame on disk: its EXR's R, G, B, or else its PNG's decoded from 8-bit
    sRGB (``preview.to_srgb8`` gives the PNG's colours back exactly; averages of it are approximate)."""
    if exr_path is not None:
        from .exr import read_exr

        return read_exr(exr_path).rgb
    from PIL import Image

    with Image.open(png_path) as im:
        px = np.asarray(im.convert("RGBA"), dtype=np.float32) / np.float32(255.0)
    c = px[..., :3]
    linear = np.where(c <= np.float32(0.04045), c / np.float32(12.92), ((c + np.float32(0.055)) / np.float32(1.055))
                      ** np.float32(2.4))
    return (linear * px[..., 3:]).astype(np.float32)  # premultiplied, as rendered
