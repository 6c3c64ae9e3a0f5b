"""Camera placement for a walk: the paper's 45 degree and side views (Figs. 11, 12), front, or explicit.

A named view is a direction relative to the walking direction: azimuth (degrees in the ground plane from the
walking direction toward the walker's right, so the walker crosses the image from left to right) and
elevation (degrees above the horizontal through the target).
The target is at half the figure's height, above the {B} origin of the frame (``track=True``) or above the
middle of the whole walk (``track=False``, one fixed camera that frames every frame). {W}: z up, floor z = 0;
metres.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, NamedTuple

import numpy as np

from walker.motion import Motion
from walker.validation import check_int, check_range, check_shape, check_vector3

__all__ = ["Camera", "MAX_IMAGE_SIDE", "ViewSpec", "VIEWS", "CAMERA_OPTIONS", "DEFAULT_FOV_DEG", "DEFAULT_FILL",
           "walk_direction", "figure_height", "figure_bounds", "view_camera", "camera_for", "floor_extent"]

#: Largest image width or height, pixels.
MAX_IMAGE_SIDE = 16384


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two (3,) vectors (np.cross costs ~15 us a call; describe() makes several per frame)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole camera in {W} with the conventions of Mitsuba 3's ``perspective`` sensor (src/sensors/perspective.cpp).

    Attributes
    ----------
    eye, target, up : (3,) metres in {W}; the view direction is ``target - eye``; ``up`` must not be parallel to it.
    fov_deg : horizontal field of view in degrees, in (0, 180) (Mitsuba ``fov_axis='x'``).
    width, height : image size in pixels, in [1, 16384].
    near_clip : metres > 0; ray origins are moved to the near plane ``o' = eye + d * near_clip / (d . f)``.

    Raises
    ------
    ValueError
        naming the field, for bad shapes, ranges, a zero view direction or ``up`` parallel to it.
    """

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_deg: float
    width: int
    height: int
    near_clip: float = 0.01

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "eye", check_vector3(self.eye, "eye"))
        set_(self, "target", check_vector3(self.target, "target"))
        set_(self, "up", check_vector3(self.up, "up"))
        set_(self, "fov_deg", check_range(self.fov_deg, 0.0, 180.0, "fov_deg", unit="degrees",
                                          lo_open=True, hi_open=True))
        set_(self, "width", check_int(self.width, 1, "width", MAX_IMAGE_SIDE))
        set_(self, "height", check_int(self.height, 1, "height", MAX_IMAGE_SIDE))
        set_(self, "near_clip", check_range(self.near_clip, 0.0, 1e3, "near_clip", unit="m", lo_open=True))
        fwd = self.target - self.eye
        if np.linalg.norm(fwd) < 1e-9:
            raise ValueError("target must differ from eye (zero view direction)")
        f = fwd / np.linalg.norm(fwd)
        if np.linalg.norm(self.up) < 1e-12 or np.linalg.norm(_cross(f, self.up)) < 1e-9 * np.linalg.norm(self.up):
            raise ValueError("up must be non-zero and not parallel to the view direction target - eye")

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit (forward f, right r, image-up v) in {W}: f = (t-o)/|t-o|, r = f x up normalised, v = r x f."""
        f = self.target - self.eye
        f = f / np.linalg.norm(f)
        r = _cross(f, self.up)
        r = r / np.linalg.norm(r)
        return f, r, _cross(r, f)

    def tan_half_fov(self) -> tuple[float, float]:
        """(tx, ty): tangents of the horizontal and vertical half field of view (square pixels)."""
        tx = math.tan(math.radians(self.fov_deg) / 2.0)
        return tx, tx * self.height / self.width

    def pixel_directions(self, i, j) -> np.ndarray:
        """Unit ray directions (..., 3) in {W} through the centre of pixel (column ``i``, row ``j``), row 0 = top.

        d = normalize(f + (2a - 1) tx r + (1 - 2b) ty v), a = (i + 0.5)/W, b = (j + 0.5)/H, as Mitsuba's
        ``perspective`` sensor samples a ray (src/sensors/perspective.cpp).
        ``i``, ``j`` broadcast; fractional values address points inside a pixel.
        """
        f, r, v = self.basis()
        tx, ty = self.tan_half_fov()
        a = (np.asarray(i, dtype=np.float64) + 0.5) / self.width
        b = (np.asarray(j, dtype=np.float64) + 0.5) / self.height
        d = (f + ((2.0 * a - 1.0) * tx)[..., None] * r + ((1.0 - 2.0 * b) * ty)[..., None] * v)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def rays(self) -> np.ndarray:
        """(height, width, 3) unit directions through every pixel centre, row 0 = top; origin :attr:`eye`."""
        j, i = np.meshgrid(np.arange(self.height), np.arange(self.width), indexing="ij")
        return self.pixel_directions(i, j)

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Project points (..., 3) of {W} to continuous pixel coordinates.

        Returns ``(xy, depth)``: xy (..., 2) = (column, row) in pixels with pixel (i, j) covering
        [i, i+1) x [j, j+1) (its centre at i + 0.5); depth (...,) metres along the optical axis f
        (<= 0 behind the eye, where xy is meaningless).
        """
        p = check_shape(points, (3,), "points") - self.eye
        f, r, v = self.basis()
        tx, ty = self.tan_half_fov()
        z = p @ f
        with np.errstate(divide="ignore", invalid="ignore"):
            a = ((p @ r) / z / tx + 1.0) / 2.0
            b = (1.0 - (p @ v) / z / ty) / 2.0
        return np.stack([a * self.width, b * self.height], axis=-1), z



