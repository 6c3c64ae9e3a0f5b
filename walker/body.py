"""The human model of Section 3: six subsystems, realistic elbow arms and dual-elbow legs, 16 ellipsoids.

Frames (paper, Section 3.1 and Figures 3-7; the figures are not reproduced, so the placement below is ours):

- {B}, the main body: origin at the midpoint of the two hip joint centres, x forward, y left, z up.
- The main body has three joints ``q_body = (waist_yaw, waist_pitch, back_yaw)``: the waist link turns about
  Bz0, then about an axis parallel to By0 through the {B} origin (positive pitches the trunk forward); the
  back link turns about Bz0 on top of the waist, at the lumbar joint. Legs hang from the waist link, the arms
  and the head from the back link.
- {L^R}, {L^L}: leg bases at the hip joint centres, z0 up, x0 forward (Section 3.2), fixed on the waist link.
- {A^R}, {A^L}: arm bases at the shoulder joint centres, z0 forward, x0 up (Section 3.3), on the back link.
- {H}: the head's spherical joint at the top of the neck link; ``q_head = (yaw, pitch, roll)`` applied as
  Rz·Ry·Rx.
- {F}: the foot frame, rigid on the leg's DH frame 6 (the foot tip, Section 3.2): origin at the toe tip on the
  sole, x along the sole towards the toes, z normal to the sole pointing away from the floor.

The left limbs are the mirror images of the right ones through the body's x-z plane: their bases are the
mirrored bases, their chains have the same DH table, and their joint values follow from the right ones by
``chain.mirror_joints`` (Figures 5b and 7b: the same motion with opposite signs).

Lengths come from the segment proportions of stature of Drillis & Contini (1966) as reproduced in Winter,
*Biomechanics and Motor Control of Human Movement*, Fig. 4.1; breadths from ANSUR II (2012) 50th percentile
ratios; joint ranges from AAOS (1965) normal ranges of motion, except where the paper fixes them
(Sections 3.2, 3.3). Lengths marked "design" in ``PROPORTIONS`` are this model's choices.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ._geometry import mirror_frame, rot_x, rot_y, rot_z, translation
from .validation import check_range, check_shape
from .dual_elbow import DualElbowChain, dual_elbow
from .elbow import ElbowChain, elbow
from .skeleton import SEGMENTS

__all__ = ["HumanModel", "PROPORTIONS", "PROPORTION_BOUNDS", "SIDES"]

SIDES = ("right", "left")

#: Segment lengths as fractions of stature H. Drillis & Contini (1966) via Winter Fig. 4.1, except where marked.
PROPORTIONS: Mapping[str, float] = {
    "thigh": 0.245,            # hip (0.530) to knee (0.285)
    "shank": 0.246,            # knee (0.285) to ankle (0.039)
    "ankle_height": 0.039,     # ankle joint centre above the floor
    "foot_length": 0.152,      # heel to toe tip
    "heel_to_ankle": 0.040,    # design: ankle centre ~26 % of the foot length ahead of the heel
    "upper_arm": 0.186,        # shoulder to elbow
    "forearm": 0.146,          # elbow to wrist
    "hand": 0.108,             # wrist to fingertip (the arm's tool length L3)
    "hip_width": 0.100,        # design: between the hip joint centres (hip breadth is 0.191 H)
    "shoulder_width": 0.230,   # design: between the shoulder joint centres (biacromial breadth, ANSUR II 0.237 H)
    "shoulder_height": 0.818,  # acromion height
    "neck_height": 0.870,      # chin height: the head's spherical joint
    "lumbar_height": 0.580,    # design: the back link's joint on Bz0, 0.05 H above the hips
}

#: Plausible range of each length of ``PROPORTIONS``, fractions of stature H: the 1st-99th percentile range of
#: the ratio in ANSUR II (US Army 2012, public data: 4082 men and 1986 women pooled) widened on each side by its
#: own width and rounded outward to 0.001 H, so every ANSUR II subject lies inside. The ANSUR II measure of
#: each, and its 1st-99th percentile ratio (a proxy scaled by the model's design ratio where ANSUR II has none):
PROPORTION_BOUNDS: Mapping[str, tuple[float, float]] = MappingProxyType({
    "thigh": (0.150, 0.318),            # trochanterion - lateral femoral epicondyle height, 0.206-0.262
    "shank": (0.175, 0.313),            # lateral femoral epicondyle - lateral malleolus height, 0.221-0.267
    "ankle_height": (0.018, 0.063),     # lateral malleolus height, 0.033-0.048
    "foot_length": (0.113, 0.193),      # foot length, 0.140-0.166
    "heel_to_ankle": (0.029, 0.051),    # foot length x 0.040 / 0.152 (design ratio), 0.037-0.044
    "upper_arm": (0.147, 0.236),        # acromion-radiale length, 0.177-0.206
    "forearm": (0.104, 0.200),          # radiale-stylion length, 0.136-0.168
    "hand": (0.080, 0.143),             # hand length, 0.101-0.122
    "hip_width": (0.050, 0.158),        # bicristal breadth x 0.100 / 0.159 (design ratio), 0.086-0.122
    "shoulder_width": (0.151, 0.313),   # biacromial breadth, 0.205-0.259
    "shoulder_height": (0.753, 0.886),  # acromial height, 0.797-0.841
    "neck_height": (0.809, 0.913),      # cervicale height, 0.844-0.878
    "lumbar_height": (0.515, 0.699),    # iliocristale height, 0.577-0.638
})
#: The same rule for two sums: hip_height (ankle_height + shank + thigh; trochanterion height, 0.482-0.554) and
#: the fingertips of the arms hanging straight above the floor (shoulder_height - upper_arm - forearm - hand;
#: acromial height - acromion-radiale - radiale-stylion - hand length, 0.334-0.398: lower end only).
_HIP_HEIGHT_BOUNDS = (0.410, 0.626)
_FINGERTIP_MIN = 0.269

# Ellipsoid semi-axes as fractions of H along the segment's local axes (x, y, z). Limbs: x along the bone,
# from the proximal joint; trunk and head: x forward, y left, z up. Breadths from ANSUR II (chest, hip, head
# breadth and depth) and equivalent-round girths; the vertical trunk extents are design choices.
_TRUNK_SEMI = {
    "head": (0.057, 0.044, 0.065),
    "chest": (0.072, 0.082, 0.090),
    "back": (0.055, 0.125, 0.040),
    "waist": (0.070, 0.099, 0.055),
}
_LIMB_RADII = {  # (y, z) semi-axes across the bone
    "upper_arm": (0.032, 0.032),
    "forearm": (0.022, 0.022),
    "hand": (0.012, 0.025),      # thickness (along the palm normal x6), breadth
    "thigh": (0.047, 0.047),
    "shank": (0.028, 0.028),
    "foot": (0.028, 0.0195),     # breadth, half the ankle height
}
_BONE_OVERLAP = 1.10  # a limb ellipsoid's long axis is 10 % longer than its bone, so joints read as joined

# Heights of the trunk ellipsoid centres above the floor in the standing pose, fractions of H (design).
_TRUNK_CENTRE_HEIGHT = {"waist": 0.560, "chest": 0.680, "back": 0.790}


def _deg(*values: float) -> np.ndarray:
    return np.deg2rad(np.asarray(values, dtype=np.float64))


@dataclass(frozen=True, init=False)
class HumanModel:
    """An anthropometric human model scaled from stature (Sections 3, 5).

    Parameters
    ----------
    height : float, optional (default: 1.75)
        Stature H in metres, in [1.2, 2.2].
    **overrides : float
        Any length of ``PROPORTIONS`` in metres (e.g. ``thigh=0.45``), replacing ``fraction * height``; within
        ``PROPORTION_BOUNDS[name] * height``: the ANSUR II (2012) 1st-99th percentile range of the length over
        stature, widened on each side by its own width (e.g. upper_arm 0.147-0.236 H, hip_width 0.050-0.158 H).

    Raises
    ------
    ValueError
        If ``height`` is out of range, an override name is unknown, a length is outside its bounds, or the
        lengths together are implausible: the hip height (ankle_height + shank + thigh) outside 0.410-0.626 H,
        the fingertips of the arms hanging straight (shoulder_height - upper_arm - forearm - hand) below
        0.269 H, heel_to_ankle not less than foot_length, or the heights hip, lumbar, shoulder, neck not
        increasing. Every subject of ANSUR II passes (same rule, same data).

    Attributes
    ----------
    height, thigh, shank, ankle_height, foot_length, heel_to_ankle, upper_arm, forearm, hand, hip_width,
    shoulder_width, shoulder_height, neck_height, lumbar_height : float
        Metres. ``foot`` (the leg's L3, ankle centre to toe tip) and ``hip_height`` are derived.
    right_leg, left_leg : DualElbowChain
        Realistic dual-elbow legs (L1 = thigh, L2 = shank, L3 = foot) with joint limits.
    right_arm, left_arm : ElbowChain
        Realistic elbow arms (L1 = upper arm, L2 = forearm, L3 = hand) with joint limits.
    body_limits, head_limits : (3, 2) radians
        Windows of the body joints (waist yaw, waist pitch, back yaw) and head joints (yaw, pitch, roll).
    foot_tool : (4, 4)
        The foot frame {F} in the leg's DH frame 6 (level and facing forward when standing).
    foot_ellipsoid : ((3,), (3,))
        Centre and semi-axes of the foot ellipsoid in {F}, metres.
    semi_axes, anchors : (16, 3)
        The ellipsoids' semi-axes and their anchors (the joint with the parent segment, in the ellipsoid's
        own axes), metres, in ``SEGMENTS`` order.
    """

    height: float
    thigh: float
    shank: float
    ankle_height: float
    foot_length: float
    heel_to_ankle: float
    upper_arm: float
    forearm: float
    hand: float
    hip_width: float
    shoulder_width: float
    shoulder_height: float
    neck_height: float
    lumbar_height: float
    # derived once in __init__ from the lengths above
    right_leg: DualElbowChain = field(init=False, repr=False, compare=False)
    left_leg: DualElbowChain = field(init=False, repr=False, compare=False)
    right_arm: ElbowChain = field(init=False, repr=False, compare=False)
    left_arm: ElbowChain = field(init=False, repr=False, compare=False)
    body_limits: np.ndarray = field(init=False, repr=False, compare=False)
    head_limits: np.ndarray = field(init=False, repr=False, compare=False)
    foot_tool: np.ndarray = field(init=False, repr=False, compare=False)
    foot_ellipsoid: tuple = field(init=False, repr=False, compare=False)
    semi_axes: np.ndarray = field(init=False, repr=False, compare=False)
    anchors: np.ndarray = field(init=False, repr=False, compare=False)
    _T_lumbar: np.ndarray = field(init=False, repr=False, compare=False)
    _T_neck: np.ndarray = field(init=False, repr=False, compare=False)
    _T_hip: dict = field(init=False, repr=False, compare=False)
    _T_shoulder: dict = field(init=False, repr=False, compare=False)
    _hand_axes: np.ndarray = field(init=False, repr=False, compare=False)
    _trunk_centre_z: dict = field(init=False, repr=False, compare=False)
    _head_centre_z: float = field(init=False, repr=False, compare=False)

    def __init__(self, height: float = 1.75, **overrides: float):
        height = check_range(height, 1.2, 2.2, "height", unit="m")
        unknown = sorted(set(overrides) - set(PROPORTIONS))
        if unknown:
            raise ValueError(f"unknown HumanModel length(s) {unknown}; allowed: {sorted(PROPORTIONS)}")
        object.__setattr__(self, "height", height)
        for name, fraction in PROPORTIONS.items():
            lo, hi = PROPORTION_BOUNDS[name]
            value = check_range(overrides.get(name, fraction * height), lo * height, hi * height, name,
                                unit=f"m ({lo:g}-{hi:g} of stature, after ANSUR II 2012: "
                                     f"walker.body.PROPORTION_BOUNDS) for height {height:g} m")
            object.__setattr__(self, name, value)
        self._check_sums()
        self._build_chains()
        self._build_frames()
        self._build_ellipsoids()

    def _check_sums(self) -> None:
        """ValueError for lengths each plausible that together make an impossible body."""
        H = self.height
        if self.heel_to_ankle >= self.foot_length:
            raise ValueError(f"heel_to_ankle must be less than foot_length ({self.foot_length:g} m), "
                             f"got {self.heel_to_ankle:g}")
        lo, hi = _HIP_HEIGHT_BOUNDS
        if not lo * H <= self.hip_height <= hi * H:
            raise ValueError(f"ankle_height + shank + thigh (the hip height) must be within [{lo * H:.3f}, "
                             f"{hi * H:.3f}] m ({lo:g}-{hi:g} of stature, after ANSUR II 2012) for height {H:g} m, "
                             f"got {self.ankle_height:g} + {self.shank:g} + {self.thigh:g} = {self.hip_height:.3f}")
        tip = self.shoulder_height - self.upper_arm - self.forearm - self.hand
        if tip < _FINGERTIP_MIN * H:
            raise ValueError(f"upper_arm + forearm + hand must be at most shoulder_height - {_FINGERTIP_MIN:g} H = "
                             f"{self.shoulder_height - _FINGERTIP_MIN * H:.3f} m for height {H:g} m (arms hanging "
                             f"straight end at least {_FINGERTIP_MIN:g} of stature above the floor, after ANSUR "
                             f"II 2012), got {self.upper_arm:g} + {self.forearm:g} + {self.hand:g} = "
                             f"{self.upper_arm + self.forearm + self.hand:.3f} (fingertips at {tip:.3f} m)")
        if not self.hip_height < self.lumbar_height < self.shoulder_height < self.neck_height < self.height:
            raise ValueError("heights must increase: hip_height < lumbar_height < shoulder_height < "
                             f"neck_height < height, got {self.hip_height:g}, {self.lumbar_height:g}, "
                             f"{self.shoulder_height:g}, {self.neck_height:g}, {self.height:g} m")

    # ------------------------------------------------------------------ derived geometry
    @property
    def foot(self) -> float:
        """The leg's tool length L3: ankle joint centre to the toe tip, metres."""
        return float(np.hypot(self.foot_length - self.heel_to_ankle, self.ankle_height))

    @property
    def foot_slope(self) -> float:
        """Angle below the horizontal of the ankle-to-toe-tip line with the foot flat, radians."""
        return float(np.arctan2(self.ankle_height, self.foot_length - self.heel_to_ankle))

    @property
    def hip_height(self) -> float:
        """Hip joint centre above the floor when standing, metres (ankle height + shank + thigh)."""
        return self.ankle_height + self.shank + self.thigh

    @property
    def leg_reach(self) -> float:
        """Hip-to-ankle distance with the knee straight, metres (L1 + L2 of the leg)."""
        return self.thigh + self.shank

    def _set(self, **values) -> None:
        for name, value in values.items():
            object.__setattr__(self, name, value)  # a frozen dataclass fills its derived fields once

    def _build_chains(self) -> None:
        """The four limb chains with their joint limits, and the body and head joint limits."""
        # Right leg limits, degrees (Section 3.2 where given, else the AAOS 1965 normal ranges of motion).
        # theta1 = -90 deg + hip rotation (45/45); theta2 in [-130, -70] (paper, sin theta2 < 0);
        # theta3 = 180 deg + hip flexion (flexion 120, extension 30); theta4 in [-140, 0] (paper, flexion
        # negative); theta5 = -beta + ankle dorsiflexion (dorsi 20, plantar 50); theta6 = foot inversion (+35)
        # / eversion (-15) about the ankle-toe line, inside the paper's cos theta6 > 0.
        b = np.rad2deg(self.foot_slope)
        leg_limits = _deg(-135, -45, -130, -70, 150, 300, -140, 0, -b - 50, -b + 20, -15, 35).reshape(6, 2)
        right_leg = dual_elbow(self.thigh, self.shank, self.foot, limits=leg_limits)
        # Right arm limits, degrees. theta1 = shoulder adduction (+) / abduction (-) about the forward axis:
        # abduction limited to 90 (glenohumeral), adduction 45 (AAOS); theta2 = 180 deg + shoulder flexion
        # (flexion 180, extension 60, AAOS); theta3 in [0, 150] (paper); theta4 = 180 deg + wrist
        # flexion/extension (80/70, AAOS); theta5 in [20, 150] (paper, sin theta5 > 0);
        # theta6 = forearm pronation/supination (80/80, AAOS).
        arm_limits = _deg(-90, 45, 120, 360, 0, 150, 110, 260, 20, 150, -80, 80).reshape(6, 2)
        right_arm = elbow(self.upper_arm, self.forearm, self.hand, limits=arm_limits)
        # Main body (waist yaw, waist pitch, back yaw) and head (yaw, pitch, roll), AAOS trunk/neck ranges.
        self._set(right_leg=right_leg, left_leg=right_leg.mirrored(), right_arm=right_arm,
                  left_arm=right_arm.mirrored(), body_limits=_deg(-45, 45, -25, 80, -45, 45).reshape(3, 2),
                  head_limits=_deg(-60, 60, -45, 45, -45, 45).reshape(3, 2))

    def _build_frames(self) -> None:
        """The fixed transforms on the links: lumbar and neck joints, hip and shoulder bases, foot and hand."""
        R_A = np.eye(4)
        R_A[:3, :3] = [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]  # x0 up, y0 right, z0 forward
        T_hip_R = translation(0.0, -self.hip_width / 2, 0.0)
        T_sh_R = translation(0.0, -self.shoulder_width / 2, self.shoulder_height - self.lumbar_height) @ R_A
        # {F} in the leg's DH frame 6: in the standing pose {F} is level and faces forward (axes of {L}).
        T6 = self.right_leg.fk(self._standing_leg())
        foot_tool = np.eye(4)
        foot_tool[:3, :3] = T6[:3, :3].T
        foot_tool.setflags(write=False)
        self._set(_T_lumbar=translation(0.0, 0.0, self.lumbar_height - self.hip_height),
                  _T_neck=translation(0.0, 0.0, self.neck_height - self.lumbar_height),
                  _T_hip={"right": T_hip_R, "left": mirror_frame(T_hip_R)},
                  _T_shoulder={"right": T_sh_R, "left": mirror_frame(T_sh_R)}, foot_tool=foot_tool,
                  # {H_hand}: the hand frame, x along the fingers (DH z6), y the palm normal (x6), z = y6.
                  _hand_axes=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))

    def _build_ellipsoids(self) -> None:
        """The 16 ellipsoids: semi-axes, anchors (where each joins its parent) and the trunk centres."""
        H = self.height
        fy, fz = (r * H for r in _LIMB_RADII["foot"])
        foot_ellipsoid = (np.array([-self.foot_length / 2, 0.0, fz]), np.array([self.foot_length / 2, fy, fz]))
        semi = np.zeros((len(SEGMENTS), 3))
        anchors = np.zeros((len(SEGMENTS), 3))
        bones = {"upper_arm": self.upper_arm, "forearm": self.forearm, "hand": self.hand,
                 "thigh": self.thigh, "shank": self.shank}
        trunk_z = {k: v * H - {"waist": self.hip_height, "chest": self.lumbar_height,
                               "back": self.lumbar_height}[k] for k, v in _TRUNK_CENTRE_HEIGHT.items()}
        head_z = _TRUNK_SEMI["head"][2] * H
        for k, name in enumerate(SEGMENTS):
            part = name.split("_", 1)[1] if name.startswith(SIDES) else name
            if part in _TRUNK_SEMI:
                semi[k] = np.asarray(_TRUNK_SEMI[part]) * H
            elif part == "foot":
                semi[k] = foot_ellipsoid[1]
            else:
                ry, rz = _LIMB_RADII[part]
                semi[k] = (_BONE_OVERLAP * bones[part] / 2, ry * H, rz * H)
            if part == "head":
                anchors[k] = (0.0, 0.0, -head_z)
            elif part in ("waist", "chest"):
                anchors[k] = (0.0, 0.0, -trunk_z[part])
            elif part == "back":
                anchors[k] = (0.0, 0.0, 0.0)
            elif part == "foot":
                ankle_in_F = np.array([-(self.foot_length - self.heel_to_ankle), 0.0, self.ankle_height])
                anchors[k] = ankle_in_F - foot_ellipsoid[0]
            else:
                anchors[k] = (-bones[part] / 2, 0.0, 0.0)
        semi.setflags(write=False)
        anchors.setflags(write=False)
        self._set(foot_ellipsoid=foot_ellipsoid, semi_axes=semi, anchors=anchors, _trunk_centre_z=trunk_z,
                  _head_centre_z=head_z)

    # ------------------------------------------------------------------ frames
    def _check_side(self, side: str) -> str:
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        return side

    def waist_frame(self, q_body) -> np.ndarray:
        """(..., 4, 4) pose of the waist link in {B} for body joints ``q_body`` (..., 3), radians."""
        q = check_shape(q_body, (3,), "q_body")
        return rot_z(q[..., 0], homogeneous=True) @ rot_y(q[..., 1], homogeneous=True)

    def back_frame(self, q_body) -> np.ndarray:
        """(..., 4, 4) pose of the back link (lumbar joint) in {B} for ``q_body`` (..., 3), radians."""
        q = check_shape(q_body, (3,), "q_body")
        return self.waist_frame(q) @ self._T_lumbar @ rot_z(q[..., 2], homogeneous=True)

    def leg_base(self, side: str, q_body) -> np.ndarray:
        """(..., 4, 4) T_L2B: pose of the leg base {L^side} (hip joint centre) in {B}."""
        return self.waist_frame(q_body) @ self._T_hip[self._check_side(side)]

    def arm_base(self, side: str, q_body) -> np.ndarray:
        """(..., 4, 4) T_A2B: pose of the arm base {A^side} (shoulder joint centre) in {B}."""
        return self.back_frame(q_body) @ self._T_shoulder[self._check_side(side)]

    def head_base(self, q_body) -> np.ndarray:
        """(..., 4, 4) pose of the head's spherical joint (top of the neck link, head at rest) in {B}."""
        return self.back_frame(q_body) @ self._T_neck

    def head_frame(self, q_body, q_head) -> np.ndarray:
        """(..., 4, 4) pose of {H} in {B}: the head base turned by ``q_head`` = (yaw, pitch, roll), radians."""
        h = check_shape(q_head, (3,), "q_head")
        Rz, Ry, Rx = _head_rotations(h)
        return self.head_base(q_body) @ Rz @ Ry @ Rx

    # ------------------------------------------------------------------ poses
    def _standing_leg(self) -> np.ndarray:
        # Hip axes: z1 forward, z2 (and the knee, ankle axes) pointing right; thigh and shank straight down;
        # the ankle-to-toe line sloping down by foot_slope.
        return np.array([-np.pi / 2, -np.pi / 2, np.pi, 0.0, -self.foot_slope, 0.0])

    def standing_joints(self) -> dict[str, np.ndarray]:
        """The zero position (standing, not walking): joint vectors keyed like ``Motion.joints``, radians."""
        leg = self._standing_leg()
        arm = np.array([0.0, np.pi, 0.0, np.pi, np.pi / 2, 0.0])
        return {
            "right_leg": leg, "left_leg": self.right_leg.mirror_joints(leg),
            "right_arm": arm, "left_arm": self.right_arm.mirror_joints(arm),
            "body": np.zeros(3), "head": np.zeros(3),
        }

    def standing_body(self) -> np.ndarray:
        """(4, 4) pose of {B} in {W} when standing at the origin facing +x."""
        return translation(0.0, 0.0, self.hip_height)

    def segment_poses(self, joints: Mapping[str, np.ndarray], body) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the whole figure: ellipsoid centres and axes in {W}.

        Parameters
        ----------
        joints : mapping
            ``"right_leg", "left_leg", "right_arm", "left_arm"`` -> (..., 6); ``"body"``, ``"head"`` -> (..., 3);
            radians.
        body : array-like, shape (..., 4, 4)
            Pose of {B} in {W}.

        Returns
        -------
        centers : (..., 16, 3) metres in {W}, in ``SEGMENTS`` order.
        rotations : (..., 16, 3, 3); column k is the ellipsoid's k-th local axis in {W}.
        """
        T_B2W = check_shape(body, (4, 4), "body")
        if not isinstance(joints, Mapping):
            raise ValueError(f"joints must be a mapping of joint group -> joint values, got {type(joints).__name__}")
        missing = [k for k in ("right_leg", "left_leg", "right_arm", "left_arm", "body", "head") if k not in joints]
        if missing:
            raise ValueError(f"joints is missing {missing}")
        q_body = check_shape(joints["body"], (3,), "joints['body']")
        batch = np.broadcast_shapes(T_B2W.shape[:-2], q_body.shape[:-1])
        out = np.empty(batch + (len(SEGMENTS), 4, 4))
        index = {name: k for k, name in enumerate(SEGMENTS)}

        T_waist = T_B2W @ self.waist_frame(q_body)
        T_back = T_waist @ self._T_lumbar @ rot_z(q_body[..., 2], homogeneous=True)
        h = check_shape(joints["head"], (3,), "joints['head']")
        Rz, Ry, Rx = _head_rotations(h)
        T_head = T_back @ self._T_neck @ Rz @ Ry @ Rx
        out[..., index["waist"], :, :] = _lift(T_waist, self._trunk_centre_z["waist"])
        out[..., index["chest"], :, :] = _lift(T_back, self._trunk_centre_z["chest"])
        out[..., index["back"], :, :] = _lift(T_back, self._trunk_centre_z["back"])
        out[..., index["head"], :, :] = _lift(T_head, self._head_centre_z)

        foot_pose = self.foot_tool @ translation(*self.foot_ellipsoid[0])
        for side in SIDES:
            q_leg = check_shape(joints[f"{side}_leg"], (6,), f"joints['{side}_leg']")
            chain = self.right_leg if side == "right" else self.left_leg
            # Frames 0 (hip), 3 (knee), 4 (ankle) and 6 (toe tip) of the leg, in {W}.
            F = (T_waist @ self._T_hip[side])[..., None, :, :] @ chain.fk_all(q_leg)[..., [0, 3, 4, 6], :, :]
            out[..., index[f"{side}_thigh"], :, :] = _bone(F[..., 0, :, :], F[..., 1, :, :])
            out[..., index[f"{side}_shank"], :, :] = _bone(F[..., 1, :, :], F[..., 2, :, :])
            out[..., index[f"{side}_foot"], :, :] = F[..., 3, :, :] @ foot_pose

            q_arm = check_shape(joints[f"{side}_arm"], (6,), f"joints['{side}_arm']")
            chain = self.right_arm if side == "right" else self.left_arm
            # Frames 1 (shoulder), 2 (elbow), 3 (wrist) and 6 (hand end), in {W}.
            F = (T_back @ self._T_shoulder[side])[..., None, :, :] @ chain.fk_all(q_arm)[..., [1, 2, 3, 6], :, :]
            out[..., index[f"{side}_upper_arm"], :, :] = _bone(F[..., 0, :, :], F[..., 1, :, :])
            out[..., index[f"{side}_forearm"], :, :] = _bone(F[..., 1, :, :], F[..., 2, :, :])
            hand = out[..., index[f"{side}_hand"], :, :]
            hand[...] = F[..., 3, :, :]
            hand[..., :3, :3] = hand[..., :3, :3] @ self._hand_axes
            hand[..., :3, 3] -= hand[..., :3, 0] * (self.hand / 2)

        return out[..., :3, 3], out[..., :3, :3]

    def __str__(self) -> str:
        rows = [f"HumanModel(height={self.height:.3f} m)"]
        for f in fields(self):
            if f.init and f.name != "height":
                rows.append(f"  {f.name:<16} {getattr(self, f.name):.4f} m")
        rows.append(f"  {'foot (L3)':<16} {self.foot:.4f} m")
        rows.append(f"  {'hip_height':<16} {self.hip_height:.4f} m")
        return "\n".join(rows)


def _head_rotations(q_head: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., 4, 4) Rz(yaw), Ry(pitch), Rx(roll) of head joints (..., 3), radians, applied in that order."""
    return (rot_z(q_head[..., 0], homogeneous=True), rot_y(q_head[..., 1], homogeneous=True),
            rot_x(q_head[..., 2], homogeneous=True))


def _lift(T: np.ndarray, dz: float) -> np.ndarray:
    """T translated by ``dz`` metres along its own z axis."""
    out = T.copy()
    out[..., :3, 3] += T[..., :3, 2] * dz
    return out


def _bone(T_prox: np.ndarray, T_dist: np.ndarray) -> np.ndarray:
    """Pose of a limb ellipsoid: axes of the distal link frame, centre midway between the two joints.

    In the paper's DH convention link i's length d_i lies along x_i, from the origin of frame i-1 to the origin
    of frame i, so the distal frame's x axis is the bone's long axis.
    """
    out = T_dist.copy()
    out[..., :3, 3] = 0.5 * (T_prox[..., :3, 3] + T_dist[..., :3, 3])
    return out
