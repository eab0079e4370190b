"""Import a plain Exudyn model written by a user: its rigid bodies and joints as a Mechanism.

:func:`mechanism_from_exudyn` reads the items of a ``MainSystem`` (before or after
``mbs.Assemble()``; the system is not changed) and returns the
:class:`~workbench.model.Mechanism` of its rigid-body kinematics in the *assembled
configuration*: every node at its reference coordinates plus its initial coordinates
(initial displacements and initial rotations; an Euler-parameter node's total parameters
must have norm 1): of an assembled system those of its initial state, which a script may
set after ``Assemble()`` (``systemData.SetODE2Coordinates(..., configuration=Initial)``:
the state Exudyn's solvers start from; a note names the nodes), else the nodes'
``initialCoordinates``. :func:`import_model` returns the same with the node bookkeeping a recorder
needs (:mod:`workbench.bridge.recorder`).

What is read
------------
* Bodies: every ``ObjectRigidBody`` on a 3D rigid node (``NodeRigidBodyEP`` Euler
  parameters, ``NodeRigidBodyRxyz`` Tait-Bryan angles, ``NodeRigidBodyRotVecLG`` rotation
  vector: what ``mbs.CreateRigidBody`` makes with ``exu.NodeType.RotationEulerParameters``,
  ``RotationRxyz``, ``RotationRotationVector``). Exudyn's ``inertia`` is about the body's
  reference point (the node) in body axes and ``centerOfMass`` is the local offset ``c`` of
  the centre of mass from the node; the workbench body gets the mass, the centre of mass
  ``p + A c`` and the inertia about it in global axes, ``A (J_ref - m (|c|² I - c cᵀ)) Aᵀ``
  (``p``, ``A``: node position and rotation global_from_node at assembly). A body whose
  mass properties are no valid rigid body's (an inertia that is not positive definite, which
  Exudyn runs when only one axis matters, e.g. the Puma 560's base link) is imported without
  them (a kinematic body), with a note in the warning.
* 2D bodies (:mod:`workbench.bridge.import_planar`): every ``ObjectRigidBody2D`` on a
  ``NodeRigidBody2D`` (``x, y, phi`` in the global xy plane) is a planar body: held in its
  plane by the rows ``tz rx ry`` (merged into its joint to the ground, else a planar joint
  ``plane_<body>``), its ``ObjectJointRevolute2D`` and ``ObjectJointPrismatic2D`` locking
  their in-plane rows only (as Exudyn's), so that mobility and redundancy are Exudyn's; a
  kinematic body (Exudyn gives its inertia about z only) with its centre of mass.
* Kinematic trees (:mod:`workbench.bridge.import_trees`): every link of an
  ``ObjectKinematicTree`` is a body (``<tree>_link<k>``, ``<tree>`` its name or ``tree<N>``),
  every joint a revolute or prismatic joint ``<tree>_joint<k>`` about its joint axis between
  the link and its parent link (or the ground), at the tree's coordinates (reference +
  initial, forward kinematics as Exudyn's); ``MarkerKinematicTreeRigid`` markers join links
  to other bodies (loops closed onto a tree), ``MarkerNodeCoordinate`` on the tree's node
  measures a joint coordinate (a lock or a drive of that joint).
* Characteristic points (the choice of this importer): the centre of mass and the two points
  at a distance ``L`` from it along the node's local ``x`` and ``y`` axes, ``[c, c + L A e_x,
  c + L A e_y]`` (global), with ``L`` the largest distance from the centre of mass to a
  point of the body's joints (if that is zero: the radius of gyration
  ``sqrt(trace J / 2m)``). Screw axes do not depend on this choice.
* Ground: ``ObjectGround`` (its ``referencePosition`` and ``referenceRotation``) and
  ``NodePointGround`` nodes; all are the workbench's ``"ground"``.
* Joints: ``ObjectJointRevoluteZ``, ``ObjectJointPrismaticX``, ``ObjectJointSpherical`` and
  ``ObjectJointGeneric`` (what ``mbs.CreateRevoluteJoint``, ``CreatePrismaticJoint``,
  ``CreateSphericalJoint`` and ``CreateGenericJoint`` make). Parent is the body of marker 0,
  child the body of marker 1. The joint frame is marker 0's frame ``F0 = A_body0 · R_m0 ·
  rotationMarker0`` (``R_m0`` the rotation of the marker's ``localHT``), as Exudyn's; the
  joint point is marker 1's position (where Exudyn's position-level constraints, linearised,
  measure the relative velocity). ``constrainedAxes`` (components ``tx ty tz rx ry rz`` in
  ``F0``) map to kinds, about any frame axis ``k``:

  ====================================  ==========================================
  locked                                kind
  ====================================  ==========================================
  all                                   fixed
  tx ty tz                              spherical
  tx ty tz and two rotations            revolute about the free rotation axis
  tx ty tz and one rotation             universal: ``axis`` = marker 0's first free
                                        axis, ``axis2`` = marker 1's second (Exudyn's
                                        cross; [1,1,1,0,0,1]: ``F0 x``, ``F1 y``)
  all rotations, two translations       prismatic along the free translation
  two rotations, two translations,      cylindrical about that axis
  both free along the same axis
  one translation, the two rotations    planar, normal along the locked translation
  across it
  any other set                         ``"generic"`` with these ``locked`` labels and
                                        ``orientation = F0``
  ====================================  ==========================================

  ``ObjectJointRevoluteZ`` is revolute about ``F0 z``, ``ObjectJointPrismaticX`` prismatic
  along ``F0 x``; ``ObjectJointSpherical`` locks global translations (all three: spherical,
  else a generic joint in global axes).
* Joints held at a constant offset: markers apart (or frames turned against each other) at
  the initial configuration. Exudyn's index-2 solver keeps such an offset (its index-3
  solver closes it in the first step); the joint is imported with it and named in the
  warning. The joint point is then the marker on the moving body (marker 1's, or marker 0's
  when marker 1 is on the ground); between two moving bodies a translation offset is
  refused unless it lies along the joint's one locked translation (Exudyn's index-2 solver
  holds the marker points' velocities equal along the locked axes; with all three locked the
  offset keeps its global directions instead of turning with the parent: no joint).
* Coordinate constraints (``ObjectConnectorCoordinate``, what ``mbs.CreateCoordinateConstraint``
  makes) whose markers measure, linearised at assembly, a *row* ``rho · omega + tau · v(P)``
  of one body's twist (or of the relative twist of two bodies): ``MarkerNodeCoordinate`` on a
  rigid node's position coordinate ``k`` (``e_k · v`` of the node point, any node type) or on
  an Rxyz node's angle (row ``k`` of ``G⁻¹``, ``G`` Exudyn's global ``RotXYZ2G``),
  ``MarkerNodeRotationCoordinate`` (``e_k · omega``), ``MarkerBodiesRelativeRotationCoordinate``
  (``(A_0 axis0) · omega_r``) and ``MarkerBodiesRelativeTranslationCoordinate`` (``(A_0
  axis0) · v_r`` at body 1's point), against a ground-node coordinate (a
  ``NodePointGround``) or, with ``factor1 = 1``, the same row of another body. A constraint
  whose value does not move is a **lock** (position level with a constant ``offset`` or an
  offset function that returns one value; velocity level at rate 0): the locks between the
  same two bodies become one joint (translations at the same point with the rotations) when
  one frame holds them all, e.g. three locked position coordinates: a spherical joint at the
  node (a pinned point), plus two locked Rxyz angles: a revolute joint; else one joint per
  point and one for the rotations. A constraint that moves its value is a **drive**
  (velocity level with a non-zero ``offset`` or ``offsetUserFunction_t``: a motor of that
  rate; position level with an ``offsetUserFunction`` that changes): the drive is no
  constraint of the mechanism, its *host* is: the joint between the same two bodies whose
  one coordinate the drive's row prescribes (its row is not zero on that coordinate and zero
  on the joint's other freedoms: a revolute, helical or cylindrical joint about the motor's
  axis, a prismatic joint along a driven position coordinate, a generic joint with one free
  component). The host is the mechanism's ``input``; :attr:`ImportedModel.drives` gives its
  known rate and its rate along time (``rate_function``: the constant, the user's
  ``offsetUserFunction_t``, or the central difference of its ``offsetUserFunction``;
  accuracy in :mod:`workbench.bridge.import_rates`). A generic joint with an
  ``offsetUserFunction`` that moves exactly one locked component is likewise the input, with
  that component free.
* Rolling discs (:mod:`workbench.bridge.import_rolling`): an ``ObjectJointRollingDisc``
  with marker 0 on the ground and marker 1 on the disc's body at the disc's centre is a
  ``"rolling_disc"`` joint: its rows are the contact point's velocity (rolling without slip
  at velocity level, non-holonomic; contact), so mobility and redundancy count them as
  Exudyn does; a plane on a moving body is refused.
* The helix constraint of the workbench's own models (:mod:`workbench.bridge.model`): an
  ``ObjectConnectorCoordinateVector`` ``a·r − p φ_z = const`` between a ground node and an
  Rxyz node whose local ``z`` is ``a`` makes that body's cylindrical joint to the ground a
  helical joint of lead ``2π p``.

Skipped, listed in one :class:`~workbench.errors.ExudynImportWarning` per import (each item
once, with the joints held at an offset): inactive constraints (``activeConnector`` False),
joints that lock nothing, force elements (springs, dampers, actuators, contact, gravity
connectors), mass points joined to nothing, loads (a run of consecutive loads of one type
once: ``loads 0-79 (LoadMassProportional)``), sensors (not those
:func:`~workbench.bridge.record` added, named with :data:`RECORDER_SENSOR_PREFIX`) and markers
no item uses.

Refused (:class:`~workbench.errors.ExudynImportError`, one line naming every refused object
by number and type and why, e.g. ``object 4 (ObjectConnectorDistance): a distance
constraint ...``; a marker on a node or body the importer does not read names that object
and what it is, e.g. ``node 79 (NodePoint2DSlope1 of object 78, ObjectANCFCable2D: a flexible
body (it deforms))``; flexible bodies of one type once, ``objects 0-78 (ObjectANCFCable2D):
...``): flexible bodies, joints on a mass point or a 1D body (``ObjectMass1D``,
``ObjectRotationalMass1D``), distance and sliding
(cable) joints, kinematic-tree joint types other than revolute and prismatic about x, y, z,
coordinate constraints of other forms (gear ratios, Euler-parameter
coordinates), drives without a host joint, a second drive, joints between two moving bodies
held at an offset across their locked translations. With ``unsupported="skip"`` they are
left out instead: the rigid bodies and the constraints understood are imported, the
mechanism is **partial** (its mobility is that of the imported part) and says so in its
``parameters`` (``{"partial_import": True, "left_out": "..."}``, kept by everything derived
from it: trajectories, saved files, summaries), the warning lists what was left out and why.

Redundancy: a model built by :func:`workbench.bridge.build_model` has the redundant rows of
its closed loops released; imported back, those joints are reduced (often ``"generic"``), so
the mobility and the modes are the original mechanism's but the redundancy count is lower.
"""


