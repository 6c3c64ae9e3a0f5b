"""walker.arms: the two circular arcs of the hand in Figure 10 (Section 4.1), timed by Boulic's shoulder law."""

import numpy as np
import pytest

import walker
from walker.arms import ELBOW_MIN_RAD, arm_arcs, hand_targets, shoulder_swing


@pytest.fixture(scope="module")
def arm():
    model = walker.HumanModel(1.75)
    chain = model.right_arm
    return chain, arm_arcs(chain), chain.fk(model.standing_joints()["right_arm"])[:3, :3]


def test_radii_are_in_the_papers_ranges(arm):
    chain, arcs, _ = arm
    L1, L2, L3 = chain.L1, chain.L2, chain.L3
    assert L1 + L2 < arcs.R1 < L1 + L2 + L3
    assert L1 / 2 + L2 < arcs.R2 < L1 / 2 + L2 + L3 and arcs.R2 == pytest.approx(arcs.R1 - L1 / 2)
    # with the hand in line with the forearm, the elbow is flexed by ELBOW_MIN_RAD at the lowest point
    assert arcs.R1 - L3 == pytest.approx(np.sqrt(L1 ** 2 + L2 ** 2 + 2 * L1 * L2 * np.cos(ELBOW_MIN_RAD)))


def test_swing_timing_and_amplitude():
    """Most extended at the same-side heel strike, most flexed half a cycle later; behind at most 30 deg,
    in front 30-45 deg (Section 4.1)."""
    t = np.linspace(0.0, 1.0, 101)
    for rv in (0.5, 1.4, 2.3):
        g, back, fwd = shoulder_swing(t, rv)
        assert g[0] == -1.0 and g[50] == pytest.approx(1.0)
        assert 0 < np.rad2deg(back) <= 30.0 + 1e-12 and 30.0 - 1e-12 <= np.rad2deg(fwd) <= 45.0 + 1e-12


def test_hand_moves_on_the_two_arcs_and_joins_them_smoothly(arm):
    chain, arcs, R6 = arm
    t = np.linspace(0.0, 1.0, 4001)
    T = hand_targets(arcs, R6, t, 1.4)
    p = T[:, :3, 3]  # {A}: x0 up, z0 forward
    behind = p[:, 2] < 0
    np.testing.assert_allclose(np.linalg.norm(p[behind], axis=1), arcs.R1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p[~behind] - [-chain.L1 / 2, 0, 0], axis=1), arcs.R2, atol=1e-12)
    np.testing.assert_allclose(p[:, 1], 0.0, atol=1e-15)  # in the sagittal plane of the shoulder
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    assert np.abs(np.diff(v, axis=0)).max() < 0.05  # no jump in speed where the arcs meet
    np.testing.assert_allclose(T[:, :3, :3] @ np.swapaxes(T[:, :3, :3], -1, -2),
                               np.broadcast_to(np.eye(3), (len(t), 3, 3)), atol=1e-14)
    assert np.all(np.isfinite(chain.ik(T)).any(axis=(-1, -2)))  # every target is reachable
