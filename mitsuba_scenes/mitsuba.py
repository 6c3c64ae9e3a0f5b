"""Mitsuba 3 scene dicts from a renderer-neutral :class:`~mitsuba_scenes.scene.FrameScene` (scalar_rgb).

Exact ellipsoids: each of the 16 segments is a unit ``sphere`` (with its own ``diffuse`` BSDF) in a
``shapegroup``, placed by an ``instance`` whose ``to_world`` is [R diag(a) | c]. A ``sphere`` with a
non-uniformly scaled ``to_world`` renders as a round sphere of radius |M e_x|, and the ``ellipsoids`` plugin
loses float32 precision at metre-scale semi-axes (Mitsuba 3.9.1 src/shapes/sphere.cpp takes the radius from
the first column of to_world; src/shapes/ellipsoids.cpp divides by |d| where |d|^2 is needed; both checked in
``tests/test_render_regression.py``). Scalar variants intersect spheres in float64, which is why the
instance route is exact here and why the variant is ``scalar_rgb``, set in :func:`ensure_variant` only.

Sensor, sampler and integrator follow paper Section 5: a pinhole camera, one ray through each pixel centre
(``stratified`` 1 spp, jitter off, ``box`` filter; deterministic), one point light at the eye, Lambertian
surfaces, first-order rays plus one shadow ray (``direct``, emitter_samples 1, bsdf_samples 0).
"""

from __future__ import annotations

import numpy as np

from .scene import FrameScene

__all__ = ["VARIANT", "ensure_variant", "scene_dict_from", "figure_dict", "figure_shapes", "render_frame",
           "render_with_segment_ids", "shape_ids", "DIRECT"]

#: The default integrator: first-order rays plus one shadow ray to the point light (bsdf_samples 0 gives the
#: same image with a point light, faster; emitter_samples N > 1 makes it N times too bright,
#: https://github.com/mitsuba-renderer/mitsuba3/issues/1861).
DIRECT = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}

#: The one Mitsuba variant this package uses.
VARIANT = "scalar_rgb"


def ensure_variant():
    """Import mitsuba, select ``scalar_rgb`` (if another variant is active) and silence warnings; return ``mi``."""
    import mitsuba as mi

    if mi.variant() != VARIANT:
        mi.set_variant(VARIANT)
    mi.set_log_level(mi.LogLevel.Error)
    return mi


def _transform(mi, M: np.ndarray):
    return mi.ScalarTransform4f(np.ascontiguousarray(M, dtype=np.float64).tolist())


def _rgb(c) -> dict:
    return {"type": "rgb", "value": [float(x) for x in c]}


def shape_ids(scene: FrameScene) -> tuple[str, ...]:
    """Dict keys (= Mitsuba ids) of the instances, one per segment in ``scene.names`` order, then "floor"."""
    keys = tuple(f"seg{k:02d}_{n}" for k, n in enumerate(scene.names))
    return keys + (("floor",) if scene.floor is not None else ())


def figure_dict(scene: FrameScene) -> dict:
    """The figure as a dict fragment: per segment a ``shapegroup`` ``grp..`` (unit sphere + diffuse) and an
    ``instance`` ``seg..`` with to_world = [R diag(a) | c] (metres, {W})."""
    mi = ensure_variant()
    out = {}
    T = scene.to_world()
    for k, key in enumerate(shape_ids(scene)[:scene.n_shapes]):
        group = "grp" + key[3:]
        out[group] = {"type": "shapegroup",
                      "sphere": {"type": "sphere", "bsdf": {"type": "diffuse",
                                                             "reflectance": _rgb(scene.colors[k])}}}
        out[key] = {"type": "instance", "shape": {"type": "ref", "id": group}, "to_world": _transform(mi, T[k])}
    return out


def scene_dict_from(scene: FrameScene, *, integrator: dict | None = None) -> dict:
    """A complete ``mi.load_dict`` dict for ``scene``.

    Parameters
    ----------
    scene : FrameScene.
    integrator : optional integrator dict replacing the default
        ``{"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}`` (e.g. an ``aov`` wrapper).
    """
    mi = ensure_variant()
    cam = scene.camera
    d = {"type": "scene",
         "integrator": dict(DIRECT) if integrator is None else integrator,
         "sensor": {"type": "perspective", "fov": float(cam.fov_deg), "fov_axis": "x",
                    "near_clip": float(cam.near_clip), "far_clip": 1e5,
                    "to_world": mi.ScalarTransform4f().look_at(origin=cam.eye.tolist(), target=cam.target.tolist(),
                                                               up=cam.up.tolist()),
                    "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
                    "film": {"type": "hdrfilm", "width": int(cam.width), "height": int(cam.height),
                             "pixel_format": "rgb", "component_format": "float32",
                             "rfilter": {"type": "box"}}},
         "light": {"type": "point", "position": scene.light_position.tolist(),
                   "intensity": _rgb(scene.light_intensity)}}
    d.update(figure_dict(scene))
    if scene.floor is not None:
        fl = scene.floor
        L = float(fl.half_size_m)
        M = np.diag([L, L, 1.0, 1.0])
        M[:3, 3] = fl.center
        d["floor"] = {"type": "rectangle", "to_world": _transform(mi, M),
                      "bsdf": {"type": "diffuse", "reflectance": _rgb(fl.color)}}
    return d


def figure_shapes(motion, frame: int, **options) -> dict:
    """Only the figure's shapes of ``motion`` at ``frame`` (see :func:`figure_dict`); ``options`` may hold
    ``colors`` (mapping segment name -> linear RGB)."""
    from .scene import describe

    allowed = {"colors"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for figure_shapes; allowed: colors")
    return figure_dict(describe(motion, frame, width=16, height=16, floor=False, **options))


def render_frame(scene: FrameScene, *, seed: int = 0) -> np.ndarray:
    """Render ``scene`` with Mitsuba: linear radiance, (height, width, 3) float32, row 0 = top."""
    mi = ensure_variant()
    loaded = mi.load_dict(scene_dict_from(scene))
    return np.array(mi.render(loaded, seed=seed), dtype=np.float32)


def render_with_segment_ids(scene: FrameScene, *, scene_dict: dict | None = None,
                            seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (H, W, 3) float32 and segment id (H, W) int32 (k = ``scene.names[k]``, N = floor, -1 miss).

    Wraps the dict's integrator (default :data:`DIRECT`) in Mitsuba's ``aov`` integrator (``shape_index``);
    the radiance is bit-identical to :func:`render_frame`. ``scene_dict`` renders a prebuilt (e.g. modified)
    dict instead of ``scene_dict_from(scene)``; its shapes must keep the ids of :func:`shape_ids`. About 10x
    the cost of a plain render at 640x480 in 3.9.1 (``bench/render.py``); the NumPy reference gives the same ids
    far cheaper.
    """
    mi = ensure_variant()
    d = dict(scene_dict_from(scene) if scene_dict is None else scene_dict)
    d["integrator"] = {"type": "aov", "aovs": "si:shape_index", "img": d.get("integrator", dict(DIRECT))}
    loaded = mi.load_dict(d)
    out = np.array(mi.render(loaded, seed=seed))
    index_of = {key: k for k, key in enumerate(shape_ids(scene))}
    # shape_index is 1 + the position in scene.shapes() (0 = miss), which is not dict order
    lut = np.array([-1] + [index_of[s.id()] for s in loaded.shapes()], dtype=np.int32)
    return np.ascontiguousarray(out[..., :3], dtype=np.float32), lut[np.rint(out[..., 3]).astype(np.int64)]
