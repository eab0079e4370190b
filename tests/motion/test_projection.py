"""Projection of integrated twists onto the mode space along a run: both paths.

Small systems use a per-step pivoted Cholesky of ``J Jᵀ`` over all rows; large ones (more
than ``DENSE_PROJECTION_ROWS`` rows) a per-step sparse Cholesky of the independent rows.
References: the SVD null space of the dense Jacobian per step (numpy), the closed-form
screw axes of the integrated motion, and the two paths against each other.
"""

from __future__ import annotations

import numpy as np
import pytest

import mechanisms
from workbench.errors import WorkbenchError
from workbench.motion import projection, trajectory
from workbench.motion.projection import DENSE_PROJECTION_ROWS, mode_projection
from workbench.motion.trajectory import Trajectory
from workbench.motion.twist_constraints import constraint_rows, jacobian_blocks, mode_row_indices
from workbench.motion.validation import validate
from workbench.simulate import simulate


def svd_projection(blocks, x):
    """x − J⁺ J x per step from the SVD of the dense Jacobian (the rank-revealing way)."""
    jac = blocks.dense()
    out = np.empty_like(x)
    for k in range(x.shape[0]):
        _, s, vt = np.linalg.svd(jac[k])
        rank = int(np.sum(s > 1e-10 * s[0]))
        rows = vt[:rank]
        flat = x[k].reshape(-1)
        out[k] = (flat - rows.T @ (rows @ flat)).reshape(x.shape[1:])
    return out


@pytest.fixture(scope="module")
def lattice_run():
    mech = mechanisms.build("rotating_squares", rows=3, cols=4)
    return simulate(mech, t_end=0.5, step=1e-3, stroke=(0.0, 0.3))


@pytest.mark.slow  # the 3 x 4 lattice run
def test_large_systems_take_the_sparse_path_and_match_the_svd(lattice_run):
    traj = lattice_run
    rows = constraint_rows(traj.mechanism)
    assert len(rows) > DENSE_PROJECTION_ROWS  # the sparse path is the one under test
    every = jacobian_blocks(traj.mechanism, traj.positions[::25], traj.rotations[::25])
    x = np.concatenate([traj.angular_velocities, traj.velocities], axis=-1)[::25]
    rng = np.random.default_rng(7)
    x = x + rng.normal(size=x.shape)  # far off the mode space: the projection must work
    res = mode_projection(every.select(mode_row_indices(traj.mechanism)), x)
    ref = svd_projection(every, x)
    np.testing.assert_allclose(res.twists_com, ref, atol=1e-10 * np.abs(x).max())
    assert np.all(res.conditioning > 1e-8)


@pytest.mark.slow  # the 3 x 4 lattice run
def test_lattice_report_on_the_sparse_path(lattice_run):
    """Modes and closed form agree to the integration's velocity drift; a body fixed to the
    ground is at rest in every comparison (defined zeros, not round-off ratios)."""
    report = validate(lattice_run)
    worst = report.worst("modes")
    # the projection moves the integrated twists by the velocity-level drift only
    assert worst["twist"] <= 1e-6 and worst["angle"] <= 1e-5 and worst["distance"] <= 1e-5, (
        worst
    )
    assert report.velocity_residual < 1e-6
    fixed = report.bodies["s0_0"]
    for against in ("numerical", "modes"):
        assert fixed[against]["twist"] < 1e-12
        assert fixed[against]["compared"] == 0
    assert all(rec["modes"]["singular"] == 0 for rec in report.bodies.values())


def test_dense_and_sparse_paths_agree(monkeypatch):
    mech = mechanisms.build("evolution_door", opening=0.08)
    traj = simulate(mech, t_end=0.3, step=1e-3, stroke=(0.0, 0.2))
    dense = validate(traj)
    w_d, v_d = traj.projected_twists()
    monkeypatch.setattr(trajectory, "DENSE_PROJECTION_ROWS", 0)
    monkeypatch.setattr(projection, "DENSE_PROJECTION_ROWS", 0)
    fresh = Trajectory(mech, time=traj.time, positions=traj.positions,
                       rotations=traj.rotations, velocities=traj.velocities,
                       angular_velocities=traj.angular_velocities, metadata=traj.metadata)
    w_s, v_s = fresh.projected_twists()
    scale = np.abs(traj.velocities).max()
    np.testing.assert_allclose(w_s, w_d, atol=1e-11 * np.abs(traj.angular_velocities).max())
    np.testing.assert_allclose(v_s, v_d, atol=1e-11 * scale)
    sparse = validate(fresh)
    assert sparse.velocity_residual == pytest.approx(dense.velocity_residual, rel=1e-6,
                                                     abs=1e-14)
    for name in traj.body_names:
        assert sparse.bodies[name]["modes"]["compared"] == dense.bodies[name]["modes"][
            "compared"]


def test_mode_projection_bad_input():
    mech = mechanisms.build("four_bar")
    nb = len(mech.bodies)
    blocks = jacobian_blocks(mech, np.zeros((2, nb, 3)), np.broadcast_to(np.eye(3),
                                                                           (2, nb, 3, 3)))
    with pytest.raises(WorkbenchError, match="x: expected shape"):
        mode_projection(blocks, np.zeros((3, nb, 6)))
    with pytest.raises(WorkbenchError, match="x: expected shape"):
        mode_projection(blocks, np.zeros((2, nb, 3)))
    big = mechanisms.build("rotating_squares", rows=3, cols=4)
    nb = len(big.bodies)
    pos = np.array([b.center_of_mass for b in big.bodies])[None]
    blocks = jacobian_blocks(big, pos, np.eye(3)[None, None].repeat(nb, axis=1))
    with pytest.raises(WorkbenchError, match="rank"):
        mode_projection(blocks, np.zeros((1, nb, 6)), rank=3)


@pytest.mark.parametrize("rank", [None, 18])
def test_more_rows_asked_than_independent_stay_finite_and_are_flagged(rank):
    # the planar four-bar has 20 rows of rank 17: asking for 18 (or all 20) independent
    # rows is what a configuration singularity looks like to the dense path; the result
    # stays finite, in the null space, and the step is flagged (conditioning ~1e-15)
    mech = mechanisms.build("four_bar")
    nb = len(mech.bodies)
    pos = np.array([b.center_of_mass for b in mech.bodies])[None]
    blocks = jacobian_blocks(mech, pos, np.eye(3)[None, None].repeat(nb, axis=1))
    x = np.random.default_rng(3).normal(size=(1, nb, 6))
    res = mode_projection(blocks, x, rank=rank)
    assert np.all(np.isfinite(res.twists_com))
    assert res.conditioning[0] < Trajectory.SINGULAR_RATIO
    np.testing.assert_allclose(res.twists_com, svd_projection(blocks, x), atol=1e-8)
