"""Joints Exudyn holds at a constant offset: markers apart (or frames turned) at the initial
configuration, an offset Exudyn's index-2 solver keeps. Imported with that offset (the joint
at the moving body's marker, named in the one warning), checked against independent sensors
and Exudyn's degree of freedom (``test_import_support.check_model``)."""

from __future__ import annotations

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
import pytest
from exudyn.rigidBodyUtilities import RotationMatrixX
from exudyn.utilities import InertiaCuboid
from test_import_support import GRAVITY, check_model, link, run, system

from workbench.bridge import mechanism_from_exudyn
from workbench.errors import ExudynImportError

GAP = np.array([0.0, 0.01, 0.002])


def _pendulum(mbs, kind: str):
    """A pendulum whose joint to the ground has its ground marker GAP away from the arm's."""
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(name="arm", referencePosition=[0.5, 0, 0], gravity=GRAVITY,
                              inertia=InertiaCuboid(1000.0, [1.0, 0.05, 0.05]),
                              initialAngularVelocity=[0, 0, 1.0], initialVelocity=[0, 0.5, 0])
    on_ground = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=g, localPosition=list(GAP)))
    on_arm = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=arm, localPosition=[-0.5, 0, 0]))
    if kind == "revolute":
        return mbs.AddObject(eii.ObjectJointRevoluteZ(markerNumbers=[on_ground, on_arm]))
    if kind == "revolute, ground as marker 1":
        return mbs.AddObject(eii.ObjectJointRevoluteZ(markerNumbers=[on_arm, on_ground]))
    if kind == "generic":
        return mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[on_ground, on_arm],
                                                    constrainedAxes=[1, 1, 1, 1, 1, 0]))
    return mbs.AddObject(eii.ObjectJointSpherical(markerNumbers=[on_ground, on_arm]))


@pytest.mark.parametrize("kind", ["revolute", "revolute, ground as marker 1", "generic",
                                  "spherical"])
def test_a_joint_held_at_an_offset_to_the_ground(kind):
    _, mbs = system()
    joint = _pendulum(mbs, kind)
    result = run(mbs, t_end=0.05)
    (imported,) = result.recorder.mechanism.joints
    assert np.allclose(imported.point, [0, 0, 0], atol=1e-14)  # on the arm: its marker
    (warning,) = result.warnings
    otype = mbs.GetObject(joint)["objectType"]
    assert warning.count(f"object {int(joint)} (Object{otype}): its markers are 0.0102 m apart "
                         "at the initial configuration") == 1
    assert "index-2 solver keeps this offset" in warning
    # Exudyn kept the gap: the arm's end stays GAP away from the ground marker
    traj = result.trajectory
    end = traj.body_points("arm", [[0.0, 0.0, 0.0]])[:, 0]
    assert np.abs(end).max() <= 1e-8
    check_model(result)


def test_frames_turned_against_each_other_keep_the_parents_axis():
    """The arm's marker frame is turned 0.05 rad about x against the ground's: Exudyn keeps
    the turn; the free rotation is about the ground marker's z (marker 0's frame)."""
    _, mbs = system()
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(name="arm", referencePosition=[0.5, 0, 0], gravity=GRAVITY,
                              inertia=InertiaCuboid(1000.0, [1.0, 0.05, 0.05]),
                              initialAngularVelocity=[0, 0, 1.0], initialVelocity=[0, 0.5, 0])
    m0 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=g))
    m1 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=arm, localHT=exu.HT(
        rotation=RotationMatrixX(0.05), translation=[-0.5, 0, 0])))
    joint = mbs.AddObject(eii.ObjectJointRevoluteZ(markerNumbers=[m0, m1]))
    result = run(mbs, t_end=0.05)
    (imported,) = result.recorder.mechanism.joints
    assert imported.kind == "revolute" and np.allclose(imported.axis, [0, 0, 1])
    (warning,) = result.warnings
    assert f"object {int(joint)} (ObjectJointRevoluteZ): its markers' frames are turned" in warning
    check_model(result)


