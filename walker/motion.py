"""The result of a walk: per-frame poses of the 16 ellipsoids, joint variables and body pose.

Frames as in the paper: {W} world (z up, floor z = 0), {B} body. Lengths in metres, angles in radians,
times in seconds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from .bvh import write_bvh
from .files import write_atomic
from .skeleton import JOINT_GROUPS, PARENTS, SEGMENTS
from .usd import write_usd

__all__ = ["SEGMENTS", "PARENTS", "JOINT_GROUPS", "Motion"]

def _rotation_check(R: np.ndarray) -> tuple[float, np.ndarray]:
    """(max |R^T R - I|, det R) for rotations (..., 3, 3), from the columns' dot products (cheap on many)."""
    m = np.ascontiguousarray(np.asarray(R, dtype=np.float64).reshape(-1, 9).T)  # rows: R00 R01 ... R22
    x, y, z = m[0::3], m[1::3], m[2::3]  # the three columns, each (3, N)
    err = max(float(np.abs(v).max()) for v in (
        (x * x).sum(0) - 1.0, (y * y).sum(0) - 1.0, (z * z).sum(0) - 1.0,
        (x * y).sum(0), (x * z).sum(0), (y * z).sum(0)))
    det = z[0] * (x[1] * y[2] - x[2] * y[1]) + z[1] * (x[2] * y[0] - x[0] * y[2]) + z[2] * (x[0] * y[1] - x[1] * y[0])
    return err, det


