"""The sparse (frontal QR) implementation of the one independent-row rule.

:func:`workbench.kinematics.independent_rows` on a scipy sparse matrix must keep exactly the
rows the dense modified Gram–Schmidt keeps (the old implementation, kept as the oracle: the
same function on the dense array), for random matrices and for the joint Jacobians of the
library and of larger chains and lattices, with and without the drive row.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import mechanisms
from workbench.errors import WorkbenchError
from workbench.kinematics import independent_rows
from workbench.motion.twist_constraints import (
    assembled_jacobian,
    constraint_rows,
    mode_row_indices,
)


@settings(max_examples=200, deadline=None)
@given(st.integers(2, 12), st.integers(1, 6), st.integers(0, 14), st.integers(0, 2**31))
def test_sparse_keeps_the_rows_the_dense_rule_keeps(n, rank, extra, seed):
    rng = np.random.default_rng(seed)
    rank = min(rank, n)
    basis = rng.normal(size=(rank, n)) * (rng.random((rank, n)) < 0.5)
    mix = rng.normal(size=(extra, rank)) * (rng.random((extra, rank)) < 0.4)
    rows = np.concatenate([basis, mix @ basis, np.zeros((1, n))])
    rows = rows[rng.permutation(len(rows))]
    np.testing.assert_array_equal(independent_rows(sp.csr_matrix(rows)),
                                  independent_rows(rows))


def test_sparse_rule_on_the_documented_example():
    rows = np.array([[1.0, 0, 0], [0, 1, 0], [2, -3, 0], [0, 0, 0], [1, 1, 1], [0, 0, 5]])
    np.testing.assert_array_equal(independent_rows(sp.csr_matrix(rows)), [0, 1, 4])
    np.testing.assert_array_equal(independent_rows(sp.csc_matrix(rows[::-1])), [0, 1, 3])
    # explicit zeros and duplicates in the storage change nothing
    coo = sp.coo_matrix(([1.0, 0.0, 1.0, 1.0], ([0, 0, 1, 1], [0, 1, 0, 0])), shape=(2, 2))
    np.testing.assert_array_equal(independent_rows(coo), [0])


def test_sparse_input_is_checked():
    with pytest.raises(WorkbenchError, match="matrix"):
        independent_rows(sp.csr_matrix(np.array([[np.inf, 1.0]])))
    with pytest.raises(WorkbenchError, match="rtol"):
        independent_rows(sp.eye(2, format="csr"), rtol=2.0)
    # count= works on a sparse matrix too (densely)
    np.testing.assert_array_equal(
        independent_rows(sp.eye(3, format="csr"), count=2, pinned=1), [0, 1])


CASES = [
    ("four_bar", {}), ("bennett", {}), ("evolution_door", {}),
    ("evolution_door", {"leaves": 2}), ("sarrus", {}), ("rssr", {}), ("slider_crank", {}),
    ("spherical_four_bar", {}), ("helical", {}), ("rotating_squares", {"rows": 7, "cols": 9}),
    ("chain", {"links": 80, "spatial": True}),
]


@pytest.mark.parametrize(("name", "params"), CASES)
@pytest.mark.parametrize("drive", [False, True])
def test_joint_rows_chosen_as_by_the_dense_rule(name, params, drive):
    mech = mechanisms.build(name, **params)
    rows = constraint_rows(mech, drive_input=drive)
    dense = independent_rows(assembled_jacobian(mech, rows))
    np.testing.assert_array_equal(mode_row_indices(mech, drive_input=drive), dense)


@pytest.mark.slow
def test_row_choice_at_scale_matches_the_dense_rule_and_an_svd_rank():
    mech = mechanisms.build("rotating_squares", rows=10, cols=12)
    rows = constraint_rows(mech, drive_input=True)
    jac = assembled_jacobian(mech, rows)
    keep = mode_row_indices(mech, drive_input=True)
    np.testing.assert_array_equal(keep, independent_rows(jac))
    # independently: the kept rows are a basis of the row space (numpy's SVD rank)
    assert keep.size == np.linalg.matrix_rank(jac) == np.linalg.matrix_rank(jac[keep])
    assert keep[0] == 0  # the drive row is kept
