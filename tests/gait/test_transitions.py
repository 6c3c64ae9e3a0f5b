"""walker.gait.transitions and walk(start=, stop=): walks that start from and stop into quiet standing.

The constraints every walk keeps (joint limits, floor, no slip, bounded rates) are checked on these walks too,
in tests/test_walk_constraints.py (its ``+standing`` walks); here the standing poses, the ramps and the
return to the steady gait.
"""

import numpy as np
import pytest

import walker
from walker import gait
from walker.gait.plan import GaitPlan
from walker.arms import arm_arcs, hand_targets
from walker.gait.boulic import RV_RANGE, cycle_laws
from walker.gait.footprints import STEP_WIDTH_PER_M
from walker.gait.knee import KNEE_MIN_FLEXION_RAD
from walker.gait.transitions import (HOLD_S, RAMP_ACCEL_MAX_M_S2, RAMP_CYCLES_MIN, START_PHASE, START_RAMP_FROM,
                                     STOP_RAMP_TO, SpeedEnvelope, low_speed_amplitude, ramp_cycles)

SPS = 20
SPEED = 1.3


@pytest.fixture(scope="module")
def model():
    return walker.HumanModel(1.75)


@pytest.fixture(scope="module")
def both(model):
    return walker.walk(model, SPEED, 8, SPS, start="standing", stop="standing")


@pytest.fixture(scope="module")
def steady(model):
    return walker.walk(model, SPEED, 8, SPS, symmetric=False)


def _ankles(m, i):
    """Ankle joint centres of both feet at frame i, {W} metres: (right, left)."""
    out = []
    for side in ("right", "left"):
        f = walker.SEGMENTS.index(f"{side}_foot")
        out.append(m.centers[i, f] + m.rotations[i, f] @ m.anchors[f])
    return out


def _heel_strikes(m):
    """Frames of the heel strikes of both feet in time order (swing -> stance)."""
    out = []
    for side in ("right", "left"):
        p = m.phase[side]
        out += list(np.where((p[1:] < 3) & (p[:-1] == 3))[0] + 1)
    return sorted(out)


# ----------------------------------------------------------------------------------------- the laws
def test_low_speed_amplitude_fades_to_rest():
    rv = np.array([0.0, 0.25 * RV_RANGE[0], RV_RANGE[0], 1.0, 2.0])
    np.testing.assert_allclose(low_speed_amplitude(rv), [0.0, 0.15625, 1.0, 1.0, 1.0])
    h = 1e-6  # C1 where it reaches 1: the walk's own speeds are untouched
    assert (1.0 - low_speed_amplitude(RV_RANGE[0] - h)) / h < 1e-4


def test_speed_envelope_rises_and_falls_as_smootherstep_ramps():
    env = SpeedEnvelope(True, True, 6.0, 1.2, 1.5)
    phi = np.linspace(-1.0, 7.0, 8001)
    e = env(phi)
    assert np.all(e[phi <= START_RAMP_FROM] == 0.0) and np.all(e[phi >= 6.0 + STOP_RAMP_TO] == 0.0)
    full = (phi >= START_RAMP_FROM + 1.2) & (phi <= 6.0 + STOP_RAMP_TO - 1.5)
    assert np.all(e[full] == 1.0) and np.all((e >= 0.0) & (e <= 1.0))
    rising = phi <= 2.0
    assert np.all(np.diff(e[rising]) >= 0.0) and np.all(np.diff(e[~rising]) <= 0.0)
    h = 1e-4  # speed and acceleration continuous: e grows as 10 (h / ramp)^3 from the ramp's start
    assert env(START_RAMP_FROM + h) == pytest.approx(10 * (h / 1.2) ** 3, rel=1e-3)
    assert np.gradient(e, phi).max() == pytest.approx(1.875 / 1.2, rel=1e-3)  # the smootherstep's peak slope
    assert env.phi_first == START_PHASE and env.holds == (START_PHASE, 6.0)
    assert SpeedEnvelope(False, True, 6.0).phi_first == 0.0
    assert env.min_steps == int(np.ceil(2 * (START_RAMP_FROM + 1.2 - STOP_RAMP_TO + 1.5)))