from __future__ import annotations

import math
import warnings
from collections import deque
from typing import Any

import numpy as np

from workbench.bridge.import_constraints import (
    attach_helices,
    host_drive,
    lock_joints,
    read_coordinate,
    read_coordinate_vector,
)
from workbench.bridge.import_joints import make_joint, read_joint
from workbench.bridge.import_planar import PLANAR_JOINTS, add_planes, read_joint_2d
from workbench.bridge.import_reader import (
    FORCE_ALIASES,
    ImportState,
    SystemReader,
    body_kind,
    grouped,
)
from workbench.bridge.import_records import (
    FORCE_ELEMENTS,
    JOINT_OBJECTS,
    POINT_BODIES,
    REASONS,
    RECORDER_SENSOR_PREFIX,
    UNSUPPORTED,
    ImportedDrive,
    ImportedModel,
    ImportedNode,
    fail,
    item_label,
    ranges,
)
from workbench.bridge.import_rolling import ROLLING_OBJECT, read_rolling_disc
from workbench.errors import ExudynImportError, ExudynImportWarning, MechanismError
from workbench.model import COMPONENTS, GROUND, Body, Joint, Mechanism

__all__ = [
    "mechanism_from_exudyn", "import_model", "warn_skipped", "ImportedModel", "ImportedNode",
    "ImportedDrive", "RECORDER_SENSOR_PREFIX", "UNSUPPORTED",
]


