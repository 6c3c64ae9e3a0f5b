"""Synthetic-data ground truth of a rendered walk: one COCO-keypoints-style JSON document per sequence.

The layout follows the COCO keypoint annotations (Lin et al. 2014, "Microsoft COCO: Common Objects in
Context", ECCV; keypoint fields as specified at cocodataset.org/#format-data): an ``info`` block, one
``person`` category with its keypoint names and 1-based skeleton, one ``images`` entry and one
``annotations`` entry per rendered frame, keypoints as a flat ``[x1, y1, v1, ...]`` list with v = 0 (not in
the image, x = y = 0), 1 (labelled but occluded) and 2 (visible). Added fields carry what a renderer knows
exactly: 3-D keypoints in {W} and in the camera frame, the camera (K and world-to-camera), who occludes
each keypoint, and the exact bounding box of every segment's silhouette. docs/ground_truth.md gives the
layout field by field.

Conventions. {W}: world, z up, floor z = 0, metres. Camera frame: OpenCV's (x image-right, y image-down,
z along the view direction; Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., Section 6.1).
Keypoint pixels use COCO's pixel-index convention: the centre of pixel (column i, row j) is (i, j), so a
keypoint lies on pixel (floor(x + 1/2), floor(y + 1/2)) and ``K`` has cx = W/2 - 1/2 (OpenCV's convention too).
Boxes use COCO's continuous convention: the image spans [0, W] x [0, H] from its top-left corner, so a
box [x, y, w, h] and a keypoint (x_k, y_k) compare as x <= x_k + 1/2 <= x + w. Both come from
``Camera.project``, the pinhole of Mitsuba's ``perspective`` sensor that ``reference.hits`` traces.

Visibility is exact: keypoint k is occluded (v = 1) when the segment from the eye (from the near plane on)
to the joint meets an ellipsoid that is not one of ``KEYPOINT_SEGMENTS[k]``, or the floor; the ray-ellipsoid
test is the closed form of ``reference`` (|o' + t d'|^2 = 1 in unit-sphere space, first root after the near
plane). Segment boxes are exact, in closed form from the dual quadric: the outline of Q* projects to the
conic C* = P Q* P^T (Hartley & Zisserman, Section 8.3), the lines x = c tangent to it solve
(1, 0, -c) C* (1, 0, -c)^T = 0, and a box is that of the outline's part inside the image (the extremes of
a convex region: tangent points, edge crossings, corners). Boxes are amodal: occluded parts count.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from walker.bvh import joint_positions
from walker.files import write_atomic
from walker.skeleton import require_motion
from walker.validation import check_bool, check_shape

from .cameras import Camera
from .scene import FrameScene

__all__ = ["FORMAT", "GROUND_TRUTH_NAME", "KEYPOINTS", "SKELETON", "KEYPOINT_SEGMENTS", "joint_centres",
           "camera_parameters", "frame_annotation", "sequence_ground_truth", "write_ground_truth",
           "read_ground_truth"]

#: Value of ``info["format"]``; changes when the layout does.
FORMAT = "walker ground truth 1"
#: File name of a sequence's ground truth next to its frames.
GROUND_TRUTH_NAME = "ground_truth.json"

#: The 17 keypoints, in array order; names as the segments' (``walker.SEGMENTS``: "right_..."/"left_...").
KEYPOINTS: tuple[str, ...] = (
    "head", "neck", "pelvis",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_hip", "right_knee", "right_ankle", "right_toe",
    "left_hip", "left_knee", "left_ankle", "left_toe",
)

#: Bones as 0-based (i, j) indices into KEYPOINTS (the JSON ``skeleton`` holds them 1-based, as COCO's).
SKELETON: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 3), (1, 6), (3, 4), (4, 5), (6, 7), (7, 8), (1, 2),
    (2, 9), (9, 10), (10, 11), (11, 12), (2, 13), (13, 14), (14, 15), (15, 16),
)

#: Where each keypoint is: ("anchor", s) the joint of segment s with its parent (``walker.bvh.joint_positions``),
#: ("centre", s) the ellipsoid's centre, ("tip", s) the front end of its first (long) semi-axis.
_SOURCES: tuple[tuple[str, str], ...] = (
    ("centre", "head"), ("anchor", "head"), ("anchor", "waist"),
    ("anchor", "right_upper_arm"), ("anchor", "right_forearm"), ("anchor", "right_hand"),
    ("anchor", "left_upper_arm"), ("anchor", "left_forearm"), ("anchor", "left_hand"),
    ("anchor", "right_thigh"), ("anchor", "right_shank"), ("anchor", "right_foot"), ("tip", "right_foot"),
    ("anchor", "left_thigh"), ("anchor", "left_shank"), ("anchor", "left_foot"), ("tip", "left_foot"),
)


def _segments_of(side: str) -> dict[str, tuple[str, ...]]:
    return {f"{side}_shoulder": (f"{side}_upper_arm", "back"),
            f"{side}_elbow": (f"{side}_upper_arm", f"{side}_forearm"),
            f"{side}_wrist": (f"{side}_forearm", f"{side}_hand"),
            f"{side}_hip": (f"{side}_thigh", "waist"),
            f"{side}_knee": (f"{side}_thigh", f"{side}_shank"),
            f"{side}_ankle": (f"{side}_shank", f"{side}_foot"),
            f"{side}_toe": (f"{side}_foot",)}


#: Per keypoint, the segments that meet at it (the joint's child and parent in ``walker.PARENTS``): they
#: never occlude it. Names as in ``FrameScene.names``.
_ALL_SEGMENTS = {"head": ("head",), "neck": ("head", "back"), "pelvis": ("waist",),
                 **_segments_of("right"), **_segments_of("left")}
KEYPOINT_SEGMENTS: Mapping[str, tuple[str, ...]] = MappingProxyType({k: _ALL_SEGMENTS[k] for k in KEYPOINTS})

_NEEDED_SEGMENTS = sorted({s for _, s in _SOURCES} | {s for v in KEYPOINT_SEGMENTS.values() for s in v})


def _check_segments(names, what: str) -> None:
    missing = [s for s in _NEEDED_SEGMENTS if s not in names]
    if missing:
        raise ValueError(f"{what} must have the segments of walker.SEGMENTS; missing {missing}")


def _check_frames(frames, n_frames: int) -> np.ndarray:
    if frames is None:
        return np.arange(n_frames)
    arr = np.asarray(frames)
    if arr.ndim != 1 or arr.dtype.kind not in "iu":
        raise ValueError(f"frames must be None or a 1-D sequence of integer frame indices, got {frames!r}")
    if arr.size and (arr.min() < 0 or arr.max() > n_frames - 1):
        raise ValueError(f"frames must be in [0, {n_frames - 1}] (the motion's frames), got values "
                         f"{int(arr.min())}..{int(arr.max())}")
    return arr.astype(np.int64)


def joint_centres(motion, frames=None) -> np.ndarray:
    """(F, 17, 3) keypoint positions in {W}, metres, in :data:`KEYPOINTS` order.

    Joints are the segments' anchors p_s = centers[s] + rotations[s] @ anchors[s]
    (``walker.bvh.joint_positions``): neck = the head's anchor (the base of the head ellipsoid), pelvis = the
    waist's (the {B} origin), shoulder, elbow, wrist, hip, knee, ankle = the anchors of the upper arm,
    forearm, hand, thigh, shank, foot. head = the centre of the head ellipsoid; toe = the front end of the
    foot ellipsoid's long axis, centers + rotations[:, 0] * semi_axes[0].

    Parameters
    ----------
    motion : walker.Motion with ``anchors`` and the segments of ``walker.SEGMENTS``.
    frames : None (all) or a 1-D sequence of frame indices in [0, motion.n_frames - 1].

    Raises
    ------
    ValueError
        not a Motion, no anchors, a segment missing, frames not integers or out of range.
    """
    require_motion(motion)
    _check_segments(motion.segments, "motion")
    idx = _check_frames(frames, motion.n_frames)
    anchors = joint_positions(motion)[idx]
    centres = motion.centers[idx]
    axes = np.broadcast_to(np.asarray(motion.semi_axes, dtype=np.float64), motion.centers.shape)[idx]
    seg = {name: k for k, name in enumerate(motion.segments)}
    out = np.empty((len(idx), len(KEYPOINTS), 3))
    for k, (kind, name) in enumerate(_SOURCES):
        s = seg[name]
        if kind == "anchor":
            out[:, k] = anchors[:, s]
        elif kind == "centre":
            out[:, k] = centres[:, s]
        else:
            out[:, k] = centres[:, s] + motion.rotations[idx, s, :, 0] * axes[:, s, :1]
    return out


def _extrinsics(camera: Camera) -> np.ndarray:
    """(4, 4) world -> camera (OpenCV: rows r, -v, f of ``Camera.basis``; translation -R eye)."""
    f, r, v = camera.basis()
    T = np.eye(4)
    T[:3, :3] = np.stack([r, -v, f])
    T[:3, 3] = -T[:3, :3] @ camera.eye
    return T


def _intrinsics(camera: Camera, centre_offset: float) -> np.ndarray:
    """(3, 3) K with fx = W / (2 tan(fov_x / 2)), fy = H / (2 tan(fov_y / 2)), cx = W/2 - offset."""
    tx, ty = camera.tan_half_fov()
    return np.array([[camera.width / (2.0 * tx), 0.0, camera.width / 2.0 - centre_offset],
                     [0.0, camera.height / (2.0 * ty), camera.height / 2.0 - centre_offset],
                     [0.0, 0.0, 1.0]])


def camera_parameters(camera: Camera) -> dict:
    """The JSON camera entry: intrinsics (fx, fy, cx, cy, K, pixel-index convention), world-to-camera 4x4
    (OpenCV axes), and the Camera's own fields (eye, target, up metres in {W}; fov_deg horizontal;
    near_clip metres)."""
    if not isinstance(camera, Camera):
        raise ValueError(f"camera must be a mitsuba_scenes.cameras.Camera, got {type(camera).__name__}")
    K = _intrinsics(camera, 0.5)
    return {"fx": float(K[0, 0]), "fy": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2]),
            "K": K.tolist(), "world_to_camera": _extrinsics(camera).tolist(),
            "eye": camera.eye.tolist(), "target": camera.target.tolist(), "up": camera.up.tolist(),
            "fov_deg": float(camera.fov_deg), "near_clip": float(camera.near_clip)}


def _first_hits(scene: FrameScene, o: np.ndarray, D: np.ndarray, t_min: np.ndarray) -> np.ndarray:
    """(K, N) parameters t of the first surface point of each ellipsoid on o + t D (t >= t_min), inf if
    none: the near root if >= t_min, else the far root (a ray starting inside), as ``reference``."""
    Minv = np.linalg.inv(scene.linear_parts())
    oc = np.einsum("nij,nj->ni", Minv, o - scene.centers)          # (N, 3)
    dc = np.einsum("nij,kj->kni", Minv, D)                          # (K, N, 3)
    A = np.einsum("kni,kni->kn", dc, dc)
    B = np.einsum("kni,ni->kn", dc, oc)
    C = np.einsum("ni,ni->n", oc, oc)[None, :] - 1.0
    disc = B * B - A * C
    sq = np.sqrt(np.where(disc >= 0.0, disc, 0.0))
    q = -(B + np.copysign(sq, B))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1, r2 = q / A, C / q
    lo, hi = np.fmin(r1, r2), np.fmax(r1, r2)
    tm = t_min[:, None]
    t = np.where(lo >= tm, lo, np.where(hi >= tm, hi, np.inf))
    return np.where((disc >= 0.0) & np.isfinite(t), t, np.inf)


def _floor_hits(scene: FrameScene, o: np.ndarray, D: np.ndarray, t_min: np.ndarray) -> np.ndarray:
    """(K,) parameter t where o + t D meets the floor square (t >= t_min), inf if it does not."""
    fl = scene.floor
    if fl is None:
        return np.full(len(D), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / D[:, 2]
    p = o + t[:, None] * D
    inside = (np.abs(p[:, 0] - fl.center[0]) <= fl.half_size_m) & (np.abs(p[:, 1] - fl.center[1]) <= fl.half_size_m)
    return np.where(inside & (t >= t_min) & np.isfinite(t), t, np.inf)


def _occluders(scene: FrameScene, joints: np.ndarray, own: np.ndarray) -> np.ndarray:
    """(K, N + 1) bool: ellipsoid n (column N: the floor) crosses the segment from the near plane to joint k,
    and is not one of its own segments (``own`` (K, N) bool)."""
    cam = scene.camera
    D = joints - cam.eye                                            # t = 1 at the joint
    with np.errstate(divide="ignore", invalid="ignore"):
        t_min = cam.near_clip / (D @ cam.basis()[0])
    t_min = np.where(t_min > 0.0, t_min, np.inf)                    # a joint behind the eye: nothing tested
    blocked = np.empty((len(joints), scene.n_shapes + 1), dtype=bool)
    blocked[:, :-1] = (_first_hits(scene, cam.eye, D, t_min) < 1.0) & ~own
    blocked[:, -1] = _floor_hits(scene, cam.eye, D, t_min) < 1.0
    return blocked


def _outline_conics(scene: FrameScene) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3, 3) dual conics C* = P Q* P^T of the ellipsoids' outlines in continuous pixel coordinates
    (image [0, W] x [0, H]), and (N,) bool: the ellipsoid lies wholly in front of the eye (else its outline
    is not an ellipse)."""
    cam = scene.camera
    P = _intrinsics(cam, 0.0) @ _extrinsics(cam)[:3]                # (3, 4) world -> continuous pixels
    f = cam.basis()[0]
    M = scene.linear_parts()
    front = (scene.centers - cam.eye) @ f - np.linalg.norm(np.einsum("nij,i->nj", M, f), axis=1) > 0.0
    PT = np.einsum("ij,njk->nik", P, scene.to_world())              # (N, 3, 4)
    return np.einsum("nik,k,njk->nij", PT, np.array([1.0, 1.0, 1.0, -1.0]), PT), front


