"""Where a render's files go: frame and preview names, the output folder checked, and every output planned
(and refused if it exists, before anything renders)."""

from __future__ import annotations

import os
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from walker.files import check_target

__all__ = ["PREVIEW_NAMES", "frame_filename", "check_out_dir", "plan_outputs"]

#: File names of the previews written next to the frames.
PREVIEW_NAMES: Mapping[str, str] = MappingProxyType({"preview": "preview.png", "gif": "sequence.gif",
                                                    "strobe": "strobe.png"})


def frame_filename(frame: int, n_frames: int) -> str:
    """``frame_0007.exr``: the motion frame index, zero-padded to at least 4 digits."""
    return f"frame_{frame:0{max(4, len(str(n_frames - 1)))}d}.exr"


def check_out_dir(out_dir) -> Path:
    """``out_dir`` as a Path if it is (or can be created as) a writable folder; NotADirectoryError or
    PermissionError otherwise."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"out_dir {str(out)!r} exists and is not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"out_dir {str(out)!r} is not writable (folder {str(probe)!r})")
    return out


def plan_outputs(out: Path, motion, idx, preview: bool, overwrite: bool, exr: bool = True, png: bool = False):
    """(per frame (EXR path, write the EXR, PNG path or None), preview paths by kind, the outputs that exist
    already), checked before anything renders; creates ``out``."""
    paths = [(p, exr, p.with_suffix(".png") if png else None)
             for p in (out / frame_filename(f, motion.n_frames) for f in idx)]
    files = [q for p, e, g in paths for q in ((p,) if e else ()) + ((g,) if g is not None else ())]
    previews = {k: out / name for k, name in PREVIEW_NAMES.items()} if preview else {}
    existing = [p for p in [*files, *previews.values()] if p.exists()]
    if existing and not overwrite:
        more = f" and {len(existing) - 1} more" if len(existing) > 1 else ""
        raise FileExistsError(f"{str(existing[0])!r}{more} already exist(s); pass overwrite=True "
                              "(CLI: --overwrite) to replace")
    out.mkdir(parents=True, exist_ok=True)
    for p in [*files, *previews.values()]:
        check_target(p, overwrite)
    return paths, previews, existing
