"""The mechanism library against known answers (``shared/reference/benchmarks.md``).

Slider-crank, helical joint, RSSR and free body against closed forms (or finite
differences of the exact closure); every registered mechanism against the general facts:
the relative ISA of two joined bodies is their joint's motion, the three-axes theorem holds
for every triple of bodies (ground included), and nothing is NaN along the input range.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import mechanisms
from mechanisms.library import free_body_rotation, rssr_points, slider_crank_points
from workbench.errors import MechanismError
from workbench.model import GROUND, Body, Joint, Mechanism, Shape
from workbench.screw import ScrewAxis

kinematics = pytest.importorskip("workbench.kinematics")
analyze = kinematics.analyze

N_CONFIGS = 50

#: Input coordinate (builder parameter) and its range for every registered mechanism.
INPUT_RANGES: dict[str, tuple[str, float, float]] = {
    "bennett": ("theta1", 0.0, 2 * math.pi),
    "chain": ("angle", -1.2, 1.2),
    "evolution_door": ("opening", 0.0, math.pi / 2),
    "four_bar": ("crank_angle", 0.0, 2 * math.pi),
    "free_body": ("angle", 0.0, 2 * math.pi),
    "helical": ("angle", -2 * math.pi, 2 * math.pi),
    "rotating_squares": ("angle", 0.0, math.pi / 4),
    "rssr": ("crank_angle", 0.0, 2 * math.pi),
    "sarrus": ("angle", 0.05, 1.5),
    "slider_crank": ("crank_angle", 0.0, 2 * math.pi),
    "spherical_four_bar": ("crank_angle", 0.0, 2 * math.pi),
}


# ----------------------------------------------------------------------------- helpers
def _parallel(n: np.ndarray, a: np.ndarray, tol: float) -> bool:
    return float(np.linalg.norm(np.cross(n, a))) <= tol


def _on_line(axis: ScrewAxis, p: np.ndarray, tol: float) -> bool:
    r = p - np.asarray(axis.point)
    n = np.asarray(axis.direction)
    return float(np.linalg.norm(r - (r @ n) * n)) <= tol


class ModeTwists:
    """Body twists of one mode (ω, velocity of the body point at the origin), for checks."""

    def __init__(self, result, mode: int) -> None:
        mech = result.mechanism
        t = result.modes.twists_node1(mode)[0]  # (B, 6): rotation, node-1 displacement
        self.omega = {GROUND: np.zeros(3)}
        self.v0 = {GROUND: np.zeros(3)}
        for b, body in enumerate(mech.bodies):
            w = t[b, :3]
            self.omega[body.name] = w
            self.v0[body.name] = t[b, 3:] - np.cross(w, body.points[0])
        self.size = max(float(np.abs(b.points).max()) for b in mech.bodies)
        self.scale = max(
            float(np.linalg.norm(self.omega[n]) * self.size + np.linalg.norm(self.v0[n]))
            for n in self.omega
        )

    def relative_is_negligible(self, i: str, j: str, point: np.ndarray) -> bool:
        w = self.omega[j] - self.omega[i]
        v = self.v0[j] - self.v0[i] + np.cross(w, point)
        return float(np.linalg.norm(w) * self.size + np.linalg.norm(v)) <= 1e-8 * self.scale


def check_joint_motion(joint: Joint, axis: ScrewAxis, size: float) -> None:
    """Assert that the relative ISA ``axis`` of a joint's bodies is the joint's motion."""
    tol = 1e-6
    a, p = joint.axis, joint.point
    d = np.asarray(axis.direction)
    h = float(axis.pitch)
    label = f"joint {joint.name} ({joint.kind}): {axis!r}"
    if joint.kind == "fixed":
        raise AssertionError(f"{label}: a fixed joint allows no relative motion")
    if joint.kind == "prismatic":
        assert axis.is_translation and _parallel(d, a, tol), label
        return
    if joint.kind == "planar" and axis.is_translation:
        assert abs(float(d @ a)) <= tol, label
        return
    if joint.kind == "cylindrical" and axis.is_translation:
        assert _parallel(d, a, tol), label
        return
    assert axis.is_rotation, label
    assert _on_line(axis, p, tol * max(size, float(np.linalg.norm(axis.point)))), label
    if joint.kind in ("revolute", "helical", "cylindrical", "planar"):
        assert _parallel(d, a, tol), label
    if joint.kind == "universal":
        assert abs(float(d @ np.cross(a, joint.axis2))) <= tol, label
    if joint.kind == "helical":
        assert math.isclose(h, joint.pitch, rel_tol=1e-6, abs_tol=tol * size), label
    elif joint.kind != "cylindrical":
        assert abs(h) <= tol * size, label


def _normal_residual(m: np.ndarray, n: np.ndarray, p: np.ndarray, length: float) -> float:
    """How far the lines (directions n, points p) miss a common normal of direction m."""
    coplanarity = float(np.abs(n @ m).max())
    basis = np.linalg.svd(np.eye(3) - np.outer(m, m))[0][:, :2].T  # the plane ⟂ m
    lines = []
    for k in range(3):
        dk = basis @ n[k]
        if np.linalg.norm(dk) < 0.5:
            return math.inf
        lines.append((basis @ p[k], dk / np.linalg.norm(dk)))
    # the point q of the plane ⟂ m closest (least squares) to the three projected lines
    a_mat = sum(np.eye(2) - np.outer(dk, dk) for _, dk in lines)
    rhs = sum((np.eye(2) - np.outer(dk, dk)) @ pk for pk, dk in lines)
    q, *_ = np.linalg.lstsq(a_mat, rhs, rcond=None)
    miss = max(float(np.linalg.norm((np.eye(2) - np.outer(dk, dk)) @ (q - pk))) for pk, dk in lines)
    return max(coplanarity, miss / max(length, float(np.linalg.norm(q))))


def three_axes_residual(axes: list[ScrewAxis]) -> float:
    """Distance by which three rotation axes miss having a common normal (0 if they do).

    A common normal of direction m is perpendicular to all three directions and meets all
    three lines, so in the plane perpendicular to m the projected lines are concurrent. The
    candidate directions m: the normal of the best-fit plane of the directions, the cross
    products of pairs of directions, and (for nearly parallel axes, whose common normals
    lie in the plane through their traces) the direction of the line through the traces.
    Returns the smallest relative residual over the candidates.
    """
    n = np.array([np.asarray(ax.direction) for ax in axes])
    p = np.array([np.asarray(ax.point) for ax in axes])
    length = max(1.0, float(np.abs(p).max()))
    _, _, vt = np.linalg.svd(n)
    candidates = [vt[2]]
    for a, b in itertools.combinations(range(3), 2):
        cross = np.cross(n[a], n[b])
        if np.linalg.norm(cross) > 1e-12:
            candidates.append(cross / np.linalg.norm(cross))
    e = vt[0]
    traces = p - np.outer(p @ e, e)
    spread = traces - traces.mean(axis=0)
    if np.abs(spread).max() > 1e-12 * length:
        t = np.linalg.svd(spread)[2][0]
        t = t - (t @ e) * e
        candidates.append(t / np.linalg.norm(t))
    return min(_normal_residual(m, n, p, length) for m in candidates)


def build_along_range(name: str, count: int = N_CONFIGS):
    parameter, lo, hi = INPUT_RANGES[name]
    for value in np.linspace(lo, hi, count):
        yield float(value), mechanisms.build(name, **{parameter: float(value)})


# ------------------------------------------------------------------ every mechanism
def test_every_registered_mechanism_has_an_input_range():
    missing = sorted(set(mechanisms.names()) - set(INPUT_RANGES))
    assert not missing, f"add the input coordinate and range of {missing} to INPUT_RANGES"


def test_describe_gives_a_line_and_documented_parameters_with_units():
    for name in ("evolution_door", "slider_crank", "rssr", "helical", "free_body"):
        info = mechanisms.describe(name)
        assert info["description"] and "\n" not in info["description"]
        assert info["parameters"], name
        for parameter, (_default, doc) in info["parameters"].items():
            assert doc.endswith("]."), (name, parameter, doc)  # the unit in brackets


@pytest.mark.parametrize(
    "name",
    # the 4 x 4 lattice of squares: every pair of bodies at 50 poses
    [pytest.param(n, marks=pytest.mark.slow) if n == "rotating_squares" else n
     for n in sorted(INPUT_RANGES)],
)
def test_analysis_along_the_input_range(name):
    """No NaN, joints' relative axes = joint motion, three-axes theorem, every mode."""
    if name not in mechanisms.names():
        pytest.fail(f"{name} is in INPUT_RANGES but not registered")
    checked_joints = checked_triples = 0
    for k, (value, mech) in enumerate(build_along_range(name)):
        result = analyze(mech)
        assert result.mobility >= 1, (name, value)
        names = [GROUND, *mech.body_names]
        pairs = list(itertools.combinations(names, 2))
        triples_every = 1 if len(names) <= 6 else 10  # the large lattice: every 10th config
        for mode in range(result.mobility):
            body_axes = result.body_axes(mode)
            rel = result.relative_axes(mode, pairs=pairs)
            for axis in [*body_axes.values(), *rel.values()]:
                for field in (axis.direction, axis.point, axis.pitch, axis.magnitude):
                    assert not np.any(np.isnan(field)), (name, value, mode)
            twists = ModeTwists(result, mode)
            for joint in mech.joints:
                if twists.relative_is_negligible(joint.parent, joint.child, joint.point):
                    continue
                pair = (joint.parent, joint.child)
                # an undirected line and its pitch do not depend on the order of the pair
                axis = rel[pair] if pair in rel else rel[pair[::-1]]
                check_joint_motion(joint, axis, twists.size)
                checked_joints += 1
            if k % triples_every:
                continue
            for i, j, l in itertools.combinations(names, 3):
                trio = [rel[(i, j)], rel[(j, l)], rel[(i, l)]]
                if any(
                    twists.relative_is_negligible(x, y, np.zeros(3))
                    for x, y in ((i, j), (j, l), (i, l))
                ) or not all(bool(ax.is_rotation) for ax in trio):
                    continue
                residual = three_axes_residual(trio)
                assert residual < 1e-6, (name, value, mode, (i, j, l), residual)
                checked_triples += 1
    print(f"{name}: {checked_joints} joint axes, {checked_triples} triples checked")
    if mech.joints:
        assert checked_joints > 0
    if len(mech.bodies) >= 2:
        assert checked_triples > 0


