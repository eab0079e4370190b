"""Refusals name the object and what it really is; repeated items are listed once.

Two models in the style of Exudyn's examples (its ``driveTrainTest.py`` joins a 1D rotor to a
crank with a generic joint, its ``bungeeJump.py`` hangs a rigid body on the end node of an
ANCF cable):

* a ``ObjectRotationalMass1D`` in a joint is refused as a 1D rotor, not as a mass point;
* a joint or coordinate constraint on a cable's node names the node, the cable object and
  that it is a flexible body; the cable's elements are refused once, as a range; its
  mass-proportional loads are skipped once, as a range.

With ``unsupported="skip"`` both import the rigid part: its mobility is Exudyn's degree of
freedom of the model with the left-out joint switched off, less that of the parts left out
(computed by Exudyn on the same items alone), and the body axes are those of independent
Exudyn sensors (:func:`test_import_support.check_model`).
"""

from __future__ import annotations

import re
import warnings

import pytest
from exudyn.beams import GenerateBeamElementsAlongLine
from exudyn.itemInterface import (
    LoadForceVector,
    MarkerBodyPosition,
    MarkerBodyRigid,
    MarkerNodePosition,
    Node1D,
    NodeRigidBody2D,
    ObjectANCFCable2D,
    ObjectJointGeneric,
    ObjectRigidBody2D,
    RevoluteJoint2D,
    Rotor1D,
)
from exudyn.utilities import InertiaCuboid
from test_import_support import check_model, run, system

from workbench.bridge import mechanism_from_exudyn
from workbench.errors import ExudynImportError, ExudynImportWarning

OMEGA = 3.0  # initial rate of the crank [rad/s]


def _crank_with_rotor(mbs, *, coupled: bool = True):
    """A crank on a revolute joint about z with a 1D rotor on its axis, coupled to the
    crank's rotation by a generic joint locking rz (as Exudyn's driveTrainTest.py).
    Returns (rotor object, coupling joint)."""
    g = mbs.CreateGround()
    crank = mbs.CreateRigidBody(inertia=InertiaCuboid(2000.0, [0.4, 0.05, 0.05]),
                                referencePosition=[0.2, 0, 0],
                                initialVelocity=[0, 0.2 * OMEGA, 0],
                                initialAngularVelocity=[0, 0, OMEGA], gravity=[0, -9.81, 0])
    mbs.CreateRevoluteJoint(itemNumbers=[g, crank], position=[0, 0, 0], axis=[0, 0, 1])
    node = mbs.AddNode(Node1D(referenceCoordinates=[0], initialVelocities=[OMEGA]))
    rotor = mbs.AddObject(Rotor1D(nodeNumber=node, inertia=0.01,
                                  referencePosition=[0, 0, -0.1]))
    m0 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=crank, localPosition=[-0.2, 0, 0]))
    m1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=rotor, localPosition=[0, 0, 0.1]))
    joint = mbs.AddObject(ObjectJointGeneric(markerNumbers=[m0, m1],
                                             constrainedAxes=[0, 0, 0, 0, 0, 1],
                                             activeConnector=coupled))
    return int(rotor), int(joint)


