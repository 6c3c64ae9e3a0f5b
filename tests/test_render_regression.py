"""Mitsuba (scalar_rgb) frames against the NumPy reference tracer (paper Section 5).

The comparison (:func:`compare`) has two parts, judged apart:

1. Silhouettes. Per segment id (16 ellipsoids, the floor, the background) the Mitsuba mask (from the
   ``aov`` shape_index) and the reference mask may differ in at most ``ID_MAX_DIFF_PX`` = 2 pixels, i.e.
   IoU >= 1 - 2/|A u B| (for the whole frame IoU >= 0.999 at 160x120). Measured on 162 frames per size
   (two real walks, 1.75 m at 1.3 m/s and 1.9 m at 1.6 m/s, every 10th frame, three views, tracking and
   fixed): at most 1 mismatched pixel per segment, in 3 frames at 160x120 and 19 at 320x240 (0 in 144
   frames of hand-made figures). These are rays grazing a silhouette within Mitsuba's float32 ray setup
   (pixel centres hit to 1.7e-4 px with the stratified sampler without jitter).
2. Shading on interior pixels: pixels whose 3x3 neighbourhood has a single id in both images (the 1-px band
   at every silhouette, floor edge and segment junction is excluded; there a grazing shadow ray may hit the
   ellipsoid in float32: p99.9 6.5e-3 over all pixels). Per pixel
   rel = max over RGB of |m - r| / max(|r|, 1e-3 * max(r)). Pass: at most ``MAX_OUTLIERS`` = 2 pixels with
   rel > ``REL_TOL`` = 1e-3, and median rel <= ``MEDIAN_TOL`` = 1e-5. Measured on the same frames (real
   walks; hand-made figures): median 7.7e-7; 1.2e-6, p99.9 1.0e-5; 1.2e-5 at 160x120 and 3.2e-5; 4.0e-5
   at 320x240, max 4.9e-5; 4.2e-5 and 2.9e-4; 1.9e-4, none above 1e-3: float32 rounding (two ellipsoids
   and a floor at 320x240: median 4.7e-7). REL_TOL is 3.5x the worst interior pixel seen, MEDIAN_TOL about
   10x the median.

Negative tests build broken renders on purpose (plain non-uniformly scaled spheres instead of instanced
ellipsoids, the camera shifted by one pixel, a mirrored image, no 1/r^2 falloff) and assert the comparison
rejects each for the right reason. On a failure, image, reference and error map are written as EXR into
``tmp_path`` and named in the assertion message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from mitsuba_scenes import reference
from mitsuba_scenes.scene import describe

pytestmark = pytest.mark.render

ID_MAX_DIFF_PX = 2
REL_TOL = 1e-3
REL_FLOOR = 1e-3
MAX_OUTLIERS = 2
MEDIAN_TOL = 1e-5
W, H = 160, 120


@dataclass
class Comparison:
    """Result of :func:`compare`: per-id pixel differences and IoUs, interior shading errors."""

    id_diff: dict[int, int]
    iou: dict[int, float]
    rel: np.ndarray = field(repr=False)
    rel_map: np.ndarray = field(repr=False)

    @property
    def silhouettes_ok(self) -> bool:
        return max(self.id_diff.values()) <= ID_MAX_DIFF_PX

    @property
    def n_outliers(self) -> int:
        return int(np.sum(self.rel > REL_TOL))

    @property
    def median(self) -> float:
        return float(np.median(self.rel)) if self.rel.size else np.inf

    @property
    def shading_ok(self) -> bool:
        return self.rel.size > 0 and self.n_outliers <= MAX_OUTLIERS and self.median <= MEDIAN_TOL

    @property
    def ok(self) -> bool:
        return self.silhouettes_ok and self.shading_ok

    def summary(self) -> str:
        worst = max(self.id_diff, key=self.id_diff.get)
        return (f"silhouettes: worst id {worst} differs in {self.id_diff[worst]} px (allowed {ID_MAX_DIFF_PX}), "
                f"min IoU {min(self.iou.values()):.5f}; shading: {self.rel.size} interior px, median rel "
                f"{self.median:.3g} (<= {MEDIAN_TOL:g}), max {self.rel.max(initial=0):.3g}, "
                f"{self.n_outliers} > {REL_TOL:g} (allowed {MAX_OUTLIERS})")


def _uniform_3x3(ids: np.ndarray) -> np.ndarray:
    pad = np.pad(ids, 1, mode="edge")
    h, w = ids.shape
    out = np.ones(ids.shape, dtype=bool)
    for dj in (0, 1, 2):
        for di in (0, 1, 2):
            out &= pad[dj:dj + h, di:di + w] == ids
    return out


def compare(img: np.ndarray, ids: np.ndarray, ref: reference.ReferenceImage) -> Comparison:
    """Compare a render (radiance (H, W, 3), segment ids (H, W)) with the reference (see module docstring)."""
    all_ids = np.union1d(np.unique(ids), np.unique(ref.segment_id))
    id_diff, iou = {}, {}
    for k in all_ids:
        a, b = ids == k, ref.segment_id == k
        union = int(np.sum(a | b))
        id_diff[int(k)] = int(np.sum(a ^ b))
        iou[int(k)] = float(np.sum(a & b)) / union
    interior = _uniform_3x3(ids) & _uniform_3x3(ref.segment_id) & (ids == ref.segment_id)
    r = ref.radiance
    denom = np.maximum(np.abs(r), REL_FLOOR * max(float(r.max()), 1e-30))
    rel_map = np.max(np.abs(img.astype(np.float64) - r) / denom, axis=-1)
    return Comparison(id_diff=id_diff, iou=iou, rel=rel_map[interior], rel_map=np.where(interior, rel_map, 0.0))


def write_evidence(out_dir: Path, name: str, img: np.ndarray, ids: np.ndarray,
                   ref: reference.ReferenceImage, cmp: Comparison) -> list[Path]:
    """Write ``name``_img/_ref/_error.exr (float32 RGB; error: |img - ref| RGB plus ``rel`` and ``id_diff``
    channels) into ``out_dir``; return the paths."""
    import OpenEXR

    out_dir.mkdir(parents=True, exist_ok=True)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    err = np.abs(img.astype(np.float64) - ref.radiance)
    files = {
        "img": {"RGB": np.ascontiguousarray(img, dtype=np.float32)},
        "ref": {"RGB": np.ascontiguousarray(ref.radiance, dtype=np.float32)},
        "error": {"RGB": np.ascontiguousarray(err, dtype=np.float32),
                  "rel": np.ascontiguousarray(cmp.rel_map, dtype=np.float32),
                  "id_diff": np.ascontiguousarray(ids != ref.segment_id, dtype=np.float32)},
    }
    paths = []
    for suffix, channels in files.items():
        path = out_dir / f"{name}_{suffix}.exr"
        OpenEXR.File(header, channels).write(str(path))
        paths.append(path)
    return paths


def assert_matches(img, ids, ref, tmp_path: Path, name: str) -> Comparison:
    cmp = compare(img, ids, ref)
    if not cmp.ok:
        paths = write_evidence(tmp_path, name, img, ids, ref, cmp)
        pytest.fail(f"{name}: Mitsuba differs from the reference: {cmp.summary()}; evidence: "
                    + ", ".join(str(p) for p in paths))
    return cmp


@pytest.fixture(scope="module")
def walk(short_walk):
    return short_walk


def _frames(n):
    return sorted({0, n // 2, n - 1})


@pytest.mark.parametrize("view", ["45", "side"])
@pytest.mark.parametrize("which", ["first", "middle", "last"])
def test_mitsuba_matches_reference(mitsuba_variant, walk, tmp_path, view, which):
    from mitsuba_scenes.mitsuba import render_with_segment_ids

    frame = {"first": 0, "middle": walk.n_frames // 2, "last": walk.n_frames - 1}[which]
    scene = describe(walk, frame, view, W, H)
    img, ids = render_with_segment_ids(scene)
    ref = reference.render(scene)
    cmp = assert_matches(img, ids, ref, tmp_path, f"{view}_f{frame}")
    # the frame really shows the figure: most segments on screen, a real interior to judge
    assert len([k for k in cmp.id_diff if 0 <= k < scene.n_shapes]) >= 10
    assert cmp.rel.size > 0.5 * W * H


def test_fixed_camera_and_no_floor(mitsuba_variant, walk, tmp_path):
    from mitsuba_scenes.mitsuba import render_with_segment_ids

    scene = describe(walk, walk.n_frames - 1, "front", W, H, track=False, floor=False)
    img, ids = render_with_segment_ids(scene)
    ref = reference.render(scene)
    assert scene.n_shapes not in np.unique(ids)
    assert_matches(img, ids, ref, tmp_path, "front_fixed_nofloor")


@pytest.fixture(scope="module")
def base_case(walk):
    """One frame of the walk in the 45 view: scene, Mitsuba image and ids, reference."""
    from mitsuba_scenes.mitsuba import ensure_variant, render_with_segment_ids

    ensure_variant()
    scene = describe(walk, walk.n_frames // 2, "45", W, H)
    img, ids = render_with_segment_ids(scene)
    return scene, img, ids, reference.render(scene)


def test_plain_spheres_are_not_ellipsoids(mitsuba_variant, base_case):
    """A ``sphere`` with to_world = [R diag(a) | c] renders a round sphere of radius |M e_x| (it matches the
    reference of such spheres), so the comparison rejects it; the instanced unit sphere is exact."""
    from mitsuba_scenes.mitsuba import render_with_segment_ids, scene_dict_from, shape_ids
    from mitsuba_scenes.scene import FrameScene

    scene, _, _, ref = base_case
    d = scene_dict_from(scene)
    T = scene.to_world()
    T[:, :3, 3] -= scene.camera.eye  # the dict's origin is the eye
    for k, key in enumerate(shape_ids(scene)[:scene.n_shapes]):
        group = d.pop("grp" + key[3:])
        d[key] = {"type": "sphere", "to_world": mitsuba_variant.ScalarTransform4f(T[k].tolist()),
                  "bsdf": group["sphere"]["bsdf"]}
    img, ids = render_with_segment_ids(scene, scene_dict=d)
    cmp = compare(img, ids, ref)
    assert not cmp.silhouettes_ok and not cmp.ok, cmp.summary()
    assert min(cmp.iou[k] for k in range(scene.n_shapes) if k in cmp.iou) < 0.8

    radius = np.linalg.norm(scene.linear_parts()[:, :, 0], axis=1)
    spheres = FrameScene(names=scene.names, centers=scene.centers, semi_axes=np.repeat(radius[:, None], 3, 1),
                         rotations=np.tile(np.eye(3), (scene.n_shapes, 1, 1)), colors=scene.colors,
                         camera=scene.camera, light_position=scene.light_position,
                         light_intensity=scene.light_intensity, floor=scene.floor)
    assert compare(img, ids, reference.render(spheres)).silhouettes_ok


def test_camera_shifted_one_pixel_is_rejected(mitsuba_variant, base_case):
    from mitsuba_scenes.mitsuba import render_with_segment_ids, scene_dict_from

    scene, _, _, ref = base_case
    d = scene_dict_from(scene)
    d["sensor"]["principal_point_offset_x"] = 1.0 / W
    img, ids = render_with_segment_ids(scene, scene_dict=d)
    # the broken render is the reference moved by exactly one column...
    assert np.mean(ids[:, :-1] == ref.segment_id[:, 1:]) > 0.999
    cmp = compare(img, ids, ref)
    # ...and the comparison rejects it
    assert not cmp.silhouettes_ok and not cmp.ok, cmp.summary()


def test_mirrored_image_is_rejected(base_case, tmp_path):
    scene, img, ids, ref = base_case
    cmp = compare(img[:, ::-1], ids[:, ::-1], ref)
    assert not cmp.silhouettes_ok and not cmp.ok, cmp.summary()
    # a failing assert_matches names the evidence it wrote, which reads back as the arrays compared
    import OpenEXR

    with pytest.raises(pytest.fail.Exception) as info:
        assert_matches(img[:, ::-1], ids[:, ::-1], ref, tmp_path, "mirrored")
    paths = [tmp_path / f"mirrored_{s}.exr" for s in ("img", "ref", "error")]
    assert all(str(p) in str(info.value) and p.stat().st_size > 0 for p in paths)
    with OpenEXR.File(str(paths[0])) as f:
        assert np.array_equal(f.channels()["RGB"].pixels, img[:, ::-1])
    with OpenEXR.File(str(paths[2]), separate_channels=True) as f:
        assert f.channels()["id_diff"].pixels.sum() == sum(cmp.id_diff.values()) / 2


def test_missing_falloff_is_rejected(base_case):
    """L * (r / D)^2: the 1/r^2 falloff removed, normalised to agree at the target distance D."""
    scene, img, ids, ref = base_case
    D = np.linalg.norm(scene.camera.eye - scene.camera.target)
    gain = np.where(np.isfinite(ref.depth), (ref.depth / D) ** 2, 0.0)
    cmp = compare(img * gain[..., None], ids, ref)
    assert cmp.silhouettes_ok and not cmp.shading_ok and not cmp.ok, cmp.summary()


def test_renders_are_deterministic(mitsuba_variant, base_case):
    from mitsuba_scenes.mitsuba import render_frame

    scene, img, _, _ = base_case
    a = render_frame(scene)
    b = render_frame(scene, seed=12345)
    assert a.dtype == np.float32 and a.shape == (H, W, 3) and a.flags.c_contiguous
    assert np.array_equal(a, b) and np.array_equal(a, img)


def test_scene_dict_contract(mitsuba_variant, walk):
    """``mitsuba_scenes.scene_dict``: instanced unit spheres, floor, point light at the eye,
    pinhole sensor with pixel-centre sampling, direct integrator, all relative to the eye; loads in scalar_rgb."""
    import mitsuba_scenes

    d = mitsuba_scenes.scene_dict(walk, 1, "side", 48, 36)
    scene = describe(walk, 1, "side", 48, 36)
    groups = [k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "shapegroup"]
    instances = [k for k, v in d.items() if isinstance(v, dict) and v.get("type") == "instance"]
    assert len(groups) == len(instances) == 16
    for g in groups:
        assert d[g]["sphere"]["type"] == "sphere" and "to_world" not in d[g]["sphere"]
        assert d[g]["sphere"]["bsdf"]["type"] == "diffuse"
    # positions relative to the eye (the dict's origin; float32 holds only the scene around it)
    eye = scene.camera.eye
    M = np.array(d[instances[3]]["to_world"].matrix, dtype=np.float64)
    assert np.allclose(M[:3, :3], scene.to_world()[3][:3, :3], atol=1e-6)
    assert np.allclose(M[:3, 3], scene.centers[3] - eye, atol=1e-6)
    assert d["floor"]["type"] == "rectangle"
    F = np.array(d["floor"]["to_world"].matrix, dtype=np.float64)
    assert np.allclose(F[:3, :3], np.diag([scene.floor.half_size_m] * 2 + [1]))
    assert np.allclose(F[:3, 3], scene.floor.center - eye, atol=1e-5)
    assert d["light"]["type"] == "point" and d["light"]["position"] == [0.0, 0.0, 0.0]
    assert np.array_equal(np.array(d["sensor"]["to_world"].matrix)[:3, 3], np.zeros(3))
    assert d["integrator"] == {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    sensor = d["sensor"]
    assert (sensor["type"], sensor["fov_axis"], sensor["fov"]) == ("perspective", "x", scene.camera.fov_deg)
    assert sensor["near_clip"] == scene.camera.near_clip
    assert (sensor["film"]["width"], sensor["film"]["height"]) == (48, 36)
    assert sensor["sampler"] == {"type": "stratified", "sample_count": 1, "jitter": False}
    assert sensor["film"]["rfilter"] == {"type": "box"} and sensor["film"]["component_format"] == "float32"
    assert mitsuba_variant.variant() == "scalar_rgb"
    loaded = mitsuba_variant.load_dict(d)
    assert len(loaded.shapes()) == 17
    assert "floor" not in mitsuba_scenes.scene_dict(walk, 1, "side", 48, 36, floor=False)
    with pytest.raises(ValueError, match="view must be one of"):
        mitsuba_scenes.scene_dict(walk, 1, "top")


def test_figure_shapes_in_a_user_scene(mitsuba_variant, walk):
    """The fragment drops into a scene with the user's own camera, light and integrator."""
    import mitsuba_scenes

    frag = mitsuba_scenes.figure_shapes(walk, 2, colors={"head": (1.0, 0.0, 0.0)})
    assert len(frag) == 32 and "floor" not in frag and "sensor" not in frag
    scene = describe(walk, 2, "front", 40, 60, floor=False)
    cam = scene.camera
    user = {"type": "scene", "integrator": {"type": "path", "max_depth": 3},
            "emitter": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
            "sensor": {"type": "perspective", "fov": cam.fov_deg,
                       "to_world": mitsuba_variant.ScalarTransform4f().look_at(
                           origin=cam.eye.tolist(), target=cam.target.tolist(), up=[0, 0, 1]),
                       "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
                       "film": {"type": "hdrfilm", "width": 40, "height": 60, "rfilter": {"type": "box"}}},
            **frag}
    img = np.array(mitsuba_variant.render(mitsuba_variant.load_dict(user)))
    figure = reference.render(scene).segment_id
    head = figure == 0
    # the environment shows through exactly where the reference sees no figure; the figure is darker and
    # its head red
    assert np.allclose(img[figure < 0], 1.0) and np.all(img[figure >= 0].max(axis=-1) < 1.0)
    assert head.sum() > 3 and np.all(img[head][:, 0] > 3 * img[head][:, 1])
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['view'\] for figure_shapes"):
        mitsuba_scenes.figure_shapes(walk, 0, view="45")


