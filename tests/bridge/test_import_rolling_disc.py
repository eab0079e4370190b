"""A disc rolling on the ground (``ObjectJointRollingDisc``), imported as a rolling-disc joint.

Models written the way Exudyn's examples write them: a ground, a rigid disc at its centre
(``mbs.CreateRigidBody``), a rigid marker on each and ``mbs.AddObject(ObjectJointRollingDisc(
markerNumbers=[mGround, mDisc], constrainedAxes=[1, 1, 1], discRadius=r))``. References,
all independent of the workbench's code: Exudyn's ``ComputeSystemDegreeOfFreedom``, its node
sensors (position, velocity, angular velocity; :func:`test_import_support.check_model`), its
own contact point (``SensorObject`` ``Position`` of the rolling joint), and the closed form of
a uniform disc rolling under a gravity along the plane (``a = 2/3 g_t``).
"""

from __future__ import annotations

import warnings

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
import pytest
from exudyn.utilities import InertiaCuboid, InertiaCylinder
from test_import_support import (
    TOL,
    check_model,
    line_errors,
    run,
    sensor_axes,
    settings,
    system,
    turning,
)

from workbench.bridge import build_model, mechanism_from_exudyn, record, trajectory_from_solution
from workbench.errors import ExudynImportError, ExudynImportWarning, MechanismError
from workbench.kinematics import analyze
from workbench.model import GROUND, mechanism_to_dict
from workbench.motion import Trajectory, validate
from workbench.motion.second_order import SecondOrder

RADIUS = 0.3
SPIN = 5.0  # rad/s about the disc's axis (local x)
YAW = 0.8  # rad/s about the plane normal
RXYZ = exu.NodeType.RotationRxyz


def _disc(mbs, *, centre=(0.2, -0.1, RADIUS), spin=SPIN, yaw=YAW, lift=0.0,
          node=RXYZ, gravity=(0.0, 0.0, -9.81), name="wheel"):
    """A uniform disc (axis: local x) on the plane z = 0, rolling along y at ``spin`` and
    turning at ``yaw``: its centre moves at ``omega × (centre − contact)`` (plus ``lift``
    along z). Returns the body's object number."""
    omega = np.array([-spin, 0.0, yaw])
    velocity = np.cross(omega, [0.0, 0.0, RADIUS]) + [0.0, 0.0, lift]
    return mbs.CreateRigidBody(name=name, referencePosition=list(centre), nodeType=node,
                               inertia=InertiaCylinder(800.0, 0.04, RADIUS, axis=0),
                               gravity=list(gravity), initialVelocity=list(velocity),
                               initialAngularVelocity=list(omega))


def _roll(mbs, ground, disc, axes=(1, 1, 1), **kw):
    """The rolling joint as Exudyn's examples add it; returns (object, contact sensor)."""
    markers = [mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b)) for b in (ground, disc)]
    joint = mbs.AddObject(eii.ObjectJointRollingDisc(
        markerNumbers=markers, constrainedAxes=list(axes), discRadius=RADIUS, **kw))
    sensor = mbs.AddSensor(eii.SensorObject(
        objectNumber=joint, storeInternal=True, writeToFile=False,
        outputVariableType=exu.OutputVariableType.Position))
    return int(joint), sensor


def _contact_on_axis(result, body: str, contact: np.ndarray) -> None:
    """Exudyn's contact point lies on the recorded ISA of ``body``, whose pitch is zero."""
    ax = result.trajectory.body_axes()[body]
    steps = np.arange(1, result.trajectory.n_steps)
    r = contact[steps] - ax.point[steps]
    d = ax.direction[steps]
    off = np.linalg.norm(r - np.sum(r * d, axis=-1)[:, None] * d, axis=-1)
    assert off.max() <= TOL
    assert np.abs(ax.pitch[steps]).max() <= TOL


