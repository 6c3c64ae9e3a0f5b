"""Test helpers for the rendering tests: a real short walk and synthetic figures (any heading, any length).

The synthetic motion is 16 ellipsoids placed by hand (a standing figure about 1.75 m tall, limbs swinging
about the y axis) that moves along +x at 1.3 m/s; only the Motion contract matters to the renderer.
"""

from __future__ import annotations

import numpy as np

from walker import SEGMENTS, Motion

# name: (centre at rest in {B}-like coordinates with the hip midpoint at (0, 0, 0.9) m, semi-axes m)
_REST = {
    "head": ((0.0, 0.0, 1.62), (0.09, 0.075, 0.115)),
    "chest": ((0.02, 0.0, 1.33), (0.11, 0.17, 0.12)),
    "back": ((-0.03, 0.0, 1.28), (0.08, 0.15, 0.16)),
    "waist": ((0.0, 0.0, 1.0), (0.11, 0.16, 0.11)),
    "right_upper_arm": ((0.0, -0.21, 1.28), (0.05, 0.05, 0.15)),
    "right_forearm": ((0.0, -0.21, 1.0), (0.04, 0.04, 0.13)),
    "right_hand": ((0.0, -0.21, 0.8), (0.025, 0.04, 0.08)),
    "left_upper_arm": ((0.0, 0.21, 1.28), (0.05, 0.05, 0.15)),
    "left_forearm": ((0.0, 0.21, 1.0), (0.04, 0.04, 0.13)),
    "left_hand": ((0.0, 0.21, 0.8), (0.025, 0.04, 0.08)),
    "right_thigh": ((0.0, -0.09, 0.7), (0.07, 0.07, 0.21)),
    "right_shank": ((0.0, -0.09, 0.3), (0.05, 0.05, 0.2)),
    "right_foot": ((0.05, -0.09, 0.04), (0.12, 0.045, 0.04)),
    "left_thigh": ((0.0, 0.09, 0.7), (0.07, 0.07, 0.21)),
    "left_shank": ((0.0, 0.09, 0.3), (0.05, 0.05, 0.2)),
    "left_foot": ((0.05, 0.09, 0.04), (0.12, 0.045, 0.04)),
}


def _rot_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 2], R[..., 1, 1], R[..., 2, 0], R[..., 2, 2] = c, s, 1.0, -s, c
    return R


def _rot_z(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def synthetic_walk(n_frames: int = 8, speed: float = 1.3, heading_rad: float = 0.0) -> Motion:
    """A hand-made Motion: the figure translates along ``heading_rad`` (from +x) and swings its limbs.

    Each limb segment is rotated about its own centre by a swing angle about the body y axis, plus a
    small fixed tilt, so the ellipsoids are genuinely rotated (not axis-aligned).
    """
    t = np.arange(n_frames) / 25.0
    phase = 2 * np.pi * t / 1.1
    c0 = np.array([_REST[n][0] for n in SEGMENTS])
    a = np.array([_REST[n][1] for n in SEGMENTS])
    swing = np.zeros((n_frames, 16))
    sign = {"right": 1.0, "left": -1.0}
    for k, name in enumerate(SEGMENTS):
        side = name.split("_")[0]
        if name.endswith(("thigh", "shank", "foot")):
            swing[:, k] = 0.35 * sign[side] * np.sin(phase)
        elif name.endswith(("arm", "hand")):
            swing[:, k] = -0.25 * sign[side] * np.sin(phase)
    tilt = np.linspace(-0.15, 0.15, 16)
    R_local = _rot_y(swing) @ _rot_z(np.broadcast_to(tilt, (n_frames, 16)))
    R_heading = _rot_z(np.array(heading_rad))
    fwd = R_heading[:, 0]
    origin = speed * t[:, None] * fwd
    origin[:, 2] = 0.9 + 0.02 * np.cos(2 * phase)
    body = np.tile(np.eye(4), (n_frames, 1, 1))
    body[:, :3, :3] = R_heading
    body[:, :3, 3] = origin
    rel = c0 - np.array([0.0, 0.0, 0.9])
    centers = origin[:, None, :] + np.einsum("ij,sj->si", R_heading, rel)[None]
    rotations = R_heading @ R_local
    zeros = {g: np.zeros((n_frames, 6)) for g in ("right_leg", "left_leg", "right_arm", "left_arm")}
    zeros["body"] = np.zeros((n_frames, 3))
    zeros["head"] = np.zeros((n_frames, 3))
    return Motion(times=t, segments=SEGMENTS, centers=centers, semi_axes=a, rotations=rotations, joints=zeros,
                  body=body, phase={"right": np.zeros(n_frames, int), "left": np.zeros(n_frames, int)},
                  contact={"right": np.ones(n_frames, bool), "left": np.ones(n_frames, bool)},
                  meta={"synthetic": True})


def model_walk(n_frames: int = 6, speed: float = 1.3) -> Motion:
    """The anthropometric ``walker.HumanModel`` figure, its leg and arm joints swung sinusoidally about the
    standing pose, {B} moving along +x: a real 16-ellipsoid figure without the gait planner."""
    from walker import HumanModel

    model = HumanModel()
    t = np.arange(n_frames) / 25.0
    s = np.sin(2 * np.pi * t / 1.1)[:, None]
    base = model.standing_joints()
    swing = np.array([0.0, 0.35, 0.0, 0.2, 0.1, 0.0])
    joints = {
        "right_leg": base["right_leg"] + s * swing, "left_leg": base["left_leg"] - s * swing,
        "right_arm": base["right_arm"] - s * 0.5 * swing, "left_arm": base["left_arm"] + s * 0.5 * swing,
        "body": np.zeros((n_frames, 3)), "head": np.zeros((n_frames, 3)),
    }
    body = np.tile(model.standing_body(), (n_frames, 1, 1))
    body[:, 0, 3] = speed * t
    centers, rotations = model.segment_poses(joints, body)
    return Motion(times=t, segments=SEGMENTS, centers=centers, semi_axes=np.asarray(model.semi_axes),
                  rotations=rotations, joints=joints, body=body,
                  phase={"right": np.zeros(n_frames, int), "left": np.zeros(n_frames, int)},
                  contact={"right": np.ones(n_frames, bool), "left": np.ones(n_frames, bool)},
                  meta={"synthetic": "HumanModel swing"})


def short_walk() -> Motion:
    """A short real walk: ``walker.walk(HumanModel(), 1.3 m/s, steps=2)`` (101 frames at the default 50
    samples per step; 4-25 samples per step are refused as infeasible by the planner at this revision)."""
    import walker

    return walker.walk(walker.HumanModel(), 1.3, steps=2)
