"""An independent NumPy ray tracer for a :class:`~mitsuba_scenes.scene.FrameScene` (imports nothing from Mitsuba).

Paper Section 5: one pinhole ray through each pixel centre, first-order rays only, Lambertian surfaces, one
point light (at the camera in the paper; any position here), a shadow ray per visible point. Radiance of a lit
point p with unit normal n, albedo rho, light at q with radiant intensity I (W/sr):

    L = rho / pi * I * max(0, n . w) / r^2,   w = (q - p) / r,   r = |q - p|,

and 0 where the segment p -> q is blocked or the surface faces away from the eye (one-sided ``diffuse``,
as Mitsuba's). Camera rays are those of Mitsuba's ``perspective`` sensor (``Camera.rays``); a hit closer to
the eye than the near plane (t < near_clip / (d . f)) is clipped, as Mitsuba moves the ray origin to the near plane.

Ellipsoid {c + M u : |u| = 1}, M = R diag(a): a ray o + t d is taken to unit-sphere space,
o' = M^-1 (o - c), d' = M^-1 d, and |o' + t d'|^2 = 1 is solved in float64 with the cancellation-free
quadratic formula; the normal is n = normalize(R (u / a)) at the local hit u (the inverse-transpose of M).
The floor is the square |x - cx|, |y - cy| <= half size on z = 0 with normal +z. Vectorised over pixels; the
loop is over the <= 17 shapes, each tested only on the pixels inside its projected bounding box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from walker.path import MAX_COORDINATE_M
from walker.validation import check_bool

from .scene import FrameScene

__all__ = ["ReferenceImage", "render", "hits", "BACKGROUND_ID"]

#: Segment id of pixels whose ray hits nothing.
BACKGROUND_ID = -1

# Shadow rays start this far (metres, times 1 + the distance to the light) off the surface along the normal,
# and stop this relative fraction short of the light, so a surface does not shadow itself through rounding. The
# scale is the ray's own length, not |p|: far from the origin (|p| = 1e6 m) a |p|-sized offset would be 0.1 m,
# inside a nearby foot, while float64 still resolves 1e-10 m there (and 1.9e-9 m at walker.path.MAX_COORDINATE_M).
_SHADOW_OFFSET = 1e-7
_SHADOW_END = 1e-7


@dataclass(frozen=True, eq=False)
class ReferenceImage:
    """Result of :func:`render`.

    Attributes
    ----------
    radiance : (H, W, 3) float64 linear RGB radiance, row 0 = top.
    depth : (H, W) float64 distance from the eye along the unit ray to the hit, metres (inf: no hit).
        Mitsuba's ``depth`` AOV measures from the near-plane origin instead (src/integrators/aov.cpp).
    segment_id : (H, W) int32: k for ``scene.names[k]``, ``scene.n_shapes`` for the floor, -1 background.
    normal : (H, W, 3) float64 unit surface normal in {W} at the hit (0 for background).
    """

    radiance: np.ndarray
    depth: np.ndarray
    segment_id: np.ndarray
    normal: np.ndarray


def _quadratic_entry(o: np.ndarray, d: np.ndarray, t_min: np.ndarray):
    """Nearest root t >= t_min of |o + t d|^2 = 1 per row ((P, 3) each; t_min broadcastable); inf if none.

    Like Mitsuba's sphere: the near root if it is >= t_min, else the far root (a ray starting inside).
    """
    A = np.einsum("ij,ij->i", d, d)
    B = np.einsum("ij,ij->i", o, d)
    C = np.einsum("ij,ij->i", o, o) - 1.0
    disc = B * B - A * C
    hit = disc >= 0.0
    sq = np.sqrt(np.where(hit, disc, 0.0))
    q = -(B + np.copysign(sq, B))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / A
        r2 = C / q
    t_near = np.fmin(r1, r2)
    t_far = np.fmax(r1, r2)
    t = np.where(t_near >= t_min, t_near, np.where(t_far >= t_min, t_far, np.inf))
    return np.where(hit & np.isfinite(t), t, np.inf)


class _Shapes:
    """Per-shape intersection data of a FrameScene (float64)."""

    def __init__(self, scene: FrameScene):
        self.n = scene.n_shapes
        self.c = scene.centers
        self.R = scene.rotations
        self.a = scene.semi_axes
        # M^-1 = diag(1/a) R^T; rows of Minv applied as v @ Minv.T
        self.Minv = np.linalg.inv(scene.linear_parts())
        self.floor = scene.floor

    def hit_ellipsoid(self, k: int, o: np.ndarray, d: np.ndarray, t_min) -> np.ndarray:
        Mi = self.Minv[k]
        return _quadratic_entry((o - self.c[k]) @ Mi.T, d @ Mi.T, t_min)

    def hit_floor(self, o: np.ndarray, d: np.ndarray, t_min) -> np.ndarray:
        fl = self.floor
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -o[:, 2] / d[:, 2]
        p = o + t[:, None] * d
        inside = ((np.abs(p[:, 0] - fl.center[0]) <= fl.half_size_m)
                  & (np.abs(p[:, 1] - fl.center[1]) <= fl.half_size_m))
        return np.where(inside & (t >= t_min) & np.isfinite(t), t, np.inf)

    def normal(self, k: int, p: np.ndarray) -> np.ndarray:
        u = (p - self.c[k]) @ self.Minv[k].T
        n = (u / self.a[k]) @ self.R[k].T
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _pixel_boxes(scene: FrameScene) -> list[tuple[int, int, int, int] | None]:
    """Per ellipsoid a conservative pixel box (i0, i1, j0, j1) (half-open) containing its image, or None
    (test every pixel) when part of its bounding box is behind the eye's near plane."""
    cam = scene.camera
    half = np.sqrt(np.sum(scene.linear_parts() ** 2, axis=-1))
    signs = np.array([[(c >> k) & 1 for k in range(3)] for c in range(8)], dtype=np.float64) * 2.0 - 1.0
    corners = scene.centers[:, None, :] + signs[None] * half[:, None, :]
    xy, z = cam.project(corners)
    boxes = []
    for k in range(scene.n_shapes):
        if np.any(z[k] <= cam.near_clip):
            boxes.append(None)
            continue
        i0 = int(max(0, math.floor(xy[k, :, 0].min()) - 1))
        i1 = int(min(cam.width, math.ceil(xy[k, :, 0].max()) + 1))
        j0 = int(max(0, math.floor(xy[k, :, 1].min()) - 1))
        j1 = int(min(cam.height, math.ceil(xy[k, :, 1].max()) + 1))
        boxes.append((i0, i1, j0, j1) if i0 < i1 and j0 < j1 else (0, 0, 0, 0))
    return boxes


