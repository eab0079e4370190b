"""The compiled trajectory kernels against independent numpy forms and closed forms.

Every reference here is written out in plain numpy (or comes from scipy's rotations), not
taken from the kernels: the batched SO(3)/SE(3) logarithms of :mod:`workbench.screw.lie`, the
screw comparisons of :mod:`workbench.screw`, and the textbook formulas for point velocities,
joint offsets and energies.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from workbench import screw
from workbench.motion.step_kernels import (
    axis_differences_kernel,
    body_points_kernel,
    energies_kernel,
    orthonormality_kernel,
    pair_twists_kernel,
    se3_difference_kernel,
    twist_errors_kernel,
)
from workbench.screw.lie import se3_log

seeds = st.integers(min_value=0, max_value=2**31 - 1)


def random_motion(seed: int, m: int = 7, nb: int = 3):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(m * nb, random_state=seed).as_matrix().reshape(m, nb, 3, 3)
    pos = rng.normal(size=(m, nb, 3))
    w = rng.normal(size=(m, nb, 3)) * 10.0 ** rng.uniform(-3, 2, size=(m, nb, 1))
    v = rng.normal(size=(m, nb, 3))
    return rng, rot, pos, w, v


@given(seeds)
def test_points_and_velocities_are_rigid_body_kinematics(seed):
    rng, rot, pos, w, v = random_motion(seed)
    arms = rng.normal(size=(3, 3, 3))
    pts, vel, speed = body_points_kernel(pos, rot, arms, w, v)
    ref_pts = pos[:, :, None] + np.einsum("mbij,bkj->mbki", rot, arms)
    ref_vel = v[:, :, None] + np.cross(w[:, :, None], ref_pts - pos[:, :, None])
    np.testing.assert_allclose(pts, ref_pts, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(vel, ref_vel, rtol=1e-12, atol=1e-12 * np.abs(ref_vel).max())
    np.testing.assert_allclose(speed, np.linalg.norm(ref_vel, axis=-1).max(axis=-1), rtol=1e-12)


@given(seeds, st.sampled_from([1e-9, 1e-4, 0.3, 2.0, 3.0, np.pi / 2 - 1e-7]))
def test_se3_difference_is_the_batched_log(seed, angle):
    """Against lie.se3_log of H_lo⁻¹ H_hi, rotated to the frame of step k."""
    rng, rot, pos, _, _ = random_motion(seed, m=5, nb=2)
    # steps related by a rotation of a given angle, so small and large logs are both hit
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    for k in range(1, 5):
        rot[k] = Rotation.from_rotvec(angle * axis).as_matrix() @ rot[k - 1]
    t = np.cumsum(rng.uniform(0.1, 1.0, size=5))
    lo = np.array([0, 0, 1, 2, 3], dtype=np.int64)
    hi = np.array([1, 2, 3, 4, 4], dtype=np.int64)
    omega, vel = se3_difference_kernel(rot, pos, t, lo, hi)
    rel_r = np.swapaxes(rot[lo], -1, -2) @ rot[hi]
    rel_t = np.einsum("mbji,mbj->mbi", rot[lo], pos[hi] - pos[lo])
    phi, rho = se3_log(rel_r, rel_t)
    dt = (t[hi] - t[lo])[:, None, None]
    np.testing.assert_allclose(omega, np.einsum("mbij,mbj->mbi", rot, phi) / dt,
                               rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(vel, np.einsum("mbij,mbj->mbi", rot, rho) / dt,
                               rtol=1e-10, atol=1e-12)


def test_se3_difference_of_a_screw_motion_is_its_twist():
    """Exact for a constant twist: H(t) = exp(t ξ), any step (closed form, no expansion)."""
    w = np.array([0.3, -1.1, 0.7])
    axis_pt = np.array([0.4, 0.2, -1.0])
    pitch = 0.25
    t = np.linspace(0.0, 2.0, 9)
    n = w / np.linalg.norm(w)
    rots = Rotation.from_rotvec(t[:, None] * w).as_matrix()
    # body point starting at the origin: x(t) = a + R(t)(0 − a) + h |w| t n
    pos = axis_pt - np.einsum("mij,j->mi", rots, axis_pt) + pitch * np.linalg.norm(w) * t[:,
                                                                                          None] * n
    lo = np.minimum(np.arange(9), 7).astype(np.int64)  # forward, the last one backward
    hi = lo + 1
    omega, vel = se3_difference_kernel(rots[:, None], pos[:, None], t, lo, hi)
    # R(t_k) × body twist = spatial twist seen at the moving point... compare in the body:
    # body twist ω_b = Rᵀ ω, v_b = Rᵀ (ω × (x − a) + h ω) is constant
    for k in range(9):
        r = rots[k]
        wb = r.T @ w
        vb = r.T @ (np.cross(w, pos[k] - axis_pt) + pitch * w)
        np.testing.assert_allclose(r.T @ omega[k, 0], wb, atol=1e-12)
        np.testing.assert_allclose(r.T @ vel[k, 0], vb, atol=1e-12)


@given(seeds)
def test_axis_differences_match_the_screw_comparisons(seed):
    rng = np.random.default_rng(seed)
    m, nb = 6, 3
    a = screw.axis_from_twist(rng.normal(size=(m, nb, 3)), rng.normal(size=(m, nb, 3)))
    b = screw.axis_from_twist(rng.normal(size=(m, nb, 3)), rng.normal(size=(m, nb, 3)))
    both = rng.random((m, nb)) < 0.7
    rot = both & (rng.random((m, nb)) < 0.7)
    angle, dist, dpitch = axis_differences_kernel(
        a.direction, a.point, a.pitch, b.direction, b.point, b.pitch, both, rot)
    for j in range(nb):
        ab, bb = a[both[:, j], j], b[both[:, j], j]
        ar, br = a[rot[:, j], j], b[rot[:, j], j]
        assert angle[j] == pytest.approx(np.max(screw.axis_angle(ab, bb), initial=0.0), abs=1e-14)
        assert dist[j] == pytest.approx(np.max(screw.axis_distance(ar, br), initial=0.0),
                                        rel=1e-12, abs=1e-14)
        assert dpitch[j] == pytest.approx(np.max(np.abs(ar.pitch - br.pitch), initial=0.0),
                                          rel=1e-12, abs=1e-14)


def test_axis_differences_of_nothing_compared_are_zero():
    z = np.zeros((3, 2, 3))
    z[..., 0] = 1.0
    none = np.zeros((3, 2), dtype=bool)
    out = axis_differences_kernel(z, z, np.zeros((3, 2)), -z, z + 1, np.ones((3, 2)), none, none)
    for arr in out:
        np.testing.assert_array_equal(arr, 0.0)


@given(seeds)
def test_twist_errors(seed):
    rng, _, _, w, v = random_motion(seed)
    w2, v2 = w + rng.normal(size=w.shape), v + rng.normal(size=v.shape)
    err, scale = twist_errors_kernel(w, v, w2, v2, 1.7)
    np.testing.assert_allclose(err, np.linalg.norm(w2 - w, axis=-1) * 1.7
                               + np.linalg.norm(v2 - v, axis=-1), rtol=1e-13)
    np.testing.assert_allclose(scale, np.linalg.norm(w, axis=-1) * 1.7
                               + np.linalg.norm(v, axis=-1), rtol=1e-13)


@given(seeds)
def test_energies(seed):
    rng, rot, pos, w, v = random_motion(seed)
    mass = rng.uniform(0.1, 3.0, size=3)
    half = rng.normal(size=(3, 3, 3))
    inertia = half @ np.swapaxes(half, -1, -2)
    g = rng.normal(size=3)
    ke, pe = energies_kernel(pos, rot, v, w, mass, inertia, g)
    wb = np.einsum("mbji,mbj->mbi", rot, w)
    ref_ke = 0.5 * (np.einsum("b,mbi,mbi->m", mass, v, v)
                    + np.einsum("mbi,bij,mbj->m", wb, inertia, wb))
    np.testing.assert_allclose(ke, ref_ke, rtol=1e-12)
    np.testing.assert_allclose(pe, -np.einsum("b,mbi,i->m", mass, pos, g), rtol=1e-10,
                               atol=1e-12)


@given(seeds)
def test_pair_twists_at_the_midpoint(seed):
    rng, _, pos, w, v = random_motion(seed, m=5, nb=4)
    ii = np.array([0, 1, 3], dtype=np.int64)
    jj = np.array([1, 2, 0], dtype=np.int64)
    centre, w_i, v_i, w_j, v_j = pair_twists_kernel(w, v, pos, ii, jj)
    ref_c = 0.5 * (pos[:, ii] + pos[:, jj])
    np.testing.assert_allclose(centre, ref_c, rtol=1e-14, atol=1e-14)
    for idx, wo, vo in ((ii, w_i, v_i), (jj, w_j, v_j)):
        np.testing.assert_array_equal(wo, w[:, idx])
        ref_v = v[:, idx] + np.cross(w[:, idx], ref_c - pos[:, idx])
        np.testing.assert_allclose(vo, ref_v, rtol=1e-12, atol=1e-12 * np.abs(ref_v).max())


@given(seeds)
def test_orthonormality(seed):
    rng, rot, _, _, _ = random_motion(seed)
    rot = rot + 1e-5 * rng.normal(size=rot.shape)
    ref = np.abs(np.einsum("mbji,mbjk->mbik", rot, rot) - np.eye(3)).max()
    assert orthonormality_kernel(rot) == pytest.approx(ref, rel=1e-12)