def _run(state: ImportState) -> ImportedModel:
    """Read every item of the system and build the mechanism (or refuse)."""
    r = state.r
    r.read_bodies(state.refuse)
    if r.moved_nodes:
        state.notes.append(f"nodes {ranges(r.moved_nodes)}: imported at the initial state of the "
                           "assembled system, which differs from their initialCoordinates (set "
                           "after Assemble: the state Exudyn's solvers start from)")
    for i, obj in enumerate(r.objects):
        try:
            _read_object(state, i, obj)
        except ExudynImportError as exc:
            state.refuse(exc)
            markers = [int(m) for m in obj.get("markerNumbers", [])]
            r.used_markers.update(markers)
            state.refused_points.update(
                pb for pb in (r.point_body_end(m) for m in markers) if pb is not None)
    for b, otype in r.point_bodies.items():
        if b not in state.refused_points:
            r.skipped.append(item_label(b, otype) + " not joined by constraints")
    r.skipped += grouped("load", [(k, f"Load{load['loadType']}") for k, load in enumerate(r.loads)])
    for load in r.loads:
        if "markerNumber" in load:
            r.used_markers.add(int(load["markerNumber"]))
    own = [k for k, s in enumerate(r.sensors)
           if not str(s.get("name", "")).startswith(RECORDER_SENSOR_PREFIX)]
    for s in r.sensors:
        if "markerNumber" in s:
            r.used_markers.add(int(s["markerNumber"]))
    if own:
        r.skipped.append(f"sensors {ranges(own)}")
    unused = [m for m in range(len(r.markers)) if m not in r.used_markers]
    if unused:
        r.skipped.append(f"unused markers {ranges(unused)}")
    state.raw.extend(r.tree_joints)
    lock_joints(state)
    add_planes(state)
    state.raw.sort(key=lambda raw: raw.number)
    joints, input_name = _make_joints(state)
    if state.refused and state.unsupported == "error":
        raise ExudynImportError(
            "; ".join(state.refused) + ' (unsupported="skip" imports the rest, as a '
            "partial mechanism)")
    return _mechanism(state, joints, input_name)