def _roots(a, b, c) -> list[float]:
    """Real roots of a t^2 + 2 b t + c = 0."""
    disc = b * b - a * c
    if disc < 0.0 or a == 0.0:
        return []
    sq = np.sqrt(disc)
    return [(-b - sq) / a, (-b + sq) / a]


def _clipped_box(Cs: np.ndarray, W: int, H: int) -> tuple[list[float] | None, bool]:
    """Exact box (x0, y0, x1, y1) of (ellipse ∩ image) for the ellipse of dual conic ``Cs``, or None if they
    do not meet; and whether the ellipse lies wholly inside the image.

    The region is convex, so its extremes are among: the ellipse's four axis-parallel tangent points (poles
    C* l of the tangent lines l), its crossings of the image's edges, and the image corners inside it.
    """
    C = np.linalg.inv(Cs)                                            # point conic, up to scale
    pts = []
    for axis in (0, 1):  # tangent lines x = t (axis 0) or y = t: l = e_axis - t e_2, l^T C* l = 0
        for t in _roots(Cs[2, 2], -Cs[2, axis], Cs[axis, axis]):
            line = np.zeros(3)
            line[axis], line[2] = 1.0, -t
            p = Cs @ line
            pts.append(p[:2] / p[2])
    whole = bool(pts) and all(0.0 <= p[0] <= W and 0.0 <= p[1] <= H for p in pts)
    for axis, size, other in ((1, H, W), (0, W, H)):  # edges y = e (free x) and x = e (free y)
        u = 1 - axis
        for e in (0.0, float(size)):
            for t in _roots(C[u, u], C[u, axis] * e + C[u, 2], C[axis, axis] * e * e + 2.0 * C[axis, 2] * e
                            + C[2, 2]):
                if 0.0 <= t <= other:
                    pts.append(np.array([t, e]) if axis == 1 else np.array([e, t]))
    centre = Cs[:, 2]                                                # pole of the line at infinity
    inside_sign = np.sign(centre @ C @ centre)
    for x, y in ((0.0, 0.0), (W, 0.0), (0.0, H), (W, H)):
        X = np.array([x, y, 1.0])
        if np.sign(X @ C @ X) == inside_sign:
            pts.append(X[:2])
    pts = [p for p in pts if -1e-9 <= p[0] <= W + 1e-9 and -1e-9 <= p[1] <= H + 1e-9]
    if not pts:
        return None, False
    q = np.clip(np.array(pts), 0.0, [W, H])
    lo, hi = q.min(axis=0), q.max(axis=0)
    if hi[0] <= lo[0] or hi[1] <= lo[1]:
        return None, False
    return [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])], whole


