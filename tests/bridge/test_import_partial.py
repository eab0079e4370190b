"""Partial import (``unsupported="skip"``): the rigid bodies and the constraints understood.

A model with a mass point in a spherical joint and a disc rolling on a moving body (an
``ObjectJointRollingDisc`` whose plane is the turning arm's: Exudyn keeps its rows in global
axes, which no joint frame carried by the arm represents) is refused by default, one message
naming both objects; with ``unsupported="skip"`` it is
imported in part: the mechanism, the recorder and the trajectory's provenance say so, the
mobility is the imported part's (Exudyn's, with the left-out constraints switched off, less
the mass point's coordinates), and the body axes of every rigid body are those of the
independent sensors.
"""

from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
import pytest
from exudyn.utilities import InertiaCuboid, InertiaCylinder
from test_import_support import GRAVITY, check_model, run, system

from workbench.bridge import mechanism_from_exudyn, record
from workbench.errors import ExudynImportError, ExudynImportWarning
from workbench.motion import Trajectory

RADIUS = 0.2


def _arm_with_a_point_and_a_disc(mbs):
    """An arm on a revolute joint with a mass point in a spherical joint at its tip, and a
    disc rolling on the arm's plane z = 0 (a turntable: the arm turns about z), its contact
    point moving with the arm's point under it. Returns the object numbers (point, its
    joint, the rolling joint)."""
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(name="arm", referencePosition=[0.5, 0, 0], gravity=GRAVITY,
                              inertia=InertiaCuboid(1000.0, [1.0, 0.05, 0.05]),
                              initialAngularVelocity=[0, 0, 1.0], initialVelocity=[0, 0.5, 0])
    mbs.CreateRevoluteJoint(itemNumbers=[g, arm], position=[0, 0, 0], axis=[0, 0, 1],
                            name="pivot")
    point = mbs.CreateMassPoint(referencePosition=[1, 0, 0], mass=0.5, gravity=GRAVITY,
                                initialVelocity=[0, 1.0, 0])
    ball = mbs.CreateSphericalJoint(itemNumbers=[arm, point], position=[1, 0, 0])
    disc = mbs.CreateRigidBody(name="wheel", referencePosition=[2, 0, RADIUS],
                               inertia=InertiaCylinder(1000.0, 0.05, RADIUS, axis=0),
                               gravity=[0, 0, -9.81], initialVelocity=[0, 2.0 - 4 * RADIUS, 0],
                               initialAngularVelocity=[4.0, 0, 0.5])
    markers = [mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b)) for b in (arm, disc)]
    rolling = mbs.AddObject(eii.ObjectJointRollingDisc(
        markerNumbers=markers, constrainedAxes=[1, 1, 1], discRadius=RADIUS,
        discAxis=[1, 0, 0], planeNormal=[0, 0, 1]))
    return int(point), int(ball), int(rolling)


def test_without_the_option_the_model_is_refused_naming_both_objects():
    _, mbs = system()
    point, ball, rolling = _arm_with_a_point_and_a_disc(mbs)
    with pytest.raises(ExudynImportError) as info:
        mechanism_from_exudyn(mbs)
    text = str(info.value)
    assert "\n" not in text
    assert (f"object {ball} (ObjectJointSpherical): joins object {point} (ObjectMassPoint), a "
            "mass point, which is no rigid body") in text
    assert (f"object {rolling} (ObjectJointRollingDisc): rolls on a moving body 'arm' "
            "(marker 0)") in text
    assert 'unsupported="skip"' in text
    with pytest.raises(ExudynImportError, match="ObjectJointRollingDisc"):
        record(mbs)
    assert mbs.systemData.NumberOfSensors() == 0  # refused before adding any sensor


