"""The limbs follow the plan by closed-form IK (Sections 2, 4.2): legs on the foot poses, arms on Figure 10.

Each limb is solved with its chain's ``ik_nearest``: at every frame the admissible branch (within the joint
limits) nearest the previous frame's, starting from the standing pose. Legs: the dual-elbow chains' tool
frame 6 on the foot pose {F} (through ``HumanModel.foot_tool``). Arms: the elbow chains' tool frame on the
hand arcs of ``walker.arms``; the left arm's targets are the mirror image of the right arm's half a cycle
later, in its mirrored base. Radians, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._geometry import inverse, mirror_frame
from ..arms import ArmArcs, arm_arcs, hand_targets
from .footprints import PHASE_OFFSET
from .pelvis import head_joints
from .transitions import low_speed_amplitude

__all__ = ["solve_chain", "leg_targets", "ArmSwing", "SolvedFrames", "solve_direct"]


def solve_chain(chain, T, q0, what: str) -> np.ndarray:
    """Joints (N, 6) of ``chain`` along tool poses T (N, 4, 4) from ``q0`` (6,); ValueError naming ``what``
    and the remedies where a pose has no admissible solution."""
    q, ok = chain.ik_nearest(T, q0)
    if not np.all(ok):
        i = int(np.argmin(ok))
        raise ValueError(f"speed/path not feasible for this model: no admissible {what} IK solution at "
                         f"sample {i} (joint limits or reach); turns tighter than about 1 m radius or speeds "
                         "near the top of the range can need more than the joints allow: use a larger Path "
                         "corner_radius, fewer sharp waypoints or a lower speed")
    return q


def leg_targets(model, side: str, T_B2W: np.ndarray, q_body: np.ndarray, T_F2W: np.ndarray) -> np.ndarray:
    """Poses (..., 4, 4) of leg ``side``'s DH tool frame 6 in its base {L} that put the foot at T_F2W."""
    return inverse(T_B2W @ model.leg_base(side, q_body)) @ T_F2W @ inverse(model.foot_tool)


@dataclass(frozen=True, eq=False)
class ArmSwing:
    """The hand arcs of a model's arms (``walker.arms``); build with :meth:`of_model`.

    Attributes
    ----------
    arcs : the radii of Figure 10's two arcs for the right arm.
    R6_rest : (3, 3) the right arm's tool orientation in {A} when standing.
    """

    arcs: ArmArcs
    R6_rest: np.ndarray

    @classmethod
    def of_model(cls, model) -> "ArmSwing":
        """The arm swing of a ``walker.HumanModel``."""
        return cls(arm_arcs(model.right_arm), model.right_arm.fk(model.standing_joints()["right_arm"])[:3, :3])

    def targets(self, side: str, phi, rv) -> np.ndarray:
        """Tool poses (..., 4, 4) of arm ``side`` in its base {A} at global phases phi (...) and normalised
        speeds rv: the right arm swings with its own leg's cycle, the left one is its mirror image half a
        cycle later. The swing fades to the hanging arm at rest (``transitions.low_speed_amplitude``)."""
        a = low_speed_amplitude(rv)
        if side == "right":
            return hand_targets(self.arcs, self.R6_rest, phi, rv, a)
        return mirror_frame(hand_targets(self.arcs, self.R6_rest, phi - PHASE_OFFSET[side], rv, a))


@dataclass(frozen=True, eq=False)
class SolvedFrames:
    """The solved walk at F frames: T_B2W (F, 4, 4), joints (``Motion.joints`` keys -> (F, n) radians), leg
    phase labels per side (F,), and the ellipsoids' centres (F, 16, 3) and rotations (F, 16, 3, 3) in {W}."""

    body: np.ndarray
    joints: dict
    phase: dict
    centers: np.ndarray
    rotations: np.ndarray


def solve_direct(plan, phi: np.ndarray) -> SolvedFrames:
    """Every limb solved at every global phase phi (F,) of ``plan`` (a ``plan.GaitPlan``): for turns, speed
    changes, or when the symmetry shortcut is not asked for."""
    model = plan.model
    q0 = model.standing_joints()
    arms = ArmSwing.of_model(model)
    T_B2W, q_body, psi = plan.pelvis.body(phi)
    rv = plan.progression.rv_at_phi(phi)
    joints, phase = {}, {}
    for side in ("right", "left"):
        T_F2W, phase[side], _ = plan.feet[side].at(phi)
        leg, arm = (model.right_leg, model.right_arm) if side == "right" else (model.left_leg, model.left_arm)
        joints[f"{side}_leg"] = solve_chain(leg, leg_targets(model, side, T_B2W, q_body, T_F2W), q0[f"{side}_leg"],
                                            f"{side} leg")
        joints[f"{side}_arm"] = solve_chain(arm, arms.targets(side, phi, rv), q0[f"{side}_arm"], f"{side} arm")
    R_back = T_B2W[..., :3, :3] @ model.back_frame(q_body)[..., :3, :3]
    joints["body"] = q_body
    joints["head"] = head_joints(R_back, psi)
    centers, rotations = model.segment_poses(joints, T_B2W)
    return SolvedFrames(T_B2W, joints, phase, centers, rotations)