def test_ensure_variant_switches_back_to_scalar_rgb(mitsuba_variant):
    from mitsuba_scenes.mitsuba import ensure_variant

    mitsuba_variant.set_variant("scalar_spectral")
    assert ensure_variant().variant() == "scalar_rgb"


def _quaternion_xyzw(R: np.ndarray) -> list[float]:
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return [x, y, z, w]


def test_ellipsoids_plugin_is_not_exact(mitsuba_variant, base_case):
    """Why instances: Mitsuba 3.9.1's ``ellipsoids`` shape (extent 1, same centres, semi-axes and rotations)
    loses float32 precision at metre-scale semi-axes (src/shapes/ellipsoids.cpp divides by |d| where |d|^2
    is needed) and fails the comparison."""
    from mitsuba_scenes.mitsuba import render_with_segment_ids, scene_dict_from, shape_ids

    scene, _, _, ref = base_case
    mi = mitsuba_variant
    d = scene_dict_from(scene)
    for k, key in enumerate(shape_ids(scene)[:scene.n_shapes]):
        group = d.pop("grp" + key[3:])
        d[key] = {"type": "ellipsoids", "extent": 1.0,
                  "centers": mi.TensorXf((scene.centers[k:k + 1] - scene.camera.eye).astype(np.float32)),
                  "scales": mi.TensorXf(scene.semi_axes[k:k + 1].astype(np.float32)),
                  "quaternions": mi.TensorXf(np.array([_quaternion_xyzw(scene.rotations[k])], dtype=np.float32)),
                  "bsdf": group["sphere"]["bsdf"]}
    img, ids = render_with_segment_ids(scene, scene_dict=d)
    # the same figure (conventions right: most pixels agree) with wrong silhouette pixels
    assert np.mean(ids == ref.segment_id) > 0.98
    cmp = compare(img, ids, ref)
    assert not cmp.silhouettes_ok and not cmp.ok, cmp.summary()