def test_a_disc_rolling_on_the_ground_has_exudyns_dof_its_sensors_axes_and_its_contact_on_them(
        tmp_path):
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = _disc(mbs)
    joint, contact = _roll(mbs, ground, disc)
    result = run(mbs, t_end=0.5, step=1e-3)
    assert int(result.dof["degreeOfFreedom"]) == 3  # Exudyn: 6 − 3 velocity rows
    check_model(result)
    (j,) = result.recorder.mechanism.joints
    assert (j.kind, j.parent, j.child, j.locked) == ("rolling_disc", GROUND, "wheel",
                                                      ("tx", "ty", "tz"))
    assert j.radius == RADIUS and np.allclose(j.axis, [0, 0, 1]) and np.allclose(j.axis2,
                                                                                [1, 0, 0])
    assert np.allclose(j.point, [0.2, -0.1, RADIUS])  # the disc's centre
    assert j.name == f"joint{joint}"
    points = np.asarray(mbs.GetSensorStoredData(contact))[:, 1:]
    _contact_on_axis(result, "wheel", points)
    # the disc turned: its contact point ran along a curve, not a line
    assert np.linalg.norm(points[-1] - points[0]) > 0.5
    # the validation: the rolling rows' velocity error is the run's, no position residual
    # is made up for them (the contact's height drifts only as Exudyn's index 2 lets it)
    report = validate(result.trajectory)
    assert report.velocity_residual <= 1e-8  # Newton's tolerance
    assert np.isfinite(report.position_residual) and report.position_residual <= 1e-6
    analysis = analyze(result.recorder.mechanism)
    assert (analysis.mobility, analysis.redundant, analysis.singular) == (3, 0, False)
    # the recording is saved with its rolling joint and read back
    result.trajectory.save(tmp_path / "rolling.npz")
    back = Trajectory.load(tmp_path / "rolling.npz")
    assert mechanism_to_dict(back.mechanism) == mechanism_to_dict(result.recorder.mechanism)


def test_a_leaning_coin_turning_about_the_vertical():
    """A disc leaning by 20° (an initial rotation about y: its contact point at the origin,
    its centre at ``r (sin φ, 0, cos φ)``) turning about the vertical through the contact
    point, under gravity: the importer reads the rotated disc axis; mobility, axes and the
    contact point on the disc's axis as Exudyn's sensors give them."""
    phi = np.radians(20.0)
    rot = np.array([[np.cos(phi), 0, np.sin(phi)], [0, 1, 0], [-np.sin(phi), 0, np.cos(phi)]])
    centre = RADIUS * np.array([np.sin(phi), 0.0, np.cos(phi)])
    omega = np.array([0.0, 0.0, 12.0])
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = mbs.CreateRigidBody(name="coin", referencePosition=list(centre), nodeType=RXYZ,
                               referenceRotationMatrix=rot.tolist(),
                               inertia=InertiaCylinder(800.0, 0.01, RADIUS, axis=0),
                               gravity=[0, 0, -9.81], initialAngularVelocity=list(omega),
                               initialVelocity=list(np.cross(omega, centre)))
    _, contact = _roll(mbs, ground, disc)
    result = run(mbs, t_end=0.3, step=1e-3)
    assert int(result.dof["degreeOfFreedom"]) == 3
    check_model(result)
    (j,) = result.recorder.mechanism.joints
    assert np.abs(j.axis2 - rot[:, 0]).max() <= 1e-15  # the rotated local x
    points = np.asarray(mbs.GetSensorStoredData(contact))[:, 1:]
    assert np.abs(points[0]).max() <= 1e-12
    _contact_on_axis(result, "coin", points)


def test_constrained_axes_1_1_0_roll_without_slip_but_may_lift_off():
    """``[1, 1, 0]``: Exudyn constrains the contact point's velocity along global x and y
    only; the disc may leave the plane: one freedom more, for Exudyn and the mobility."""
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = _disc(mbs, lift=0.2, gravity=(0.0, 0.0, 0.0))
    _, contact = _roll(mbs, ground, disc, axes=(1, 1, 0))
    result = run(mbs, t_end=0.3, step=1e-3)
    assert int(result.dof["degreeOfFreedom"]) == 4
    check_model(result)
    (j,) = result.recorder.mechanism.joints
    assert j.locked == ("tx", "ty")  # the plane's frame columns along global y and x
    points = np.asarray(mbs.GetSensorStoredData(contact))[:, 1:]
    assert points[-1, 2] > 0.05  # it lifted off
    # Exudyn's contact point: no slip along the plane, rising along its normal
    node = result.recorder.imported.nodes[0].node_number
    p, v, w = result.sensed[node]
    slip = v + np.cross(w, points - p)
    assert np.abs(slip[:, :2]).max() <= TOL and slip[1:, 2].min() > 0.1


