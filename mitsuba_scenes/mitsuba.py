"""Mitsuba 3 scene dicts from a renderer-neutral :class:`~mitsuba_scenes.scene.FrameScene` (scalar_rgb).

Exact ellipsoids: each of the 16 segments is a unit ``sphere`` (with its own ``diffuse`` BSDF) in a
``shapegroup``, placed by an ``instance`` whose ``to_world`` is [R diag(a) | c]. A ``sphere`` with a
non-uniformly scaled ``to_world`` renders as a round sphere of radius |M e_x|, and the ``ellipsoids`` plugin
loses float32 precision at metre-scale semi-axes (Mitsuba 3.9.1 src/shapes/sphere.cpp takes the radius from
the first column of to_world; src/shapes/ellipsoids.cpp divides by |d| where |d|^2 is needed; both checked in
``tests/test_render_regression.py``). Scalar variants intersect spheres in float64, which is why the
instance route is exact here and why the variant is ``scalar_rgb``, named in :data:`VARIANT` only. Each
function here selects it just for its own duration (:func:`variant_scope`): the caller's Mitsuba variant and
log level are as they were afterwards.

Sensor, sampler and integrator follow paper Section 5: a pinhole camera, one ray through each pixel centre
(``stratified`` 1 spp, jitter off, ``box`` filter; deterministic), one point light at the eye, Lambertian
surfaces, first-order rays plus one shadow ray (``direct``, emitter_samples 1, bsdf_samples 0).

Float32: Mitsuba stores positions and transforms in float32 (spacing 6e-8 m at 1 m, 0.06 m at 1e6 m), so
:func:`scene_dict_from` expresses the scene relative to the camera eye (the sensor and the light sit at the
dict's origin), the differences taken in float64: a frame renders the same image at 0 m as at 1e6 m (checked
in ``tests/test_render_regression.py``; in {W} it differed from the reference on 1 % of the pixels at 1.5 km).
Positions beyond ``walker.path.MAX_COORDINATE_M`` (or not finite) are refused with a ValueError.
"""

from __future__ import annotations

import contextlib

import numpy as np

from walker.path import MAX_COORDINATE_M
from walker.validation import check_bool, check_vector3

from .scene import FrameScene

__all__ = ["VARIANT", "ensure_variant", "variant_scope", "scene_dict_from", "figure_dict", "figure_shapes",
           "render_frame", "to_half", "render_with_segment_ids", "shape_ids", "DIRECT"]

#: The default integrator: first-order rays plus one shadow ray to the point light (bsdf_samples 0 gives the
#: same image with a point light, faster; emitter_samples N > 1 makes it N times too bright,
#: https://github.com/mitsuba-renderer/mitsuba3/issues/1861).
DIRECT = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}

#: The one Mitsuba variant this package uses.
VARIANT = "scalar_rgb"


def ensure_variant():
    """Import mitsuba, select :data:`VARIANT` and log level Error for good (the whole process); return ``mi``.

    For processes this package owns (the render pool's workers, benchmarks, tests). Library calls use
    :func:`variant_scope`, which puts the caller's variant and log level back.
    """
    import mitsuba as mi

    if mi.variant() != VARIANT:
        mi.set_variant(VARIANT)
    mi.set_log_level(mi.LogLevel.Error)
    return mi


@contextlib.contextmanager
def variant_scope():
    """Select :data:`VARIANT` and log level Error inside a ``with`` block (it yields ``mi``), then restore the
    caller's variant and log level, also when the block raises. Also a decorator: ``@variant_scope()``.

    Mitsuba keeps one variant and one log level per process, so no other thread should use Mitsuba meanwhile.
    Nested scopes are cheap (nothing is switched when VARIANT is active); a switch costs about 0.4 ms. If no
    variant was selected before, VARIANT stays selected: Mitsuba 3.9.1 cannot unselect one (which is also why
    ``mi.variant_context`` is not used: it raises TypeError restoring ``None``).
    """
    import mitsuba as mi

    old_variant, old_level = mi.variant(), mi.log_level()
    if old_variant != VARIANT:
        mi.set_variant(VARIANT)
    mi.set_log_level(mi.LogLevel.Error)
    try:
        yield mi
    finally:
        if old_variant is not None and mi.variant() != old_variant:
            mi.set_variant(old_variant)
        mi.set_log_level(old_level)


