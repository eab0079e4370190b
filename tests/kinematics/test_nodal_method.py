"""The nodal-displacement method: mobility, redundancy, modes, singularities, screw axes.

Reference values come from closed forms (Grübler counts of the known mechanisms,
Kennedy's theorem, DH geometry) or an independent algorithm (dense SVD of the nodal C),
never from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as la
from hypothesis import given, settings
from hypothesis import strategies as st

import mechanisms
from mechanisms.spatial import dh_frames
from workbench import screw
from workbench.errors import MechanismError
from workbench.kinematics import analyze, analyze_configuration, analyze_trajectory
from workbench.model import Body, Joint, Mechanism, Shape

# (name, params, mobility, redundant) -- physical facts (benchmarks.md)
CASES = [
    ("four_bar", {}, 1, 3),
    ("spherical_four_bar", {}, 1, 3),
    ("bennett", {}, 1, 3),
    ("sarrus", {}, 1, 1),
    ("chain", {"links": 7}, 7, 0),
    ("chain", {"links": 6, "spatial": True}, 6, 0),
    # spatial count 6*9 - (6 + 12*5) = -12, mobility 1 -> 13 redundant
    ("rotating_squares", {"rows": 3, "cols": 3}, 1, 13),
    ("rotating_squares", {"rows": 1, "cols": 4}, 3, 0),
]


def distance_to_line(point: np.ndarray, axis: screw.ScrewAxis) -> float:
    """Distance of ``point`` from the line of a (rotation) axis."""
    d = np.asarray(axis.direction)
    r = np.asarray(point) - np.asarray(axis.point)
    return float(np.linalg.norm(r - d * (r @ d)))


def parallel(u: np.ndarray, v: np.ndarray) -> float:
    """|sin| of the angle between two vectors."""
    u = np.asarray(u) / np.linalg.norm(u)
    v = np.asarray(v) / np.linalg.norm(v)
    return float(np.linalg.norm(np.cross(u, v)))


def line_intersection_2d(p1, p2, q1, q2) -> np.ndarray:
    """Intersection of line p1-p2 with line q1-q2 in the xy plane (Cramer's rule)."""
    d1 = np.asarray(p2, float)[:2] - np.asarray(p1, float)[:2]
    d2 = np.asarray(q2, float)[:2] - np.asarray(q1, float)[:2]
    rhs = np.asarray(q1, float)[:2] - np.asarray(p1, float)[:2]
    det = d1[0] * (-d2[1]) - d1[1] * (-d2[0])
    s = (rhs[0] * (-d2[1]) - rhs[1] * (-d2[0])) / det
    x = np.asarray(p1, float)[:2] + s * d1
    return np.array([x[0], x[1], 0.0])


def rssr() -> Mechanism:
    """Revolute-spherical-spherical-revolute four-bar, built by hand."""
    a0, d0 = np.array([0.0, 0, 0]), np.array([2.0, 0, 0])
    b = np.array([0.0, 0.6, 0.3])  # crank tip (crank turns about x)
    c = np.array([2.0, 0.5, 0.9])  # rocker tip (rocker turns about y)
    side = Shape.cylinder
    crank = Body("crank", [a0, b, a0 + [0.2, 0, 0]], shape=side(a0, b, 0.02))
    coupler = Body("coupler", [b, c, 0.5 * (b + c) + [0, 0, 0.3]], shape=side(b, c, 0.02))
    rocker = Body("rocker", [d0, c, d0 + [0, 0.2, 0]], shape=side(d0, c, 0.02))
    joints = [
        Joint("R1", "revolute", "ground", "crank", a0, [1, 0, 0]),
        Joint("S1", "spherical", "crank", "coupler", b),
        Joint("S2", "spherical", "coupler", "rocker", c),
        Joint("R2", "revolute", "ground", "rocker", d0, [0, 1, 0]),
    ]
    return Mechanism([crank, coupler, rocker], joints, input="R1", name="rssr")


# ----------------------------------------------------------------- mobility, redundancy
@pytest.mark.parametrize("method", ["dense", "sparse"])
@pytest.mark.parametrize(("name", "params", "mobility", "redundant"), CASES)
def test_mobility_and_redundancy(name, params, mobility, redundant, method) -> None:
    analysis = analyze(mechanisms.build(name, **params), method=method)
    assert analysis.mobility == mobility
    assert analysis.redundant == redundant


@pytest.mark.parametrize(("name", "params", "mobility", "redundant"), CASES)
def test_nodal_constraint_matrix_oracle(name, params, mobility, redundant) -> None:
    """Dense SVD of the paper's nodal C (an independent path) gives the same counts."""
    analysis = analyze(mechanisms.build(name, **params))
    c = analysis.constraint_matrix.toarray()
    s = la.svdvals(c)
    rank = int(np.sum(s > 1e-9 * s[0]))
    assert c.shape[1] == analysis.n_dof
    assert c.shape[1] - rank == mobility
    assert c.shape[0] - rank == redundant
    assert c.shape[0] == analysis.n_rigidity_rows + analysis.layout.n_rows


@pytest.mark.parametrize("method", ["dense", "sparse"])
@pytest.mark.parametrize(("name", "params", "mobility", "redundant"), CASES)
def test_modes_satisfy_constraints_and_eq2_form(name, params, mobility, redundant, method):
    analysis = analyze(mechanisms.build(name, **params), method=method)
    modes = np.asarray(analysis.modes)
    assert modes.shape == (analysis.n_dof, mobility)
    c = analysis.constraint_matrix
    scale = np.abs(modes).max(axis=0)
    assert np.all(np.abs(c @ modes).max(axis=0) <= 1e-10 * scale)
    # eq. 2: mode k is 1 in independent coordinate k and 0 in the others
    twists = analysis.modes.twists_node1().reshape(mobility, -1)  # (k, 6B)
    free = [
        analysis.layout.body_names.index(b) * 6
        + list(("psix", "psiy", "psiz", "u1x", "u1y", "u1z")).index(lab)
        for b, lab in analysis.free_coordinates
    ]
    np.testing.assert_allclose(twists[:, free], np.eye(mobility), atol=1e-9)
    # single-column access agrees with the full array
    np.testing.assert_allclose(analysis.modes[:, mobility - 1], modes[:, -1])


def test_dense_and_sparse_span_the_same_mode_space() -> None:
    for mech in (
        mechanisms.build("rotating_squares", rows=4, cols=3),
        mechanisms.build("chain", links=9, spatial=True),
        rssr(),
    ):
        dense = np.asarray(analyze(mech, method="dense").modes)
        sparse = np.asarray(analyze(mech, method="sparse").modes)
        assert dense.shape == sparse.shape
        assert np.max(la.subspace_angles(dense, sparse)) < 1e-8


def test_larger_lattice_sparse_matches_grubler_count() -> None:
    mech = mechanisms.build("rotating_squares", rows=12, cols=15)
    analysis = analyze(mech)
    assert analysis.method == "sparse"
    assert analysis.mobility == 1
    assert analysis.redundant == -mech.grubler + 1


# ----------------------------------------------------------------- screw axes
@pytest.mark.parametrize(
    "mech",
    [
        mechanisms.build("four_bar"),
        mechanisms.build("bennett"),
        mechanisms.build("chain", links=5, spatial=True),
        mechanisms.build("sarrus"),
        rssr(),
    ],
    ids=["four_bar", "bennett", "chain", "sarrus", "rssr"],
)
def test_relative_axis_across_a_joint(mech: Mechanism) -> None:
    analysis = analyze(mech)
    for mode in range(analysis.mobility):
        pairs = [(j.parent, j.child) for j in mech.joints]
        rel = analysis.relative_axes(mode, pairs=pairs)
        scale = float(np.max(analysis.body_axes_batch(mode).magnitude))
        for joint in mech.joints:
            axis = rel[(joint.parent, joint.child)]
            if bool(axis.is_rest) or float(axis.magnitude) < 1e-9 * scale:
                continue  # no relative motion in this mode (round-off only)
            assert float(axis.pitch) == pytest.approx(0.0, abs=1e-9)
            assert distance_to_line(joint.point, axis) < 1e-9
            if joint.kind == "revolute":
                assert parallel(axis.direction, joint.axis) < 1e-9


def test_four_bar_coupler_axis_through_kennedy_centre() -> None:
    mech = mechanisms.build("four_bar", crank_angle=1.0)
    p = {j.name: j.point for j in mech.joints}
    i13 = line_intersection_2d(p["A"], p["B"], p["D"], p["C"])
    axes = analyze(mech).body_axes()
    coupler = axes["coupler"]
    assert parallel(coupler.direction, [0, 0, 1]) < 1e-12
    assert float(coupler.pitch) == pytest.approx(0.0, abs=1e-12)
    assert distance_to_line(i13, coupler) < 1e-9
    # omega4 / omega2 from I24 on the ground line (benchmarks.md)
    i24 = line_intersection_2d(p["A"], p["D"], p["B"], p["C"])
    ratio = (i24[0] - p["A"][0]) / (i24[0] - p["D"][0])
    w2 = float(axes["crank"].magnitude * axes["crank"].direction[2])
    w4 = float(axes["rocker"].magnitude * axes["rocker"].direction[2])
    assert w4 / w2 == pytest.approx(ratio, rel=1e-9)


@settings(max_examples=25)
@given(
    angle=st.floats(0.0, 2 * math.pi),
    crank=st.floats(0.2, 0.6),
    coupler=st.floats(0.8, 1.4),
    rocker=st.floats(0.6, 1.2),
)
def test_four_bar_property(angle: float, crank: float, coupler: float, rocker: float) -> None:
    try:
        mech = mechanisms.build(
            "four_bar", crank_angle=angle, crank=crank, coupler=coupler, rocker=rocker
        )
    except MechanismError:
        return
    p = {j.name: j.point for j in mech.joints}
    if parallel(p["B"] - p["A"], p["C"] - p["D"]) < 1e-3:
        return  # I13 at infinity: the coupler translates
    analysis = analyze(mech)
    assert (analysis.mobility, analysis.redundant) == (1, 3)
    i13 = line_intersection_2d(p["A"], p["B"], p["D"], p["C"])
    coupler_axis = analysis.body_axes()["coupler"]
    assert distance_to_line(i13, coupler_axis) < 1e-7 * max(1.0, np.linalg.norm(i13))


def test_spherical_four_bar_every_axis_through_centre() -> None:
    analysis = analyze(mechanisms.build("spherical_four_bar", crank_angle=2.0))
    assert (analysis.mobility, analysis.redundant) == (1, 3)
    axes = list(analysis.body_axes().values()) + list(analysis.relative_axes().values())
    assert len(axes) == 3 + 3
    for axis in axes:
        assert distance_to_line(np.zeros(3), axis) < 1e-9
        assert float(axis.pitch) == pytest.approx(0.0, abs=1e-9)


def test_sarrus_plate_translates_along_leg_plane_intersection() -> None:
    analysis = analyze(mechanisms.build("sarrus"))
    plate = analysis.body_axes()["plate"]
    assert bool(plate.is_translation)
    assert math.isinf(float(plate.pitch))
    assert parallel(plate.direction, [0, 0, 1]) < 1e-9


def test_bennett_opposite_link_axis_is_common_perpendicular() -> None:
    a, alpha, beta, theta1 = 1.0, math.radians(40), math.radians(70), math.radians(50)
    b = a * math.sin(beta) / math.sin(alpha)
    ratio = math.sin((beta + alpha) / 2) / math.sin((beta - alpha) / 2)
    theta2 = 2 * math.atan(ratio / math.tan(theta1 / 2))
    frames = dh_frames(
        [(a, alpha), (b, beta), (a, alpha), (b, beta)], [theta1, theta2, -theta1, -theta2]
    )
    o = [f[:3, 3] for f in frames]
    # lines of links 1 and 3 (x-axes of DH frames 1 and 3)
    d1, d3 = o[1] - o[0], o[3] - o[2]
    normal = np.cross(d1, d3)
    s, t, _ = np.linalg.solve(np.column_stack([d1, -d3, normal]), o[2] - o[0])
    foot1, foot3 = o[0] + s * d1, o[2] + t * d3
    axis = analyze(mechanisms.build("bennett", theta1=theta1)).body_axes()["link2"]
    assert parallel(axis.direction, normal) < 1e-9
    assert distance_to_line(foot1, axis) < 1e-9
    assert distance_to_line(foot3, axis) < 1e-9
    assert abs(float(axis.pitch)) > 1e-3


def test_axes_do_not_depend_on_mode_scale() -> None:
    analysis = analyze(mechanisms.build("bennett"))
    u = analysis.modes[:, 0].reshape(-1, 3)
    first = analysis.layout.node_start[:-1]
    points = np.stack([analysis.node_positions[first + i] for i in range(3)], axis=1)
    ref = analysis.body_axes_batch(0)
    for factor in (3.7, -0.02, 1e4):
        vel = np.stack([factor * u[first + i] for i in range(3)], axis=1)
        axes = screw.axis_from_point_velocities(points, vel)
        sign = np.sign(factor)
        np.testing.assert_allclose(axes.direction, sign * ref.direction, atol=1e-10)
        np.testing.assert_allclose(axes.pitch, ref.pitch, atol=1e-10)
        np.testing.assert_allclose(axes.point, ref.point, atol=1e-9)
        np.testing.assert_allclose(axes.magnitude, abs(factor) * ref.magnitude, rtol=1e-10)


def test_relative_axes_pairs_and_errors() -> None:
    analysis = analyze(mechanisms.build("four_bar"))
    rel = analysis.relative_axes()
    assert set(rel) == {("crank", "coupler"), ("crank", "rocker"), ("coupler", "rocker")}
    ground = analysis.relative_axes(pairs=[("ground", "coupler")])[("ground", "coupler")]
    body = analysis.body_axes()["coupler"]
    np.testing.assert_allclose(ground.direction, body.direction, atol=1e-12)
    with pytest.raises(MechanismError, match="'wheel'"):
        analysis.relative_axes(pairs=[("crank", "wheel")])
    with pytest.raises(MechanismError, match="mode 3"):
        analysis.body_axes(mode=3)


# ----------------------------------------------------------------- singularities, idle
def test_change_point_is_singular_with_mobility_two() -> None:
    # parallelogram (ground = coupler, crank = rocker) folded flat
    flat = mechanisms.build(
        "four_bar", crank_angle=0.0, ground=1.0, crank=0.5, coupler=1.0, rocker=0.5
    )
    analysis = analyze(flat)
    assert analysis.mobility == 2
    assert analysis.singular is True
    nearby = analyze(
        mechanisms.build(
            "four_bar", crank_angle=0.2, ground=1.0, crank=0.5, coupler=1.0, rocker=0.5
        )
    )
    assert nearby.mobility == 1
    assert nearby.singular is False


@pytest.mark.parametrize(("name", "params"), [(n, p) for n, p, _, _ in CASES])
def test_regular_mechanisms_are_not_singular(name: str, params: dict) -> None:
    assert analyze(mechanisms.build(name, **params)).singular is False


def test_rocker_limit_position_is_input_singular() -> None:
    ground, crank, coupler, rocker = 1.0, 0.4, 1.0, 0.8
    reach = crank + coupler  # crank and coupler stretched in line: the rocker's limit
    phi = math.acos((ground**2 + reach**2 - rocker**2) / (2 * ground * reach))
    found = False
    for branch in (1, -1):
        kw = dict(
            crank_angle=phi,
            ground=ground,
            crank=crank,
            coupler=coupler,
            rocker=rocker,
            branch=branch,
        )
        mech = mechanisms.build("four_bar", input_joint="D", **kw)
        c = mech.joint("C").point
        if abs(np.linalg.norm(c) - reach) > 1e-9:
            continue
        found = True
        analysis = analyze(mech)
        assert analysis.mobility == 1 and analysis.singular is False
        assert analysis.input_singular is True
        assert analyze(mechanisms.build("four_bar", input_joint="A", **kw)).input_singular is False
    assert found
    assert analyze(mechanisms.build("four_bar", input_joint="D")).input_singular is False


def test_input_rates_of_the_four_bar() -> None:
    mech = mechanisms.build("four_bar", crank_angle=0.7)
    analysis = analyze(mech)
    rates = analysis.input_rates()
    assert rates.shape == (1, 1)
    crank = analysis.body_axes()["crank"]
    assert rates[0, 0] == pytest.approx(float(crank.magnitude * crank.direction[2]))


def test_rssr_idle_coupler_spin() -> None:
    analysis = analyze(rssr())
    assert analysis.mobility == 2
    assert analysis.idle == ("coupler",)
    assert analysis.effective_mobility == 1
    idle = analysis.idle_modes[:, 0]
    assert np.abs(analysis.constraint_matrix @ idle).max() < 1e-12
    modes = np.asarray(analysis.modes)
    # the idle spin lies in the mode space
    coef, *_ = np.linalg.lstsq(modes, idle, rcond=None)
    assert np.linalg.norm(modes @ coef - idle) < 1e-10 * np.linalg.norm(idle)
    assert analyze(mechanisms.build("four_bar")).idle == ()


def test_rest_bodies_in_a_mode_are_rest_not_noise():
    # at the door's closed dead point the pivot panels stand still: only folding moves
    ana = analyze(mechanisms.build("evolution_door", opening=0.0))
    axes = ana.body_axes(0)
    assert bool(axes["U1"].is_rest) and bool(axes["L1"].is_rest)
    assert bool(axes["U2"].is_rotation)
    # and the relative axis of the two pivot panels is rest too
    rel = ana.relative_axes(0, pairs=[("U1", "L1")])[("U1", "L1")]
    assert bool(rel.is_rest)


# ----------------------------------------------------------------- redundant rows, configs
def test_redundant_rows_are_the_out_of_plane_rows_of_the_closing_joint() -> None:
    analysis = analyze(mechanisms.build("four_bar"))
    rows = analysis.redundant_rows
    assert len(rows) == 3
    assert analysis.redundant_joints == {"D": ["tz", "rx", "ry"]}
    kept = np.setdiff1d(np.arange(analysis.layout.n_rows), rows)
    j = analysis.joint_matrix.toarray()[kept]
    assert np.linalg.matrix_rank(j) == len(kept) == analysis.rank


def test_analyze_configuration_matches_a_fresh_build() -> None:
    reference = mechanisms.build("four_bar", crank_angle=0.6)
    moved = mechanisms.build("four_bar", crank_angle=1.3)
    nodes = np.concatenate([b.points for b in moved.bodies])
    displaced = analyze_configuration(reference, nodes)
    fresh = analyze(moved)
    assert (displaced.mobility, displaced.redundant) == (fresh.mobility, fresh.redundant)
    a, b = displaced.body_axes_batch(0), fresh.body_axes_batch(0)
    np.testing.assert_allclose(np.abs(a.direction @ [0, 0, 1]), 1.0, atol=1e-12)
    np.testing.assert_allclose(a.point, b.point, atol=1e-9)
    assert displaced.singular is False
    flat = mechanisms.build(
        "four_bar", crank_angle=0.0, ground=1.0, crank=0.5, coupler=1.0, rocker=0.5
    )
    parallelogram = mechanisms.build(
        "four_bar", crank_angle=0.5, ground=1.0, crank=0.5, coupler=1.0, rocker=0.5
    )
    folded = analyze_configuration(parallelogram, np.concatenate([b.points for b in flat.bodies]))
    assert folded.mobility == 2 and folded.singular is True
    with pytest.raises(MechanismError, match="node_positions"):
        analyze_configuration(reference, nodes[:-1])


def test_analyze_trajectory_steps() -> None:
    reference = mechanisms.build("four_bar", crank_angle=0.6)
    steps = np.stack(
        [
            np.concatenate([b.points for b in mechanisms.build("four_bar", crank_angle=a).bodies])
            for a in (0.6, 0.8, 1.0)
        ]
    )
    results = analyze_trajectory(reference, steps)
    assert [r.mobility for r in results] == [1, 1, 1]
    assert [r.redundant for r in results] == [3, 3, 3]
    with pytest.raises(MechanismError, match="node_positions"):
        analyze_trajectory(reference, steps[0])


def test_analyze_rejects_bad_arguments() -> None:
    with pytest.raises(MechanismError, match="Mechanism"):
        analyze("four_bar")  # type: ignore[arg-type]
    with pytest.raises(MechanismError, match="tol"):
        analyze(mechanisms.build("four_bar"), tol=-1.0)
    with pytest.raises(MechanismError, match="method"):
        analyze(mechanisms.build("four_bar"), method="magic")
    with pytest.raises(MechanismError, match="no moving bodies"):
        analyze(Mechanism([], [], name="empty"))


def test_free_body_and_no_input() -> None:
    body = Body("b", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], shape=Shape.sphere([0, 0, 0], 0.1))
    for method in ("dense", "sparse"):
        analysis = analyze(Mechanism([body], [], allow_free=True), method=method)
        assert (analysis.mobility, analysis.redundant) == (6, 0)
        assert analysis.singular is False
        assert analysis.input_singular is None
        assert analysis.idle == ()


