"""mitsuba_scenes.ground_truth: COCO-style keypoints, exact visibility and silhouette boxes of a rendered walk.

The rendered truth is the segment-id channel of ``render.aux_channels`` (the NumPy tracer: one ray through
each pixel centre; 0 background, k + 1 = ``scene.names[k]``). A projected keypoint lies somewhere inside its
pixel, up to half a pixel from the centre on each axis, so where the boundary of a segment's image region
passes within half a pixel of the keypoint the centre may see the neighbouring segment; the pixel checks
below therefore accept the 3 x 3 neighbourhood of the keypoint's pixel (Chebyshev distance 1). The toe and
the neck lie on their ellipsoid's surface by definition, so they sit on such a boundary in about half the
frames. The projection itself is checked exactly, against the camera's pixel -> ray map.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from mitsuba_scenes import ground_truth as gt
from mitsuba_scenes.cameras import Camera
from mitsuba_scenes.render import aux_channels
from mitsuba_scenes.scene import FrameScene, describe
from walker import SEGMENTS
from walker.bvh import joint_positions

W, H = 160, 120
FAR_LIMB = ("left_elbow", "left_wrist", "left_knee", "left_ankle")  # far side from the "side" view


def _ids(scene) -> np.ndarray:
    return aux_channels(scene, depth=False, segment_ids=True)["segment_id"].astype(np.int64)


def _own_ids(scene, keypoint: str) -> set[int]:
    return {scene.names.index(n) + 1 for n in gt.KEYPOINT_SEGMENTS[keypoint]}


def _pixel(x: float, y: float) -> tuple[int, int]:
    """The pixel (column, row) of a keypoint in COCO's pixel-index convention (centre of pixel i at i)."""
    return int(np.floor(x + 0.5)), int(np.floor(y + 0.5))


def _around(ids: np.ndarray, i: int, j: int) -> set[int]:
    return set(ids[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2].ravel().tolist())


@pytest.fixture(scope="module")
def walk_frames(short_walk):
    """Per view, every frame of the walk: (scene, annotation, segment-id image)."""
    joints = gt.joint_centres(short_walk)
    out = {}
    for view in ("45", "side"):
        rows = []
        for f in range(short_walk.n_frames):
            scene = describe(short_walk, f, view, W, H)
            rows.append((scene, gt.frame_annotation(scene, joints[f]), _ids(scene)))
        out[view] = rows
    return out


def test_keypoint_tables():
    assert len(gt.KEYPOINTS) == 17 and len(set(gt.KEYPOINTS)) == 17
    assert tuple(gt.KEYPOINT_SEGMENTS) == gt.KEYPOINTS
    assert all(s in SEGMENTS for segs in gt.KEYPOINT_SEGMENTS.values() for s in segs)
    # the skeleton is a tree over all 17 keypoints (16 bones, connected)
    assert len(gt.SKELETON) == 16
    reached, frontier = {0}, [0]
    while frontier:
        k = frontier.pop()
        for i, j in gt.SKELETON:
            for a, b in ((i, j), (j, i)):
                if a == k and b not in reached:
                    reached.add(b)
                    frontier.append(b)
    assert reached == set(range(17))


def test_joint_centres_reuse_the_anchors(short_walk):
    J = gt.joint_centres(short_walk)
    P = joint_positions(short_walk)
    seg = SEGMENTS.index
    assert J.shape == (short_walk.n_frames, 17, 3)
    np.testing.assert_array_equal(J[:, gt.KEYPOINTS.index("right_knee")], P[:, seg("right_shank")])
    np.testing.assert_array_equal(J[:, gt.KEYPOINTS.index("neck")], P[:, seg("head")])
    np.testing.assert_array_equal(J[:, gt.KEYPOINTS.index("head")], short_walk.centers[:, seg("head")])
    k = seg("left_foot")  # the toe is on the foot ellipsoid, ahead of its centre
    toe = J[:, gt.KEYPOINTS.index("left_toe")]
    R, a, c = short_walk.rotations[:, k], short_walk.semi_axes[k], short_walk.centers[:, k]
    u = np.einsum("fji,fj->fi", R, toe - c) / a
    np.testing.assert_allclose(u, np.broadcast_to([1.0, 0.0, 0.0], u.shape), atol=1e-12)
    np.testing.assert_array_equal(gt.joint_centres(short_walk, [7, 3]), J[[7, 3]])