@dataclass(frozen=True)
class ViewSpec:
    """A named view: azimuth from the walking direction toward the walker's right, elevation; degrees."""

    azimuth_deg: float
    elevation_deg: float


#: Built-in views. "45": ahead-right at 45 degrees, slightly above (Fig. 11); "side": from the walker's right,
#: level with the target at half the figure height, about hip height (Fig. 12); "front": from ahead.
VIEWS: Mapping[str, ViewSpec] = MappingProxyType({
    "45": ViewSpec(45.0, 20.0),
    "side": ViewSpec(90.0, 0.0),
    "front": ViewSpec(0.0, 10.0),
})

#: Keyword options of :func:`view_camera` that ``scene.describe`` forwards.
CAMERA_OPTIONS: tuple[str, ...] = ("track", "distance_m", "fov_deg", "azimuth_deg", "elevation_deg", "fill",
                                   "near_clip")

#: The allowed range of each numeric camera option: (lo, hi, unit, lo_open, hi_open).
OPTION_RANGES = MappingProxyType({
    "azimuth_deg": (-360.0, 360.0, "degrees", False, False), "elevation_deg": (-89.0, 89.0, "degrees", False, False),
    "fov_deg": (0.0, 180.0, "degrees", True, True), "fill": (0.0, 1.0, "", True, False),
    "distance_m": (0.0, 1e5, "m", True, False), "near_clip": (0.0, 1e3, "m", True, False),
})


def check_option(name: str, value) -> float:
    """The camera option ``name`` (a key of :data:`OPTION_RANGES`) checked against its range."""
    lo, hi, unit, lo_open, hi_open = OPTION_RANGES[name]
    return check_range(value, lo, hi, name, unit=unit, lo_open=lo_open, hi_open=hi_open)


def check_options(options) -> None:
    """ValueError naming the first camera option of ``options`` (a mapping) outside its range (None: the
    default) or ``track`` not a bool; for a sweep's shots, checked when the shot is made."""
    for name, value in options.items():
        if name == "track" and not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"track must be True or False, got {value!r}")
        if name in OPTION_RANGES and value is not None:
            check_option(name, value)


DEFAULT_FOV_DEG = 40.0
DEFAULT_FILL = 0.6
_Z = np.array([0.0, 0.0, 1.0])
_CORNER_BITS = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], dtype=bool)


def _check_motion(motion) -> None:
    if not isinstance(motion, Motion):
        raise ValueError(f"motion must be a walker.Motion, got {type(motion).__name__}")


def walk_direction(motion) -> np.ndarray:
    """Unit horizontal (3,) walking direction in {W}: from the first to the last {B} origin.

    Falls back to the horizontal part of {B}'s x axis (forward) at frame 0 for a walk that does not move,
    and to +x if that is vertical.
    """
    _check_motion(motion)
    p = motion.body[:, :3, 3]
    d = p[-1] - p[0]
    d[2] = 0.0
    if np.linalg.norm(d) < 1e-6:
        d = np.array(motion.body[0, :3, 0], dtype=np.float64)
        d[2] = 0.0
        if np.linalg.norm(d) < 1e-6:
            d = np.array([1.0, 0.0, 0.0])
    return d / np.linalg.norm(d)