def _occluded(shapes: _Shapes, p: np.ndarray, n: np.ndarray, light: np.ndarray,
              candidates: list[np.ndarray | None]) -> np.ndarray:
    """(P,) bool: the segment from p (offset along the normal n) to the light is blocked by some shape.

    ``candidates[k]`` is a bool (P,) mask of the rows ellipsoid k can block, or None for all rows. The floor
    can only block rows whose (offset) start and the light lie on opposite sides of z = 0.
    """
    o = p + n * (_SHADOW_OFFSET * (1.0 + np.linalg.norm(light - p, axis=1, keepdims=True)))
    may_floor = (np.sign(o[:, 2]) != np.sign(light[2])) if shapes.floor is not None else np.zeros(len(p), bool)
    if any(c is None for c in candidates):
        active = np.ones(len(p), dtype=bool)
    else:
        active = may_floor | np.logical_or.reduce(np.array(candidates), axis=0)
    rows = np.flatnonzero(active)
    o = o[rows]
    w = light - o
    dist = np.linalg.norm(w, axis=1)
    w = w / dist[:, None]
    t_max = dist * (1.0 - _SHADOW_END)
    blocked = np.zeros(len(rows), dtype=bool)
    for k in range(shapes.n):
        sub = slice(None) if candidates[k] is None else np.flatnonzero(candidates[k][rows])
        blocked[sub] |= shapes.hit_ellipsoid(k, o[sub], w[sub], 0.0) < t_max[sub]
    sub = np.flatnonzero(may_floor[rows])
    if sub.size:
        blocked[sub] |= shapes.hit_floor(o[sub], w[sub], 0.0) < t_max[sub]
    out = np.zeros(len(p), dtype=bool)
    out[rows] = blocked
    return out


def _shadow_candidates(scene: FrameScene, boxes, pixels: np.ndarray) -> list[np.ndarray | None]:
    """Which shadow rays (one per entry of ``pixels``, flat pixel indices) each ellipsoid can block.

    With the light at the eye, the segment from a visible point to the light lies on that pixel's camera
    ray, so only shapes whose pixel box holds the pixel can block it. Otherwise every shape is tested.
    """
    cam = scene.camera
    if np.linalg.norm(scene.light_position - cam.eye) > 1e-9 * (1.0 + np.linalg.norm(cam.eye)):
        return [None] * scene.n_shapes
    i, j = pixels % cam.width, pixels // cam.width
    return [None if b is None else (i >= b[0]) & (i < b[1]) & (j >= b[2]) & (j < b[3]) for b in boxes]


