"""DH machinery shared by both chains (walker.dh): link transforms, tables, Jacobian, limits, printing."""

import subprocess
import sys
import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import walker
from walker.dh import LIMIT_TOL_RAD, link_transforms, wrap_angle
from walker.testing import assert_pose_equal

DEG = np.pi / 180.0
joint_vectors = arrays(np.float64, (6,), elements=st.floats(-np.pi, np.pi, allow_nan=False))
CHAINS = {
    "elbow_ideal": walker.elbow(0.3, 0.3, 0.08),
    "elbow_realistic": walker.elbow(0.186, 0.146, 0.10),
    "dual_ideal": walker.dual_elbow(0.42, 0.42, 0.12),
    "dual_realistic": walker.dual_elbow(0.43, 0.41, 0.14),
}


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def test_link_transform_is_rz_tz_tx_rx_product():
    """A_i = Rz(theta + offset) Tz(r) Tx(d) Rx(alpha), the paper's convention (r offset, d length)."""
    rng = np.random.default_rng(1)
    dh = np.column_stack([rng.uniform(-1, 1, 6), rng.uniform(-0.5, 0.5, 6), rng.uniform(-0.5, 0.5, 6),
                          rng.uniform(-np.pi, np.pi, 6)])
    q = rng.uniform(-np.pi, np.pi, 6)
    A = link_transforms(dh, q)
    for i in range(6):
        ref = _rz(q[i] + dh[i, 0]) @ _trans(0, 0, dh[i, 1]) @ _trans(dh[i, 2], 0, 0) @ _rx(dh[i, 3])
        np.testing.assert_allclose(A[i], ref, atol=1e-15)


def test_dh_tables_equal_paper_tables_1_and_2():
    """Tables 1 and 2 of the paper (Sections 2.1, 2.2), transcribed row by row from the paper's text:
    columns theta, r, d, alpha with theta offsets all zero, twist angles in degrees."""
    L1, L2, L3 = 0.31, 0.27, 0.09
    table1 = [(0, 0, 0, -90), (0, 0, L1, 0), (0, 0, L2, 0), (0, 0, 0, -90), (0, 0, 0, -90), (0, L3, 0, 0)]
    table2 = [(0, 0, 0, -90), (0, 0, 0, -90), (0, 0, L1, 0), (0, 0, L2, 0), (0, 0, 0, -90), (0, L3, 0, 0)]
    for chain, table in ((walker.elbow(L1, L2, L3), table1), (walker.dual_elbow(L1, L2, L3), table2)):
        ref = np.array(table, dtype=float)
        ref[:, 3] *= DEG
        assert chain.dh.shape == (6, 4)
        np.testing.assert_array_equal(chain.dh[:, :3], ref[:, :3])
        np.testing.assert_allclose(chain.dh[:, 3], ref[:, 3], rtol=0, atol=1e-15)


def test_dual_elbow_links_are_elbow_links_reversed():
    """Section 2.3: link i of the dual-elbow has the (d, alpha) of link 6 - i of the elbow (i = 1..5),
    with the two middle lengths exchanged; both have the tool offset r6 = L3."""
    e = walker.elbow(0.3, 0.2, 0.1).dh
    d = walker.dual_elbow(0.2, 0.3, 0.1).dh
    for i in range(1, 6):
        np.testing.assert_array_equal(d[i - 1, 2:], e[5 - i, 2:])
    np.testing.assert_array_equal(d[5], e[5])


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_fk_all_frames(name):
    chain = CHAINS[name]
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (5, 6))
    F = chain.fk_all(q)
    assert F.shape == (5, 7, 4, 4)
    np.testing.assert_array_equal(F[:, 0], np.broadcast_to(np.eye(4), (5, 4, 4)))
    assert_pose_equal(F[:, 6], chain.fk(q), atol_m=1e-15, atol_rad=1e-14)
    A = link_transforms(chain.dh, q)
    for i in range(6):
        assert_pose_equal(F[:, i] @ A[:, i], F[:, i + 1], atol_m=1e-15, atol_rad=1e-14)


@pytest.mark.parametrize("name", sorted(CHAINS))
@given(q=joint_vectors)
def test_jacobian_equals_finite_difference_of_fk(name, q):
    chain = CHAINS[name]
    J = chain.jacobian(q)
    h = 1e-6
    T0 = chain.fk(q)
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = h
        Tp, Tm = chain.fk(q + dq), chain.fk(q - dq)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
        W = dR @ T0[:3, :3].T                                  # skew(omega)
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(J[:3, i], v, atol=1e-8)
        np.testing.assert_allclose(J[3:, i], w, atol=1e-8)


@pytest.mark.parametrize("shape", [(), (7,), (2, 3, 4)])
@pytest.mark.parametrize("name", sorted(CHAINS))
def test_batched_equals_loop(name, shape):
    chain = CHAINS[name]
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, shape + (6,))
    T = chain.fk(q)
    outs = {"fk": T, "fk_all": chain.fk_all(q), "jacobian": chain.jacobian(q), "ik": chain.ik(T),
            "singularity_measures": chain.singularity_measures(q), "within_limits": chain.within_limits(q),
            "mirror_joints": chain.mirror_joints(q)}
    assert outs["ik"].shape == shape + (8, 6)
    assert outs["fk_all"].shape == shape + (7, 4, 4)
    assert outs["jacobian"].shape == shape + (6, 6)
    assert outs["singularity_measures"].shape == shape + (3,)
    assert outs["within_limits"].shape == shape
    for idx in np.ndindex(*shape):
        for fname, batched in outs.items():
            arg = T[idx] if fname == "ik" else q[idx]
            np.testing.assert_array_equal(getattr(chain, fname)(arg), batched[idx], err_msg=fname)


