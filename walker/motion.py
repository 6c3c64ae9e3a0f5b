"""The result of a walk: per-frame poses of the 16 ellipsoids, joint variables and body pose.

Frames as in the paper: {W} world (z up, floor z = 0), {B} body. Lengths in metres, angles in radians,
times in seconds.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ._contract import JOINT_SIZES, SIDES, check_motion
from ._npz import MAX_TOTAL_BYTES, NpzReader
from .bvh import write_bvh
from .files import write_atomic
from .skeleton import JOINT_GROUPS, PARENTS, SEGMENTS, require_motion
from .usd import write_usd

__all__ = ["SEGMENTS", "PARENTS", "JOINT_GROUPS", "Motion", "require_motion"]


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

    Construction checks the contract (``walker._contract``): the shapes above with F >= 1 frames and any
    number S >= 1 of distinct segments, real dtypes, finite values, strictly increasing times, proper
    rotations, rigid body poses, positive semi-axes, 6 or 3 variables a joint group, phase labels 0..3, bool
    contacts; anything else is a ValueError naming the field and the first offending frame.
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
        check_motion(self)  # walker._contract: shapes, dtypes, finiteness, monotone times, rotations, ...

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
            The arrays exceed ``walker._npz.MAX_TOTAL_BYTES`` (1 GiB, about 500,000 frames: :meth:`load`
            would refuse the file), a ``meta`` value cannot be stored as JSON, or ``meta`` would not load again (JSON of more than
            2**20 characters or nested deeper than 32), or ``path`` is not a regular file (a device, FIFO or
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
        size = sum(arr.nbytes + 128 for arr in arrays.values())  # + each .npy header
        if size > MAX_TOTAL_BYTES:
            raise ValueError(f"motion of {self.n_frames} frames takes {size / 2**30:.2f} GiB, more than the "
                             f"{MAX_TOTAL_BYTES / 2**30:.0f} GiB that Motion.load reads (walker._npz.MAX_TOTAL_BYTES): "
                             "save fewer frames (e.g. a lower fps or fewer steps)")
        return write_atomic(path, lambda f: np.savez(f, **arrays), overwrite=overwrite)

    @classmethod
    def load(cls, path) -> "Motion":
        """Read a motion written by :meth:`save`, trusting nothing in the file.

        The archive is opened by ``walker._npz.NpzReader``: before anything is decompressed the members'
        declared sizes must total at most 1 GiB and 1000 times the file's size, and each ``.npy`` header's
        dtype (plain numbers or strings, never objects) and shape must match the member's size and the
        Motion contract; data is read in chunks up to the declared size. ``layout_json`` and ``meta_json``
        must be JSON objects of at most 2**20 characters nested at most 32 deep. The arrays then pass
        ``Motion.__post_init__`` (``walker._contract``: finite values, strictly increasing times, proper
        rotations, rigid body poses, positive semi-axes, joint counts, phase labels).

        Raises
        ------
        FileNotFoundError, IsADirectoryError, PermissionError
            ``path`` does not exist, is a folder, or cannot be read.
        ValueError
            Anything else: ``"<path> is not a saved walker.Motion (<reason>)"``, the reason naming the key
            or field (``missing key 'times'``, ``motion.times must be strictly increasing, ...``), for an
            empty, truncated or corrupt file, a file of another kind, a zip bomb, or a contract violation.
        """
        if not isinstance(path, (str, os.PathLike)) or "\0" in str(os.fspath(path)) or not str(os.fspath(path)).strip():
            raise ValueError(f"path must be a file name (str or os.PathLike), got {path!r}")  # an int: a descriptor
        with NpzReader(path, "walker.Motion") as npz:
            fields = _read_fields(npz)
        try:
            return cls(**fields)
        except ValueError as exc:
            raise ValueError(npz.refuse(str(exc))) from exc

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


#: Bounds of the JSON members: characters and nesting depth (a walk's meta is about 1,000 characters, 2 deep).
_MAX_JSON_CHARS = 1 << 20
_MAX_JSON_DEPTH = 32
#: The kinds of dtype each member may hold: real numbers, integers, bools, strings.
_REAL, _INT, _BOOL, _TEXT = "fiu", "iu", "b", "U"
_KINDS = {_REAL: "real numbers (a float or integer dtype)", _INT: "integers", _BOOL: "bools", _TEXT: "text"}


def _meta_to_json(meta: Mapping[str, object]) -> str:
    def default(obj):
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
        raise TypeError(type(obj).__name__)

    try:
        text = json.dumps(dict(meta), default=default)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"meta values must be JSON-serialisable (numbers, strings, lists, dicts), "
                         f"got {exc}") from exc
    problem = _json_problem(text, json.loads(text))
    if problem:
        raise ValueError(f"meta must be loadable again: {problem}")
    return text


def _json_problem(text: str, value) -> str | None:
    """Why ``value`` (parsed from ``text``) is refused in a motion file, or None."""
    if len(text) > _MAX_JSON_CHARS:
        return f"its JSON text has {len(text)} characters, at most {_MAX_JSON_CHARS}"
    stack = [(value, 1)]
    while stack:
        v, depth = stack.pop()
        if isinstance(v, (dict, list)):
            if depth > _MAX_JSON_DEPTH:
                return f"its JSON nests deeper than {_MAX_JSON_DEPTH} levels"
            stack.extend((w, depth + 1) for w in (v.values() if isinstance(v, dict) else v))
    return None


def _expect(npz: NpzReader, name: str, shapes, kinds: str, max_items: int | None = None):
    """A header check for ``NpzReader.read``: dtype kind in ``kinds``, shape in ``shapes`` (None: any 1-D),
    at most ``max_items`` characters a string."""
    label = f"member {name!r}" if name in ("format", "layout_json", "meta_json") else f"motion.{name}"

    def check(shape: tuple[int, ...], dtype: np.dtype) -> None:
        if dtype.kind not in kinds:
            raise ValueError(npz.refuse(f"{label} must hold {_KINDS[kinds]}, got dtype {dtype}"))
        if (shape not in shapes) if shapes is not None else len(shape) != 1:
            want = " or ".join(str(s) for s in shapes) if shapes is not None else "(n,)"
            raise ValueError(npz.refuse(f"{label} must have shape {want}, got {shape}"))
        if max_items is not None and dtype.itemsize > 4 * max_items:
            raise ValueError(npz.refuse(f"{name} holds strings of {dtype.itemsize // 4} characters, "
                                        f"at most {max_items}"))
    return check


def _need(npz: NpzReader, key: str, check) -> np.ndarray:
    if key not in npz.members:
        raise ValueError(npz.refuse(f"missing key {key!r}"))
    return npz.read(key, check)


def _json_member(npz: NpzReader, key: str) -> dict:
    text = str(_need(npz, key, _expect(npz, key, ((),), _TEXT, _MAX_JSON_CHARS)).item())
    try:
        value = json.loads(text)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, over-long integers, deep nesting
        raise ValueError(npz.refuse(f"{key} is not valid JSON: {exc}")) from exc
    if not isinstance(value, dict):
        raise ValueError(npz.refuse(f"{key} must hold a JSON object, got {type(value).__name__}"))
    problem = _json_problem(text, value)
    if problem:
        raise ValueError(npz.refuse(f"{key}: {problem}"))
    return value


def _layout(npz: NpzReader) -> dict[str, list[str]]:
    """The mapping keys of ``layout_json``, checked against the contract and the archive's members."""
    layout = _json_member(npz, "layout_json")
    allowed = {"joints": JOINT_GROUPS, "phase": SIDES, "contact": SIDES}
    for group in _MAPPINGS:
        if group not in layout:
            raise ValueError(npz.refuse(f"missing key {group!r} in layout_json"))
        keys = layout[group]
        if not isinstance(keys, list) or len(set(map(str, keys))) != len(keys) or \
                any(k not in allowed[group] for k in keys):
            raise ValueError(npz.refuse(f"layout_json[{group!r}] must list distinct names among "
                                        f"{', '.join(allowed[group])}, got {keys!r}"))
    extra = set(layout) - set(_MAPPINGS)
    if extra:
        raise ValueError(npz.refuse(f"layout_json has unknown keys {sorted(extra)}"))
    known = {"format", "times", "segments", "centers", "semi_axes", "rotations", "body", "anchors",
             "layout_json", "meta_json"} | {f"{g}.{k}" for g in _MAPPINGS for k in layout[g]}
    unknown = sorted(set(npz.members) - known)
    if unknown:
        raise ValueError(npz.refuse(f"unexpected arrays {unknown}"))
    return layout