def test_other_joint_kinds_counts() -> None:
    """One body on each joint kind: mobility = 6 - constraints (independent rows)."""
    pts = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    shape = Shape.sphere([0.2, 0.2, 0], 0.1)
    kinds = {
        "revolute": {},
        "prismatic": {},
        "cylindrical": {},
        "spherical": {},
        "universal": {"axis2": [1, 0, 0]},
        "helical": {"lead": 0.01},
        "planar": {},
        "fixed": {},
    }
    for kind, extra in kinds.items():
        mech = Mechanism(
            [Body("b", pts, shape=shape)],
            [Joint("j", kind, "ground", "b", [0.1, 0.2, 0.3], [0, 0, 1], **extra)],
            input="j",
        )
        analysis = analyze(mech)
        expected = (
            6
            - {
                "revolute": 5,
                "prismatic": 5,
                "cylindrical": 4,
                "spherical": 3,
                "universal": 4,
                "helical": 5,
                "planar": 3,
                "fixed": 6,
            }[kind]
        )
        assert analysis.mobility == expected, kind
        assert analysis.redundant == 0
        if kind == "helical":
            axis = analysis.body_axes()["b"]
            assert float(axis.pitch) == pytest.approx(0.01 / (2 * math.pi), rel=1e-9)
            assert parallel(axis.direction, [0, 0, 1]) < 1e-12
        if kind == "prismatic":
            axis = analysis.body_axes()["b"]
            assert bool(axis.is_translation)
            assert parallel(axis.direction, [0, 0, 1]) < 1e-12