def test_wrap_angle_range():
    x = np.array([-3 * np.pi, -np.pi, -np.pi + 1e-9, 0.0, np.pi, 3 * np.pi, 7.0])
    w = wrap_angle(x)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-12)
    assert w[1] == np.pi and w[4] == np.pi


# ---- joint limits -----------------------------------------------------------------------------------

def _limits(**windows_deg):
    lim = np.array([[-180.0, 180.0]] * 6)
    for k, v in windows_deg.items():
        lim[int(k[1]) - 1] = v
    return lim * DEG


def test_within_limits_is_mod_2pi_aware():
    chain = walker.elbow(0.3, 0.25, 0.1, limits=_limits(q1=(120, 360), q3=(0, 150)))
    q = np.zeros((6, 6))
    q[:, 2] = 0.5
    q[0, 0] = 150 * DEG          # inside [120, 360]
    q[1, 0] = -30 * DEG          # = 330 deg: inside
    q[2, 0] = 0.0                # = 360 deg: on the edge, inside
    q[3, 0] = 60 * DEG           # outside
    q[4, 0] = 120 * DEG - 2 * np.pi   # equivalent to the lower edge
    q[5, 2] = -0.1               # q3 outside [0, 150]
    np.testing.assert_array_equal(chain.within_limits(q), [True, True, True, False, True, False])


def test_within_limits_tolerance_and_nan():
    chain = walker.elbow(0.3, 0.25, 0.1, limits=_limits(q3=(0, 150)))
    q = np.zeros((4, 6))
    q[0, 2] = -0.5 * LIMIT_TOL_RAD
    q[1, 2] = -1e-9
    q[2, 2] = 150 * DEG + 0.5 * LIMIT_TOL_RAD
    q[3, 2] = np.nan
    np.testing.assert_array_equal(chain.within_limits(q), [True, False, True, False])


def test_default_limits_are_full_circle():
    chain = walker.dual_elbow(0.4, 0.4, 0.1)
    np.testing.assert_array_equal(chain.limits, np.array([[-np.pi, np.pi]] * 6))
    assert chain.ideal
    assert not walker.dual_elbow(0.4, 0.39, 0.1).ideal
    assert chain.within_limits(np.random.default_rng(4).uniform(-10, 10, (100, 6))).all()


@pytest.mark.parametrize("factory", [walker.elbow, walker.dual_elbow])
@pytest.mark.parametrize("limits, match", [
    (np.array([[1.0, 0.0]] + [[-1.0, 1.0]] * 5), "lower <= upper"),
    (np.array([[-4.0, 3.0]] + [[-1.0, 1.0]] * 5), "2 pi"),
    (np.array([[np.nan, 1.0]] + [[-1.0, 1.0]] * 5), "finite"),
    (np.zeros((5, 2)), "shape"),
    ("wide", "numeric"),
])
def test_bad_limits_raise(factory, limits, match):
    with pytest.raises(ValueError, match=f"limits.*{match}"):
        factory(0.3, 0.3, 0.1, limits=limits)


@pytest.mark.parametrize("factory", [walker.elbow, walker.dual_elbow])
@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("bad", [0.0, -0.2, np.nan, np.inf, "x", np.complex128(0.3), True, None])
def test_bad_lengths_raise(factory, which, bad):
    args = [0.3, 0.3, 0.1]
    args[which] = bad
    with pytest.raises(ValueError, match=f"L{which + 1}"):
        factory(*args)


@pytest.mark.parametrize("name", sorted(CHAINS))
@pytest.mark.parametrize("bad, match", [(np.zeros(5), "shape"), (np.zeros((2, 7)), "shape"),
                                        (np.array([0, 0, np.nan, 0, 0, 0.0]), "finite"),
                                        (np.array([0, 0, np.inf, 0, 0, 0.0]), "finite"),
                                        (np.zeros(6) + 1e-3j, r"must be real \(not complex\)"),
                                        (None, "must be a numeric array, got None")])
def test_bad_joint_vectors_raise(name, bad, match):
    chain = CHAINS[name]
    nan_ok = () if match == "finite" else (chain.within_limits, chain.in_window, chain.mirror_joints)
    for f in (chain.fk, chain.fk_all, chain.jacobian, chain.singularity_measures, *nan_ok):
        with pytest.raises(ValueError, match=f"q.*{match}"):
            f(bad)


def test_chain_is_frozen_and_limits_read_only():
    chain = walker.elbow(0.3, 0.25, 0.1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        chain.L1 = 0.5
    with pytest.raises(ValueError):
        chain.limits[0, 0] = 0.0


def test_str_prints_dh_table_in_degrees_with_limits():
    chain = walker.dual_elbow(0.43, 0.41, 0.12, limits=_limits(q4=(-140, 0)))
    text = str(chain)
    assert "Table 2" in text
    assert "-90°" in text and "-140°" in text and "0.43" in text and "0.12" in text
    assert len([ln for ln in text.splitlines() if ln.startswith("| ")]) == 7   # header + 6 joints


@pytest.mark.parametrize("module, table", [("walker.elbow", "Table 1"), ("walker.dual_elbow", "Table 2")])
def test_module_main_prints_table(module, table):
    out = subprocess.run([sys.executable, "-m", module], capture_output=True, text=True, check=True).stdout
    assert table in out and "alpha" in out
