"""The figure's skeleton: the 16 ellipsoid segments of Section 5, their kinematic tree and the joint groups.

Shared by the model (``walker.body``), the motion container (``walker.motion``) and the exports
(``walker.bvh``), so none of them has to import another for these names.
"""

from __future__ import annotations

__all__ = ["SEGMENTS", "PARENTS", "JOINT_GROUPS", "require_motion"]

#: The 16 ellipsoids of Section 5, in array order.
SEGMENTS: tuple[str, ...] = (
    "head", "chest", "back", "waist",
    "right_upper_arm", "right_forearm", "right_hand",
    "left_upper_arm", "left_forearm", "left_hand",
    "right_thigh", "right_shank", "right_foot",
    "left_thigh", "left_shank", "left_foot",
)

#: Parent of each segment in the kinematic tree (index into SEGMENTS, -1 for the root, the waist).
PARENTS: tuple[int, ...] = (
    2, 3, 1, -1,
    2, 4, 5,
    2, 7, 8,
    3, 10, 11,
    3, 13, 14,
)

#: Keys of ``Motion.joints``: the six subsystems of Section 3.1.
JOINT_GROUPS: tuple[str, ...] = ("right_leg", "left_leg", "right_arm", "left_arm", "body", "head")


def require_motion(motion, name: str = "motion"):
    """``motion`` if it is a ``walker.Motion``; ValueError naming ``name`` otherwise (not an AttributeError from
    deep inside the caller). Read off the class's MRO, so that the exports ``walker.motion`` imports can check
    without importing it back."""
    if not any(c.__name__ == "Motion" and c.__module__ == "walker.motion" for c in type(motion).__mro__):
        raise ValueError(f"{name} must be a walker.Motion (walker.walk(...) or walker.Motion.load(path)), got "
                         f"{type(motion).__name__}")
    return motion