def test_three_axes_check_can_fail():
    z = np.array([0.0, 0.0, 1.0])
    good = [ScrewAxis(z, [x, 2 * x, 0.0], 0.0, 1.0) for x in (0.0, 1.0, 3.0)]
    assert three_axes_residual(good) < 1e-12
    bad = [*good[:2], ScrewAxis(z, [3.0, 5.0, 0.0], 0.0, 1.0)]
    assert three_axes_residual(bad) > 1e-2
    n1, n2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    n3 = (n1 + n2) / math.sqrt(2)
    spatial = [ScrewAxis(n1, [0, 0, 1.0], 0.1, 1.0), ScrewAxis(n2, [0, 0, 2.0], 0.0, 1.0),
               ScrewAxis(n3, [0, 0, -1.0], 0.3, 1.0)]
    assert three_axes_residual(spatial) < 1e-12  # common normal: the z-axis
    skewed = [*spatial[:2], ScrewAxis(n3, [0.5, -0.5, -1.0], 0.3, 1.0)]
    assert three_axes_residual(skewed) > 0.1


# ----------------------------------------------------------------------- slider-crank
@pytest.mark.parametrize("offset", [0.0, 0.04])
def test_slider_crank_velocity_and_instant_centre(offset):
    r, l = 0.1, 0.35
    for phi in np.linspace(0.0, 2 * math.pi, N_CONFIGS, endpoint=False):
        mech = mechanisms.build("slider_crank", crank_angle=phi, crank=r, rod=l, offset=offset)
        result = analyze(mech)
        assert result.mobility == 1 and result.redundant == 3
        axes = result.body_axes(0)
        crank, rod, slider = axes["crank"], axes["rod"], axes["slider"]
        omega = float(crank.magnitude * crank.direction[2])
        assert _on_line(crank, np.zeros(3), 1e-12) and abs(crank.pitch) < 1e-12
        rise = offset - r * math.sin(phi)
        root = math.sqrt(l * l - rise * rise)
        if offset == 0.0:  # benchmarks.md
            expected = -r * math.sin(phi) * (1 + r * math.cos(phi) / root)
        else:  # d/dφ of x_B = r cos φ + √(l² − (e − r sin φ)²)
            expected = -r * math.sin(phi) + r * math.cos(phi) * rise / root
        v_b = float(slider.magnitude * slider.direction[0]) if slider.is_translation else 0.0
        assert math.isclose(v_b / omega, expected, abs_tol=1e-9), phi
        if abs(expected) > 1e-6:
            assert slider.is_translation and abs(slider.direction[1]) < 1e-9
        x_b = mech.joint("wrist_pin").point[0]
        if abs(math.cos(phi)) > 0.05:
            centre = np.array([x_b, x_b * math.tan(phi), 0.0])  # crank line ∩ normal at B
            assert rod.is_rotation and _on_line(rod, centre, 1e-9), phi
            assert abs(rod.direction[2]) == pytest.approx(1.0) and abs(rod.pitch) < 1e-12
    if offset == 0.0:  # crank vertical: the rod translates instantaneously
        mech = mechanisms.build("slider_crank", crank_angle=math.pi / 2, crank=r, rod=l)
        assert analyze(mech).body_axes(0)["rod"].is_translation