def _transform(mi, M: np.ndarray):
    return mi.ScalarTransform4f(np.ascontiguousarray(M, dtype=np.float64).tolist())


def _rgb(c) -> dict:
    return {"type": "rgb", "value": [float(x) for x in c]}


def shape_ids(scene: FrameScene) -> tuple[str, ...]:
    """Dict keys (= Mitsuba ids) of the instances, one per segment in ``scene.names`` order, then "floor"."""
    keys = tuple(f"seg{k:02d}_{n}" for k, n in enumerate(scene.names))
    return keys + (("floor",) if scene.floor is not None else ())


def _checked_eye(scene: FrameScene) -> np.ndarray:
    """``scene.camera.eye`` (the origin of :func:`scene_dict_from`'s dict), once every position of ``scene``
    (ellipsoid centres, eye, target, light, floor centre) is finite and within ``MAX_COORDINATE_M`` of the
    {W} origin; else ValueError naming the frame (beyond it float64 planning is unreliable; Mitsuba would
    render a wrong or black image without an error)."""
    if not isinstance(scene, FrameScene):
        raise ValueError(f"scene must be a FrameScene (mitsuba_scenes.scene.describe(...)), got {type(scene).__name__}")
    positions = {"centers": scene.centers, "camera eye": scene.camera.eye, "camera target": scene.camera.target,
                 "light_position": scene.light_position}
    if scene.floor is not None:
        positions["floor center"] = scene.floor.center
    for name, p in positions.items():
        p = np.asarray(p, dtype=np.float64)
        if not np.all(np.isfinite(p)) or np.abs(p).max() > MAX_COORDINATE_M:
            worst = p.ravel()[np.argmax(np.where(np.isfinite(p), np.abs(p), np.inf).ravel())]
            raise ValueError(f"frame {scene.frame}: {name} must be finite with |x|, |y|, |z| <= "
                             f"{MAX_COORDINATE_M:g} m (walker.path.MAX_COORDINATE_M), got {float(worst)!r} m")
    return np.array(scene.camera.eye, dtype=np.float64)


@variant_scope()
def figure_dict(scene: FrameScene, *, origin=None) -> dict:
    """The figure as a dict fragment: per segment a ``shapegroup`` ``grp..`` (unit sphere + diffuse) and an
    ``instance`` ``seg..`` with to_world = [R diag(a) | c - origin] (metres, {W} axes; ``origin`` (3,)
    defaults to the {W} origin); built like :func:`scene_dict_from`. ValueError naming the frame for a
    position of ``scene`` that is not finite or beyond ``walker.path.MAX_COORDINATE_M``."""
    import mitsuba as mi
    _checked_eye(scene)
    out = {}
    T = scene.to_world()
    if origin is not None:
        T[:, :3, 3] -= check_vector3(origin, "origin")
    for k, key in enumerate(shape_ids(scene)[:scene.n_shapes]):
        group = "grp" + key[3:]
        out[group] = {"type": "shapegroup",
                      "sphere": {"type": "sphere", "bsdf": {"type": "diffuse",
                                                             "reflectance": _rgb(scene.colors[k])}}}
        out[key] = {"type": "instance", "shape": {"type": "ref", "id": group}, "to_world": _transform(mi, T[k])}
    return out


