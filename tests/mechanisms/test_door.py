"""The Evolution Door against the facts of ``shared/reference/evolution-door.md``.

References are independent of the kinematic analysis under test: the page's closed-form
geometry (vertex tables, closure relation, handle path) and body twists obtained by finite
differences of the exact pose in the smooth drive phase τ (θ = (π/4)(1 − cos τ)), turned
into twists by a least-squares rigid fit of the three vertex velocities written here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mechanisms
from mechanisms.door import (
    DEAD_POINTS,
    FOLD_ANGLE_MAX,
    PANELS,
    door_closure,
    evolution_door_pose,
    handle_position,
    opening_from_phase,
)
from workbench.errors import MechanismError
from workbench.screw import ScrewAxis, axis_from_twist

SQ2 = math.sqrt(2.0)
PHASES = np.linspace(0.0, math.pi, 50)  # τ: θ runs over [0, π/2] including both dead points
INNER = PHASES[1:-1]


# ----------------------------------------------------------------------------- helpers
def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def rigid_twist(points: np.ndarray, velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ω, v_O) of a rigid body from its (3, 3) vertex positions and velocities.

    Least squares on ``v_i − v_0 = ω × (x_i − x_0)``; asserts the velocities are rigid.
    """
    rows = [-_skew(points[i] - points[0]) for i in (1, 2)]
    rhs = [velocities[i] - velocities[0] for i in (1, 2)]
    omega, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    residual = np.vstack(rows) @ omega - np.concatenate(rhs)
    assert np.abs(residual).max() <= 1e-6 * max(1.0, np.abs(velocities).max())
    return omega, velocities[0] - np.cross(omega, points[0])