def test_slider_crank_closure_points():
    o, a, b = slider_crank_points(0.7, 0.1, 0.35, 0.02)
    assert math.isclose(np.linalg.norm(a - o), 0.1) and math.isclose(np.linalg.norm(b - a), 0.35)
    assert b[1] == 0.02 and b[0] > a[0]
    _, _, b2 = slider_crank_points(0.7, 0.1, 0.35, 0.02, branch=-1)
    assert b2[0] < a[0] and math.isclose(np.linalg.norm(b2 - a), 0.35)


@pytest.mark.parametrize(
    ("params", "word"),
    [
        ({"crank": -0.1}, "crank"),
        ({"rod": 0.0}, "rod"),
        ({"crank": 0.3, "rod": 0.2, "crank_angle": math.pi / 2}, "cannot close"),
        ({"offset": 0.5, "rod": 0.35}, "cannot close"),
        ({"branch": 0}, "branch"),
        ({"slider_size": -1.0}, "slider_size"),
    ],
)
def test_slider_crank_rejects_nonsense(params, word):
    with pytest.raises(MechanismError, match=word):
        mechanisms.build("slider_crank", **params)


# ---------------------------------------------------------------------------- helical
@pytest.mark.parametrize("lead", [0.005, -0.012, 0.3])
def test_helical_pitch_is_lead_over_two_pi(lead):
    for angle in np.linspace(-2 * math.pi, 2 * math.pi, 7):
        mech = mechanisms.build("helical", angle=angle, lead=lead)
        result = analyze(mech)
        assert result.mobility == 1 and result.redundant == 0
        nut = result.body_axes(0)["nut"]
        assert math.isclose(float(nut.pitch), lead / (2 * math.pi), rel_tol=1e-9)
        assert _parallel(nut.direction, np.array([0.0, 0.0, 1.0]), 1e-12)
        assert _on_line(nut, np.zeros(3), 1e-12)
    assert math.isclose(0.005 / (2 * math.pi), 7.958e-4, rel_tol=1e-4)


