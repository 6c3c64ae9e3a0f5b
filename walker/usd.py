"""USD export of a :class:`walker.Motion`: the 16 ellipsoids as animated unit spheres, the floor, a camera.

One file carries the whole animation; Blender, Houdini, Omniverse and usdview open it. Needs the USD Python
bindings (``pip install "walker[usd]"``, the ``usd-core`` package); ``pxr`` is imported only when a stage is
built, so ``import walker`` never needs it.

Prims. ``/walker`` (the default prim) holds ``figure/<segment>``, one Xform per segment named as in
``motion.segments``, each with a child ``ellipsoid``: a Sphere of radius 1. The Xform's ops, in
``xformOpOrder`` [translate, orient, scale], compose to M = T(c) R(q) S(a), so a point u of the unit sphere
lands at c + R diag(a) u: the segment's exact ellipsoid (``centers``, ``rotations``, semi-axes ``a``).
Translate and scale are ``double3``, orient is ``quatd`` (precision double). Translate and orient are
sampled at every frame (quaternions kept sign-continuous between frames), scale too when the semi-axes change
over the frames, otherwise it is one value. ``floor`` is a Mesh quad on z = 0 under the whole walk plus
``FLOOR_MARGIN_M`` on each side; ``camera`` a static UsdGeomCamera, which looks down its local -Z with +Y up.

Time. A frame at time t (seconds) has time code t * timeCodesPerSecond, so it lands on its real time also
when frames are not uniform in time (phase-uniform sampling at changing speed); USD allows non-integer codes
and interpolates linearly between samples (quaternions by slerp). timeCodesPerSecond is ``fps`` if given,
else ``motion.meta["fps"]`` if set (a walk sampled uniformly in time), else one over the median frame
spacing. A code within 1e-6 of a whole number is written as that number, so uniformly timed frames get the
codes 0, 1, 2, ... The playback rate framesPerSecond equals timeCodesPerSecond; startTimeCode and
endTimeCode are the first and the last frame's codes.

Units and axes. metersPerUnit = 1: lengths in metres. ``up="z"`` (default) writes {W} unchanged (upAxis Z);
``up="y"`` writes upAxis Y with file (x, y, z) = {W} (x, z, -y), like ``walker.bvh``. Colours are linear
RGB (USD's default colour space) in ``primvars:displayColor``.

Conventions from the OpenUSD API documentation: https://openusd.org/release/api/class_usd_geom_xformable.html
(xformOpOrder), https://openusd.org/release/api/class_usd_geom_xform_op.html (op types, orient quaternions),
https://openusd.org/release/api/class_usd_geom_camera.html (camera space; lens and filmback in tenths of a
scene unit), https://openusd.org/release/api/class_usd_stage.html (time codes and their rates).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import numpy as np

from .skeleton import require_motion
from .files import check_target, write_atomic
from .validation import as_float_array, check_bool, check_int, check_range, check_vector3

__all__ = ["FORMATS", "UP_AXES", "SEGMENT_COLOR", "FLOOR_COLOR", "FLOOR_MARGIN_M", "SENSOR_WIDTH_MM",
           "quaternions_from_matrices", "time_codes", "usd_stage", "write_usd"]

#: File extension -> USD file format: text, crate (binary), and ``.usd`` (crate unless told otherwise).
FORMATS: Mapping[str, str] = {".usda": "usda", ".usdc": "usdc", ".usd": "usd"}
#: {W} -> file axes for each ``up`` choice (proper rotations), and the stage's upAxis token.
UP_AXES: Mapping[str, tuple[np.ndarray, str]] = {
    "z": (np.eye(3), "Z"),
    "y": (np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]), "Y"),
}
for _C, _ in UP_AXES.values():
    _C.setflags(write=False)
#: Display colour of a segment not named in ``colors``, and of the floor; linear RGB.
SEGMENT_COLOR = (0.55, 0.55, 0.55)
FLOOR_COLOR = (0.8, 0.8, 0.8)
#: The floor reaches this far (metres) beyond the figure's extent over the walk on every side.
FLOOR_MARGIN_M = 2.0
#: Camera filmback width (a full-frame 36 mm sensor); only the ratio to the focal length sets the field of
#: view. USD lens and filmback values are in tenths of a scene unit (decimetres here, metersPerUnit = 1).
SENSOR_WIDTH_MM = 36.0
_TENTHS_PER_MM = 0.01
#: Default near clipping distance (metres) when the camera has no ``near_clip``.
_NEAR_CLIP_M = 0.01
_ROUND_CODES = 1e-6
_ZERO_QUAT = 1e-12


def _pxr():
    """(Usd, UsdGeom, Sdf, Gf) from the USD Python bindings; ImportError with the install line if missing."""
    try:
        from pxr import Gf, Sdf, Usd, UsdGeom
    except ImportError as exc:
        raise ImportError('walker.usd needs the USD Python bindings (pxr): pip install "walker[usd]"') from exc
    return Usd, UsdGeom, Sdf, Gf


def quaternions_from_matrices(R) -> np.ndarray:
    """Unit quaternions (..., 4) as (w, x, y, z) of rotations R (..., 3, 3) acting on column vectors.

    From the symmetric matrix 4 q q^T, whose entries are linear in R: the row with the largest diagonal
    entry is q scaled by 4 q_k, which is never small (Shepperd's method). The sign is arbitrary.
    """
    R = np.asarray(R, dtype=np.float64)
    m = [[R[..., i, j] for j in range(3)] for i in range(3)]
    tr = m[0][0] + m[1][1] + m[2][2]
    Q = np.stack([
        np.stack([1.0 + tr, m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]], -1),
        np.stack([m[2][1] - m[1][2], 1.0 + m[0][0] - m[1][1] - m[2][2], m[0][1] + m[1][0], m[0][2] + m[2][0]], -1),
        np.stack([m[0][2] - m[2][0], m[0][1] + m[1][0], 1.0 - m[0][0] + m[1][1] - m[2][2], m[1][2] + m[2][1]], -1),
        np.stack([m[1][0] - m[0][1], m[0][2] + m[2][0], m[1][2] + m[2][1], 1.0 - m[0][0] - m[1][1] + m[2][2]], -1),
    ], -2)
    k = np.argmax(np.diagonal(Q, axis1=-2, axis2=-1), axis=-1)
    q = np.take_along_axis(Q, k[..., None, None], axis=-2)[..., 0, :]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _sign_continuous(q: np.ndarray) -> np.ndarray:
    """Quaternions (F, ..., 4) with signs flipped so consecutive frames have q_f . q_(f-1) >= 0."""
    if len(q) < 2:
        return q
    flips = np.where(np.sum(q[1:] * q[:-1], axis=-1) < 0.0, -1.0, 1.0)
    out = q.copy()
    out[1:] *= np.cumprod(flips, axis=0)[..., None]
    return out


#: The highest time-code rate accepted, per second.
MAX_FPS = 1e4


def time_codes(motion, fps: float | None = None) -> tuple[np.ndarray, float]:
    """(codes (F,), timeCodesPerSecond): frame f at code times[f] * tcps (see the module docstring).

    Raises
    ------
    ValueError
        ``motion.times`` not finite and strictly increasing; ``fps`` or ``motion.meta["fps"]`` not a number
        > 0; a one-frame motion without either.
    """
    t = np.asarray(motion.times, dtype=np.float64)
    if t.ndim != 1 or len(t) == 0 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ValueError("motion.times must be a non-empty, finite and strictly increasing (F,) array of seconds")
    meta = getattr(motion, "meta", None) or {}
    if fps is not None:
        rate = check_range(fps, 0.0, MAX_FPS, "fps", unit="time codes per second", lo_open=True)
    elif meta.get("fps") is not None:
        rate = check_range(meta["fps"], 0.0, MAX_FPS, "motion.meta['fps']", unit="frames per second",
                           lo_open=True)
    elif len(t) >= 2:
        rate = 1.0 / float(np.median(np.diff(t)))
    else:
        raise ValueError("fps must be given (time codes per second, > 0) for a motion with one frame")
    codes = t * rate
    whole = np.round(codes)
    return np.where(np.abs(codes - whole) <= _ROUND_CODES, whole, codes), rate


def _camera_fields(camera) -> dict:
    """The duck-typed camera's fields, checked: eye, target, up (3,) metres; fov_deg; width, height; near."""
    missing = [a for a in ("eye", "target", "up", "fov_deg", "width", "height") if not hasattr(camera, a)]
    if missing:
        raise ValueError(f"camera must have eye, target, up (metres, {{W}}), fov_deg, width and height; "
                         f"missing {', '.join(missing)}")
    c = {"eye": check_vector3(camera.eye, "camera.eye"), "target": check_vector3(camera.target, "camera.target"),
         "up": check_vector3(camera.up, "camera.up"),
         "fov_deg": check_range(camera.fov_deg, 0.0, 180.0, "camera.fov_deg", unit="degrees",
                                lo_open=True, hi_open=True),
         "width": check_int(camera.width, 1, "camera.width"), "height": check_int(camera.height, 1, "camera.height"),
         "near": check_range(getattr(camera, "near_clip", _NEAR_CLIP_M), 0.0, math.inf, "camera.near_clip",
                             unit="m", lo_open=True, hi_open=True)}
    f = c["target"] - c["eye"]
    if np.linalg.norm(f) < 1e-9:
        raise ValueError("camera.target must differ from camera.eye (zero view direction)")
    up = np.linalg.norm(c["up"])
    if up < 1e-12 or np.linalg.norm(np.cross(f / np.linalg.norm(f), c["up"])) < 1e-9 * up:
        raise ValueError("camera.up must be non-zero and not parallel to the view direction target - eye")
    return c


def _camera_rotation(eye, target, up) -> np.ndarray:
    """(3, 3) rotation whose columns are the camera's local x (right), y (image up), z (backward) in {W}."""
    f = np.asarray(target, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    f = f / np.linalg.norm(f)
    r = np.cross(f, up)
    r = r / np.linalg.norm(r)
    return np.stack([r, np.cross(r, f), -f], axis=-1)


def _extents(motion) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) corners (3,) of the box holding every ellipsoid on every frame, {W} metres."""
    a = np.asarray(motion.semi_axes, dtype=np.float64)
    if a.ndim == 2:
        a = a[None]
    # half-width of c + R diag(a) u along world axis i: sqrt(sum_k (R_ik a_k)^2)
    half = np.sqrt(np.sum((np.asarray(motion.rotations) * a[..., None, :]) ** 2, axis=-1))
    c = np.asarray(motion.centers, dtype=np.float64)
    return (c - half).min(axis=(0, 1)), (c + half).max(axis=(0, 1))


def _colors(names, colors) -> list[tuple[float, float, float]]:
    """Per segment, its linear RGB from ``colors`` (name -> RGB in [0, 1]) or SEGMENT_COLOR."""
    colors = {} if colors is None else colors
    if not isinstance(colors, Mapping):
        raise ValueError(f"colors must be a mapping of segment name -> RGB, got {type(colors).__name__}")
    unknown = sorted(set(colors) - set(names))
    if unknown:
        raise ValueError(f"colors has unknown segment names {unknown}; allowed: {', '.join(names)}")
    out = []
    for name in names:
        rgb = as_float_array(colors.get(name, SEGMENT_COLOR), f"colors[{name!r}]")
        if rgb.shape != (3,) or not np.all((rgb >= 0.0) & (rgb <= 1.0)):
            raise ValueError(f"colors[{name!r}] must be a linear RGB triple with values in [0, 1], got {rgb}")
        out.append(tuple(float(v) for v in rgb))
    return out


def _check_up(up: str) -> tuple[np.ndarray, str]:
    if not isinstance(up, str) or up not in UP_AXES:
        raise ValueError(f"up must be one of {', '.join(repr(k) for k in UP_AXES)}, got {up!r}")
    return UP_AXES[up]


def _file_format(path) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"path must end in {', '.join(FORMATS)} (USD text, crate, either), got {str(path)!r}")
    return FORMATS[suffix]


def usd_stage(motion, *, up: str = "z", floor: bool = True, camera=None, colors=None, fps: float | None = None,
              file_format: str = "usda"):
    """An in-memory ``pxr.Usd.Stage`` holding ``motion`` (layout and conventions in the module docstring).

    Parameters
    ----------
    motion : a ``walker.Motion`` (times s; centers, rotations, semi-axes in {W}, metres).
    up : ``"z"`` ({W} axes, upAxis Z) or ``"y"`` (file (x, y, z) = {W} (x, z, -y), upAxis Y).
    floor : add the floor quad on z = 0.
    camera : optional, any object with ``eye, target, up`` ((3,) metres in {W}), ``fov_deg`` (horizontal field
        of view, degrees), ``width, height`` (pixels; their ratio sets the vertical aperture) and optionally
        ``near_clip`` (metres), e.g. ``mitsuba_scenes.Camera``; written as the static prim ``/walker/camera``.
    colors : mapping segment name -> linear RGB in [0, 1]; others get ``SEGMENT_COLOR``.
    fps : time codes per second; default ``motion.meta["fps"]`` unless None, else one over the median frame
        spacing.
    file_format : ``"usda"``, ``"usdc"`` or ``"usd"``, the format of the stage's root layer when exported.

    Raises
    ------
    ValueError
        Naming the bad parameter: ``up``, ``camera.*``, ``colors``, ``fps``, ``motion.times``, ``motion.segments``
        (each must be a USD identifier), ``file_format``.
    ImportError
        ``pxr`` is missing (``pip install "walker[usd]"``).
    """
    require_motion(motion)
    C, axis = _check_up(up)
    floor = check_bool(floor, "floor")
    if file_format not in FORMATS.values():
        raise ValueError(f"file_format must be one of {', '.join(FORMATS.values())}, got {file_format!r}")
    names = tuple(str(s) for s in motion.segments)
    rgb = _colors(names, colors)
    cam = None if camera is None else _camera_fields(camera)
    codes, rate = time_codes(motion, fps)
    Usd, UsdGeom, Sdf, _ = _pxr()
    bad = [n for n in names if not Sdf.Path.IsValidIdentifier(n)]
    if bad:
        raise ValueError(f"motion.segments names must be USD identifiers (letters, digits and _, not starting "
                         f"with a digit), got {bad}")
    stage = Usd.Stage.Open(Sdf.Layer.CreateAnonymous(f"walker.{file_format}"))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, axis)
    stage.SetTimeCodesPerSecond(rate)
    stage.SetFramesPerSecond(rate)
    stage.SetStartTimeCode(float(codes[0]))
    stage.SetEndTimeCode(float(codes[-1]))
    root = UsdGeom.Xform.Define(stage, "/walker")
    stage.SetDefaultPrim(root.GetPrim())
    stage.GetRootLayer().documentation = (f"walker motion: {len(names)} ellipsoids over {len(codes)} frames; "
                                          "metres, seconds = time code / timeCodesPerSecond")
    _define_segments(stage, motion, names, rgb, C, codes)
    lo, hi = _extents(motion)
    if floor:
        _define_floor(stage, lo, hi, C)
    if cam is not None:
        _define_camera(stage, cam, lo, hi, C)
    return stage


def _xform_ops(xformable, scale: bool = True) -> list:
    """The [translate, orient(, scale)] ops of a new Xformable, all double precision, in that xformOpOrder."""
    _, UsdGeom, _, _ = _pxr()
    double = UsdGeom.XformOp.PrecisionDouble
    ops = [xformable.AddTranslateOp(double), xformable.AddOrientOp(double)]
    return ops + [xformable.AddScaleOp(double)] if scale else ops


def _define_segments(stage, motion, names, rgb, C, codes) -> None:
    """One Xform per segment with a unit Sphere; translate, orient (and scale if it varies) time-sampled."""
    _, UsdGeom, _, Gf = _pxr()
    c = np.einsum("ij,fsj->fsi", C, np.asarray(motion.centers, dtype=np.float64))
    q = _sign_continuous(quaternions_from_matrices(C @ np.asarray(motion.rotations, dtype=np.float64)))
    q = np.where(np.abs(q) < _ZERO_QUAT, 0.0, q)  # rounding noise (~1e-18) written as 0: a 1e-12 rad change at most
    a = np.asarray(motion.semi_axes, dtype=np.float64)
    if a.ndim == 3 and np.all(a == a[:1]):
        a = a[0]
    times = [float(x) for x in codes]
    UsdGeom.Scope.Define(stage, "/walker/figure")
    for k, name in enumerate(names):
        xf = UsdGeom.Xform.Define(stage, f"/walker/figure/{name}")
        translate, orient, scale = _xform_ops(xf)
        for f, code in enumerate(times):
            translate.Set(Gf.Vec3d(*c[f, k]), code)
            orient.Set(Gf.Quatd(float(q[f, k, 0]), Gf.Vec3d(*q[f, k, 1:])), code)
        if a.ndim == 3:
            for f, code in enumerate(times):
                scale.Set(Gf.Vec3d(*a[f, k]), code)
        else:
            scale.Set(Gf.Vec3d(*a[k]))
        sphere = UsdGeom.Sphere.Define(stage, f"/walker/figure/{name}/ellipsoid")
        sphere.CreateRadiusAttr(1.0)
        sphere.CreateExtentAttr([Gf.Vec3f(-1.0, -1.0, -1.0), Gf.Vec3f(1.0, 1.0, 1.0)])
        sphere.CreateDisplayColorAttr([Gf.Vec3f(*rgb[k])])


def _define_floor(stage, lo, hi, C) -> None:
    """The floor: one quad on z = 0 ({W}) covering [lo, hi] in x and y plus FLOOR_MARGIN_M, normal up."""
    _, UsdGeom, _, Gf = _pxr()
    x0, y0 = lo[:2] - FLOOR_MARGIN_M
    x1, y1 = hi[:2] + FLOOR_MARGIN_M
    corners = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]]) @ C.T
    mesh = UsdGeom.Mesh.Define(stage, "/walker/floor")
    mesh.CreatePointsAttr([Gf.Vec3f(*p) for p in corners])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])  # counter-clockwise seen from above: normal +z
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateExtentAttr([Gf.Vec3f(*corners.min(axis=0)), Gf.Vec3f(*corners.max(axis=0))])
    mesh.CreateDisplayColorAttr([Gf.Vec3f(*FLOOR_COLOR)])


def _define_camera(stage, cam: dict, lo, hi, C) -> None:
    """A static perspective camera at ``eye`` looking at ``target``; its far clip reaches past the scene."""
    _, UsdGeom, _, Gf = _pxr()
    camera = UsdGeom.Camera.Define(stage, "/walker/camera")
    translate, orient = _xform_ops(camera, scale=False)
    translate.Set(Gf.Vec3d(*(C @ cam["eye"])))
    q = quaternions_from_matrices(C @ _camera_rotation(cam["eye"], cam["target"], cam["up"]))
    orient.Set(Gf.Quatd(float(q[0]), Gf.Vec3d(*q[1:])))
    width = SENSOR_WIDTH_MM * _TENTHS_PER_MM
    camera.CreateProjectionAttr(UsdGeom.Tokens.perspective)
    camera.CreateHorizontalApertureAttr(width)
    camera.CreateVerticalApertureAttr(width * cam["height"] / cam["width"])
    camera.CreateFocalLengthAttr(width / (2.0 * math.tan(math.radians(cam["fov_deg"]) / 2.0)))
    box = np.array([[x, y, z] for x in (lo[0] - FLOOR_MARGIN_M, hi[0] + FLOOR_MARGIN_M)
                    for y in (lo[1] - FLOOR_MARGIN_M, hi[1] + FLOOR_MARGIN_M) for z in (0.0, hi[2])])
    far = max(2.0 * float(np.linalg.norm(box - cam["eye"], axis=1).max()), 10.0 * cam["near"])
    camera.CreateClippingRangeAttr(Gf.Vec2f(cam["near"], far))


def write_usd(motion, path, *, overwrite: bool = False, up: str = "z", floor: bool = True, camera=None,
              colors=None, fps: float | None = None) -> Path:
    """Write :func:`usd_stage` of ``motion`` to ``path`` (``.usda`` text, ``.usdc`` or ``.usd`` crate) atomically.

    The root layer is exported to a temporary file next to ``path`` (USD falls back to the layer's own format
    for the temporary name's unknown extension), then moved into place by ``walker.files.write_atomic``.

    Raises
    ------
    ValueError
        As :func:`usd_stage`; ``path`` has another extension, or exists but is not a regular file.
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    FileNotFoundError, NotADirectoryError, IsADirectoryError, PermissionError
        As ``walker.files.check_target``.
    OSError
        USD could not write the file.
    ImportError
        ``pxr`` is missing (``pip install "walker[usd]"``).
    """
    require_motion(motion)
    file_format = _file_format(path)
    _check_up(up)
    check_bool(floor, "floor")
    _pxr()
    check_target(path, overwrite)  # fail before the stage is built
    stage = usd_stage(motion, up=up, floor=floor, camera=camera, colors=colors, fps=fps, file_format=file_format)
    layer = stage.GetRootLayer()

    def export(tmp: str) -> None:
        if not layer.Export(tmp):
            raise OSError(f"USD could not write {str(path)!r}")

    return write_atomic(path, export, overwrite=overwrite, to_path=True)