@pytest.mark.parametrize("frames, match", [([-1], r"frames must be in \[0, 100\]"), ([101], "frames must be in"),
                                           ([0.5], "integer frame indices"), ([[1]], "1-D")])
def test_joint_centres_rejects_bad_frames(short_walk, frames, match):
    with pytest.raises(ValueError, match=match):
        gt.joint_centres(short_walk, frames)


def test_projection_matches_the_renderers_rays(walk_frames):
    """A keypoint at (x, y) (pixel-index convention) lies on the camera ray through continuous (x + 1/2, y + 1/2),
    exactly; K and world_to_camera reproduce the keypoints."""
    for scene, ann, _ in walk_frames["45"][::10] + walk_frames["side"][::10]:
        cam = scene.camera
        xy = np.array(ann["keypoints_projected"])
        d = cam.pixel_directions(xy[:, 0], xy[:, 1])
        p = np.array(ann["keypoints_3d"]) - cam.eye
        np.testing.assert_allclose(d, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-12)
        par = gt.camera_parameters(cam)
        T = np.array(par["world_to_camera"])
        q = np.array(ann["keypoints_3d"]) @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(q, ann["keypoints_camera"], atol=1e-12)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        uvw = q @ np.array(par["K"]).T
        np.testing.assert_allclose(uvw[:, :2] / uvw[:, 2:], xy, atol=1e-9)
        assert par["cx"] == W / 2 - 0.5 and par["cy"] == H / 2 - 0.5 and par["fx"] == par["fy"]


@pytest.mark.parametrize("view", ["45", "side"])
def test_visible_keypoints_land_on_their_own_segments(walk_frames, view):
    checked = centre_hits = 0
    for scene, ann, ids in walk_frames[view]:
        kp = np.array(ann["keypoints"]).reshape(-1, 3)
        for k, (x, y, v) in enumerate(kp):
            if v != 2:
                continue
            own = _own_ids(scene, gt.KEYPOINTS[k])
            i, j = _pixel(x, y)
            checked += 1
            centre_hits += ids[j, i] in own
            assert _around(ids, i, j) & own, (view, scene.frame, gt.KEYPOINTS[k], ids[j, i])
    assert checked > 1000
    assert centre_hits > 0.85 * checked  # the neighbourhood is the exception (boundaries), not the rule


def test_visibility_flips_as_the_far_limbs_pass_behind_the_body(walk_frames):
    """Side view: each far-side limb joint is hidden by the body in some frames and seen in others; the
    segment-id channel agrees at the keypoint's pixel centre in both states (in 90 % of the frames; in the
    others the keypoint is within a pixel of a silhouette edge, and its neighbourhood agrees)."""
    for name in FAR_LIMB:
        k = gt.KEYPOINTS.index(name)
        agreed = {1: 0, 2: 0}
        for scene, ann, ids in walk_frames["side"]:
            x, y, v = ann["keypoints"][3 * k:3 * k + 3]
            assert v in (1, 2)
            own = _own_ids(scene, name)
            i, j = _pixel(x, y)
            seen = _around(ids, i, j)
            if v == 2:
                assert seen & own, (name, scene.frame)
            else:
                assert seen - own, (name, scene.frame)  # something else is in front
                assert ann["occluded_by"][k]
            agreed[v] += (ids[j, i] in own) == (v == 2)  # the pixel centre itself agrees
        assert agreed[1] >= 2 and agreed[2] >= 2, (name, agreed)
        assert sum(agreed.values()) >= 0.9 * len(walk_frames["side"]), (name, agreed)


