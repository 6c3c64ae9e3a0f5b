"""walker.gait.knee: the stance legs' knee targets (loading response, push-off) against adult norms."""

import numpy as np
import pytest

from walker.gait.knee import (KNEE_MIN_FLEXION_RAD, KNEE_TOE_OFF_RAD, LOADING_END, PUSH_OFF_SMOOTH_RAD,
                              push_off_knee, stance_knee)


def test_loading_response_bump():
    """5 deg at heel strike, a peak of 15-20 deg at 12-15 % of the cycle (Perry & Burnfield), back to the
    minimum by LOADING_END, C1 throughout; larger in Boulic's regime c."""
    t = np.linspace(-0.1, 0.6, 7001)
    k = np.rad2deg(stance_knee(t, 1.2))
    assert k[t <= 0].max() == pytest.approx(5.0) and k[t >= LOADING_END].max() == pytest.approx(5.0)
    assert 15.0 <= k.max() <= 20.0 and 0.12 <= t[np.argmax(k)] <= 0.16
    assert np.abs(np.diff(k, 2)).max() < 1e-3  # no kink (C1: second differences stay small)
    assert np.rad2deg(stance_knee(0.15, 2.3)) > k.max() + 5.0


def test_push_off_target_rises_monotonically_to_toe_off():
    t_ho, t_to = 0.35, 0.62
    t = np.linspace(0.0, 0.9, 901)
    k = push_off_knee(t, t_ho, t_to)
    assert np.all(np.diff(k) >= 0)
    np.testing.assert_allclose(k[t <= t_ho], KNEE_MIN_FLEXION_RAD - 2 * PUSH_OFF_SMOOTH_RAD)
    assert push_off_knee(t_to, t_ho, t_to) == pytest.approx(KNEE_TOE_OFF_RAD)
    np.testing.assert_allclose(k[t >= t_to], KNEE_TOE_OFF_RAD)
    assert 30.0 <= np.rad2deg(KNEE_TOE_OFF_RAD) <= 45.0  # norm ~40 deg at toe off
    slope = np.gradient(k, t)
    assert slope[np.searchsorted(t, t_to) - 2] < 0.1 * slope[np.searchsorted(t, t_ho) + 2]  # concave rise
