"""The mechanism description: bodies, joints, shapes (the registry of builders:
tests/mechanisms/test_registry.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.errors import MechanismError
from workbench.model import (
    CONSTRAINT_COUNT,
    DEFAULT_DENSITY,
    Body,
    Joint,
    Mechanism,
    Shape,
)

TRIANGLE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])


def pendulum(**joint_kw: object) -> tuple[Body, Joint]:
    body = Body("bob", TRIANGLE, shape=Shape.sphere([0.3, 0.3, 0], 0.1))
    joint = Joint("hinge", "revolute", "ground", "bob", [0, 0, 0], [0, 0, 1], **joint_kw)
    return body, joint


# ------------------------------------------------------------------------------ shapes
def test_box_mass_properties_closed_form() -> None:
    a, b, c, rho = 0.3, 0.5, 0.7, 2700.0
    mass, com, inertia = Shape.box([1, 2, 3], [a, b, c]).inertia(rho)
    m = rho * a * b * c
    assert mass == pytest.approx(m)
    np.testing.assert_allclose(com, [1, 2, 3])
    np.testing.assert_allclose(
        inertia, m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b]), rtol=1e-12
    )


def test_rotated_box_inertia_is_rotated_tensor() -> None:
    angle = 0.4
    rot = np.array(
        [[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]]
    )
    _, _, plain = Shape.box([0, 0, 0], [1, 2, 3]).inertia()
    _, _, turned = Shape.box([0, 0, 0], [1, 2, 3], rot).inertia()
    np.testing.assert_allclose(turned, rot @ plain @ rot.T, atol=1e-9)


def test_polygon_plate_equals_thin_box() -> None:
    verts = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]]
    m1, c1, i1 = Shape.polygon(verts, 0.05).inertia(500.0)
    m2, c2, i2 = Shape.box([1, 0.5, 0], [2, 1, 0.05]).inertia(500.0)
    assert m1 == pytest.approx(m2)
    np.testing.assert_allclose(c1, c2, atol=1e-12)
    np.testing.assert_allclose(i1, i2, atol=1e-12)


def test_polygon_l_shape_area_and_centroid_by_decomposition() -> None:
    # L = rectangle [0,3]x[0,1] + unit square [0,1]x[1,2]; in a tilted plane
    verts2d = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    e1 = np.array([1.0, 0, 1]) / math.sqrt(2)
    e2 = np.array([0.0, 1, 0])
    origin = np.array([0.5, -1, 2])
    verts = origin + verts2d[:, :1] * e1 + verts2d[:, 1:] * e2
    shape = Shape.polygon(verts, 0.1)
    assert shape.area() == pytest.approx(4.0)
    centroid2d = (3 * np.array([1.5, 0.5]) + 1 * np.array([0.5, 1.5])) / 4
    np.testing.assert_allclose(
        shape.centroid(), origin + centroid2d[0] * e1 + centroid2d[1] * e2, atol=1e-12
    )


def test_cylinder_and_sphere_closed_form() -> None:
    r, length, rho = 0.1, 2.0, 1000.0
    mass, com, inertia = Shape.cylinder([0, 0, 0], [0, 0, length], r).inertia(rho)
    m = rho * math.pi * r * r * length
    assert mass == pytest.approx(m)
    np.testing.assert_allclose(com, [0, 0, 1])
    np.testing.assert_allclose(
        np.diag(inertia), [m * (3 * r * r + length**2) / 12] * 2 + [m * r * r / 2]
    )
    mass, _, inertia = Shape.sphere([1, 1, 1], 0.5).inertia(rho)
    m = rho * 4 / 3 * math.pi * 0.125
    np.testing.assert_allclose(inertia, 0.4 * m * 0.25 * np.eye(3))


def test_shape_transformed_moves_the_mass_properties() -> None:
    rot = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    shape = Shape.cylinder([0, 0, 0], [1, 0, 0], 0.1)
    moved = shape.transformed(rot, [0, 0, 5])
    m0, c0, i0 = shape.inertia()
    m1, c1, i1 = moved.inertia()
    assert m1 == pytest.approx(m0)
    np.testing.assert_allclose(c1, rot @ c0 + [0, 0, 5], atol=1e-12)
    np.testing.assert_allclose(i1, rot @ i0 @ rot.T, atol=1e-12)


@pytest.mark.parametrize(
    "make",
    [
        lambda: Shape.box([0, 0, 0], [1, 0, 1]),
        lambda: Shape.cylinder([0, 0, 0], [0, 0, 0], 1.0),
        lambda: Shape.sphere([0, 0, 0], -1.0),
        lambda: Shape.polygon([[0, 0, 0], [1, 0, 0], [2, 0, 0]], 0.1),
        lambda: Shape.polygon([[0, 0, 0], [1, 0, 0], [1, 1, 1], [0, 1, 0]], 0.1),
        lambda: Shape("blob"),
    ],
)
def test_bad_shapes_raise(make) -> None:
    with pytest.raises(MechanismError):
        make()


# ------------------------------------------------------------------------------ bodies
def test_body_mass_from_shape_and_density() -> None:
    shape = Shape.box([0, 0, 0], [1, 1, 1])
    body = Body("cube", TRIANGLE, shape=shape)
    assert body.mass == pytest.approx(DEFAULT_DENSITY)
    heavy = Body("cube", TRIANGLE, shape=shape, density=7800.0)
    assert heavy.mass == pytest.approx(7800.0)
    np.testing.assert_allclose(heavy.inertia, 7800.0 / 6 * np.eye(3))


def test_body_explicit_mass_properties_override_shape() -> None:
    body = Body(
        "b",
        TRIANGLE,
        mass=2.0,
        inertia=np.diag([1.0, 2, 3]),
        center_of_mass=[1, 1, 1],
        shape=Shape.sphere([0, 0, 0], 1.0),
    )
    assert body.mass == 2.0
    np.testing.assert_allclose(body.center_of_mass, [1, 1, 1])
    assert body.n_points == 3
    with pytest.raises(ValueError):
        body.points[0, 0] = 5.0  # read-only


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"points": [[0, 0, 0], [1, 0, 0], [2, 0, 0]]}, "collinear"),
        ({"points": [[0, 0, 0], [1, 0, 0]]}, "shape"),
        ({"points": [[0, 0, 0], [1, 0, 0], [0, np.nan, 0]]}, "finite"),
        ({"mass": -1.0, "inertia": np.eye(3)}, "mass"),
        ({"mass": 1.0, "inertia": np.diag([1.0, 1, -1])}, "positive definite"),
        ({"mass": 1.0, "inertia": [[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, "symmetric"),
        ({"shape": None, "mass": 1.0}, "give both mass and inertia"),
    ],
)
def test_bad_bodies_name_the_body(kwargs: dict, fragment: str) -> None:
    args = {"points": TRIANGLE, "shape": Shape.sphere([0, 0, 0], 1.0)}
    args.update(kwargs)
    with pytest.raises(MechanismError, match="'link7'") as info:
        Body("link7", **args)
    assert fragment in str(info.value)


def test_ground_is_not_a_body_name() -> None:
    with pytest.raises(MechanismError, match="ground"):
        Body("ground", TRIANGLE, shape=Shape.sphere([0, 0, 0], 1.0))


# ------------------------------------------------------------------------------ joints
def test_joint_axis_is_normalised_and_counts() -> None:
    joint = Joint("j", "revolute", "ground", "a", [0, 0, 0], [0, 0, 3])
    np.testing.assert_allclose(joint.axis, [0, 0, 1])
    assert joint.n_constraints == 5
    assert CONSTRAINT_COUNT == {
        "revolute": 5,
        "prismatic": 5,
        "cylindrical": 4,
        "spherical": 3,
        "universal": 4,
        "helical": 5,
        "planar": 3,
        "fixed": 6,
    }
    ball = Joint("s", "spherical", "ground", "a", [1, 2, 3])
    np.testing.assert_allclose(ball.axis, [0, 0, 1])


def test_helical_pitch_per_radian() -> None:
    screw = Joint("h", "helical", "ground", "nut", [0, 0, 0], [0, 0, 1], lead=0.005)
    assert screw.pitch == pytest.approx(7.957747e-4, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"kind": "hinge"}, "unknown kind"),
        ({"child": "ground"}, "same body"),
        ({"axis": [0, 0, 0]}, "non-zero"),
        ({"axis": [0, np.inf, 1]}, "finite"),
        ({"point": [0, np.nan, 0]}, "finite"),
        ({"kind": "helical"}, "lead"),
        ({"kind": "helical", "lead": 0.0}, "lead"),
        ({"kind": "helical", "lead": np.inf}, "lead"),
        ({"kind": "universal"}, "axis2"),
        ({"kind": "universal", "axis2": [0, 1, 1]}, "perpendicular"),
        ({"axis": None}, "needs an axis"),
    ],
)
def test_bad_joints_name_the_joint(kwargs: dict, fragment: str) -> None:
    args = {
        "kind": "revolute",
        "parent": "ground",
        "child": "arm",
        "point": [0, 0, 0],
        "axis": [0, 0, 1],
    }
    args.update(kwargs)
    with pytest.raises(MechanismError, match="'elbow'") as info:
        Joint("elbow", **args)
    assert fragment in str(info.value)


# ------------------------------------------------------------------------------ mechanism
def test_mechanism_access() -> None:
    body, joint = pendulum()
    mech = Mechanism([body], [joint], input="hinge", name="pend", parameters={"l": 1})
    assert mech.body_names == ("bob",)
    assert mech.joint_names == ("hinge",)
    assert mech.body("bob") is body
    assert mech.joint("hinge") is joint
    assert mech.input == "hinge"
    assert mech.parameters == {"l": 1}
    assert "ground" not in mech.body_names
    assert mech.grubler == 1
    with pytest.raises(MechanismError, match="'nobody'"):
        mech.body("nobody")


def test_mechanism_validation_names_the_culprit() -> None:
    body, joint = pendulum()
    other = Body("bob2", TRIANGLE + 2, shape=Shape.sphere([2, 2, 2], 0.1))
    with pytest.raises(MechanismError, match="duplicate body name 'bob'"):
        Mechanism([body, body], [joint])
    with pytest.raises(MechanismError, match="duplicate joint name 'hinge'"):
        Mechanism([body], [joint, joint])
    with pytest.raises(MechanismError, match="'bob2' is not connected"):
        Mechanism([body, other], [joint])
    bad = Joint("weld", "fixed", "bob", "ghost", [0, 0, 0])
    with pytest.raises(MechanismError, match="'weld'.*'ghost'"):
        Mechanism([body], [joint, bad])
    with pytest.raises(MechanismError, match="'crank'"):
        Mechanism([body], [joint], input="crank")
    # a loop between two moving bodies that never reaches the ground
    link = Joint("link", "spherical", "bob2", "bob3", [2, 2, 2])
    third = Body("bob3", TRIANGLE + 3, shape=Shape.sphere([3, 3, 3], 0.1))
    with pytest.raises(MechanismError, match="not connected"):
        Mechanism([body, other, third], [joint, link])
