"""walker.gait.feet: each foot's track over the gait phase, its four phases (Section 4.1) and floor contact."""

import numpy as np
import pytest

import walker
from walker.gait.feet import PHASES
from walker.gait.footprints import T_FOOT_FLAT
from walker.gait.plan import GaitPlan


@pytest.fixture(scope="module")
def plan():
    return GaitPlan.build(walker.HumanModel(1.75), walker.Path.straight(), 1.3, 6, periodic=True)


def test_phases_run_in_order_with_their_boundaries(plan):
    assert PHASES == ("heel_strike", "foot_flat", "push_off", "swing")
    phi = np.linspace(1.0, 2.0, 2001)[:-1]
    T, label, contact = plan.feet["right"].at(phi)
    t = phi - 1.0
    t_to = float(plan.feet["right"].stance.footprints.timing(1.0)[1])
    np.testing.assert_array_equal(label[t < T_FOOT_FLAT], 0)
    np.testing.assert_array_equal(label[t >= t_to], 3)
    np.testing.assert_array_equal(contact, label < 3)
    change = np.flatnonzero(np.diff(label))
    assert list(label[change + 1]) == [1, 2, 3]  # one pass through 0 -> 1 -> 2 -> 3 per cycle
    assert T.shape == (2000, 4, 4)


def test_left_foot_is_the_right_one_half_a_cycle_later(plan):
    phi = np.linspace(1.0, 2.0, 101)
    T_r, lab_r, _ = plan.feet["right"].at(phi)
    T_l, lab_l, _ = plan.feet["left"].at(phi + 0.5)
    np.testing.assert_array_equal(lab_r, lab_l)
    mirrored = T_r.copy()
    mirrored[:, 1, 3] = -mirrored[:, 1, 3]  # the straight path runs along +x: left = right mirrored in y
    np.testing.assert_allclose(T_l[:, 0, 3] - mirrored[:, 0, 3], plan.progression.stride_m / 2, atol=1e-9)
    np.testing.assert_allclose(T_l[:, 1:3, 3], mirrored[:, 1:3, 3], atol=1e-9)