def _segment_boxes(scene: FrameScene):
    """Per segment its box [x, y, w, h] within the image or None, its status, and the person's box or None."""
    W, H = scene.camera.width, scene.camera.height
    conics, front = _outline_conics(scene)
    boxes, status, union = {}, {}, []
    for k, name in enumerate(scene.names):
        box, whole = _clipped_box(conics[k], W, H) if front[k] else (None, False)
        status[name] = "behind" if not front[k] else "outside" if box is None else "inside" if whole else "clipped"
        boxes[name] = None if box is None else [box[0], box[1], box[2] - box[0], box[3] - box[1]]
        if box is not None:
            union.append(box)
    if not union:
        return boxes, status, None
    u = np.array(union)
    x0, y0, x1, y1 = u[:, 0].min(), u[:, 1].min(), u[:, 2].max(), u[:, 3].max()
    return boxes, status, [float(x0), float(y0), float(x1 - x0), float(y1 - y0)]


def _own_mask(names: tuple[str, ...]) -> np.ndarray:
    return np.array([[n in KEYPOINT_SEGMENTS[k] for n in names] for k in KEYPOINTS], dtype=bool)


def _mask_area(segment_id, scene: FrameScene) -> float:
    ids = np.asarray(segment_id)
    shape = (scene.camera.height, scene.camera.width)
    if ids.shape != shape or ids.dtype.kind not in "iu":
        raise ValueError(f"segment_id must be an integer image of shape {shape} (render.aux_channels' "
                         f"segment_id: 0 background, k + 1 segment k), got {ids.dtype} {ids.shape}")
    return float(np.count_nonzero((ids >= 1) & (ids <= scene.n_shapes)))


