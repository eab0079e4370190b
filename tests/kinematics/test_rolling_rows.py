"""The rolling disc's rows (forms ROLLING and CONTACT of :mod:`workbench.kinematics.rows`).

References, all written here and independent of the rows' code:

* the contact point of a disc (centre ``c``, unit axis ``w``, radius ``r``) on a plane of
  normal ``n`` as the projection of ``−n`` onto the disc's plane, normalised:
  ``C = c − r (n − (n·w) w) / |n − (n·w) w|`` (the rim point lowest along ``n``);
* the velocities of the bodies' material points at ``C`` from their twists;
* closed-form smooth motions ``R(t) = exp(t A) exp(t B) R0`` (angular velocity
  ``A + exp(t A) B``, angular acceleration ``A × exp(t A) B``), ``X(t) = X0 + t v0 +
  t² a0 / 2``, and central differences along them (Richardson-extrapolated) for the time
  derivatives of the position function and of ``J(q) x``;
* the kinematics of a wheel on an axle turning about a vertical axis (the wheel's spin is
  ``−L/r`` times the axle's turn).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from workbench.errors import MechanismError
from workbench.kinematics import analyze
from workbench.kinematics.accelerations import configuration_accelerations
from workbench.kinematics.rows import (
    CONTACT,
    ROLLING,
    ConstraintRow,
    free_rate_rows,
    jacobian_blocks,
    row_bias,
    row_blocks,
    row_residuals,
    row_table,
)
from workbench.model import GROUND, Body, Joint, Mechanism, mechanism_from_dict, mechanism_to_dict
from workbench.motion.twist_constraints import position_residual_parts

RADIUS = 0.35
CENTRE = np.array([0.3, -0.2, 0.9])
AXIS0 = np.array([0.8, 0.0, 0.6])  # the disc's axis at assembly, tilted against the normal
NORMAL0 = np.array([0.0, 0.0, 1.0])


def _body(name: str, com, size: float = 0.3) -> Body:
    com = np.asarray(com, dtype=float)
    points = np.array([com + [0.1, 0.02, -0.03], com + [0.0, size, 0.0], com + [0.0, 0.0, size]])
    return Body(name, points, mass=2.0, center_of_mass=com, inertia=np.diag([0.3, 0.2, 0.25]))


def _disc_mechanism(parent_moves: bool, locked=("tx", "ty", "tz")) -> Mechanism:
    """A disc (its centre of mass off its centre) rolling on the ground or on a plate."""
    disc = _body("disc", CENTRE + [0.05, -0.02, 0.01])
    bodies = [disc]
    parent = GROUND
    if parent_moves:
        bodies.append(_body("plate", [0.0, 0.4, -0.3], size=0.8))
        parent = "plate"
    joints = [Joint("roll", "rolling_disc", parent, "disc", CENTRE, axis=NORMAL0, axis2=AXIS0,
                    radius=RADIUS, locked=locked)]
    return Mechanism(bodies, joints, allow_free=True)


def _contact(centre, axis, normal):
    """The independent contact point (module docstring), batched over (..., 3)."""
    down = normal - np.sum(normal * axis, axis=-1, keepdims=True) * axis
    return centre - RADIUS * down / np.linalg.norm(down, axis=-1, keepdims=True)


def _skew_exp(vec: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(vec).as_matrix()


class Motion:
    """``R(t) = exp(t A) exp(t B) R0`` and ``X(t) = X0 + t v0 + t² a0 / 2`` per body."""

    def __init__(self, rng: np.random.Generator, x0: np.ndarray) -> None:
        # turning rates of order 0.5 rad/s: over the times used the disc stays tilted from
        # lying flat (where its contact point sweeps the rim ever faster)
        self.a, self.b = 0.5 * rng.normal(size=3), 0.5 * rng.normal(size=3)
        self.r0 = Rotation.random(random_state=rng).as_matrix()
        self.x0, self.v0, self.a0 = x0, rng.normal(size=3), rng.normal(size=3)

    def rotation(self, t):
        return _skew_exp(t * self.a) @ _skew_exp(t * self.b) @ self.r0

    def position(self, t):
        return self.x0 + t * self.v0 + 0.5 * t * t * self.a0

    def omega(self, t):
        return self.a + _skew_exp(t * self.a) @ self.b

    def velocity(self, t):
        return self.v0 + t * self.a0

    def alpha(self, t):
        return np.cross(self.a, _skew_exp(t * self.a) @ self.b)


def _states(mech: Mechanism, motions: list[Motion], times) -> tuple[np.ndarray, ...]:
    """Positions, rotations (since assembly: R(t) R(0)ᵀ), twists [ω, v] and their rates
    of the reference points (centres of mass) along the motions, batched (M, B, ...)."""
    times = np.atleast_1d(times)
    pos = np.array([[m.position(t) for m in motions] for t in times])
    rot = np.array([[m.rotation(t) @ m.rotation(0.0).T for m in motions] for t in times])
    x = np.array([[np.r_[m.omega(t), m.velocity(t)] for m in motions] for t in times])
    dx = np.array([[np.r_[m.alpha(t), m.a0] for m in motions] for t in times])
    return pos, rot, x, dx


def _motions(mech: Mechanism, seed: int) -> list[Motion]:
    rng = np.random.default_rng(seed)
    return [Motion(rng, np.asarray(b.center_of_mass)) for b in mech.bodies]


def _d_dt(f, t: float, h: float = 1e-3) -> np.ndarray:
    """Richardson-extrapolated central difference (error O(h⁴))."""
    d1 = (f(t + h) - f(t - h)) / (2 * h)
    d2 = (f(t + h / 2) - f(t - h / 2)) / h
    return (4 * d2 - d1) / 3


@pytest.mark.parametrize("parent_moves", [False, True], ids=["ground", "plate"])
def test_rows_are_the_contact_points_relative_velocity(parent_moves):
    mech = _disc_mechanism(parent_moves)
    table = row_table(mech)
    assert table.form.tolist() == [ROLLING, ROLLING, CONTACT]
    assert table.has_position.tolist() == [False, False, True]
    motions = _motions(mech, 1)
    frame = mech.joint("roll").frame
    com0 = np.asarray(mech.bodies[0].center_of_mass)
    for t in (0.0, 0.4, 1.1):
        pos, rot, x, _ = _states(mech, motions, t)
        values = row_blocks(table, pos, rot).apply(x)[0]
        r_c = rot[0, 0]
        centre = pos[0, 0] + r_c @ (CENTRE - com0)
        r_p = rot[0, 1] if parent_moves else np.eye(3)
        normal = r_p @ NORMAL0
        c = _contact(centre, r_c @ (AXIS0 / np.linalg.norm(AXIS0)), normal)
        v_c = x[0, 0, 3:] + np.cross(x[0, 0, :3], c - pos[0, 0])
        v_p = (x[0, 1, 3:] + np.cross(x[0, 1, :3], c - pos[0, 1])) if parent_moves else 0.0
        expect = (r_p @ frame).T @ (v_c - v_p)
        assert np.abs(values - expect).max() <= 1e-12 * (1 + np.abs(expect).max()), t


@pytest.mark.parametrize("parent_moves", [False, True], ids=["ground", "plate"])
def test_the_contact_row_is_the_rate_of_the_contacts_height_and_rolling_rows_have_none(
        parent_moves):
    mech = _disc_mechanism(parent_moves)
    table = row_table(mech)
    motions = _motions(mech, 2)
    com0 = np.asarray(mech.bodies[0].center_of_mass)
    c0 = _contact(CENTRE, AXIS0 / np.linalg.norm(AXIS0), NORMAL0)

    def height(t: float) -> float:
        """The contact point over the parent-carried plane through it at assembly."""
        pos, rot, _, _ = _states(mech, motions, t)
        centre = pos[0, 0] + rot[0, 0] @ (CENTRE - com0)
        c = _contact(centre, rot[0, 0] @ (AXIS0 / np.linalg.norm(AXIS0)),
                     rot[0, 1] @ NORMAL0 if parent_moves else NORMAL0)
        if parent_moves:
            plane = pos[0, 1] + rot[0, 1] @ (c0 - np.asarray(mech.bodies[1].center_of_mass))
            return float((rot[0, 1] @ NORMAL0) @ (c - plane))
        return float(NORMAL0 @ (c - c0))

    times = np.linspace(0.0, 1.2, 7)
    pos, rot, x, _ = _states(mech, motions, times)
    g = row_residuals(table, pos, rot)
    assert np.all(g[:, :2] == 0.0)  # no position function: 0, never NaN
    assert np.abs(g[:, 2] - [height(t) for t in times]).max() <= 1e-12
    assert g[0, 2] == pytest.approx(0.0, abs=1e-15)
    rates = row_blocks(table, pos, rot).apply(x)[:, 2]
    for k, t in enumerate(times[1:], start=1):
        assert _d_dt(height, t) == pytest.approx(rates[k], rel=1e-8, abs=1e-8)
    # the per-joint position residual reads the contact row alone
    parts = position_residual_parts(mech, pos, rot)
    assert np.allclose(parts["roll"][0], np.abs(g[:, 2]))


@pytest.mark.parametrize("reference", ["com", "node1"])
@pytest.mark.parametrize("parent_moves", [False, True], ids=["ground", "plate"])
def test_the_bias_is_the_rate_of_the_rows_at_fixed_twist(parent_moves, reference):
    """``d/dt (J(q) x) = J ẋ + γ`` along a motion, for rows of both forms (no slip needed)."""
    mech = _disc_mechanism(parent_moves)
    rows = [ConstraintRow("roll", c) for c in (0, 1, 2)] + free_rate_rows(mech, "roll")[0]
    table = row_table(mech, rows, reference=reference)
    motions = _motions(mech, 3)
    if reference == "node1":  # the same motions, told at the first characteristic points
        shift = [np.asarray(b.points[0]) - np.asarray(b.center_of_mass) for b in mech.bodies]
    else:
        shift = [np.zeros(3)] * len(mech.bodies)

    def state(t):
        pos, rot, x, dx = _states(mech, motions, t)
        for b, s in enumerate(shift):
            arm = rot[:, b] @ s
            w, al = x[:, b, :3], dx[:, b, :3]
            pos[:, b] += arm
            x[:, b, 3:] += np.cross(w, arm)
            dx[:, b, 3:] += np.cross(al, arm) + np.cross(w, np.cross(w, arm))
        return pos, rot, x, dx

    def jx(t):
        pos, rot, x, _ = state(t)
        return row_blocks(table, pos, rot).apply(x)[0]

    for t in (0.2, 0.9):
        pos, rot, x, dx = state(t)
        gamma = row_bias(table, pos, rot, x[..., :3], x[..., 3:])[0]
        j_dx = row_blocks(table, pos, rot).apply(dx)[0]
        expect = _d_dt(jx, t) - j_dx
        assert np.abs(gamma - expect).max() <= 1e-7 * (1 + np.abs(expect).max()), t


def test_mobility_counts_the_velocity_rows():
    """6 − 3 for a disc rolling on the ground, 6 − 2 free to lift off (``tx ty``)."""
    assert analyze(_disc_mechanism(False)).mobility == 3
    assert analyze(_disc_mechanism(False, locked=("tx", "ty"))).mobility == 4
    assert analyze(_disc_mechanism(True)).mobility == 6 + 3


def _wheel_on_axle(length: float = 0.8, radius: float = 0.25) -> Mechanism:
    """An axle turning about the vertical through the origin at height ``radius``, a wheel
    at ``length`` along it (revolute about the axle), rolling on the ground z = 0."""
    pivot = np.array([0.0, 0.0, radius])
    centre = pivot + [length, 0.0, 0.0]
    axle = _body("axle", pivot + [length / 2, 0.0, 0.0])
    wheel = _body("wheel", centre)
    joints = [
        Joint("turn", "revolute", GROUND, "axle", pivot, axis=[0, 0, 1]),
        Joint("bearing", "revolute", "axle", "wheel", centre, axis=[1, 0, 0]),
        Joint("roll", "rolling_disc", GROUND, "wheel", centre, axis=[0, 0, 1], axis2=[1, 0, 0],
              radius=radius),
    ]
    return Mechanism([axle, wheel], joints, input="turn")


def test_a_wheel_on_a_turning_axle_is_regular_with_two_redundant_rows():
    """The axle holds the wheel's height and its lateral slide: the contact row and one
    rolling row are redundant; the motion exists, so the second-order test finds no
    obstruction (it reads the rolling rows' bias; taking their missing position function
    as 0 would give 2.4e-4 here, above the test's 1e-5: a false singularity)."""
    analysis = analyze(_wheel_on_axle())
    assert (analysis.mobility, analysis.redundant) == (1, 2)
    assert analysis.singular is False
    assert analysis.second_order_obstruction <= 1e-7  # differences of step 1e-4


def test_accelerations_of_a_wheel_on_a_turning_axle():
    """Spin ``s = −L θ̇ / r`` about the axle's direction ``a``: ``ω = θ̇ z + s a``,
    ``α = θ̈ z + ṡ a + s θ̇ (z × a)``."""
    length, radius, rate, acc = 0.8, 0.25, 1.3, -0.7
    mech = _wheel_on_axle(length, radius)
    out = configuration_accelerations(analyze(mech), rate, acc)
    z, a = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    spin, spin_rate = -length * rate / radius, -length * acc / radius
    wheel = mech.body_index("wheel")
    assert np.allclose(out.twists_com[wheel, :3], rate * z + spin * a, atol=1e-12)
    alpha = acc * z + spin_rate * a + spin * rate * np.cross(z, a)
    assert np.allclose(out.accelerations_com[wheel, :3], alpha, atol=1e-10)
    # the centre on its circle: tangential θ̈ L, centripetal −θ̇² L
    assert np.allclose(out.accelerations_com[wheel, 3:], [-rate**2 * length, acc * length, 0],
                       atol=1e-10)
    assert out.residual <= 1e-10


def test_joint_checks_and_the_description_round_trip():
    kw = dict(point=CENTRE, axis=NORMAL0, axis2=AXIS0, radius=RADIUS)
    for bad, match in (
        (dict(radius=None), "needs a radius"),
        (dict(radius=-0.1), "radius must be positive"),
        (dict(radius=1e300), "radius must be positive and at most"),
        (dict(axis2=None), "needs axis2"),
        (dict(axis2=[0.0, 0.0, 2.0]), "parallel to the plane normal"),
        (dict(locked=("tx", "rx")), "among tx ty tz"),
    ):
        with pytest.raises(MechanismError, match=match):
            Joint("roll", "rolling_disc", GROUND, "disc", **{**kw, **bad})
    with pytest.raises(MechanismError, match="must be a body, not the ground"):
        Joint("roll", "rolling_disc", "disc", GROUND, **kw)
    with pytest.raises(MechanismError, match="radius is only for rolling discs"):
        Joint("pin", "revolute", GROUND, "disc", CENTRE, axis=NORMAL0, radius=0.2)
    joint = Joint("roll", "rolling_disc", GROUND, "disc", **kw)
    assert joint.locked == ("tx", "ty", "tz") and joint.driven_component is None
    assert np.allclose(joint.frame[:, 2], NORMAL0)
    mech = _disc_mechanism(True, locked=("ty", "tx"))
    data = mechanism_to_dict(mech)
    assert data["joints"][0]["radius"] == RADIUS and data["joints"][0]["locked"] == ["tx", "ty"]
    back = mechanism_to_dict(mechanism_from_dict(data))
    assert np.allclose(back["joints"][0].pop("axis2"), data["joints"][0].pop("axis2"),
                       rtol=0, atol=1e-15)
    assert back == data


def _tilt_about_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


# AXIS0 = (sin β, 0, cos β): turned by −β about y it is the normal NORMAL0 (the disc flat)
BETA = np.arctan2(AXIS0[0], AXIS0[2])


def _lying_down(mech: Mechanism, tilts: list[float], seed: int) -> tuple[np.ndarray, ...]:
    """A synthetic motion: the parent (if any) in random orientations, the disc turned at
    step k so that its axis is ``tilts[k]`` off the (parent-carried) normal, about y in the
    parent's frame."""
    rng = np.random.default_rng(seed)
    nb = len(mech.bodies)
    m = len(tilts)
    pos = np.array([[b.center_of_mass for b in mech.bodies]] * m, dtype=float)
    pos += 0.1 * rng.normal(size=pos.shape)
    rot = np.empty((m, nb, 3, 3))
    for k, tilt in enumerate(tilts):
        r_p = Rotation.random(random_state=rng).as_matrix() if nb > 1 else np.eye(3)
        rot[k, 0] = r_p @ _tilt_about_y(tilt - BETA)
        if nb > 1:
            rot[k, 1] = r_p
    x = rng.normal(size=(m, nb, 6))
    return pos, rot, x


@pytest.mark.parametrize("parent_moves", [False, True], ids=["ground", "plate"])
def test_a_disc_lying_flat_along_a_motion_is_refused_naming_the_joint_and_the_step(
        parent_moves):
    mech = _disc_mechanism(parent_moves)
    table = row_table(mech)
    # step 3: the axis along the normal; step 5: against it (the disc upside down, flat)
    pos, rot, x = _lying_down(mech, [BETA, 0.4, -0.7, 0.0, 0.3, np.pi], seed=5)
    r_p = rot[:, 1] if parent_moves else np.broadcast_to(np.eye(3), rot[:, 0].shape)
    axes = np.einsum("mij,j->mi", rot[:, 0], AXIS0)
    normals = np.einsum("mij,j->mi", r_p, NORMAL0)
    assert np.allclose(np.abs(np.sum(axes * normals, axis=-1))[[3, 5]], 1.0, atol=1e-14)
    match = r"joint 'roll': at step 3 .*the disc lies flat on its plane: its contact point " \
            r"is undefined"
    with pytest.raises(MechanismError, match=match) as caught:
        row_blocks(table, pos, rot)
    assert isinstance(caught.value, ValueError)
    with pytest.raises(MechanismError, match=match):
        jacobian_blocks(mech, pos, rot)
    with pytest.raises(MechanismError, match=match):
        row_residuals(table, pos, rot)
    with pytest.raises(MechanismError, match=match):
        row_bias(table, pos, rot, x[..., :3], x[..., 3:])
    # the contact row alone is refused as well; the steps before the flat one are not
    contact = row_table(mech, [ConstraintRow("roll", 2)])
    with pytest.raises(MechanismError, match=match):
        row_residuals(contact, pos, rot)
    assert np.isfinite(row_blocks(table, pos[:3], rot[:3]).coeffs).all()
    # the step after the flat one, alone: the antiparallel axis is flat too
    with pytest.raises(MechanismError, match=r"joint 'roll': at step 0 .*lies flat"):
        row_blocks(table, pos[5:], rot[5:])


@pytest.mark.parametrize("parent_moves", [False, True], ids=["ground", "plate"])
def test_a_nearly_flat_disc_has_finite_rows_at_its_contact_point(parent_moves):
    """Axes 1e-6 rad and 1e-8 rad off the normal (above the refusal's 1e-9): the rows are the
    relative velocity at the independent contact point, bias and residuals finite."""
    mech = _disc_mechanism(parent_moves)
    table = row_table(mech)
    pos, rot, x = _lying_down(mech, [1e-6, -1e-8, 0.5], seed=6)
    values = row_blocks(table, pos, rot).apply(x)
    frame = mech.joint("roll").frame
    com0 = np.asarray(mech.bodies[0].center_of_mass)
    for k in range(len(pos)):
        r_c = rot[k, 0]
        r_p = rot[k, 1] if parent_moves else np.eye(3)
        centre = pos[k, 0] + r_c @ (CENTRE - com0)
        c = _contact(centre, r_c @ AXIS0, r_p @ NORMAL0)
        v_c = x[k, 0, 3:] + np.cross(x[k, 0, :3], c - pos[k, 0])
        v_p = (x[k, 1, 3:] + np.cross(x[k, 1, :3], c - pos[k, 1])) if parent_moves else 0.0
        expect = (r_p @ frame).T @ (v_c - v_p)
        assert np.abs(values[k] - expect).max() <= 1e-6 * (1 + np.abs(expect).max()), k
    assert np.isfinite(row_residuals(table, pos, rot)).all()
    assert np.isfinite(row_bias(table, pos, rot, x[..., :3], x[..., 3:])).all()
