"""walker.gait.boulic: Boulic's global walking laws (Boulic, Magnenat-Thalmann & Thalmann 1990, as transcribed by
V.C. Chen, *The Micro-Doppler Effect in Radar*, 2011).

The reference numbers are evaluated from the published formulas (rounded as printed): cycle duration Dc,
stance fraction and relative stride RLc at rv = 1.0 / 1.5 / 2.0 / 2.3, and the extrema of the hip and knee
curves; the three slips of the transcription (sign of the lateral and fore/aft amplitudes at rv = 0.5, the
list amplitude, Dc's units) are tested as fixed.
"""

import numpy as np
import pytest

import walker
from walker.gait import boulic as gait


@pytest.fixture(scope="module")
def model():
    return walker.HumanModel(1.75)


# ----------------------------------------------------------------------------------------------- laws
@pytest.mark.parametrize("rv, dc, stance, rlc", [(1.0, 1.35, 0.646, 1.35), (1.5, 1.10, 0.622, 1.65),
                                                 (2.0, 0.95, 0.602, 1.90), (2.3, 0.89, 0.591, 2.04)])
def test_cycle_laws_match_gait_notes_table(rv, dc, stance, rlc):
    """Dc, stance fraction and RLc at rv 1.0 / 1.5 / 2.0 / 2.3 from the published laws (rounded)."""
    laws = gait.cycle_laws(rv)
    assert laws.cycle_s == pytest.approx(dc, abs=0.006)
    assert laws.stance_fraction == pytest.approx(stance, abs=0.0006)
    assert laws.rel_stride == pytest.approx(rlc, abs=0.006)
    # Dc = RLc / rv is already in seconds (a port divides by Ht once more), double support = 2 (Ds/Dc - 1/2)
    assert laws.cycle_s == pytest.approx(laws.rel_stride / rv)
    assert laws.double_support_fraction == pytest.approx(2 * (laws.stance_fraction - 0.5))
    assert laws.stance_s + laws.swing_s == pytest.approx(laws.cycle_s)


def test_pelvis_translation_laws():
    t = np.linspace(0, 1, 2001)
    for rv in (0.8, 1.5, 2.2):
        fwd, left, up = gait.pelvis_translation(t, rv).T
        assert up.max() <= 1e-15  # the vertical law only lowers the body below its standing height
        assert np.ptp(up) == pytest.approx(0.03 * rv, rel=1e-4)
        # over the right stance leg (to the right, -y) at t = 0.35
        assert t[np.argmin(left)] == pytest.approx(0.35, abs=1e-3)
        assert left.min() == pytest.approx(-0.032, rel=1e-6)
        assert np.abs(fwd).max() == pytest.approx(0.021, rel=1e-4)
        # lowest twice per cycle, in the double supports (t ~ 0.05 and 0.55)
        assert t[np.argmin(up[t < 0.5])] == pytest.approx(0.05, abs=1e-3)


def test_translation_amplitudes_continuous_at_rv_half():
    """The transcription flips the sign of the lateral and fore/aft amplitudes at rv = 0.5; here they join."""
    t = np.linspace(0, 1, 101)
    a = gait.pelvis_translation(t, 0.5 - 1e-9)
    b = gait.pelvis_translation(t, 0.5 + 1e-9)
    np.testing.assert_allclose(a, b, atol=1e-8)


def test_pelvis_rotation_laws():
    t = np.linspace(0, 1, 4001)
    rv = 1.5
    torsion, tilt, lst = np.rad2deg(gait.pelvis_rotation(t, rv)).T
    assert torsion[0] == pytest.approx(4 * rv)  # right hip forward at the right heel strike
    assert torsion.min() == pytest.approx(-4 * rv, rel=1e-6)
    assert tilt.min() >= -1e-12 and tilt.max() == pytest.approx(4.0, rel=1e-5)
    # list: 3.32 rv deg (a port has 0.01 rv), the left side dropping in the right stance at t = 0.15
    assert lst.min() == pytest.approx(-3.32 * rv, rel=1e-6)
    assert t[np.argmin(lst)] == pytest.approx(0.15, abs=1e-3)
    assert t[np.argmax(lst)] == pytest.approx(0.65, abs=1e-3)
    assert np.abs(np.diff(lst)).max() < 0.05  # continuous


def test_thorax_counter_rotates_against_pelvis():
    t = np.array([0.1, 0.4, 0.6, 0.9])
    pelvis = gait.pelvis_rotation(t, 1.2)[:, 0]
    thorax = gait.thorax_torsion(t, 1.2)
    assert np.all(np.sign(pelvis) == -np.sign(thorax))
    np.testing.assert_allclose(np.rad2deg(np.abs(thorax)), [1.6, 1.8, 1.6, 1.8], atol=1e-12)


@pytest.mark.parametrize("rv, hip_max, knee_peak, knee_peak_t", [(1.0, 25.0, 70.0, 0.75), (1.5, 25.7, 69.0, 0.74),
                                                                  (2.3, 28.5, 67.0, 0.72)])
def test_sagittal_curves_match_gait_notes_extrema(rv, hip_max, knee_peak, knee_peak_t):
    """Extrema of Boulic's hip and knee curves, evaluated from the control points (periodic PCHIP)."""
    t = np.linspace(0, 1, 20001)
    sf = gait.cycle_laws(rv).stance_fraction
    hip, knee, ankle = np.rad2deg(gait.sagittal_angles(t, rv, sf)).T
    assert hip.max() == pytest.approx(hip_max, abs=0.15)
    assert hip.min() == pytest.approx(-15.0, abs=0.05)
    assert knee.max() == pytest.approx(knee_peak, abs=0.6)
    assert t[np.argmax(knee)] == pytest.approx(knee_peak_t, abs=0.006)


def test_sagittal_curves_continuous_across_regimes():
    t = np.linspace(0, 1, 201)
    for rv in (1.3,):
        a = gait.sagittal_angles(t, rv - 1e-9, gait.cycle_laws(rv).stance_fraction)
        b = gait.sagittal_angles(t, rv + 1e-9, gait.cycle_laws(rv).stance_fraction)
        np.testing.assert_allclose(a, b, atol=1e-7)


def test_speed_range_scales_with_leg_height(model):
    lo, hi = gait.speed_range(model)
    assert lo == pytest.approx(gait.RV_RANGE[0] * model.hip_height)
    assert hi == pytest.approx(gait.RV_RANGE[1] * model.hip_height)
    assert lo < 0.8 and hi > 1.8  # covers the tested walks at 1.75 m




def test_cycle_laws_is_frozen_and_vectorised():
    laws = gait.cycle_laws(np.array([1.0, 2.0]))
    assert isinstance(laws, gait.CycleLaws) and laws.cycle_s.shape == (2,)
    with pytest.raises(AttributeError):
        laws.cycle_s = 1.0


def test_control_point_tables_are_the_curves_knots():
    """At regime b (u = 0) the curves pass through the tables' points (degrees), e.g. the knee's swing peak."""
    rv = 1.0
    sf = float(gait.cycle_laws(rv).stance_fraction)
    for j, table in enumerate((gait.HIP_POINTS, gait.KNEE_POINTS, gait.ANKLE_POINTS)):
        t = np.array([sf if p[0] is None else p[0] for p in table])
        got = np.rad2deg(gait.sagittal_angles(t, rv, sf))[:, j]
        np.testing.assert_allclose(got, [p[2] for p in table], rtol=0, atol=1e-5)  # hip: regime b + 1e-7 u