def frame_annotation(scene: FrameScene, joints_w, *, segment_id=None) -> dict:
    """The COCO-style annotation of one frame (without ``id``/``image_id``; see docs/ground_truth.md).

    Parameters
    ----------
    scene : FrameScene of the frame (its camera projects, its ellipsoids and floor occlude).
    joints_w : (17, 3) keypoints in {W}, metres (a row of :func:`joint_centres`).
    segment_id : optional (H, W) integer image as ``render.aux_channels(...)["segment_id"]`` (0 background,
        k + 1 = ``scene.names[k]``); if given, ``area`` is the figure's pixel count ("area_source": "mask"),
        else the person box's area ("bbox").

    Returns
    -------
    dict with keypoints (COCO flat list, pixel-index convention), num_keypoints, visibility,
    occluded_by, keypoints_projected, keypoints_3d ({W}), keypoints_camera (OpenCV camera frame), bbox,
    area, area_source, segment_bboxes, segment_status, iscrowd, category_id.

    Raises
    ------
    ValueError
        scene not a FrameScene or without the model's segments; joints_w not finite (17, 3); bad segment_id.
    """
    if not isinstance(scene, FrameScene):
        raise ValueError(f"scene must be a FrameScene (mitsuba_scenes.scene.describe(...)), got "
                         f"{type(scene).__name__}")
    _check_segments(scene.names, "scene")
    joints = check_shape(joints_w, (3,), "joints_w")
    if joints.shape != (len(KEYPOINTS), 3):
        raise ValueError(f"joints_w must have shape ({len(KEYPOINTS)}, 3) (KEYPOINTS order), got {joints.shape}")
    cam = scene.camera
    xy, depth = cam.project(joints)
    with np.errstate(invalid="ignore"):
        in_image = ((depth > cam.near_clip) & (xy[:, 0] >= 0.0) & (xy[:, 0] < cam.width)
                    & (xy[:, 1] >= 0.0) & (xy[:, 1] < cam.height))
    blocked = _occluders(scene, joints, _own_mask(scene.names))
    v = np.where(in_image, np.where(blocked.any(axis=1), 1, 2), 0)
    xy_index = xy - 0.5                                             # COCO keypoints: pixel centres at integers
    flat = np.column_stack([np.where(v[:, None] > 0, xy_index, 0.0), v]).ravel()
    shapes = (*scene.names, "floor")
    E = _extrinsics(cam)
    boxes, status, bbox = _segment_boxes(scene)
    area = (bbox[2] * bbox[3] if bbox is not None else 0.0) if segment_id is None else _mask_area(segment_id, scene)
    return {
        "category_id": 1, "iscrowd": 0,
        "keypoints": [float(x) if i % 3 != 2 else int(x) for i, x in enumerate(flat)],
        "num_keypoints": int(np.count_nonzero(v)),
        "visibility": [int(x) for x in v],
        "occluded_by": [[shapes[n] for n in np.flatnonzero(row)] for row in blocked],
        "keypoints_projected": [p.tolist() if d > 0.0 else None for p, d in zip(xy_index, depth)],
        "keypoints_3d": joints.tolist(),
        "keypoints_camera": (joints @ E[:3, :3].T + E[:3, 3]).tolist(),
        "bbox": bbox, "area": float(area), "area_source": "bbox" if segment_id is None else "mask",
        "segment_bboxes": boxes, "segment_status": status,
    }