def _read_object(state: ImportState, i: int, obj: dict) -> None:
    """Read one object that is not a body: a joint, a constraint, or skip it."""
    r = state.r
    otype = obj["objectType"]
    if (otype in ("Ground", "RigidBody", "RigidBody2D", "KinematicTree") or otype in POINT_BODIES
            or i in r.other_bodies):
        return
    if otype.startswith("Contact") or otype in FORCE_ELEMENTS or otype in FORCE_ALIASES:
        r.skipped.append(item_label(i, otype))
        r.used_markers.update(int(m) for m in obj.get("markerNumbers", []))
        return
    if not obj.get("activeConnector", True):
        r.skipped.append(item_label(i, otype) + " inactive")
        r.used_markers.update(int(m) for m in obj.get("markerNumbers", []))
        return
    markers = [int(m) for m in obj.get("markerNumbers", [])]
    for m in markers:
        pb = r.point_body_end(m)
        if pb is not None:
            what = ("which the importer does not read (it has no rigid-body node; in the "
                    "workbench it would be a body on a revolute joint to the ground)"
                    if r.point_bodies[pb] == "RotationalMass1D" else "which is no rigid body")
            raise fail(i, otype, f"joins {item_label(pb, r.point_bodies[pb])}, "
                       f"{body_kind(r.point_bodies[pb])}, {what}")
    if otype in JOINT_OBJECTS:
        read_joint(state, i, otype, obj, markers)
    elif otype in PLANAR_JOINTS:
        read_joint_2d(state, i, otype, obj, markers)
    elif otype == "ConnectorCoordinate":
        read_coordinate(state, i, otype, obj, markers)
    elif otype == "ConnectorCoordinateVector":
        read_coordinate_vector(state, i, otype, obj, markers)
    elif otype == ROLLING_OBJECT:
        read_rolling_disc(state, i, otype, obj, markers)
    elif otype in REASONS:
        raise fail(i, otype, REASONS[otype])
    else:
        raise fail(i, otype, "an object the importer does not read (it reads rigid "
                   "bodies, the ground, joints, coordinate constraints and force "
                   "elements)")