# --- far from the {W} origin: Mitsuba works in float32 ---------------------------------------------------------
# scene_dict_from expresses the scene relative to the camera eye, so a walk far from the origin renders as at the
# origin. Measured (160x120, frames 0/50/100 of the 2-step walk, views 45 and side, moved by (x, 0.37 x)):
# bit-identical Mitsuba images at x = 1e3, 1e6 and 5e6 m; in {W} coordinates (before) up to 1.8 %, 99 % and 99.9 %
# of the pixels changed (_changed_px) there, and no frame passed compare().

#: The far walk of these tests: moved by (1e6, 0.37e6) m.
FAR_M = 1e6


def _moved(motion, dx: float):
    """``motion`` moved by (dx, 0.37 dx, 0) m: ellipsoid centres and {B}; the named views follow the motion."""
    import dataclasses

    off = np.array([dx, 0.37 * dx, 0.0])
    body = np.array(motion.body, dtype=np.float64)
    body[:, :3, 3] += off
    return dataclasses.replace(motion, centers=motion.centers + off, body=body)


def _changed_px(img, ids, img0, ids0) -> int:
    """Pixels whose id differs from (img0, ids0) or whose radiance differs by more than REL_TOL (relative, as in
    :func:`compare`)."""
    denom = np.maximum(np.abs(img0), REL_FLOOR * max(float(img0.max()), 1e-30))
    rel = np.max(np.abs(img.astype(np.float64) - img0) / denom, axis=-1)
    return int(np.sum((ids != ids0) | (rel > REL_TOL)))


