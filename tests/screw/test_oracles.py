"""Independent libraries agree with `workbench.screw` on random non-unit twists.

Conventions at the boundary (checked against the libraries' sources):

* workbench: twist (omega, v_P), angular part first, v_P the velocity of the body point at P.
* pytransform3d: exponential coordinates / twists ``[omega, v]`` with ``v`` the velocity of
  the body point at the origin (spatial twist). ``screw_axis_from_exponential_coordinates``
  normalizes to a unit screw axis and returns theta = |omega| (or |v| for a translation);
  ``screw_parameters_from_screw_axis`` returns (q, s, h) with q the axis point orthogonal to s
  (closest to the origin) and the pitch h = s.v for the unit axis, inf for a translation.
  ``adjoint_from_transform(A2B)`` maps ``[omega; v]`` from frame A to frame B.
* spatialmath ``Twist3``: order ``[v, omega]`` (moment first), same ``v`` (origin velocity);
  ``.pitch = w.v/|w|^2``, ``.pole = w x v/|w|^2``, ``.line()`` a Plucker line with ``.pp``
  (point closest to the origin) and ``.uw`` (unit direction).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.screw import axis_from_twist, relative_axis, relative_axis_from_twists

pt = pytest.importorskip("pytransform3d.transformations")
pr = pytest.importorskip("pytransform3d.rotations")
sm = pytest.importorskip("spatialmath")


def _vec(rng, n):
    x = rng.normal(size=(n, 3))
    return x / np.linalg.norm(x, axis=1, keepdims=True) * 10.0 ** rng.uniform(-2, 2, (n, 1))


def _random_twists(seed, n):
    rng = np.random.default_rng(seed)
    w, v_o, p = _vec(rng, n), _vec(rng, n), _vec(rng, n)
    v_p = v_o + np.cross(w, p)  # workbench takes the velocity of the body point at P
    return w, v_o, p, v_p


def _close(ax_k, q, s, h, mag, *, rtol=1e-10):
    scale = max(np.linalg.norm(q), abs(h), 1e-300)
    assert np.linalg.norm(ax_k.direction - s) <= rtol, (ax_k.direction, s)
    assert np.linalg.norm(ax_k.point - q) <= rtol * scale, (ax_k.point, q)
    assert abs(ax_k.pitch - h) <= rtol * scale, (ax_k.pitch, h)
    assert abs(ax_k.magnitude - mag) <= rtol * mag


# --------------------------------------------------------------------------- pytransform3d
@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1))
def test_pytransform3d_screw_parameters_of_non_unit_twists(seed):
    w, v_o, p, v_p = _random_twists(seed, 300)
    ax = axis_from_twist(w, v_p, p)
    for k in range(len(w)):
        screw, theta = pt.screw_axis_from_exponential_coordinates(np.r_[w[k], v_o[k]])
        q, s, h = pt.screw_parameters_from_screw_axis(screw)
        _close(ax[k], q, s, h, theta)


def test_pytransform3d_pure_translation():
    rng = np.random.default_rng(1)
    v, p = _vec(rng, 20), _vec(rng, 20)
    ax = axis_from_twist(np.zeros(3), v, p)
    for k in range(20):
        screw, theta = pt.screw_axis_from_exponential_coordinates(np.r_[0.0, 0.0, 0.0, v[k]])
        _, s, h = pt.screw_parameters_from_screw_axis(screw)
        assert np.isinf(h) and np.isinf(ax.pitch[k])
        np.testing.assert_allclose(ax.direction[k], s, atol=1e-15)
        np.testing.assert_allclose(ax.magnitude[k], theta, rtol=1e-15)


def test_pytransform3d_dual_quaternion_screw_of_random_transforms():
    """Displacement screw from the dual quaternion (a different algorithm) equals the axis of
    the twist that generates the displacement in unit time (exponential coordinates)."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        a2b = pt.transform_from(
            pr.random_matrix(rng), 10.0 ** rng.uniform(-2, 2) * rng.normal(size=3)
        )
        stheta = pt.exponential_coordinates_from_transform(a2b)
        q, s, h, theta = pt.screw_parameters_from_dual_quaternion(
            pt.dual_quaternion_from_transform(a2b)
        )
        ax = axis_from_twist(stheta[:3], stheta[3:])  # velocity of the point at the origin
        _close(ax, q, s, h, theta, rtol=1e-8)


