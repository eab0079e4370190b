"""Relative screw axes (paper eqs. 4-10, corrected): `relative_axis` against the direct
relative twist, special cases with hand-derived values, near-parallel accuracy, and the
three-axes theorem.

Every reference value is computed here with plain numpy from the twist difference
(psi_j - psi_i, v_j(P) - v_i(P)), or derived by hand in the test.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.screw import (
    NEAR_PARALLEL,
    RelativeBranch,
    ScrewAxis,
    axis_from_twist,
    relative_axis,
    relative_axis_from_twists,
)

# --------------------------------------------------------------------------- helpers
N_BATCH = 2500
N_EXAMPLES = 5
assert N_BATCH * N_EXAMPLES >= 10**4  # >= 10^4 random twist pairs in the property test


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    x = rng.normal(size=(n, 3))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _vec(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random vectors, isotropic direction, magnitude log-uniform over 4 decades."""
    return _unit(rng, n) * 10.0 ** rng.uniform(-2.0, 2.0, size=(n, 1))


def _ref_axis(w, v, p):
    """Plain numpy ISA of the twist (w, v at p): n, closest point X, pitch, |w|."""
    w, v, p = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (w, v, p)))
    s = np.sum(w * w, axis=-1)
    v_o = v - np.cross(w, p)
    x = np.cross(w, v_o) / s[..., None]
    h = np.sum(w * v, axis=-1) / s
    mag = np.sqrt(s)
    return w / mag[..., None], x, h, mag


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _line_dist(q, x, n):
    """Distance of point(s) q from the line(s) through x with unit direction n."""
    r = q - x
    return np.linalg.norm(r - np.sum(r * n, axis=-1, keepdims=True) * n, axis=-1)


def _assert_axis_close(ax: ScrewAxis, n, x, h, mag, *, scale, kappa=1.0, rtol=1e-9):
    """Compare a rotation axis with a reference (direction, line, pitch, magnitude)."""
    tol = rtol * np.asarray(kappa)
    ang = _angle(ax.direction, n)
    assert np.all(ang <= tol), f"direction angle up to {ang.max():.3g}"
    # both lines pass through each other's point; both points are the closest to the origin
    d1 = _line_dist(ax.point, x, n)
    d2 = _line_dist(x, ax.point, ax.direction)
    dp = np.linalg.norm(ax.point - x, axis=-1)
    for name, d in (("line distance", d1), ("line distance (rev)", d2), ("point", dp)):
        assert np.all(d <= tol * scale), f"{name}: worst {np.max(d / scale):.3g} relative"
    dh = np.abs(ax.pitch - h)
    assert np.all(dh <= tol * scale), f"pitch: worst {np.max(dh / scale):.3g} relative"
    dm = np.abs(ax.magnitude - mag)
    assert np.all(dm <= tol * mag), f"magnitude: worst {np.max(dm / mag):.3g} relative"


def _scale(*arrays) -> np.ndarray:
    """Length scale of a problem: the largest point norm / |pitch| involved."""
    parts = []
    for a in arrays:
        a = np.asarray(a, dtype=float)
        parts.append(np.linalg.norm(a, axis=-1) if a.ndim and a.shape[-1] == 3 else np.abs(a))
    return np.max(np.stack(np.broadcast_arrays(*parts), axis=0), axis=0)


def _random_pairs(seed: int, n: int = N_BATCH):
    rng = np.random.default_rng(seed)
    return tuple(_vec(rng, n) for _ in range(5))  # wi, vi, wj, vj, P


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


