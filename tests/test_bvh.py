"""BVH export: Euler conventions, a hand-checked file, and read-back by independent readers.

Two readers check the files: ``bvhio`` (PyPI, a test dependency; it composes transforms with PyGLM in
float32) and a small float64 reader written here that composes the channels with Rodrigues rotations, so
neither shares code with walker.bvh.
"""

from __future__ import annotations

import bvhio
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from walker import PARENTS, SEGMENTS, Motion
from walker.testing import axis_angle_matrices as rodrigues
from walker.bvh import EULER_ORDERS, bvh_text, euler_from_matrices, joint_positions, matrices_from_euler

#: {W} -> file axes for up="y": file (x, y, z) = W (x, z, -y).
C_YUP = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])
AXES = {"y": C_YUP, "z": np.eye(3)}
UNIT = {"m": 1.0, "cm": 100.0}
EPS32 = np.finfo(np.float32).eps
E = np.eye(3)


def random_rotations(rng, n):
    return rodrigues(np.array([0.3, -0.5, 0.8]), 0.0) @ np.stack(
        [rodrigues(rng.normal(size=3), a) for a in rng.uniform(-np.pi, np.pi, n)])


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_convention_is_intrinsic_in_channel_order(order):
    """matrices_from_euler(a, "ZXY") = Rz(a0) Rx(a1) Ry(a2), built here by Rodrigues."""
    rng = np.random.default_rng(1)
    ang = rng.uniform(-3, 3, (7, 3))
    want = np.stack([rodrigues(E["XYZ".index(order[0])], a[0]) @ rodrigues(E["XYZ".index(order[1])], a[1])
                     @ rodrigues(E["XYZ".index(order[2])], a[2]) for a in ang])
    np.testing.assert_allclose(matrices_from_euler(ang, order), want, atol=1e-14)


@pytest.mark.parametrize("order", EULER_ORDERS)
def test_euler_round_trip(order):
    rng = np.random.default_rng(2)
    R = random_rotations(rng, 50).reshape(5, 10, 3, 3)
    ang = euler_from_matrices(R, order)
    assert ang.shape == (5, 10, 3)
    assert np.all(np.abs(ang[..., 1]) <= np.pi / 2 + 1e-12)
    np.testing.assert_allclose(matrices_from_euler(ang, order), R, atol=1e-12)