def test_a_wheel_with_an_axle_on_a_revolute_joint_is_part_of_a_mechanism():
    """A wheel and an axle (a rod hanging from its centre, swinging about the wheel's axis
    on a revolute joint): Exudyn counts 12 − 5 − 3 = 4 freedoms."""
    sc, mbs = system()
    ground = mbs.CreateGround()
    centre = np.array([0.0, 0.0, RADIUS])
    disc = _disc(mbs, centre=centre, yaw=0.6)
    tip = centre + 0.25 * np.array([0.0, np.sin(0.7), -np.cos(0.7)])
    omega = np.array([1.5, 0.0, 0.6])  # the wheel's yaw, its own swing about x
    v_centre = np.cross([-SPIN, 0.0, 0.6], [0.0, 0.0, RADIUS])
    mid = (centre + tip) / 2
    axle = mbs.CreateRigidBody(
        name="axle", referencePosition=list(mid), nodeType=RXYZ, gravity=[0, 0, -9.81],
        inertia=InertiaCuboid(2000.0, [0.03, 0.03, 0.25]),
        referenceRotationMatrix=list(map(list, _rod_frame(tip - centre))),
        initialVelocity=list(v_centre + np.cross(omega, mid - centre)),
        initialAngularVelocity=list(omega))
    mbs.CreateRevoluteJoint(itemNumbers=[disc, axle], position=list(centre), axis=[1, 0, 0],
                            name="bearing")
    _, contact = _roll(mbs, ground, disc)
    result = run(mbs, t_end=0.4, step=1e-3)
    assert int(result.dof["degreeOfFreedom"]) == 4
    check_model(result)
    mech = result.recorder.mechanism
    assert [j.kind for j in mech.joints] == ["revolute", "rolling_disc"]
    points = np.asarray(mbs.GetSensorStoredData(contact))[:, 1:]
    _contact_on_axis(result, "wheel", points)
    # the axle is no disc: its axis does not pass through the contact point
    ax = result.trajectory.body_axes()["axle"]
    d, q = ax.direction[-1], ax.point[-1]
    r = points[-1] - q
    assert np.linalg.norm(r - (r @ d) * d) > 1e-3


def _rod_frame(along: np.ndarray) -> np.ndarray:
    """A rotation whose z column is ``along`` (normalised) and x column global x."""
    z = along / np.linalg.norm(along)
    x = np.array([1.0, 0.0, 0.0])
    return np.column_stack([x, np.cross(z, x), z])


def test_an_euler_parameter_disc_at_index_3():
    """``CreateRigidBody``'s default node (Euler parameters) at Exudyn's default index 3
    (its velocity-level rows hold to rounding there; at index 2 the parameters' norm
    drifts): the axes of the sensors, the contact point on the disc's axis."""
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = _disc(mbs, node=exu.NodeType.RotationEulerParameters)
    _, contact = _roll(mbs, ground, disc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExudynImportWarning)
        rec = record(mbs)
    node = rec.imported.nodes[0].node_number
    sensors = [mbs.AddSensor(eii.SensorNode(nodeNumber=node, storeInternal=True,
                                            writeToFile=False,
                                            outputVariableType=getattr(exu.OutputVariableType,
                                                                       k)))
               for k in ("Position", "Velocity", "AngularVelocity")]
    mbs.Assemble()
    assert int(mbs.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"]) == 3
    mbs.SolveDynamic(settings(0.5, 1e-3, index2=False))
    traj = rec.trajectory()
    assert analyze(rec.mechanism).mobility == 3
    p, v, w = (np.asarray(mbs.GetSensorStoredData(s))[:, 1:] for s in sensors)
    moving = turning(w, v)
    moving[0] = False
    d, q, pitch = sensor_axes(p[moving], v[moving], w[moving])
    ax = traj.body_axes()["wheel"]
    errors = line_errors(d, q, pitch, ax.direction[moving], ax.point[moving], ax.pitch[moving])
    assert max(errors) <= TOL
    points = np.asarray(mbs.GetSensorStoredData(contact))[:, 1:]
    r = points[moving] - ax.point[moving]
    dd = ax.direction[moving]
    assert np.linalg.norm(r - np.sum(r * dd, axis=-1)[:, None] * dd, axis=-1).max() <= TOL
    assert validate(traj).velocity_residual <= 1e-8


def test_the_accelerations_of_a_disc_rolling_under_gravity_along_the_plane():
    """An upright uniform disc, gravity ``(0, g_t, −9.81)``: it rolls straight with
    ``a = 2/3 g_t`` (``I = m r² / 2``), turning at ``α = −a / r`` about its axis; the
    second-order geometry solves the same from the rolling rows and their bias."""
    g_t = -3.0
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = _disc(mbs, yaw=0.0, gravity=(0.0, g_t, -9.81))
    _roll(mbs, ground, disc)
    result = run(mbs, t_end=0.2, step=1e-3)
    check_model(result)
    a = 2.0 / 3.0 * g_t
    traj = result.trajectory
    t = traj.time
    # Exudyn's run itself: the closed form
    assert np.abs(traj.velocities[:, 0, 1] - (SPIN * RADIUS + a * t)).max() <= 1e-9
    geo = SecondOrder(traj, gravity=[0.0, g_t, -9.81])
    expect = np.broadcast_to([0.0, a, 0.0], geo.accelerations[:, 0].shape)
    assert np.abs(geo.accelerations[:, 0] - expect).max() <= 1e-9
    alpha = np.broadcast_to([-a / RADIUS, 0.0, 0.0], geo.angular_accelerations[:, 0].shape)
    assert np.abs(geo.angular_accelerations[:, 0] - alpha).max() <= 1e-9
    assert geo.residual.max() <= 1e-9


def test_the_solution_file_gives_what_the_recorder_recorded(tmp_path):
    sc, mbs = system()
    ground = mbs.CreateGround()
    disc = _disc(mbs)
    _roll(mbs, ground, disc)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExudynImportWarning)
        rec = record(mbs)
    mbs.Assemble()
    s = settings(0.1, 1e-3)
    s.solution.file.write = True
    s.solution.file.binary = True
    s.solution.file.writePeriod = 1e-3
    s.solution.file.name = str(tmp_path / "rolling.sol")
    mbs.SolveDynamic(s)
    sensed = rec.trajectory()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExudynImportWarning)
        filed = trajectory_from_solution(mbs, tmp_path / "rolling.sol")
    assert filed.n_steps == sensed.n_steps == 101
    assert mechanism_to_dict(filed.mechanism) == mechanism_to_dict(sensed.mechanism)
    for name in ("positions", "rotations", "velocities", "angular_velocities"):
        assert np.abs(getattr(filed, name) - getattr(sensed, name)).max() <= 1e-11, name


