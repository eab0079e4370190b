"""Acceleration-level constraints: the closed-form bias γ = J̇x and the accelerations of a
configuration, against independent references.

* γ against the numerical time derivative of ``J(q(t)) x(t)`` along arbitrary analytic
  motions (the rows evaluated by :func:`workbench.motion.twist_constraints.jacobian_blocks`,
  another implementation), for one joint of every kind;
* the accelerations of the kinematic analysis against second differences of the exact
  closed-form positions of the four-bar and of the Evolution Door along their input
  (order 2, measured), with an input acceleration, and the rows satisfied to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest

import mechanisms
from mechanisms.door import evolution_door_pose
from mechanisms.planar import four_bar_points
from workbench.kinematics import analyze
from workbench.kinematics.accelerations import (
    configuration_accelerations,
)
from workbench.kinematics.rows import row_bias, row_residuals, row_table
from workbench.model import JOINT_KINDS, Body, Joint, Mechanism, Shape
from workbench.motion.twist_constraints import ConstraintRow, constraint_rows, jacobian_blocks


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def one_joint(kind: str) -> Mechanism:
    """Two bodies: a on a ball joint to the ground, b on a joint of ``kind`` to a."""
    rng = np.random.default_rng(sum(map(ord, kind)) + 7)
    axis = _unit(rng.normal(size=3))
    extra: dict = {}
    if kind == "universal":
        extra["axis2"] = _unit(np.cross(axis, rng.normal(size=3)))
    if kind == "helical":
        extra["lead"] = 0.037
    if kind == "generic":
        extra["locked"] = ["tx", "tz", "ry"]
    pa = np.array([[0.0, 0.0, 0.0], [0.4, 0.1, 0.0], [0.1, 0.3, 0.2]])
    pb = np.array([[0.5, 0.2, 0.1], [0.9, 0.3, 0.0], [0.6, 0.6, 0.3]])
    bodies = [
        Body("a", pa, shape=Shape.box([0.2, 0.1, 0.05], [0.5, 0.3, 0.2])),
        Body("b", pb, shape=Shape.box([0.75, 0.35, 0.2], [0.4, 0.3, 0.3])),
    ]
    joints = [
        Joint("S", "spherical", "ground", "a", [0.05, -0.1, 0.02]),
        Joint("K", kind, "a", "b", [0.45, 0.25, 0.15], axis, **extra),
    ]
    return Mechanism(bodies, joints, name=f"one {kind}")


def _exp(w: np.ndarray) -> np.ndarray:
    a = np.linalg.norm(w)
    if a == 0:
        return np.eye(3)
    k = w / a
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx


class Analytic:
    """Body motions R_b(t) = exp(t² c_b) exp(t w_b), p_b(t) polynomial, with derivatives."""

    def __init__(self, n_bodies: int, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.w0 = rng.normal(size=(n_bodies, 3))
        self.c = 0.5 * rng.normal(size=(n_bodies, 3))
        self.p = rng.normal(size=(n_bodies, 3, 3))  # p(t) = p0 + p1 t + p2 t²

    def rotation(self, t: float) -> np.ndarray:
        return np.array([_exp(t * t * c) @ _exp(t * w) for c, w in zip(self.c, self.w0,
                                                                         strict=True)])

    def state(self, t: float, com0: np.ndarray):
        rot = self.rotation(t)
        # ω = 2t c + exp(t² c) w  (spatial angular velocity of the product)
        w = np.array([2 * t * c + _exp(t * t * c) @ wb for c, wb in zip(self.c, self.w0,
                                                                         strict=True)])
        al = np.array([2 * c + np.cross(2 * t * c, _exp(t * t * c) @ wb)
                       for c, wb in zip(self.c, self.w0, strict=True)])
        pos = com0 + self.p[:, 0] + self.p[:, 1] * t + self.p[:, 2] * t * t
        vel = self.p[:, 1] + 2 * self.p[:, 2] * t
        acc = 2 * self.p[:, 2]
        return rot, pos, w, vel, al, acc


@pytest.mark.parametrize("kind", [*JOINT_KINDS, "generic"])
def test_bias_is_the_time_derivative_of_the_rows_along_any_motion(kind):
    mech = one_joint(kind)
    rows = constraint_rows(mech)
    joint = mech.joint("K")
    if joint.driven_component is not None:  # the drive row too
        rows = [ConstraintRow("K", joint.driven_component), *rows]
    com0 = np.array([b.center_of_mass for b in mech.bodies])
    motion = Analytic(2, seed=len(kind))
    t0, h = 0.3, 1e-4

    def rows_times_x(t: float) -> np.ndarray:
        rot, pos, w, v, _, _ = motion.state(t, com0)
        blocks = jacobian_blocks(mech, pos[None], rot[None], rows)
        return blocks.apply(np.concatenate([w, v], axis=-1)[None])[0]

    numerical = (rows_times_x(t0 + h) - rows_times_x(t0 - h)) / (2 * h)
    rot, pos, w, v, al, acc = motion.state(t0, com0)
    blocks = jacobian_blocks(mech, pos[None], rot[None], rows)
    table = row_table(mech, rows)
    gamma = row_bias(table, pos[None], rot[None], w[None], v[None])[0]
    closed = blocks.apply(np.concatenate([al, acc], axis=-1)[None])[0] + gamma
    np.testing.assert_allclose(closed, numerical, atol=1e-7 * (1 + np.abs(numerical).max()))


def _four_bar_state(theta: float):
    """Exact com positions (B, 3) and link angles (B,) of the default four-bar at θ."""
    a, b, c, d = four_bar_points(theta, 1.0, 0.4, 1.0, 0.8)
    links = [(a, b), (b, c), (d, c)]
    com = np.array([(p + q) / 2 for p, q in links])
    ang = np.array([np.arctan2(q[1] - p[1], q[0] - p[0]) for p, q in links])
    return com, ang


@pytest.mark.parametrize(("rate", "accel"), [(1.0, 0.0), (2.5, -3.0)])
def test_four_bar_accelerations_match_the_closed_form_loop_with_order_two(rate, accel):
    theta = 0.9
    mech = mechanisms.build("four_bar", crank_angle=theta)
    res = configuration_accelerations(analyze(mech), rate, accel)
    assert res.residual < 1e-12
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        (c0, a0), (cp, ap), (cm, am) = (_four_bar_state(theta + s) for s in (0.0, h, -h))
        d1c, d2c = (cp - cm) / (2 * h), (cp - 2 * c0 + cm) / h**2
        d1a, d2a = (ap - am) / (2 * h), (ap - 2 * a0 + am) / h**2
        ref_a = d2c * rate**2 + d1c * accel  # a = x'' q̇² + x' q̈
        ref_al = d2a * rate**2 + d1a * accel
        np.testing.assert_allclose(res.twists_com[:, 3:], d1c * rate, atol=1e-4)
        np.testing.assert_allclose(res.twists_com[:, 2], d1a * rate, atol=1e-4)
        errors.append(max(np.abs(res.accelerations_com[:, 3:] - ref_a).max(),
                          np.abs(res.accelerations_com[:, 2] - ref_al).max()))
        assert np.abs(res.accelerations_com[:, :2]).max() < 1e-12  # planar: α along z
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-5 * (1 + rate**2)
    assert np.all(orders > 1.8), (errors, orders)


def test_door_vertex_accelerations_match_the_exact_closure_with_order_two():
    theta = 0.6
    mech = mechanisms.build("evolution_door", opening=theta)
    res = configuration_accelerations(analyze(mech), 1.0, 0.0)
    assert res.residual < 1e-11
    com = np.array([b.center_of_mass for b in mech.bodies])
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        poses = [evolution_door_pose(theta + s) for s in (0.0, h, -h)]
        worst = 0.0
        for b, body in enumerate(mech.bodies):
            x0, xp, xm = (p[body.name] for p in poses)
            np.testing.assert_allclose(x0, body.points[:3], atol=1e-12)
            w, v = res.twists_com[b, :3], res.twists_com[b, 3:]
            al, acc = res.accelerations_com[b, :3], res.accelerations_com[b, 3:]
            r = x0 - com[b]
            vel = v + np.cross(w, r)
            np.testing.assert_allclose(vel, (xp - xm) / (2 * h), atol=1e-4)
            a_pts = acc + np.cross(al, r) + np.cross(w, np.cross(w, r))
            worst = max(worst, np.abs(a_pts - (xp - 2 * x0 + xm) / h**2).max())
        errors.append(worst)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-4
    assert np.all(orders > 1.8), (errors, orders)


@pytest.mark.parametrize("kind", [*JOINT_KINDS, "generic"])
def test_rows_are_the_time_derivatives_of_the_position_functions_along_any_motion(kind):
    """d g / dt = J x + (ω_p × p_i) · (d − d_f) for every locked row, off the joint's
    manifold too (a random motion of both bodies; the last term is the locked separation
    the translation rows leave out, computed here from the poses). The helix's turn part
    holds only on the joint's motion, so helix rows are left out here."""
    mech = one_joint(kind)
    rows = [r for r in constraint_rows(mech) if r.component != 6]
    table = row_table(mech, rows)
    com0 = np.array([b.center_of_mass for b in mech.bodies])
    motion = Analytic(2, seed=3 + len(kind))
    t0 = 0.4
    joint = mech.joint("K")
    frame = np.asarray(joint.frame)
    arm_c = np.asarray(joint.point) - com0[1]
    arm_p = np.asarray(joint.point) - com0[0]

    def g(t: float) -> np.ndarray:
        rot, pos, *_ = motion.state(t, com0)
        return row_residuals(table, pos[None], rot[None])[0]

    rot, pos, w, v, _, _ = motion.state(t0, com0)
    want = jacobian_blocks(mech, pos[None], rot[None], rows).apply(
        np.concatenate([w, v], axis=-1)[None])[0]
    d = (pos[1] + rot[1] @ arm_c) - (pos[0] + rot[0] @ arm_p)
    cols = rot[0] @ frame  # parent-carried frame (joint K: parent a = body 0)
    free = [c for c in range(3) if c not in joint.locked_components]
    d_locked = d - sum((cols[:, c] @ d) * cols[:, c] for c in free)
    for i, row in enumerate(rows):
        if row.joint == "K" and row.component < 3:
            want[i] += np.cross(w[0], cols[:, row.component]) @ d_locked
    errors = []
    for h in (1e-2, 5e-3):
        numerical = (g(t0 + h) - g(t0 - h)) / (2 * h)
        errors.append(np.abs(numerical - want).max())
    assert errors[1] < 1e-3 * (1 + np.abs(want).max())
    order = np.log2(errors[0] / errors[1])
    assert order > 1.8, (errors, order)
