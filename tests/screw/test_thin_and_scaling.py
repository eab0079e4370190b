"""Thin point triangles and extreme scales (issue 14): never a silently wrong axis.

* **Thin triangles**: eq. 3 from three points whose triangle has a smallest-angle sine s
  from 1 down to 1e-12, random orientations, sizes and twists. Every accepted triangle gives
  the twist within 1e-8 of the data's scale; below ``COLLINEAR_TOL`` the points are refused
  (``ScrewInputError`` naming them and the sine). The reference is the generating twist.
* **Scaling**: |ω| and |v| over 1e-300..1e300 (and lengths over 1e-100..1e100) for the
  point-velocity route, the relative twists and the relative axes; pairs with an axis up to
  1e16 away. The reference is the exact relative twist of the very float inputs, in rational
  arithmetic (``fractions.Fraction``), never the code's own output.
* **Bodies**: ``Body`` refuses a triangle thinner than ``MIN_POINT_SINE`` naming the body and
  the sine; the pendulum of the issue never reaches a wrong axis through ``analyze``.

The counts of cases, wrong axes (must be 0) and refusals are kept in ``COUNTS`` and printed
by the last test (``pytest -s``).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import MechanismError, ScrewInputError
from workbench.screw import (
    ScrewAxis,
    angular_velocity_from_point_velocities,
    axis_from_point_velocities,
    axis_from_twist,
    relative_axis,
    relative_axis_from_twists,
)
from workbench.screw.body import COLLINEAR_TOL, THIN_TRIANGLE

#: Largest accepted error, relative to the data's scale.
TOL = 1e-8

COUNTS = {"thin": 0, "thin_refused": 0, "scaling": 0, "scaling_refused": 0, "wrong": 0}


# --------------------------------------------------------------------------- helpers
def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def _sine(x: np.ndarray) -> float:
    """Smallest-angle sine of a triangle (rows of x), by the law of sines, in Fractions."""
    p = [[Fraction(float(c)) for c in row] for row in x]
    a = [p[1][i] - p[0][i] for i in range(3)]
    b = [p[2][i] - p[0][i] for i in range(3)]
    c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    sides = sorted(float(sum(v * v for v in e)) ** 0.5 for e in (a, b, [b[i] - a[i] for i in
                                                                         range(3)]))
    return float(sum(v * v for v in c)) ** 0.5 / (sides[1] * sides[2]) if sides[1] else 0.0


def _thin_triangle(rng: np.random.Generator, s: float) -> np.ndarray:
    """A triangle with smallest-angle sine about s, of a random kind, pose and size."""
    kind = int(rng.integers(4))
    t = rng.uniform(-2.0, 2.0)
    if kind == 0:  # a sliver: third point near the line of the first two
        base = [[0, 0, 0], [1, 0, 0], [t, s * (abs(t) + 1), 0]]
    elif kind == 1:  # a needle: the third point next to the first
        base = [[0, 0, 0], [1, 0, 0], [s * rng.uniform(0.5, 1), s * rng.uniform(0.5, 1), 0]]
    elif kind == 2:  # the first point between the others
        base = [[0, 0, 0], [-1, 0, 0], [1 + t * t, s * (abs(t) + 1), 0]]
    else:  # the second point next to the first
        base = [[0, 0, 0], [s, s * rng.uniform(0.5, 1), 0], [1, 0, 0]]
    length = 10.0 ** rng.uniform(-2, 2)
    centre = rng.normal(size=3) * length * 3
    return (np.array(base, dtype=float) * length) @ _rotation(rng).T + centre


def _twist_error(axes: ScrewAxis, x: np.ndarray, omega, v1, u: np.ndarray) -> float:
    """max(|δψ|·L, |δv(X_1)|) / max|u_k|: the twist's error relative to the data's scale.

    ``omega``, ``v1``: the reference twist (Fractions or floats), v1 at X_1 (any scale: the
    comparison is made in rational arithmetic).
    """
    rate = Fraction(float(axes.magnitude))
    d = [Fraction(float(c)) for c in axes.direction]
    p = [Fraction(float(c)) for c in axes.point]
    x1 = [Fraction(float(c)) for c in x[0]]
    if axes.is_translation:
        w = [Fraction(0)] * 3
        v = [rate * c for c in d]
    elif axes.is_rest:
        w = [Fraction(0)] * 3
        v = [Fraction(0)] * 3
    else:
        h = Fraction(float(axes.pitch))
        w = [rate * c for c in d]
        r = [x1[i] - p[i] for i in range(3)]
        v = [w[1] * r[2] - w[2] * r[1] + h * w[0], w[2] * r[0] - w[0] * r[2] + h * w[1],
             w[0] * r[1] - w[1] * r[0] + h * w[2]]
    edges = [[Fraction(float(x[k][i])) - x1[i] for i in range(3)] for k in (1, 2)]
    length = max(max(abs(c) for c in e) for e in edges)
    scale = max(abs(Fraction(float(c))) for c in u.ravel())
    dw = max(abs(w[i] - Fraction(omega[i])) for i in range(3))
    dv = max(abs(v[i] - Fraction(v1[i])) for i in range(3))
    return float(max(dw * length, dv) / scale)


def _exact_twist(axis: ScrewAxis, k: int) -> tuple[list[Fraction], list[Fraction]]:
    """(ψ, v(O)) of sample k of an axis batch, exactly, from its float fields."""
    n = [Fraction(float(c)) for c in axis.direction[k]]
    m = Fraction(float(axis.magnitude[k]))
    if axis.is_rest[k]:
        return [Fraction(0)] * 3, [Fraction(0)] * 3
    if axis.is_translation[k]:
        return [Fraction(0)] * 3, [m * c for c in n]
    x = [Fraction(float(c)) for c in axis.point[k]]
    h = Fraction(float(axis.pitch[k]))
    c = [n[1] * x[2] - n[2] * x[1], n[2] * x[0] - n[0] * x[2], n[0] * x[1] - n[1] * x[0]]
    return [m * e for e in n], [m * (h * n[i] - c[i]) for i in range(3)]


def _exact_axis(w: list[Fraction], v: list[Fraction]) -> tuple[np.ndarray, Fraction, Fraction]:
    """Direction (float), closest point and pitch (Fractions) of the twist (w, v(O))."""
    ww = sum(c * c for c in w)
    x = [(w[1] * v[2] - w[2] * v[1]) / ww, (w[2] * v[0] - w[0] * v[2]) / ww,
         (w[0] * v[1] - w[1] * v[0]) / ww]
    h = sum(w[i] * v[i] for i in range(3)) / ww
    big = max(abs(c) for c in w)
    d = np.array([float(c / big) for c in w])
    return d / np.linalg.norm(d), x, h


def _axis_wrong(axes: ScrewAxis, k: int, w, v, kappa: float, length: Fraction) -> str:
    """'' when sample k of ``axes`` is the ISA of the exact twist (w, v(O)) within TOL, else
    what is wrong. ``kappa``: conditioning of the rate; ``length``: the data's length scale.
    """
    fields = (axes.direction[k], axes.point[k], axes.pitch[k], axes.magnitude[k])
    try:
        ScrewAxis(*fields)  # the result is an axis its own constructor accepts
    except ScrewInputError as exc:
        return f"invalid axis: {exc}"
    if not axes.is_rotation[k]:
        return "not a rotation"
    n, x, h = _exact_axis(w, v)
    ang = float(np.arctan2(np.linalg.norm(np.cross(axes.direction[k], n)),
                           axes.direction[k] @ n))
    if ang > TOL * kappa:
        return f"direction {ang:.3g} rad off"
    scale = max(max(abs(c) for c in x), abs(h), length)
    dp = max(abs(Fraction(float(axes.point[k][i])) - x[i]) for i in range(3))
    if dp > Fraction(TOL * kappa) * scale:
        return f"point {float(dp / scale):.3g} relative off"
    if abs(Fraction(float(axes.pitch[k])) - h) > Fraction(TOL * kappa) * scale:
        return "pitch off"
    rate = sum(c * c for c in w)
    mag = Fraction(float(axes.magnitude[k]))
    if abs(mag * mag - rate) > Fraction(2 * TOL * kappa) * rate:
        return "magnitude off"
    return ""


# --------------------------------------------------------------------------- thin triangles
@settings(max_examples=100)
@given(seed=st.integers(0, 2**32 - 1), log_s=st.floats(-12.0, 0.0))
def test_thin_triangles_give_the_axis_or_a_refusal(seed, log_s):
    rng = np.random.default_rng(seed)
    for _ in range(10):
        x = _thin_triangle(rng, 10.0**log_s)
        length = float(np.abs(x[1:] - x[0]).max())
        omega = rng.normal(size=3) * 10.0 ** rng.uniform(-2, 2)
        v0 = rng.normal(size=3) * np.linalg.norm(omega) * length
        u = v0 + np.cross(omega, x)  # rounded once: the data's own error
        # the exact velocity at X_1 of the generating twist
        w_f = [Fraction(float(c)) for c in omega]
        x1 = [Fraction(float(c)) for c in x[0]]
        v0f = [Fraction(float(c)) for c in v0]
        v1 = [v0f[0] + w_f[1] * x1[2] - w_f[2] * x1[1], v0f[1] + w_f[2] * x1[0] - w_f[0] * x1[2],
              v0f[2] + w_f[0] * x1[1] - w_f[1] * x1[0]]
        s = _sine(x)
        COUNTS["thin"] += 1
        try:
            axes = axis_from_point_velocities(x, u)
        except ScrewInputError as exc:
            COUNTS["thin_refused"] += 1
            assert str(exc).startswith("points:") and "smallest angle sine" in str(exc)
            assert s < 1.01 * COLLINEAR_TOL, f"refused a triangle of sine {s:.3g}"
            with pytest.raises(ScrewInputError, match="^points.*collinear"):
                angular_velocity_from_point_velocities(x, u)
            continue
        assert s > 0.99 * COLLINEAR_TOL, f"accepted a triangle of sine {s:.3g}"
        err = _twist_error(axes, x, w_f, v1, u)
        if err > TOL:
            COUNTS["wrong"] += 1
        assert err <= TOL, f"sine {s:.3g}: twist {err:.3g} relative off"
        # the literal T·R·u (pseudo-inverse for thin triangles) agrees
        w_lit = angular_velocity_from_point_velocities(x, u)
        dw = max(abs(Fraction(float(w_lit[i])) - w_f[i]) for i in range(3))
        scale = Fraction(float(np.abs(u).max())) / Fraction(length)
        assert float(dw / scale) <= TOL


def test_the_issue_triangles_are_refused_and_well_shaped_ones_keep_eq_3():
    x = np.array([[0.0, 0, 0], [1, 0, 0], [2, 1e-8, 0]])
    u = np.cross([0.0, 0.0, 1.0], x)
    with pytest.raises(ScrewInputError, match=r"^points.*smallest angle sine 5e-09 < 1e-06"):
        axis_from_point_velocities(x, u)
    with pytest.raises(ScrewInputError, match=r"^points.*sine.*batch index \(1,\)"):
        axis_from_point_velocities(np.stack([np.eye(3), x]), np.stack([u, u]))
    # a needle the old test (the angle at X_1 only) let through
    needle = np.array([[0.0, 0, 0], [1, 0, 0], [1e-9, 1e-9, 0]])
    with pytest.raises(ScrewInputError, match="^points.*collinear"):
        axis_from_point_velocities(needle, np.cross([1.0, 0.0, 0.0], needle))
    # the switch: a thin but accepted triangle is exact to rounding level
    thin = np.array([[0.0, 0, 0], [1, 0, 0], [2, 1e-5, 0]])
    w = np.array([1.0, 0.2, -0.3])
    ax = axis_from_point_velocities(thin, np.cross(w, thin))
    np.testing.assert_allclose(ax.magnitude * ax.direction, w, rtol=0, atol=1e-10)
    assert COLLINEAR_TOL < 1e-5 < THIN_TRIANGLE


@settings(max_examples=10)
@given(seed=st.integers(0, 2**32 - 1))
def test_thin_and_scaled_samples_with_out_are_bit_identical(seed):
    rng = np.random.default_rng(seed)
    n = 40
    x = np.stack([_thin_triangle(rng, 10.0 ** rng.uniform(-4.5, 0)) for _ in range(n)])
    w = rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-200, 200, size=(n, 1))
    u = np.cross(w[:, None, :], x) + rng.normal(size=(n, 1, 3)) * np.abs(w).max(
        axis=1)[:, None, None]
    out = (np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n))
    got = axis_from_point_velocities(x, u, out=out)
    plain = axis_from_point_velocities(x, u)
    for a, b in zip((got.direction, got.point, got.pitch, got.magnitude),
                    (plain.direction, plain.point, plain.pitch, plain.magnitude), strict=True):
        assert a.tobytes() == b.tobytes()


# --------------------------------------------------------------------------- scaling
@settings(max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), log_u=st.floats(-300.0, 300.0),
       log_l=st.floats(-100.0, 100.0))
def test_point_velocity_route_over_the_float_range(seed, log_u, log_l):
    rng = np.random.default_rng(seed)
    log_u = float(np.clip(log_u, log_l - 300.0, log_l + 300.0))  # |ψ| = |u|/L representable
    for _ in range(5):
        x0 = _thin_triangle(rng, 10.0 ** rng.uniform(-3, 0))
        omega0 = rng.normal(size=3)
        v0 = rng.normal(size=3) * float(np.abs(x0).max())
        x = x0 * 10.0**log_l
        su, sl = 10.0**log_u, 10.0**log_l
        # u = su (v0 + ω0 × X/sl): the field of ψ = ω0 su/sl and v(O) = su v0, rounded once
        u = su * (v0 + np.cross(omega0, x0))
        xf = [[Fraction(float(c)) for c in row] for row in x]
        x0f = [[Fraction(float(c)) for c in row] for row in x0]
        ratio = Fraction(su) / Fraction(sl)
        w_f = [Fraction(float(c)) * ratio for c in omega0]
        # v at X_1 of the exact field through the generating (unrounded) points x0
        v1 = [Fraction(su) * (Fraction(float(v0[0])) + Fraction(float(omega0[1])) * x0f[0][2]
                              - Fraction(float(omega0[2])) * x0f[0][1]),
              Fraction(su) * (Fraction(float(v0[1])) + Fraction(float(omega0[2])) * x0f[0][0]
                              - Fraction(float(omega0[0])) * x0f[0][2]),
              Fraction(su) * (Fraction(float(v0[2])) + Fraction(float(omega0[0])) * x0f[0][1]
                              - Fraction(float(omega0[1])) * x0f[0][0])]
        # the rounded points x differ from sl·x0 by rounding: move v1 to the rounded X_1
        d1 = [xf[0][i] - Fraction(sl) * x0f[0][i] for i in range(3)]
        v1 = [v1[0] + w_f[1] * d1[2] - w_f[2] * d1[1], v1[1] + w_f[2] * d1[0] - w_f[0] * d1[2],
              v1[2] + w_f[0] * d1[1] - w_f[1] * d1[0]]
        COUNTS["scaling"] += 1
        axes = axis_from_point_velocities(x, u)
        assert axes.is_rotation and np.isfinite(axes.magnitude) and axes.magnitude > 0
        ScrewAxis(axes.direction, axes.point, axes.pitch, axes.magnitude)
        err = _twist_error(axes, x, w_f, v1, u)
        if err > TOL:
            COUNTS["wrong"] += 1
        assert err <= TOL, f"|u| 1e{log_u:.0f}, L 1e{log_l:.0f}: {err:.3g} relative off"


def test_point_velocities_beyond_1e155_are_not_rest():
    x = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    u = np.array([1.0, 2, 3]) + np.cross([0.3, 0.5, 1.0], x)
    ref = axis_from_point_velocities(x, u)
    for s in (1e155, 1e160, 1e300, 1e-300):
        ax = axis_from_point_velocities(x, u * s)
        assert ax.is_rotation
        np.testing.assert_allclose(ax.direction, ref.direction, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ax.point, ref.point, rtol=0, atol=1e-15)
        assert ax.magnitude / s == pytest.approx(float(ref.magnitude), rel=1e-15)


def _pair_inputs(rng: np.random.Generator, log_w: float, log_l: float, log_d: float):
    """Twists (ω_i, v_i(P), ω_j, v_j(P), P): rates ~10^log_w, lengths ~10^log_l, and body i
    a slow rotation (rate / 10^log_d) whose axis lies ~10^log_d lengths away."""
    sw, sl, sd = 10.0**log_w, 10.0**log_l, 10.0**log_d
    wi = rng.normal(size=3) * sw / sd
    wj = rng.normal(size=3) * sw
    p = rng.normal(size=3) * sl
    vi = (rng.normal(size=3) * sw * sl) + np.cross(wi, p)  # |v_i| ~ |ω_j| L: the axis at ~sd L
    vj = rng.normal(size=3) * sw * sl + np.cross(wj, p)
    return wi, vi, wj, vj, p


@settings(max_examples=100)
@given(seed=st.integers(0, 2**32 - 1), log_w=st.floats(-290.0, 290.0),
       log_l=st.floats(-3.0, 3.0), log_d=st.floats(0.0, 16.0))
def test_relative_axes_over_the_float_range_and_far_axes(seed, log_w, log_l, log_d):
    rng = np.random.default_rng(seed)
    for _ in range(5):
        wi, vi, wj, vj, p = _pair_inputs(rng, log_w, log_l, log_d)
        ai = axis_from_twist(wi, vi, p)
        aj = axis_from_twist(wj, vj, p)
        batch_i, batch_j = ScrewAxis.stack([ai]), ScrewAxis.stack([aj])
        closed = relative_axis(batch_i, batch_j)
        # exact relative twist of the very input axes (closed form), and of the twists
        wi_f, vi_f = _exact_twist(batch_i, 0)
        wj_f, vj_f = _exact_twist(batch_j, 0)
        w = [wj_f[k] - wi_f[k] for k in range(3)]
        v = [vj_f[k] - vi_f[k] for k in range(3)]
        big = max(abs(c) for c in w)
        rate_scaled = float(sum((c / big) ** 2 for c in w)) ** 0.5
        kappa = float((sum(abs(c) for c in wi_f) + sum(abs(c) for c in wj_f)) / big) / \
            rate_scaled
        speed = max(max(abs(c) for c in vi_f), max(abs(c) for c in vj_f))
        length = speed / (big * Fraction(rate_scaled))  # V / |ψ|: the twist's own length
        COUNTS["scaling"] += 1
        what = _axis_wrong(closed, 0, w, v, kappa, length)
        COUNTS["wrong"] += bool(what)
        assert not what, f"relative_axis, |ω| 1e{log_w:.0f}, axis 1e{log_d:.0f} away: {what}"
        # the direct relative twist at P
        direct = relative_axis_from_twists(wi, vi, wj, vj, p).reshape(1)
        wf = [Fraction(float(wj[k])) - Fraction(float(wi[k])) for k in range(3)]
        pf = [Fraction(float(c)) for c in p]
        vp = [Fraction(float(vj[k])) - Fraction(float(vi[k])) for k in range(3)]
        vo = [vp[0] - (wf[1] * pf[2] - wf[2] * pf[1]), vp[1] - (wf[2] * pf[0] - wf[0] * pf[2]),
              vp[2] - (wf[0] * pf[1] - wf[1] * pf[0])]
        speed = max(max(abs(Fraction(float(c))) for c in vi), max(abs(Fraction(float(c)))
                                                                  for c in vj))
        length = max(speed / (big * Fraction(rate_scaled)), max(abs(c) for c in pf))
        COUNTS["scaling"] += 1
        what = _axis_wrong(direct, 0, wf, vo, kappa, length)
        COUNTS["wrong"] += bool(what)
        assert not what, f"relative_axis_from_twists, |ω| 1e{log_w:.0f}: {what}"


def test_the_issue_scaling_cases():
    w1, v1 = np.array([1.0, 0.2, 0.1]), np.array([0.0, 1, 0])
    w2, v2 = np.array([0.1, 1.0, 0.3]), np.array([1.0, 0, 0.5])
    ref = relative_axis(axis_from_twist(w1, v1), axis_from_twist(w2, v2))
    for s in (1e160, 2.2e160, 1e-180, 1e300, 1e-300):
        for got in (relative_axis(axis_from_twist(w1 * s, v1 * s), axis_from_twist(w2 * s, v2 * s)),
                    relative_axis_from_twists(w1 * s, v1 * s, w2 * s, v2 * s)):
            ScrewAxis(got.direction, got.point, got.pitch, got.magnitude)
            assert got.is_rotation
            np.testing.assert_allclose(got.direction, ref.direction, rtol=0, atol=1e-14)
            np.testing.assert_allclose(got.point, ref.point, rtol=0, atol=1e-14)
            assert float(got.magnitude) / s == pytest.approx(float(ref.magnitude), rel=1e-14)
    # a nearly translating body, its axis 1e12 and 1e16 away: the relative point keeps
    # its digits (the closed form lost them to 1e-5 and O(1))
    wj, vj = np.array([0.3, 1.0, 0.2]), np.array([0.5, 0.1, 2.0])
    for d in (1e12, 1e16):
        ai = axis_from_twist(np.array([0.0, 0.0, 1.0]) / d, np.array([1.0, 0.0, 0.0]))
        aj = axis_from_twist(wj, vj)
        got = relative_axis(ai, aj)
        twi, tvi = ai.twist_at(np.zeros(3))
        direct = relative_axis_from_twists(twi, tvi, wj, vj)
        np.testing.assert_allclose(got.point, direct.point, rtol=1e-14, atol=1e-15)


@settings(max_examples=10)
@given(seed=st.integers(0, 2**32 - 1))
def test_scaled_and_far_pairs_with_out_in_place_are_bit_identical(seed):
    rng = np.random.default_rng(seed)
    n = 30
    rows = [_pair_inputs(rng, rng.uniform(-250, 250), rng.uniform(-2, 2), rng.uniform(0, 14))
            for _ in range(n)]
    wi, vi, wj, vj, p = (np.array(c) for c in zip(*rows, strict=True))
    ai, aj = axis_from_twist(wi, vi, p), axis_from_twist(wj, vj, p)
    plain, branch = relative_axis(ai, aj, return_branch=True)
    assert {7} & set(branch.tolist())  # some take the far-axes twist route
    fields = [np.array(getattr(ai, f)) for f in ("direction", "point", "pitch", "magnitude")]
    inplace = ScrewAxis(*fields)
    got, got_branch = relative_axis(inplace, aj, return_branch=True,
                                    out=(*fields, np.empty(n, dtype=np.int8)))
    assert got.direction is fields[0]
    for f in ("direction", "point", "pitch", "magnitude"):
        assert getattr(got, f).tobytes() == getattr(plain, f).tobytes(), f
    np.testing.assert_array_equal(got_branch, branch)


# --------------------------------------------------------------------------- bodies
def test_body_refuses_thin_point_triangles_naming_the_body_and_the_sine():
    from workbench.model import Body
    from workbench.model.mechanism import MIN_POINT_SINE

    with pytest.raises(MechanismError, match=r"body 'link'.*collinear.*sine 5e-09 < 0\.0001"):
        Body("link", [(0, 0, 0), (1, 0, 0), (2, 1e-8, 0)])
    with pytest.raises(MechanismError, match=r"body 'needle'.*sine"):
        Body("needle", [(0, 0, 0), (1, 0, 0), (1e-6, 1e-6, 0)])
    Body("ok", [(0, 0, 0), (1, 0, 0), (2, 2.5 * MIN_POINT_SINE, 0)])
    assert MIN_POINT_SINE >= 100 * COLLINEAR_TOL


def _pendulum(points, pivot, axis):
    from workbench.model import Body, Joint, Mechanism

    return Mechanism([Body("link", points)], [Joint("A", "revolute", "ground", "link", pivot,
                                                    axis)], input="A")


def test_the_issue_pendulum_through_analyze(monkeypatch):
    from workbench.kinematics import analyze
    from workbench.model import mechanism

    pts = [(0.0, 0, 0), (1, 0, 0), (2, 1e-8, 0)]
    with pytest.raises(MechanismError, match="body 'link'.*sine"):
        _pendulum(pts, (0, 0, 0), (0, 0, 1))
    # past the model's check (monkeypatched), the screw core refuses: never a wrong axis
    monkeypatch.setattr(mechanism, "MIN_POINT_SINE", 0.0)
    with pytest.raises(ScrewInputError, match="^points.*sine"):
        analyze(_pendulum(pts, (0, 0, 0), (0, 0, 1))).body_axes()
    # thin triangles the core accepts, random poses: the joint axis within TOL
    rng = np.random.default_rng(14)
    for s in (2e-6, 1e-5, 1e-4, 1e-2):
        for _ in range(4):
            x = _thin_triangle(rng, s)
            pivot = x[0] + rng.normal(size=3)
            axis = rng.normal(size=3)
            axis /= np.linalg.norm(axis)
            COUNTS["thin"] += 1
            try:
                got = analyze(_pendulum(x, pivot, axis)).body_axes()["link"]
            except ScrewInputError:
                COUNTS["thin_refused"] += 1
                assert _sine(x) < 1.01 * COLLINEAR_TOL
                continue
            ang = float(np.arctan2(np.linalg.norm(np.cross(got.direction, axis)),
                                   abs(got.direction @ axis)))
            r = got.point - pivot
            dist = float(np.linalg.norm(r - (r @ axis) * axis))
            size = float(np.abs(x - x[0]).max())
            wrong = ang > TOL or dist > TOL * size
            COUNTS["wrong"] += wrong
            assert not wrong, f"sine {s:g}: {ang:.3g} rad, {dist / size:.3g} relative"


def test_zz_counts():
    """The tallies of this file (run last): every case checked, no wrong axis."""
    print(f"\nthin-triangle cases {COUNTS['thin']} (refused {COUNTS['thin_refused']}), "
          f"scaling cases {COUNTS['scaling']} (refused {COUNTS['scaling_refused']}), "
          f"wrong axes {COUNTS['wrong']}")
    assert COUNTS["wrong"] == 0