def test_helical_pose_advances_by_the_lead():
    lead, h = 0.005, 1e-6
    pts = [mechanisms.build("helical", angle=a, lead=lead).body("nut").points for a in (1.0 - h,
                                                                                           1.0 + h)]
    vel = (pts[1] - pts[0]) / (2 * h)  # per radian of the joint
    np.testing.assert_allclose(vel[:, 2], lead / (2 * math.pi), rtol=1e-6)
    with pytest.raises(MechanismError, match="lead"):
        mechanisms.build("helical", lead=0.0)
    with pytest.raises(MechanismError, match="radius"):
        mechanisms.build("helical", radius=-1.0)


# ------------------------------------------------------------------------------- RSSR
def _rocker_rate(phi: float, h: float = 1e-6) -> float:
    """dχ/dφ of the default RSSR by central differences of the exact closure."""
    args = (0.1, 0.4, 0.2, 0.3, 0.15, math.pi / 2)
    chi = [rssr_points(phi + s, *args)[5] for s in (-h, h)]
    return (math.remainder(chi[1] - chi[0], 2 * math.pi)) / (2 * h)


def test_rssr_mobility_two_with_the_idle_spin():
    for phi in np.linspace(0.0, 2 * math.pi, 12, endpoint=False):
        mech = mechanisms.build("rssr", crank_angle=phi)
        result = analyze(mech)
        assert result.mobility == 2 and result.redundant == 0
        assert result.idle == ("coupler",) and result.effective_mobility == 1
        twists = result.modes.twists_node1()  # (2, B, 6)
        crank_rate = twists[:, 0, 2]  # ψ_z of the crank per mode
        # the combination with the crank at rest is the idle spin
        c = np.array([crank_rate[1], -crank_rate[0]])
        spin = np.tensordot(c, twists, axes=1)  # (B, 6)
        b, c_point = mech.joint("B").point, mech.joint("C").point
        scale = np.abs(spin).max()
        assert np.abs(spin[[0, 2]]).max() < 1e-9 * scale  # crank and rocker at rest
        coupler = mech.body("coupler")
        omega = spin[1, :3]
        v_b = spin[1, 3:] + np.cross(omega, b - coupler.points[0])
        assert np.linalg.norm(v_b) < 1e-9 * scale  # rotation about a line through B ...
        assert _parallel(omega / np.linalg.norm(omega), (c_point - b) / 0.4, 1e-9)  # ... to C
        # input-output: the rocker rate per crank rate is the closure's dχ/dφ in any mode
        k = int(np.argmax(np.abs(crank_rate)))
        u = mech.joint("D").axis
        ratio = float(twists[k, 2, :3] @ u) / crank_rate[k]
        assert math.isclose(ratio, _rocker_rate(phi), rel_tol=1e-6, abs_tol=1e-8), phi


