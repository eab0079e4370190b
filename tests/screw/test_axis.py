"""Body screw axes: `axis_from_twist`, `ScrewAxis`, eq. 3 (`axis_from_point_velocities`),
batch behaviour and input validation of `workbench.screw`.

Reference values are closed forms written here (plain numpy) or derived by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import ScrewInputError
from workbench.screw import (
    ScrewAxis,
    angular_velocity_from_point_velocities,
    axis_from_point_velocities,
    axis_from_twist,
    helper_matrices,
    relative_axis,
    relative_axis_from_twists,
)


# --------------------------------------------------------------------------- helpers
def _unit(rng, n):
    x = rng.normal(size=(n, 3))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _vec(rng, n):
    return _unit(rng, n) * 10.0 ** rng.uniform(-2.0, 2.0, size=(n, 1))


def _ref_axis(w, v, p):
    w, v, p = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (w, v, p)))
    s = np.sum(w * w, axis=-1)
    v_o = v - np.cross(w, p)
    return (
        w / np.sqrt(s)[..., None],
        np.cross(w, v_o) / s[..., None],
        np.sum(w * v, axis=-1) / s,
        np.sqrt(s),
    )


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _assert_axis(ax, n, x, h, mag, *, rtol=1e-10, scale=None):
    if scale is None:
        scale = np.maximum(np.linalg.norm(x, axis=-1), np.abs(h))
    assert np.all(_angle(ax.direction, n) <= rtol)
    assert np.all(np.linalg.norm(ax.point - x, axis=-1) <= rtol * scale)
    assert np.all(np.abs(ax.pitch - h) <= rtol * scale)
    assert np.all(np.abs(ax.magnitude - mag) <= rtol * mag)


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _same(a: ScrewAxis, b: ScrewAxis):
    np.testing.assert_array_equal(a.direction, b.direction)
    np.testing.assert_array_equal(a.point, b.point)
    np.testing.assert_array_equal(a.pitch, b.pitch)
    np.testing.assert_array_equal(a.magnitude, b.magnitude)


# --------------------------------------------------------------------------- properties
@settings(max_examples=5)
@given(seed=st.integers(0, 2**32 - 1))
def test_axis_from_twist_matches_closed_form(seed):
    rng = np.random.default_rng(seed)
    w, v, p = _vec(rng, 2000), _vec(rng, 2000), _vec(rng, 2000)
    ax = axis_from_twist(w, v, p)
    _assert_axis(
        ax,
        *_ref_axis(w, v, p),
        scale=np.maximum(np.linalg.norm(_ref_axis(w, v, p)[1], axis=1), np.linalg.norm(p, axis=1)),
    )
    # the stored point is on the axis and closest to the origin
    assert np.all(
        np.abs(np.sum(ax.point * ax.direction, axis=1))
        <= 1e-12 * (1 + np.linalg.norm(ax.point, axis=1))
    )
    assert np.all(ax.is_rotation)


@settings(max_examples=4)
@given(seed=st.integers(0, 2**32 - 1), log_s=st.floats(-3, 3), negative=st.booleans())
def test_axis_invariant_under_scaling(seed, log_s, negative):
    rng = np.random.default_rng(seed)
    w, v, p = _vec(rng, 1000), _vec(rng, 1000), _vec(rng, 1000)
    s = (-1.0 if negative else 1.0) * 10.0**log_s
    a, b = axis_from_twist(w, v, p), axis_from_twist(s * w, s * v, p)
    scale = np.maximum(np.linalg.norm(a.point, axis=1), np.abs(a.pitch))
    _assert_axis(
        b, np.sign(s) * a.direction, a.point, a.pitch, abs(s) * a.magnitude, rtol=1e-12, scale=scale
    )


@settings(max_examples=4)
@given(seed=st.integers(0, 2**32 - 1))
def test_axis_invariant_under_rigid_change_of_frame(seed):
    rng = np.random.default_rng(seed)
    w, v, p = _vec(rng, 1000), _vec(rng, 1000), _vec(rng, 1000)
    rot, t = _random_rotation(rng), _vec(rng, 1)[0]
    moved = axis_from_twist(w @ rot.T, v @ rot.T, p @ rot.T + t)
    via = axis_from_twist(w, v, p).transform(rot, t)
    n, x, h, mag = _ref_axis(w @ rot.T, v @ rot.T, p @ rot.T + t)
    scale = np.maximum(np.linalg.norm(x, axis=1), np.abs(h)) + np.linalg.norm(t)
    _assert_axis(moved, n, x, h, mag, scale=scale)
    _assert_axis(via, n, x, h, mag, scale=scale)


def test_transform_batch_of_rotations_and_translation_axes():
    rng = np.random.default_rng(2)
    rots = np.stack([_random_rotation(rng) for _ in range(50)])
    t = _vec(rng, 50)
    w, v, p = _vec(rng, 50), _vec(rng, 50), _vec(rng, 50)
    w[::5] = 0.0  # some pure translations
    ax = axis_from_twist(w, v, p).transform(rots, t)
    w2 = np.einsum("nij,nj->ni", rots, w)
    v2 = np.einsum("nij,nj->ni", rots, v)
    p2 = np.einsum("nij,nj->ni", rots, p) + t
    ref = axis_from_twist(w2, v2, p2)
    np.testing.assert_allclose(ax.direction, ref.direction, atol=1e-12)
    np.testing.assert_array_equal(ax.pitch[::5], np.inf)
    # twist of the transformed axis equals the transformed twist at random points
    q = _vec(rng, 50)
    for axis in (ax, ref):
        wq, vq = axis.twist_at(q)
        np.testing.assert_allclose(wq, w2, atol=1e-11 * np.abs(w2).max())
        np.testing.assert_allclose(
            vq, v2 + np.cross(w2, q - p2), rtol=1e-9, atol=1e-9 * np.abs(v2).max()
        )


@settings(max_examples=4)
@given(seed=st.integers(0, 2**32 - 1), translate=st.booleans())
def test_round_trip_twist_axis_twist(seed, translate):
    rng = np.random.default_rng(seed)
    n = 1000
    w, v, p, q = _vec(rng, n), _vec(rng, n), _vec(rng, n), _vec(rng, n)
    if translate:
        w[::3] = 0.0
        v[1::7] = 0.0
        w[1::7] = 0.0  # some rest
    wq, vq = axis_from_twist(w, v, p).twist_at(q)
    v_ref = v + np.cross(w, q - p)
    size = (
        np.linalg.norm(v, axis=1)
        + np.linalg.norm(w, axis=1) * (np.linalg.norm(q, axis=1) + np.linalg.norm(p, axis=1))
    )[:, None]
    assert np.all(np.abs(wq - w) <= 1e-13 * np.linalg.norm(w, axis=1, keepdims=True))
    assert np.all(np.abs(vq - v_ref) <= 1e-11 * size)


# --------------------------------------------------------------------------- special cases
def test_pure_rotation_about_a_known_line():
    # line through C = (1, 0, 0), direction (0, 1, 1)/sqrt2 (C is its closest point to 0),
    # rate 2.5, velocity given at P = (3, -1, 4): v_P = psi x (P - C)
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2.0)
    c, p = np.array([1.0, 0.0, 0.0]), np.array([3.0, -1.0, 4.0])
    w = 2.5 * n
    ax = axis_from_twist(w, np.cross(w, p - c), p)
    np.testing.assert_allclose(ax.direction, n, atol=1e-15)
    np.testing.assert_allclose(ax.point, c, atol=1e-14)
    np.testing.assert_allclose(ax.pitch, 0.0, atol=1e-15)
    np.testing.assert_allclose(ax.magnitude, 2.5, rtol=1e-15)
    assert ax.is_rotation and not ax.is_translation and not ax.is_rest


def test_rotation_about_z_through_1_2_0():
    # psi = 3 z through (1,2,0); v_O = psi x (O - C) = (0,0,3) x (-1,-2,0) = (6,-3,0)
    ax = axis_from_twist((0.0, 0.0, 3.0), (6.0, -3.0, 0.0))
    np.testing.assert_allclose(ax.point, (1.0, 2.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(ax.direction, (0.0, 0.0, 1.0), atol=0)
    assert ax.pitch == 0.0 and ax.magnitude == 3.0


def test_known_screw_5mm_per_turn():
    lead = 0.005  # m per turn
    h = lead / (2 * math.pi)
    assert abs(h - 7.957747e-4) < 1e-9
    c = np.array([0.0, 0.3, -0.2])
    for rate in (4.0, 0.01, 300.0):
        w = np.array([rate, 0.0, 0.0])
        p = np.array([0.7, 1.1, 0.4])
        ax = axis_from_twist(w, np.cross(w, p - c) + h * w, p)
        np.testing.assert_allclose(ax.pitch, h, rtol=1e-12)
        np.testing.assert_allclose(ax.point, c, atol=1e-14)
        np.testing.assert_allclose(ax.direction, (1.0, 0.0, 0.0), atol=0)
        np.testing.assert_allclose(ax.magnitude, rate, rtol=1e-15)
    # left-handed screw: negative pitch
    ax = axis_from_twist((0.0, 0.0, -2.0), (0.0, 0.0, 2.0 * h))
    np.testing.assert_allclose(ax.pitch, -h, rtol=1e-12)


@pytest.mark.parametrize("rate", [10.0, 0.01, 1e4])
def test_non_unit_twist_pitch_is_psi_dot_v_over_psi_squared(rate):
    # psi = rate z, v = 3 z: pitch 3/rate (n.v = 3 would be the translation rate, not pitch)
    ax = axis_from_twist((0.0, 0.0, rate), (1.0, 0.0, 3.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(ax.pitch, 3.0 / rate, rtol=1e-14)
    # v_O = (1,0,0) -> X = psi x v_O/|psi|^2 = (0, 1/rate, 0)
    np.testing.assert_allclose(ax.point, (0.0, 1.0 / rate, 0.0), rtol=1e-14, atol=0)
    np.testing.assert_allclose(ax.magnitude, rate, rtol=1e-15)


def test_pure_translation_representation():
    p = (1.0, 2.0, 3.0)
    ax = axis_from_twist((0.0, 0.0, 0.0), (0.0, 3.0, 4.0), p)
    assert ax.is_translation and not ax.is_rotation and not ax.is_rest
    assert np.isposinf(ax.pitch)
    np.testing.assert_allclose(ax.direction, (0.0, 0.6, 0.8), atol=1e-16)
    assert ax.magnitude == 5.0
    np.testing.assert_array_equal(ax.point, p)
    for f in (ax.direction, ax.point, ax.pitch, ax.magnitude):
        assert not np.any(np.isnan(f))
    w, v = ax.twist_at([(0.0, 0.0, 0.0), (9.0, -9.0, 1.0)])
    np.testing.assert_array_equal(w, 0.0)
    np.testing.assert_allclose(v, [(0.0, 3.0, 4.0)] * 2, atol=1e-15)
    np.testing.assert_array_equal(ax.angular_velocity, 0.0)


def test_rest_representation():
    p = (1.0, -2.0, 3.0)
    ax = axis_from_twist((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), p)
    assert ax.is_rest and not ax.is_rotation and not ax.is_translation
    assert ax.magnitude == 0.0 and ax.pitch == 0.0
    np.testing.assert_array_equal(ax.direction, 0.0)
    np.testing.assert_array_equal(ax.point, p)
    w, v = ax.twist_at((4.0, 5.0, 6.0))
    np.testing.assert_array_equal(w, 0.0)
    np.testing.assert_array_equal(v, 0.0)


def test_atol_treats_small_rotation_as_translation():
    ax = axis_from_twist((0.0, 0.0, 1e-9), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), atol=1e-8)
    assert ax.is_translation
    np.testing.assert_allclose(ax.direction, (1.0, 0.0, 0.0))
    ax = axis_from_twist((0.0, 0.0, 1e-9), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert ax.is_rotation
    np.testing.assert_allclose(ax.point, (0.0, 1e9, 0.0), rtol=1e-12)


def test_reversed_is_the_opposite_motion():
    rng = np.random.default_rng(4)
    w, v, p, q = _vec(rng, 100), _vec(rng, 100), _vec(rng, 100), _vec(rng, 100)
    w[:10] = 0.0
    ax = axis_from_twist(w, v, p)
    w1, v1 = ax.twist_at(q)
    w2, v2 = ax.reversed().twist_at(q)
    np.testing.assert_allclose(w2, -w1, atol=0)
    np.testing.assert_allclose(v2, -v1, atol=0)
    np.testing.assert_allclose(
        ax.reversed().direction, axis_from_twist(-w, -v, p).direction, atol=1e-15
    )


# --------------------------------------------------------------------------- eq. 3
def _rigid_triples(rng, n, w, v0):
    """Random non-collinear triples and their rigid velocities v(X) = v0 + w x X."""
    x = _vec(rng, n)[:, None, :] + _vec(rng, 3 * n).reshape(n, 3, 3)
    return x, v0[:, None, :] + np.cross(w[:, None, :], x)


@settings(max_examples=4)
@given(seed=st.integers(0, 2**32 - 1))
def test_eq3_random_rigid_fields_give_the_twist_axis(seed):
    rng = np.random.default_rng(seed)
    n = 1000
    w, v0 = _vec(rng, n), _vec(rng, n)
    x, u = _rigid_triples(rng, n, w, v0)
    ax = axis_from_point_velocities(x, u)
    nn, xx, h, mag = _ref_axis(w, v0, np.zeros(3))
    # conditioning of the data: psi comes from velocity differences ~ |psi| |a|, |psi| |b|
    # against the rounding of the u_k ~ eps |u|; the short side and the angle of the triple
    # (M ~ |b|^2 sin^2 along a) amplify it
    a, b = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    la, lb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    sin_ab = np.linalg.norm(np.cross(a, b), axis=1) / (la * lb)
    umax = np.linalg.norm(u, axis=2).max(axis=1)
    kappa = umax / (mag * np.minimum(la, lb) * sin_ab**2)
    keep = kappa < 1e5
    assert keep.mean() > 0.9
    scale = (
        np.maximum(np.linalg.norm(xx, axis=1), np.abs(h))
        + umax / mag
        + np.linalg.norm(x, axis=2).max(axis=1)
    )
    tol = 1e-12 * (1 + kappa)
    assert np.all((_angle(ax.direction, nn) <= tol)[keep])
    assert np.all((np.linalg.norm(ax.point - xx, axis=1) <= tol * scale)[keep])
    assert np.all((np.abs(ax.pitch - h) <= tol * scale)[keep])
    assert np.all((np.abs(ax.magnitude - mag) <= tol * mag)[keep])
    # well-conditioned samples: the plain 1e-9 relative accuracy
    good = kappa < 1e2
    assert good.mean() > 0.5
    assert np.all((np.linalg.norm(ax.point - xx, axis=1) <= 1e-9 * scale)[good])
    # T R u, literally, gives the same psi
    psi = angular_velocity_from_point_velocities(x[keep], u[keep])
    np.testing.assert_allclose(psi, w[keep], rtol=0, atol=1e-9 * np.abs(w[keep]).max())


def test_eq3_rotation_about_line_through_two_points():
    # hinge through X1 and X2: u1 = u2 = 0, only u3 != 0 (u_k linearly dependent)
    x = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 2.0], [3.0, 1.0, 1.0]])
    w = np.array([0.0, 0.0, 0.7])
    u = np.cross(w, x - x[0])
    np.testing.assert_array_equal(u[:2], 0.0)
    ax = axis_from_point_velocities(x, u)
    np.testing.assert_allclose(ax.direction, (0.0, 0.0, 1.0), atol=1e-15)
    np.testing.assert_allclose(ax.point, (1.0, 1.0, 0.0), atol=1e-14)
    np.testing.assert_allclose(ax.pitch, 0.0, atol=1e-15)
    np.testing.assert_allclose(ax.magnitude, 0.7, rtol=1e-14)


def test_eq3_axis_in_the_plane_of_the_points_door_hinge():
    # points in the plane y = 0, hinge along z through the origin (in that plane):
    # all velocities are parallel to y (rank one), the cross-product construction is 0/0
    x = np.array([[0.2, 0.0, 0.0], [0.8, 0.0, 0.5], [0.5, 0.0, 1.0]])
    w = np.array([0.0, 0.0, -1.3])
    u = np.cross(w, x)
    assert np.linalg.norm(np.cross(u[1] - u[0], u[2] - u[0])) == 0.0
    ax = axis_from_point_velocities(x, u)
    np.testing.assert_allclose(ax.direction, (0.0, 0.0, -1.0), atol=1e-15)
    np.testing.assert_allclose(ax.point, 0.0, atol=1e-14)
    np.testing.assert_allclose(ax.pitch, 0.0, atol=1e-15)
    np.testing.assert_allclose(ax.magnitude, 1.3, rtol=1e-14)
    # a screw whose axis lies in the plane, through (1, 0, 0) with direction (1, 0, 1)/sqrt2
    n = np.array([1.0, 0.0, 1.0]) / math.sqrt(2)
    c = np.array([0.5, 0.0, -0.5])  # closest point of that line to the origin
    w = 2.0 * n
    u = np.cross(w, x - c) + 0.05 * w
    ax = axis_from_point_velocities(x, u)
    np.testing.assert_allclose(ax.direction, n, atol=1e-14)
    np.testing.assert_allclose(ax.point, c, atol=1e-13)
    np.testing.assert_allclose(ax.pitch, 0.05, rtol=1e-12)
    np.testing.assert_allclose(ax.magnitude, 2.0, rtol=1e-13)


def test_eq3_pure_translation_and_rest():
    x = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([0.0, 3.0, -4.0])
    ax = axis_from_point_velocities(x, np.tile(t, (3, 1)))
    assert ax.is_translation and np.isposinf(ax.pitch)
    np.testing.assert_allclose(ax.direction, t / 5.0, atol=1e-15)
    np.testing.assert_allclose(ax.magnitude, 5.0, rtol=1e-15)
    np.testing.assert_array_equal(ax.point, x[0])  # the reference point X_1
    rest = axis_from_point_velocities(x, np.zeros((3, 3)))
    assert rest.is_rest and rest.pitch == 0.0
    np.testing.assert_array_equal(rest.direction, 0.0)
    np.testing.assert_array_equal(rest.point, x[0])


@pytest.mark.parametrize("scale", [1e-8, 1e-4, 1.0, 1e3])
def test_eq3_small_displacements_scale_invariance(scale):
    rng = np.random.default_rng(8)
    n = 200
    w, v0, x = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3, 3))
    u = v0[:, None, :] + np.cross(w[:, None, :], x)
    a = axis_from_point_velocities(x, u)
    b = axis_from_point_velocities(x, scale * u)
    np.testing.assert_allclose(b.direction, a.direction, atol=1e-12)
    np.testing.assert_allclose(b.point, a.point, rtol=1e-10, atol=1e-12 * np.abs(a.point).max())
    np.testing.assert_allclose(b.pitch, a.pitch, rtol=1e-10, atol=1e-12 * np.abs(a.pitch).max())
    np.testing.assert_allclose(b.magnitude, scale * a.magnitude, rtol=1e-12)


def test_helper_matrices_structure_and_T_R_u():
    rng = np.random.default_rng(9)
    x = rng.normal(size=(20, 3, 3))
    t, r = helper_matrices(x)
    assert t.shape == (20, 3, 6) and r.shape == (6, 9)
    eye, zero = np.eye(3), np.zeros((3, 3))
    np.testing.assert_array_equal(r, np.block([[-eye, eye, zero], [-eye, zero, eye]]))
    # T is the left inverse of A = [-[a]x; -[b]x]: T A = I, built here independently
    a, b = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]

    def skew(q):
        z = np.zeros(len(q))
        return np.stack(
            [
                np.stack([z, -q[:, 2], q[:, 1]], -1),
                np.stack([q[:, 2], z, -q[:, 0]], -1),
                np.stack([-q[:, 1], q[:, 0], z], -1),
            ],
            -2,
        )

    amat = np.concatenate([-skew(a), -skew(b)], axis=1)
    np.testing.assert_allclose(t @ amat, np.broadcast_to(eye, (20, 3, 3)), atol=1e-9)
    np.testing.assert_allclose(t, np.linalg.pinv(amat), atol=1e-9 * np.abs(t).max())
    # T R annihilates translations and recovers psi for rigid fields
    tr = t @ r
    trans = rng.normal(size=(20, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", tr, np.tile(trans, 3)), 0.0, atol=1e-12)
    w, v0 = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    u = v0[:, None, :] + np.cross(w[:, None, :], x)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", tr, u.reshape(20, 9)), w, atol=1e-10)
    # the documented function computes T R u literally and equals the kernel's psi
    psi = angular_velocity_from_point_velocities(x, u)
    np.testing.assert_allclose(psi, w, atol=1e-10)
    ax = axis_from_point_velocities(x, u)
    np.testing.assert_allclose(ax.angular_velocity, psi, atol=1e-10)


def test_angular_velocity_from_point_velocities_least_squares_for_non_rigid_field():
    # T R u is the least-squares psi: adding a non-rigid perturbation that is orthogonal to
    # the range of A leaves psi unchanged
    rng = np.random.default_rng(10)
    x = rng.normal(size=(3, 3))
    t, r = helper_matrices(x)
    a, b = x[1] - x[0], x[2] - x[0]
    # stretch along a and b (difference vectors parallel to a, b): A^T [a; b] = 0
    u = np.zeros((3, 3))
    u[1], u[2] = 0.1 * a, -0.2 * b
    np.testing.assert_allclose(angular_velocity_from_point_velocities(x, u), 0.0, atol=1e-13)


# --------------------------------------------------------------------------- batches
def test_batch_equals_scalar_axis_from_twist():
    rng = np.random.default_rng(12)
    n = 24
    w, v, p = _vec(rng, n), _vec(rng, n), _vec(rng, n)
    w[3] = 0.0
    w[5] = v[5] = 0.0
    batch = axis_from_twist(w, v, p)
    assert batch.shape == (n,) and len(batch) == n
    for k in range(n):
        _same(batch[k], axis_from_twist(w[k], v[k], p[k]))
    # (M, B) batch
    mb = axis_from_twist(w.reshape(4, 6, 3), v.reshape(4, 6, 3), p.reshape(4, 6, 3))
    assert mb.shape == (4, 6) and mb.direction.shape == (4, 6, 3)
    _same(mb.reshape(-1), batch)
    _same(mb[1, 2], batch[8])
    _same(mb[..., 2], batch.reshape(4, 6)[:, 2])
    # one point broadcast against a batch, one omega against a (M, B) batch
    one = axis_from_twist(w, v, p[0])
    for k in range(n):
        _same(one[k], axis_from_twist(w[k], v[k], p[0]))
    bc = axis_from_twist(w[:6], v.reshape(4, 6, 3), p[:1])
    assert bc.shape == (4, 6)
    _same(bc[2, 3], axis_from_twist(w[3], v.reshape(4, 6, 3)[2, 3], p[0]))
    outer = axis_from_twist(w[:4, None, :], v[None, :6, :], (1.0, 2.0, 3.0))
    assert outer.shape == (4, 6)
    _same(outer[3, 5], axis_from_twist(w[3], v[5], (1.0, 2.0, 3.0)))
    empty = axis_from_twist(np.zeros((0, 3)), np.zeros((0, 3)))
    assert empty.shape == (0,)


def test_batch_equals_scalar_relative_and_point_velocities():
    rng = np.random.default_rng(13)
    n = 12
    wi, vi, wj, vj, p = (_vec(rng, n) for _ in range(5))
    wi[0] = 0.0
    wj[1] = 0.0
    wj[2] = wi[2]
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    rel, br = relative_axis(ai, aj, return_branch=True)
    direct = relative_axis_from_twists(wi, vi, wj, vj, p)
    assert rel.shape == br.shape == (n,)
    for k in range(n):
        r_k, b_k = relative_axis(ai[k], aj[k], return_branch=True)
        _same(rel[k], r_k)
        assert b_k == br[k] and b_k.shape == ()
        _same(direct[k], relative_axis_from_twists(wi[k], vi[k], wj[k], vj[k], p[k]))
    # broadcasting one axis against a batch, and (M, B)
    one = relative_axis(ai[0], aj)
    for k in range(n):
        _same(one[k], relative_axis(ai[0], aj[k]))
    _same(relative_axis(ai.reshape(3, 4), aj.reshape(3, 4)).reshape(n), rel)
    x = rng.normal(size=(n, 3, 3))
    u = rng.normal(size=(n, 3, 3))
    pv = axis_from_point_velocities(x, u)
    for k in range(n):
        _same(pv[k], axis_from_point_velocities(x[k], u[k]))
    pv1 = axis_from_point_velocities(x[0], u.reshape(3, 4, 3, 3))
    assert pv1.shape == (3, 4)
    _same(pv1[2, 1], axis_from_point_velocities(x[0], u[9]))
    omega = angular_velocity_from_point_velocities(x[0], u)
    assert omega.shape == (n, 3)
    np.testing.assert_allclose(omega[5], angular_velocity_from_point_velocities(x[0], u[5]))


def test_screw_axis_indexing_slicing_stack_reshape():
    rng = np.random.default_rng(14)
    w, v, p = _vec(rng, 10), _vec(rng, 10), _vec(rng, 10)
    ax = axis_from_twist(w, v, p)
    sl = ax[2:7:2]
    assert sl.shape == (3,)
    _same(sl[1], ax[4])
    _same(ax[-1], ax[9])
    mask = np.arange(10) % 3 == 0
    _same(ax[mask], ax[np.array([0, 3, 6, 9])])
    st_ = ScrewAxis.stack([ax[:5], ax[5:]])
    assert st_.shape == (2, 5)
    _same(st_.reshape(10), ax)
    _same(st_.reshape((5, 2))[4, 1], ax[9])
    st1 = ScrewAxis.stack([ax[:5], ax[5:]], axis=-1)
    assert st1.shape == (5, 2) and st1.direction.shape == (5, 2, 3)
    _same(st1[1, 1], ax[6])
    items = list(ax)
    assert len(items) == 10
    _same(items[7], ax[7])
    assert ax[0].shape == () and ax[0].ndim == 0
    with pytest.raises(TypeError):
        len(ax[0])
    assert "ScrewAxis" in repr(ax) and "ScrewAxis" in repr(ax[0])
    rev = ax.reversed()
    _same(rev.reversed(), ax)
    np.testing.assert_array_equal(rev.direction, -ax.direction)
    np.testing.assert_array_equal(rev.point, ax.point)
    np.testing.assert_array_equal(rev.pitch, ax.pitch)


def test_screw_axis_constructor_broadcasts_and_twist_at():
    ax = ScrewAxis((0.0, 0.0, 1.0), np.zeros((4, 3)), [0.0, 0.1, 0.2, np.inf], 2.0)
    assert ax.shape == (4,)
    np.testing.assert_array_equal(ax.is_translation, [False, False, False, True])
    w, v = ax.twist_at((1.0, 0.0, 0.0))
    np.testing.assert_allclose(w[:3], [(0.0, 0.0, 2.0)] * 3)
    np.testing.assert_allclose(v[:3], [(0.0, 2.0, 0.0), (0.0, 2.0, 0.2), (0.0, 2.0, 0.4)])
    np.testing.assert_allclose(w[3], 0.0)
    np.testing.assert_allclose(v[3], (0.0, 0.0, 2.0))


# --------------------------------------------------------------------------- bad inputs
GOOD = (0.0, 0.0, 1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"omega": (1.0, 2.0)}, "^omega"),
        ({"omega": "abc"}, "^omega"),
        ({"velocity": np.ones((2, 4))}, "^velocity"),
        ({"point": 3.0}, "^point"),
        ({"omega": (np.nan, 0.0, 1.0)}, "^omega"),
        ({"omega": (np.inf, 0.0, 1.0)}, "^omega"),
        ({"velocity": (0.0, -np.inf, 1.0)}, "^velocity"),
        ({"velocity": (0.0, np.nan, 1.0)}, "^velocity"),
        ({"point": (0.0, 0.0, np.nan)}, "^point"),
        ({"point": (np.inf, 0.0, 0.0)}, "^point"),
        ({"omega": np.ones((4, 3)), "velocity": np.ones((5, 3))}, "omega.*velocity"),
        ({"atol": -1.0}, "^atol"),
        ({"atol": np.nan}, "^atol"),
    ],
)
def test_axis_from_twist_bad_inputs(kwargs, match):
    args = {"omega": GOOD, "velocity": GOOD, "point": GOOD, **kwargs}
    with pytest.raises(ScrewInputError, match=match):
        axis_from_twist(**args)


def test_non_finite_in_a_batch_names_argument_and_index():
    w = np.ones((3, 4, 3))
    w[1, 2, 0] = np.nan
    with pytest.raises(ScrewInputError, match=r"^omega.*\(1, 2\)"):
        axis_from_twist(w, np.ones(3))
    assert issubclass(ScrewInputError, ValueError)


@pytest.mark.parametrize("bad", ["omega_i", "velocity_i", "omega_j", "velocity_j", "point"])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_relative_axis_from_twists_non_finite(bad, value):
    names = ["omega_i", "velocity_i", "omega_j", "velocity_j", "point"]
    args = [np.array([1.0, 2.0, 3.0]) for _ in names]
    args[names.index(bad)][1] = value
    with pytest.raises(ScrewInputError, match=f"^{bad}"):
        relative_axis_from_twists(*args)


def test_relative_axis_from_twists_bad_shapes_and_tolerance():
    with pytest.raises(ScrewInputError, match="^omega_j"):
        relative_axis_from_twists(GOOD, GOOD, (1.0, 2.0), GOOD)
    with pytest.raises(ScrewInputError, match="do not broadcast"):
        relative_axis_from_twists(np.ones((2, 3)), GOOD, np.ones((3, 3)), GOOD)
    with pytest.raises(ScrewInputError, match="^rtol"):
        relative_axis_from_twists(GOOD, GOOD, GOOD, GOOD, rtol=-1e-3)


X3 = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@pytest.mark.parametrize(
    ("points", "velocities", "match"),
    [
        (X3[:2], np.zeros((3, 3)), "^points"),
        (X3[:, :2], np.zeros((3, 3)), "^points"),
        (X3, np.zeros((3, 2)), "^velocities"),
        (X3, np.zeros(9), "^velocities"),
        (np.where(np.eye(3) == 1, np.nan, X3), np.zeros((3, 3)), "^points"),
        (X3, np.full((3, 3), np.inf), "^velocities"),
        (np.array([[0.0, 0, 0], [1, 1, 1], [2, 2, 2]]), np.zeros((3, 3)), "^points.*collinear"),
        (np.array([[1.0, 2, 3], [1, 2, 3], [0, 0, 1]]), np.zeros((3, 3)), "^points.*collinear"),
        (np.array([[1.0, 2, 3]] * 3), np.zeros((3, 3)), "^points.*collinear"),
        (np.stack([X3] * 4), np.zeros((5, 3, 3)), "do not broadcast"),
    ],
    ids=[
        "two-rows",
        "two-cols",
        "vel-cols",
        "vel-flat",
        "nan-points",
        "inf-vel",
        "collinear",
        "coincident-two",
        "coincident-all",
        "batches",
    ],
)
@pytest.mark.parametrize(
    "func",
    [axis_from_point_velocities, angular_velocity_from_point_velocities],
    ids=["axis", "omega"],
)
def test_point_velocity_functions_bad_inputs(func, points, velocities, match):
    # regression [omega-batches]: angular_velocity_from_point_velocities used to let numpy's
    # einsum raise a plain ValueError for batch shapes that do not broadcast
    with pytest.raises(ScrewInputError, match=match):
        func(points, velocities)


def test_point_velocities_collinear_in_batch_and_rtol():
    x = np.stack([X3] * 3)
    x[2, 2] = (2.0, 0.0, 0.0)
    with pytest.raises(ScrewInputError, match=r"^points.*collinear.*2"):
        axis_from_point_velocities(x, np.zeros((3, 3)))
    with pytest.raises(ScrewInputError, match=r"^points.*collinear"):
        helper_matrices(x)
    with pytest.raises(ScrewInputError, match="^rtol"):
        axis_from_point_velocities(X3, np.zeros((3, 3)), rtol=-1.0)
    with pytest.raises(ScrewInputError, match="^points"):
        helper_matrices(X3[:2])


def test_relative_axis_bad_inputs():
    a = axis_from_twist(np.ones((4, 3)), np.ones(3))
    b = axis_from_twist(np.ones((5, 3)), np.ones(3))
    with pytest.raises(ScrewInputError, match="^axis_i"):
        relative_axis((1.0, 2.0, 3.0), a)
    with pytest.raises(ScrewInputError, match="^axis_j"):
        relative_axis(a, np.ones(3))
    with pytest.raises(ScrewInputError, match="axis_i.*axis_j.*broadcast"):
        relative_axis(a, b)
    with pytest.raises(ScrewInputError, match="^rtol"):
        relative_axis(a, a, rtol=-1e-9)
    with pytest.raises(ScrewInputError, match="^near_parallel"):
        relative_axis(a, a, near_parallel=-1e-4)
    with pytest.raises(ScrewInputError, match="^near_parallel"):
        relative_axis(a, a, near_parallel=np.inf)


def test_transform_bad_inputs():
    ax = axis_from_twist((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    with pytest.raises(ScrewInputError, match="^rotation.*proper"):
        ax.transform(np.diag([1.0, 1.0, -1.0]), np.zeros(3))  # reflection, orthogonal
    with pytest.raises(ScrewInputError, match="^rotation.*proper"):
        ax.transform(-np.eye(3), np.zeros(3))  # point inversion
    with pytest.raises(ScrewInputError, match="^rotation.*proper"):
        ax.transform(2.0 * np.eye(3), np.zeros(3))
    with pytest.raises(ScrewInputError, match="^rotation"):
        ax.transform(np.eye(2), np.zeros(3))
    with pytest.raises(ScrewInputError, match="^rotation"):
        ax.transform(np.full((3, 3), np.nan), np.zeros(3))
    with pytest.raises(ScrewInputError, match="^translation"):
        ax.transform(np.eye(3), (0.0, np.nan, 0.0))
    with pytest.raises(ScrewInputError, match="^translation"):
        ax.transform(np.eye(3), (0.0, 0.0))


def test_screw_axis_constructor_and_twist_at_bad_inputs():
    with pytest.raises(ScrewInputError, match="^direction"):
        ScrewAxis((1.0, 1.0, 0.0), (0.0, 0.0, 0.0), 0.0, 1.0)
    with pytest.raises(ScrewInputError, match="^magnitude"):
        ScrewAxis((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, -1.0)
    with pytest.raises(ScrewInputError, match="^magnitude"):
        ScrewAxis((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, np.inf)
    with pytest.raises(ScrewInputError, match="^pitch"):
        ScrewAxis((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), np.nan, 1.0)
    with pytest.raises(ScrewInputError, match="^point"):
        ScrewAxis((1.0, 0.0, 0.0), (0.0, np.nan, 0.0), 0.0, 1.0)
    with pytest.raises(ScrewInputError, match="broadcast"):
        ScrewAxis(np.tile((1.0, 0.0, 0.0), (3, 1)), np.zeros((4, 3)), 0.0, 1.0)
    ax = axis_from_twist((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    with pytest.raises(ScrewInputError, match="^point"):
        ax.twist_at((0.0, np.inf, 0.0))
    with pytest.raises(ScrewInputError, match="^point"):
        ax.twist_at((0.0, 1.0))
    with pytest.raises(ScrewInputError, match="^axes"):
        ScrewAxis.stack([])


def test_methods_reject_non_broadcastable_batches():
    """Batch shapes of `twist_at` / `transform` arguments are validated (ScrewInputError).

    KNOWN BUG (last case, left failing): for an unbatched axis, `transform` checks rotation and
    translation only against the axis batch, not against each other: rotations (4, 3, 3) with
    translations (5, 3) raise numpy's plain ValueError ("operands could not be broadcast
    together with shapes (4,3) (5,3)") naming no argument. (The first three cases failed the
    same way before the lead's fix.)
    """
    ax = axis_from_twist(np.ones((4, 3)), np.ones(3))
    with pytest.raises(ScrewInputError, match="point"):
        ax.twist_at(np.ones((5, 3)))
    with pytest.raises(ScrewInputError, match="translation"):
        ax.transform(np.eye(3), np.ones((5, 3)))
    with pytest.raises(ScrewInputError, match="rotation"):
        ax.transform(np.stack([np.eye(3)] * 5), np.zeros(3))
    # rotations and translations that do not broadcast with each other (unbatched axis)
    one = axis_from_twist((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    with pytest.raises(ScrewInputError, match="rotation|translation"):
        one.transform(np.stack([np.eye(3)] * 4), np.ones((5, 3)))


def test_huge_angular_velocity_gives_a_valid_axis_or_an_error():
    """KNOWN BUG (left failing): |psi|^2 overflows for |psi| > ~1.3e154 (finite input).

    omega = (1e200, 0, 0), v = (1, 0, 0) at the origin has the representable axis
    direction (1, 0, 0), point (0, 0, 0), pitch psi.v/|psi|^2 = 1e-200, magnitude 1e200.
    `axis_from_twist` returns direction (0, 0, 0), pitch 0, magnitude inf: an invalid
    ScrewAxis (the constructor itself rejects a non-unit direction with magnitude > 0 and a
    non-finite magnitude). Either the right axis or a ScrewInputError naming omega is fine.
    """
    try:
        ax = axis_from_twist((1e200, 0.0, 0.0), (1.0, 0.0, 0.0))
    except ScrewInputError as exc:
        assert "omega" in str(exc)
        return
    assert np.isfinite(ax.magnitude), ax
    ScrewAxis(ax.direction, ax.point, ax.pitch, ax.magnitude)  # passes its own validation
    np.testing.assert_allclose(ax.direction, (1.0, 0.0, 0.0))
    np.testing.assert_allclose(ax.magnitude, 1e200, rtol=1e-15)


def test_rest_below_turns_slow_translations_into_rest():
    from workbench.screw import rest_below

    axes = axis_from_twist(
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        np.array([[3e-16, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
    )
    out = rest_below(axes, 1e-12)
    assert out.is_rest.tolist() == [True, False, False]
    np.testing.assert_array_equal(out.point[0], [1.0, 2.0, 3.0])
    assert out.pitch[0] == 0.0 and not np.isnan(out.direction).any()
    assert out.is_translation[1] and out.magnitude[1] == 2.0
    assert out.is_rotation[2]
    with pytest.raises(ScrewInputError, match="speed_tol"):
        rest_below(axes, np.nan)
