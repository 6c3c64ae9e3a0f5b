"""walker: a robotics-style kinematic human model (Emiris et al.) that walks.

Arms are 6R elbow manipulators, legs 6R dual-elbow manipulators (Denavit-Hartenberg chains with closed-form
inverse kinematics); a task-level gait planner moves them. Pure NumPy: rendering lives in ``mitsuba_scenes``.
"""

from .skeleton import JOINT_GROUPS, PARENTS, SEGMENTS
from .motion import Motion
from .dh import ChainTrack, DHChain
from .dual_elbow import DualElbowChain, dual_elbow
from .elbow import ElbowChain, elbow
from .body import HumanModel
from . import bvh, plot, usd
from .path import Path
from .gait import PHASES, walk

__all__ = ["Motion", "SEGMENTS", "PARENTS", "JOINT_GROUPS"]
__all__ += ["elbow", "dual_elbow", "ElbowChain", "DualElbowChain", "DHChain", "ChainTrack"]
__all__ += ["HumanModel"]
__all__ += ["bvh", "plot", "usd"]
__all__ += ["walk", "Path", "PHASES"]
__version__ = "0.1.0"