@pytest.mark.parametrize("order", EULER_ORDERS)
@pytest.mark.parametrize("mid", [np.pi / 2, -np.pi / 2])
def test_gimbal_lock_is_handled(order, mid):
    rng = np.random.default_rng(3)
    ang = np.column_stack([rng.uniform(-3, 3, 6), np.full(6, mid), rng.uniform(-3, 3, 6)])
    R = matrices_from_euler(ang, order)
    back = euler_from_matrices(R, order)
    assert np.all(np.isfinite(back))
    np.testing.assert_allclose(back[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(matrices_from_euler(back, order), R, atol=1e-12)


@given(order=st.sampled_from(EULER_ORDERS), first=st.floats(-np.pi, np.pi), last=st.floats(-np.pi, np.pi),
       sign=st.sampled_from([-1.0, 1.0]), gap=st.floats(0.0, 1e-3))
@example(order="ZXY", first=0.3, last=-1.2, sign=1.0, gap=1e-7)
@example(order="XZY", first=-2.0, last=2.5, sign=-1.0, gap=1e-9)
@example(order="YXZ", first=1.0, last=3.0, sign=1.0, gap=1e-13)
def test_round_trip_near_gimbal_lock(order, first, last, sign, gap):
    """Within 1e-3 rad of the lock, on both sides of the 1e-12 switch, the matrix is reproduced to 1e-12."""
    R = matrices_from_euler([first, sign * (np.pi / 2 - gap), last], order)
    back = euler_from_matrices(R, order)
    np.testing.assert_allclose(matrices_from_euler(back, order), R, rtol=0, atol=1e-12)


def test_euler_rejects_bad_input():
    with pytest.raises(ValueError, match="order must be one of"):
        euler_from_matrices(np.eye(3), "XYX")
    with pytest.raises(ValueError, match=r"R must have shape \(\.\.\., 3, 3\)"):
        euler_from_matrices(np.eye(4))
    with pytest.raises(ValueError, match="angles_rad must be finite"):
        matrices_from_euler([0.0, np.nan, 0.0])


def tiny_motion() -> Motion:
    """Waist (root) and one thigh hanging 0.1 m right, 0.05 m below it; two frames 0.5 s apart.

    Frame 0: waist at (1, 2, 3) m, unrotated; thigh frame Ry(90 deg) so its local x points down.
    Frame 1: waist moved to (2, 2, 3) and yawed +90 deg about z; thigh unchanged relative to the waist.
    """
    Ry = rodrigues(E[1], np.pi / 2)
    Rz = rodrigues(E[2], np.pi / 2)
    R_waist = np.stack([np.eye(3), Rz])
    R_thigh = R_waist @ Ry
    p_waist = np.array([[1.0, 2, 3], [2, 2, 3]])
    offset = np.array([0.0, -0.1, -0.05])
    anchors = np.array([[0.0, 0, 0], [-0.2, 0, 0]])
    p_thigh = p_waist + R_waist @ offset
    centers = np.stack([p_waist, p_thigh - R_thigh @ anchors[1]], axis=1)
    body = np.tile(np.eye(4), (2, 1, 1))
    body[:, :3, :3], body[:, :3, 3] = R_waist, p_waist
    return Motion(times=np.array([0.0, 0.5]), segments=("waist", "thigh"), centers=centers,
                  semi_axes=np.array([[0.1, 0.15, 0.1], [0.25, 0.07, 0.07]]),
                  rotations=np.stack([R_waist, R_thigh], axis=1), joints={}, body=body,
                  phase={}, contact={}, anchors=anchors)


def test_tiny_motion_text_line_by_line(tmp_path):
    """Default options (metres, Y-up, euler_order="auto", which picks ZXY as no joint nears its lock).

    Hand derivation (up="y": file = W (x, z, -y); frames relabelled C R C^T):

    root position C (1, 2, 3) = (1, 3, -2), then (2, 3, -2); root rotation I, then C Rz(90) C^T = Ry(90):
    ZXY angles (0, 0, 90). Thigh OFFSET C (0, -0.1, -0.05) = (0, -0.05, 0.1). Thigh relative rotation
    C Ry(90) C^T = Rz(-90) in both frames: (-90, 0, 0). End Site: the anchor (-0.2, 0, 0) mirrored through the
    centre is 0.4 m along local x: C (0.4, 0, 0) = (0.4, 0, 0).
    """
    path = tiny_motion().to_bvh(tmp_path / "tiny.bvh", parents=(-1, 0))
    z = "0.000000000"
    expected = [
        "HIERARCHY",
        "ROOT waist",
        "{",
        f"  OFFSET {z} {z} {z}",
        "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "  JOINT thigh",
        "  {",
        f"    OFFSET {z} -0.050000000 0.100000000",
        "    CHANNELS 3 Zrotation Xrotation Yrotation",
        "    End Site",
        "    {",
        f"      OFFSET 0.400000000 {z} {z}",
        "    }",
        "  }",
        "}",
        "MOTION",
        "Frames: 2",
        "Frame Time: 0.500000000",
        f"1.000000000 3.000000000 -2.000000000 {z} {z} {z} -90.000000000 {z} {z}",
        f"2.000000000 3.000000000 -2.000000000 {z} {z} 90.000000000 -90.000000000 {z} {z}",
    ]
    assert path.read_text().splitlines() == expected


def test_tiny_motion_z_up_centimetres():
    """up="z" keeps {W} axes: thigh OFFSET (0, -10, -5) cm; thigh relative rotation Ry(90): ZXY (0, 0, 90)."""
    lines = bvh_text(tiny_motion(), parents=(-1, 0), up="z", unit="cm").splitlines()
    assert lines[7] == "    OFFSET 0.000000000 -10.000000000 -5.000000000"
    assert lines[-2].split() == ["100.000000000", "200.000000000", "300.000000000", "0.000000000",
                                 "0.000000000", "0.000000000", "0.000000000", "0.000000000", "90.000000000"]


def parse_bvh(text: str):
    """A minimal float64 BVH reader: joint names, parents, offsets, channels and the motion table."""
    tokens = text.split()
    assert tokens[0] == "HIERARCHY"
    names, parents, offsets, channels = [], [], [], []
    stack, i, last = [], 1, None
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[i + 1])
            parents.append(stack[-1] if stack else -1)
            last = len(names) - 1
            i += 2
        elif t == "End":
            last = None
            i += 2
        elif t == "{":
            stack.append(last)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            if last is not None:
                offsets.append([float(v) for v in tokens[i + 1:i + 4]])
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            channels.append(tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:
            raise AssertionError(f"unexpected token {t!r}")
    n_frames = int(tokens[i + 2])
    frame_time = float(tokens[i + 5])
    data = np.array(tokens[i + 6:], dtype=float).reshape(n_frames, -1)
    return names, parents, np.array(offsets), channels, frame_time, data


def world_positions_float64(text: str):
    """Joint positions per frame by composing the channels as the BVH format defines them."""
    names, parents, offsets, channels, frame_time, data = parse_bvh(text)
    F, col = data.shape[0], 0
    G = np.empty((F, len(names), 3, 3))
    P = np.empty((F, len(names), 3))
    for k, chans in enumerate(channels):
        pos = offsets[k] + np.zeros((F, 3))
        rot = np.broadcast_to(np.eye(3), (F, 3, 3))
        for ch in chans:
            v = data[:, col]
            col += 1
            if ch.endswith("position"):
                pos = pos.copy()
                pos[:, "XYZ".index(ch[0])] = v
            else:
                rot = rot @ rodrigues(E["XYZ".index(ch[0])], np.radians(v))
        j = parents[k]
        if j < 0:
            G[:, k], P[:, k] = rot, pos
        else:
            G[:, k] = G[:, j] @ rot
            P[:, k] = P[:, j] + np.einsum("fij,j->fi", G[:, j], offsets[k])
    return names, P, frame_time


@pytest.mark.parametrize("up", ["y", "z"])
@pytest.mark.parametrize("unit", ["m", "cm"])
@pytest.mark.parametrize("order", ["ZXY", "YXZ", "auto"])
def test_float64_reader_recovers_joint_positions(synthetic_motion, up, unit, order):
    """Every joint on every frame to 1e-8 m (text has 9 decimals; chains are <= 7 joints deep)."""
    m = synthetic_motion(n_frames=30)
    names, P, frame_time = world_positions_float64(bvh_text(m, up=up, unit=unit, euler_order=order))
    assert names[0] == "waist" and sorted(names) == sorted(SEGMENTS)
    want = joint_positions(m) @ AXES[up].T * UNIT[unit]
    idx = [SEGMENTS.index(n) for n in names]
    np.testing.assert_allclose(P, want[:, idx], rtol=0, atol=1e-8 * UNIT[unit])
    assert frame_time == pytest.approx(0.04, abs=1e-9)


@pytest.mark.parametrize("up,unit", [("y", "m"), ("y", "cm"), ("z", "m")])
def test_bvhio_reads_the_same_joint_positions(synthetic_motion, tmp_path, up, unit):
    """bvhio works in float32, so the bound is 1e-6 m plus 8 float32 ulps of the coordinate."""
    m = synthetic_motion(n_frames=40, dt=0.05)
    path = m.to_bvh(tmp_path / "walk.bvh", up=up, unit=unit)
    root = bvhio.readAsHierarchy(str(path))
    want = joint_positions(m) @ AXES[up].T * UNIT[unit]
    joints = [j for j, _, _ in root.layout()]
    assert sorted(j.Name for j in joints) == sorted(SEGMENTS)
    checked = 0
    for f in (0, 7, 19, 33, 39):
        root.loadPose(f, recursive=True)
        for j in joints:
            got = np.array(j.PositionWorld, dtype=float)
            ref = want[f, SEGMENTS.index(j.Name)]
            tol = 1e-6 * UNIT[unit] + 8 * EPS32 * np.abs(ref).max()
            assert np.abs(got - ref).max() <= tol, (f, j.Name, got, ref)
            checked += 1
    assert checked == 5 * 16
    container = bvhio.readAsBvh(str(path))
    assert container.FrameCount == 40 and container.FrameTime == pytest.approx(0.05, abs=1e-9)


def test_offsets_are_the_skeleton_offsets(synthetic_motion):
    """OFFSET lines are the joints' constant positions in the parent's frame (relabelled to file axes)."""
    m = synthetic_motion(n_frames=8)
    names, parents, offsets, channels, _, _ = parse_bvh(bvh_text(m, up="y", euler_order="ZXY"))
    true = np.asarray(m.meta["offsets_m"]) @ C_YUP.T
    for k, name in enumerate(names):
        s = SEGMENTS.index(name)
        np.testing.assert_allclose(offsets[k], true[s], atol=1e-9)
        assert parents[k] == -1 if name == "waist" else names[parents[k]] == SEGMENTS[PARENTS[s]]
        assert channels[k][-3:] == ["Zrotation", "Xrotation", "Yrotation"]
    assert channels[0][:3] == ["Xposition", "Yposition", "Zposition"]


def test_auto_order_avoids_gimbal_lock(synthetic_motion):
    """A joint twisting through X = 90 deg (the ZXY lock) gets another order and stays exact."""
    m = synthetic_motion(n_frames=20)
    R = m.rotations.copy()
    twist = rodrigues(E[0], np.linspace(0.2, 1.5, 20))  # about local x, file x for up="z"
    k = SEGMENTS.index("right_hand")
    R[:, k] = R[:, PARENTS[k]] @ twist
    p = joint_positions(m)
    centers = m.centers.copy()
    centers[:, k] = p[:, k] - np.einsum("fij,j->fi", R[:, k], m.anchors[k])
    m2 = Motion(times=m.times, segments=m.segments, centers=centers, semi_axes=m.semi_axes, rotations=R,
                joints=m.joints, body=m.body, phase=m.phase, contact=m.contact, anchors=m.anchors)
    text = bvh_text(m2, up="z", euler_order="auto")
    names, _, _, channels, _, _ = parse_bvh(text)
    assert channels[names.index("right_hand")][1] != "Xrotation"
    _, P, _ = world_positions_float64(text)
    idx = [SEGMENTS.index(n) for n in names]
    np.testing.assert_allclose(P, joint_positions(m2)[:, idx], atol=1e-8)


def test_non_rigid_skeleton_is_refused(synthetic_motion):
    m = synthetic_motion(n_frames=6)
    centers = m.centers.copy()
    centers[3, SEGMENTS.index("left_shank")] += [0.0, 0.0, 2e-5]
    with pytest.raises(ValueError, match="not a rigid skeleton.*'left_shank'.*'left_thigh'"):
        bvh_text(replace(m, centers=centers))
    centers[3, SEGMENTS.index("left_shank")] -= [0.0, 0.0, 1.95e-5]  # 5e-7 m: inside the 1e-6 m tolerance
    bvh_text(replace(m, centers=centers))


def test_bad_input_raises_value_error(synthetic_motion):
    m = synthetic_motion(n_frames=6)
    with pytest.raises(ValueError, match="motion.anchors must be given"):
        bvh_text(replace(m, anchors=None))
    with pytest.raises(ValueError, match="unit must be one of m, cm"):
        bvh_text(m, unit="mm")
    with pytest.raises(ValueError, match="up must be one of y, z"):
        bvh_text(m, up="x")
    with pytest.raises(ValueError, match="euler_order must be one of"):
        bvh_text(m, euler_order="XXY")
    times = m.times.copy()
    times[3] += 0.01
    with pytest.raises(ValueError, match="uniformly spaced"):
        bvh_text(replace(m, times=times))
    one = synthetic_motion(n_frames=1)
    with pytest.raises(ValueError, match="frame_time_s must be given"):
        bvh_text(one)
    assert "Frame Time: 0.033333333" in bvh_text(one, frame_time_s=1 / 30)
    with pytest.raises(ValueError, match="frame_time_s must be in"):
        bvh_text(one, frame_time_s=0.0)
    with pytest.raises(ValueError, match="parents must be given"):
        bvh_text(tiny_motion())
    with pytest.raises(ValueError, match="exactly one root"):
        bvh_text(tiny_motion(), parents=(-1, -1))
    with pytest.raises(ValueError, match="a cycle"):
        bvh_text(synthetic_motion(n_frames=3), parents=(2, 0, 1, -1) + PARENTS[4:])
    R = m.rotations.copy()
    R[2, 5] *= 1.01
    with pytest.raises(ValueError, match="rotation matrices|proper rotations"):
        bvh_text(replace(m, rotations=R))


def test_refuses_to_overwrite(synthetic_motion, tmp_path):
    path = tmp_path / "out.bvh"
    path.write_text("keep me")
    m = synthetic_motion(n_frames=4)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        m.to_bvh(path)
    assert path.read_text() == "keep me"
    m.to_bvh(path, overwrite=True)
    assert path.read_text().startswith("HIERARCHY\nROOT waist\n")


def human_motion(n_frames: int = 24) -> Motion:
    """The real skeleton (walker.HumanModel.segment_poses) with every joint swinging 0.25 rad about the
    standing pose while {B} walks 1.3 m/s along +x; no gait planner involved."""
    from walker import HumanModel

    model = HumanModel(height=1.75)
    t = np.arange(n_frames) / 50.0
    rng = np.random.default_rng(5)
    joints = {k: v + 0.25 * np.sin(2 * np.pi * t[:, None] + rng.uniform(0, 2 * np.pi, len(v)))
              for k, v in model.standing_joints().items()}
    body = np.tile(model.standing_body(), (n_frames, 1, 1))
    body[:, 0, 3] = 1.3 * t
    centers, rotations = model.segment_poses(joints, body)
    return Motion(times=t, segments=SEGMENTS, centers=centers, semi_axes=model.semi_axes, rotations=rotations,
                  joints=joints, body=body, phase={}, contact={}, anchors=model.anchors)


def test_human_model_skeleton_exports_away_from_gimbal_lock(tmp_path):
    """ZXY everywhere would put the thighs, upper arms and hands at X = +-90 deg when standing (and its channels
    then jump); the default per-joint choice keeps every middle angle within +-60 deg and the channels smooth,
    and both readers recover the joints."""
    m = human_motion()
    _, _, _, _, _, data_zxy = parse_bvh(bvh_text(m, euler_order="ZXY"))
    path = m.to_bvh(tmp_path / "human.bvh")
    text = path.read_text()
    names, _, _, channels, _, data = parse_bvh(text)
    col = 0
    for k, chans in enumerate(channels):
        rot = [i for i, ch in enumerate(chans) if ch.endswith("rotation")]
        mid = data[:, col + rot[1]]
        assert np.abs(mid).max() < 60.0, (names[k], chans)
        col += len(chans)
    # 50 frames/s, joints moving <= 0.25 * 2 pi rad/s: channels change smoothly (ZXY flips by 180 deg).
    assert np.abs(np.diff(data[:, 3:], axis=0)).max() < 5.0
    assert np.abs(np.diff(data_zxy[:, 3:], axis=0)).max() > 90.0
    thigh = names.index("right_thigh")
    assert np.abs(np.abs(data_zxy[:, 6 + 3 * (thigh - 1) + 1]) - 90).min() < 20
    _, P, _ = world_positions_float64(text)
    idx = [SEGMENTS.index(n) for n in names]
    np.testing.assert_allclose(P, (joint_positions(m) @ C_YUP.T)[:, idx], atol=1e-8)
    root = bvhio.readAsHierarchy(str(path))
    want = joint_positions(m) @ C_YUP.T
    for f in (0, 11, 23):
        root.loadPose(f, recursive=True)
        for j, _, _ in root.layout():
            ref = want[f, SEGMENTS.index(j.Name)]
            assert np.abs(np.array(j.PositionWorld) - ref).max() <= 1e-6 + 8 * EPS32 * np.abs(ref).max()


def test_real_walk_exports_and_reads_back(tmp_path):
    """walker.walk (2 steps at 1.3 m/s, 25 samples per step): both readers recover every joint; the root's
    position channels are the {B} origin (the waist's anchor) in file axes."""
    from walker import HumanModel, walk

    m = walk(HumanModel(height=1.75), 1.3, 2, samples_per_step=25)
    path = m.to_bvh(tmp_path / "walk.bvh")
    text = path.read_text()
    names, _, _, _, frame_time, data = parse_bvh(text)
    assert data.shape[0] == m.n_frames
    assert frame_time == pytest.approx(m.times[1] - m.times[0], abs=1e-9)
    np.testing.assert_allclose(data[:, :3], m.body[:, :3, 3] @ C_YUP.T, atol=1e-9)
    _, P, _ = world_positions_float64(text)
    want = joint_positions(m) @ C_YUP.T
    np.testing.assert_allclose(P, want[:, [SEGMENTS.index(n) for n in names]], atol=1e-8)
    root = bvhio.readAsHierarchy(str(path))
    for f in (0, m.n_frames // 3, m.n_frames - 1):
        root.loadPose(f, recursive=True)
        for j, _, _ in root.layout():
            ref = want[f, SEGMENTS.index(j.Name)]
            assert np.abs(np.array(j.PositionWorld) - ref).max() <= 1e-6 + 8 * EPS32 * np.abs(ref).max()


@pytest.mark.parametrize("fps, line", [(24.0, "Frame Time: 0.041666667"), (30.0, "Frame Time: 0.033333333"),
                                       (25.0, "Frame Time: 0.040000000")])
def test_a_walk_at_a_frame_rate_exports_that_frame_time(fps, line):
    """walk(fps=...) frames are k / fps seconds, so the BVH plays at that rate in Blender or MotionBuilder
    (which read the frame rate as 1 / Frame Time)."""
    from walker import HumanModel, walk

    m = walk(HumanModel(1.75), 1.3, 2, fps=fps)
    text = bvh_text(m)
    assert line in text.splitlines()
    assert float(line.split(":")[1]) == pytest.approx(1.0 / fps, abs=5e-10)  # exact to the 9 decimals written


@pytest.fixture(scope="module")
def short_walk():
    from walker import HumanModel, walk

    return walk(HumanModel(1.75), 1.3, 1, samples_per_step=10)


@pytest.mark.parametrize("kwargs, name", [
    *[({"motion": m}, "motion must be a walker.Motion") for m in (None, "walk.npz", {}, 5, [0])],
    *[({"frame_time_s": t}, r"frame_time_s must be (in \(0, 3600\] s|a)") for t in
      (1e300, 3601.0, 0.0, -1.0, float("nan"), float("inf"), "x", True)],
    *[({"unit": u}, "unit must be one of") for u in ([], {}, "km", None)],
    *[({"up": u}, "up must be one of") for u in ([], {}, "x", None)],
    *[({"parents": p}, "parents") for p in ("abc", 5, [1.5] * 16, [True] * 16, [None] * 16)],
], ids=repr)
@pytest.mark.parametrize("write", [False, True])
def test_hostile_inputs_are_refused_naming_the_parameter(short_walk, tmp_path, kwargs, name, write):
    """Hostile inputs: a ValueError naming the parameter, before anything is written."""
    from walker.bvh import write_bvh

    kwargs = dict(kwargs)
    motion = kwargs.pop("motion", short_walk)
    target = tmp_path / "a.bvh"
    with pytest.raises(ValueError, match=name):
        if write:
            write_bvh(motion, target, **kwargs)
        else:
            bvh_text(motion, **kwargs)
    assert not target.exists()
