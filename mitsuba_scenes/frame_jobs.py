"""The frame jobs of a render: what one worker needs for one frame (``FrameJob``, picklable), what it returns
(``FrameResult``), and the lazy sequence of a render's jobs (``FrameJobs``): each job is described when it is
asked for, so setting up a 100,000-frame sweep costs nothing before its first frame."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from walker.path import MAX_COORDINATE_M

from .cameras import Camera
from .exr import camera_attributes, check_far_depth, frames_per_second
from .scene import FrameScene, describe

__all__ = ["FrameJob", "FrameResult", "FrameJobs", "check_sizes", "GIF_MAX_WIDTH", "frame_scene"]

#: Largest width of the GIF frames: wider frames are box-averaged by an integer factor (aspect kept), so
#: the animation stays small and quick to encode.
GIF_MAX_WIDTH = 320


@dataclasses.dataclass(frozen=True)
class FrameJob:
    """One frame for a worker: the scene and where/how to write it (all picklable)."""

    scene: FrameScene | None  # None in ``FrameJobs.light``: names and flags only
    path: str
    attributes: dict
    depth: bool
    segment_ids: bool
    overwrite: bool
    thumb_factor: int | None
    compression: str
    keep_full: bool
    half: bool = False
    far_depth: float | None = None
    cryptomatte: bool = False
    layout: str = "standard"
    exr: bool = True
    png_path: str | None = None


@dataclasses.dataclass(frozen=True)
class FrameResult:
    """What a worker returns for one frame: the files written, the preview images it feeds, seconds per stage."""

    path: str | None  # the EXR (None when only a PNG is written)
    thumb: np.ndarray | None
    full: np.ndarray | None
    seconds: dict
    png_path: str | None = None

    @property
    def files(self) -> list[Path]:
        """The frame's files: its EXR and/or PNG."""
        return [Path(p) for p in (self.path, self.png_path) if p is not None]


class FrameJobs(Sequence):
    """The frame jobs of a render, made when asked for (``jobs[k]`` describes frame ``idx[k]``): setting up
    a 100,000-frame sweep takes no time before its first frame renders, and its scenes never all sit in
    memory. ``light(k)`` is job k without its scene (names and flags only), for what needs no pixels."""

    def __init__(self, motion, idx, per_frame, paths, width, height, floor, options, gif_step: int, *, depth,
                 segment_ids, overwrite, compression, preview, half=False, far_depth=None, cryptomatte=False,
                 layout="standard", owner=None):
        import walker

        self._motion, self._idx, self._per_frame, self._paths = motion, idx, per_frame, paths
        self._size, self._floor, self._options = (width, height), floor, options
        check_sizes(per_frame, width, height)
        reach = np.abs(np.asarray(motion.centers)[idx]).max(axis=(1, 2))  # every frame's, before any renders
        if np.any(~(reach <= MAX_COORDINATE_M)):
            k = int(np.argmax(~(reach <= MAX_COORDINATE_M)))
            raise ValueError(f"motion frame {idx[k]} lies {reach[k]:.3g} m from the origin; positions must be "
                             f"within {MAX_COORDINATE_M:g} m (walker.path.MAX_COORDINATE_M)")
        for k in _shot_ends(per_frame):  # each shot's options checked now, not when its frames come up
            self._scene(k)
        first = self._scene(0)
        self.width, self.height = first.camera.width, first.camera.height  # an explicit Camera's own size wins
        self._version = str(getattr(walker, "__version__", "unknown"))
        base = {"walker_version": self._version, "motion_frames": motion.n_frames}
        fps = frames_per_second(motion.times, (getattr(motion, "meta", None) or {}).get("fps"))
        base.update({} if fps is None else {"framesPerSecond": fps}, **({} if owner is None else {"owner": owner}))
        if segment_ids:
            base["segment_names"] = [*first.names, *(["floor"] if first.floor is not None else [])]
        self._base = base
        thumb = min(-(-self.width // GIF_MAX_WIDTH), self.height) if preview else None
        self._thumb, self._gif_step, self._mid, self._preview = thumb, gif_step, len(idx) // 2, preview
        self._flags = (depth, segment_ids, overwrite, compression, half, check_far_depth(far_depth), cryptomatte,
                       layout)

    def __len__(self) -> int:
        return len(self._idx)

    def _scene(self, k: int) -> FrameScene:
        return frame_scene(self._motion, self._idx[k], self._per_frame[k], *self._size, self._floor, self._options)

    def light(self, k: int, scene: FrameScene | None = None, attributes: dict | None = None) -> FrameJob:
        depth, segment_ids, overwrite, compression, half, far_depth, cryptomatte, layout = self._flags
        p, exr, png = self._paths[k]
        return FrameJob(scene, str(p), attributes or {}, depth, segment_ids, overwrite,
                    self._thumb if k % self._gif_step == 0 else None, compression, self._preview and k == self._mid,
                    half, far_depth, cryptomatte, layout, exr, None if png is None else str(png))

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        fs = self._scene(k)
        return self.light(k, fs, {**self._base, "frame": fs.frame, "time_s": float(fs.time_s), "view": fs.view,
                                  "comments": f"walker {self._version}: view {fs.view}, frame {fs.frame} of "
                                              f"{self._motion.n_frames}, t = {fs.time_s:.4f} s",
                                  **camera_attributes(fs.camera)})

    def subset(self, ks) -> "_Subset":
        """The jobs ``ks`` (indices into this sequence), still made when asked for."""
        return _Subset(self, list(ks))


class _Subset(Sequence):
    def __init__(self, jobs: FrameJobs, ks: list[int]):
        self._jobs, self._ks = jobs, ks

    def __len__(self) -> int:
        return len(self._ks)

    def __getitem__(self, i):
        return [self[j] for j in range(*i.indices(len(self)))] if isinstance(i, slice) else self._jobs[self._ks[i]]


def frame_scene(motion, frame: int, per_frame: tuple, width: int, height: int, floor: bool,
                options: dict) -> FrameScene:
    """The scene of motion frame ``frame`` as a render describes it: ``per_frame`` is its (view, shot options,
    label) from ``outputs.resolve_frames``; ``options`` the render's ``scene.describe`` options."""
    view, opts, label = per_frame
    fs = describe(motion, frame, view, width, height, floor, **{**options, **opts})
    return fs if label is None else dataclasses.replace(fs, view=label)


def _shot_ends(per_frame) -> list[int]:
    """The first and last index of each run of frames with one view, label and options (a sweep's shots;
    an orbit's azimuth changes every frame, its other options do not)."""
    ends, key0 = [], None
    for k, (v, opts, label) in enumerate(per_frame):
        key = (repr(v), label, tuple(sorted((name, repr(x)) for name, x in opts.items() if name != "azimuth_deg")))
        if key != key0:
            ends += [k - 1, k] if k else [k]
            key0 = key
    return sorted({k for k in ends + [len(per_frame) - 1] if k >= 0})


def check_sizes(per_frame, width: int, height: int) -> None:
    """ValueError unless every frame has one image size (an explicit Camera view has its own)."""
    sizes = sorted({(v.width, v.height) if isinstance(v, Camera) else (width, height) for v, _, _ in per_frame})
    if len(sizes) > 1:
        raise ValueError(f"all frames must have one image size, got {', '.join(f'{w}x{h}' for w, h in sizes)}: "
                         f"an explicit Camera view must match width x height = {width}x{height}")
