"""walker.gait.symmetry: the half-cycle mirror shortcut of Sections 3.2-3.3 against solving every limb."""

import numpy as np
import pytest

import walker
from walker.dh import wrap_angle


@pytest.fixture(scope="module")
def model():
    return walker.HumanModel(1.75)


# ------------------------------------------------------------------------------------------- symmetry
@pytest.mark.parametrize("height, speed, sps", [(1.75, 1.3, 20), (1.55, 1.7, 15), (1.9, 0.9, 16)])
def test_symmetry_shortcut_equals_solving_the_left_limbs(height, speed, sps):
    """Sections 3.2/3.3: the left leg and arm from the right profile shifted by half a cycle with the mirror
    sign conventions (walk's default on a uniform straight path) equal the left limbs' own closed-form IK
    on their own foot and hand targets (symmetric=False), to 1e-9 rad."""
    model = walker.HumanModel(height)
    a = walker.walk(model, speed, 5, sps)
    b = walker.walk(model, speed, 5, sps, symmetric=False)
    assert a.meta["symmetric"] is True and b.meta["symmetric"] is False
    for k in ("left_leg", "left_arm", "right_leg", "right_arm", "body", "head"):
        assert np.abs(wrap_angle(a.joints[k] - b.joints[k])).max() < 1e-9, k
    np.testing.assert_allclose(a.centers, b.centers, atol=1e-9)
    # and the shift really is the mirror of the right limb half a cycle earlier
    q_r = a.joints["right_leg"][:-sps]
    q_l = a.joints["left_leg"][sps:]
    assert np.abs(wrap_angle(model.right_leg.mirror_joints(q_r) - q_l)).max() < 1e-12


def test_turning_walk_solves_limbs_directly(model):
    m = walker.walk(model, 1.3, 4, 10, path=walker.Path([[0, 0], [2, 0], [4, 2]], 1.3))
    assert m.meta["symmetric"] is False
    # on the turn the left leg is not the mirrored, shifted right leg
    q_r, q_l = m.joints["right_leg"][:-10], m.joints["left_leg"][10:]
    assert np.abs(wrap_angle(model.right_leg.mirror_joints(q_r) - q_l)).max() > 1e-3
