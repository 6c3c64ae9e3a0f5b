"""Elbow chain (arm model, paper Section 2.1, Table 1): IK round trip, branches, batching."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import walker
from walker.dh import wrap_angle

CHAINS = {
    "ideal": walker.elbow(0.3, 0.3, 0.08),
    "realistic": walker.elbow(0.186, 0.146, 0.10),
}

joint_vectors = arrays(np.float64, (6,), elements=st.floats(-np.pi, np.pi, allow_nan=False))


@pytest.mark.parametrize("name", sorted(CHAINS))
@given(q=joint_vectors)
def test_ik_round_trip_every_branch_reproduces_pose(name, q):
    chain = CHAINS[name]
    T = chain.fk(q)
    Q = chain.ik(T)
    assert Q.shape == (8, 6)
    valid = ~np.isnan(Q[:, 0])
    assert valid.any()
    np.testing.assert_allclose(chain.fk(Q[valid]), np.broadcast_to(T, (valid.sum(), 4, 4)), atol=1e-9)
    # q itself is among the branches (angles compared wrapped; tolerance loosens only near singularities)
    dist = np.abs(wrap_angle(Q[valid] - q)).max(axis=-1)
    sing = np.abs(chain.singularity_measures(q)).min()
    assert dist.min() < 1e-7 or sing < 1e-3