def test_pytransform3d_adjoint_agrees_with_transform():
    rng = np.random.default_rng(3)
    w, v_o, p, v_p = _random_twists(3, 200)
    ax = axis_from_twist(w, v_p, p)
    for k in range(0, 200, 4):
        rot = pr.random_matrix(rng)
        t = _vec(rng, 1)[0]
        a2b = pt.transform_from(rot, t)
        tw_b = pt.adjoint_from_transform(a2b) @ np.r_[w[k], v_o[k]]
        screw, theta = pt.screw_axis_from_exponential_coordinates(tw_b)
        q, s, h = pt.screw_parameters_from_screw_axis(screw)
        _close(ax[k].transform(rot, t), q, s, h, theta, rtol=1e-9)


# --------------------------------------------------------------------------- spatialmath
@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1))
def test_spatialmath_twist3_pitch_pole_line(seed):
    w, v_o, p, v_p = _random_twists(seed, 300)
    ax = axis_from_twist(w, v_p, p)
    for k in range(len(w)):
        tw = sm.Twist3(np.r_[v_o[k], w[k]])  # spatialmath order [v, omega]
        np.testing.assert_allclose(tw.w, w[k])
        mag = np.linalg.norm(tw.w)
        _close(ax[k], tw.pole, tw.w / mag, tw.pitch, mag)
        # Twist3.line() is Line3(-v + pitch w, w), whose Plucker check uses an absolute
        # tolerance (fails for |v| ~ 1e4): the same construction without that check
        line = sm.Line3(-tw.v + tw.pitch * tw.w, tw.w, check=False)
        _close(ax[k], np.asarray(line.pp).ravel(), np.asarray(line.uw).ravel(), tw.pitch, mag)


def test_spatialmath_unit_revolute_scaled():
    rng = np.random.default_rng(4)
    for _ in range(100):
        a, q = _vec(rng, 1)[0], _vec(rng, 1)[0]
        pitch, rate = rng.normal(), 10.0 ** rng.uniform(-2, 2)
        unit = sm.Twist3.UnitRevolute(a, q, pitch)
        w, v_o = rate * unit.w, rate * unit.v
        ax = axis_from_twist(w, v_o)
        n = a / np.linalg.norm(a)
        closest = q - np.dot(q, n) * n
        _close(ax, closest, n, pitch, rate, rtol=1e-10)


@settings(max_examples=3)
@given(seed=st.integers(0, 2**32 - 1))
def test_spatialmath_relative_twist(seed):
    wi, voi, p, vpi = _random_twists(seed, 200)
    wj, voj, _, vpj = _random_twists(seed + 1, 200)
    vpj = voj + np.cross(wj, p)
    rel = relative_axis(axis_from_twist(wi, vpi, p), axis_from_twist(wj, vpj, p))
    direct = relative_axis_from_twists(wi, vpi, wj, vpj, p)
    for k in range(len(wi)):
        # Twist3 has no subtraction: the relative twist from the [v, omega] vectors
        tw = sm.Twist3(sm.Twist3(np.r_[voj[k], wj[k]]).S - sm.Twist3(np.r_[voi[k], wi[k]]).S)
        mag = np.linalg.norm(tw.w)
        kappa = (np.linalg.norm(wi[k]) + np.linalg.norm(wj[k])) / mag
        for got in (rel[k], direct[k]):
            _close(got, tw.pole, tw.w / mag, tw.pitch, mag, rtol=1e-9 * kappa)
