"""Singularity-robust resolved-motion-rate control (chain.track), decoupled form (paper Section 4.2, ref. [24])."""

import dataclasses

import numpy as np
import pytest

import walker

LEG = walker.dual_elbow(0.43, 0.42, 0.12)
ARM = walker.elbow(0.3, 0.25, 0.1)
DT = 0.002


def _leg_path(knee):
    t = np.arange(0.0, 0.6 + DT / 2, DT)
    q = np.stack([0.05 * np.sin(2 * t), 1.5 + 0.1 * t, 0.1 * np.sin(t), knee(t), 0.3 - 0.5 * t, 0.2 * t], -1)
    return t, q


def _heel_strike_path():
    """The knee straightens fully at t0 = 0.3 s (q4 = -3 (t - t0)^2 reaches 0) while the planned foot goes
    2 mm beyond the reach of the leg around t0, as a gait planner's heel strike may ask."""
    t, q = _leg_path(lambda t: -3.0 * (t - 0.3) ** 2)
    T = LEG.fk(q)
    H = LEG.fk_all(q)[:, 5, :3, 3]                       # ankle; the hip centre B is the base origin
    T[:, :3, 3] += 0.002 * np.exp(-((t - 0.3) / 0.03) ** 2)[:, None] * H / np.linalg.norm(H, axis=1)[:, None]
    return t, q, T