def _half_extents(motion) -> np.ndarray:
    """(F, 16, 3) half extents of the ellipsoids along the world axes: sqrt(sum_k (R_ik a_k)^2), metres."""
    a = np.asarray(motion.semi_axes, dtype=np.float64)
    a2 = np.broadcast_to(a * a, motion.centers.shape)[..., None]
    R = motion.rotations
    return np.sqrt(((R * R) @ a2)[..., 0])


def figure_bounds(motion) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds of the figure per frame: (lo, hi), each (F, 3) metres in {W}.

    Exact for ellipsoids: the half extent along world axis i is sqrt(sum_k (R_ik a_k)^2).
    """
    _check_motion(motion)
    half = _half_extents(motion)
    return (motion.centers - half).min(axis=1), (motion.centers + half).max(axis=1)


def figure_height(motion) -> float:
    """Highest point of the figure over the whole walk, metres above the floor (at least 0.1)."""
    return _walk_framing(motion).top


class _Framing(NamedTuple):
    """What framing a walk needs from all its frames: computed once per motion by :func:`_walk_framing`."""

    direction: np.ndarray  # (3,) unit horizontal walking direction (walk_direction)
    top: float             # figure height over the walk, metres (figure_height)
    lo: np.ndarray         # (3,) walk-wide figure bounds, metres
    hi: np.ndarray
    body_lo: np.ndarray    # (3,) walk-wide bounds of the {B} origin, metres (floor_extent)
    body_hi: np.ndarray
    arrays: tuple          # the motion's arrays the values came from (a Motion whose field was swapped is redone)


# A Motion is immutable data (a frozen dataclass compared by identity), so its walk-wide framing is computed
# once per motion, not once per described frame: a describe() that scanned all F frames made describing a
# walk O(F^2) (4.9 ms a frame at 100,000 frames). The cache holds the motion weakly (an entry goes when the
# motion goes) and its entry is redone if a field was replaced; arrays changed in place are not detected.
_FRAMING: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _framed_arrays(motion) -> tuple:
    return (motion.centers, motion.rotations, motion.semi_axes, motion.body)


def _walk_framing(motion) -> _Framing:
    """The walk-wide :class:`_Framing` of ``motion`` (cached per motion)."""
    _check_motion(motion)
    arrays = _framed_arrays(motion)
    try:
        cached = _FRAMING[motion]
        if all(a is b for a, b in zip(cached.arrays, arrays)):
            return cached
    except (KeyError, TypeError):
        pass
    half = _half_extents(motion)
    top = max(float((motion.centers[..., 2] + half[..., 2]).max()), 0.1)
    p = motion.body[:, :3, 3]
    out = _Framing(walk_direction(motion), top, (motion.centers - half).min(axis=(0, 1)),
                   (motion.centers + half).max(axis=(0, 1)), p.min(axis=0), p.max(axis=0), arrays)
    try:
        _FRAMING[motion] = out
    except TypeError:  # an object that cannot be weakly referenced: no caching
        pass
    return out


def _eye_direction(direction: np.ndarray, azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    right = _cross(direction, _Z)
    horiz = math.cos(az) * direction + math.sin(az) * right
    return math.cos(el) * horiz + math.sin(el) * _Z


def view_camera(motion, frame: int, view: str, width: int, height: int, *, track: bool = True,
                distance_m: float | None = None, fov_deg: float = DEFAULT_FOV_DEG,
                azimuth_deg: float | None = None, elevation_deg: float | None = None,
                fill: float = DEFAULT_FILL, near_clip: float = 0.01) -> Camera:
    """The camera of a named view at ``frame``.

    Parameters
    ----------
    motion : walker.Motion; frame : frame index in [0, motion.n_frames - 1].
    view : a key of :data:`VIEWS`.
    width, height : pixels.
    track : True: target above this frame's {B} origin; False: one fixed camera for the whole walk.
    distance_m : eye-target distance; default (tracking) so the figure height fills ``fill`` of the image
        height, (fixed) the smallest distance at which the box bounding the figure over the whole walk lies
        inside the central ``fill`` fraction (0.9 at least horizontally) of the image.
    fov_deg : horizontal field of view, degrees in (0, 180).
    azimuth_deg, elevation_deg : override the view's direction (degrees; elevation in [-89, 89]).
    fill : in (0, 1].
    near_clip : metres.

    Raises
    ------
    ValueError
        for what is not a Motion, an unknown ``view`` (listing the allowed values), a frame or option out of
        range.
    """
    if not isinstance(view, str) or view not in VIEWS:
        raise ValueError(f"view must be one of {', '.join(repr(v) for v in VIEWS)}, a Camera or a tuple "
                         f"(eye, target, up, fov_deg); got {view!r}")
    if not isinstance(track, (bool, np.bool_)):
        raise ValueError(f"track must be True or False, got {track!r}")
    spec = VIEWS[view]
    az = spec.azimuth_deg if azimuth_deg is None else check_option("azimuth_deg", azimuth_deg)
    el = spec.elevation_deg if elevation_deg is None else check_option("elevation_deg", elevation_deg)
    fov, fill = check_option("fov_deg", fov_deg), check_option("fill", fill)
    direction, height_m, walk_lo, walk_hi = _walk_framing(motion)[:4]
    frame = check_int(frame, 0, "frame", motion.n_frames - 1)
    eye_dir = _eye_direction(direction, az, el)
    if track:
        origin = motion.body[frame, :3, 3]
        target = np.array([origin[0], origin[1], 0.5 * height_m])
    else:
        mid = 0.5 * (walk_lo + walk_hi)
        target = np.array([mid[0], mid[1], 0.5 * height_m])

    def make(dist: float) -> Camera:
        return Camera(target + dist * eye_dir, target, _Z, fov, width, height, near_clip)

    if distance_m is not None:
        return make(check_option("distance_m", distance_m))
    tx = math.tan(math.radians(fov) / 2.0)
    ty = tx * height / width
    dist = height_m / (2.0 * fill * ty)
    if track:
        return make(dist)
    # The eye moves along eye_dir, so the camera axes are fixed: a corner q (relative to the target) has
    # depth q.f + dist and NDC x = (q.r) / (depth tx); solve |NDC| <= fill for the smallest dist.
    f = -eye_dir
    r = _cross(f, _Z)
    r /= np.linalg.norm(r)
    v = _cross(r, f)
    q = np.where(_CORNER_BITS, walk_hi, walk_lo) - target
    qf = q @ f
    need = np.maximum(np.abs(q @ r) / (max(fill, 0.9) * tx), np.abs(q @ v) / (fill * ty)) - qf
    need = np.maximum(need, 1.001 * near_clip - qf)
    return make(max(dist, float(need.max())))


def camera_for(motion, frame: int, view, width: int, height: int, **options) -> tuple[Camera, str]:
    """Resolve ``view`` (a name, a :class:`Camera`, or ``(eye, target, up, fov_deg)``) to ``(camera, name)``.

    A :class:`Camera` is returned unchanged (its own size wins); a tuple uses ``width``/``height`` and the
    ``near_clip`` option. The name is the view key, or "custom" for an explicit camera. Camera options
    (distance, angles, track, ...) given with an explicit camera raise ValueError.
    """
    if isinstance(view, (Camera, tuple, list)):
        shaping = sorted(set(options) - ({"near_clip"} if isinstance(view, (tuple, list)) else set()))
        if shaping:
            raise ValueError(f"options {shaping} only apply to a named view ({', '.join(VIEWS)}), "
                             "not to an explicit camera")
    if isinstance(view, Camera):
        return view, "custom"
    if isinstance(view, (tuple, list)):
        if len(view) != 4:
            raise ValueError(f"view as a tuple must be (eye, target, up, fov_deg), got {len(view)} items")
        eye, target, up, fov = view
        return Camera(eye, target, up, fov, width, height, options.get("near_clip", 0.01)), "custom"
    return view_camera(motion, frame, view, width, height, **options), view


def floor_extent(motion, camera_distance_m: float) -> tuple[np.ndarray, float]:
    """Floor centre (3,) on z = 0 under the middle of the walk, and its half size in metres.

    The half size covers the walk plus ten camera distances, so from the named views the floor's far edge
    stays near or above the horizon. The walk's extent is computed once per motion (``_walk_framing``).
    """
    framing = _walk_framing(motion)
    lo, hi = framing.body_lo, framing.body_hi
    center = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0])
    half = 0.5 * float(max(hi[0] - lo[0], hi[1] - lo[1])) + 10.0 * camera_distance_m + 2.0
    return center, half