def test_with_the_option_the_rest_is_imported_and_marked_partial(tmp_path):
    _, mbs = system()
    point, ball, rolling = _arm_with_a_point_and_a_disc(mbs)
    with pytest.warns(ExudynImportWarning) as caught:
        mech = mechanism_from_exudyn(mbs, unsupported="skip")
    assert len(caught) == 1
    message = str(caught[0].message)
    assert message.count(f"object {ball} (ObjectJointSpherical)") == 1
    assert message.count(f"object {rolling} (ObjectJointRollingDisc)") == 1
    assert "left out (they constrain the motion" in message
    assert "not joined by constraints" not in message  # the point is named with its joint
    assert mech.body_names == ("arm", "wheel") and mech.joint_names == ("pivot",)
    assert mech.parameters["partial_import"] is True
    assert f"object {rolling} (ObjectJointRollingDisc)" in mech.parameters["left_out"]

    result = run(mbs, t_end=0.05, unsupported="skip")
    rec = result.recorder
    assert rec.partial and rec.imported.partial and len(rec.imported.left_out) == 2
    # Exudyn's degree of freedom of the imported part: the left-out constraints off, less
    # the three coordinates of the mass point
    _, check = system()
    _arm_with_a_point_and_a_disc(check)
    for number in (ball, rolling):
        check.SetObjectParameter(number, "activeConnector", False)
    check.Assemble()
    imported_part = int(check.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"]) - 3
    assert imported_part == 1 + 6
    check_model(result, dof=imported_part)  # every body's axes: those of its sensors
    traj = result.trajectory
    prov = traj.provenance
    assert prov.recording.partial is True
    assert prov.recording.left_out == rec.imported.left_out
    assert set(rec.imported.left_out) <= set(prov.skipped)
    assert len(prov.skipped) == len(set(prov.skipped))
    traj.save(tmp_path / "partial.npz")
    back = Trajectory.load(tmp_path / "partial.npz")
    assert back.provenance.recording.partial is True
    assert back.mechanism.parameters["partial_import"] is True


def test_a_complete_import_is_not_partial():
    _, mbs = system()
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(referencePosition=[0.5, 0, 0],
                              inertia=InertiaCuboid(1000.0, [1.0, 0.05, 0.05]))
    mbs.CreateRevoluteJoint(itemNumbers=[g, arm], position=[0, 0, 0], axis=[0, 0, 1])
    mech = mechanism_from_exudyn(mbs, unsupported="skip")
    assert mech.parameters == {}
    rec = record(mbs, unsupported="skip")
    assert not rec.partial
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = 10
    s.timeIntegration.endTime = 0.01
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 1e-3
    mbs.SolveDynamic(s)
    recording = rec.trajectory().provenance.recording
    assert recording.partial is False and recording.left_out is None


@pytest.mark.parametrize("item", ["RigidBody2D", "ConnectorDistance", "Cable2D"])
def test_every_refusal_names_the_object_and_the_reason(item):
    _, mbs = system()
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(name="arm", referencePosition=[0.5, 0, 0],
                              inertia=InertiaCuboid(1000.0, [1.0, 0.05, 0.05]))
    mbs.CreateRevoluteJoint(itemNumbers=[g, arm], position=[0, 0, 0], axis=[0, 0, 1])
    if item == "RigidBody2D":
        node = mbs.AddNode(eii.NodePoint2D(referenceCoordinates=[2, 0]))  # not a rigid node
        number = mbs.AddObject(eii.ObjectRigidBody2D(nodeNumber=node, mass=1.0, inertia=1.0))
        reason = rf"its node {int(node)} \(NodePoint2D\) is not a NodeRigidBody2D"
    elif item == "ConnectorDistance":
        m0 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=g, localPosition=[1, 1, 0]))
        m1 = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=arm, localPosition=[0.5, 0, 0]))
        number = mbs.AddObject(eii.ObjectConnectorDistance(markerNumbers=[m0, m1],
                                                           distance=float(np.sqrt(1.25))))
        reason = r"a distance constraint between two points is no joint"
    else:
        nodes = [mbs.AddNode(eii.NodePoint2DSlope1(referenceCoordinates=[x, 0, 1, 0]))
                 for x in (2.0, 3.0)]
        number = mbs.AddObject(eii.ObjectANCFCable2D(nodeNumbers=nodes))
        reason = r"flexible or generic bodies cannot be represented"
        item = "ANCFCable2D"
    with pytest.raises(ExudynImportError, match=rf"^object {int(number)} \(Object{item}\): "
                       + reason):
        mechanism_from_exudyn(mbs)
    with pytest.warns(ExudynImportWarning, match=rf"left out .*object {int(number)}"):
        mech = mechanism_from_exudyn(mbs, unsupported="skip")
    assert mech.body_names == ("arm",) and mech.parameters["partial_import"] is True


def test_unsupported_takes_two_values():
    _, mbs = system()
    with pytest.raises(ExudynImportError, match=r'unsupported: expected "error" or "skip"'):
        mechanism_from_exudyn(mbs, unsupported="ignore")