# --------------------------------------------------------------------------- properties
@settings(max_examples=N_EXAMPLES)
@given(seed=st.integers(0, 2**32 - 1))
def test_closed_form_equals_direct_relative_twist_and_numpy_reference(seed):
    wi, vi, wj, vj, p = _random_pairs(seed)
    ai = axis_from_twist(wi, vi, p)
    aj = axis_from_twist(wj, vj, p)
    closed, branch = relative_axis(ai, aj, return_branch=True)
    direct = relative_axis_from_twists(wi, vi, wj, vj, p)

    n, x, h, mag = _ref_axis(wj - wi, vj - vi, p)
    kappa = (np.linalg.norm(wi, axis=1) + np.linalg.norm(wj, axis=1)) / mag
    scale = _scale(ai.point, aj.point, ai.pitch, aj.pitch, x, h)
    assert np.all(closed.is_rotation) and np.all(direct.is_rotation)
    _assert_axis_close(closed, n, x, h, mag, scale=scale, kappa=kappa)
    _assert_axis_close(direct, n, x, h, mag, scale=scale, kappa=kappa)
    _assert_axis_close(
        closed,
        direct.direction,
        direct.point,
        direct.pitch,
        direct.magnitude,
        scale=scale,
        kappa=kappa,
    )
    # random directions: the general closed form (or, rarely, the near-parallel branch, or
    # the exact twist where the result passes > 1e3 times closer to the origin than the
    # input axes: eq. 10 would cancel digits)
    sin_g = np.linalg.norm(np.cross(ai.direction, aj.direction), axis=1)
    far = np.maximum(np.linalg.norm(ai.point, axis=1), np.linalg.norm(aj.point, axis=1)) > (
        1e3 * np.linalg.norm(closed.point, axis=1))
    expected = np.where(
        sin_g <= NEAR_PARALLEL, RelativeBranch.NEAR_PARALLEL,
        np.where(far, RelativeBranch.FAR_AXES, RelativeBranch.GENERAL),
    )
    np.testing.assert_array_equal(branch, expected)
    assert np.mean(branch == RelativeBranch.GENERAL) > 0.95
    assert np.mean(branch == RelativeBranch.NEAR_PARALLEL) < 0.01


@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1), log_s=st.floats(-3, 3), negative=st.booleans())
def test_relative_axis_invariant_under_scaling(seed, log_s, negative):
    wi, vi, wj, vj, p = _random_pairs(seed, 1000)
    s = (-1.0 if negative else 1.0) * 10.0**log_s
    base = relative_axis(axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p))
    scaled = relative_axis(axis_from_twist(s * wi, s * vi, p), axis_from_twist(s * wj, s * vj, p))
    scale = _scale(base.point, base.pitch, p)
    _assert_axis_close(
        scaled,
        np.sign(s) * base.direction,
        base.point,
        base.pitch,
        abs(s) * base.magnitude,
        scale=scale,
        rtol=1e-11,
    )


@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1))
def test_relative_axis_invariant_under_change_of_frame(seed):
    rng = np.random.default_rng(seed)
    wi, vi, wj, vj, p = _random_pairs(seed, 1000)
    rot = _random_rotation(rng)
    t = _vec(rng, 1)[0]
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    # the twists seen in the new frame: psi' = R psi, the point at P moves to R P + t
    p2 = p @ rot.T + t
    bi = axis_from_twist(wi @ rot.T, vi @ rot.T, p2)
    bj = axis_from_twist(wj @ rot.T, vj @ rot.T, p2)
    rel_new = relative_axis(bi, bj)
    rel_old = relative_axis(ai, aj).transform(rot, t)
    rel_tr = relative_axis(ai.transform(rot, t), aj.transform(rot, t))
    n, x, h, mag = _ref_axis((wj - wi) @ rot.T, (vj - vi) @ rot.T, p2)
    kappa = (np.linalg.norm(wi, axis=1) + np.linalg.norm(wj, axis=1)) / mag
    scale = _scale(ai.point, aj.point, bi.point, bj.point, ai.pitch, aj.pitch, x, h, t)
    for got in (rel_new, rel_old, rel_tr):
        _assert_axis_close(got, n, x, h, mag, scale=scale, kappa=kappa)


def test_reversed_order_is_the_reversed_motion():
    wi, vi, wj, vj, p = _random_pairs(7, 1000)
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    ij = relative_axis(ai, aj)
    ji = relative_axis(aj, ai)
    scale = _scale(ai.point, aj.point, ai.pitch, aj.pitch, ij.point, ij.pitch)
    _assert_axis_close(ji, -ij.direction, ij.point, ij.pitch, ij.magnitude, scale=scale, rtol=1e-10)
    rev = ij.reversed()
    _assert_axis_close(rev, ji.direction, ji.point, ji.pitch, ji.magnitude, scale=scale, rtol=1e-10)


