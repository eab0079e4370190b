"""Closed-form rates of the screw axis against independent references.

References: numerical differentiation of the axis series of analytic motions (central
differences, order 2 measured), the rest of a constant-twist screw motion, a change of
frame, and the planar formulas (Euler–Savary, inflection circle) against the curvature of
analytic point paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench import screw


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class Motion:
    """An analytic rigid motion: R(t) = Rz(φ) Ry(θ), reference point p(t), all derivatives.

    ``k`` selects one of a few parameter sets (spatial, non-trivial).
    """

    def __init__(self, k: int = 0) -> None:
        self.c = [(0.7, 0.3, 0.4, 1.3, 0.2, 1.0), (-0.5, 0.8, 0.9, 0.7, -0.3, 0.6),
                  (1.1, -0.2, 0.3, 2.1, 0.5, 1.4)][k]

    def angles(self, t: float):
        a, b, c, f, d, _ = self.c
        phi, dphi, ddphi = a * t + b * t * t, a + 2 * b * t, 2 * b
        th, dth, ddth = c * np.sin(f * t) + d, c * f * np.cos(f * t), -c * f * f * np.sin(f * t)
        return phi, dphi, ddphi, th, dth, ddth

    def rotation(self, t: float) -> np.ndarray:
        phi, _, _, th, _, _ = self.angles(t)
        return _rz(phi) @ _ry(th)

    def omega_alpha(self, t: float):
        phi, dphi, ddphi, th, dth, ddth = self.angles(t)
        z = np.array([0.0, 0.0, 1.0])
        y = _rz(phi) @ np.array([0.0, 1.0, 0.0])
        w = dphi * z + dth * y
        al = ddphi * z + ddth * y + dth * dphi * np.cross(z, y)
        return w, al

    def point(self, t: float):
        s = self.c[5]
        p = np.array([np.cos(s * t), 0.5 * t * t - 0.3, 0.4 * np.sin(2 * s * t)])
        v = np.array([-s * np.sin(s * t), t, 0.8 * s * np.cos(2 * s * t)])
        a = np.array([-s * s * np.cos(s * t), 1.0, -1.6 * s * s * np.sin(2 * s * t)])
        return p, v, a

    def state(self, t: float):
        w, al = self.omega_alpha(t)
        p, v, a = self.point(t)
        return w, v, al, a, p


def _axis(motion: Motion, t: float) -> screw.ScrewAxis:
    w, v, _, _, p = motion.state(t)
    return screw.axis_from_twist(w, v, p)


def _numerical(series, t: float, h: float):
    """Central differences of direction, point, pitch of an axis series at t."""
    a, b = series(t - h), series(t + h)
    return ((b.direction - a.direction) / (2 * h), (b.point - a.point) / (2 * h),
            (b.pitch - a.pitch) / (2 * h))


@pytest.mark.parametrize("k", [0, 1, 2])
def test_rates_match_numerical_differentiation_of_the_axis_with_order_two(k):
    motion = Motion(k)
    t = 0.37
    rate = screw.axis_rate(*motion.state(t))
    errors = []
    for h in (1e-2, 5e-3, 2.5e-3):
        nd, xd, hd = _numerical(lambda s: _axis(motion, s), t, h)
        errors.append(max(np.abs(nd - rate.direction_rate).max(),
                          np.abs(xd - rate.point_velocity).max(), abs(hd - rate.pitch_rate)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3
    assert np.all(orders > 1.8), (errors, orders)


def test_magnitude_rate_is_the_derivative_of_the_rotation_rate():
    motion = Motion(1)
    t, h = 0.2, 1e-5
    rate = screw.axis_rate(*motion.state(t))
    num = (_axis(motion, t + h).magnitude - _axis(motion, t - h).magnitude) / (2 * h)
    assert abs(num - rate.magnitude_rate) < 1e-8


def test_a_screw_motion_of_constant_twist_has_a_constant_axis():
    rng = np.random.default_rng(3)
    w = rng.normal(size=(50, 3))
    p = rng.normal(size=(50, 3)) * 2
    v = rng.normal(size=(50, 3))
    # constant spatial twist: α = 0 and the body point at P accelerates with ω × v_P
    rate = screw.axis_rate(w, v, np.zeros(3), np.cross(w, v), p)
    assert rate.defined.all()
    for field in (rate.direction_rate, rate.point_velocity, rate.pitch_rate):
        assert np.abs(field).max() < 1e-13
    np.testing.assert_allclose(rate.magnitude_rate, 0.0, atol=1e-14)


def _rotation(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q)
    a, b, c, d = q
    return np.array([
        [a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
        [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
        [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d]])


vec = st.lists(st.floats(-3, 3), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60)
@given(w=vec, v=vec, al=vec, a=vec, p=vec, q=st.lists(st.floats(-1, 1), min_size=4,
                                                       max_size=4).map(np.array), d=vec)
def test_rates_are_invariant_under_a_change_of_frame(w, v, al, a, p, q, d):
    if np.linalg.norm(w) < 1e-2 or np.linalg.norm(q) < 1e-2:
        return
    rot = _rotation(q)
    r1 = screw.axis_rate(w, v, al, a, p)
    r2 = screw.axis_rate(rot @ w, rot @ v, rot @ al, rot @ a, rot @ p + d)
    scale = 1.0 + np.abs(np.concatenate([w, v, al, a, p, d])).max() ** 3 / np.linalg.norm(w) ** 3
    np.testing.assert_allclose(r2.direction_rate, rot @ r1.direction_rate, atol=1e-11 * scale)
    np.testing.assert_allclose(r2.pitch_rate, r1.pitch_rate, atol=1e-11 * scale)
    np.testing.assert_allclose(r2.magnitude_rate, r1.magnitude_rate, atol=1e-11 * scale)
    # the motion of the line itself: its normal velocity at the same geometric points
    ys = r1.axis.point + np.outer([-1.0, 0.0, 2.5], r1.axis.direction)
    w1 = r1.normal_velocity(ys)
    w2 = r2.normal_velocity(ys @ rot.T + d)
    np.testing.assert_allclose(w2, w1 @ rot.T, atol=1e-10 * scale)


def test_relative_rates_with_the_ground_are_the_body_rates():
    motion = Motion(0)
    w, v, al, a, p = motion.state(0.3)
    z = np.zeros(3)
    rel = screw.relative_axis_rate(z, z, z, z, z, w, v, al, a, p)
    body = screw.axis_rate(w, v, al, a, p)
    for f in ("direction_rate", "point_velocity", "pitch_rate", "magnitude_rate"):
        np.testing.assert_allclose(getattr(rel, f), getattr(body, f), atol=1e-14)


def _relative_in_frame_of_i(mi: Motion, mj: Motion, t0: float, t: float) -> screw.ScrewAxis:
    """Relative axis of j w.r.t. i at t, in body i's frame frozen at t0 (= global at t0)."""
    wi, vi, _, _, pi = mi.state(t)
    wj, vj, _, _, pj = mj.state(t)
    # relative twist at pj: v_i at pj is vi + wi × (pj − pi)
    axis = screw.axis_from_twist(wj - wi, vj - vi - np.cross(wi, pj - pi), pj)
    g = mi.rotation(t0) @ mi.rotation(t).T
    p_t0 = mi.point(t0)[0]
    return axis.transform(g, p_t0 - g @ pi)