def test_a_joint_between_moving_bodies_held_along_its_one_locked_translation():
    """A planar joint (generic: tz rx ry locked) whose markers are apart along its normal, on
    two moving bodies: the offset does not depend on the parent's rotation, imported."""
    _, mbs = system()
    g = mbs.CreateGround()
    base = link(mbs, [0, 0, 0], [1, 0, 0], name="base", initialAngularVelocity=[0, 0, 1.5],
                initialVelocity=[0, 0.75, 0])
    mbs.CreateRevoluteJoint(itemNumbers=[g, base], position=[0, 0, 0], axis=[0, 0, 1],
                            name="pivot")
    puck = mbs.CreateRigidBody(name="puck", referencePosition=[0.8, 0.1, 0.05], gravity=GRAVITY,
                               inertia=InertiaCuboid(1000.0, [0.1, 0.1, 0.02]),
                               initialVelocity=[0.2, 1.4, 0], initialAngularVelocity=[0, 0, 3])
    m0 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=base, localPosition=[0.3, 0.1, 0.0]))
    m1 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=puck))
    joint = mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m0, m1],
                                                 constrainedAxes=[0, 0, 1, 1, 1, 0]))
    result = run(mbs, t_end=0.05)
    mech = result.recorder.mechanism
    assert mech.joint(f"joint{int(joint)}").kind == "planar"
    (warning,) = result.warnings
    assert f"object {int(joint)} (ObjectJointGeneric): its markers are 0.05 m apart" in warning
    check_model(result)


@pytest.mark.parametrize("index2", [True, False])
def test_markers_apart_between_moving_bodies_name_what_exudyn_does(index2):
    """A generic joint locking all translations, its markers 5 mm apart on two moving bodies
    (Exudyn's driveTrainTest.py has two): refused, and the message says what Exudyn does,
    checked with marker sensors. The index-2 solver holds the marker points' velocities equal:
    the offset keeps its global directions while the arm turns (in the arm's frame it turns),
    so it is no joint; the index-3 solver closes the gap in the first step."""
    _, mbs = system()
    g = mbs.CreateGround()
    arm = link(mbs, [0, 0, 0], [0.4, 0, 0], name="arm", initialAngularVelocity=[0, 0, 3.0],
               initialVelocity=[0, 0.6, 0])
    mbs.CreateRevoluteJoint(itemNumbers=[g, arm], position=[0, 0, 0], axis=[0, 0, 1])
    rod = link(mbs, [0.4, 0, 0], [0.8, 0, 0], name="rod")
    m0 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=arm, localPosition=[0.2, 0, 0]))
    m1 = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=rod, localPosition=[-0.2, 0.005, 0]))
    joint = mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m0, m1],
                                                 constrainedAxes=[1, 1, 1, 1, 1, 0]))
    with pytest.raises(ExudynImportError) as info:
        mechanism_from_exudyn(mbs)
    message = str(info.value)
    assert (f"object {int(joint)} (ObjectJointGeneric): its markers are 0.005 m apart (ty "
            "0.005 m) on two moving bodies ('arm', 'rod'): Exudyn's index-2 solver keeps "
            "marker 1 at that offset from marker 0 in fixed global directions (it does not "
            "turn with 'arm'") in message
    assert "its index-3 solver closes the gap in the first step" in message

    out = exu.OutputVariableType
    sensors = [mbs.AddSensor(eii.SensorMarker(markerNumber=m, storeInternal=True,
                                              outputVariableType=out.Position)) for m in (m0, m1)]
    turn = mbs.AddSensor(eii.SensorBody(bodyNumber=arm, storeInternal=True,
                                        outputVariableType=out.RotationMatrix))
    mbs.Assemble()
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = 300
    settings.timeIntegration.endTime = 0.3
    settings.timeIntegration.generalizedAlpha.useIndex2Constraints = index2
    settings.timeIntegration.generalizedAlpha.useNewmark = index2
    settings.timeIntegration.verboseMode = 0
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = 0.001
    mbs.SolveDynamic(settings)
    p0, p1 = (mbs.GetSensorStoredData(s)[:, 1:] for s in sensors)
    rotations = mbs.GetSensorStoredData(turn)[:, 1:].reshape(-1, 3, 3)
    gap = p1 - p0
    in_arm = np.einsum("kji,kj->ki", rotations, gap)
    later = slice(5, None)
    if index2:  # constant in global directions (after the first steps), turning in the arm's
        assert np.linalg.norm(gap[5]) > 0.004
        assert np.max(np.abs(gap[later] - gap[5])) < 1e-5  # drifts 6e-7 (index 2)
        assert np.max(np.abs(in_arm[later] - in_arm[5])) > 1e-3
    else:  # closed
        assert np.max(np.abs(gap[later])) < 1e-9
