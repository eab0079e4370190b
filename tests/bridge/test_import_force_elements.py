"""A hydraulic actuator is a force element: skipped, not refused.

Exudyn reports an ``ObjectConnectorHydraulicActuatorSimple`` as type
``"HydraulicActuatorSimple"`` (``mbs.GetObject``), which the importer refused as "an object the
importer does not read" (found by the survey on Exudyn's ``hydraulicActuatorSimpleTest.py``).
The model here, in that style: an arm on a revolute joint (a 3D rigid body, Rxyz node) lifted
by a hydraulic cylinder between the ground and the arm, its pressures on a
``NodeGenericODE1``, its valves set by a pre-step function. Imported whole: the actuator is
listed as skipped, the mobility is Exudyn's degree of freedom, the body axes are those of
independent sensors (:func:`test_import_support.check_model`).
"""

from __future__ import annotations

import math

import exudyn as exu
import pytest
from exudyn.itemInterface import (
    MarkerBodyPosition,
    NodeGenericODE1,
    ObjectConnectorHydraulicActuatorSimple,
)
from exudyn.utilities import InertiaCuboid
from test_import_support import check_model, run, system

from workbench.bridge import mechanism_from_exudyn

LENGTH = 1.0


def _hydraulic_arm(mbs):
    """The arm and its cylinder; returns the actuator's object number."""
    g = mbs.CreateGround()
    arm = mbs.CreateRigidBody(referencePosition=[0.5 * LENGTH, 0, 0],
                              nodeType=exu.NodeType.RotationRxyz,
                              inertia=InertiaCuboid(800.0, [LENGTH, 0.1, 0.05]),
                              initialVelocity=[0, 1.0, 0], initialAngularVelocity=[0, 0, 2.0],
                              gravity=[0, -9.81, 0])
    mbs.CreateRevoluteJoint(itemNumbers=[g, arm], position=[0, 0, 0], axis=[0, 0, 1])
    base = mbs.AddMarker(MarkerBodyPosition(bodyNumber=g, localPosition=[0, -0.3, 0]))
    rod = mbs.AddMarker(MarkerBodyPosition(bodyNumber=arm, localPosition=[-0.1, 0, 0]))
    pressures = mbs.AddNode(NodeGenericODE1(referenceCoordinates=[0, 0],
                                            initialCoordinates=[2e6, 2e6],
                                            numberOfODE1Coordinates=2))
    offset = math.hypot(0.4, 0.3)
    actuator = mbs.AddObject(ObjectConnectorHydraulicActuatorSimple(
        markerNumbers=[base, rod], nodeNumbers=[pressures], offsetLength=offset,
        strokeLength=0.5 * offset, chamberCrossSection0=0.01, chamberCrossSection1=0.01,
        hoseVolume0=1.0, hoseVolume1=1.0, valveOpening0=0, valveOpening1=0,
        oilBulkModulus=1e9, actuatorDamping=1e4, nominalFlow=2e-5, systemPressure=2e7,
        tankPressure=0, useChamberVolumeChange=False))

    def valves(mbs, t):
        stroke = mbs.GetObjectOutput(actuator, variableType=exu.OutputVariableType.Distance)
        opening = 2.0 * (offset + 0.02 * math.sin(2 * math.pi * t) - stroke)
        mbs.SetObjectParameter(actuator, "valveOpening0", opening)
        mbs.SetObjectParameter(actuator, "valveOpening1", -opening)
        return True

    mbs.SetPreStepUserFunction(valves)
    return int(actuator)


def test_the_hydraulic_actuator_is_skipped_as_a_force_element():
    _, mbs = system()
    actuator = _hydraulic_arm(mbs)
    assert mbs.GetObject(actuator)["objectType"] == "HydraulicActuatorSimple"
    with pytest.warns(Warning, match=rf"skipped .*object {actuator} "
                                     r"\(ObjectHydraulicActuatorSimple\)"):
        mech = mechanism_from_exudyn(mbs)
    assert not mech.parameters  # whole, not partial
    quiet = exu.config.printToConsole
    exu.config.printToConsole = False  # Exudyn's notes on ODE1 coordinates in its DOF count
    try:
        result = run(mbs, t_end=0.02)
    finally:
        exu.config.printToConsole = quiet
    assert not result.recorder.partial
    assert int(result.dof["degreeOfFreedom"]) == 1
    check_model(result)
