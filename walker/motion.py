"""The result of a walk: per-frame poses of the 16 ellipsoids, joint variables and body pose.

Frames as in the paper: {W} world (z up, floor z = 0), {B} body. Lengths in metres, angles in radians,
times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

__all__ = ["SEGMENTS", "PARENTS", "JOINT_GROUPS", "Motion"]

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


@dataclass(frozen=True, eq=False)
class Motion:
    """A sampled walking motion (a contract: rendering and export code read these fields).

    Attributes
    ----------
    times : (F,) seconds from the start of the walk.
    segments : the 16 ellipsoid names, in array order (``SEGMENTS``).
    centers : (F, 16, 3) ellipsoid centres in {W}, metres.
    semi_axes : (16, 3) or (F, 16, 3) semi-axes in metres, along the local axes.
    rotations : (F, 16, 3, 3); column k is the ellipsoid's k-th local axis in {W}.
    joints : mapping of ``JOINT_GROUPS`` names to (F, n) joint variables in radians.
    body : (F, 4, 4) pose of {B} in {W}.
    phase : mapping ``"right"``/``"left"`` to (F,) int leg-phase labels (see ``walker.gait.PHASES``).
    contact : mapping ``"right"``/``"left"`` to (F,) bool, foot on the floor.
    anchors : (16, 3) or None; the point where each segment joins its parent (``PARENTS``), in the
        segment's local ellipsoid coordinates, metres (the waist's is the {B} origin). Used by exports.
    meta : free-form scalars describing how the motion was made (speed, stature, cycle timing...).
    """

    times: np.ndarray
    segments: tuple[str, ...]
    centers: np.ndarray
    semi_axes: np.ndarray
    rotations: np.ndarray
    joints: Mapping[str, np.ndarray]
    body: np.ndarray
    phase: Mapping[str, np.ndarray]
    contact: Mapping[str, np.ndarray]
    anchors: np.ndarray | None = None
    meta: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        F = len(self.times)
        S = len(self.segments)
        if self.centers.shape != (F, S, 3):
            raise ValueError(f"centers must have shape ({F}, {S}, 3), got {self.centers.shape}")
        if self.semi_axes.shape not in ((S, 3), (F, S, 3)):
            raise ValueError(f"semi_axes must have shape ({S}, 3) or ({F}, {S}, 3), got {self.semi_axes.shape}")
        if self.rotations.shape != (F, S, 3, 3):
            raise ValueError(f"rotations must have shape ({F}, {S}, 3, 3), got {self.rotations.shape}")
        if self.body.shape != (F, 4, 4):
            raise ValueError(f"body must have shape ({F}, 4, 4), got {self.body.shape}")

    @property
    def n_frames(self) -> int:
        """Number of frames F."""
        return len(self.times)

    def frame_semi_axes(self, frame: int) -> np.ndarray:
        """(16, 3) semi-axes at ``frame``, metres."""
        return self.semi_axes if self.semi_axes.ndim == 2 else self.semi_axes[frame]
