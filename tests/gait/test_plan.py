"""walker.gait.plan: one walk's plan, built in dependency order and frozen."""

import dataclasses

import numpy as np
import pytest

import walker
from walker.gait.plan import GaitPlan


def test_the_plan_is_frozen_and_its_parts_share_one_pelvis():
    plan = GaitPlan.build(walker.HumanModel(1.75), walker.Path.straight(), 1.3, 4, periodic=True)
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.pelvis = None
    for side in ("right", "left"):
        assert plan.feet[side].stance.pelvis is plan.pelvis and plan.feet[side].swing.stance is plan.feet[side].stance
    phi = np.linspace(0.0, 2.0, 41)
    np.testing.assert_array_equal(plan.pelvis.body(phi)[0][:, 2, 3], plan.pelvis.height(phi))
    assert np.all((plan.pelvis.height(phi) > 0.8) & (plan.pelvis.height(phi) < plan.model.hip_height))
