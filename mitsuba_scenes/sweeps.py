"""Scripted camera sweeps: a list of shots, each a held view or an orbit around the walker.

A :class:`Sweep` covers consecutive frames of a rendered sequence: shot 1 takes the first ``frames`` frames,
shot 2 the next ones, and so on; the last shot may leave ``frames`` unset to take all the remaining frames.
The walk keeps moving during every shot. Sweeps are written in Python or in a TOML file::

    name = "tour"
    [[shots]]
    kind = "view"          # a named view ("45", "side", "front") or an explicit camera, held
    view = "45"
    frames = 40
    track = true           # the camera follows the walker; false = fixed, framing the whole walk
    [[shots]]
    kind = "orbit"         # azimuth from -> to (degrees from the walking direction toward the walker's right)
    azimuth_from_deg = 45
    azimuth_to_deg = 90
    elevation_deg = 15
    distance_m = 5.0       # optional; default: the figure fills 60 % of the image height
    frames = 30
    [[shots]]
    kind = "view"
    camera = { eye = [6, -4, 2], target = [2, 0, 0.9], up = [0, 0, 1], fov_deg = 40 }   # frames unset: the rest

Built-in sweeps (TOML files in ``mitsuba_scenes/sweeps/``): "45" and "side", the fixed-camera sequences of
the paper's Figures 11 and 12. Angles in degrees, distances in metres, {W} z up.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from walker.validation import check_int, check_range

from .cameras import VIEWS, Camera, check_options

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = ["ViewShot", "OrbitShot", "Sweep", "FrameView", "BUILTIN_SWEEPS", "builtin_sweep", "load_sweep",
           "sweep_from_dict"]

_SWEEP_DIR = Path(__file__).with_name("sweeps")

#: Names of the built-in sweeps, each a TOML file ``mitsuba_scenes/sweeps/<name>.toml``.
BUILTIN_SWEEPS: tuple[str, ...] = ("45", "side")

#: describe() camera options a view shot may set.
_VIEW_OPTIONS = ("track", "distance_m", "fov_deg", "azimuth_deg", "elevation_deg", "fill")


def _frames(value, name: str) -> int | None:
    return None if value is None else check_int(value, 1, name)


def _check_view(view, name: str):
    """A view name (str), a scene.Camera, or an (eye, target, up, fov_deg) tuple, checked cheaply."""
    if isinstance(view, Camera):
        return view
    if isinstance(view, str):
        if view not in VIEWS:
            raise ValueError(f"{name} must be one of {', '.join(repr(v) for v in VIEWS)} or an explicit camera, "
                             f"got {view!r}")
        return view
    if isinstance(view, (tuple, list)) and len(view) == 4:
        eye, target, up, fov = view
        Camera(eye, target, up, fov, 2, 2)  # validates the geometry now, not mid-render
        return (tuple(float(v) for v in np.asarray(eye, float).ravel()),
                tuple(float(v) for v in np.asarray(target, float).ravel()),
                tuple(float(v) for v in np.asarray(up, float).ravel()), float(fov))
    raise ValueError(f"{name} must be a view name, a Camera or a tuple (eye, target, up, fov_deg), got {view!r}")


@dataclass(frozen=True)
class ViewShot:
    """A view held for ``frames`` frames.

    Attributes
    ----------
    view : a view name ("45", "side", "front"), a ``scene.Camera`` or ``(eye, target, up, fov_deg)``.
    frames : frame count >= 1, or None for "all remaining frames" (last shot only).
    options : ``scene.describe`` camera options for a named view: track, distance_m, fov_deg, azimuth_deg,
        elevation_deg, fill.
    """

    view: object = "45"
    frames: int | None = None
    options: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "view", _check_view(self.view, "view"))
        object.__setattr__(self, "frames", _frames(self.frames, "frames"))
        if not isinstance(self.options, Mapping):
            raise ValueError(f"options must be a mapping of camera options, got {type(self.options).__name__}")
        opts = dict(self.options)
        unknown = sorted(set(opts) - set(_VIEW_OPTIONS))
        if unknown:
            raise ValueError(f"options has unknown key(s) {unknown}; allowed: {', '.join(_VIEW_OPTIONS)}")
        if opts and not isinstance(self.view, str):
            raise ValueError(f"options {sorted(opts)} only apply to a named view, not an explicit camera")
        if "track" in opts and not isinstance(opts["track"], bool):
            raise ValueError(f"track must be true or false, got {opts['track']!r}")
        check_options(opts)
        object.__setattr__(self, "options", MappingProxyType(opts))

    def views(self, n: int) -> list[FrameView]:
        """The per-frame views of this shot over ``n`` frames."""
        label = self.view if isinstance(self.view, str) else "custom"
        return [FrameView(self.view, self.options, label)] * n


@dataclass(frozen=True)
class OrbitShot:
    """An orbit around the walker: azimuth from ``azimuth_from_deg`` to ``azimuth_to_deg`` (both included).

    Attributes
    ----------
    azimuth_from_deg, azimuth_to_deg : degrees in [-360, 360] from the walking direction toward the walker's
        right, as ``cameras.VIEWS`` (0 = from ahead, 90 = from the right side, as the "side" view, 180 = from
        behind).
    elevation_deg : degrees in [-89, 89] above the horizontal through the target (half the figure height).
    distance_m : eye-target distance in metres, or None for the default framing (figure fills 60 % of the
        image height).
    frames : frame count >= 1, or None for "all remaining frames" (last shot only).
    track : the target follows the walker (True) or stays at the middle of the walk (False).
    fov_deg : horizontal field of view, degrees, or None for the default.
    """

    azimuth_from_deg: float
    azimuth_to_deg: float
    elevation_deg: float = 15.0
    distance_m: float | None = None
    frames: int | None = None
    track: bool = True
    fov_deg: float | None = None

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "azimuth_from_deg", check_range(self.azimuth_from_deg, -360, 360, "azimuth_from_deg",
                                                   unit="degrees"))
        set_(self, "azimuth_to_deg", check_range(self.azimuth_to_deg, -360, 360, "azimuth_to_deg",
                                                 unit="degrees"))
        set_(self, "elevation_deg", check_range(self.elevation_deg, -89, 89, "elevation_deg", unit="degrees"))
        if self.distance_m is not None:
            set_(self, "distance_m", check_range(self.distance_m, 0.0, 1e5, "distance_m", unit="m",
                                                 lo_open=True))
        if self.fov_deg is not None:
            set_(self, "fov_deg", check_range(self.fov_deg, 0.0, 180.0, "fov_deg", unit="degrees",
                                              lo_open=True, hi_open=True))
        set_(self, "frames", _frames(self.frames, "frames"))
        if not isinstance(self.track, bool):
            raise ValueError(f"track must be true or false, got {self.track!r}")

    def azimuths_deg(self, n: int) -> np.ndarray:
        """(n,) azimuths in degrees, evenly spaced from ``azimuth_from_deg`` to ``azimuth_to_deg``."""
        if n == 1:
            return np.array([self.azimuth_from_deg])
        return np.linspace(self.azimuth_from_deg, self.azimuth_to_deg, n)

    def views(self, n: int) -> list[FrameView]:
        """The per-frame views of this shot over ``n`` frames (the named view "45" with azimuth overridden)."""
        base = {"track": self.track, "elevation_deg": self.elevation_deg}
        if self.distance_m is not None:
            base["distance_m"] = self.distance_m
        if self.fov_deg is not None:
            base["fov_deg"] = self.fov_deg
        return [FrameView("45", MappingProxyType({**base, "azimuth_deg": float(az)}), "orbit")
                for az in self.azimuths_deg(n)]


@dataclass(frozen=True)
class FrameView:
    """The view of one frame of a sweep: ``scene.describe(motion, f, view=view, **options)``; ``label``
    is the view name written into the EXR header ("45", "side", "front", "orbit" or "custom")."""

    view: object
    options: Mapping[str, object]
    label: str


@dataclass(frozen=True)
class Sweep:
    """A scripted sweep: shots played one after the other.

    Attributes
    ----------
    shots : one or more ``ViewShot`` / ``OrbitShot``; only the last may have ``frames=None``.
    name : a label for messages and file headers.
    """

    shots: tuple
    name: str = "sweep"

    def __post_init__(self):
        if isinstance(self.shots, (str, bytes)) or not hasattr(self.shots, "__iter__"):
            raise ValueError(f"shots must be a sequence of ViewShot / OrbitShot, got {type(self.shots).__name__}")
        shots = tuple(self.shots)
        if not shots:
            raise ValueError("shots must hold at least one shot, got none")
        for k, s in enumerate(shots):
            if not isinstance(s, (ViewShot, OrbitShot)):
                raise ValueError(f"shots[{k}] must be a ViewShot or OrbitShot, got {type(s).__name__}")
            if s.frames is None and k != len(shots) - 1:
                raise ValueError(f"shots[{k}].frames must be set: only the last shot may take the remaining "
                                 "frames (frames unset)")
        object.__setattr__(self, "shots", shots)
        object.__setattr__(self, "name", str(self.name))

    @property
    def fixed_frames(self) -> int:
        """Frames taken by the shots with a set frame count."""
        return sum(s.frames for s in self.shots if s.frames is not None)

    @property
    def open_ended(self) -> bool:
        """True if the last shot takes all the remaining frames."""
        return self.shots[-1].frames is None

    def n_frames(self, available: int) -> int:
        """Number of frames the sweep renders when ``available`` frames can be shown.

        Raises ValueError if the shots need more frames than ``available`` (or leave none for an open last shot).
        """
        need = self.fixed_frames + (1 if self.open_ended else 0)
        if need > available:
            raise ValueError(f"sweep {self.name!r} needs {need} frames but only {available} are available "
                             "(make the walk longer or the shots shorter)")
        return available if self.open_ended else self.fixed_frames

    def frame_views(self, available: int) -> list[FrameView]:
        """The view of each of the ``n_frames(available)`` frames, in order."""
        n = self.n_frames(available)
        out: list[FrameView] = []
        for s in self.shots:
            out.extend(s.views(s.frames if s.frames is not None else n - len(out)))
        return out


_SHOT_KEYS = {
    "view": ("kind", "view", "camera", "frames") + _VIEW_OPTIONS,
    "orbit": ("kind", "azimuth_from_deg", "azimuth_to_deg", "elevation_deg", "distance_m", "frames", "track",
              "fov_deg"),
}
_CAMERA_KEYS = ("eye", "target", "up", "fov_deg")


def _shot_from_dict(d, where: str):
    if not isinstance(d, Mapping):
        raise ValueError(f"{where} must be a table, got {type(d).__name__}")
    kind = d.get("kind")
    if kind not in _SHOT_KEYS:
        raise ValueError(f"{where}.kind must be one of 'view', 'orbit', got {kind!r}")
    unknown = sorted(set(d) - set(_SHOT_KEYS[kind]))
    if unknown:
        raise ValueError(f"{where} has unknown key(s) {unknown} for kind {kind!r}; allowed: "
                         f"{', '.join(_SHOT_KEYS[kind])}")
    try:
        if kind == "orbit":
            for key in ("azimuth_from_deg", "azimuth_to_deg"):
                if key not in d:
                    raise ValueError(f"{key} is required for kind 'orbit'")
            return OrbitShot(**{k: v for k, v in d.items() if k != "kind"})
        if ("view" in d) == ("camera" in d):
            raise ValueError("give exactly one of 'view' (a name) or 'camera' (a table eye, target, up, fov_deg)")
        if "camera" in d:
            cam = d["camera"]
            if not isinstance(cam, Mapping) or sorted(cam) != sorted(_CAMERA_KEYS):
                got = sorted(cam) if isinstance(cam, Mapping) else type(cam).__name__
                raise ValueError(f"camera must be a table with exactly the keys {', '.join(_CAMERA_KEYS)}, "
                                 f"got {got}")
            view = tuple(cam[k] for k in _CAMERA_KEYS)
        else:
            view = d["view"]
        opts = {k: d[k] for k in _VIEW_OPTIONS if k in d}
        return ViewShot(view=view, frames=d.get("frames"), options=opts)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def sweep_from_dict(data: Mapping, name: str = "sweep") -> Sweep:
    """A :class:`Sweep` from parsed TOML: keys ``name`` (optional), ``description`` (optional), ``shots``.

    Raises ValueError naming the offending key and the allowed values.
    """
    if not isinstance(data, Mapping):
        raise ValueError(f"a sweep must be a table, got {type(data).__name__}")
    unknown = sorted(set(data) - {"name", "description", "shots"})
    if unknown:
        raise ValueError(f"sweep has unknown top-level key(s) {unknown}; allowed: name, description, shots")
    shots = data.get("shots")
    if not isinstance(shots, list) or not shots:
        raise ValueError("shots must be a non-empty array of tables ([[shots]] in TOML)")
    return Sweep(tuple(_shot_from_dict(s, f"shots[{k}]") for k, s in enumerate(shots)),
                 name=str(data.get("name", name)))


def load_sweep(source) -> Sweep:
    """Load a sweep: a built-in name (``BUILTIN_SWEEPS``) or the path of a TOML file.

    Raises
    ------
    FileNotFoundError if the file does not exist; ValueError for invalid TOML or content (naming the key).
    """
    if isinstance(source, str) and source in BUILTIN_SWEEPS:
        return builtin_sweep(source)
    if not isinstance(source, (str, os.PathLike)):
        raise ValueError(f"source must be a built-in sweep name ({', '.join(BUILTIN_SWEEPS)}) or the path of a TOML "
                         f"file, got {type(source).__name__}")
    path = Path(source)
    if not path.is_file():
        raise FileNotFoundError(f"no sweep file at {str(path)!r} (built-in sweeps: {', '.join(BUILTIN_SWEEPS)})")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not UTF-8 text, as TOML must be ({exc.reason} at byte {exc.start})") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise ValueError(f"{str(path)!r} nests arrays or tables too deeply to be a sweep (a sweep needs 3 levels)") from None
    try:
        return sweep_from_dict(data, name=path.stem)
    except ValueError as exc:
        raise ValueError(f"{str(path)!r}: {exc}") from None


def builtin_sweep(name: str) -> Sweep:
    """A built-in sweep by name: "45" (Fig. 11) or "side" (Fig. 12)."""
    if name not in BUILTIN_SWEEPS:
        raise ValueError(f"name must be one of {', '.join(repr(n) for n in BUILTIN_SWEEPS)}, got {name!r}")
    data = tomllib.loads((_SWEEP_DIR / f"{name}.toml").read_text(encoding="utf-8"))
    return sweep_from_dict(data, name=name)

