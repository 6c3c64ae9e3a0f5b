"""Renderer-neutral description of one frame of a walk: camera, ellipsoids, light, floor (NumPy only).

Data flows one way: ``walker.Motion`` -> :func:`describe` -> :class:`FrameScene` -> either
``mitsuba_scenes.mitsuba.scene_dict_from`` or ``mitsuba_scenes.reference.render``. Everything here is
float64 NumPy, so a :class:`FrameScene` pickles to a few KB and can be shipped to worker processes.

Frames as in the paper: {W} world (z up, floor z = 0), {B} body. Lengths in metres, angles in degrees where
the name says ``_deg``, times in seconds. The camera is the pinhole of Section 5 (one ray per pixel centre)
with the single point light at the eye; its pixel -> ray mapping is Mitsuba's ``perspective`` sensor
(src/sensors/perspective.cpp; checked against Mitsuba in ``tests/test_render_regression.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from walker.motion import Motion
from walker.path import MAX_COORDINATE_M
from walker.validation import check_int, check_range, check_shape, check_vector3

from . import cameras
from .cameras import MAX_IMAGE_SIDE, Camera

__all__ = ["Floor", "FrameScene", "DEFAULT_COLORS", "FLOOR_COLOR", "OPTIONS", "describe"]

_SKIN = (0.61, 0.38, 0.27)
_SHIRT = (0.12, 0.26, 0.55)
_TROUSERS = (0.20, 0.21, 0.26)
_SHOES = (0.07, 0.05, 0.04)

#: Diffuse albedo per segment, linear RGB in (0, 1): skin for head, forearms and hands, a shirt on the
#: trunk and upper arms, trousers on the waist and legs, dark shoes.
DEFAULT_COLORS: Mapping[str, tuple[float, float, float]] = MappingProxyType({
    "head": _SKIN, "chest": _SHIRT, "back": _SHIRT, "waist": _TROUSERS,
    "right_upper_arm": _SHIRT, "right_forearm": _SKIN, "right_hand": _SKIN,
    "left_upper_arm": _SHIRT, "left_forearm": _SKIN, "left_hand": _SKIN,
    "right_thigh": _TROUSERS, "right_shank": _TROUSERS, "right_foot": _SHOES,
    "left_thigh": _TROUSERS, "left_shank": _TROUSERS, "left_foot": _SHOES,
})

#: Diffuse albedo of the floor, linear RGB.
FLOOR_COLOR: tuple[float, float, float] = (0.45, 0.45, 0.42)

#: Albedo used for a segment name missing from ``DEFAULT_COLORS`` (a Motion with other segments).
_FALLBACK_COLOR = (0.5, 0.5, 0.5)



def _rgb(x, name: str, *, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """An RGB triple (a scalar means grey) as float64 (3,) with values in [lo, hi]."""
    if isinstance(x, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be an RGB triple (or a scalar) with values in [{lo:g}, {hi:g}], got {x!r}")
    try:
        arr = np.broadcast_to(np.asarray(x, dtype=np.float64), (3,)).copy()
    except (TypeError, ValueError):
        arr = None
    if arr is None or not np.all(np.isfinite(arr)) or np.any(arr < lo) or np.any(arr > hi):
        raise ValueError(f"{name} must be an RGB triple (or a scalar) with values in [{lo:g}, {hi:g}], got {x!r}")
    return arr


@dataclass(frozen=True, eq=False)
class Floor:
    """A square diffuse floor at z = 0 in {W}: |x - cx| <= half_size_m, |y - cy| <= half_size_m, normal +z."""

    half_size_m: float
    center: np.ndarray
    color: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "half_size_m", check_range(self.half_size_m, 0.0, 1e6, "half_size_m", unit="m",
                                                            lo_open=True))
        c = check_vector3(self.center, "center")
        if c[2] != 0.0:
            raise ValueError(f"center must lie on the floor z = 0, got z = {c[2]!r}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "color", _rgb(self.color, "color"))


@dataclass(frozen=True, eq=False)
class FrameScene:
    """One frame as renderer-neutral data (float64 NumPy; picklable).

    Attributes
    ----------
    names : N segment names (``walker.SEGMENTS`` order); segment id k in images means ``names[k]``.
    centers : (N, 3) ellipsoid centres in {W}, metres.
    semi_axes : (N, 3) semi-axes in metres, along the local axes, > 0.
    rotations : (N, 3, 3); column k is the k-th local axis in {W}. The ellipsoid is
        {c + R diag(a) u : |u| = 1}.
    colors : (N, 3) diffuse albedo, linear RGB in [0, 1].
    camera : :class:`Camera`.
    light_position : (3,) metres in {W} (the camera eye, Section 5).
    light_intensity : (3,) radiant intensity, W/sr per RGB channel (radiance L = albedo/pi * I * cos / r^2).
    floor : :class:`Floor` or None. Its segment id in images is N.
    frame : frame index in the motion; time_s : its time in seconds; view : the view name ("45", "side",
        "front" or "custom").
    """

    names: tuple[str, ...]
    centers: np.ndarray
    semi_axes: np.ndarray
    rotations: np.ndarray
    colors: np.ndarray
    camera: Camera
    light_position: np.ndarray
    light_intensity: np.ndarray
    floor: Floor | None = None
    frame: int = 0
    time_s: float = 0.0
    view: str = "custom"

    def __post_init__(self):
        set_ = object.__setattr__
        names = tuple(str(n) for n in self.names)
        n = len(names)
        if n < 1 or len(set(names)) != n:
            raise ValueError(f"names must be a non-empty tuple of distinct segment names, got {self.names!r}")
        set_(self, "names", names)
        for field, trailing in (("centers", (n, 3)), ("semi_axes", (n, 3)), ("rotations", (n, 3, 3)),
                                ("colors", (n, 3))):
            arr = check_shape(getattr(self, field), trailing[1:], field)
            if arr.shape != trailing:
                raise ValueError(f"{field} must have shape {trailing}, got {arr.shape}")
            set_(self, field, np.array(arr, dtype=np.float64))
        if not (np.all(np.isfinite(self.centers)) and np.all(np.isfinite(self.rotations))
                and np.all(np.isfinite(self.semi_axes))):
            raise ValueError("centers, rotations and semi_axes must be finite")
        if np.any(self.semi_axes <= 0.0):
            raise ValueError("semi_axes must be > 0 metres")
        R = self.rotations
        if (np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max() > 1e-6
                or np.any(np.linalg.det(R) < 0.0)):
            raise ValueError("rotations must be proper rotations (orthonormal, det +1; scale goes in semi_axes)")
        if np.any(self.colors < 0.0) or np.any(self.colors > 1.0):
            raise ValueError("colors must be linear RGB albedos in [0, 1]")
        if not isinstance(self.camera, Camera):
            raise ValueError(f"camera must be a Camera, got {type(self.camera).__name__}")
        set_(self, "light_position", check_vector3(self.light_position, "light_position"))
        set_(self, "light_intensity", _rgb(self.light_intensity, "light_intensity", hi=1e12))
        if self.floor is not None and not isinstance(self.floor, Floor):
            raise ValueError(f"floor must be a Floor or None, got {type(self.floor).__name__}")
        set_(self, "frame", check_int(self.frame, 0, "frame"))
        set_(self, "time_s", check_range(self.time_s, -np.inf, np.inf, "time_s", unit="s", lo_open=True,
                                         hi_open=True))
        set_(self, "view", str(self.view))

    @property
    def n_shapes(self) -> int:
        """Number of ellipsoids N (the floor, if any, is id N)."""
        return len(self.names)

    def linear_parts(self) -> np.ndarray:
        """(N, 3, 3) linear parts M = R diag(a) mapping the unit sphere onto each ellipsoid (minus its centre)."""
        return self.rotations * self.semi_axes[:, None, :]

    def to_world(self) -> np.ndarray:
        """(N, 4, 4) affine maps [R diag(a) | c] from unit-sphere space to {W} (Mitsuba ``instance`` to_world)."""
        T = np.zeros((self.n_shapes, 4, 4))
        T[:, :3, :3] = self.linear_parts()
        T[:, :3, 3] = self.centers
        T[:, 3, 3] = 1.0
        return T


#: Options accepted by :func:`describe` (besides view/width/height/floor) and their meaning.
OPTIONS: Mapping[str, str] = MappingProxyType({
    "colors": "mapping segment name -> linear RGB albedo in [0, 1] (overrides DEFAULT_COLORS)",
    "floor_color": "linear RGB albedo of the floor",
    "floor_half_size_m": "half the side of the square floor, metres",
    "light_intensity": "radiant intensity of the light at the eye, W/sr (scalar or RGB); "
                       "default pi * distance^2 so a surface facing the camera at the target has radiance ~ albedo",
    "track": "True: the camera follows {B}; False: fixed, framing the whole walk",
    "distance_m": "camera distance from the target, metres (default: figure fills `fill` of the image height)",
    "fov_deg": "horizontal field of view, degrees",
    "azimuth_deg": "camera azimuth from the walking direction toward the walker's right, degrees",
    "elevation_deg": "camera elevation above the horizontal through the target, degrees",
    "fill": "fraction of the image height the figure fills (default distance)",
    "near_clip": "near clip distance, metres",
})


def _colors_for(names: tuple[str, ...], overrides) -> np.ndarray:
    if overrides is None:
        overrides = {}
    if not isinstance(overrides, Mapping):
        raise ValueError(f"colors must be a mapping of segment name -> RGB, got {type(overrides).__name__}")
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise ValueError(f"colors has unknown segment names {unknown}; allowed: {', '.join(names)}")
    return np.array([_rgb(overrides[n], f"colors[{n!r}]") if n in overrides
                     else np.asarray(DEFAULT_COLORS.get(n, _FALLBACK_COLOR), dtype=np.float64)
                     for n in names])


def _check_near(motion, frame: int) -> None:
    """ValueError naming the frame if its figure lies beyond ``walker.path.MAX_COORDINATE_M`` of the origin
    (where neither the planner's float64 nor the renderer's float32 holds a figure together)."""
    reach = float(np.abs(motion.centers[frame]).max())
    if not reach <= MAX_COORDINATE_M:
        raise ValueError(f"motion frame {frame} lies {reach:.3g} m from the origin; positions must be within "
                         f"{MAX_COORDINATE_M:g} m (walker.path.MAX_COORDINATE_M)")


def describe(motion, frame: int, view="45", width: int = 640, height: int = 480, floor: bool = True,
             **options) -> FrameScene:
    """Describe frame ``frame`` of ``motion`` as a :class:`FrameScene`.

    Parameters
    ----------
    motion : walker.Motion
    frame : int in [0, motion.n_frames - 1].
    view : "45" (45 degrees to the walking direction, ahead-right and above; paper Fig. 11), "side" (from the
        walker's right at about hip height, Fig. 12), "front" (from ahead), a :class:`Camera` (used as is,
        ``width``/``height`` ignored) or a tuple ``(eye, target, up, fov_deg)``.
    width, height : image size in pixels, in [1, 16384].
    floor : include a diffuse floor at z = 0 under the walk.
    **options : see :data:`OPTIONS` (``colors``, ``light_intensity``, ``track``, ``distance_m``, ``fov_deg``,
        ``azimuth_deg``, ``elevation_deg``, ``fill``, ``near_clip``, ``floor_color``, ``floor_half_size_m``).

    Raises
    ------
    ValueError
        naming the parameter: unknown view or option, bad size, frame out of range, bad colour.
    """
    if not isinstance(motion, Motion):
        raise ValueError(f"motion must be a walker.Motion, got {type(motion).__name__}")
    if not isinstance(floor, (bool, np.bool_)):
        raise ValueError(f"floor must be True or False, got {floor!r}")
    if isinstance(view, (int, np.integer)) and not isinstance(view, bool) and int(view) == 45:
        view = "45"  # the paper's own name for the view; an integer is the natural thing to type
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown}; allowed options: {', '.join(OPTIONS)}")
    frame = check_int(frame, 0, "frame", motion.n_frames - 1)
    _check_near(motion, frame)
    width = check_int(width, 1, "width", MAX_IMAGE_SIDE)
    height = check_int(height, 1, "height", MAX_IMAGE_SIDE)
    cam_opts = {k: options[k] for k in cameras.CAMERA_OPTIONS if k in options}
    camera, view_name = cameras.camera_for(motion, frame, view, width, height, **cam_opts)

    names = tuple(motion.segments)
    colors = _colors_for(names, options.get("colors"))
    dist = float(np.linalg.norm(camera.target - camera.eye))
    intensity = options.get("light_intensity")
    if intensity is None:
        intensity = math.pi * dist * dist
    floor_obj = None
    if floor:
        center, half = cameras.floor_extent(motion, dist)
        if options.get("floor_half_size_m") is not None:
            half = options["floor_half_size_m"]
        try:
            floor_obj = Floor(half, center, options.get("floor_color", FLOOR_COLOR))
        except ValueError as exc:  # Floor names its own fields: say which option gave them
            text = str(exc)
            for field, option in (("half_size_m", "floor_half_size_m"), ("color", "floor_color")):
                if text.startswith(field + " "):
                    raise ValueError(option + text[len(field):]) from None
            raise
    elif "floor_color" in options or "floor_half_size_m" in options:
        raise ValueError("floor_color / floor_half_size_m given but floor=False")
    return FrameScene(
        names=names,
        centers=motion.centers[frame],
        semi_axes=motion.frame_semi_axes(frame),
        rotations=motion.rotations[frame],
        colors=colors,
        camera=camera,
        light_position=camera.eye,
        light_intensity=intensity,
        floor=floor_obj,
        frame=frame,
        time_s=float(motion.times[frame]),
        view=view_name,
    )
