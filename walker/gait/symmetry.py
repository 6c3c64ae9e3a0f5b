"""The symmetry shortcut of Sections 3.2 and 3.3: in uniform straight walking only the right limbs are solved.

Uniform straight walking is periodic up to a translation by one stride per cycle, and each leg (and arm)
takes the same poses in {B} as the other half a cycle later, mirrored. So the right leg and arm are solved
over one cycle; the left ones are their half-cycle shift through ``mirror_joints`` (the paper's "simple phase
shift"); the figure is posed over that cycle and repeated along the path. The result equals solving every
limb directly (``limbs.solve_direct``) to about 1e-10 rad, phase labels alike (measured: at most 5e-11 rad
over 1.5-1.95 m at 0.8-1.8 m/s, 40 samples per step; the push-off pitch is continuous in the plan).
"""

from __future__ import annotations

import numpy as np

from .limbs import ArmSwing, SolvedFrames, leg_targets, solve_chain
from .pelvis import head_joints

__all__ = ["solve_symmetric"]


def solve_symmetric(plan, n_frames: int, samples_per_step: int) -> SolvedFrames:
    """The walk of ``plan`` (a ``plan.GaitPlan`` of uniform straight walking) at ``n_frames`` frames,
    ``samples_per_step`` per step, from one solved cycle of the right limbs."""
    model = plan.model
    q0 = model.standing_joints()
    n_cyc = 2 * samples_per_step
    phi_c = np.arange(n_cyc) / n_cyc
    T_B_c, qb_c, psi_c = plan.pelvis.body(phi_c)
    T_F_c, lab_c, _ = plan.feet["right"].at(phi_c)
    q_leg_c = solve_chain(model.right_leg, leg_targets(model, "right", T_B_c, qb_c, T_F_c), q0["right_leg"],
                          "right leg")
    arms = ArmSwing.of_model(model)
    q_arm_c = solve_chain(model.right_arm, arms.targets("right", phi_c, plan.progression.rv_at_phi(phi_c)),
                          q0["right_arm"], "right arm")
    half = (np.arange(n_cyc) + samples_per_step) % n_cyc
    R_back_c = T_B_c[..., :3, :3] @ model.back_frame(qb_c)[..., :3, :3]
    # The mirror wraps to (-pi, pi]; the left windows may straddle pi (cos q6 < 0 for the left leg).
    q_left_leg = model.left_leg.in_window(model.right_leg.mirror_joints(q_leg_c[half]))
    q_left_arm = model.left_arm.in_window(model.right_arm.mirror_joints(q_arm_c[half]))
    joints_c = {"right_leg": q_leg_c, "left_leg": q_left_leg, "right_arm": q_arm_c, "left_arm": q_left_arm,
                "body": qb_c, "head": head_joints(R_back_c, psi_c)}
    centers_c, rotations_c = model.segment_poses(joints_c, T_B_c)
    # repeat the cycle, shifted by one stride per cycle along the (straight) path
    idx = np.arange(n_frames) % n_cyc
    _, heading = plan.progression.path.pose_at(0.0)
    stride = plan.progression.s_of_phi(1.0) * np.array([np.cos(heading), np.sin(heading), 0.0])
    shift = (np.arange(n_frames) // n_cyc)[:, None] * stride
    T_B2W = T_B_c[idx]
    T_B2W[..., :3, 3] += shift
    return SolvedFrames(body=T_B2W, joints={k: v[idx] for k, v in joints_c.items()},
                        phase={"right": lab_c[idx], "left": lab_c[half][idx]},
                        centers=centers_c[idx] + shift[:, None, :], rotations=rotations_c[idx])