def test_refusals_name_the_object_and_the_reason():
    # a plane on a moving body: Exudyn's rows stay global, no body-carried frame holds them
    sc, mbs = system()
    ground = mbs.CreateGround()
    platform = mbs.CreateRigidBody(name="platform", referencePosition=[0, 0, -0.05],
                                   inertia=InertiaCuboid(1000.0, [2.0, 2.0, 0.1]))
    mbs.CreateGenericJoint(itemNumbers=[ground, platform], position=[0, 0, -0.05],
                           constrainedAxes=[1, 1, 1, 1, 1, 0])
    disc = _disc(mbs)
    joint, _ = _roll(mbs, platform, disc)
    with pytest.raises(ExudynImportError,
                       match=rf"object {joint} \(ObjectJointRollingDisc\): rolls on a moving "
                             r"body 'platform' \(marker 0\)"):
        mechanism_from_exudyn(mbs)
    # a disc axis along the plane normal
    sc, mbs = system()
    ground = mbs.CreateGround()
    joint, _ = _roll(mbs, ground, _disc(mbs), discAxis=[0, 0, 1])
    with pytest.raises(ExudynImportError, match=rf"object {joint} .*parallel to the plane "
                                                r"normal: the disc has no contact point"):
        mechanism_from_exudyn(mbs)
    # a subset of global axes with a tilted plane mixes tangential and normal directions
    sc, mbs = system()
    ground = mbs.CreateGround()
    tilt = [0.0, np.sin(0.3), np.cos(0.3)]
    joint, _ = _roll(mbs, ground, _disc(mbs), axes=(1, 1, 0), planeNormal=tilt)
    with pytest.raises(ExudynImportError, match=rf"object {joint} .*are global axes in "
                                                "Exudyn"):
        mechanism_from_exudyn(mbs)
    # no axis constrained: skipped, as other joints that lock nothing
    sc, mbs = system()
    ground = mbs.CreateGround()
    joint, _ = _roll(mbs, ground, _disc(mbs), axes=(0, 0, 0))
    with pytest.warns(ExudynImportWarning, match=rf"object {joint} \(ObjectJointRollingDisc\) "
                                                 "locks nothing"):
        mech = mechanism_from_exudyn(mbs, name="free", unsupported="error")
    assert mech.joints == ()


def test_build_model_refuses_a_rolling_disc_naming_it():
    sc, mbs = system()
    ground = mbs.CreateGround()
    _roll(mbs, ground, _disc(mbs))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExudynImportWarning)
        mech = mechanism_from_exudyn(mbs)
    name = mech.joints[0].name
    with pytest.raises(MechanismError, match=rf"joint {name!r} \(rolling_disc\): import-only"):
        build_model(mech)