def test_heel_strike_rates_stay_bounded_and_smooth_with_dls_but_blow_up_without():
    t, q, T = _heel_strike_path()
    assert np.isnan(LEG.ik(T[len(t) // 2])).all()                      # the target at t0 is out of reach
    dls = LEG.track(T, q[0], dt=DT, gain=50.0)
    plain = LEG.track(T, q[0], dt=DT, gain=50.0, damped=False)
    rate_dls = np.abs(dls.qdot[:-1]).max()
    jump_dls = np.abs(np.diff(dls.qdot[:-1], axis=0)).max()
    assert np.isfinite(dls.qdot).all()
    assert rate_dls < 5.0                                                # rad/s, bounded
    assert jump_dls < 0.5                                                # rad/s per 2 ms step, smooth
    plain_rates = np.abs(plain.qdot[:-1])
    assert (not np.isfinite(plain_rates).all()) or plain_rates.max() > 20.0 * rate_dls
    # the leg did pass through the stretched knee, and damping acted there only
    assert np.abs(np.sin(dls.q[:, 3])).min() < 0.05
    eps = 0.04
    assert np.all(dls.damping[dls.sigma_min[:, 0] >= eps, 0] == 0.0)
    assert dls.damping[:, 0].max() > 0.0
    assert np.all(plain.damping == 0.0)
    # tracking: within 3 mm throughout (the 2 mm overreach cannot be met), and back on the path afterwards
    assert dls.position_error_m.max() < 3e-3
    assert dls.position_error_m[-1] < 1e-4
    assert dls.damping[-5:, 0].max() == 0.0


def test_knee_straightening_exactly_is_tracked_smoothly():
    t, q = _leg_path(lambda t: -3.0 * (t - 0.3) ** 2)
    assert q[150, 3] == 0.0                                              # a sample sits on the singularity
    r = LEG.track(LEG.fk(q), q[0], dt=DT, gain=50.0)
    assert np.isfinite(r.qdot).all()
    assert np.abs(r.qdot).max() < 5.0
    assert np.abs(np.diff(r.qdot[:-1], axis=0)).max() < 0.5
    assert r.position_error_m.max() < 2e-3
    assert r.orientation_error_rad.max() < 2e-2


@pytest.mark.parametrize("chain", [LEG, ARM], ids=["leg", "arm"])
def test_away_from_singularities_dls_is_the_exact_inverse_and_tracks(chain):
    t = np.arange(0.0, 0.5 + DT / 2, DT)
    if chain is LEG:
        q = np.stack([0.2 * t, 1.3 + 0.2 * t, 0.1 * t, -0.9 + 0.4 * t, 0.4 - 0.3 * t, 0.5 * t], -1)
    else:
        q = np.stack([0.2 * t, 0.3 + 0.2 * t, 1.0 + 0.3 * t, 0.4 - 0.2 * t, 1.0 + 0.2 * t, 0.5 * t], -1)
    assert np.abs(chain.singularity_measures(q)).min() > 0.1
    T = chain.fk(q)
    dls = chain.track(T, q[0], dt=DT, gain=50.0)
    plain = chain.track(T, q[0], dt=DT, gain=50.0, damped=False)
    assert np.all(dls.damping == 0.0)
    np.testing.assert_array_equal(dls.q, plain.q)
    assert dls.position_error_m.max() < 1e-5
    assert dls.orientation_error_rad.max() < 1e-4
    np.testing.assert_allclose(dls.q, q, atol=1e-3)
    # the decoupled rates solve the full Jacobian: J qdot = commanded twist (finite difference of the path)
    J = chain.jacobian(dls.q[100])
    twist = J @ dls.qdot[100]
    v_path = (T[101, :3, 3] - T[100, :3, 3]) / DT
    np.testing.assert_allclose(twist[:3], v_path, atol=2e-3)


def test_track_from_an_offset_start_converges():
    t, q = _leg_path(lambda t: -0.9 + 0.2 * t)
    q0 = q[0] + np.array([0.02, -0.02, 0.01, 0.03, -0.02, 0.01])
    r = LEG.track(LEG.fk(q), q0, dt=DT, gain=50.0)
    assert r.position_error_m[0] > 5e-3
    # down from > 5 mm to the first-order (Euler) lag of a CLIK at gain * dt = 0.1
    assert r.position_error_m[-1] < 1e-5
    assert r.orientation_error_rad[-1] < 1e-4


def test_track_result_is_frozen_with_shapes():
    t, q = _leg_path(lambda t: -0.9 + 0.2 * t)
    r = LEG.track(LEG.fk(q[:20]), q[0], dt=DT)
    assert r.q.shape == (20, 6) and r.qdot.shape == (20, 6)
    assert r.damping.shape == (20, 2) and r.sigma_min.shape == (20, 2)
    assert r.position_error_m.shape == (20,) and r.orientation_error_rad.shape == (20,)
    assert r.dt == DT
    np.testing.assert_array_equal(r.q[0], q[0])
    np.testing.assert_allclose(r.q[1:], r.q[:-1] + DT * r.qdot[:-1], atol=1e-15)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.dt = 1.0


@pytest.mark.parametrize("kwargs, match", [
    ({"T_path": np.eye(4)}, "T_path"),
    ({"T_path": np.eye(4)[None]}, "T_path"),
    ({"T_path": np.full((3, 4, 4), np.nan)}, "T_path"),
    ({"q0": np.zeros(5)}, "q0"),
    ({"q0": np.zeros((2, 6))}, "q0"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -1.0}, "dt"),
    ({"gain": 1e4}, "gain"),
    ({"gain": -1.0}, "gain"),
    ({"sigma_eps": (0.0, 0.1)}, "sigma_eps"),
    ({"sigma_eps": 0.1}, "sigma_eps"),
    ({"damping_max": (-1.0, 0.1)}, "damping_max"),
    ({"damped": "False"}, "damped must be True or False, got 'False'"),
    ({"damped": None}, "damped must be True or False"),
    ({"damped": 0}, "damped must be True or False"),
    ({"q0": np.zeros(6) + 1j}, r"q0 must be real \(not complex\)"),
    ({"T_path": np.broadcast_to(np.eye(4) + 0j, (3, 4, 4))}, r"T_path must be real"),
    ({"dt": np.complex128(0.01)}, "dt must be a real number"),
])
def test_track_bad_input_raises(kwargs, match):
    args = {"T_path": np.broadcast_to(LEG.fk(np.array([0, 1.3, 0, -0.9, 0.4, 0.0])), (3, 4, 4)),
            "q0": np.array([0, 1.3, 0, -0.9, 0.4, 0.0])}
    args.update({k: v for k, v in kwargs.items() if k in args})
    opts = {k: v for k, v in kwargs.items() if k not in args}
    with pytest.raises(ValueError, match=f"^{match}"):
        LEG.track(args["T_path"], args["q0"], **opts)
