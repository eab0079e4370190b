"""The registry of builders (:mod:`mechanisms`): names, descriptions, defaults, errors, and
the geometry of a few builders."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mechanisms
from workbench.errors import MechanismError

# ------------------------------------------------------------------------------ registry
EXPECTED = {"four_bar", "spherical_four_bar", "bennett", "sarrus", "chain", "rotating_squares"}


def test_registry_names_and_describe() -> None:
    assert EXPECTED <= set(mechanisms.names())
    for name in EXPECTED:
        info = mechanisms.describe(name)
        assert info["description"] and "\n" not in info["description"]
        for param, (default, doc) in info["parameters"].items():
            assert doc, f"{name}.{param} has no documentation"
            assert "[" in doc, f"{name}.{param}: the doc should give a unit: {doc!r}"
            assert default is None or isinstance(default, (int, float, str, bool))


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_builder_builds_with_defaults(name: str) -> None:
    mech = mechanisms.build(name)
    assert mech.name == name
    assert mech.input in mech.joint_names
    assert set(mech.parameters) == set(mechanisms.describe(name)["parameters"])
    for body in mech.bodies:
        assert body.shape is not None
        assert body.mass > 0


def test_build_errors_name_the_argument() -> None:
    with pytest.raises(MechanismError, match="'five_bar'"):
        mechanisms.build("five_bar")
    with pytest.raises(MechanismError, match="'crank_lenght'"):
        mechanisms.build("four_bar", crank_lenght=1.0)
    with pytest.raises(MechanismError, match="cannot close"):
        mechanisms.build("four_bar", ground=5.0, crank=0.5, coupler=1.0, rocker=1.0)
    with pytest.raises(MechanismError, match="Bennett's condition"):
        mechanisms.build("bennett", b=1.0)
    with pytest.raises(MechanismError):
        mechanisms.build("chain", links=0)


def test_four_bar_link_lengths_are_respected() -> None:
    mech = mechanisms.build(
        "four_bar", crank_angle=1.1, ground=1.2, crank=0.3, coupler=0.9, rocker=0.7
    )
    p = {j.name: j.point for j in mech.joints}
    for (u, v), length in {
        ("A", "B"): 0.3,
        ("B", "C"): 0.9,
        ("D", "C"): 0.7,
        ("A", "D"): 1.2,
    }.items():
        assert np.linalg.norm(p[u] - p[v]) == pytest.approx(length)
    assert math.atan2(p["B"][1], p["B"][0]) == pytest.approx(1.1)


def test_bennett_closure_example() -> None:
    from mechanisms.spatial import bennett_theta2, dh_frames

    alpha, beta = math.radians(40), math.radians(70)
    theta2 = bennett_theta2(math.radians(50), alpha, beta)
    assert math.degrees(theta2) % 360 == pytest.approx(163.237, abs=1e-3)
    b = math.sin(beta) / math.sin(alpha)
    frames = dh_frames(
        [(1, alpha), (b, beta), (1, alpha), (b, beta)],
        [math.radians(50), theta2, -math.radians(50), -theta2],
    )
    np.testing.assert_allclose(frames[-1], np.eye(4), atol=1e-12)


def test_rotating_squares_joints_sit_on_corners_of_both_squares() -> None:
    mech = mechanisms.build("rotating_squares", rows=3, cols=4, angle=0.25)
    assert len(mech.joints) == 1 + 3 * 3 + 2 * 4
    for joint in mech.joints[1:]:
        for name in (joint.parent, joint.child):
            corners = mech.body(name).points
            assert np.min(np.linalg.norm(corners - joint.point, axis=1)) < 1e-12
    # squares do not overlap: neighbours' centres are side*(cos+sin) apart
    c0 = mech.body("s0_0").points.mean(axis=0)
    c1 = mech.body("s0_1").points.mean(axis=0)
    assert np.linalg.norm(c1 - c0) == pytest.approx(math.cos(0.25) + math.sin(0.25))


def test_register_rejects_duplicates_and_parameters_without_default() -> None:
    with pytest.raises(MechanismError, match="'four_bar'"):
        mechanisms.register("four_bar", "again")(lambda *, x=1: None)
    with pytest.raises(MechanismError, match="'needs_default'"):
        mechanisms.register("broken_builder", "no default")(lambda needs_default: None)
    assert "broken_builder" not in mechanisms.names()


def test_rod_body_points_and_shape() -> None:
    body = mechanisms.rod_body("rod", [0, 0, 0], [2, 0, 0], radius=0.05, side=[1, 0, 0])
    np.testing.assert_allclose(body.points[:2], [[0, 0, 0], [2, 0, 0]])
    third = body.points[2]
    assert np.linalg.norm(third) == pytest.approx(0.5)  # a quarter of the length
    assert abs(third[0]) < 1e-12  # a side direction along the rod is replaced
    assert body.shape.kind == "cylinder"
    assert body.mass == pytest.approx(1000 * math.pi * 0.05**2 * 2)