# --------------------------------------------------------------------------- special cases
def _rot_axis(n, c, rate, pitch):
    """ScrewAxis of a rotation about the line through c (direction n) from its twist at 0."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    w = rate * n
    v0 = np.cross(w, -np.asarray(c, float)) + pitch * w  # velocity of the point at origin
    return axis_from_twist(w, v0, (0.0, 0.0, 0.0))


def _trans_axis(t, at=(0.0, 0.0, 0.0)):
    return axis_from_twist((0.0, 0.0, 0.0), t, at)


def _rest_axis(at=(0.0, 0.0, 0.0)):
    return axis_from_twist((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), at)


def _check(ax, direction, point, pitch, magnitude, tol=1e-12):
    np.testing.assert_allclose(ax.direction, direction, atol=tol)
    np.testing.assert_allclose(ax.point, point, atol=tol)
    if np.isinf(pitch):
        assert np.isinf(ax.pitch) and ax.pitch > 0
    else:
        np.testing.assert_allclose(ax.pitch, pitch, atol=tol)
    np.testing.assert_allclose(ax.magnitude, magnitude, rtol=tol)
    for field in (ax.direction, ax.point, ax.pitch, ax.magnitude):
        assert not np.any(np.isnan(field))


def test_body_i_at_rest_gives_body_j_axis():
    j = _rot_axis((0, 0, 1), (1.0, 2.0, 0.0), 3.0, 0.25)
    rel, br = relative_axis(_rest_axis((5.0, 5.0, 5.0)), j, return_branch=True)
    _check(rel, (0, 0, 1), (1.0, 2.0, 0.0), 0.25, 3.0)
    assert br == RelativeBranch.AT_REST


def test_at_rest_branch_reports_closest_point():
    j = ScrewAxis((0.0, 0.0, 1.0), (1.0, 2.0, 4.0), 0.25, 3.0)
    rel, br = relative_axis(_rest_axis(), j, return_branch=True)
    assert br == RelativeBranch.AT_REST
    _check(rel, (0, 0, 1), (1.0, 2.0, 0.0), 0.25, 3.0)
    rel, br = relative_axis(j, _rest_axis(), return_branch=True)
    _check(rel, (0, 0, -1), (1.0, 2.0, 0.0), 0.25, 3.0)


def test_body_j_at_rest_gives_reversed_body_i_axis():
    i = _rot_axis((0, 0, 1), (1.0, 2.0, 0.0), 3.0, 0.25)
    rel, br = relative_axis(i, _rest_axis(), return_branch=True)
    # (-psi_i, -v_i): same line, same pitch, opposite direction
    _check(rel, (0, 0, -1), (1.0, 2.0, 0.0), 0.25, 3.0)
    assert br == RelativeBranch.AT_REST


def test_both_at_rest_is_rest():
    rel, br = relative_axis(_rest_axis(), _rest_axis(), return_branch=True)
    assert rel.is_rest and rel.pitch == 0.0 and np.all(rel.direction == 0.0)
    assert br == RelativeBranch.AT_REST


def test_one_translating_body_i_translates():
    # j: rotation about z through (1,0,0), rate 2, pitch 0.1; i: translation t = (0, 3, 1).
    # Relative twist psi = (0,0,2), v(Q) = v_j(Q) - t. Along the axis: h = 0.1 - n.t/|psi| =
    # -0.4; the axis point X = X_j - n x t/|psi| = (1,0,0) - (-3,0,0)/2 = (2.5, 0, 0).
    # Check: v_j(2.5,0,0) = (0,0,2) x (1.5,0,0) + 0.2 z = (0,3,0.2); minus t = (0,0,-0.8).
    j = _rot_axis((0, 0, 1), (1.0, 0.0, 0.0), 2.0, 0.1)
    i = _trans_axis((0.0, 3.0, 1.0), at=(7.0, -1.0, 2.0))
    rel, br = relative_axis(i, j, return_branch=True)
    _check(rel, (0, 0, 1), (2.5, 0.0, 0.0), -0.4, 2.0)
    assert br == RelativeBranch.ONE_TRANSLATING
    # the other order is the reversed motion
    rel2, br2 = relative_axis(j, i, return_branch=True)
    _check(rel2, (0, 0, -1), (2.5, 0.0, 0.0), -0.4, 2.0)
    assert br2 == RelativeBranch.ONE_TRANSLATING


def test_one_translating_random_against_direct_twist():
    rng = np.random.default_rng(11)
    n = 500
    w, v, t, p = _vec(rng, n), _vec(rng, n), _vec(rng, n), _vec(rng, n)
    zero = np.zeros((n, 3))
    rot, tr = axis_from_twist(w, v, p), axis_from_twist(zero, t, p)
    for wi, vi, wj, vj, ai, aj in ((zero, t, w, v, tr, rot), (w, v, zero, t, rot, tr)):
        rel, br = relative_axis(ai, aj, return_branch=True)
        assert np.all(br == RelativeBranch.ONE_TRANSLATING)
        nn, x, h, mag = _ref_axis(wj - wi, vj - vi, p)
        _assert_axis_close(rel, nn, x, h, mag, scale=_scale(x, h, rot.point, rot.pitch))


def test_both_translating():
    i = _trans_axis((1.0, 0.0, 0.0), at=(1.0, 1.0, 1.0))
    j = _trans_axis((1.0, 2.0, 0.0), at=(1.0, 1.0, 1.0))
    rel, br = relative_axis(i, j, return_branch=True)
    assert br == RelativeBranch.BOTH_TRANSLATING
    assert rel.is_translation and np.isposinf(rel.pitch)
    np.testing.assert_allclose(rel.direction, (0.0, 1.0, 0.0), atol=1e-15)
    np.testing.assert_allclose(rel.magnitude, 2.0, rtol=1e-15)
    assert np.all(np.isfinite(rel.point))
    w, v = rel.twist_at((3.0, -4.0, 5.0))
    np.testing.assert_allclose(w, 0.0, atol=0)
    np.testing.assert_allclose(v, (0.0, 2.0, 0.0), atol=1e-15)


@pytest.mark.parametrize("kind", ["rotation", "screw", "translation"])
def test_identical_motions_give_relative_rest(kind):
    if kind == "translation":
        a = _trans_axis((0.3, -2.0, 7.0), at=(1.0, 2.0, 3.0))
        expected_branch = RelativeBranch.BOTH_TRANSLATING
    else:
        a = _rot_axis((1.0, 2.0, 3.0), (0.5, -1.0, 2.0), 4.2, 0.0 if kind == "rotation" else 0.3)
        expected_branch = RelativeBranch.EQUAL_RATES
    rel, br = relative_axis(a, a, return_branch=True)
    assert br == expected_branch
    assert rel.is_rest, rel
    assert rel.magnitude == 0.0 and rel.pitch == 0.0 and np.all(rel.direction == 0.0)
    assert np.all(np.isfinite(rel.point))
    d = relative_axis_from_twists((0, 0, 3.0), (1.0, 2.0, 0.5), (0, 0, 3.0), (1.0, 2.0, 0.5))
    assert d.is_rest


def test_equal_rates_different_axes_give_relative_translation():
    # psi_i = psi_j = 2 z about lines through (0,0,0) (pitch 0.1) and (1,0,0) (pitch 0.3):
    # v_rel = psi x (C_i - C_j) + (h_j - h_i) psi = (0,0,2) x (-1,0,0) + 0.4 z = (0,-2,0.4).
    i = _rot_axis((0, 0, 1), (0.0, 0.0, 0.0), 2.0, 0.1)
    j = _rot_axis((0, 0, 1), (1.0, 0.0, 0.0), 2.0, 0.3)
    rel, br = relative_axis(i, j, return_branch=True)
    assert br == RelativeBranch.EQUAL_RATES
    t = np.array([0.0, -2.0, 0.4])
    assert rel.is_translation and np.isposinf(rel.pitch)
    np.testing.assert_allclose(rel.direction, t / np.linalg.norm(t), atol=1e-14)
    np.testing.assert_allclose(rel.magnitude, np.linalg.norm(t), rtol=1e-14)
    _, v = rel.twist_at((9.0, 9.0, 9.0))
    np.testing.assert_allclose(v, t, atol=1e-14)


@pytest.mark.parametrize(
    ("a_i", "a_j"),
    [(1.0, 3.0), (3.0, 1.0), (2.0, -1.5), (-0.5, 4.0), (0.01, 100.0)],
    ids=["same-sense", "same-sense-slower-j", "antiparallel", "antiparallel-i", "decades"],
)
def test_exactly_parallel_axes_planar_relative_centre(a_i, a_j):
    # signed rates a about +z; X = (a_j P_j - a_i P_i)/(a_j - a_i),
    # h = (a_j h_j - a_i h_i)/(a_j - a_i), direction sign(a_j - a_i) z, rate |a_j - a_i|.
    p_i, h_i = np.array([1.0, 0.0, 0.0]), 0.2
    p_j, h_j = np.array([0.0, 2.0, 0.0]), -0.1
    i = _rot_axis((0, 0, np.sign(a_i)), p_i, abs(a_i), h_i)
    j = _rot_axis((0, 0, np.sign(a_j)), p_j, abs(a_j), h_j)
    rel, br = relative_axis(i, j, return_branch=True)
    assert br == RelativeBranch.PARALLEL
    da = a_j - a_i
    x = (a_j * p_j - a_i * p_i) / da
    h = (a_j * h_j - a_i * h_i) / da
    _check(rel, (0, 0, np.sign(da)), x, h, abs(da), tol=1e-12)
    # and the same as the direct relative twist
    d = relative_axis_from_twists(
        i.angular_velocity, i.twist_at((0, 0, 0))[1], j.angular_velocity, j.twist_at((0, 0, 0))[1]
    )
    _check(d, (0, 0, np.sign(da)), x, h, abs(da), tol=1e-12)


@pytest.mark.parametrize("eps", [0.0, *[10.0**-k for k in range(12, 0, -1)]])
def test_near_parallel_axes_accuracy_and_branch(eps):
    rng = np.random.default_rng(3 + (int(round(-np.log10(eps))) if eps else 0))
    n = 400
    n_i = _unit(rng, n)
    perp = np.cross(n_i, _unit(rng, n))
    perp /= np.linalg.norm(perp, axis=1, keepdims=True)
    sign = np.where(rng.random(n) < 0.5, 1.0, -1.0)[:, None]  # parallel and antiparallel
    n_j = sign * (np.cos(eps) * n_i + np.sin(eps) * perp)
    rate_i = 10.0 ** rng.uniform(-2, 2, size=(n, 1))
    rate_j = rate_i * 10.0 ** rng.uniform(0.3, 1.0, size=(n, 1))  # clearly different rates
    rate_i, rate_j = np.where(rng.random((n, 1)) < 0.5, (rate_i, rate_j), (rate_j, rate_i))
    wi, wj = rate_i * n_i, rate_j * n_j
    vi, vj, p = _vec(rng, n), _vec(rng, n), _vec(rng, n)
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    rel, br = relative_axis(ai, aj, return_branch=True)
    nn, x, h, mag = _ref_axis(wj - wi, vj - vi, p)
    kappa = (rate_i[:, 0] + rate_j[:, 0]) / mag
    scale = _scale(ai.point, aj.point, ai.pitch, aj.pitch, x, h)
    _assert_axis_close(rel, nn, x, h, mag, scale=scale, kappa=kappa)
    sin_g = np.linalg.norm(np.cross(ai.direction, aj.direction), axis=1)
    expected = np.select(
        [sin_g == 0.0, sin_g <= NEAR_PARALLEL],
        [RelativeBranch.PARALLEL, RelativeBranch.NEAR_PARALLEL],
        RelativeBranch.GENERAL,
    )
    np.testing.assert_array_equal(br, expected)
    if eps == 0.0:
        assert np.all(br != RelativeBranch.GENERAL)
    elif eps <= 1e-7:  # the general form is unusable here (error ~ eps_mach/eps^2)
        assert np.all(br == RelativeBranch.NEAR_PARALLEL)
    elif eps >= 1e-3:
        assert np.all(br == RelativeBranch.GENERAL)


def test_near_parallel_threshold_is_honoured():
    i = _rot_axis((0, 0, 1), (1.0, 0.0, 0.0), 1.0, 0.0)
    j = _rot_axis((1e-3, 0, 1), (0.0, 1.0, 0.0), 2.0, 0.1)
    _, br_default = relative_axis(i, j, return_branch=True)
    _, br_loose = relative_axis(i, j, near_parallel=1e-2, return_branch=True)
    _, br_zero = relative_axis(i, j, near_parallel=0.0, return_branch=True)
    assert br_default == RelativeBranch.GENERAL
    assert br_loose == RelativeBranch.NEAR_PARALLEL
    assert br_zero == RelativeBranch.GENERAL


def test_relative_points_are_closest_to_origin_for_given_off_origin_points():
    """Axes built with arbitrary points on their lines (not the closest ones)."""
    rng = np.random.default_rng(5)
    n = 300
    wi, vi, wj, vj, p = _random_pairs(5, n)
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    shift_i, shift_j = rng.uniform(-5, 5, (n, 1)), rng.uniform(-5, 5, (n, 1))
    bi = ScrewAxis(ai.direction, ai.point + shift_i * ai.direction, ai.pitch, ai.magnitude)
    bj = ScrewAxis(aj.direction, aj.point + shift_j * aj.direction, aj.pitch, aj.magnitude)
    rel = relative_axis(bi, bj)
    nn, x, h, mag = _ref_axis(wj - wi, vj - vi, p)
    scale = _scale(bi.point, bj.point, ai.pitch, aj.pitch, x, h)
    kappa = (np.linalg.norm(wi, axis=1) + np.linalg.norm(wj, axis=1)) / mag
    _assert_axis_close(rel, nn, x, h, mag, scale=scale, kappa=kappa)


def test_parallel_branch_point_is_closest_to_origin():
    """Regression: the PARALLEL branch must re-project its point.

    `ScrewAxis.point` is documented as "the one closest to the frame origin for results of
    this module". With parallel input axes whose stored points are not the closest ones, the
    planar-centre formula used to keep their components along n: expected (-0.5, 3, 0), got
    (-0.5, 3, -7) (on the right line, but not the documented point).
    """
    i = ScrewAxis((0.0, 0.0, 1.0), (1.0, 0.0, 5.0), 0.2, 1.0)
    j = ScrewAxis((0.0, 0.0, 1.0), (0.0, 2.0, -3.0), -0.1, 3.0)
    rel, br = relative_axis(i, j, return_branch=True)
    assert br == RelativeBranch.PARALLEL
    # planar centre (3 (0,2) - 1 (1,0)) / 2 = (-0.5, 3); pitch (3 (-0.1) - 0.2) / 2 = -0.25
    x = np.array([-0.5, 3.0, 0.0])
    assert _line_dist(x, rel.point, rel.direction) < 1e-12  # the line itself is right
    np.testing.assert_allclose(rel.pitch, -0.25, atol=1e-14)
    np.testing.assert_allclose(rel.magnitude, 2.0, rtol=1e-14)
    np.testing.assert_allclose(rel.point, x, atol=1e-12, err_msg="point not closest to origin")


# --------------------------------------------------------------------------- Kennedy
@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1))
def test_three_axes_theorem(seed):
    """Aronhold-Kennedy: the relative axes 12, 13, 23 of three bodies share a common normal."""
    rng = np.random.default_rng(seed)
    n = 1000
    p = _vec(rng, n)
    axes = [axis_from_twist(_vec(rng, n), _vec(rng, n), p) for _ in range(3)]
    a12 = relative_axis(axes[0], axes[1])
    a13 = relative_axis(axes[0], axes[2])
    a23 = relative_axis(axes[1], axes[2])
    n12, n13, n23 = a12.direction, a13.direction, a23.direction
    c = np.cross(n12, n13)
    sc = np.linalg.norm(c, axis=1)
    keep = sc > 1e-3  # a well-defined common normal of 12 and 13
    assert keep.mean() > 0.95
    c = c[keep] / sc[keep, None]
    x12, x13, x23 = a12.point[keep], a13.point[keep], a23.point[keep]
    n12, n13, n23 = n12[keep], n13[keep], n23[keep]
    # foot of the common normal on line 12: x12 + s n12 with (x13 - x12 - s n12) . (n13 x c) = 0
    m = np.cross(n13, c)
    s = np.sum((x13 - x12) * m, axis=1) / np.sum(n12 * m, axis=1)
    foot = x12 + s[:, None] * n12
    scale = _scale(x12, x13, x23, foot)
    # line 23 is perpendicular to the common normal ...
    assert np.max(np.abs(np.sum(n23 * c, axis=1))) < 1e-8
    # ... and intersects it: (x23 - foot) . (c x n23) = 0
    cn = np.cross(c, n23)
    cn /= np.linalg.norm(cn, axis=1, keepdims=True)
    miss = np.abs(np.sum((x23 - foot) * cn, axis=1))
    assert np.all(miss <= 1e-8 * scale), np.max(miss / scale)
    # sanity: random lines in general do not have this property
    miss_random = np.abs(np.sum((np.roll(x23, 1, axis=0) - foot) * cn, axis=1))
    assert np.median(miss_random / scale) > 1e-3