def random_loop(n_joints: int, seed: int, spherical: int = 0) -> Mechanism:
    """A closed loop of n joints with random points and axes (ground closes the loop).

    The first ``spherical`` joints are spherical, the rest revolute. Any such description is
    assembled (the joint points define the bodies), and generic with probability 1.
    """
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n_joints))
    points = np.column_stack([np.cos(angles), np.sin(angles), 0.3 * rng.normal(size=n_joints)])
    bodies, joints = [], []
    names = ["ground"] + [f"b{i}" for i in range(1, n_joints)] + ["ground"]
    for i in range(1, n_joints):
        p, q = points[i - 1], points[i]
        third = 0.5 * (p + q) + 0.3 * rng.normal(size=3)
        bodies.append(Body(f"b{i}", [p, q, third], shape=Shape.cylinder(p, q, 0.01)))
    for i in range(n_joints):
        kind = "spherical" if i < spherical else "revolute"
        axis = rng.normal(size=3)
        joints.append(Joint(f"J{i}", kind, names[i], names[i + 1], points[i], axis))
    return Mechanism(bodies, joints, input="J0")


@settings(max_examples=30)
@given(n_joints=st.integers(3, 9), seed=st.integers(0, 10_000), spherical=st.integers(0, 2))
def test_generic_loops_follow_the_grubler_count(n_joints: int, seed: int, spherical: int):
    """Generic loops have full-rank constraints: mobility and redundancy from counting."""
    mech = random_loop(n_joints, seed, spherical=min(spherical, n_joints - 1))
    count = mech.grubler  # 6 (n - 1) - sum of constraints
    for method in ("dense", "sparse"):
        analysis = analyze(mech, method=method)
        assert analysis.mobility == max(count, 0)
        assert analysis.redundant == max(-count, 0)