def _make_joints(state: ImportState) -> tuple[list[Joint], str | None]:
    """The joints of the raw joints and the input's drive."""
    attach_helices(state)
    joints: list[Joint] = []
    for raw in state.raw:
        if raw.driven is not None:
            raw.locked.discard(raw.driven)
        try:
            joint = raw.made if raw.made is not None else make_joint(raw)
        except ExudynImportError as exc:
            state.refuse(exc)
            continue
        joints.append(joint)
        if raw.driven is not None:
            _add_input(state, ImportedDrive(raw.number, raw.label, joint.name,
                                            COMPONENTS[raw.driven], None, False,
                                            raw.rate_function))
    for drive in state.coordinate_drives:
        try:
            _add_input(state, host_drive(drive, joints))
        except ExudynImportError as exc:
            state.refuse(exc)
    return joints, (state.input_drives[0].joint if state.input_drives else None)


def _add_input(state: ImportState, drive: ImportedDrive) -> None:
    """Make ``drive`` the input's drive (one input: a second one is refused)."""
    first = state.input_drives[0] if state.input_drives else None
    if first is None:
        state.input_drives.append(drive)
    elif first.joint != drive.joint or first.component != drive.component:
        raise ExudynImportError(
            f"{drive.label}: a second drive (of joint {drive.joint!r}; {first.label} "
            f"drives {first.joint!r}): a mechanism has one input")


def _mechanism(state: ImportState, joints: list[Joint], input_name: str | None
               ) -> ImportedModel:
    """The bodies (characteristic points, mass properties) and the mechanism."""
    r = state.r
    infos = r.imported_nodes()
    reach: dict[str, list[str]] = {GROUND: []}
    for info in infos:
        reach[info.body] = []
    arms: dict[str, float] = {info.body: 0.0 for info in infos}
    for joint in joints:
        reach[joint.parent].append(joint.child)
        reach[joint.child].append(joint.parent)
    for raw in state.raw:
        for end in raw.ends:
            if end.body != GROUND:
                com = r.mass[end.body][1]
                for e in raw.ends:
                    arms[end.body] = max(arms[end.body], float(np.linalg.norm(e.point - com)))
    seen, queue = {GROUND}, deque([GROUND])
    while queue:
        for other in reach[queue.popleft()]:
            if other not in seen:
                seen.add(other)
                queue.append(other)
    bodies = []
    for info in infos:
        mass, com, inertia = r.mass[info.body]
        length = arms[info.body]
        if not length > 1e-9 * state.scale():
            length = (math.sqrt(max(float(np.trace(inertia)), 0.0) / (2 * mass))
                      if mass is not None and mass > 0 else 0.0)
        if not length > 0:
            length = state.scale()
        points = np.array([com, com + length * info.rotation[:, 0],
                           com + length * info.rotation[:, 1]])
        otype = r.objects[info.object_number]["objectType"]
        what = item_label(info.object_number, otype)
        if info.link is not None:
            what = f"link {info.link} of {what}"
        try:
            bodies.append(Body(info.body, points, center_of_mass=com))  # kinematic
        except MechanismError as exc:
            raise ExudynImportError(f"{what}: {exc}") from None
        if mass is None:
            continue
        try:
            bodies[-1] = Body(info.body, points, mass=mass, center_of_mass=com, inertia=inertia)
        except MechanismError as exc:  # Exudyn runs bodies whose inertia matters on one axis
            state.notes.append(f"{what}: {str(exc).removeprefix(f'body {info.body!r}: ')} "
                               f"(mass {mass:.6g}, inertia eigenvalues "
                               f"{np.round(np.linalg.eigvalsh(inertia), 12).tolist()}); "
                               "imported without mass properties (its screw axes need none)")
    free = any(info.body not in seen for info in infos)
    params = ({"partial_import": True, "left_out": "; ".join(state.refused)}
              if state.refused else None)
    try:
        mech = Mechanism(bodies, joints, input=input_name, name=state.name, allow_free=free,
                         parameters=params)
    except MechanismError as exc:
        raise ExudynImportError(f"the imported mechanism is invalid: {exc}") from None
    return ImportedModel(mech, tuple(infos), tuple(r.skipped), tuple(state.refused),
                         tuple(state.notes), tuple(state.input_drives))



