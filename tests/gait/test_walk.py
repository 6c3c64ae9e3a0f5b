"""walker.gait.walk: argument checks, the Motion contract, progression along the path, the leg phases."""

import importlib

import numpy as np
import pytest

import walker
from walker import gait


@pytest.fixture(scope="module")
def model():
    return walker.HumanModel(1.75)


# -------------------------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kw, match", [
    ({"speed": 0.0}, r"speed must be in \[0\.4\d+, 2\.1\d+\] m/s"),
    ({"speed": -1.0}, r"speed must be in \["),
    ({"speed": 3.0}, r"speed must be in \["),
    ({"speed": np.nan}, "speed must be in"),
    ({"speed": "fast"}, "speed must be a number"),
    ({"steps": 0}, r"steps must be an integer in \[1,"),
    ({"steps": 2.5}, "steps must be an integer"),
    ({"samples_per_step": 1}, r"samples_per_step must be an integer in \[2,"),
    ({"samples_per_step": True}, "samples_per_step must be an integer"),
    ({"path": [[0, 0], [1, 0]]}, "path must be a walker.Path"),
    ({"symmetric": "yes"}, "symmetric must be"),
    ({"fps": 0.5, "samples_per_step": None}, r"fps must be in \[1, 1000\] frames per second"),
    ({"fps": "fast", "samples_per_step": None}, "fps must be a number"),
    ({"fps": True, "samples_per_step": None}, "fps must be a number of frames per second, got True"),
    ({"fps": 30.0}, "pass samples_per_step .* or fps .*, not both"),
    ({"fps": 30.0, "samples_per_step": None, "symmetric": True}, "symmetric must be False or None with fps"),
    ({"fps": 1.0, "samples_per_step": None, "steps": 1}, "fps must give at least 2 frames"),
    ({"speed": True}, "speed must be a real number, got True"),
    ({"speed": np.complex128(1.3)}, "speed must be a real number"),
    ({"speed": None}, "speed must be a number, got None"),
    ({"steps": None}, "steps must be an integer, got None"),
    ({"start": None}, "start must be one of"),
])
def test_walk_rejects_bad_input(model, kw, match):
    args = {"speed": 1.3, "steps": 2, "samples_per_step": 10, **kw}
    with pytest.raises(ValueError, match=match):
        walker.walk(model, **args)


def test_walk_rejects_bad_model_and_path_speeds(model):
    with pytest.raises(ValueError, match="model must be a walker.HumanModel"):
        walker.walk("model", 1.3, 2)
    with pytest.raises(ValueError, match=r"path speeds must be in \["):
        walker.walk(model, 1.3, 2, path=walker.Path([[0, 0], [5, 0], [9, 0]], [1.3, 2.9]))
    with pytest.raises(ValueError, match="symmetric must be False or None"):
        walker.walk(model, 1.3, 2, path=walker.Path([[0, 0], [5, 0], [9, 3]], 1.3), symmetric=True)


# --------------------------------------------------------------------------------------------- memory
def test_walk_refuses_what_does_not_fit_before_planning(model, monkeypatch):
    """The estimate is checked against the memory available before anything is planned or allocated."""
    walk_module = importlib.import_module("walker.gait.walk")
    monkeypatch.setattr(walk_module.GaitPlan, "build", None)  # not reached
    monkeypatch.setattr(walk_module, "available_memory", lambda: 16 * 2 ** 30)
    with pytest.raises(ValueError, match=r"^steps x samples_per_step = 100000 x 100000 make 1e\+10 frames, which "
                                         r"need about 6\d\.\d TiB \(6\.9 kB a frame\), more than the 16\.0 GiB of "
                                         r"memory available: use fewer steps or samples_per_step$"):
        walker.walk(model, 1.3, 100_000, samples_per_step=100_000)  # was MemoryError: 74.5 GiB
    with pytest.raises(ValueError, match=r"^steps = 100000 at fps = 1000 make 5\.\d+e\+07 frames, .* use fewer "
                                         r"steps or a lower fps$"):
        walker.walk(model, 1.3, 100_000, fps=1000.0)
    monkeypatch.setattr(walk_module, "available_memory", lambda: 10 * 2 ** 20)
    with pytest.raises(ValueError, match=r"x 100 make 2e\+03 frames, which need about 14\.\d MiB .* more than "
                                         r"the 10\.0 MiB of memory available"):
        walker.walk(model, 1.3, 20, samples_per_step=100)
    monkeypatch.setattr(walk_module, "available_memory", lambda: None)  # unknown: no check
    monkeypatch.undo()
    assert walker.walk(model, 1.3, 20, samples_per_step=100).n_frames == 2001


