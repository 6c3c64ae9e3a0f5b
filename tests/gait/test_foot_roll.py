"""walker.gait.foot_roll: the foot ellipsoid rolls on the floor without slipping; the push-off pivot."""

import numpy as np
import pytest

import walker
from walker._geometry import lowest_point_z
from walker.gait.foot_roll import PIVOT_END, PIVOT_GAIN, FootRoll, pivot_share


@pytest.fixture(scope="module")
def roll():
    return FootRoll.of_model(walker.HumanModel(1.75))


def _lowest(roll, T):
    R = T[..., :3, :3]
    return lowest_point_z(T[..., :3, 3] + np.einsum("...ij,j->...i", R, roll.centre_m), R, roll.semi_axes_m)


def _contact(roll, T):
    """The foot ellipsoid's lowest point (..., 3) in {W}, by the support function of the ellipsoid."""
    R = T[..., :3, :3]
    centre = T[..., :3, 3] + np.einsum("...ij,j->...i", R, roll.centre_m)
    n = -R[..., 2, :] * roll.semi_axes_m  # -e_z in the ellipsoid's unit-sphere coordinates
    u = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return centre + np.einsum("...ij,...j->...i", R, u * roll.semi_axes_m)


def test_rolled_foot_touches_the_floor_and_does_not_slip(roll):
    """The lowest point stays on z = 0 and moves by the arc length rolled: the contact advances exactly as
    the sole's contact point moves along the ellipse (no sliding), here checked against the arc length of
    the sagittal ellipse integrated independently."""
    pitch = np.linspace(-0.4, 1.3, 341)
    contact0 = np.array([0.3, -0.1, 0.0])
    T = roll.pose(contact0, 0.4, pitch)
    np.testing.assert_allclose(_lowest(roll, T), 0.0, atol=1e-12)
    c = _contact(roll, T)
    along = (c[:, :2] - contact0[:2]) @ np.array([np.cos(0.4), np.sin(0.4)])
    a, b = roll.semi_axes_m[0], roll.semi_axes_m[2]
    p = np.linspace(0.0, pitch, 20001)  # arc length between the flat and the pitched contact
    rho = (a * b) ** 2 / (a * a * np.sin(p) ** 2 + b * b * np.cos(p) ** 2) ** 1.5
    arc = np.trapezoid(rho, p, axis=0)
    np.testing.assert_allclose(along, arc, atol=2e-6)
    np.testing.assert_allclose(roll.pitch_of(T), pitch, atol=1e-12)


def test_ankle_is_the_poses_ankle(roll):
    rng = np.random.default_rng(3)
    contact = np.c_[rng.normal(size=(20, 2)), np.zeros(20)]
    heading, yaw, pitch = rng.uniform(-3, 3, 20), rng.uniform(-3, 3, 20), rng.uniform(-0.3, 1.4, 20)
    np.testing.assert_allclose(roll.ankle(contact, heading, pitch, yaw),
                               roll.ankle_of(roll.pose(contact, heading, pitch, yaw)), atol=1e-14)


def test_pivot_share_is_c1_and_complete_by_its_end():
    u = np.linspace(-0.2, 1.2, 1401)
    s = pivot_share(u)
    assert s.min() == 0.0 and s.max() == pytest.approx(PIVOT_GAIN) and np.all(np.diff(s) >= 0)
    np.testing.assert_allclose(s[u >= PIVOT_END], PIVOT_GAIN)
    assert np.gradient(s, u)[np.searchsorted(u, PIVOT_END) - 1] == pytest.approx(0.0, abs=0.01)