def test_rssr_closure_points():
    for phi in np.linspace(0.0, 2 * math.pi, 13):
        a0, b, c, d0, u, _ = rssr_points(phi, 0.1, 0.4, 0.2, 0.3, 0.15, math.pi / 2, -1)
        assert math.isclose(np.linalg.norm(b - a0), 0.1)
        assert math.isclose(np.linalg.norm(c - b), 0.4)
        assert math.isclose(np.linalg.norm(c - d0), 0.2)
        assert abs((c - d0) @ u) < 1e-12 and abs(b[2]) < 1e-15


@pytest.mark.parametrize(
    ("params", "word"),
    [
        ({"coupler": 0.05}, "cannot close"),
        ({"rocker": 2.0}, "cannot close"),
        ({"crank": -0.1}, "crank"),
        ({"ground": 0.0}, "ground"),
        ({"twist": 0.0}, "twist"),
        ({"branch": 2}, "branch"),
    ],
)
def test_rssr_rejects_nonsense(params, word):
    with pytest.raises(MechanismError, match=word):
        mechanisms.build("rssr", **params)


# -------------------------------------------------------------------------- free body
def test_free_body_is_a_free_asymmetric_body():
    sizes = (0.3, 0.2, 0.1)
    params = dict(angle=0.9, size_x=sizes[0], size_y=sizes[1], size_z=sizes[2], density=800.0)
    assert mechanisms.builder("free_body")(**params).allow_free
    mech = mechanisms.build("free_body", **params)
    assert mech.joints == () and mech.input is None
    body = mech.body("body")
    mass = 800.0 * math.prod(sizes)
    assert math.isclose(body.mass, mass)
    np.testing.assert_allclose(body.center_of_mass, 0.0, atol=1e-15)
    rot = free_body_rotation(0.9)
    principal = rot.T @ body.inertia @ rot
    a, b, c = sizes
    np.testing.assert_allclose(
        principal, np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * mass / 12, atol=1e-12
    )
    assert len(set(np.round(np.diag(principal), 12))) == 3  # asymmetric
    result = analyze(mech)
    assert result.mobility == 6 and result.redundant == 0
    twists = result.modes.twists_node1().reshape(6, 6)
    assert np.linalg.matrix_rank(twists) == 6  # every twist is a motion


def test_allow_free_keeps_the_other_checks():
    shape = Shape.box([0, 0, 0], [1, 1, 1])
    body = Body("b", np.eye(3), shape=shape)
    with pytest.raises(MechanismError, match="duplicate"):
        Mechanism([body, body], [], allow_free=True)
    with pytest.raises(MechanismError, match="unknown"):
        Mechanism(
            [body], [Joint("j", "spherical", "ground", "nobody", [0, 0, 0])], allow_free=True
        )
    with pytest.raises(MechanismError, match="size_x"):
        mechanisms.build("free_body", size_x=0.0)
    with pytest.raises(MechanismError, match="not connected"):
        Mechanism([body], [])
