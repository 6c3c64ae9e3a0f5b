"""walker.gait.pelvis: the body frame {B}, the body joints and the head over the gait phase (Sections 3.1, 4.2)."""

import numpy as np
import pytest

import walker
from walker._geometry import rot_x, rot_y, rot_z
from walker.gait.boulic import pelvis_rotation, pelvis_translation, thorax_torsion, tilt_amplitude_deg
from walker.gait.pelvis import (PELVIC_CAP_SMOOTH_DEG, PELVIC_LIST_MAX_DEG, PELVIC_TORSION_MAX_DEG, PelvisPlan,
                                head_joints, pelvic_rotations)
from walker.gait.progression import Progression
from walker.testing import CONSTRAINT_WALKS

SPS = 20


@pytest.fixture(scope="module")
def walks():
    """Every constraint walk at 20 samples per step, with its model."""
    out = {}
    for name, (height, speed, steps, path) in CONSTRAINT_WALKS.items():
        model = walker.HumanModel(height)
        out[name] = (model, walker.walk(model, speed, steps, SPS, path=path))
    return out


def _segment(m, name):
    return m.rotations[:, walker.SEGMENTS.index(name)]


def test_body_frame_and_joints_are_boulics_laws():
    prog = Progression.along(walker.Path.straight(), 1.3, 0.93, 4)
    phi = np.linspace(-0.3, 2.1, 97)
    T, q, psi = PelvisPlan(prog).body(phi)
    t, rv = np.mod(phi, 1.0), prog.rv_at_phi(phi)
    rot, tr = pelvic_rotations(t, rv), pelvis_translation(t, rv)
    np.testing.assert_array_equal(q[:, 0], rot[:, 0])                        # waist yaw = pelvic torsion
    np.testing.assert_array_equal(q[:, 1], rot[:, 1])                        # waist pitch = forward tilt
    np.testing.assert_allclose(q[:, 2], thorax_torsion(t, rv) - rot[:, 0])  # the thorax counter-rotates
    np.testing.assert_allclose(T[:, :3, :3], rot_z(psi) @ rot_x(rot[:, 2]), atol=1e-15)  # list = roll of {B}
    np.testing.assert_allclose(T[:, :2, 3], np.c_[prog.s_of_phi(phi) + tr[:, 0], tr[:, 1]], atol=1e-15)
    np.testing.assert_array_equal(T[:, 2, 3], 0.0)  # a level plan
    T2, _, _ = PelvisPlan(prog, height=lambda p: 0.9 + 0.01 * p).body(phi)
    np.testing.assert_allclose(T2[:, 2, 3], 0.9 + 0.01 * phi)


def test_pelvic_rotations_are_boulics_below_the_adult_amplitudes():
    """Boulic's torsion (4 rv deg) and list (peak 3.32 rv deg) as they are up to about the norm's 4-5 deg, capped
    there (C1) above; the tilt his oscillation about the standing posture (his law less its mean A1)."""
    t = np.linspace(0.0, 1.0, 401)
    for rv in (0.0, 0.6, 1.0, 1.4, 2.3):
        capped, boulic = np.rad2deg(pelvic_rotations(t, rv)), np.rad2deg(pelvis_rotation(t, rv))
        np.testing.assert_allclose(capped[:, 1], boulic[:, 1] - tilt_amplitude_deg(rv), atol=1e-12)
        for axis, law, cap in ((0, 4.0, PELVIC_TORSION_MAX_DEG), (2, 3.32, PELVIC_LIST_MAX_DEG)):
            amp = np.abs(capped[:, axis]).max()
            assert amp <= cap + 1e-9
            if law * rv <= cap - PELVIC_CAP_SMOOTH_DEG:
                np.testing.assert_allclose(capped[:, axis], boulic[:, axis], atol=1e-12)
            if law * rv >= cap + PELVIC_CAP_SMOOTH_DEG:
                assert amp == pytest.approx(cap, rel=1e-9)


@pytest.mark.parametrize("name", ["straight_175_13", "straight_150_18", "corners_175_13", "speed_change_185"])
def test_the_pelvis_and_trunk_tilt_about_the_standing_posture(walks, name):
    """Boulic's tilt oscillation (2 A1 = 4 deg peak to peak) enters the waist pitch with its sign, centred on
    upright: measured on the chest ellipsoid, whose up axis in {B} is Rz(torsion) (sin tilt, 0, cos tilt); it
    leans forward by A1 = 2 deg at the law's forward peak and back by as much at its back peak (a sign flip, or
    Boulic's mean left in, fails)."""
    _, m = walks[name]
    R_B = m.body[:, :3, :3]
    up = np.einsum("fji,fj->fi", R_B, _segment(m, "chest")[:, :, 2])  # the chest's z axis in {B}
    q = m.joints["body"]
    np.testing.assert_allclose(up[:, 0], np.cos(q[:, 0]) * np.sin(q[:, 1]), atol=1e-12)
    lean = np.rad2deg(np.arcsin(up[:, 0]))
    assert lean.max() == pytest.approx(2.0, abs=0.2) and lean.min() == pytest.approx(-2.0, abs=0.2)
    if m.meta["uniform_time"]:  # one speed: the waist pitch is the law at the frames' phases
        t = np.mod(np.arange(m.n_frames) / (2 * SPS), 1.0)
        law = pelvis_rotation(t, m.meta["rv"])[:, 1] - np.deg2rad(tilt_amplitude_deg(m.meta["rv"]))
        np.testing.assert_allclose(q[:, 1], law, atol=1e-15)


@pytest.mark.parametrize("name", list(CONSTRAINT_WALKS))
def test_the_head_stays_level_and_looks_along_the_path(walks, name):
    """Section 4.2: {H} follows the walking direction. Whatever the pelvic list (up to 3.3 rv deg), tilt and
    torsion below it, the head ellipsoid's axes are the heading's: z up, x along {B}'s forward axis."""
    _, m = walks[name]
    R_head = _segment(m, "head")
    list_deg = np.rad2deg(np.arcsin(np.abs(m.body[:, 2, 1])))
    assert list_deg.max() > 2.0  # the trunk below the head really does roll (2.6 deg at the slowest walk)
    np.testing.assert_allclose(R_head[:, :, 2], np.broadcast_to([0.0, 0.0, 1.0], (m.n_frames, 3)), atol=1e-12)
    fwd = m.body[:, :3, 0]
    np.testing.assert_allclose(R_head[:, :, 0], fwd, atol=1e-12)
    np.testing.assert_allclose(fwd[:, 2], 0.0, atol=1e-15)


def test_head_joints_cancel_any_trunk_rotation():
    rng = np.random.default_rng(11)
    R_back = rot_z(rng.uniform(-3, 3, 50)) @ rot_y(rng.uniform(-0.5, 0.5, 50)) @ rot_x(rng.uniform(-0.5, 0.5, 50))
    heading = rng.uniform(-3, 3, 50)
    q = head_joints(R_back, heading)
    np.testing.assert_allclose(R_back @ rot_z(q[:, 0]) @ rot_y(q[:, 1]) @ rot_x(q[:, 2]), rot_z(heading), atol=1e-14)