def _read_fields(npz: NpzReader) -> dict:
    """The keyword arguments of ``Motion`` read from ``npz``, each header checked before its data is read."""
    fmt = str(_need(npz, "format", _expect(npz, "format", ((),), _TEXT, 64)).item())
    if fmt != _FORMAT:
        raise ValueError(npz.refuse(f"format {fmt!r}, expected {_FORMAT!r}"))
    layout = _layout(npz)
    meta = _json_member(npz, "meta_json")
    times = _need(npz, "times", _expect(npz, "times", None, _REAL))
    segments = _need(npz, "segments", _expect(npz, "segments", None, _TEXT, 256))
    F, S = len(times), len(segments)
    real = {"centers": ((F, S, 3),), "semi_axes": ((S, 3), (F, S, 3)), "rotations": ((F, S, 3, 3),),
            "body": ((F, 4, 4),), "anchors": ((S, 3),)}
    arrays = {k: _need(npz, k, _expect(npz, k, v, _REAL)) for k, v in real.items()
              if k != "anchors" or k in npz.members}
    mappings = {}
    for group, kinds in (("joints", _REAL), ("phase", _INT), ("contact", _BOOL)):
        mappings[group] = {k: _need(npz, f"{group}.{k}", _expect(
            npz, f"{group}[{k!r}]", ((F, JOINT_SIZES[k]) if group == "joints" else (F,),), kinds))
            for k in layout[group]}
    anchors = arrays.pop("anchors", None)
    return dict(times=times, segments=tuple(str(s) for s in segments), **arrays, **mappings, anchors=anchors,
                meta=meta)
