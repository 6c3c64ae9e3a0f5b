"""walker.gait.progression: gait phase <-> arc length <-> time along a path."""

import numpy as np
import pytest

import walker
from walker.gait.boulic import cycle_laws
from walker.gait.progression import Progression

HT = 0.9275  # leg height of a 1.75 m model, metres


def test_uniform_walk_is_exactly_linear():
    """At one speed s = phi x stride and time = phi x Dc exactly (the symmetry shortcut's periodicity)."""
    prog = Progression.along(walker.Path.straight(), 1.3, HT, 8)
    laws = cycle_laws(1.3 / HT)
    assert prog.uniform
    assert prog.stride_m == pytest.approx(float(laws.rel_stride) * HT, rel=1e-15)
    assert prog.cycle_s == pytest.approx(float(laws.cycle_s), rel=1e-15)
    phi = np.arange(0, 81) / 20
    np.testing.assert_array_equal(prog.s_of_phi(phi), phi * prog.stride_m)
    np.testing.assert_array_equal(prog.time_of_phi(phi), phi * prog.cycle_s)
    np.testing.assert_allclose(prog.rv_at_phi(phi), 1.3 / HT)


def test_speed_change_integrates_stride_and_time():
    """With a speed change the phase advances by one cycle per local stride: dphi/ds = 1 / stride(v),
    dt/ds = 1 / v (checked by finite differences on the tables)."""
    path = walker.Path([[0, 0], [4, 0], [9, 0]], [1.0, 1.6], transition_m=2.0)
    prog = Progression.along(path, 1.0, HT, 12)
    assert not prog.uniform
    phi = np.linspace(0.0, 5.5, 400)
    s, time = prog.s_of_phi(phi), prog.time_of_phi(phi)
    assert np.all(np.diff(s) > 0) and np.all(np.diff(time) > 0)
    v = prog.speed_at_phi(phi)
    stride = cycle_laws(v / HT).rel_stride * HT
    ds_dphi = np.gradient(s, phi)
    np.testing.assert_allclose(ds_dphi[1:-1], stride[1:-1], rtol=2e-3)
    np.testing.assert_allclose(np.gradient(time, phi)[1:-1], (stride / v)[1:-1], rtol=2e-3)
    assert v[0] == pytest.approx(1.0) and v[-1] == pytest.approx(1.6)
    assert prog.s_of_phi(0.0) == 0.0 and prog.time_of_phi(0.0) == 0.0


def test_heading_follows_the_path():
    path = walker.Path([[0, 0], [3, 0], [3, 3]], 1.2)
    prog = Progression.along(path, 1.2, HT, 10)
    assert prog.heading_at_phi(0.0) == pytest.approx(0.0)
    assert prog.heading_at_phi(4.5) == pytest.approx(np.pi / 2)


@pytest.mark.parametrize("path, envelope", [
    (walker.Path.straight(), None),
    (walker.Path([[0, 0], [4, 0], [9, 0]], [1.0, 1.6], transition_m=2.0), None),
    (walker.Path.straight(), walker.gait.transitions.SpeedEnvelope(True, True, 4.0, 1.2, 1.2)),
])
def test_phi_of_time_inverts_time_of_phi(path, envelope):
    """phi_of_time is the inverse of time_of_phi: uniform, on the speed-change tables and over a speed envelope
    (where time still advances by the cycle duration while the speed ramps from 0)."""
    prog = Progression.along(path, 1.0, HT, 8, envelope)
    lo = -0.5 if envelope is not None else 0.0
    phi = np.linspace(lo, 4.0, 333)
    np.testing.assert_allclose(prog.phi_of_time(prog.time_of_phi(phi)), phi, rtol=0, atol=1e-12)
    t = np.linspace(*prog.time_of_phi([lo, 4.0]), 97)
    np.testing.assert_allclose(prog.time_of_phi(prog.phi_of_time(t)), t, rtol=0, atol=1e-12)