def _alone(scene: FrameScene, k: int) -> FrameScene:
    """``scene`` with only ellipsoid k and no floor."""
    s = slice(k, k + 1)
    return FrameScene(names=(scene.names[k],), centers=scene.centers[s], semi_axes=scene.semi_axes[s],
                      rotations=scene.rotations[s], colors=scene.colors[s], camera=scene.camera,
                      light_position=scene.light_position, light_intensity=scene.light_intensity)


def _check_box_against_pixels(box, mask, scale: int = 1):
    """The box [x, y, w, h] of the outline against the pixels whose centre ray hits the shape in an image
    rendered ``scale`` times larger (continuous pixel coordinates scale with it): their box is within 1 pixel
    of ``box``. One side is exact (every such centre lies inside the outline, so i_min + 1/2 >= x); on the
    other the last pixel centre can miss the outline's thin cap near its extreme point, so the pixel box may
    be up to a pixel smaller."""
    x, y, w, h = np.asarray(box) * scale
    rows, cols = np.nonzero(mask)
    for lo, hi, idx in ((x, x + w, cols), (y, y + h, rows)):
        gap_lo, gap_hi = (idx.min() - lo) / scale, (hi - (idx.max() + 1)) / scale
        edge = -0.5 / scale - 1e-9
        assert edge <= gap_lo < 1.0 and edge <= gap_hi < 1.0, (box, scale, idx.min(), idx.max())


@pytest.mark.parametrize("view", ["45", "side"])
def test_segment_boxes_match_each_segments_pixels(walk_frames, view):
    for scene, ann, ids in walk_frames[view][::25]:
        for k, name in enumerate(scene.names):
            box = ann["segment_bboxes"][name]
            assert ann["segment_status"][name] == "inside"
            _check_box_against_pixels(box, _ids(_alone(scene, k)) == 1)
            x, y, w, h = box  # amodal: the segment's visible pixels in the full image lie inside its box
            rows, cols = np.nonzero(ids == k + 1)
            assert np.all((cols + 0.5 >= x) & (cols + 0.5 <= x + w) & (rows + 0.5 >= y) & (rows + 0.5 <= y + h))
        figure = (ids >= 1) & (ids <= scene.n_shapes)
        _check_box_against_pixels(ann["bbox"], figure)
        assert ann["area_source"] == "bbox" and ann["area"] == pytest.approx(ann["bbox"][2] * ann["bbox"][3])


def test_keypoints_outside_the_image_get_v0(short_walk):
    """A camera close to the chest: the feet are below the image (v = 0, x = y = 0), boxes are clipped or
    null, and a keypoint behind the eye has no projection."""
    full = describe(short_walk, 30, "45", W, H)
    chest = full.centers[SEGMENTS.index("chest")]
    eye = chest + np.array([0.9, -0.9, 0.1])
    scene = describe(short_walk, 30, Camera(eye, chest, (0, 0, 1), 40.0, W, H))
    joints = gt.joint_centres(short_walk, [30])[0]
    ann = gt.frame_annotation(scene, joints)
    kp = np.array(ann["keypoints"]).reshape(-1, 3)
    out = [gt.KEYPOINTS[k] for k in np.flatnonzero(kp[:, 2] == 0)]
    assert {"right_toe", "left_toe", "right_ankle", "left_ankle"} <= set(out)
    assert np.all(kp[kp[:, 2] == 0, :2] == 0.0)
    assert ann["num_keypoints"] == 17 - len(out) and "neck" not in out
    assert ann["segment_status"]["right_foot"] == "outside" and ann["segment_bboxes"]["right_foot"] is None
    assert ann["segment_status"]["left_thigh"] == "clipped"
    x, y, w, h = ann["segment_bboxes"]["left_thigh"]
    assert y + h == H and 0.0 < x < x + w < W
    # The boxes are those of the parts inside the image, not the clipped boxes of the whole outlines. The
    # head's part is a sliver 2 px high whose widest chord is on the image edge y = 0, half a pixel from the
    # nearest row of centres (1.09 px narrower there), so it is checked against a 4x larger render.
    big = describe(short_walk, 30, Camera(eye, chest, (0, 0, 1), 40.0, 4 * W, 4 * H))
    for k, name in enumerate(scene.names):
        if ann["segment_status"][name] in ("inside", "clipped"):
            _check_box_against_pixels(ann["segment_bboxes"][name], _ids(_alone(big, k)) == 1, scale=4)
    x, y, w, h = ann["bbox"]
    assert y == 0.0 and y + h == H and 0.0 <= x < x + w <= W  # the figure runs off the top and the bottom
    behind = joints.copy()
    behind[0] = eye + (eye - chest)  # behind the eye
    ann = gt.frame_annotation(scene, behind)
    assert ann["visibility"][0] == 0 and ann["keypoints_projected"][0] is None


