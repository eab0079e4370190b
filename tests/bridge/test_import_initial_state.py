"""An assembled system is imported at the initial state Exudyn's solvers start from.

Exudyn's ``InverseKinematicsNumerical`` (exudyn.robotics) and scripts with a static
pre-solve (its ``bungeeJump.py``) build a model, ``Assemble()`` it and then set its initial
state with ``mbs.systemData.SetODE2Coordinates(..., configuration=Initial)``: the nodes'
``initialCoordinates`` stay as built, the run starts from the state set. The model here, in
that style: a planar two-link arm (Rxyz nodes, revolute joints about z) built straight
along x, its tip pinned (a generic joint locking x and y) to a ground point nearer than its
reach, so that the markers are apart as built; the initial state is set to the closed-form
inverse kinematics (law of cosines) that closes the pin.

Imported after that, the bodies sit where Exudyn's sensors of the initial configuration put
them, the pin is closed (no offset note) and the mobility is Exudyn's
``ComputeSystemDegreeOfFreedom`` (0; as built, straight and at the offset, the first-order
count would be 1 with a redundant row: the dead-centre of the arm).
"""

from __future__ import annotations

import math
import warnings

import exudyn as exu
import numpy as np
import pytest
from exudyn.itemInterface import MarkerBodyRigid, ObjectJointGeneric
from exudyn.utilities import InertiaCuboid
from test_import_support import system

from workbench.bridge import mechanism_from_exudyn, record
from workbench.bridge.importer import import_model
from workbench.errors import ExudynImportWarning
from workbench.kinematics import analyze

L1, L2 = 1.0, 0.8
TARGET = np.array([1.2, 0.5, 0.0])  # nearer than L1 + L2 = 1.8


def _arm(mbs):
    """The straight arm with its tip pinned to TARGET; returns (link1, link2)."""
    g = mbs.CreateGround()
    links = []
    for x0, length in ((0.0, L1), (L1, L2)):
        links.append(mbs.CreateRigidBody(
            referencePosition=[x0 + 0.5 * length, 0, 0], nodeType=exu.NodeType.RotationRxyz,
            inertia=InertiaCuboid(1000.0, [length, 0.05, 0.05]), gravity=[0, -9.81, 0]))
    mbs.CreateRevoluteJoint(itemNumbers=[g, links[0]], position=[0, 0, 0], axis=[0, 0, 1])
    mbs.CreateRevoluteJoint(itemNumbers=[links[0], links[1]], position=[L1, 0, 0],
                            axis=[0, 0, 1])
    tip = mbs.AddMarker(MarkerBodyRigid(bodyNumber=links[1], localPosition=[0.5 * L2, 0, 0]))
    target = mbs.AddMarker(MarkerBodyRigid(bodyNumber=g, localPosition=list(TARGET)))
    mbs.AddObject(ObjectJointGeneric(markerNumbers=[target, tip],
                                     constrainedAxes=[1, 1, 0, 0, 0, 0]))
    return links


def _closed_form():
    """Link angles (elbow down) reaching TARGET and the links' midpoints there."""
    d = float(np.linalg.norm(TARGET[:2]))
    q2 = math.acos((d * d - L1 * L1 - L2 * L2) / (2 * L1 * L2))
    q1 = math.atan2(TARGET[1], TARGET[0]) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    elbow = L1 * np.array([math.cos(q1), math.sin(q1), 0.0])
    mid1 = 0.5 * elbow
    mid2 = elbow + 0.5 * L2 * np.array([math.cos(q1 + q2), math.sin(q1 + q2), 0.0])
    return q1, q1 + q2, mid1, mid2


def _set_initial_state(mbs, links):
    """As InverseKinematicsNumerical: the solution written into the initial state."""
    phi1, phi2, mid1, mid2 = _closed_form()
    sd = mbs.systemData
    q = sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Initial)
    for body, ref, mid, phi in ((links[0], [0.5 * L1, 0, 0], mid1, phi1),
                                (links[1], [L1 + 0.5 * L2, 0, 0], mid2, phi2)):
        idx = sd.GetObjectLTGODE2(body)
        q[idx[:3]] = mid - np.asarray(ref)
        q[idx[3:6]] = [0.0, 0.0, phi]
    sd.SetODE2Coordinates(q, configuration=exu.ConfigurationType.Initial)


def test_imported_at_the_initial_state_set_after_assemble():
    _, mbs = system()
    links = _arm(mbs)
    mbs.Assemble()
    _set_initial_state(mbs, links)
    initial = exu.ConfigurationType.Initial
    sensed = [np.asarray(mbs.GetObjectOutputBody(b, exu.OutputVariableType.Position,
                                                 configuration=initial)) for b in links]
    _, _, mid1, mid2 = _closed_form()
    np.testing.assert_allclose(sensed, [mid1, mid2], atol=1e-14)  # the state was set
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExudynImportWarning)
        mech = mechanism_from_exudyn(mbs)
    text = " ".join(str(c.message) for c in caught)
    assert "apart" not in text  # the pin is closed at this state
    assert "imported at the initial state of the assembled system" in text
    np.testing.assert_allclose([b.center_of_mass for b in mech.bodies], sensed, atol=1e-12)
    dof = mbs.ComputeSystemDegreeOfFreedom()  # evaluated at the initial state
    ana = analyze(mech)
    assert (ana.mobility, ana.redundant) == (int(dof["degreeOfFreedom"]),
                                             int(dof["redundantConstraints"])) == (0, 0)


def test_before_assemble_the_nodes_initial_coordinates_are_read():
    """Not assembled, the system has no initial state of its own: the items' (as built)."""
    _, mbs = system()
    _arm(mbs)
    with pytest.warns(ExudynImportWarning, match="apart"):  # straight: the pin is open
        mech = mechanism_from_exudyn(mbs)
    np.testing.assert_allclose([b.center_of_mass for b in mech.bodies],
                               [[0.5 * L1, 0, 0], [L1 + 0.5 * L2, 0, 0]], atol=1e-15)
    ana = analyze(mech)
    assert (ana.mobility, ana.redundant) == (1, 1)  # the dead centre, as built
    assert not any(n.startswith("nodes") for n in import_model(mbs).notes)


def test_record_before_assemble_is_unchanged():
    """The recorder's way (record, then Assemble): the nodes as built, no initial-state note."""
    _, mbs = system()
    _arm(mbs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExudynImportWarning)
        recorder = record(mbs)
    assert not any(n.startswith("nodes") for n in recorder.imported.notes)