_CONVENTIONS = {  # info["conventions"]
    "world_frame": "{W}: z up, floor z = 0, metres",
    "camera_frame": "OpenCV: x image-right, y image-down, z along the view direction, metres",
    "keypoint_pixels": "COCO pixel-index convention: pixel (column i, row j) has its centre at (i, j); "
                       "a keypoint lies on pixel (floor(x + 0.5), floor(y + 0.5)); K maps the camera frame to it",
    "box_pixels": "COCO continuous convention: the image spans [0, W] x [0, H] from its top-left corner; "
                  "[x, y, w, h] = box; a keypoint's continuous position is (x + 0.5, y + 0.5)",
    "visibility": "0: not in the image (x = y = 0); 1: the segment from the eye to the joint meets another "
                  "ellipsoid or the floor; 2: visible. A keypoint's own segments (keypoint_segments) never occlude it",
    "segment_bboxes": "exact amodal bounding box of the part inside the image of each ellipsoid's projected "
                      "outline (dual quadric); null when outside the image or not wholly in front of the eye",
}


def _check_inputs(motion, scenes, file_names, segment_ids) -> None:
    require_motion(motion)
    _check_segments(motion.segments, "motion")
    if not isinstance(scenes, Sequence) or isinstance(scenes, (str, bytes)) or not scenes:
        raise ValueError(f"scenes must be a non-empty sequence of FrameScene, got {type(scenes).__name__}")
    if (not isinstance(file_names, Sequence) or isinstance(file_names, (str, bytes))
            or len(file_names) != len(scenes)):
        raise ValueError(f"file_names must be a sequence of {len(scenes)} file names (one per scene), got "
                         f"{file_names!r:.80}")
    bad = [n for n in file_names if not isinstance(n, str) or not n.strip()]
    if bad or len(set(file_names)) != len(file_names):
        raise ValueError(f"file_names must be distinct non-empty strings, got {bad[:3] or 'duplicates'}")
    if segment_ids is not None and (not isinstance(segment_ids, Sequence) or len(segment_ids) != len(scenes)):
        raise ValueError(f"segment_ids must be None or a sequence of {len(scenes)} segment-id images")
    for i, s in enumerate(scenes):
        if not isinstance(s, FrameScene):
            raise ValueError(f"scenes[{i}] must be a FrameScene, got {type(s).__name__}")
        if s.frame >= motion.n_frames or s.names != tuple(motion.segments) or not np.allclose(
                s.centers, motion.centers[s.frame], rtol=0.0, atol=1e-9):
            raise ValueError(f"scenes[{i}] does not show frame {s.frame} of motion (its segments or ellipsoid "
                             "centres differ from the motion's)")