def reference_twists(
    phase: float, side: float = 1.0, fold_sign: int = 1, leaves: int = 1
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Body twists (ω, v_O) per unit phase rate, by second-order finite differences in τ."""
    h = 1e-5
    if phase - h < 0.0:  # one-sided at the closed end (β is smooth in τ only for τ >= 0)
        taus, weights = [phase, phase + h, phase + 2 * h], [-3.0, 4.0, -1.0]
    elif phase + h > math.pi:
        taus, weights = [phase, phase - h, phase - 2 * h], [3.0, -4.0, 1.0]
    else:
        taus, weights = [phase - h, phase + h], [-1.0, 1.0]
    theta = opening_from_phase(phase)
    pose = evolution_door_pose(theta, side, fold_sign, leaves)
    poses = [
        evolution_door_pose(min(max(opening_from_phase(t), 0.0), math.pi / 2), side, fold_sign,
                            leaves)
        for t in taus
    ]
    twists = {}
    for name, verts in pose.items():
        vel = sum(w * p[name] for w, p in zip(weights, poses, strict=True)) / (2 * h)
        twists[name] = rigid_twist(verts, vel)
    return twists


def reference_axes(phase: float, **kwargs) -> dict[str, ScrewAxis]:
    return {n: axis_from_twist(w, v) for n, (w, v) in reference_twists(phase, **kwargs).items()}


def same_line(a: ScrewAxis, b: ScrewAxis, tol: float = 1e-6) -> bool:
    """Same undirected line (direction up to sign, and each point on the other line)."""
    na, nb = np.asarray(a.direction), np.asarray(b.direction)
    if np.linalg.norm(np.cross(na, nb)) > tol:
        return False
    r = np.asarray(a.point) - np.asarray(b.point)
    return bool(np.linalg.norm(r - (r @ nb) * nb) <= tol * max(1.0, np.linalg.norm(a.point)))


def line_through(axis: ScrewAxis, p: np.ndarray, q: np.ndarray, tol: float = 1e-6) -> bool:
    """The axis is the line through the points p and q."""
    d = (q - p) / np.linalg.norm(q - p)
    return same_line(axis, ScrewAxis(d, p, 0.0, 1.0), tol)


def passes_through(axis: ScrewAxis, p: np.ndarray, tol: float = 1e-6) -> bool:
    r = p - np.asarray(axis.point)
    n = np.asarray(axis.direction)
    return bool(np.linalg.norm(r - (r @ n) * n) <= tol * max(1.0, np.linalg.norm(p)))


@pytest.fixture(scope="module")
def analyze():
    kinematics = pytest.importorskip("workbench.kinematics")
    return kinematics.analyze


# ------------------------------------------------------------------ geometry and closure
def test_closed_and_open_poses_are_the_tables_of_the_page():
    a = 1.7
    closed = evolution_door_pose(0.0, a)
    p_t, p_b, m = [a, 2 * a, 0], [a, 0, 0], [0, a, 0]
    q_u, r_u, q_l, r_l = [0, 2 * a, 0], [a, a, 0], [0, 0, 0], [a, a, 0]
    expected = {"U1": [p_t, q_u, r_u], "U2": [q_u, r_u, m], "L1": [p_b, q_l, r_l],
                "L2": [q_l, r_l, m]}
    for name in PANELS:
        np.testing.assert_allclose(closed[name], expected[name], atol=1e-12)
    # open: a 90° turn maps each square onto its slot [a, 2a] x [a, 2a] and [a, 2a] x [0, a]
    opened = evolution_door_pose(math.pi / 2, a)
    for panels, y0 in ((("U1", "U2"), a), (("L1", "L2"), 0.0)):
        corners = {tuple(np.round(v, 9)) for p in panels for v in opened[p]}
        slot = {(x, y, 0.0) for x in (a, 2 * a) for y in (y0, y0 + a)}
        assert corners == {tuple(np.round(c, 9)) for c in slot}


def test_closure_holds_along_the_stroke():
    a = 1.3
    for fold_sign in (1, -1):
        theta = np.linspace(0.0, math.pi / 2, 50)
        pose = evolution_door_pose(theta, a, fold_sign)
        leg, hyp = a, a * SQ2
        for name in PANELS:
            v = pose[name]
            sides = np.linalg.norm(v[:, [1, 2, 0]] - v[:, [0, 1, 2]], axis=-1)
            # U1, L1: pivot P - Q - R: legs P-Q, R-P; U2, L2: Q - R hypotenuse, legs to M
            want = [leg, hyp, leg] if name in ("U1", "L1") else [hyp, leg, leg]
            np.testing.assert_allclose(sides, np.broadcast_to(want, sides.shape), atol=1e-12)
        # pivots fixed, pivot panels in the wall plane, turned by +θ (U1) and −θ (L1)
        np.testing.assert_allclose(pose["U1"][:, 0], np.broadcast_to([a, 2 * a, 0], (50, 3)))
        np.testing.assert_allclose(pose["L1"][:, 0], np.broadcast_to([a, 0, 0], (50, 3)))
        for name, sign in (("U1", 1.0), ("L1", -1.0)):
            assert np.abs(pose[name][..., 2]).max() < 1e-15
            arm = pose[name][:, 1] - pose[name][:, 0]  # P -> Q, closed along −x
            turned = np.arctan2(-arm[:, 1], -arm[:, 0])
            np.testing.assert_allclose(turned, sign * theta, atol=1e-12)
        # the fold lines are shared by the two panels of a square, M by both handle panels
        np.testing.assert_allclose(pose["U1"][:, 1:], pose["U2"][:, :2], atol=0)
        np.testing.assert_allclose(pose["L1"][:, 1:], pose["L2"][:, :2], atol=0)
        np.testing.assert_allclose(pose["U2"][:, 2], pose["L2"][:, 2], atol=0)
        m = pose["U2"][:, 2]
        np.testing.assert_allclose(m[:, 1], a, atol=1e-12)  # M moves in the plane y = a
        assert np.all(fold_sign * m[1:-1, 2] > 0)
        # the fold angle between the planes of each square's two panels is β
        beta = door_closure(theta)
        for pivot, handle in (("U1", "U2"), ("L1", "L2")):
            pv, hv = pose[pivot], pose[handle]
            n1 = np.cross(pv[:, 1] - pv[:, 0], pv[:, 2] - pv[:, 0])
            n2 = np.cross(hv[:, 1] - hv[:, 2], hv[:, 0] - hv[:, 2])
            cos = np.sum(n1 * n2, axis=-1)
            cos /= np.linalg.norm(n1, axis=-1) * np.linalg.norm(n2, axis=-1)
            np.testing.assert_allclose(cos, np.cos(beta), atol=1e-12)


def test_closure_relation_as_printed():
    theta = np.linspace(0.0, math.pi / 2, 50)
    psi = math.pi / 4 - theta
    printed = np.arccos(np.clip(SQ2 / np.cos(psi) - 1.0, -1.0, 1.0))
    np.testing.assert_allclose(door_closure(theta), printed, atol=2e-7)  # arccos near 1
    assert door_closure(0.0) == 0.0 and abs(door_closure(math.pi / 2)) < 1e-7
    assert math.isclose(door_closure(math.pi / 4), math.radians(65.53), abs_tol=1e-4)
    assert math.isclose(FOLD_ANGLE_MAX, math.acos(SQ2 - 1.0))
    assert math.isclose(handle_position(math.pi / 4)[2], 0.6436, abs_tol=1e-4)
    # near closed θ ≈ β²/4
    for small in (1e-8, 1e-6, 1e-4):
        assert math.isclose(door_closure(small) ** 2 / 4, small, rel_tol=1e-3)
    np.testing.assert_allclose(
        handle_position(theta, 2.0)[:, 0], 2.0 * (1 - np.tan(psi)), atol=1e-12
    )
    assert DEAD_POINTS == (0.0, math.pi / 2)


def test_builder_matches_the_pose_and_the_joint_table():
    for theta in (0.0, 0.4, math.pi / 2):
        mech = mechanisms.build("evolution_door", opening=theta, side=1.5, fold_sign=-1)
        pose = evolution_door_pose(theta, 1.5, -1)
        assert mech.body_names == PANELS and mech.input == "J1"
        for name in PANELS:
            np.testing.assert_allclose(mech.body(name).points, pose[name])
            assert mech.body(name).shape.kind == "polygon"
        p_t, q_u, r_u = pose["U1"]
        p_b, q_l, r_l = pose["L1"]
        m = pose["U2"][2]
        kinds = {j.name: (j.kind, j.parent, j.child) for j in mech.joints}
        assert kinds == {
            "J1": ("revolute", "ground", "U1"),
            "J2": ("revolute", "U1", "U2"),
            "J3": ("spherical", "U2", "L2"),
            "J4": ("revolute", "L1", "L2"),
            "J5": ("revolute", "ground", "L1"),
        }
        for joint, (p, q) in {"J1": (p_t, p_t + [0, 0, 1]), "J2": (q_u, r_u),
                              "J4": (q_l, r_l), "J5": (p_b, p_b + [0, 0, 1])}.items():
            j = mech.joint(joint)
            assert line_through(ScrewAxis(j.axis, j.point, 0.0, 1.0), p, q, 1e-12)
        np.testing.assert_allclose(mech.joint("J3").point, m)
        assert mech.grubler == 1


def test_reference_twists_satisfy_every_joint_of_the_builder():
    for phase in PHASES[::7]:
        theta = opening_from_phase(phase)
        mech = mechanisms.build("evolution_door", opening=theta, leaves=2)
        twists = reference_twists(phase, leaves=2)
        zero = (np.zeros(3), np.zeros(3))
        for joint in mech.joints:
            wp, vp = twists.get(joint.parent, zero)
            wc, vc = twists.get(joint.child, zero)
            w = wc - wp
            v = (vc - vp) + np.cross(w, joint.point)  # relative velocity at the joint point
            assert np.linalg.norm(v) < 1e-7, joint.name
            if joint.kind == "revolute":
                assert np.linalg.norm(np.cross(w, joint.axis)) < 1e-7, joint.name


def test_gravity_neutral():
    for a, leaves in ((1.0, 1), (2.5, 2)):
        heights = [
            sum(b.center_of_mass[1] for b in
                mechanisms.build("evolution_door", opening=t, side=a, leaves=leaves).bodies)
            for t in np.linspace(0.0, math.pi / 2, 50)
        ]
        np.testing.assert_allclose(heights, 4 * a * leaves, rtol=1e-12)


def test_mass_from_thickness_and_density():
    mech = mechanisms.build("evolution_door", side=1.2, thickness=0.03, density=500.0)
    for body in mech.bodies:
        assert math.isclose(body.mass, 500.0 * 0.03 * 1.2**2 / 2, rel_tol=1e-12)


def test_double_door_is_mirrored_about_x_zero():
    mech = mechanisms.build("evolution_door", opening=0.5, leaves=2)
    assert mech.body_names == (*PANELS, *(p + "_b" for p in PANELS))
    assert len(mech.joints) == 10 and mech.grubler == 2
    for name in PANELS:
        mirrored = mech.body(name).points * [-1, 1, 1]
        np.testing.assert_allclose(mech.body(name + "_b").points, mirrored)
    closed = mechanisms.build("evolution_door", opening=0.0, leaves=2)
    np.testing.assert_allclose(closed.joint("J3").point, closed.joint("J3_b").point)


@pytest.mark.parametrize(
    ("params", "word"),
    [
        ({"opening": -0.01}, "opening"),
        ({"opening": math.pi / 2 + 1e-9}, "opening"),
        ({"opening": float("nan")}, "opening"),
        ({"side": 0.0}, "side"),
        ({"side": -1.0}, "side"),
        ({"fold_sign": 0}, "fold_sign"),
        ({"fold_sign": 2}, "fold_sign"),
        ({"leaves": 3}, "leaves"),
        ({"leaves": 0}, "leaves"),
        ({"thickness": 0.0}, "thickness"),
        ({"density": -5.0}, "density"),
    ],
)
def test_invalid_parameters_name_the_parameter(params, word):
    with pytest.raises(MechanismError, match=word):
        mechanisms.build("evolution_door", **params)


# ------------------------------------------------------------ reference screw-axis facts
def test_reference_axes_pivot_panels_and_handle_pitches():
    a = 1.0
    half = len(INNER) // 2
    pitches = {"U2": [], "L2": []}
    for phase in INNER:
        axes = reference_axes(phase, side=a)
        assert same_line(axes["U1"], ScrewAxis([0, 0, 1], [a, 2 * a, 0], 0.0, 1.0))
        assert same_line(axes["L1"], ScrewAxis([0, 0, 1], [a, 0, 0], 0.0, 1.0))
        assert abs(axes["U1"].pitch) < 1e-9 and abs(axes["L1"].pitch) < 1e-9
        for name in pitches:
            pitches[name].append(float(axes[name].pitch))
    u2, l2 = np.array(pitches["U2"]), np.array(pitches["L2"])
    # mid-stroke (θ = π/4, β stationary) the handle panels turn with the pivot panels
    assert len(INNER) % 2 == 0  # θ = π/4 is not on the grid
    assert np.all(np.abs(u2) > 0.01 * a)
    assert np.all(u2[:half] < 0) and np.all(u2[half:] > 0)  # sign change between the halves
    np.testing.assert_allclose(np.abs(l2), np.abs(u2), rtol=1e-6)
    np.testing.assert_allclose(u2, -u2[::-1], rtol=1e-5)  # θ -> π/2 − θ is a mirror image


def test_reference_axes_at_dead_points_and_mid_stroke():
    for phase, theta in ((0.0, 0.0), (math.pi, math.pi / 2)):
        pose = evolution_door_pose(theta)
        axes = reference_axes(phase)
        # pure folding: the pivot panels rest, the handle panels turn about the fold lines
        assert axes["U1"].magnitude < 1e-9 and axes["L1"].magnitude < 1e-9
        assert line_through(axes["U2"], pose["U1"][1], pose["U1"][2])
        assert line_through(axes["L2"], pose["L1"][1], pose["L1"][2])
    mid = reference_axes(math.pi / 2)
    assert same_line(mid["U2"], mid["U1"], 1e-5) and abs(mid["U2"].pitch) < 1e-5


# ------------------------------------------------------------------ kinematic analysis
def _twist_vector(axes: dict[str, ScrewAxis], names: tuple[str, ...]) -> np.ndarray:
    parts = []
    for name in names:
        w, v = axes[name].twist_at(np.zeros(3))
        parts += [w, v]
    return np.concatenate(parts)


def test_analysis_mode_is_the_reference_motion(analyze):
    for phase in PHASES:
        theta = opening_from_phase(phase)
        result = analyze(mechanisms.build("evolution_door", opening=theta))
        assert result.mobility == 1 and result.redundant == 0, theta
        axes = result.body_axes(mode=0)
        ref = reference_axes(phase)
        got, want = _twist_vector(axes, PANELS), _twist_vector(ref, PANELS)
        cosine = abs(got @ want) / np.linalg.norm(got) / np.linalg.norm(want)
        assert cosine > 1 - 1e-9, theta
        for name in PANELS:
            if ref[name].magnitude > 1e-6 * max(r.magnitude for r in ref.values()):
                assert same_line(axes[name], ref[name], 1e-5), (theta, name)
                assert math.isclose(axes[name].pitch, ref[name].pitch, abs_tol=1e-6), (theta, name)


def test_analysis_pitches_of_the_panels(analyze):
    half = len(INNER) // 2
    u2, l2 = [], []
    for phase in INNER:
        axes = analyze(mechanisms.build("evolution_door", opening=opening_from_phase(phase)))
        axes = axes.body_axes(mode=0)
        assert abs(axes["U1"].pitch) < 1e-9 and abs(axes["L1"].pitch) < 1e-9
        assert passes_through(axes["U1"], np.array([1.0, 2.0, 0.0]))
        assert passes_through(axes["L1"], np.array([1.0, 0.0, 0.0]))
        u2.append(float(axes["U2"].pitch))
        l2.append(float(axes["L2"].pitch))
    u2, l2 = np.array(u2), np.array(l2)
    assert np.all(np.abs(u2) > 0.01)
    assert np.all(u2[:half] < 0) and np.all(u2[half:] > 0)
    np.testing.assert_allclose(np.abs(l2), np.abs(u2), rtol=1e-6)


def test_analysis_relative_axes_ball_and_hinges(analyze):
    for phase in INNER[::4]:
        theta = opening_from_phase(phase)
        mech = mechanisms.build("evolution_door", opening=theta, side=0.8)
        pose = evolution_door_pose(theta, 0.8)
        rel = analyze(mech).relative_axes(mode=0, pairs=[("U2", "L2"), ("U1", "U2"), ("L1", "L2")])
        ball = rel[("U2", "L2")]
        assert passes_through(ball, pose["U2"][2]) and abs(ball.pitch) < 1e-8
        for pair, (p, q) in {("U1", "U2"): pose["U1"][1:], ("L1", "L2"): pose["L1"][1:]}.items():
            assert line_through(rel[pair], p, q, 1e-6), (theta, pair)
            assert abs(rel[pair].pitch) < 1e-8


def test_analysis_axes_scale_with_side(analyze):
    for theta in (0.2, 0.7, 1.1):
        small = analyze(mechanisms.build("evolution_door", opening=theta, side=1.0)).body_axes()
        large = analyze(mechanisms.build("evolution_door", opening=theta, side=2.5)).body_axes()
        for name in PANELS:
            assert np.linalg.norm(np.cross(small[name].direction, large[name].direction)) < 1e-9
            np.testing.assert_allclose(large[name].point, 2.5 * small[name].point, atol=1e-9)
            assert math.isclose(large[name].pitch, 2.5 * small[name].pitch, abs_tol=1e-9)


def test_analysis_dead_points_are_input_singular(analyze):
    for theta in DEAD_POINTS:
        result = analyze(mechanisms.build("evolution_door", opening=theta))
        assert result.input_singular, theta
        assert result.mobility == 1 and result.redundant == 0
    for phase in INNER[::5]:
        result = analyze(mechanisms.build("evolution_door", opening=opening_from_phase(phase)))
        assert not result.input_singular, phase


def test_analysis_double_door_has_two_independent_leaves(analyze):
    result = analyze(mechanisms.build("evolution_door", opening=0.6, leaves=2))
    assert result.mobility == 2 and result.redundant == 0


def test_analysis_fold_sign_mirrors_the_pitches(analyze):
    for theta in (0.3, 1.2):
        up = analyze(mechanisms.build("evolution_door", opening=theta, fold_sign=1)).body_axes()
        down = analyze(mechanisms.build("evolution_door", opening=theta, fold_sign=-1))
        down = down.body_axes()
        for name in ("U2", "L2"):  # the mirror image z -> −z reverses the screw's hand
            assert abs(up[name].pitch) > 0.01
            assert math.isclose(down[name].pitch, -up[name].pitch, rel_tol=1e-9)
            mirrored = ScrewAxis(up[name].direction * [1, 1, -1], up[name].point * [1, 1, -1],
                                 0.0, 1.0)
            assert same_line(down[name], mirrored)