def test_the_floor_occludes_what_is_under_it(walk_frames):
    scene, ann, ids = walk_frames["45"][10]
    joints = np.array(ann["keypoints_3d"])
    k = gt.KEYPOINTS.index("right_toe")
    joints[k] = joints[gt.KEYPOINTS.index("pelvis")] * [1.0, 1.0, 0.0] + [0.6, -0.6, -0.05]  # 5 cm under the floor
    under = gt.frame_annotation(scene, joints)
    assert under["visibility"][k] == 1 and under["occluded_by"][k] == ["floor"]
    i, j = _pixel(*under["keypoints"][3 * k:3 * k + 2])
    assert ids[j, i] == scene.n_shapes + 1  # the floor's id


def test_an_eye_inside_an_ellipsoid_sees_its_inside(short_walk):
    """As the tracer, a ray starting inside an ellipsoid hits its far side: from inside the chest, every
    keypoint beyond the chest's surface is occluded by it."""
    chest = short_walk.centers[20, SEGMENTS.index("chest")]
    joints = gt.joint_centres(short_walk, [20])[0]
    knee = joints[gt.KEYPOINTS.index("left_knee")]
    scene = describe(short_walk, 20, Camera(chest, knee, (0, 0, 1), 60.0, W, H))
    ann = gt.frame_annotation(scene, joints)
    k = gt.KEYPOINTS.index("left_knee")
    assert ann["visibility"][k] == 1 and "chest" in ann["occluded_by"][k]
    i, j = _pixel(*ann["keypoints"][3 * k:3 * k + 2])
    assert _ids(scene)[j, i] in {SEGMENTS.index(n) + 1 for n in ann["occluded_by"][k]}
    assert ann["segment_status"]["chest"] == "behind" and ann["segment_bboxes"]["chest"] is None


def test_mask_area_from_the_segment_ids(walk_frames):
    scene, _, ids = walk_frames["45"][0]
    joints = np.array(walk_frames["45"][0][1]["keypoints_3d"])
    ann = gt.frame_annotation(scene, joints, segment_id=ids)
    assert ann["area_source"] == "mask"
    assert ann["area"] == np.count_nonzero((ids >= 1) & (ids <= scene.n_shapes))
    with pytest.raises(ValueError, match=r"segment_id must be an integer image of shape \(120, 160\)"):
        gt.frame_annotation(scene, joints, segment_id=ids[:10])


def _document(motion, frames=(0, 40, 80)):
    scenes = [describe(motion, f, "45", W, H) for f in frames]
    return gt.sequence_ground_truth(motion, scenes, [f"frame_{f:04d}.exr" for f in frames])


