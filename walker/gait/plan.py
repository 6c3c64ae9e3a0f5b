"""The Cartesian plan of one walk (Section 4.2): progression, the body frame {B} and both feet.

Built in dependency order, each part frozen once made: the progression along the path; {B} level; the
footprints and the rolling foot, each heel strike's pitch set to land the ankle near neutral; the height of
{B} planned from the stance legs on the level plan; {B} with that height; then each foot's stance and swing
under it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from ..body import SIDES, HumanModel
from ..path import Path
from .feet import FootTrack
from .foot_roll import FootRoll
from .footprints import STEP_WIDTH_PER_M, Footprints
from .knee import KNEE_MIN_FLEXION_RAD
from .leg_reach import LegReach
from .pelvis import PelvisPlan
from .pelvis_height import HeightPlanner, plan_pelvis_height
from .progression import Progression
from .stance import Stance, neutral_heel_strike_pitch
from .swing import Swing
from .transitions import SpeedEnvelope

__all__ = ["GaitPlan"]

#: Stances planned before the walk's first and after its last cycle (the height plan and the swings look
#: back to the previous and ahead to the next footprints).
CYCLES_BEFORE = 3
CYCLES_AFTER = 3


@dataclass(frozen=True, eq=False)
class GaitPlan:
    """Everything the limbs are solved from; build with :meth:`build`.

    Attributes
    ----------
    model : the ``walker.HumanModel``.
    progression : phase <-> arc length <-> time.
    pelvis : {B} with its planned height (``pelvis.height``, phi -> metres).
    feet : ``"right"``/``"left"`` -> :class:`FootTrack`.
    """

    model: HumanModel
    progression: Progression
    pelvis: PelvisPlan
    feet: Mapping[str, FootTrack]

    @classmethod
    def build(cls, model: HumanModel, path: Path, speed_m_s: float, steps: int, *, periodic: bool,
              envelope: SpeedEnvelope | None = None) -> "GaitPlan":
        """The plan of a walk of ``steps`` steps on ``path``; ``periodic`` for uniform straight walking (the
        height of {B} is planned over one step and repeated); ``envelope`` for a walk from or into quiet
        standing (``transitions``)."""
        progression = Progression.along(path, speed_m_s, model.hip_height, steps, envelope)
        holds = () if envelope is None else envelope.holds
        foot_roll = FootRoll.of_model(model)
        reach = LegReach.of_model(model)
        cycles = range(-CYCLES_BEFORE, int(np.ceil(steps / 2)) + 1 + CYCLES_AFTER)
        width = STEP_WIDTH_PER_M * model.height
        footprints = MappingProxyType({side: Footprints.plan(side, progression, width, foot_roll, cycles, holds=holds)
                                       for side in SIDES})
        level = PelvisPlan(progression)
        # each heel strike's pitch: the ankle lands near neutral (stance.HEEL_STRIKE_DORSIFLEXION_RAD)
        pitch = neutral_heel_strike_pitch(model, footprints, foot_roll, reach, level, KNEE_MIN_FLEXION_RAD)
        footprints = MappingProxyType({side: fp.with_heel_strike_pitch(pitch[side]) for side, fp in footprints.items()})
        planner = HeightPlanner(model, level, footprints, foot_roll, reach)
        height: Callable = plan_pelvis_height(planner, periodic=periodic, phi_end=steps / 2)
        pelvis = PelvisPlan(progression, height)
        feet = {}
        for side in SIDES:
            stance = Stance(side, model, footprints[side], foot_roll, reach, pelvis)
            feet[side] = FootTrack(stance, Swing(stance))
        return cls(model=model, progression=progression, pelvis=pelvis, feet=MappingProxyType(feet))