def test_a_rotor_in_a_joint_is_named_a_1d_rotor():
    _, mbs = system()
    rotor, joint = _crank_with_rotor(mbs)
    with pytest.raises(ExudynImportError) as info:
        mechanism_from_exudyn(mbs)
    assert (f"object {joint} (ObjectJointGeneric): joins object {rotor} "
            "(ObjectRotationalMass1D), a 1D rotor (one rotation coordinate about a fixed "
            "axis), which the importer does not read (it has no rigid-body node; in the "
            "workbench it would be a body on a revolute joint to the ground)") in str(info.value)
    assert "mass point" not in str(info.value)
    # the imported part: Exudyn's count with the coupling off, less the rotor's coordinate
    _, off = system()
    _crank_with_rotor(off, coupled=False)
    off.Assemble()
    dof = int(off.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"]) - 1
    assert dof == 1
    result = run(mbs, unsupported="skip")
    assert result.recorder.partial and len(result.recorder.imported.left_out) == 1
    check_model(result, dof=dof)


N_ELEMENTS = 3


def _body_on_a_cable(mbs, *, with_body: bool = True, joined: bool = True):
    """A horizontal ANCF cable of three elements clamped at x = 0 (Exudyn's
    GenerateBeamElementsAlongLine: coordinate constraints to a ground node), under
    mass-proportional loads; a 2D rigid body turning about its end node, pinned to it by a
    RevoluteJoint2D (as Exudyn's bungeeJump.py hangs its jumper). Returns (cable objects,
    end node, pin joint)."""
    template = ObjectANCFCable2D(massPerLength=0.5, bendingStiffness=50.0, axialStiffness=1e4)
    items = GenerateBeamElementsAlongLine(mbs, positionStart=[0, 0, 0],
                                          positionEnd=[1.5, 0, 0],
                                          numberOfElements=N_ELEMENTS, beamTemplate=template,
                                          gravity=[0, -9.81, 0],
                                          groundConstraintsStart=[True] * 4)
    nodes, cables = items["nodes"], items["elements"]
    if not with_body:
        return [int(c) for c in cables], int(nodes[-1]), None
    node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[1.8, 0, 0],
                                       initialVelocities=[0, 0.6, 2.0]))
    body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=1.0, inertia=0.01))
    tip = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1]))
    pin = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[-0.3, 0, 0]))
    joint = mbs.AddObject(RevoluteJoint2D(markerNumbers=[tip, pin], activeConnector=joined))
    centre = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[0, 0, 0]))
    mbs.AddLoad(LoadForceVector(markerNumber=centre, loadVector=[0, -9.81, 0]))
    return [int(c) for c in cables], int(nodes[-1]), int(joint)


def test_a_body_on_a_cable_names_the_cable_and_its_node():
    _, mbs = system()
    cables, end, joint = _body_on_a_cable(mbs)
    with pytest.raises(ExudynImportError) as info:
        mechanism_from_exudyn(mbs)
    text = str(info.value)
    flexible = "ObjectANCFCable2D: a flexible body (it deforms)"
    assert (f"objects {cables[0]}-{cables[-1]} (ObjectANCFCable2D): flexible or generic "
            "bodies cannot be represented as a rigid-body mechanism (a flexible body (it "
            "deforms))") in text
    assert len(re.findall(r"\(ObjectANCFCable2D\): flexible", text)) == 1  # once
    assert re.search(rf"object {joint} \(ObjectJointRevolute2D\): marker \d+ is on node {end} "
                     rf"\(NodePoint2DSlope1 of object {cables[-1]}, {re.escape(flexible)}\)",
                     text)
    # the clamp: coordinate constraints on the first node name its cable too
    assert re.search(rf"\(ObjectConnectorCoordinate\): marker \d+ measures coordinate 0 of "
                     rf"node \d+ \(NodePoint2DSlope1 of object {cables[0]}, "
                     rf"{re.escape(flexible)}\)", text)
    # the imported part: Exudyn's count with the pin off, less the clamped cable's own
    _, off = system()
    _body_on_a_cable(off, joined=False)
    off.Assemble()
    _, cable = system()
    _body_on_a_cable(cable, with_body=False)
    cable.Assemble()
    dof = (int(off.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"])
           - int(cable.ComputeSystemDegreeOfFreedom()["degreeOfFreedom"]))
    assert dof == 3  # the 2D body, free in its plane
    result = run(mbs, t_end=0.02, unsupported="skip")
    rec = result.recorder
    assert rec.partial and len(rec.mechanism.bodies) == 1
    assert rec.imported.nodes[0].node_type == "RigidBody2D"
    loads = [s for s in rec.imported.skipped if s.startswith("load")]
    assert loads == [f"loads 0-{N_ELEMENTS - 1} (LoadMassProportional)",
                     f"load {N_ELEMENTS} (LoadForceVector)"]
    check_model(result, dof=dof)
    assert len(result.warnings) == 1 and "loads 0-2 (LoadMassProportional)" in result.warnings[0]


def test_the_warning_lists_each_load_once():
    _, mbs = system()
    _body_on_a_cable(mbs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mechanism_from_exudyn(mbs, unsupported="skip")
    texts = [str(c.message) for c in caught if issubclass(c.category, ExudynImportWarning)]
    assert len(texts) == 1
    assert texts[0].count("LoadMassProportional") == 1
    assert f"loads 0-{N_ELEMENTS - 1} (LoadMassProportional)" in texts[0]