@pytest.mark.parametrize("shift_m", [1e3, FAR_M, 5e6])
@pytest.mark.parametrize("view", ["45", "side"])
def test_far_walk_renders_as_at_the_origin(mitsuba_variant, walk, view, shift_m):
    from mitsuba_scenes.mitsuba import render_with_segment_ids

    frame = walk.n_frames // 2
    img0, ids0 = render_with_segment_ids(describe(walk, frame, view, W, H))
    img, ids = render_with_segment_ids(describe(_moved(walk, shift_m), frame, view, W, H))
    assert _changed_px(img, ids, img0, ids0) <= ID_MAX_DIFF_PX  # measured: 0 (bit-identical)


@pytest.mark.parametrize("view", ["45", "side"])
@pytest.mark.parametrize("which", ["first", "middle", "last"])
def test_far_walk_matches_reference(mitsuba_variant, walk, tmp_path, view, which):
    """At 1e6 m the same comparison as at the origin (``test_mitsuba_matches_reference``) passes."""
    from mitsuba_scenes.mitsuba import render_with_segment_ids

    frame = {"first": 0, "middle": walk.n_frames // 2, "last": walk.n_frames - 1}[which]
    scene = describe(_moved(walk, FAR_M), frame, view, W, H)
    assert np.abs(scene.camera.eye[:2]).min() > 0.3 * FAR_M
    img, ids = render_with_segment_ids(scene)
    cmp = assert_matches(img, ids, reference.render(scene), tmp_path, f"far_{view}_f{frame}")
    assert len([k for k in cmp.id_diff if 0 <= k < scene.n_shapes]) >= 10
    assert cmp.rel.size > 0.5 * W * H


def _world_dict(mi, scene) -> dict:
    """:func:`scene_dict_from`'s dict with every position in {W} instead of relative to the eye (how it was built
    in walker 0.1.0)."""
    from mitsuba_scenes.mitsuba import scene_dict_from, shape_ids

    d = scene_dict_from(scene)
    cam = scene.camera
    d["sensor"]["to_world"] = mi.ScalarTransform4f().look_at(origin=cam.eye.tolist(), target=cam.target.tolist(),
                                                             up=cam.up.tolist())
    d["light"]["position"] = scene.light_position.tolist()
    T = scene.to_world()
    for k, key in enumerate(shape_ids(scene)[:scene.n_shapes]):
        d[key]["to_world"] = mi.ScalarTransform4f(T[k].tolist())
    M = np.diag([scene.floor.half_size_m] * 2 + [1.0, 1.0])
    M[:3, 3] = scene.floor.center
    d["floor"]["to_world"] = mi.ScalarTransform4f(M.tolist())
    return d


def test_world_coordinates_fail_far_away(mitsuba_variant, walk):
    """The same dict in {W} coordinates: right at the origin, wrong at 1e6 m (float32 spacing 0.06 m there)."""
    from mitsuba_scenes.mitsuba import render_with_segment_ids

    frame = walk.n_frames // 2
    near = describe(walk, frame, "45", W, H)
    img0, ids0 = render_with_segment_ids(near, scene_dict=_world_dict(mitsuba_variant, near))
    assert compare(img0, ids0, reference.render(near)).ok
    far = describe(_moved(walk, FAR_M), frame, "45", W, H)
    img, ids = render_with_segment_ids(far, scene_dict=_world_dict(mitsuba_variant, far))
    cmp = compare(img, ids, reference.render(far))
    assert not cmp.silhouettes_ok and not cmp.ok, cmp.summary()
    assert _changed_px(img, ids, img0, ids0) > 0.2 * W * H


def test_coordinates_beyond_the_bound_are_refused(mitsuba_variant, walk):
    """Waypoints beyond MAX_COORDINATE_M (1e7 m: float64 resolves 1.9e-9 m there) and scenes with a position
    beyond it or not finite are refused, naming the waypoints or the frame, instead of rendering a wrong or
    black image."""
    import dataclasses

    from mitsuba_scenes.mitsuba import figure_dict, render_frame, scene_dict_from
    from walker.path import MAX_COORDINATE_M, Path

    assert MAX_COORDINATE_M == 1e7
    Path([[MAX_COORDINATE_M - 1.0, -MAX_COORDINATE_M], [MAX_COORDINATE_M, -MAX_COORDINATE_M]])
    for bad in ([[0.0, 0.0], [1.1e7, 0.0]], [[0.0, -2e7], [1.0, 0.0]], [[1e20, 0.0], [1e20 + 1e5, 0.0]]):
        with pytest.raises(ValueError, match=r"waypoints must have \|x\|, \|y\| <= 1e\+07 m"):
            Path(bad)
    frame = walk.n_frames // 2
    scene = describe(walk, frame, "side", 16, 12)
    scene_dict_from(scene)
    bound = r"must be finite with \|x\|, \|y\|, \|z\| <= 1e\+07 m"
    for shift in (1e20, -2e7):
        moved = dataclasses.replace(scene, centers=scene.centers + [0.0, shift, 0.0])
        with pytest.raises(ValueError, match=rf"frame {frame}: centers {bound}"):
            scene_dict_from(moved)
        with pytest.raises(ValueError, match=rf"frame {frame}: centers"):
            figure_dict(moved)
        with pytest.raises(ValueError, match=rf"frame {frame}: centers"):
            render_frame(moved)
    with pytest.raises(ValueError, match=rf"motion frame {frame} lies 3e\+07 m from the origin"):
        describe(_moved(walk, 3e7), frame, "side", 16, 12)  # refused before a camera is placed
    scene.centers[2, 1] = np.nan  # FrameScene checks at construction; its arrays can still be written
    with pytest.raises(ValueError, match=rf"frame {frame}: centers .* got nan m"):
        scene_dict_from(scene)
