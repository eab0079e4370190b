"""The block (supernodal, several steps at once) sparse projection against the scalar one.

:func:`workbench.motion._sparse_projection.project_sparse` factorises ``J Jᵀ`` by dense
blocks of rows with the same bodies, :data:`LANES` steps together. The former kernel, entry
by entry and one step at a time, is kept as :func:`_project_sparse_scalar`: the same
elimination order, so the same pivots, and the same projection to rounding. Also here: the
twist Jacobian's per-joint reuse of the moved frame (rows in any order give the same rows)
and the kinematic analysis' redundant rows on the sparse matrix against the dense rule.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mechanisms
from workbench.kinematics import analyze, independent_rows
from workbench.motion._sparse_projection import (
    LANES,
    _project_sparse_scalar,
    analyse,
    conditioning_sparse,
    project_sparse,
)
from workbench.motion.twist_constraints import (
    JacobianBlocks,
    constraint_rows,
    jacobian_blocks,
    mode_row_indices,
)


def moved(mech, m: int, spread: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre-of-mass positions and rotations of m configurations near the assembly."""
    nb = len(mech.bodies)
    rng = np.random.default_rng(seed)
    rot = Rotation.from_rotvec(spread * rng.normal(size=(m * nb, 3))).as_matrix()
    com = np.array([b.center_of_mass for b in mech.bodies])
    pos = com[None] + 0.1 * spread * rng.normal(size=(m, nb, 3))
    return pos, rot.reshape(m, nb, 3, 3)


def assert_same(pattern, coeffs: np.ndarray, x: np.ndarray, tol: float = 1e-12) -> None:
    """Block kernel = scalar kernel: projection and |J x| to ``tol`` of |x|, ratio to tol."""
    out, ratio, jx_max = project_sparse(pattern, coeffs, x)
    ref, ref_ratio, ref_jx = _project_sparse_scalar(pattern, coeffs, x)
    scale = max(1.0, float(np.abs(x).max(initial=0.0)))
    assert np.abs(out - ref).max(initial=0.0) <= tol * scale
    assert np.abs(jx_max - ref_jx).max(initial=0.0) <= tol * scale
    # the ratio of a small pivot to the largest: rounding of the largest (absolute)
    np.testing.assert_allclose(ratio, ref_ratio, rtol=0, atol=tol)
    np.testing.assert_allclose(conditioning_sparse(pattern, coeffs), ratio, rtol=0, atol=0)


@pytest.mark.parametrize(
    "name, params",
    [("chain", {"links": 50}), ("rotating_squares", {"rows": 3, "cols": 3}),
     ("rotating_squares", {"rows": 6, "cols": 5}), ("bennett", {}), ("evolution_door", {})],
)
def test_block_kernel_equals_the_scalar_kernel_on_mechanisms(name: str, params: dict) -> None:
    mech = mechanisms.build(name, **params)
    keep = mode_row_indices(mech)
    pos, rot = moved(mech, m=2 * LANES + 3, spread=0.05, seed=1)  # a partial last chunk
    blocks = jacobian_blocks(mech, pos, rot).select(keep)
    rng = np.random.default_rng(2)
    # a twist close to the mode space (as a recorded one) and a random one
    x = rng.normal(size=(pos.shape[0], len(mech.bodies), 6))
    near = project_sparse(analyse(blocks.bodies), blocks.coeffs, x)[0] + 1e-6 * x
    pattern = analyse(blocks.bodies)
    assert_same(pattern, blocks.coeffs, near)
    assert_same(pattern, blocks.coeffs, x, tol=1e-10)


@pytest.mark.parametrize("m", [1, 2, LANES - 1, LANES, LANES + 1])
def test_any_number_of_steps_gives_the_steps_one_by_one(m: int) -> None:
    mech = mechanisms.build("rotating_squares", rows=4, cols=4)
    keep = mode_row_indices(mech)
    pos, rot = moved(mech, m=m, spread=0.1, seed=3)
    blocks = jacobian_blocks(mech, pos, rot).select(keep)
    x = np.random.default_rng(4).normal(size=(m, len(mech.bodies) + 2, 6))  # extra bodies
    pattern = analyse(blocks.bodies)
    out, ratio, jx_max = project_sparse(pattern, blocks.coeffs, x)
    np.testing.assert_array_equal(out[:, -2:], x[:, -2:])
    for k in range(m):
        one, r1, j1 = project_sparse(pattern, blocks.coeffs[k:k + 1], x[k:k + 1])
        np.testing.assert_allclose(one[0], out[k], rtol=0, atol=1e-13)
        np.testing.assert_allclose(r1[0], ratio[k], rtol=0, atol=1e-15)
        np.testing.assert_allclose(j1[0], jx_max[k], rtol=0, atol=1e-13)
    assert_same(pattern, blocks.coeffs, x, tol=1e-10)