@pytest.mark.parametrize("kw", [
    {"steps": 6, "samples_per_step": 400, "symmetric": False},
    {"steps": 12, "samples_per_step": 150, "start": "standing", "stop": "standing"},
    {"steps": 8, "samples_per_step": None, "fps": 240.0},
    {"steps": 10, "samples_per_step": 200, "path": walker.Path([[0, 0], [3, 0], [6, 3]], [1.0, 1.6])},
    {"steps": 10, "samples_per_step": 400},
    {"steps": 1, "samples_per_step": 10, "symmetric": False},
])
def test_memory_estimate_bounds_the_measured_peak(model, kw, monkeypatch):
    """The estimate walk checks is at least its peak (tracemalloc: NumPy's allocations) and at most 4 times it;
    its frame count is exact but for the held frames (estimated) or, with fps, the fewest the walk can have."""
    import tracemalloc

    walk_module = importlib.import_module("walker.gait.walk")
    estimates = []
    estimate = walk_module.estimated_bytes
    monkeypatch.setattr(walk_module, "estimated_bytes", lambda *a: estimates.append(estimate(*a)) or estimates[-1])
    tracemalloc.start()
    try:
        motion = walker.walk(model, 1.3, **kw)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    (frames, need), = estimates
    assert peak <= need <= 4 * peak
    if kw.get("fps") is None:
        assert 0.99 * motion.n_frames <= frames <= 1.01 * motion.n_frames
    else:
        assert 0.8 * motion.n_frames <= frames <= motion.n_frames


# ------------------------------------------------------------------------------------------------ fps
@pytest.mark.parametrize("fps", [24.0, 25.0, 29.97, 60.0])
def test_fps_frames_are_uniform_in_time(model, fps):
    """walk(fps=...): times are k / fps exactly, the walk ends at or just before its closing heel strike, and the
    meta says how it was sampled."""
    m = walker.walk(model, 1.3, 4, fps=fps)
    np.testing.assert_array_equal(m.times, np.arange(m.n_frames) / fps)
    end = 2 * m.meta["cycle_s"]  # 4 steps
    assert end - 1 / fps < m.times[-1] <= end + 1e-12
    assert m.meta["fps"] == fps and m.meta["uniform_time"] is True
    assert m.meta["samples_per_step"] is None and m.meta["symmetric"] is False


def test_fps_on_the_phase_grid_gives_the_phase_uniform_walk(model):
    """At fps = 2 x samples per step / cycle the time grid is the phase grid: the same frames as the
    phase-uniform walk, so fps only changes where the walk is sampled, not the walk."""
    sps = 12
    ref = walker.walk(model, 1.3, 3, sps, symmetric=False)
    m = walker.walk(model, 1.3, 3, fps=2 * sps / ref.meta["cycle_s"])
    assert m.n_frames == ref.n_frames
    np.testing.assert_allclose(m.centers, ref.centers, rtol=0, atol=1e-9)
    for key in walker.JOINT_GROUPS:
        np.testing.assert_allclose(m.joints[key], ref.joints[key], rtol=0, atol=1e-9)
    for side in ("right", "left"):
        np.testing.assert_array_equal(m.phase[side], ref.phase[side])


def test_fps_with_a_speed_change_advances_by_the_local_speed(model):
    """On a path that speeds up, frames uniform in time cover more ground per frame where the walk is faster:
    the pelvis's mean speed over each cycle follows the path's speed."""
    path = walker.Path([[0, 0], [4, 0], [9, 0]], [1.0, 1.6], transition_m=2.0)
    m = walker.walk(model, 1.0, 12, path=path, fps=50.0)
    np.testing.assert_array_equal(m.times, np.arange(m.n_frames) / 50.0)
    x = m.body[:, 0, 3]
    early = (x[50] - x[0]) / 1.0  # first second
    late = (x[-1] - x[-51]) / 1.0  # last second
    assert early == pytest.approx(1.0, rel=0.05) and late == pytest.approx(1.6, rel=0.05)


