"""The stroboscopic still (the paper's Figures 11-12): several poses of a walk in one scene, seen by one fixed
camera, and which poses to show."""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from walker.motion import Motion
from walker.validation import check_int

from .scene import FrameScene, describe
from .sweeps import Sweep

__all__ = ["strobe_scene", "strobe_frames", "held_frames", "strobe_view"]


def strobe_scene(motion, frames: Sequence[int], view="45", width: int = 640, height: int = 480,
                 floor: bool = True, **options) -> FrameScene:
    """One scene holding the figure at each of ``frames``, seen by one fixed camera (Figs. 11-12).

    A named view is forced to ``track=False`` so the camera frames the whole walk. Segment names become
    ``"<name>@<frame>"``; the light and floor are those of the first frame.
    """
    if not isinstance(motion, Motion):
        raise ValueError(f"motion must be a walker.Motion, got {type(motion).__name__}")
    if isinstance(frames, (str, bytes, dict, set)) or not hasattr(frames, "__iter__"):
        raise ValueError(f"frames must be a sequence of frame indices, got {type(frames).__name__}")
    frames = [check_int(f, 0, "frames", motion.n_frames - 1) for f in frames]
    if not frames:
        raise ValueError("frames must hold at least one frame index, got none")
    opts = dict(options)
    if isinstance(view, str):
        opts["track"] = False
    parts = [describe(motion, f, view, width, height, floor, **opts) for f in frames]
    first = parts[0]
    return dataclasses.replace(
        first,
        names=tuple(f"{n}@{p.frame}" for p in parts for n in p.names),
        centers=np.concatenate([p.centers for p in parts]),
        semi_axes=np.concatenate([p.semi_axes for p in parts]),
        rotations=np.concatenate([p.rotations for p in parts]),
        colors=np.concatenate([p.colors for p in parts]),
        view=f"strobe:{first.view}",
    )


def held_frames(motion, idx: list[int]) -> tuple[int, int]:
    """Frames of standing held at the start and the end of a walk rendered whole (``walker.walk`` meta)."""
    if list(idx) != list(range(motion.n_frames)):
        return 0, 0
    return int(motion.meta.get("held_frames_start", 0)), int(motion.meta.get("held_frames_stop", 0))


def strobe_frames(idx: list[int], poses: int, held: tuple[int, int] = (0, 0)) -> list[int]:
    """``poses`` of the frames ``idx`` evenly spaced; of a walk that starts or stops standing (``held``
    frames at either end of ``idx``) one pose in each hold and the others spread over the walking."""
    k = min(poses, len(idx))
    moving = idx[held[0]:len(idx) - held[1]]
    inner = k - (held[0] > 0) - (held[1] > 0)
    if any(held) and 1 <= inner <= len(moving):
        a, b = int(held[0] > 0), int(held[1] > 0)
        picks = np.round(np.linspace(0, len(moving) - 1, inner + a + b)[a:inner + a]).astype(int)
        return [idx[0]] * (held[0] > 0) + [moving[p] for p in picks] + [idx[-1]] * (held[1] > 0)
    picks = np.unique(np.round(np.linspace(0, len(idx) - 1, k)).astype(int))
    return [idx[p] for p in picks]


def strobe_view(view):
    """The fixed view of the strobe: the view itself, or a sweep's first explicit/named view."""
    if not isinstance(view, Sweep):
        return view
    for shot in view.shots:
        v = getattr(shot, "view", None)
        if v is not None:
            return v
    return "45"