@variant_scope()
def scene_dict_from(scene: FrameScene, *, integrator: dict | None = None, alpha: bool = False) -> dict:
    """A complete ``mi.load_dict`` dict for ``scene``, built in :data:`VARIANT` (the caller's variant and log
    level are left as they were).

    Load and render it in ``scalar_rgb``, e.g. ``with variant_scope() as mi: mi.render(mi.load_dict(d))``:
    that gives :func:`render_frame`'s image bit for bit. Its transforms are ``mi.ScalarTransform4f``, one type
    shared by all variants in Mitsuba 3.9.1, so other variants load it too, but render another image:
    ``scalar_spectral`` upsamples the RGB albedos and light to spectra (every lit pixel changes, by about
    40 %), ``llvm_ad_rgb`` intersects in float32 (3-7 % of the lit pixels off by more than 1e-3).

    The dict's origin is the camera eye: every position in it (sensor, light, instances, floor) is its {W}
    position minus ``scene.camera.eye`` (axes as in {W}), so Mitsuba's float32 holds only the scene around the
    eye and the image does not depend on where in {W} the walk is. Subtract the eye from {W} positions you add
    (e.g. ``figure_dict(other, origin=scene.camera.eye)``).

    Parameters
    ----------
    scene : FrameScene.
    integrator : optional integrator dict replacing the default
        ``{"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}`` (e.g. an ``aov`` wrapper).
    alpha : film ``pixel_format`` "rgba" instead of "rgb": a 4th channel, 1 where the pixel's ray hits a
        surface (figure or floor) and 0 where it does not; R, G, B are bit-identical either way.

    Raises
    ------
    ValueError
        naming the frame, if a position of ``scene`` is not finite or beyond ``walker.path.MAX_COORDINATE_M``.
    """
    import mitsuba as mi

    check_bool(alpha, "alpha")
    if integrator is not None and not isinstance(integrator, dict):
        raise ValueError(f"integrator must be a Mitsuba integrator dict or None, got {type(integrator).__name__}")
    origin = _checked_eye(scene)  # the dict's origin: float32 in Mitsuba holds only the scene around the eye
    cam = scene.camera
    d = {"type": "scene",
         "integrator": dict(DIRECT) if integrator is None else integrator,
         "sensor": {"type": "perspective", "fov": float(cam.fov_deg), "fov_axis": "x",
                    "near_clip": float(cam.near_clip), "far_clip": 1e5,
                    "to_world": mi.ScalarTransform4f().look_at(origin=(cam.eye - origin).tolist(),
                                                               target=(cam.target - origin).tolist(),
                                                               up=cam.up.tolist()),
                    "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
                    "film": {"type": "hdrfilm", "width": int(cam.width), "height": int(cam.height),
                             "pixel_format": "rgba" if alpha else "rgb", "component_format": "float32",
                             "rfilter": {"type": "box"}}},
         "light": {"type": "point", "position": (scene.light_position - origin).tolist(),
                   "intensity": _rgb(scene.light_intensity)}}
    d.update(figure_dict(scene, origin=origin))
    if scene.floor is not None:
        fl = scene.floor
        L = float(fl.half_size_m)
        M = np.diag([L, L, 1.0, 1.0])
        M[:3, 3] = fl.center - origin
        d["floor"] = {"type": "rectangle", "to_world": _transform(mi, M),
                      "bsdf": {"type": "diffuse", "reflectance": _rgb(fl.color)}}
    return d


