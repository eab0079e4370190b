"""Exudyn time integration and the per-step screw analysis (issue 5).

Reference values: Exudyn's own DOF count, the door's closure relation
(evolution-door.md), energy conservation, measured convergence orders.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import mechanisms
from workbench.bridge import FreeMotion, SmoothStroke, build_model, integrate, simulate
from workbench.errors import SimulationError, WorkbenchError
from workbench.kinematics import analyze, assembled_mobility
from workbench.motion import Loads
from workbench.motion.axes import mode_axes, numerical_twists
from workbench.motion.energy import energies
from workbench.motion.points import characteristic_points, joint_coordinates
from workbench.motion.tables import axes_csv
from workbench.motion.trajectory import Trajectory
from workbench.motion.validation import validate

DOOR_OPENING = 0.08  # away from the closed dead point
DOOR_STROKE = (0.0, 0.5)


def _door():
    return mechanisms.build("evolution_door", opening=DOOR_OPENING)


# --------------------------------------------------------------------------- model
@pytest.mark.parametrize("name", mechanisms.names())
def test_exudyn_dof_equals_kinematic_mobility(name):
    mech = mechanisms.build(name)
    model = build_model(mech)
    dof = model.mbs.ComputeSystemDegreeOfFreedom()
    assert int(dof["redundantConstraints"]) == 0
    assert int(dof["degreeOfFreedom"]) == analyze(mech).mobility


def test_released_constraints_are_the_physical_excess():
    for name in ("four_bar", "bennett", "spherical_four_bar", "sarrus", "evolution_door"):
        mech = mechanisms.build(name)
        model = build_model(mech)
        assert len(model.released_rows) == analyze(mech).redundant, name
    # planar four-bar: the closing joint keeps only its in-plane translations
    model = build_model(mechanisms.build("four_bar"))
    assert sorted(r.label for r in model.released_rows) == ["D.rx", "D.ry", "D.tz"]


@pytest.mark.parametrize("lead", [0.005, -0.02])
def test_helical_joint_advances_one_lead_per_turn(lead):
    mech = mechanisms.build("helical", lead=lead)
    traj = simulate(mech, t_end=0.5, step=1e-3)
    turn = joint_coordinates(traj)["screw"]
    assert abs(turn[-1]) > 1.0
    # the nut advances lead/2π per radian along z (the screw axis), exactly
    advance = traj.positions[:, 0, 2] - traj.positions[0, 0, 2]
    np.testing.assert_allclose(advance, lead / (2 * math.pi) * turn, atol=1e-9)
    axes = traj.body_axes()["nut"]
    moving = axes.is_rotation
    assert moving[1:-1].all()
    np.testing.assert_allclose(axes.pitch[moving], lead / (2 * math.pi), rtol=1e-9)
    np.testing.assert_allclose(np.abs(axes.direction[moving, 2]), 1.0, atol=1e-12)
    np.testing.assert_allclose(axes.point[moving, :2], 0.0, atol=1e-9)


# --------------------------------------------------------------------------- accuracy
def _twist_error(traj: Trajectory) -> float:
    w, v, valid = numerical_twists(traj, 2)
    err_w = np.abs(w - traj.angular_velocities)[valid].max()
    err_v = np.abs(v - traj.velocities)[valid].max()
    return max(err_w, err_v)


@pytest.mark.parametrize(
    ("name", "params", "stroke"),
    [
        ("four_bar", {}, (0.0, 1.0)),
        ("bennett", {}, (0.0, 0.6)),
        ("evolution_door", {"opening": DOOR_OPENING}, DOOR_STROKE),
    ],
)
def test_numerical_twists_converge_with_order_two(name, params, stroke, stroke_run):
    errors, angles = [], []
    for h in (2e-3, 1e-3, 5e-4):
        traj = stroke_run(name, params, t_end=1.0, step=h, stroke=stroke)
        errors.append(_twist_error(traj))
        angles.append(validate(traj).worst("numerical")["angle"])
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    orders = [math.log2(r) for r in ratios]
    assert all(1.7 < p < 2.3 for p in orders), (errors, orders)
    # axis directions follow (where they are not degenerate)
    if angles[0] > 1e-12:
        assert 2.5 < angles[0] / angles[1] < 5.5, angles
    # first order differences really are first order
    traj = stroke_run(name, params, t_end=1.0, step=1e-3, stroke=stroke)
    w1, _, valid = numerical_twists(traj, 1)
    err1 = np.abs(w1 - traj.angular_velocities)[valid].max()
    assert err1 > 10 * _twist_error(traj)


@pytest.mark.parametrize(
    ("name", "params", "stroke", "step"),
    [
        ("four_bar", {}, (0.0, 1.0), 1e-3),
        ("bennett", {}, (0.0, 0.6), 2e-4),
        ("evolution_door", {"opening": DOOR_OPENING}, DOOR_STROKE, 2.5e-4),
    ],
)
def test_closed_form_matches_kinematic_modes(name, params, stroke, step, stroke_run):
    traj = stroke_run(name, params, t_end=1.0, step=step, stroke=stroke)
    report = validate(traj)
    worst = report.worst("modes")
    assert worst["angle"] <= 1e-8 and worst["distance"] <= 1e-8 and worst["pitch"] <= 1e-8, (
        worst
    )
    assert report.velocity_residual < 1e-6
    # every stored velocity state is a multiple of the mode (mobility 1)
    assert assembled_mobility(traj.mechanism) == 1


def test_mode_axes_equal_nodal_method_at_the_start():
    # at t = 0 the configuration is the assembled one: compare with workbench.kinematics
    mech = _door()
    traj = simulate(mech, t_end=0.2, step=1e-3, drive=FreeMotion(0.7))
    modal = mode_axes(traj)
    nodal = analyze(mech).body_axes(0)
    for name in traj.body_names:
        a, b = modal[name][0], nodal[name]
        cos = float(np.dot(a.direction, b.direction))
        assert abs(abs(cos) - 1.0) < 1e-10
        assert np.linalg.norm(np.cross(a.point - b.point, b.direction)) < 1e-10
        assert abs(float(a.pitch - b.pitch)) < 1e-10


# --------------------------------------------------------------------------- door physics
def test_door_integrated_motion_reproduces_the_closure_relation(stroke_run):
    a = 1.0
    traj = stroke_run("evolution_door", {"opening": DOOR_OPENING}, t_end=1.0, step=5e-4,
                      stroke=DOOR_STROKE)
    theta = DOOR_OPENING + joint_coordinates(traj)["J1"]
    assert theta[-1] == pytest.approx(DOOR_OPENING + DOOR_STROKE[1], abs=1e-6)
    psi = math.pi / 4 - theta
    beta = np.arccos(math.sqrt(2) / np.cos(psi) - 1.0)
    expected = np.stack(
        [a * (1 - np.tan(psi)), np.full_like(psi, a), a / math.sqrt(2) * np.sin(beta)], axis=1
    )
    # the handle corner M is the third characteristic point of U2 and of L2
    pts = characteristic_points(traj)
    for body in ("U2", "L2"):
        b = traj.body_names.index(body)
        np.testing.assert_allclose(pts[:, b, 2], expected, atol=5e-6)
    # the pivots counter-rotate
    np.testing.assert_allclose(joint_coordinates(traj)["J5"], -joint_coordinates(traj)["J1"],
                               atol=1e-6)


def test_free_door_run_conserves_energy_and_is_gravity_neutral():
    mech = _door()
    g = (0.0, -9.81, 0.0)
    traj = simulate(mech, t_end=1.0, step=1e-3, drive=FreeMotion(0.5), gravity=g)
    ke, pe = energies(traj, g)
    assert np.ptp(pe) < 1e-9 * mech.bodies[0].mass * 9.81  # sum of panel heights constant
    assert np.ptp(ke) / ke[0] < 1e-4
    report = validate(traj, gravity=g)
    assert report.energy["relative_drift"] < 1e-4
    # the input really moved, at the requested initial rate
    rate0 = np.gradient(joint_coordinates(traj)["J1"], traj.time)[0]
    assert rate0 == pytest.approx(0.5, rel=1e-2)


# --------------------------------------------------------------------------- errors, I/O
def test_solver_failure_gives_a_clear_error():
    # driving the door far past its open dead point is impossible
    with pytest.raises(SimulationError, match="evolution_door"):
        simulate(_door(), t_end=0.5, step=1e-3, stroke=(0.0, 2.5))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"t_end": -1.0}, "t_end"),
        ({"step": 0.0}, "step"),
        ({"t_end": 1.0, "step": 0.3}, "integer"),
        ({"drive": "fast"}, "drive"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(WorkbenchError, match=match):
        simulate(_door(), **kwargs)


def test_no_files_written_and_save_load_roundtrip(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    traj = simulate(mechanisms.build("four_bar"), t_end=0.1, step=1e-3,
                    drive=SmoothStroke(0.0, 0.2, 0.1))
    assert os.listdir(tmp_path) == []
    path = tmp_path / "run.npz"
    traj.save(path)
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.positions, traj.positions)
    assert back.body_names == traj.body_names
    assert back.provenance.solver.step == pytest.approx(1e-3)
    assert back.provenance == traj.provenance
    assert traj.provenance.drive == SmoothStroke(0.0, 0.2, 0.1)
    assert traj.provenance.loads == Loads(None, ()) and traj.provenance.starts_at_assembly
    # the layout of the file's metadata (as files written before: they read back the same)
    assert list(traj.provenance.to_dict()) == [
        "starts_at_assembly", "solver", "drive", "released_constraints", "exudyn_version",
        "gravity", "forces"]
    assert traj.provenance.to_dict()["drive"] == {"kind": "smooth_stroke", "start": 0.0,
                                                  "stop": 0.2, "duration": 0.1}
    a, b = traj.body_axes()["coupler"], back.body_axes()["coupler"]
    np.testing.assert_array_equal(a.point, b.point)
    text = axes_csv(traj, tmp_path / "axes.csv")
    lines = text.splitlines()
    assert lines[0].startswith("step,time,kind,body_i,body_j,motion")
    assert len(lines) == 1 + traj.n_steps * (3 + 2)  # 3 body axes + 2 joined pairs per step
    with pytest.raises(WorkbenchError, match="not a workbench trajectory"):
        Trajectory.load(tmp_path / "axes.csv")


# --------------------------------------------------------------------------- default strokes
@pytest.mark.parametrize(
    ("name", "param", "factor", "bodies"),
    [
        ("evolution_door", "opening", 1.0, None),
        ("four_bar", "crank_angle", 1.0, None),
        ("bennett", "theta1", 1.0, None),
        ("sarrus", "angle", 1.0, None),
        ("slider_crank", "crank_angle", 1.0, None),
        ("rssr", "crank_angle", 1.0, ("crank", "rocker")),  # the coupler spin is idle
    ],
)
def test_default_stroke_ends_where_the_builder_puts_the_target(name, param, factor, bodies):
    mech = mechanisms.build(name)
    lo, hi = mech.input_range
    traj = simulate(mech, t_end=1.0, step=1e-3)
    stroke = joint_coordinates(traj)[mech.input][-1]
    value = mech.input_value + stroke
    # the stroke stays 5 % of the range away from both ends (dead points live there)
    margin = 0.05 * (hi - lo)
    assert lo + margin - 1e-6 <= value <= hi - margin + 1e-6
    assert abs(stroke) > 0.4 * (hi - lo)
    target = mechanisms.build(name, **{param: mech.parameters[param] + factor * stroke})
    pts = characteristic_points(traj)[-1]
    for b, body in enumerate(mech.bodies):
        if bodies is None or body.name in bodies:
            np.testing.assert_allclose(pts[b], target.bodies[b].points[:3], atol=2e-5)


def test_redundant_constraints_are_rechosen_where_the_first_choice_fails():
    # Bennett's components released at θ1 = 50° (J4.tz, J4.rx, J4.ry) stop being redundant
    # near θ1 = π; a free run through there is continued with a new choice (segments)
    traj = simulate(mechanisms.build("bennett"), t_end=2.0, step=1e-3,
                    drive=FreeMotion(input_rate=2.0))
    segments = traj.provenance.segments
    assert len(segments) >= 2
    assert segments[0].released_constraints == ("J4.tz", "J4.rx", "J4.ry")
    assert segments[0].t0 == 0.0 and segments[1].t0 > 0.0
    assert segments[1].released_constraints != segments[0].released_constraints
    theta = joint_coordinates(traj)["J1"]
    assert np.all(np.diff(theta) > 0)  # a torque-free 1-DOF run keeps turning one way
    report = validate(traj)
    assert report.energy["relative_drift"] < 1e-5  # conservative: energy kept
    assert report.position_residual < 1e-4
    assert np.allclose(np.diff(traj.time), 1e-3)


def test_bennett_driven_through_theta1_pi_continues_and_stays_closed():
    # through the near-singular θ1 ≈ π the released rows are re-chosen (a second segment);
    # the closure of benchmarks.md holds all along: θ3 = −θ1, θ4 = −θ2 (changes from the
    # assembly), to the index-2 drift
    traj = simulate(mechanisms.build("bennett"), t_end=3.0, step=1e-3, stroke=(0.0, 3.0))
    assert len(traj.provenance.segments) == 2
    q = joint_coordinates(traj)
    assert np.ptp(q["J1"]) > 2.9  # the input turns by 3 rad, through θ1 = π
    assert np.max(np.abs(q["J3"] + q["J1"])) < 1e-4
    assert np.max(np.abs(q["J4"] + q["J2"])) < 1e-4
    assert validate(traj).rotation_residual < 1e-4


def test_a_run_whose_loop_opens_is_refused_with_a_clear_error():
    # driven through 0.6 turn in 3 s the Bennett linkage needs three segments; in one of
    # them the released J1 components separate by ~1e-4 while the enforced ones drift 2e-6;
    # Exudyn's part (integrate) ends, the check where the run is read refuses it
    run = integrate(mechanisms.build("bennett"), t_end=3.0, step=1e-3,
                    stroke=(0.0, 0.6 * 2 * np.pi))
    assert len(run.segments) == 3
    with pytest.raises(SimulationError, match="loop opened.*J1"):
        run.trajectory()


def test_simulate_is_integrate_then_the_checked_trajectory():
    # one segment (the door) and two (Bennett through θ1 = π): the same run either way, and
    # the integration crosses a process boundary (pickled) unchanged
    import pickle

    for mech, kwargs in ((_door(), {"t_end": 0.1, "step": 1e-3, "stroke": DOOR_STROKE}),
                         (mechanisms.build("bennett"),
                          {"t_end": 3.0, "step": 1e-3, "stroke": (0.0, 3.0)})):
        run = integrate(mech, **kwargs)
        back = pickle.loads(pickle.dumps(run, protocol=pickle.HIGHEST_PROTOCOL))
        direct = simulate(mech, **kwargs)
        assert back.step == kwargs["step"] and back.mechanism.name == mech.name
        for traj in (run.trajectory(), back.trajectory()):
            for name in ("time", "positions", "rotations", "velocities",
                         "angular_velocities"):
                np.testing.assert_array_equal(getattr(traj, name), getattr(direct, name))
            assert traj.provenance == direct.provenance
        if len(run.segments) > 1:  # recorded in the provenance (one segment: None)
            assert [s.released_constraints for s in direct.provenance.segments] == [
                tuple(r.label for r in seg.released_rows) for seg in run.segments]
        for seg in run.segments:
            assert not set(seg.kept_rows) & set(seg.released_rows)
    assert len(run.segments) == 2 and run.segments[1].t0 > 0.0


def test_an_opened_loop_is_refused_and_enforced_drift_is_not():
    # the check compares the released components (not enforced by Exudyn) with the drift of
    # the enforced ones: a fast four-bar drifts (index 2, O(h²) times the motion) but stays
    # closed, a loop whose released component separates is refused
    from types import SimpleNamespace

    from workbench.bridge.run import _check_reduced_model
    from workbench.motion.twist_constraints import constraint_rows

    mech = mechanisms.build("four_bar")
    traj = simulate(mech, t_end=0.1, step=1e-3)  # fast: enforced drift ~1e-4 relative
    assert validate(traj).position_residual > 1e-5
    rows = constraint_rows(mech)
    released = [r for r in rows if r.label in ("D.tz", "D.rx", "D.ry")]
    kept = [r for r in rows if r not in released]
    model = SimpleNamespace(released_rows=released, kept_rows=kept)
    _check_reduced_model(traj, model, 1e-3)  # no error: the loop is closed
    # lift the rocker out of the plane, growing along the run: D.tz separates (no enforced
    # rows counted here, so no drift: what a loop opening along a released component is)
    b = mech.body_index("rocker")
    pos = traj.positions.copy()
    pos[:, b, 2] += np.linspace(0.0, 1e-3, traj.n_steps)
    opened = Trajectory(mech, time=traj.time, positions=pos, rotations=traj.rotations,
                        velocities=traj.velocities, angular_velocities=traj.angular_velocities)
    with pytest.raises(SimulationError, match="loop opened.*D.tz"):
        _check_reduced_model(opened, SimpleNamespace(released_rows=released, kept_rows=[]),
                             1e-3)


def test_the_checks_from_residuals_computed_once_decide_as_the_per_row_functions():
    # simulate computes the residuals of every locked row once for the loop check and the
    # joint check (_LockedResiduals); its per-step maxima over the released and the kept
    # rows are those of position_residual_parts (one table per row set), and a run with a
    # loop opened along a released row, or a joint violated, is refused from them as well
    from types import SimpleNamespace

    from workbench.bridge.run import (
        JOINT_TRANSLATION_TOLERANCE,
        _check_joints,
        _check_reduced_model,
        _LockedResiduals,
    )
    from workbench.motion.points import mechanism_size
    from workbench.motion.twist_constraints import constraint_rows, position_residual_parts

    mech = mechanisms.build("four_bar")
    traj = simulate(mech, t_end=0.1, step=1e-3)
    size = mechanism_size(mech)
    rows = constraint_rows(mech)
    released = [r for r in rows if r.label in ("D.tz", "D.rx", "D.ry")]
    kept = [r for r in rows if r not in released]
    b = mech.body_index("rocker")
    pos = traj.positions.copy()
    pos[:, b, 2] += np.linspace(0.0, 3.0 * JOINT_TRANSLATION_TOLERANCE * size, traj.n_steps)
    opened = Trajectory(mech, time=traj.time, positions=pos, rotations=traj.rotations,
                        velocities=traj.velocities, angular_velocities=traj.angular_velocities)
    for run in (traj, opened):
        residuals = _LockedResiduals(run)
        for subset in (released, kept, rows):
            expected = np.zeros(run.n_steps)
            parts = position_residual_parts(mech, run.positions, run.rotations, subset)
            for dx, dphi in parts.values():
                expected = np.maximum(expected, np.maximum(dx / size, dphi))
            np.testing.assert_allclose(residuals.worst(subset), expected, rtol=1e-12,
                                       atol=0.0)
    model = SimpleNamespace(released_rows=released, kept_rows=kept)
    _check_reduced_model(traj, model, 1e-3, residuals=_LockedResiduals(traj))
    _check_joints(traj, residuals=_LockedResiduals(traj))
    with pytest.raises(SimulationError, match="loop opened.*D.tz"):
        _check_reduced_model(opened, SimpleNamespace(released_rows=released, kept_rows=[]),
                             1e-3, residuals=_LockedResiduals(opened))
    with pytest.raises(SimulationError, match="violates joint") as per_row:
        _check_joints(opened)
    with pytest.raises(SimulationError, match="violates joint") as once:
        _check_joints(opened, residuals=_LockedResiduals(opened))
    assert str(once.value) == str(per_row.value)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gravity": [0.0, 1.0]}, "gravity"),
        ({"gravity": [np.nan, 0.0, 0.0]}, "gravity"),
        ({"forces": {"U2": [0.0, 1.0]}}, "forces"),
        ({"stroke": (0.0, np.nan)}, "stroke"),
        ({"stroke": (0.0, 0.1), "drive": FreeMotion(0.5)}, "stroke"),
    ],
)
def test_bad_loads_and_strokes(kwargs, match):
    with pytest.raises(WorkbenchError, match=match):
        simulate(_door(), t_end=0.01, step=1e-3, **kwargs)


def test_numpy_scalars_are_accepted_for_time_arguments():
    traj = simulate(_door(), t_end=np.int64(1), step=np.float64(0.1))
    assert traj.n_steps == 11


@pytest.mark.parametrize(
    ("kind", "extra"),
    [("revolute", {}), ("prismatic", {}), ("cylindrical", {}), ("spherical", {}),
     ("universal", {"axis2": [0.0, 1.0, 0.0]}), ("helical", {"lead": 0.01}), ("planar", {}),
     ("fixed", {})],
)
def test_every_joint_kind_maps_to_exudyn(kind, extra):
    from workbench.model import CONSTRAINT_COUNT, Body, Joint, Mechanism, Shape

    pts = np.array([[0.3, 0.2, 0.1], [0.5, 0.2, 0.1], [0.3, 0.4, 0.1]])
    axis = [1.0, 0.0, 0.0] if kind == "universal" else [0.0, 0.0, 1.0]
    joint = Joint("j", kind, "ground", "b", [0.3, 0.2, 0.1], axis, **extra)
    body = Body("b", pts, shape=Shape.box([0.35, 0.25, 0.1], [0.2, 0.1, 0.05]))
    mech = Mechanism([body], [joint])
    expected = 6 - CONSTRAINT_COUNT[kind]  # Grübler for one body on one joint
    dof = build_model(mech).mbs.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"]
    assert dof == expected == analyze(mech).mobility
    if expected == 0:
        return
    twist = np.random.default_rng(3).normal(size=(1, 6))  # projected onto the joint's modes
    traj = simulate(mech, t_end=0.5, step=1e-3, drive=FreeMotion(initial_twists_com=twist))
    report = validate(traj)
    # index-2 integration: velocities exact, positions drift O(h²) (~1e-7 here)
    assert report.position_residual < 1e-6 and report.rotation_residual < 1e-6
    assert report.velocity_residual < 1e-6
    assert report.energy["relative_drift"] < 1e-5  # torque-free, no gravity
    assert report.worst("modes")["twist"] < 1e-6