@dataclass(frozen=True, eq=False)
class Motion:
    """A sampled walking motion (a contract: rendering and export code read these fields).

    Attributes
    ----------
    times : (F,) seconds from the start of the walk.
    segments : the 16 ellipsoid names, in array order (``SEGMENTS``).
    centers : (F, 16, 3) ellipsoid centres in {W}, metres.
    semi_axes : (16, 3) or (F, 16, 3) semi-axes in metres, along the local axes.
    rotations : (F, 16, 3, 3); column k is the ellipsoid's k-th local axis in {W}.
    joints : mapping of ``JOINT_GROUPS`` names to (F, n) joint variables in radians.
    body : (F, 4, 4) pose of {B} in {W}.
    phase : mapping ``"right"``/``"left"`` to (F,) int leg-phase labels (see ``walker.gait.PHASES``).
    contact : mapping ``"right"``/``"left"`` to (F,) bool, foot on the floor.
    anchors : (16, 3) or None; the point where each segment joins its parent (``PARENTS``), in the
        segment's local ellipsoid coordinates, metres (the waist's is the {B} origin). Used by exports.
    meta : free-form scalars describing how the motion was made (speed, stature, cycle timing...).
    """

    times: np.ndarray
    segments: tuple[str, ...]
    centers: np.ndarray
    semi_axes: np.ndarray
    rotations: np.ndarray
    joints: Mapping[str, np.ndarray]
    body: np.ndarray
    phase: Mapping[str, np.ndarray]
    contact: Mapping[str, np.ndarray]
    anchors: np.ndarray | None = None
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        F = len(self.times)
        S = len(self.segments)
        if self.centers.shape != (F, S, 3):
            raise ValueError(f"centers must have shape ({F}, {S}, 3), got {self.centers.shape}")
        if self.semi_axes.shape not in ((S, 3), (F, S, 3)):
            raise ValueError(f"semi_axes must have shape ({S}, 3) or ({F}, {S}, 3), got {self.semi_axes.shape}")
        if self.rotations.shape != (F, S, 3, 3):
            raise ValueError(f"rotations must have shape ({F}, {S}, 3, 3), got {self.rotations.shape}")
        if self.body.shape != (F, 4, 4):
            raise ValueError(f"body must have shape ({F}, 4, 4), got {self.body.shape}")
        if self.rotations.size:
            err, det = _rotation_check(self.rotations)
            if not err <= 1e-6 or np.any(det <= 0):
                raise ValueError("rotations must be rotation matrices (orthonormal columns, det +1); "
                                 f"max |R^T R - I| = {err:.3g}")
        if not np.all(np.isfinite(self.centers)) or not np.all(self.semi_axes > 0):
            raise ValueError("centers must be finite and semi_axes positive (metres)")

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return len(self.times)

    def frame_semi_axes(self, frame: int) -> np.ndarray:
        """(16, 3) semi-axes at ``frame``, metres."""
        return self.semi_axes if self.semi_axes.ndim == 2 else self.semi_axes[frame]

    def save(self, path, *, overwrite: bool = False) -> Path:
        """Write the motion to ``path`` as an uncompressed ``.npz`` archive (no pickles).

        Arrays are stored as they are (dtypes kept); ``meta`` as JSON text, so its values must be
        JSON-serialisable (NumPy scalars and arrays are converted to Python numbers and lists). The file is
        written to a temporary file in the same folder, then moved into place, so it is never half-written.

        Raises
        ------
        FileExistsError
            ``path`` exists and ``overwrite`` is False.
        ValueError
            A ``meta`` value cannot be stored as JSON, or ``path`` is not a regular file (a device, FIFO or
            link is never replaced).
        FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError
            As ``walker.files.check_target``: no folder, not a folder, a folder at ``path``, not writable.
        """
        arrays: dict[str, np.ndarray] = {
            "format": np.array(_FORMAT),
            "times": np.asarray(self.times),
            "segments": np.array(list(self.segments), dtype=str),
            "centers": np.asarray(self.centers),
            "semi_axes": np.asarray(self.semi_axes),
            "rotations": np.asarray(self.rotations),
            "body": np.asarray(self.body),
        }
        if self.anchors is not None:
            arrays["anchors"] = np.asarray(self.anchors)
        layout = {}
        for group in _MAPPINGS:
            mapping = getattr(self, group)
            layout[group] = [str(k) for k in mapping]
            for key, value in mapping.items():
                arrays[f"{group}.{key}"] = np.asarray(value)
        arrays["layout_json"] = np.array(json.dumps(layout))
        arrays["meta_json"] = np.array(_meta_to_json(self.meta))
        for name, arr in arrays.items():
            if arr.dtype == object:
                raise ValueError(f"Motion.{name.split('.')[0]} must hold numeric or string arrays, "
                                 f"got an object array for {name!r}")
        return write_atomic(path, lambda f: np.savez(f, **arrays), overwrite=overwrite)

    @classmethod
    def load(cls, path) -> "Motion":
        """Read a motion written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            ``path`` does not exist.
        ValueError
            The file is not a walker motion archive, or a key is missing (the message names it), or the
            arrays do not have the shapes of the Motion contract.
        """
        try:
            npz = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ValueError(f"path {str(path)!r} is not a readable .npz motion file: {exc}") from exc
        with npz:
            try:
                data = {k: npz[k] for k in npz.files}
            except (OSError, ValueError) as exc:
                raise ValueError(f"motion file {str(path)!r} holds unreadable arrays: {exc}") from exc

        def need(key: str) -> np.ndarray:
            if key not in data:
                raise ValueError(f"motion file {str(path)!r} is missing key {key!r}")
            return data[key]

        fmt = str(need("format"))
        if fmt != _FORMAT:
            raise ValueError(f"motion file {str(path)!r} has format {fmt!r}, expected {_FORMAT!r}")
        try:
            layout = json.loads(str(need("layout_json")))
            meta = json.loads(str(need("meta_json")))
        except json.JSONDecodeError as exc:
            raise ValueError(f"motion file {str(path)!r} has corrupt JSON: {exc}") from exc
        if not isinstance(layout, dict) or not isinstance(meta, dict):
            raise ValueError(f"motion file {str(path)!r}: layout_json and meta_json must hold JSON objects")
        mappings = {}
        for group in _MAPPINGS:
            if group not in layout:
                raise ValueError(f"motion file {str(path)!r} is missing key {group!r} in layout_json")
            mappings[group] = {k: need(f"{group}.{k}") for k in layout[group]}
        return cls(
            times=need("times"),
            segments=tuple(str(s) for s in need("segments")),
            centers=need("centers"),
            semi_axes=need("semi_axes"),
            rotations=need("rotations"),
            joints=mappings["joints"],
            body=need("body"),
            phase=mappings["phase"],
            contact=mappings["contact"],
            anchors=data.get("anchors"),
            meta=meta,
        )

    def to_bvh(self, path, *, overwrite: bool = False, unit: str = "m", up: str = "y",
               euler_order: str = "auto", parents=None, frame_time_s: float | None = None) -> Path:
        """Write the motion as a BVH file (Biovision hierarchy) that Blender imports.

        See :func:`walker.bvh.write_bvh` for the skeleton, channels, units and axis conventions.
        """
        return write_bvh(self, path, overwrite=overwrite, unit=unit, up=up, euler_order=euler_order,
                         parents=parents, frame_time_s=frame_time_s)

    def to_usd(self, path, *, overwrite: bool = False, up: str = "z", floor: bool = True, camera=None,
               colors=None, fps: float | None = None) -> Path:
        """Write the motion as a USD stage (``.usda``, ``.usdc`` or ``.usd``): 16 animated ellipsoids, the floor.

        See :func:`walker.usd.write_usd` for the prims, time codes, units and axes; needs
        ``pip install "walker[usd]"``.
        """
        return write_usd(self, path, overwrite=overwrite, up=up, floor=floor, camera=camera, colors=colors,
                         fps=fps)


#: Format tag stored in every saved motion; bump on incompatible layout changes.
_FORMAT = "walker.Motion/1"
_MAPPINGS = ("joints", "phase", "contact")


def _meta_to_json(meta: Mapping[str, object]) -> str:
    def default(obj):
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        raise TypeError(type(obj).__name__)

    try:
        return json.dumps(dict(meta), default=default)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"meta values must be JSON-serialisable (numbers, strings, lists, dicts), "
                         f"got {exc}") from exc