def test_json_round_trip(short_walk, tmp_path):
    doc = _document(short_walk)
    path = gt.write_ground_truth(tmp_path / gt.GROUND_TRUTH_NAME, doc)
    assert path.name == "ground_truth.json"
    text = path.read_text(encoding="utf-8")
    strict = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard JSON constant {c}"))
    assert strict == gt.read_ground_truth(path) == json.loads(json.dumps(doc))
    assert doc["info"]["format"] == gt.FORMAT
    cat = doc["categories"][0]
    assert cat["keypoints"] == list(gt.KEYPOINTS)
    assert cat["skeleton"] == [[i + 1, j + 1] for i, j in gt.SKELETON]
    assert [im["id"] for im in doc["images"]] == [a["image_id"] for a in doc["annotations"]] == [1, 2, 3]
    assert [im["frame"] for im in doc["images"]] == [0, 40, 80]
    assert len(doc["annotations"][1]["keypoints"]) == 51
    assert sorted(os.listdir(tmp_path)) == ["ground_truth.json"]  # no temporary file left


def test_write_refuses_overwrite_and_non_regular_files(short_walk, tmp_path):
    doc = _document(short_walk, (0,))
    path = tmp_path / gt.GROUND_TRUTH_NAME
    path.write_text("old")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        gt.write_ground_truth(path, doc)
    assert path.read_text() == "old"
    gt.write_ground_truth(path, doc, overwrite=True)
    assert gt.read_ground_truth(path) == json.loads(json.dumps(doc))
    link = tmp_path / "link.json"
    link.symlink_to(path)
    with pytest.raises(ValueError, match="not a regular file"):
        gt.write_ground_truth(link, doc, overwrite=True)
    fifo = tmp_path / "fifo.json"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        gt.write_ground_truth(fifo, doc, overwrite=True)
    with pytest.raises(IsADirectoryError):
        gt.write_ground_truth(tmp_path, doc, overwrite=True)
    with pytest.raises(ValueError, match="overwrite must be True or False"):
        gt.write_ground_truth(tmp_path / "x.json", doc, overwrite="yes")
    with pytest.raises(ValueError, match=r"document\['info'\]\['format'\]"):
        gt.write_ground_truth(tmp_path / "x.json", {"info": {"format": "other"}})
    bad = json.loads(json.dumps(doc))
    bad["annotations"][0]["area"] = float("nan")
    with pytest.raises(ValueError, match="only JSON values"):
        gt.write_ground_truth(tmp_path / "x.json", bad)
    assert sorted(os.listdir(tmp_path)) == ["fifo.json", "ground_truth.json", "link.json"]


def test_sequence_rejects_mismatched_inputs(short_walk):
    scenes = [describe(short_walk, f, "45", W, H) for f in (0, 1)]
    names = ["a.exr", "b.exr"]
    cases = [
        ((short_walk, scenes, names[:1]), "file_names must be a sequence of 2"),
        ((short_walk, scenes, "ab"), "file_names must be a sequence"),
        ((short_walk, scenes, ["a.exr", "a.exr"]), "distinct"),
        ((short_walk, [], []), "scenes must be a non-empty sequence"),
        ((short_walk, [scenes[0], "x"], names), r"scenes\[1\] must be a FrameScene"),
        ((object(), scenes, names), "motion must be a walker.Motion"),
    ]
    for args, match in cases:
        with pytest.raises(ValueError, match=match):
            gt.sequence_ground_truth(*args)
    moved = FrameScene(names=scenes[1].names, centers=scenes[1].centers + 0.01, semi_axes=scenes[1].semi_axes,
                       rotations=scenes[1].rotations, colors=scenes[1].colors, camera=scenes[1].camera,
                       light_position=scenes[1].light_position, light_intensity=scenes[1].light_intensity,
                       frame=1)
    with pytest.raises(ValueError, match=r"scenes\[1\] does not show frame 1 of motion"):
        gt.sequence_ground_truth(short_walk, [scenes[0], moved], names)
    with pytest.raises(ValueError, match=r"joints_w must have shape \(17, 3\)"):
        gt.frame_annotation(scenes[0], np.zeros((16, 3)))
    with pytest.raises(ValueError, match="scene must be a FrameScene"):
        gt.frame_annotation(None, np.zeros((17, 3)))