def all_kinds_mechanism() -> Mechanism:
    """A tree with one joint of every kind (plus a 4-node body), in a generic pose."""
    rng = np.random.default_rng(7)
    kinds = {
        "revolute": {},
        "prismatic": {},
        "cylindrical": {},
        "spherical": {},
        "universal": {},
        "helical": {"lead": 0.05},
        "planar": {},
        "fixed": {},
    }
    bodies, joints, parent = [], [], "ground"
    for i, (kind, extra) in enumerate(kinds.items()):
        pts = rng.normal(size=(4 if i == 2 else 3, 3))
        name = f"b{i}"
        bodies.append(Body(name, pts, shape=Shape.sphere(pts[0], 0.1)))
        axis = rng.normal(size=3)
        if kind == "universal":
            other = rng.normal(size=3)
            extra = {"axis2": other - axis * (other @ axis) / (axis @ axis)}
        joints.append(Joint(f"j{i}", kind, parent, name, rng.normal(size=3), axis, **extra))
        parent = name
    return Mechanism(bodies, joints, input="j0")


def test_joint_rows_are_derivatives_of_the_position_residuals() -> None:
    """The second-order test needs residuals whose derivative is exactly J (every kind)."""
    from workbench.kinematics.constraints import joint_matrix
    from workbench.kinematics.obstruction import joint_residuals

    mech = all_kinds_mechanism()
    jm, _ = joint_matrix(mech)
    rng = np.random.default_rng(3)
    twists = rng.normal(size=(len(mech.bodies), 6))
    h = 1e-6
    numeric = (joint_residuals(mech, twists, h) - joint_residuals(mech, twists, -h)) / (2 * h)
    np.testing.assert_allclose(numeric, jm @ twists.ravel(), atol=1e-8)
    np.testing.assert_allclose(joint_residuals(mech, twists, 0.0), 0.0, atol=1e-14)


def test_all_kinds_tree_counts_and_dense_sparse_agreement() -> None:
    mech = all_kinds_mechanism()
    expected = sum(6 - j.n_constraints for j in mech.joints)  # a tree: no redundancy
    dense, sparse = analyze(mech, method="dense"), analyze(mech, method="sparse")
    assert dense.mobility == sparse.mobility == expected
    assert dense.redundant == sparse.redundant == 0
    angles = la.subspace_angles(np.asarray(dense.modes), np.asarray(sparse.modes))
    assert np.max(angles) < 1e-8
    c = dense.constraint_matrix
    assert np.abs(c @ np.asarray(dense.modes)).max() < 1e-9