def _primary(scene: FrameScene):
    """Camera rays (P, 3), nearest hit distance (P,) and id (P,), the shapes and their pixel boxes."""
    cam = scene.camera
    f, _, _ = cam.basis()
    d = cam.rays().reshape(-1, 3)
    o = cam.eye
    t_clip = cam.near_clip / (d @ f)
    shapes = _Shapes(scene)
    best_t = np.full(len(d), np.inf)
    best_id = np.full(len(d), BACKGROUND_ID, dtype=np.int32)
    if scene.floor is not None:
        t = shapes.hit_floor(np.broadcast_to(o, d.shape), d, t_clip)
        closer = t < best_t
        best_t[closer] = t[closer]
        best_id[closer] = scene.n_shapes
    pix = np.arange(len(d)).reshape(cam.height, cam.width)
    boxes = _pixel_boxes(scene)
    for k, box in enumerate(boxes):
        idx = pix.ravel() if box is None else pix[box[2]:box[3], box[0]:box[1]].ravel()
        if idx.size == 0:
            continue
        t = shapes.hit_ellipsoid(k, o[None, :], d[idx], t_clip[idx])
        closer = t < best_t[idx]
        sel = idx[closer]
        best_t[sel] = t[closer]
        best_id[sel] = k
    return d, best_t, best_id, shapes, boxes


def _check_scene(scene) -> None:
    """ValueError unless ``scene`` is a FrameScene within ``walker.path.MAX_COORDINATE_M`` of the origin (far
    beyond it float64 itself cannot place a pixel's ray on a figure)."""
    if not isinstance(scene, FrameScene):
        raise ValueError(f"scene must be a FrameScene (mitsuba_scenes.scene.describe(...)), got {type(scene).__name__}")
    reach = max(float(np.abs(scene.centers).max()), float(np.abs(scene.camera.eye).max()))
    if not reach <= MAX_COORDINATE_M:
        raise ValueError(f"scene of frame {scene.frame} lies {reach:.3g} m from the origin; positions must be "
                         f"within {MAX_COORDINATE_M:g} m (walker.path.MAX_COORDINATE_M)")


def hits(scene: FrameScene) -> tuple[np.ndarray, np.ndarray]:
    """Primary hits only, no shading: depth (H, W) float64 metres from the eye (inf: miss) and segment id
    (H, W) int32, equal to ``render(scene).depth`` and ``.segment_id``."""
    _check_scene(scene)
    _, t, ids, _, _ = _primary(scene)
    shape = (scene.camera.height, scene.camera.width)
    return t.reshape(shape), ids.reshape(shape)


def render(scene: FrameScene, *, shadows: bool = True) -> ReferenceImage:
    """Ray trace ``scene``: radiance, depth, segment id and normal per pixel (see :class:`ReferenceImage`).

    ``shadows=False`` skips the shadow rays (with the light at the eye they only matter at grazing
    silhouettes); :func:`hits` is cheaper still when only depth and ids are needed.
    """
    _check_scene(scene)
    check_bool(shadows, "shadows")
    cam = scene.camera
    H, W = cam.height, cam.width
    o = cam.eye
    d, best_t, best_id, shapes, boxes = _primary(scene)

    radiance = np.zeros((H * W, 3))
    normal = np.zeros((H * W, 3))
    hit = np.flatnonzero(best_id >= 0)
    p = o + best_t[hit, None] * d[hit]
    ids = best_id[hit]
    n = np.zeros_like(p)
    on_figure = ids < scene.n_shapes
    k = ids[on_figure]
    u = np.einsum("pij,pj->pi", shapes.Minv[k], p[on_figure] - shapes.c[k])
    n_fig = np.einsum("pij,pj->pi", shapes.R[k], u / shapes.a[k])
    n[on_figure] = n_fig / np.linalg.norm(n_fig, axis=1, keepdims=True)
    n[~on_figure] = (0.0, 0.0, 1.0)
    palette = scene.colors if scene.floor is None else np.vstack([scene.colors, scene.floor.color])
    albedo = palette[ids]
    to_light = scene.light_position - p
    r2 = np.einsum("ij,ij->i", to_light, to_light)
    cos_l = np.einsum("ij,ij->i", n, to_light) / np.sqrt(r2)
    cos_v = -np.einsum("ij,ij->i", n, d[hit])
    lit = (cos_l > 0.0) & (cos_v > 0.0)
    if shadows and np.any(lit):
        lit_idx = np.flatnonzero(lit)
        lit[lit_idx[_occluded(shapes, p[lit_idx], n[lit_idx], scene.light_position,
                              _shadow_candidates(scene, boxes, hit[lit_idx]))]] = False
    shade = np.where(lit, cos_l / r2, 0.0) / math.pi
    radiance[hit] = albedo * scene.light_intensity * shade[:, None]
    normal[hit] = n
    return ReferenceImage(radiance=radiance.reshape(H, W, 3), depth=best_t.reshape(H, W),
                          segment_id=best_id.reshape(H, W), normal=normal.reshape(H, W, 3))
