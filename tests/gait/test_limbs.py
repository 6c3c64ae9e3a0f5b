"""walker.gait.limbs: the legs reach the planned feet and the arms the hand arcs of Figure 10, by IK."""

import numpy as np
import pytest

import walker
from walker._geometry import mirror_frame
from walker.gait.limbs import ArmSwing, leg_targets, solve_chain, solve_direct
from walker.gait.plan import GaitPlan
from walker.testing import assert_pose_equal


@pytest.fixture(scope="module")
def plan():
    return GaitPlan.build(walker.HumanModel(1.6), walker.Path([[0, 0], [3, 0], [5, 2]], 1.2), 1.2, 6,
                          periodic=False)


def test_solved_legs_put_the_feet_where_the_plan_does(plan):
    model = plan.model
    phi = np.linspace(0.0, 3.0, 121)
    solved = solve_direct(plan, phi)
    for side in ("right", "left"):
        T_F = plan.feet[side].at(phi)[0]
        chain = model.right_leg if side == "right" else model.left_leg
        T = solved.body @ model.leg_base(side, solved.joints["body"]) @ chain.fk(solved.joints[f"{side}_leg"])
        assert_pose_equal(T @ model.foot_tool, T_F, atol_m=1e-9, atol_rad=1e-9)
        np.testing.assert_array_equal(solved.phase[side], plan.feet[side].at(phi)[1])
    c, R = model.segment_poses(solved.joints, solved.body)
    np.testing.assert_array_equal(c, solved.centers)


def test_left_arm_targets_mirror_the_right_half_a_cycle_later(plan):
    arms = ArmSwing.of_model(plan.model)
    phi = np.linspace(0.0, 1.0, 21)
    np.testing.assert_allclose(arms.targets("left", phi + 0.5, 1.3), mirror_frame(arms.targets("right", phi, 1.3)),
                               atol=1e-15)


def test_an_unreachable_target_names_the_limb_and_the_remedies(plan):
    model = plan.model
    T = leg_targets(model, "right", model.standing_body(), np.zeros(3), np.eye(4))  # the foot at the origin
    T[..., 2, 3] -= 2.0  # two metres below the hip
    with pytest.raises(ValueError, match=r"no admissible right leg IK solution at sample 0.*corner_radius"):
        solve_chain(model.right_leg, T[None], model.standing_joints()["right_leg"], "right leg")