def sequence_ground_truth(motion, scenes, file_names, *, segment_ids=None) -> dict:
    """The ground-truth document of a rendered sequence (see docs/ground_truth.md).

    Parameters
    ----------
    motion : walker.Motion the scenes were described from (``scene.describe(motion, frame, ...)``).
    scenes : non-empty sequence of FrameScene, one per image, each showing ``motion`` at ``scene.frame``.
    file_names : the image file names, one per scene, distinct (stored as given, e.g. "frame_0000.exr").
    segment_ids : None or one (H, W) segment-id image per scene (``frame_annotation``'s ``segment_id``).

    Returns
    -------
    dict with "info", "categories", "images", "annotations" (image and annotation ids 1, 2, ... in order).

    Raises
    ------
    ValueError
        naming the parameter: not a Motion, scenes not FrameScenes of this motion, file names not one a
        scene or not distinct, segment_ids of the wrong length or shape.
    """
    _check_inputs(motion, scenes, file_names, segment_ids)
    joints = joint_centres(motion, [s.frame for s in scenes])
    images, annotations = [], []
    for i, (scene, name) in enumerate(zip(scenes, file_names)):
        images.append({"id": i + 1, "file_name": name, "width": scene.camera.width,
                       "height": scene.camera.height, "frame": scene.frame, "time_s": scene.time_s,
                       "view": scene.view, "camera": camera_parameters(scene.camera)})
        ann = frame_annotation(scene, joints[i], segment_id=None if segment_ids is None else segment_ids[i])
        annotations.append({"id": i + 1, "image_id": i + 1, **ann})
    info = {"format": FORMAT,
            "description": "walker: ground truth of a rendered walk (COCO keypoints layout, cocodataset.org/#format-data)",
            "units": {"length": "m", "time": "s", "image": "px", "angle": "deg"},
            "conventions": _CONVENTIONS,
            "keypoint_segments": {k: list(v) for k, v in KEYPOINT_SEGMENTS.items()},
            "n_frames_in_motion": motion.n_frames}
    category = {"id": 1, "name": "person", "supercategory": "person", "keypoints": list(KEYPOINTS),
                "skeleton": [[i + 1, j + 1] for i, j in SKELETON]}
    return {"info": info, "categories": [category], "images": images, "annotations": annotations}