@pytest.mark.parametrize("seed", range(12))
def test_random_patterns_and_orderings(seed: int) -> None:
    """Shuffled rows, rows on one body on both sides, ground rows, repeated body pairs."""
    rng = np.random.default_rng(seed)
    nb = int(rng.integers(3, 12))
    pairs = rng.integers(-1, nb, size=(int(rng.integers(2, 3 * nb)), 2))
    pairs[pairs[:, 0] < 0, 0] = rng.integers(0, nb, size=int(np.sum(pairs[:, 0] < 0)))
    same = rng.random(pairs.shape[0]) < 0.1
    pairs[same, 1] = pairs[same, 0]
    bodies = np.repeat(pairs, rng.integers(1, 5, size=pairs.shape[0]), axis=0)
    if seed % 2:
        bodies = bodies[rng.permutation(bodies.shape[0])]
    m = int(rng.integers(1, 2 * LANES + 2))
    coeffs = rng.normal(size=(m, bodies.shape[0], 2, 6))
    coeffs[:, bodies[:, 1] < 0, 1] = 0.0
    x = rng.normal(size=(m, nb, 6))
    for ordering in ("mmd", "rcm", "natural", rng.permutation(bodies.shape[0])):
        pattern = analyse(bodies, ordering=ordering)
        blk = pattern.blocks
        assert int(blk.size.sum()) == bodies.shape[0]
        assert np.all(np.diff(blk.start) == blk.size[:-1])
        # a block's rows touch the same bodies
        for s in range(blk.n_blocks):
            rows = pattern.perm[blk.start[s]:blk.start[s] + blk.size[s]]
            keys = {tuple(sorted({int(b) for b in bodies[r] if b >= 0})) for r in rows}
            assert len(keys) == 1
        out, ratio, _ = project_sparse(pattern, coeffs, x)
        ref, ref_ratio, _ = _project_sparse_scalar(pattern, coeffs, x)
        # random rows can be ill-conditioned: rounding times cond(J Jᵀ) ~ 1 / ratio
        worst = float(ref_ratio.min(initial=1.0))
        tol = 1e-13 / max(worst, 1e-15)
        assert np.abs(out - ref).max(initial=0.0) <= max(tol, 1e-12) * np.abs(x).max()
        np.testing.assert_allclose(ratio, ref_ratio, rtol=0, atol=1e-12)


def test_a_recorded_chain_run_projects_as_before() -> None:
    """A simulated 12-link chain: mode twists of the trajectory = the scalar kernel's."""
    from workbench.motion.projection import DENSE_PROJECTION_ROWS
    from workbench.simulate import simulate

    mech = mechanisms.build("chain", links=15)
    traj = simulate(mech, t_end=0.05, step=1e-3, stroke=(0.0, 0.2))
    blocks = jacobian_blocks(mech, traj.positions, traj.rotations)
    rows = blocks.select(mode_row_indices(mech))
    assert rows.coeffs.shape[1] > DENSE_PROJECTION_ROWS  # the sparse path
    x = np.concatenate([traj.angular_velocities, traj.velocities], axis=-1)
    ref, ref_ratio, _ = _project_sparse_scalar(analyse(rows.bodies), rows.coeffs, x)
    w, v = traj.projected_twists()
    scale = float(np.abs(x).max())
    assert np.abs(w - ref[..., :3]).max() <= 1e-12 * scale
    assert np.abs(v - ref[..., 3:]).max() <= 1e-12 * scale
    np.testing.assert_allclose(traj._cache["conditioning"], ref_ratio, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name, params", [("rotating_squares", {"rows": 3, "cols": 4}),
                                          ("bennett", {}), ("evolution_door", {}),
                                          ("chain", {"links": 6})])
def test_jacobian_rows_in_any_order_are_the_same_rows(name: str, params: dict) -> None:
    """The moved joint frame is reused along a joint's rows: shuffled rows, same values."""
    mech = mechanisms.build(name, **params)
    rows = constraint_rows(mech)
    pos, rot = moved(mech, m=4, spread=0.5, seed=5)
    every = jacobian_blocks(mech, pos, rot)
    perm = np.random.default_rng(6).permutation(len(rows))
    shuffled = jacobian_blocks(mech, pos, rot, [rows[i] for i in perm])
    assert isinstance(shuffled, JacobianBlocks)
    np.testing.assert_array_equal(shuffled.coeffs, every.coeffs[:, perm])
    np.testing.assert_array_equal(shuffled.bodies, every.bodies[perm])


@pytest.mark.parametrize(
    "name, params",
    [("four_bar", {}), ("bennett", {}), ("evolution_door", {}), ("chain", {"links": 20}),
     ("rotating_squares", {"rows": 3, "cols": 3}),
     ("rotating_squares", {"rows": 8, "cols": 7})],
)
def test_redundant_rows_on_the_sparse_matrix_are_the_dense_rule_rows(name, params) -> None:
    """analyze's redundant rows (sparse frontal QR) = the dense Gram–Schmidt's."""
    ana = analyze(mechanisms.build(name, **params))
    dense = independent_rows(ana._scaled.toarray(), rtol=min(10 * ana.tol, 0.5))
    want = np.setdiff1d(np.arange(ana.layout.n_rows), dense)
    np.testing.assert_array_equal(ana.redundant_rows, want)
    assert ana.redundant_rows.size == ana.redundant


@pytest.mark.slow
def test_analyze_scales_to_the_large_library_mechanisms() -> None:
    """An 800-link chain and a 30 x 30 lattice: analyze and its redundant rows run."""
    chain = analyze(mechanisms.build("chain", links=800))
    assert chain.redundant_rows.size == 0 and chain.mobility == 800
    lattice = analyze(mechanisms.build("rotating_squares", rows=30, cols=30))
    rows = lattice.redundant_rows
    assert rows.size == lattice.redundant > 0 and lattice.mobility == 1
    keep = np.setdiff1d(np.arange(lattice.layout.n_rows), rows)
    # the kept rows are independent: the frontal rule keeps them all
    np.testing.assert_array_equal(
        independent_rows(lattice._scaled[keep], rtol=min(10 * lattice.tol, 0.5)),
        np.arange(keep.size))
