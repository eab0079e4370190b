"""Compiled kernels run by the interpreter for one evaluation (workbench.jit).

References: the compiled kernels themselves (numba), on the same inputs: the interpreted
run executes the same statements, so the values must agree bit for bit. A fresh Python
process shows which calls start numba (its own state, read by ``numba_started``, checked
against a compiled call).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import mechanisms
import workbench.jit as jit
from workbench.errors import WorkbenchError
from workbench.kinematics import independent_rows, rank, rows
from workbench.model import Body, Joint, Mechanism
from workbench.motion.twist_constraints import assembled_jacobian

MECHANISMS = ["evolution_door", "bennett", "helical", "slider_crank", "sarrus",
              "spherical_four_bar", "rssr"]


def _disc() -> Mechanism:
    """A disc rolling on a moving plate (the rolling and contact row forms)."""
    def body(name, com):
        com = np.asarray(com, dtype=float)
        pts = np.array([com + [0.1, 0.02, -0.03], com + [0.0, 0.3, 0.0], com + [0.0, 0.0, 0.3]])
        return Body(name, pts, mass=2.0, center_of_mass=com, inertia=np.diag([0.3, 0.2, 0.25]))

    centre = np.array([0.3, -0.2, 0.9])
    joints = [Joint("roll", "rolling_disc", "plate", "disc", centre, axis=[0.0, 0.0, 1.0],
                    axis2=[0.8, 0.0, 0.6], radius=0.35, locked=("tx", "ty", "tz"))]
    return Mechanism([body("disc", centre + [0.05, -0.02, 0.01]),
                      body("plate", [0.0, 0.4, -0.3])], joints, allow_free=True)


def _configurations(mech: Mechanism, seed: int, steps: int = 3):
    """Random poses near the assembly: (M, B, 3) centres of mass and (M, B, 3, 3) rotations."""
    rng = np.random.default_rng(seed)
    nb = len(mech.bodies)
    com = np.array([b.center_of_mass for b in mech.bodies], dtype=float)
    pos = com[None] + 0.05 * rng.standard_normal((steps, nb, 3))
    rot = Rotation.from_rotvec(0.3 * rng.standard_normal((steps * nb, 3))).as_matrix()
    return pos, rot.reshape(steps, nb, 3, 3)


@pytest.mark.parametrize("name", [*MECHANISMS, "rolling disc"])
@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_interpreted_rows_jacobian_is_the_compiled_one_bit_for_bit(name, seed):
    mech = _disc() if name == "rolling disc" else mechanisms.build(name)
    table = rows.row_table(mech)
    pos, rot = _configurations(mech, seed)
    args = (*table.kernel_args(), pos, rot)
    np.testing.assert_array_equal(jit.interpreted(rows._blocks_kernel)(*args),
                                  rows._blocks_kernel(*args))


def _dependent_sparse(seed: int) -> sp.csr_matrix:
    """Rows touching two of a chain's bodies each, some of them sums of earlier ones."""
    rng = np.random.default_rng(seed)
    n_bodies = int(rng.integers(2, 9))
    out = []
    for _ in range(int(rng.integers(3, 40))):
        if len(out) > 2 and rng.random() < 0.3:  # dependent: a combination of two earlier
            i, j = rng.choice(len(out), 2, replace=False)
            out.append(rng.standard_normal() * out[i] + rng.standard_normal() * out[j])
            continue
        row = np.zeros(6 * n_bodies)
        b = int(rng.integers(0, n_bodies))
        row[6 * b: 6 * b + 6] = rng.standard_normal(6)
        if b + 1 < n_bodies:
            row[6 * b + 6: 6 * b + 12] = rng.standard_normal(6)
        if rng.random() < 0.1:
            row[:] = 0.0  # a zero row: never kept
        out.append(row)
    return sp.csr_matrix(np.array(out))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_the_interpreted_independent_rows_are_the_compiled_ones(seed, monkeypatch_module):
    matrix = _dependent_sparse(seed)
    compiled = independent_rows(matrix)
    monkeypatch_module.setattr(jit, "numba_started", lambda: False)
    try:
        interpreted = independent_rows(matrix)
    finally:
        monkeypatch_module.undo()
    np.testing.assert_array_equal(interpreted, compiled)
    assert interpreted.dtype == compiled.dtype


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as mp:
        yield mp


@pytest.mark.parametrize("name", MECHANISMS)
def test_the_assembled_jacobian_does_not_depend_on_the_path(name, monkeypatch):
    mech = mechanisms.build(name)
    compiled = assembled_jacobian(mech, sparse=True).toarray()
    spied = []
    original = jit.interpreted
    monkeypatch.setattr(jit, "numba_started", lambda: False)
    monkeypatch.setattr(jit, "interpreted", lambda k: spied.append(k) or original(k))
    interpreted = assembled_jacobian(mech, sparse=True).toarray()
    assert spied == [rows._blocks_kernel]  # the interpreter did run it
    np.testing.assert_array_equal(interpreted, compiled)


def test_one_off_chooses_by_numbas_state_and_the_work(monkeypatch):
    kernel = rank._frontal_rows
    assert jit.numba_started()  # this process has made compiled calls
    assert jit.one_off(kernel, 1) is kernel
    monkeypatch.setattr(jit, "numba_started", lambda: False)
    assert jit.one_off(kernel, jit.ONE_OFF_WORK) is jit.interpreted(kernel)
    assert jit.one_off(kernel, jit.ONE_OFF_WORK + 1) is kernel


def test_interpreted_kernels_are_made_once_with_their_callees_interpreted():
    function = jit.interpreted(rank._frontal_rows)
    assert jit.interpreted(rank._frontal_rows) is function
    assert function.__globals__["_compress_front"] is jit.interpreted(rank._compress_front)
    assert rank._frontal_rows.py_func.__globals__["_compress_front"] is rank._compress_front


@pytest.mark.parametrize("work", [-1, 2.5, "10", None, True, np.nan])
def test_one_off_refuses_a_work_that_is_not_a_count(work):
    with pytest.raises(WorkbenchError, match="work: expected a non-negative integer"):
        jit.one_off(rank._frontal_rows, work)


@pytest.mark.parametrize("bad", [len, lambda x: x, None, "rows._blocks_kernel"])
def test_interpreted_refuses_what_is_not_a_kernel(bad):
    with pytest.raises(WorkbenchError, match="kernel: expected a numba-compiled function"):
        jit.interpreted(bad)


def test_a_fresh_process_builds_every_model_without_starting_numba(tmp_path):
    """The Exudyn model of each library mechanism (rows chosen at assembly) is built in a
    fresh process without numba's start-up; a compiled call then starts it, and the state
    read says so (the detection works on this numba version)."""
    script = textwrap.dedent("""
        import mechanisms
        from workbench.bridge import build_model
        from workbench.jit import numba_started
        for name in mechanisms.names():
            build_model(mechanisms.build(name))
            assert not numba_started(), name
        from workbench.kinematics.rows import row_residuals, row_table
        mech = mechanisms.build("evolution_door")
        import numpy as np
        nb = len(mech.bodies)
        row_residuals(row_table(mech), np.array([[b.center_of_mass for b in mech.bodies]]),
                      np.broadcast_to(np.eye(3), (1, nb, 3, 3)))
        assert numba_started()
        print("ok")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "ok", out.stdout  # after any note of Exudyn