# --------------------------------------------------------------------------- public
def import_model(mbs: Any, *, name: str = "exudyn", unsupported: str = "error"
                 ) -> ImportedModel:
    """Read a user's Exudyn model: the mechanism and its nodes (no warning issued).

    Parameters
    ----------
    mbs : exudyn.MainSystem
        The user's system, before or after ``mbs.Assemble()`` (not changed).
    name : str
        Name of the mechanism.
    unsupported : {"error", "skip"}
        What to do with items the workbench cannot represent: refuse the model (one error
        naming every such item), or leave them out and import the rest as a partial
        mechanism (:attr:`ImportedModel.left_out`, module docstring).

    Returns
    -------
    ImportedModel
        The mechanism, the node of every body (in body order), the skipped and left-out
        items, the notes and the input's drive.

    Raises
    ------
    ExudynImportError
        ``mbs`` is no MainSystem or has no rigid body; ``unsupported`` is neither value;
        with ``unsupported="error"``, items the workbench cannot represent (the message
        names each by object number and type, and why; module docstring).
    """
    if not all(hasattr(mbs, attr) for attr in ("systemData", "GetObject", "GetNode")):
        raise ExudynImportError(
            f"mbs: expected an Exudyn MainSystem (SystemContainer().AddSystem()), got "
            f"{type(mbs).__name__}"
        )
    if not isinstance(name, str):
        raise ExudynImportError(f"name: expected a string, got {name!r}")
    if unsupported not in UNSUPPORTED:
        raise ExudynImportError(f'unsupported: expected "error" or "skip", got {unsupported!r}')
    model = _run(ImportState(mbs, name, unsupported, SystemReader(mbs)))
    if not model.mechanism.bodies:
        raise ExudynImportError(
            "mbs: the system has no rigid bodies (ObjectRigidBody) to import; build the "
            "model first"
        )
    return model


def mechanism_from_exudyn(mbs: Any, *, name: str = "exudyn", unsupported: str = "error"
                          ) -> Mechanism:
    """The rigid-body mechanism of a user's Exudyn model (module docstring: what is read).

    Parameters
    ----------
    mbs : exudyn.MainSystem
        The user's system, before or after ``mbs.Assemble()`` (not changed).
    name : str
        Name of the mechanism.
    unsupported : {"error", "skip"}
        ``"error"``: refuse a model with items the workbench cannot represent; ``"skip"``:
        import the rigid bodies and the constraints understood, leave the rest out and mark
        the mechanism partial.

    Returns
    -------
    Mechanism
        Bodies (characteristic points ``[c, c + L A e_x, c + L A e_y]``, shape (3, 3), mass,
        centre of mass and inertia about it in global axes, shape (3, 3)) and joints in the
        global frame of the assembled configuration (reference + initial coordinates).
        Body and joint names are the items' names where the user gave them, else
        ``body<N>`` / ``joint<N>`` from the (first) object number; the host joint of a drive
        is the ``input``. A partial import has ``parameters == {"partial_import": True,
        "left_out": "<the left-out items and why>"}`` and the mobility of the imported part.

    Raises
    ------
    ExudynImportError
        With ``unsupported="error"``, items the workbench cannot represent: one line naming
        each by object number and type and why, e.g. ``object 4 (ObjectConnectorDistance):
        ...``.

    Warns
    -----
    ExudynImportWarning
        Once, listing every skipped item (loads, springs, sensors, inactive joints, ...),
        the joints held at an offset and the items left out.
    """
    imported = import_model(mbs, name=name, unsupported=unsupported)
    warn_skipped(imported)
    return imported.mechanism


def warn_skipped(imported: ImportedModel) -> None:
    """Issue the one :class:`ExudynImportWarning` of an import (if anything is to be said).

    Parameters
    ----------
    imported : ImportedModel
        What :func:`import_model` read: its left-out items (a partial mechanism), its notes
        (joints held at an offset) and its skipped items, each listed once.
    """
    parts = []
    if imported.left_out:
        parts.append("left out (they constrain the motion: the mechanism and its mobility are "
                     "those of the imported part): " + "; ".join(imported.left_out))
    if imported.notes:
        parts.append("imported with a caveat: " + "; ".join(imported.notes))
    if imported.skipped:
        parts.append("skipped (they do not constrain rigid-body kinematics): "
                     + "; ".join(imported.skipped))
    if parts:
        warnings.warn(f"Exudyn import of {imported.mechanism.name!r}: " + " | ".join(parts),
                      ExudynImportWarning, stacklevel=3)