def test_relative_rates_are_the_derivatives_seen_from_body_i_with_order_two():
    mi, mj = Motion(1), Motion(2)
    t0 = 0.41
    wi, vi, ai, acci, pi = mi.state(t0)
    wj, vj, aj, accj, pj = mj.state(t0)
    rate = screw.relative_axis_rate(wi, vi, ai, acci, pi, wj, vj, aj, accj, pj)
    errors = []
    for h in (1e-2, 5e-3, 2.5e-3):
        nd, xd, hd = _numerical(lambda s: _relative_in_frame_of_i(mi, mj, t0, s), t0, h)
        errors.append(max(np.abs(nd - rate.direction_rate).max(),
                          np.abs(xd - rate.point_velocity).max(), abs(hd - rate.pitch_rate)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3
    assert np.all(orders > 1.8), (errors, orders)


def test_rest_and_translation_have_zero_rates_and_no_nan():
    z = np.zeros(3)
    rate = screw.axis_rate(np.zeros((2, 3)), [[1.0, 0, 0], [0, 0, 0]], [[0, 0, 1.0], z],
                           [[0, 2.0, 0], z])
    assert not rate.defined.any()
    for f in (rate.direction_rate, rate.point_velocity, rate.pitch_rate):
        assert np.all(f == 0)
    inv = rate.axode()
    assert np.all(np.isfinite(inv.striction_point)) and np.all(inv.distribution_parameter == 0)


def test_ruling_invariants_of_a_hyperboloid_and_a_cone():
    # hyperboloid of one sheet x² + y² − z²/c² = r²: rulings c(t) = r(cos t, sin t, 0),
    # n = (−sin t, cos t, c)/√(1+c²); striction at the waist, δ = c r·(−1)... by the formula
    # of Pottmann & Wallner: δ = det(c', n, n')/|n'|² = r c (closed form below)
    r, c, t = 1.3, 0.7, 0.4
    k = np.sqrt(1 + c * c)
    n = np.array([-np.sin(t), np.cos(t), c]) / k
    nd = np.array([-np.cos(t), -np.sin(t), 0.0]) / k
    p = r * np.array([np.cos(t), np.sin(t), 0.0])
    pd = r * np.array([-np.sin(t), np.cos(t), 0.0])
    inv = screw.ruling_invariants(n, p, nd, pd)
    np.testing.assert_allclose(inv.striction_point, p, atol=1e-15)  # the waist circle
    np.testing.assert_allclose(inv.distribution_parameter, -r * c, rtol=1e-14)
    np.testing.assert_allclose(inv.central_tangent, np.cross(n, nd) / np.linalg.norm(nd),
                               atol=1e-15)
    # a cone with apex A: rulings through A, any point on them: striction A, δ = 0
    apex = np.array([0.2, -0.1, 0.5])
    inv = screw.ruling_invariants(n, apex + 2.0 * n, nd, 2.0 * nd)
    np.testing.assert_allclose(inv.striction_point, apex, atol=1e-14)
    assert abs(inv.distribution_parameter) < 1e-15
    # parallel rulings: a cylinder, defined and finite
    inv = screw.ruling_invariants(n, p, np.zeros(3), pd, cylinder_tol=1e-12)
    assert inv.cylindrical and inv.distribution_parameter == 0
    np.testing.assert_allclose(inv.striction_point, p)


def _planar(t: float):
    """A planar motion in z = 0.2: rotation angle φ(t), reference point p(t)."""
    phi, dphi, ddphi = 0.9 * t + 0.4 * t * t, 0.9 + 0.8 * t, 0.8
    p = np.array([0.3 * t * t + 0.1, np.sin(t), 0.2])
    v = np.array([0.6 * t, np.cos(t), 0.0])
    a = np.array([0.6, -np.sin(t), 0.0])
    z = np.array([0.0, 0.0, 1.0])
    return phi, dphi * z, ddphi * z, p, v, a


def test_euler_savary_matches_the_osculating_circle_of_analytic_point_paths():
    t = 0.8
    _, w, al, p, v, a = _planar(t)
    rate = screw.axis_rate(w, v, al, a, p)
    n = rate.axis.direction
    pole = rate.axis.point + (p - rate.axis.point) @ n * n
    wpole, d = screw.inflection_circle(n, pole, rate.normal_velocity(pole), rate.omega_norm)
    arms = np.array([[0.5, 0.1, 0.0], [-0.3, 0.7, 0.0], [1.2, -0.4, 0.0]])
    ys = p + arms
    centres, curv = screw.euler_savary(n, pole, d, ys)
    # independent: velocity and acceleration of each point from the rigid-body formulas
    vy = v + np.cross(w, arms)
    ay = a + np.cross(al, arms) + np.cross(w, np.cross(w, arms))
    ref, kref = screw.path_curvature(ys, vy, ay)
    np.testing.assert_allclose(centres, ref, atol=1e-12)
    np.testing.assert_allclose(curv, kref, rtol=1e-12)
    # a point on the inflection circle has a straight path there
    on = pole + 0.5 * d + 0.5 * np.linalg.norm(d) * np.cross(n, d) / np.linalg.norm(d)
    c_on, k_on = screw.euler_savary(n, pole, d, on[None])
    assert k_on[0] == 0 and np.all(np.isinf(c_on))
    arm = on - p
    _, k_ref = screw.path_curvature(on, v + np.cross(w, arm),
                                    a + np.cross(al, arm) + np.cross(w, np.cross(w, arm)),
                                    rtol=1e-9)
    assert k_ref == 0
    # the inflection pole's acceleration is tangential (α × d)
    arm = wpole - p
    acc_w = a + np.cross(al, arm) + np.cross(w, np.cross(w, arm))
    np.testing.assert_allclose(acc_w, np.cross(al, d), atol=1e-12)


def test_path_curvature_of_a_helix():
    # helix (R cos t, R sin t, c t): curvature R/(R² + c²), centre on the axis side
    rr, c, t = 0.8, 0.3, 0.6
    y = np.array([rr * np.cos(t), rr * np.sin(t), c * t])
    v = np.array([-rr * np.sin(t), rr * np.cos(t), c])
    a = np.array([-rr * np.cos(t), -rr * np.sin(t), 0.0])
    centre, k = screw.path_curvature(y, v, a)
    np.testing.assert_allclose(k, rr / (rr * rr + c * c), rtol=1e-14)
    radius = (rr * rr + c * c) / rr
    np.testing.assert_allclose(centre, y - radius * np.array([np.cos(t), np.sin(t), 0.0]),
                               atol=1e-14)
