"""walker.gait.footprints: where each foot is put down and each stance's timing."""

import numpy as np
import pytest

import walker
from walker.gait.boulic import cycle_laws
from walker.gait.foot_roll import FootRoll
from walker.gait.footprints import (HEEL_STRIKE_PITCH_MAX_RAD, STEP_WIDTH_PER_M, T_FOOT_FLAT, TOE_OUT_RAD, Footprints,
                                    t_over_ankle)
from walker.gait.progression import Progression


@pytest.fixture(scope="module")
def setup():
    model = walker.HumanModel(1.75)
    prog = Progression.along(walker.Path.straight(), 1.3, model.hip_height, 6)
    roll = FootRoll.of_model(model)
    width = STEP_WIDTH_PER_M * model.height
    feet = {side: Footprints.plan(side, prog, width, roll, range(-2, 6)) for side in ("right", "left")}
    return model, prog, roll, feet


def test_footprints_are_half_a_stride_apart_a_step_width_across_and_toe_out(setup):
    model, prog, roll, feet = setup
    ankles = {}
    for side in ("right", "left"):
        contact, heading = feet[side].at(np.arange(0, 4.0))
        ankles[side] = roll.ankle(contact, heading, np.zeros(4))
        np.testing.assert_allclose(heading, (-1 if side == "right" else 1) * TOE_OUT_RAD)  # toes out
        np.testing.assert_array_equal(contact[:, 2], 0.0)
    stride = prog.stride_m
    np.testing.assert_allclose(np.diff(ankles["right"][:, 0]), stride, rtol=1e-12)
    np.testing.assert_allclose(ankles["left"][:, 0] - ankles["right"][:, 0], stride / 2, rtol=1e-12)
    np.testing.assert_allclose(ankles["left"][:, 1] - ankles["right"][:, 1], STEP_WIDTH_PER_M * model.height,
                               atol=1e-15)
    assert 0.07 <= STEP_WIDTH_PER_M * model.height <= 0.12  # adult step width (Perry & Burnfield 2010)
    assert np.deg2rad(5.0) <= TOE_OUT_RAD <= np.deg2rad(10.0)  # adult foot progression: 5-10 deg toe-out


def test_stance_timing(setup):
    _, prog, _, feet = setup
    rv, t_to, t_ho, pitch = feet["right"].timing(np.arange(-2, 6.0))
    np.testing.assert_allclose(rv, prog.rv_at_phi(0.0))
    np.testing.assert_allclose(t_to, cycle_laws(rv).stance_fraction)  # Boulic's Ds / Dc
    assert np.all((t_ho >= T_FOOT_FLAT + 0.1) & (t_ho <= 1.0 - t_to) & (t_ho > t_over_ankle(rv)))
    assert np.all((pitch > 0) & (pitch <= HEEL_STRIKE_PITCH_MAX_RAD))


def test_stances_outside_the_plan_are_an_error(setup):
    _, _, _, feet = setup
    with pytest.raises(IndexError, match="outside the planned -2..5"):
        feet["left"].timing(np.array([0.0, 6.0]))
    with pytest.raises(IndexError):
        feet["left"].at(-3.0)