def _check_document(document, name: str = "document") -> None:
    if not isinstance(document, Mapping) or not isinstance(document.get("info"), Mapping):
        raise ValueError(f"{name} must be a ground-truth dict (sequence_ground_truth(...)), got "
                         f"{type(document).__name__}")
    if document["info"].get("format") != FORMAT:
        raise ValueError(f"{name}['info']['format'] must be {FORMAT!r}, got {document['info'].get('format')!r}")
    missing = [k for k in ("categories", "images", "annotations") if k not in document]
    if missing:
        raise ValueError(f"{name} lacks the keys {missing}")


def write_ground_truth(path, document, *, overwrite: bool = False) -> Path:
    """Write ``document`` as JSON (UTF-8, compact, no NaN) to ``path`` atomically (``walker.files.write_atomic``:
    a temporary file in the same folder, then moved into place). Returns the Path.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    ValueError
        ``document`` is not a ground-truth dict of :data:`FORMAT` or holds NaN/inf; ``overwrite`` not a bool;
        ``path`` exists and is not a regular file (device, FIFO, socket, symbolic link).
    IsADirectoryError, FileNotFoundError, NotADirectoryError, PermissionError
        as ``walker.files.check_target``.
    """
    check_bool(overwrite, "overwrite")
    _check_document(document)
    try:
        payload = (json.dumps(document, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"document must hold only JSON values (finite numbers, strings, lists, dicts): {exc}") from None
    return write_atomic(path, lambda f: f.write(payload), overwrite=overwrite)


def read_ground_truth(path) -> dict:
    """Read a file written by :func:`write_ground_truth`; ValueError if it is not JSON of :data:`FORMAT`."""
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not a JSON file: {exc}") from None
    _check_document(document, f"the document in {str(path)!r}")
    return document