@pytest.mark.parametrize("fps", [24.0, 30.0])
def test_fps_from_and_into_standing_holds_the_standing_poses(model, fps):
    """The holds last HOLD_S at the frame rate and show the standing poses themselves: the first and last
    frames equal those of the phase-sampled walk (the end between two frames is not frozen mid-step)."""
    m = walker.walk(model, 1.3, 6, start="standing", stop="standing", fps=fps)
    ref = walker.walk(model, 1.3, 6, start="standing", stop="standing")
    np.testing.assert_array_equal(m.times, np.arange(m.n_frames) / fps)
    held = round(0.5 * fps)
    assert m.meta["held_frames_start"] == held and m.meta["held_frames_stop"] == held
    for k in (0, -1):
        np.testing.assert_allclose(m.centers[k], ref.centers[k], rtol=0, atol=1e-9)
        for key in walker.JOINT_GROUPS:
            np.testing.assert_allclose(m.joints[key][k], ref.joints[key][k], rtol=0, atol=1e-9)
        assert m.contact["right"][k] and m.contact["left"][k]
    np.testing.assert_array_equal(m.centers[-held:], np.broadcast_to(m.centers[-1], m.centers[-held:].shape))


# ------------------------------------------------------------------------------------------- contract
def test_motion_contract(model):
    steps, sps = 3, 12
    m = walker.walk(model, 1.3, steps, sps)
    F = steps * sps + 1
    assert m.n_frames == F
    assert m.segments == walker.SEGMENTS
    assert m.centers.shape == (F, 16, 3) and m.rotations.shape == (F, 16, 3, 3)
    assert m.body.shape == (F, 4, 4)
    for k in ("right_leg", "left_leg", "right_arm", "left_arm"):
        assert m.joints[k].shape == (F, 6)
    assert m.joints["body"].shape == (F, 3) and m.joints["head"].shape == (F, 3)
    assert gait.PHASES == ("heel_strike", "foot_flat", "push_off", "swing")
    for side in ("right", "left"):
        assert m.phase[side].shape == (F,) and set(np.unique(m.phase[side])) == {0, 1, 2, 3}
        np.testing.assert_array_equal(m.contact[side], m.phase[side] < 3)
    # times: seconds, uniform for a uniform walk, one cycle = meta cycle_s
    dt = np.diff(m.times)
    np.testing.assert_allclose(dt, m.meta["cycle_s"] / (2 * sps), rtol=1e-12)
    assert m.meta["symmetric"] is True and m.meta["uniform_time"] is True
    # rotations are proper rotations
    RtR = np.einsum("...ji,...jk->...ik", m.rotations, m.rotations)
    np.testing.assert_allclose(RtR, np.broadcast_to(np.eye(3), RtR.shape), atol=1e-12)
    # the ellipsoids are the model's
    np.testing.assert_array_equal(m.semi_axes, model.semi_axes)
    np.testing.assert_array_equal(m.anchors, model.anchors)
    # consistent with the model's forward kinematics
    c, R = model.segment_poses(m.joints, m.body)
    np.testing.assert_allclose(m.centers, c, atol=1e-9)
    np.testing.assert_allclose(m.rotations, R, atol=1e-9)


def test_walk_advances_one_stride_per_cycle_along_the_path(model):
    m = walker.walk(model, 1.3, 4, 10)
    stride = m.meta["stride_m"]
    np.testing.assert_allclose(m.body[20, :3, 3] - m.body[0, :3, 3], [stride, 0, 0], atol=1e-12)
    assert m.meta["step_m"] == pytest.approx(stride / 2)
    # heading of {B}: along +x on the default path
    np.testing.assert_allclose(m.body[:, :3, 0][:, 1], 0.0, atol=1e-12)


def test_phase_sequence_and_half_cycle_offset(model):
    """Phases run 0 -> 1 -> 2 -> 3 -> 0 for each foot, and the left foot is half a cycle behind (Section 4.1)."""
    sps = 20
    m = walker.walk(model, 1.3, 4, sps)
    for side in ("right", "left"):
        p = m.phase[side]
        change = p[1:] != p[:-1]
        assert np.all((p[1:][change] - p[:-1][change]) % 4 == 1)
    np.testing.assert_array_equal(m.phase["left"][:-sps], m.phase["right"][sps:])
    assert m.phase["right"][0] == 0  # the walk starts at a right heel strike


def test_an_infeasible_zigzag_path_says_what_to_change():
    """A 0.3 m zigzag needs turns no leg can make: a ValueError that names the remedy, not a traceback."""
    zigzag = walker.Path(np.c_[np.arange(10) * 0.3, 0.2 * (np.arange(10) % 2)])
    with pytest.raises(ValueError, match="not feasible.*corner_radius"):
        walker.walk(walker.HumanModel(), 1.3, 10, path=zigzag)