def figure_shapes(motion, frame: int, *, origin=None, **options) -> dict:
    """Only the figure's shapes of ``motion`` at ``frame``, for a scene of your own (see :func:`figure_dict`):
    positions in {W} (``origin`` None), as your scene's shapes are; to merge them into a dict from
    :func:`scene_dict` / :func:`scene_dict_from`, whose origin is that scene's camera eye, pass
    ``origin=scene.camera.eye``. ``options`` may hold ``colors`` (mapping segment name -> linear RGB)."""
    from .scene import describe

    allowed = {"colors"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for figure_shapes; allowed: colors")
    return figure_dict(describe(motion, frame, width=16, height=16, floor=False, **options), origin=origin)


@variant_scope()
def render_frame(scene: FrameScene, *, seed: int = 0, alpha: bool = False, half: bool = False) -> np.ndarray:
    """Render ``scene`` with Mitsuba in :data:`VARIANT`: linear radiance, (height, width, 3) float32, row 0 =
    top. The caller's Mitsuba variant and log level are left as they were.

    ``alpha=True`` returns (height, width, 4): R, G, B as without it (bit for bit) and the film's alpha, 1
    where the pixel-centre ray hits the figure or the floor, else 0 (one sample per pixel: exactly 0 or 1).
    ``half=True`` returns the same values rounded to float16 (:func:`to_half`).
    """
    import mitsuba as mi

    check_bool(half, "half")
    image = mi.render(mi.load_dict(scene_dict_from(scene, alpha=alpha)), seed=seed)
    return to_half(image) if half else np.array(image, dtype=np.float32)


def to_half(image) -> np.ndarray:
    """An (H, W, 3 or 4) float32 image (array or Mitsuba tensor; other dtypes are refused) rounded to float16,
    bit for bit as numpy's ``astype(np.float16)`` (round to nearest even; inf beyond 65504, NaN kept; checked
    in ``tests/test_mitsuba_half.py``), through Mitsuba's ``Bitmap.convert``: 1.0-1.5 ms for a 640x480 RGBA
    frame against numpy 2.4's 4-8 ms on the 2-core machine (``bench/render.py``)."""
    import mitsuba as mi

    shape = np.shape(image)
    if len(shape) != 3 or shape[2] not in (3, 4):
        raise ValueError(f"image must have shape (H, W, 3) or (H, W, 4), got {shape}")
    with variant_scope():
        if not isinstance(image, mi.TensorXf):
            image = np.asarray(image)
            if image.dtype != np.float32:  # float64 would be rounded twice (to float32, then to float16)
                raise ValueError(f"image must be float32 (a Mitsuba render), got {image.dtype}")
            image = np.ascontiguousarray(image)
        fmt = mi.Bitmap.PixelFormat.RGBA if shape[2] == 4 else mi.Bitmap.PixelFormat.RGB
        bitmap = mi.Bitmap(image, pixel_format=fmt)
        return np.array(bitmap.convert(component_format=mi.Struct.Type.Float16))


@variant_scope()
def render_with_segment_ids(scene: FrameScene, *, scene_dict: dict | None = None,
                            seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (H, W, 3) float32 and segment id (H, W) int32 (k = ``scene.names[k]``, N = floor, -1 miss).

    Wraps the dict's integrator (default :data:`DIRECT`) in Mitsuba's ``aov`` integrator (``shape_index``);
    the radiance is bit-identical to :func:`render_frame`. ``scene_dict`` renders a prebuilt (e.g. modified)
    dict instead of ``scene_dict_from(scene)``; its shapes must keep the ids of :func:`shape_ids`. About 10x
    the cost of a plain render at 640x480 in 3.9.1 (``bench/render.py``); the NumPy reference gives the same ids
    far cheaper. Renders in :data:`VARIANT`, leaving the caller's variant and log level as they were.
    """
    import mitsuba as mi
    d = dict(scene_dict_from(scene) if scene_dict is None else scene_dict)
    d["integrator"] = {"type": "aov", "aovs": "si:shape_index", "img": d.get("integrator", dict(DIRECT))}
    loaded = mi.load_dict(d)
    out = np.array(mi.render(loaded, seed=seed))
    index_of = {key: k for k, key in enumerate(shape_ids(scene))}
    # shape_index is 1 + the position in scene.shapes() (0 = miss), which is not dict order
    lut = np.array([-1] + [index_of[s.id()] for s in loaded.shapes()], dtype=np.int32)
    return np.ascontiguousarray(out[..., :3], dtype=np.float32), lut[np.rint(out[..., 3]).astype(np.int64)]
