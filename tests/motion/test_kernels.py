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
from workbench.motion._kernels import (
    GENERIC,
    HELICAL,
    UNIVERSAL,
    axis_differences_kernel,
    body_points_kernel,
    energies_kernel,
    joint_residuals_kernel,
    orthonormality_kernel,
    pair_twists_kernel,
    se3_difference_kernel,
    twist_errors_kernel,
)
from workbench.screw.lie import se3_log, so3_log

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


def reference_joint_residuals(pos, rot, sides, arms, frames, locked, codes, pitch):
    """The numpy form: joint points of both sides, offsets in the parent's joint frame."""
    m = pos.shape[0]
    offs, rots = [], []
    for j in range(sides.shape[0]):
        def pose(s, j=j):
            b = sides[j, s]
            if b < 0:
                return np.broadcast_to(np.eye(3), (m, 3, 3)), np.zeros((m, 3))
            return rot[:, b], pos[:, b]

        (rp, xp), (rc, xc) = pose(0), pose(1)
        pp = xp + rp @ arms[j, 0]
        pc = xc + rc @ arms[j, 1]
        fp, fc = rp @ frames[j], rc @ frames[j]
        d = np.einsum("mji,mj->mi", fp, pc - pp)
        rel = np.swapaxes(fp, -1, -2) @ fc
        lk = locked[j].copy()
        if codes[j] == HELICAL:
            turn = np.unwrap(np.arctan2(rel[:, 1, 0] - rel[:, 0, 1], rel[:, 0, 0] + rel[:, 1, 1]))
            d[:, 2] -= pitch[j] * turn
            lk[2] = True
        offs.append(np.abs(d[:, lk[:3]]).max(axis=1, initial=0.0))
        if codes[j] == UNIVERSAL:
            rots.append(np.abs(np.einsum("mi,mi->m", fp[:, :, 0], fc[:, :, 1])))
        elif not lk[5] and (lk[3] or lk[4]):  # free turn: the tilt of the z axes
            rots.append(np.linalg.norm(np.cross(fp[:, :, 2], fc[:, :, 2]), axis=-1))
        else:
            rots.append(np.abs(so3_log(rel)[:, lk[3:]]).max(axis=1, initial=0.0))
    return np.stack(offs, axis=1), np.stack(rots, axis=1)


@given(seeds)
def test_joint_residuals_match_the_numpy_form(seed):
    rng, rot, pos, _, _ = random_motion(seed, m=9, nb=3)
    nj = 5
    sides = np.column_stack([rng.integers(-1, 3, size=nj), rng.integers(0, 3, size=nj)])
    sides[:, 1] = np.where(sides[:, 1] == sides[:, 0], (sides[:, 1] + 1) % 3, sides[:, 1])
    arms = rng.normal(size=(nj, 2, 3))
    frames = Rotation.random(nj, random_state=seed + 1).as_matrix()
    locked = rng.random((nj, 6)) < 0.6
    codes = np.array([GENERIC, HELICAL, UNIVERSAL, GENERIC, HELICAL], dtype=np.int64)
    pitch = rng.normal(size=nj)
    got = joint_residuals_kernel(pos, rot, sides, arms, frames, locked, codes, pitch)
    ref = reference_joint_residuals(pos, rot, sides, arms, frames, locked, codes, pitch)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_allclose(g, r, rtol=1e-10, atol=1e-12)


def test_helical_residual_follows_more_than_one_turn():
    """A helix of pitch p, turned 3 full turns in small steps: exact, zero residual."""
    p = 0.05
    ang = np.linspace(0.0, 6 * np.pi, 200)
    rot = Rotation.from_rotvec(ang[:, None] * [0.0, 0.0, 1.0]).as_matrix()[:, None]
    pos = (p * ang)[:, None, None] * np.array([0.0, 0.0, 1.0])
    out = joint_residuals_kernel(
        pos, rot, np.array([[-1, 0]]), np.zeros((1, 2, 3)), np.eye(3)[None],
        np.array([[1, 1, 0, 1, 1, 0]], dtype=bool), np.array([HELICAL]), np.array([p]))
    assert np.max(out[0]) < 1e-12 and np.max(out[1]) < 1e-12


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


@pytest.mark.parametrize("gap", [1e-3, 1e-6, 0.0])
def test_revolute_residual_is_exact_near_a_half_turn(gap):
    """A revolute joint turned to π − gap, its stored rotation off orthonormal by 1e-6 (as
    integrators store them): the residual is the tilt (≤ 1e-6), not 1e-6 / sin(turn)."""
    turn = np.pi - gap
    rot = Rotation.from_rotvec([0.0, 0.0, turn]).as_matrix() + 1e-6 * np.array(
        [[0.3, -0.2, 0.0], [0.1, 0.4, 0.0], [0.0, 0.0, -0.5]])
    off, res = joint_residuals_kernel(
        np.zeros((1, 1, 3)), rot[None, None], np.array([[-1, 0]]), np.zeros((1, 2, 3)),
        np.eye(3)[None], np.array([[1, 1, 1, 1, 1, 0]], dtype=bool), np.array([GENERIC]),
        np.zeros(1))
    assert res[0, 0] < 1e-9 and off[0, 0] == 0.0
    tilted = Rotation.from_rotvec([2e-7, 0.0, 0.0]).as_matrix() @ rot
    _, res = joint_residuals_kernel(
        np.zeros((1, 1, 3)), tilted[None, None], np.array([[-1, 0]]), np.zeros((1, 2, 3)),
        np.eye(3)[None], np.array([[1, 1, 1, 1, 1, 0]], dtype=bool), np.array([GENERIC]),
        np.zeros(1))
    assert res[0, 0] == pytest.approx(2e-7, rel=1e-2)


@given(seeds)
def test_orthonormality(seed):
    rng, rot, _, _, _ = random_motion(seed)
    rot = rot + 1e-5 * rng.normal(size=rot.shape)
    ref = np.abs(np.einsum("mbji,mbjk->mbik", rot, rot) - np.eye(3)).max()
    assert orthonormality_kernel(rot) == pytest.approx(ref, rel=1e-12)
