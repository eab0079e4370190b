"""The one rule for independent constraint rows: :func:`workbench.kinematics.independent_rows`."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from workbench.errors import WorkbenchError
from workbench.kinematics import independent_rows


def test_earlier_rows_win_and_dependent_rows_are_left_out():
    rows = np.array([
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [2.0, -3.0, 0.0],  # a combination of the first two
        [0.0, 0.0, 0.0],  # zero: never kept
        [1.0, 1.0, 1.0],
        [0.0, 0.0, 5.0],  # depends on all before
    ])
    np.testing.assert_array_equal(independent_rows(rows), [0, 1, 4])
    # reversed order: the other end wins
    np.testing.assert_array_equal(independent_rows(rows[::-1]), [0, 1, 3])


@given(st.integers(1, 6), st.integers(1, 6), st.integers(0, 10_000))
def test_kept_rows_are_a_basis_of_the_row_space(n_rank, n_extra, seed):
    rng = np.random.default_rng(seed)
    n = 8
    basis = rng.normal(size=(n_rank, n))
    rows = np.concatenate([basis, rng.normal(size=(n_extra, n_rank)) @ basis])
    rows = rows[rng.permutation(len(rows))]
    keep = independent_rows(rows)
    assert keep.size == np.linalg.matrix_rank(rows) == n_rank
    assert np.linalg.matrix_rank(rows[keep]) == n_rank
    # greedy in order: every row left out depends on the kept rows before it
    for i in np.setdiff1d(np.arange(len(rows)), keep):
        before = rows[keep[keep < i]]
        assert before.size  # a non-zero first row is always kept
        coef = np.linalg.lstsq(before.T, rows[i], rcond=None)[0]
        assert np.allclose(before.T @ coef, rows[i], atol=1e-8 * np.linalg.norm(rows[i]))


def test_a_fixed_count_keeps_the_pinned_rows_and_the_best_conditioned_others():
    rows = np.array([
        [0.0, 0.0, 1.0],  # pinned (a drive row)
        [1.0, 0.0, 0.0],
        [1.0, 1e-6, 0.0],  # nearly the row before: the worse choice
        [0.0, 1.0, 0.0],
    ])
    keep = independent_rows(rows, count=3, pinned=1)
    assert keep[0] == 0 and keep.size == 3
    assert np.linalg.matrix_rank(rows[keep]) == 3
    assert set(keep.tolist()) in ({0, 1, 3}, {0, 2, 3})
    # drifted off exact dependence: the threshold would keep four, count keeps three
    assert independent_rows(rows, rtol=1e-9).size == 3
    np.testing.assert_array_equal(independent_rows(rows, count=1, pinned=1), [0])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"matrix": np.zeros(3)}, "matrix"), ({"matrix": [[np.nan, 1.0]]}, "matrix"),
     ({"matrix": [["a", 1.0]]}, "matrix"), ({"matrix": np.eye(2), "rtol": 0.0}, "rtol"),
     ({"matrix": np.eye(2), "rtol": 1.5}, "rtol"), ({"matrix": np.eye(2), "count": 3}, "count"),
     ({"matrix": np.eye(2), "count": 1, "pinned": 2}, "count")],
)
def test_bad_input_names_the_argument(kwargs, name):
    with pytest.raises(WorkbenchError, match=name):
        independent_rows(**kwargs)