@pytest.mark.parametrize("height, speed", [(1.75, 1.3), (1.5, 1.8), (1.95, 0.8)])
def test_ramps_keep_the_acceleration_within_bounds(height, speed):
    """The smootherstep's peak acceleration 1.875 v / (ramp Dc) stays within RAMP_ACCEL_MAX_M_S2 (adults start
    and stop at 1-2 m/s^2), the ramp at least RAMP_CYCLES_MIN: on the planned progression exactly, and on the
    body's speed over a sliding cycle within 10 % (Boulic's fore/aft oscillation changes with the speed)."""
    model = walker.HumanModel(height)
    dc = float(cycle_laws(speed / model.hip_height).cycle_s)
    ramp = ramp_cycles(speed, dc)
    assert ramp >= RAMP_CYCLES_MIN
    assert 1.875 * speed / (ramp * dc) <= RAMP_ACCEL_MAX_M_S2 + 1e-12
    steps = gait.min_steps(model, speed, start="standing", stop="standing")
    plan = GaitPlan.build(model, walker.Path.straight(), speed, steps, periodic=False,
                          envelope=SpeedEnvelope(True, True, steps / 2, ramp, ramp))
    phi = np.linspace(START_PHASE, steps / 2, 4001)
    v, t = plan.progression.speed_at_phi(phi), plan.progression.time_of_phi(phi)
    assert np.abs(np.diff(v) / np.diff(t)).max() <= RAMP_ACCEL_MAX_M_S2 * (1 + 1e-3)
    m = walker.walk(model, speed, steps, SPS, start="standing", stop="standing")
    x = m.body[:, 0, 3]
    cycle = 2 * SPS  # frames per cycle
    v = (x[cycle:] - x[:-cycle]) / (m.times[cycle:] - m.times[:-cycle])
    a = np.diff(v) / np.diff(m.times[cycle // 2:-cycle // 2])
    assert np.abs(a).max() <= 1.1 * RAMP_ACCEL_MAX_M_S2


# ------------------------------------------------------------------------------- standing at the ends
@pytest.mark.parametrize("end", ["start", "stop"])
def test_quiet_standing_at_both_ends(both, model, end):
    """Held for HOLD_S: still, both feet flat on the floor side by side at the step width (double support,
    foot-flat labels), knees at KNEE_MIN_FLEXION_RAD, arms hanging at the bottom of Figure 10's arcs."""
    m = both
    n = m.meta[f"held_frames_{end}"]
    dt = m.times[1] - m.times[0]
    assert n == round(HOLD_S / dt) and n > 0
    frames = np.arange(n + 1) if end == "start" else np.arange(m.n_frames - n - 1, m.n_frames)
    for key in walker.JOINT_GROUPS:
        q = m.joints[key][frames]
        np.testing.assert_array_equal(q, np.broadcast_to(q[0], q.shape), err_msg=key)
    np.testing.assert_array_equal(m.centers[frames], np.broadcast_to(m.centers[frames[0]], (len(frames), 16, 3)))
    i = frames[0]
    for side in ("right", "left"):
        assert np.all(m.phase[side][frames] == 1) and np.all(m.contact[side][frames])
        f = walker.SEGMENTS.index(f"{side}_foot")
        assert m.rotations[i, f, 2, 2] == pytest.approx(1.0, abs=1e-12)  # sole horizontal
        low = m.centers[i, f, 2] - np.sqrt(np.sum((m.rotations[i, f, 2, :] * m.semi_axes[f]) ** 2))
        assert low == pytest.approx(0.0, abs=1e-9)
    right, left = _ankles(m, i)
    heading = m.body[i, :2, 0] / np.linalg.norm(m.body[i, :2, 0])
    d = left[:2] - right[:2]
    assert abs(d @ heading) < 1e-9  # side by side
    assert heading[0] * d[1] - heading[1] * d[0] == pytest.approx(STEP_WIDTH_PER_M * model.height, abs=1e-9)
    knees = [-m.joints["right_leg"][i, 3], m.joints["left_leg"][i, 3]]
    np.testing.assert_allclose(knees, KNEE_MIN_FLEXION_RAD, atol=1e-6)
    hanging = hand_targets(arm_arcs(model.right_arm), model.right_arm.fk(model.standing_joints()["right_arm"])[:3, :3],
                           0.0, 0.0, 0.0)
    np.testing.assert_allclose(model.right_arm.fk(m.joints["right_arm"][i]), hanging, atol=1e-9)


def test_speed_is_zero_then_rises_and_falls_continuously(both, steady):
    """From rest to the steady speed and back: the body's speed over a sliding cycle (which removes Boulic's
    fore/aft oscillation) rises without a jump, reaches the steady walk's within 1 % and returns to 0."""
    x = both.body[:, 0, 3]
    n0, n1 = both.meta["held_frames_start"], both.meta["held_frames_stop"]
    np.testing.assert_array_equal(np.diff(x[:n0 + 1]), 0.0)
    np.testing.assert_array_equal(np.diff(x[-n1 - 1:]), 0.0)
    c = 2 * SPS
    v = (x[c:] - x[:-c]) / (both.times[c:] - both.times[:-c])
    v_steady = steady.meta["speed_m_s"]
    assert v.max() == pytest.approx(v_steady, rel=0.01)
    dv = np.abs(np.diff(v))
    assert dv.max() <= 1.1 * RAMP_ACCEL_MAX_M_S2 * (both.times[1] - both.times[0])  # no jump
    assert v[0] < 0.1 * v_steady and v[-1] < 0.1 * v_steady  # the windows reach into the first / last step


def test_short_first_step_then_the_steady_gait(model, steady):
    """The first step (right foot, from standing) is shorter than half a steady step; from the second on the
    steps are steady, and a cycle after the ramp every joint is the steady walk's at the same phase (the
    figure is the steady one moved back along the path)."""
    m = walker.walk(model, SPEED, 8, SPS, start="standing", symmetric=False)
    n = m.meta["held_frames_start"]
    strikes = _heel_strikes(m)
    x = [_ankles(m, i)[0 if k % 2 == 0 else 1][0] for k, i in enumerate(strikes)]
    steps = np.diff(np.r_[0.0, x])
    step = steady.meta["step_m"]
    assert steps[0] < 0.5 * step
    np.testing.assert_allclose(steps[2:], step, rtol=0.03)
    env = SpeedEnvelope(True, False, 4.0, ramp_cycles(SPEED, steady.meta["cycle_s"]))
    phi_steady = env.start_ramp_end + 1.0
    j = np.arange(int(np.ceil(phi_steady * 2 * SPS)), steady.n_frames)  # steady frames at phi = j / (2 SPS)
    i = n + j - int(round(START_PHASE * 2 * SPS))
    for key in walker.JOINT_GROUPS:
        np.testing.assert_allclose(m.joints[key][i], steady.joints[key][j], atol=1e-7, err_msg=key)


def test_the_last_step_closes_the_feet(both, steady):
    """Stopping, the speed falls over about two steps and the last one, shorter than half a steady step,
    brings the trailing foot beside the other."""
    strikes = _heel_strikes(both)
    last, before = strikes[-1], strikes[-2]
    side_last = "right" if both.phase["right"][last] < 3 and both.phase["right"][last - 1] == 3 else "left"
    a_last = _ankles(both, both.n_frames - 1)
    a_prev = _ankles(both, before)
    k = 0 if side_last == "right" else 1
    closing = a_last[k][0] - a_prev[k][0]  # where that foot stood before its last swing
    assert 0.0 < closing - (a_last[1 - k][0] - a_last[k][0]) < 0.5 * 2 * steady.meta["step_m"]
    assert abs(a_last[0][0] - a_last[1][0]) < 1e-9


def test_turning_path_from_and_into_standing(model):
    """On a turning path the feet stand side by side across the path's heading at its start and at the end."""
    path = walker.Path([[0, 0], [2, 0], [4, 2], [4, 5]], SPEED)
    steps = max(10, gait.min_steps(model, SPEED, path, start="standing", stop="standing"))
    m = walker.walk(model, SPEED, steps, SPS, path=path, start="standing", stop="standing")
    for i in (0, m.n_frames - 1):
        heading = m.body[i, :2, 0] / np.linalg.norm(m.body[i, :2, 0])
        right, left = _ankles(m, i)
        assert abs((left - right)[:2] @ heading) < 1e-9
    assert np.linalg.norm(m.body[0, :2, 3]) < 1e-9  # the walk starts at the path's origin


# ----------------------------------------------------------------------------------------- the API
def test_start_and_stop_are_checked(model):
    with pytest.raises(ValueError, match="start must be one of 'steady', 'standing'"):
        walker.walk(model, SPEED, 6, SPS, start="running")
    with pytest.raises(ValueError, match="stop must be one of"):
        walker.walk(model, SPEED, 6, SPS, stop=None)
    with pytest.raises(ValueError, match="symmetric must be False or None for a walk with start or stop"):
        walker.walk(model, SPEED, 6, SPS, start="standing", symmetric=True)
    need = gait.min_steps(model, SPEED, start="standing", stop="standing")
    assert need > 1 and gait.min_steps(model, SPEED) == 1
    with pytest.raises(ValueError, match=f"steps must be at least {need} for start='standing' and stop='standing'"):
        walker.walk(model, SPEED, need - 1, SPS, start="standing", stop="standing")


def test_meta_names_the_ends(both, steady):
    assert (both.meta["start"], both.meta["stop"]) == ("standing", "standing")
    assert (steady.meta["start"], steady.meta["held_frames_start"]) == ("steady", 0)
    assert both.meta["speed_m_s"] == steady.meta["speed_m_s"] and both.meta["symmetric"] is False
    n = both.meta["held_frames_start"] + both.meta["held_frames_stop"]
    assert both.n_frames == (8 + 1) * SPS + 1 + n  # one extra step: the first, from standing
    assert both.times[0] == 0.0 and np.all(np.diff(both.times) > 0)
