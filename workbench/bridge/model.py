"""The Exudyn model of a mechanism: build it, solve one segment, read the trajectory back.

:func:`build_model` turns a mechanism into an Exudyn rigid-body model (one rigid body per
body, each joint locking the components of the joint table, :mod:`workbench.model.joints`,
in its joint frame), with the redundant constraints of closed loops released so that
Exudyn's linear solvers (dense ``EXUdense`` or sparse ``EigenSparse``, both needing a
regular system Jacobian) work. A joint whose kept components are exactly what one of
Exudyn's dedicated joint objects locks is that object (``ObjectJointRevoluteZ``,
``ObjectJointSpherical``, ``ObjectJointPrismaticX``; ``_dedicated_joint``), which Exudyn
evaluates faster than its generic joint; every other joint is an ``ObjectJointGeneric``.
:func:`run_segment` integrates one such model with a fixed step and the linear solver chosen
by :func:`workbench.bridge.simulate` and returns what the sensors stored as a
:class:`~workbench.motion.Trajectory` (the segmented run around it is
:mod:`workbench.bridge.run`).

Bodies: the node sits at the centre of mass with the global axes of the assembled
configuration (the body's *reference frame*). A body whose rotation about one fixed axis is
a joint coordinate gets a Tait–Bryan (Rxyz) node whose local z is that axis (its reference
rotation is the joint frame, columns turned cyclically when the axis is its x or y column):
the body on a rotation-driven input joint to the ground (revolute, cylindrical, helical,
generic with one free rotation), whose drive is then a coordinate constraint on the node's
last rotation coordinate (with its time derivative: valid with index-2 constraints), and
the body on a helical joint to the ground, whose helix is then a linear constraint on its
coordinates. Such an alignment is made only where the node stays well away from the
Tait–Bryan singularity (:data:`ALIGN_LIMIT`) and no other joint needs the same body aligned
with another axis. All other bodies use Euler parameters (no singular orientation).

Drives and helices that no node is aligned with are **joint-coordinate constraints**
(``_JointCoordinates``): the joint's own coordinate as a function of the node coordinates of
its two bodies, with its exact Jacobian, in an ``ObjectConnectorCoordinateVector`` with
``constraintUserFunction`` / ``jacobianUserFunction`` (position level for index 3; at
velocity level, for index 2, the Jacobian times the coordinate rates minus the stroke's
rate). The coordinates are measured in the joint frame carried by the parent: a slide
``e_p · (P_c − P_p)`` along a frame column (the joint point carried by child and parent),
the turn ``θ`` of the child's carried frame relative to the parent's about a column
(unwrapped along the run), the helix ``z_p · (P_c − P_p) − p θ``. So a translation drive
(prismatic, or a generic joint with one free translation) moves along its own axis in any
orientation, to the ground or between two moving bodies (a generic joint's offset would
not: Exudyn applies its translation offsets in global axes when all three translations are
locked); a rotation drive to the ground whose body cannot be aligned (e.g. an axis along
global x) is a turn; and a helical joint between two moving bodies is built (its other
components, ``tx ty rx ry``, stay its generic joint). A rotation drive between two moving
bodies is a rotation offset of the joint's own generic joint (``offsetUserFunction``,
applied in the parent's joint frame; index 3 only, Exudyn has no velocity-level offset
there). Why not a joint-coordinate turn at index 2: ``docs/simulation.md``, "Rotation
drives between moving bodies".

Redundancy: the locked components of all joints are written as rows of the (sparse) twist
Jacobian at the assembled configuration; rows are kept greedily in joint order (the drive
first; :func:`workbench.kinematics.independent_rows`, linear in the size of a chain), so the
joints listed last (the loop-closing ones) give up their dependent components. This removes
exactly the physical excess (planar four-bar: 3 components of its last joint).

A rolling disc (an imported ``ObjectJointRollingDisc``, kind ``"rolling_disc"``) is
import-only: :func:`build_model` refuses it, naming the joint.

Exudyn is imported lazily (in :func:`exudyn_items`), so importing this module stays cheap.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from workbench.bridge.drive_functions import Drive, SmoothStroke, stroke_user_functions
from workbench.errors import MechanismError, SimulationError
from workbench.kinematics import independent_rows
from workbench.model import GROUND, HELIX, Mechanism
from workbench.model.joints import rolls
from workbench.motion import Trajectory
from workbench.motion.provenance import Loads, Provenance, Solver
from workbench.motion.twist_constraints import ConstraintRow, assembled_jacobian, constraint_rows

__all__ = ["ExudynModel", "build_model", "exudyn_items", "run_segment"]


@dataclass
class ExudynModel:
    """An Exudyn model built from a mechanism (kept for inspection and reuse)."""

    mechanism: Mechanism
    system_container: Any
    mbs: Any
    nodes: list[int]
    reference_rotations: np.ndarray  # (B, 3, 3) global_from_node at assembly
    kept_rows: list[ConstraintRow]
    released_rows: list[ConstraintRow]
    #: "coordinate" (Rxyz coordinate constraint), "joint-coordinate" (joint-coordinate
    #: constraint, ``_JointCoordinates``), "joint-offset" (rotation offset of the input's
    #: generic joint; index 3 only) or "none"
    drive_kind: str
    sensors: dict[str, list[int]] = field(default_factory=dict)


def exudyn_items():
    """Exudyn and the few item classes used here (no third-party module is patched).

    Returns
    -------
    exu : module
        ``exudyn`` (imported here, at the first call).
    eu : types.SimpleNamespace
        ``RigidBodyInertia`` and the ``exudyn.itemInterface`` classes the model uses.
    """
    from types import SimpleNamespace

    import exudyn as exu
    import exudyn.itemInterface as items
    import exudyn.utilities as utilities

    names = ("NodePointGround", "MarkerNodeCoordinate", "MarkerNodeCoordinates",
             "ObjectConnectorCoordinate", "VObjectConnectorCoordinate",
             "ObjectConnectorCoordinateVector", "SensorNode", "MarkerBodyRigid",
             "MarkerBodyPosition", "ObjectJointRevoluteZ", "VObjectJointRevoluteZ",
             "ObjectJointPrismaticX", "VObjectJointPrismaticX", "ObjectJointSpherical",
             "VObjectJointSpherical")
    eu = SimpleNamespace(RigidBodyInertia=utilities.RigidBodyInertia,
                         **{n: getattr(items, n) for n in names})
    return exu, eu


def build_model(
    mechanism: Mechanism,
    *,
    drive: Drive | None = None,
    gravity: Any = None,
    forces: Mapping[str, Any] | None = None,
    initial_twists_com: np.ndarray | None = None,
    n_kept: int | None = None,
    generic_joints: bool = False,
    index2: bool = True,
) -> ExudynModel:
    """Build the Exudyn model of a mechanism.

    Parameters
    ----------
    mechanism : Mechanism
    drive : SmoothStroke, FreeMotion or None
        ``SmoothStroke``: the input is prescribed; otherwise no drive constraint.
    gravity : array-like, shape (3,), optional
        Gravitational acceleration [m/s²] (e.g. ``(0, -9.81, 0)`` for y up).
    forces : mapping of str to array-like (3,) or callable, optional
        Force at a body's centre of mass [N], constant or ``f(t) -> (3,)``.
    initial_twists_com : ndarray, shape (B, 6), optional
        Initial ``[ω, v_com]`` per body (global).
    n_kept : int, optional
        Keep exactly this many rows, the best-conditioned set (pivoted QR; the drive row
        always): for a model re-posed along a run, whose configuration has drifted off the
        overconstrained manifold so that a rank decision by threshold is unreliable.
        Default: the rows independent at the assembled configuration, greedily in joint
        order.
    generic_joints : bool, optional
        Every joint an Exudyn generic joint (``ObjectJointGeneric``), also where a dedicated
        joint object enforces exactly its kept components (``_dedicated_joint``): the
        same constraints, for comparisons (``tests/bridge/test_dedicated_joints.py``).
        Default False: the dedicated objects, which Exudyn evaluates faster.
    index2 : bool, default True
        Whether the model is integrated with index-2 constraints (a drive through a joint
        offset is integrated at index 3 whatever this says). It decides one choice of
        :func:`_dedicated_joint`: a slide along its frame's y or z column is an
        ``ObjectJointPrismaticX`` only at index 2, where its rotation equations, not the
        generic joint's, give the same run to round-off; at index 3 they converge to the
        same motion only to Newton's tolerance, so it stays a generic joint there.

    Returns
    -------
    model : ExudynModel

    Raises
    ------
    MechanismError
        An unknown body in ``forces``; a rolling disc (kind ``"rolling_disc"``, which only
        the importer makes: it is import-only, the message names it).
    SimulationError
        The input cannot drive the mechanism at the assembled configuration.
    """
    for joint in mechanism.joints:
        if rolls(joint.kind):
            raise MechanismError(
                f"joint {joint.name!r} ({joint.kind}): import-only; build_model makes no "
                "Exudyn model of a rolling disc (its rows are velocity-level, which the "
                "re-posed, position-checked runs of simulate do not hold): record your own "
                "Exudyn model with workbench.bridge.record instead")
    for body in mechanism.bodies:
        body.require_mass_properties("the Exudyn model integrates motion")
    exu, eu = exudyn_items()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    bodies = mechanism.bodies
    nb = len(bodies)
    prescribed = isinstance(drive, SmoothStroke)

    # which rows Exudyn gets: drive first, then joints in order; dependent ones released
    rows = constraint_rows(mechanism, drive_input=prescribed)
    jac = assembled_jacobian(mechanism, rows, sparse=True)
    if n_kept is None:
        keep = set(independent_rows(jac).tolist())
    else:
        keep = set(independent_rows(jac, count=n_kept, pinned=int(prescribed)).tolist())
    if prescribed and 0 not in keep:
        raise SimulationError(
            f"input joint {mechanism.input!r} cannot drive {mechanism.name!r} in the assembled "
            "configuration (input-singular)"
        )
    kept = [r for i, r in enumerate(rows) if i in keep]
    released = [r for i, r in enumerate(rows) if i not in keep]

    # reference rotation per node: a body whose turn about a fixed axis is a joint
    # coordinate (rotation-driven input or helix to the ground) gets an Rxyz node whose
    # local z is that axis, where well conditioned (see _aligned_frame)
    ref_rot = np.broadcast_to(np.eye(3), (nb, 3, 3)).copy()
    aligned: dict[str, np.ndarray] = {}  # body name -> the frame its node is aligned with

    def align(joint, column: int) -> str | None:
        """Align the moving body of a ground joint with frame column ``column``, or None."""
        if GROUND not in (joint.parent, joint.child):
            return None
        body = joint.child if joint.parent == GROUND else joint.parent
        frame = _aligned_frame(joint.frame, column)
        if frame is None:
            return None
        if body in aligned:
            if not np.allclose(aligned[body][:, 2], frame[:, 2], rtol=0.0, atol=1e-12):
                return None  # the node is already aligned with another axis
        else:
            aligned[body] = frame
            ref_rot[mechanism.body_index(body)] = frame
        return body

    kept_by_joint: dict[str, set[int]] = {}
    for r in kept:
        kept_by_joint.setdefault(r.joint, set()).add(r.component)
    # helices: linear on an aligned node (to the ground), else joint-coordinate constraints
    linear_helix: set[str] = set()
    user_rows: dict[str, list[_CoordinateRow]] = {}
    for joint in mechanism.joints:
        if HELIX in kept_by_joint.get(joint.name, ()):
            if align(joint, 2) is not None:
                linear_helix.add(joint.name)
            else:
                user_rows.setdefault(joint.name, []).append(_CoordinateRow(HELIX))
    drive_kind = "none"
    driven_body = None
    driven_sign = 1.0
    if prescribed:
        joint = mechanism.joint(mechanism.input)
        comp = joint.driven_component
        column = comp % 3
        if comp >= 3 and (body := align(joint, column)) is not None:
            driven_body = body
            driven_sign = 1.0 if joint.parent == GROUND else -1.0
            drive_kind = "coordinate"
        elif comp >= 3 and GROUND not in (joint.parent, joint.child):
            drive_kind = "joint-offset"  # a rotation offset of its generic joint
        else:  # a slide, or a turn to the ground no node can be aligned with
            user_rows.setdefault(joint.name, []).insert(
                0, _CoordinateRow(comp, value=drive.position, rate=drive.rate))
            drive_kind = "joint-coordinate"

    index3 = drive_kind == "joint-offset"  # run at index 3 whatever ``index2`` says
    grav = [0.0, 0.0, 0.0] if gravity is None else [float(g) for g in np.asarray(gravity)]
    twists = np.zeros((nb, 6)) if initial_twists_com is None else np.asarray(initial_twists_com)
    body_numbers, nodes = [], []
    for b, body in enumerate(bodies):
        rot = ref_rot[b]
        inertia_local = rot.T @ np.asarray(body.inertia) @ rot
        node_type = (
            exu.NodeType.RotationRxyz if body.name in aligned
            else exu.NodeType.RotationEulerParameters
        )
        item = mbs.CreateRigidBody(
            name=body.name,
            referencePosition=list(map(float, body.center_of_mass)),
            referenceRotationMatrix=rot.tolist(),
            inertia=eu.RigidBodyInertia(mass=body.mass, inertiaTensor=inertia_local),
            initialAngularVelocity=list(map(float, twists[b, :3])),
            initialVelocity=list(map(float, twists[b, 3:])),
            nodeType=node_type,
            gravity=grav,
            returnDict=True,
        )
        body_numbers.append(item["bodyNumber"])
        nodes.append(int(item["nodeNumber"]))

    ground = mbs.CreateGround(referencePosition=[0.0, 0.0, 0.0])

    def item_of(name: str):
        return ground if name == GROUND else body_numbers[mechanism.body_index(name)]

    for joint in mechanism.joints:
        comps = kept_by_joint.get(joint.name, set())
        axes = [1 if c in comps else 0 for c in range(6)]
        offset_fn = 0
        offset_driven = False
        if prescribed and joint.name == mechanism.input:
            comp = joint.driven_component
            if drive_kind == "joint-offset":
                offset_fn = _offset_user_function(mbs, drive, comp)
                offset_driven = True
            else:  # the coordinate or joint-coordinate constraint drives it
                axes[comp] = 0
        dedicated = (None if generic_joints or offset_driven
                     else _dedicated_joint(axes, turned_slide=index2 and not index3))
        if dedicated is not None:
            _add_dedicated_joint(mbs, mechanism, joint, dedicated, item_of, ref_rot, exu, eu)
        elif any(axes):
            mbs.CreateGenericJoint(
                name=joint.name,
                itemNumbers=[item_of(joint.parent), item_of(joint.child)],
                position=list(map(float, joint.point)),
                rotationMatrixAxes=joint.frame.tolist(),
                constrainedAxes=axes,
                useGlobalFrame=True,
                offsetUserFunction=offset_fn,
                show=False,
            )
        if joint.name in linear_helix:
            _helical_constraint(mbs, mechanism, joint, nodes, ref_rot, eu)
        if joint.name in user_rows:
            _joint_coordinate_constraint(mbs, mechanism, joint, user_rows[joint.name], nodes,
                                         ref_rot, aligned, eu)

    if drive_kind == "coordinate":
        _coordinate_drive(mbs, nodes[mechanism.body_index(driven_body)], drive, driven_sign, eu)

    for name, force in (forces or {}).items():
        b = mechanism.body_index(name) if name in mechanism.body_names else None
        if b is None:
            raise MechanismError(f"forces: unknown body {name!r}")
        if callable(force):
            mbs.CreateForce(
                itemNumber=body_numbers[b],
                loadVectorUserFunction=lambda mbs_, t, load, _f=force: list(
                    map(float, _f(t))
                ),
            )
        else:
            mbs.CreateForce(itemNumber=body_numbers[b], loadVector=list(map(float, force)))

    sensors: dict[str, list[int]] = {}
    for key, ovt in (
        ("position", exu.OutputVariableType.Position),
        ("velocity", exu.OutputVariableType.Velocity),
        ("angular_velocity", exu.OutputVariableType.AngularVelocity),
        ("rotation", exu.OutputVariableType.RotationMatrix),
    ):
        sensors[key] = [
            mbs.AddSensor(
                eu.SensorNode(nodeNumber=n, storeInternal=True, writeToFile=False,
                               outputVariableType=ovt)
            )
            for n in nodes
        ]
    mbs.Assemble()
    return ExudynModel(
        mechanism=mechanism,
        system_container=sc,
        mbs=mbs,
        nodes=nodes,
        reference_rotations=ref_rot,
        kept_rows=kept,
        released_rows=released,
        drive_kind=drive_kind,
        sensors=sensors,
    )


def _dedicated_joint(axes: list[int], turned_slide: bool = True) -> tuple[str, int] | None:
    """The Exudyn joint object that enforces exactly the components ``axes`` (flags ``tx ty
    tz rx ry rz`` in the joint frame), with the frame column it leaves free; None: the
    generic joint.

    Exudyn's equations (``CObjectJointSpherical``, ``CObjectJointRevoluteZ``,
    ``CObjectJointPrismaticX`` against ``CObjectJointGeneric``), marker 0 on the parent,
    marker 1 on the child, ``A0``, ``A1`` their frames, ``d`` = position of marker 1 − that
    of marker 0; index 3 the functions, index 2 their time derivatives:

    * ``("JointSpherical", -1)``, the three translations and no rotation:
      ``ObjectJointSpherical`` (``constrainedAxes`` all 1) locks global ``d`` and at index 2
      ``ḋ``, what the generic joint locks when all three translations are locked.
    * ``("JointRevoluteZ", k)``, the three translations and the rotations but ``k``:
      ``ObjectJointRevoluteZ`` in the joint frame turned cyclically so that column ``k`` is
      its z (:func:`_turned_frame`): global ``d`` as above, and ``z0·x1``, ``z0·y1`` (at
      index 2 their derivatives), the generic joint's own two products about its free axis
      (``k = 1``: the same pair in the other order): the same equations.
    * ``("JointPrismaticX", k)``, the three rotations and the translations but ``k``:
      ``ObjectJointPrismaticX`` in the joint frame turned so that column ``k`` is its x: the
      two other components of ``A0ᵀ d``, in marker 0's (the parent's) frame, as the generic
      joint measures translations when one is free; at index 2 their exact rate ``A0ᵀ ḋ +
      Ȧ0ᵀ d``. Its rotation products are ``z0·y1, z0·x1, x0·y1`` of the turned frame, not
      those of the joint frame; with all three rotations locked both sets vanish exactly
      where the relative rotation is the identity, and their rows span every relative
      angular velocity there, so they hold the same motion
      (``tests/bridge/test_dedicated_joints.py``; figures: ``docs/simulation.md``,
      "Prismatic joints"). A free translation along the frame's x column needs no turn and
      its equations are the generic joint's own; along y or z (every prismatic joint: its
      axis is the frame's z) only with ``turned_slide`` (index-2 runs): at index 3 the two
      sets of rotation equations converge to the same motion only to Newton's tolerance
      (measured on a slider on a driven crank, at index 3 and its tolerance 1e-8: angular
      velocities up to 1e-5 rad/s apart, 2e-10 at a tolerance 1e-12; at index 2 1e-14),
      so there it stays a generic joint.

    Any other set (universal, cylindrical, planar, fixed, the helical joint's ``tx ty rx
    ry``, a loop-closing joint reduced to a subset) stays a generic joint: Exudyn has no 3D
    object that locks exactly it.
    """
    t, r = axes[:3], axes[3:]
    if all(t) and not any(r):
        return "JointSpherical", -1
    if all(t) and sum(r) == 2:
        return "JointRevoluteZ", r.index(0)
    if all(r) and sum(t) == 2 and (turned_slide or t.index(0) == 0):
        return "JointPrismaticX", t.index(0)
    return None


def _turned_frame(frame: np.ndarray, column: int, target: int) -> np.ndarray:
    """The frame with its columns turned cyclically so that ``column`` becomes ``target``
    (right-handed still)."""
    shift = (column - target) % 3
    return np.asarray(frame, dtype=float)[:, [(c + shift) % 3 for c in range(3)]]


def _add_dedicated_joint(mbs, mechanism: Mechanism, joint, dedicated: tuple[str, int],
                         item_of, ref_rot: np.ndarray, exu, eu) -> None:
    """Add the dedicated joint object of ``joint`` (``_dedicated_joint``): marker 0 on
    the parent, marker 1 on the child, both at the joint point; a rigid marker's frame (its
    ``localHT``) is the joint frame turned as the object needs it, in the body's node frame
    at assembly (the node at the centre of mass, reference rotation ``ref_rot``)."""
    kind, column = dedicated
    point = np.asarray(joint.point, dtype=float)
    frame = None
    if kind == "JointRevoluteZ":
        frame = _turned_frame(joint.frame, column, 2)
    elif kind == "JointPrismaticX":
        frame = _turned_frame(joint.frame, column, 0)
    markers = []
    for side, name in enumerate((joint.parent, joint.child)):
        if name == GROUND:
            origin, rot = np.zeros(3), np.eye(3)
        else:
            b = mechanism.body_index(name)
            origin = np.asarray(mechanism.bodies[b].center_of_mass, dtype=float)
            rot = ref_rot[b]
        local = rot.T @ (point - origin)
        marker_name = f"Marker{side}:{joint.name}"
        if frame is None:
            marker = eu.MarkerBodyPosition(name=marker_name, bodyNumber=item_of(name),
                                           localPosition=local.tolist())
        else:
            marker = eu.MarkerBodyRigid(
                name=marker_name, bodyNumber=item_of(name),
                localHT=exu.HT(rotation=(rot.T @ frame).tolist(), translation=local.tolist()))
        markers.append(mbs.AddMarker(marker))
    if kind == "JointSpherical":
        obj = eu.ObjectJointSpherical(name=joint.name, markerNumbers=markers,
                                      constrainedAxes=[1, 1, 1],
                                      visualization=eu.VObjectJointSpherical(show=False))
    elif kind == "JointRevoluteZ":
        obj = eu.ObjectJointRevoluteZ(name=joint.name, markerNumbers=markers,
                                      visualization=eu.VObjectJointRevoluteZ(show=False))
    else:
        obj = eu.ObjectJointPrismaticX(name=joint.name, markerNumbers=markers,
                                       visualization=eu.VObjectJointPrismaticX(show=False))
    mbs.AddObject(obj)


def _coordinate_drive(mbs, node: int, stroke: SmoothStroke, sign: float, eu) -> None:
    """Prescribe the last Rxyz coordinate of ``node`` (rotation about the input axis)."""
    ground_node = mbs.AddNode(eu.NodePointGround())
    m0 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    m1 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=node, coordinate=5))

    offset, offset_t = _coordinate_user_functions(mbs, stroke, sign)
    mbs.AddObject(
        eu.ObjectConnectorCoordinate(
            markerNumbers=[m0, m1],
            offsetUserFunction=offset,
            offsetUserFunction_t=offset_t,
            visualization=eu.VObjectConnectorCoordinate(show=False),
        )
    )


def _symbolic_ops(es) -> tuple:
    """The operations of a stroke's law (:meth:`SmoothStroke.law`) on Exudyn's symbolic
    expressions (``exudyn.symbolic``): ``clip`` and ``gate`` as ``min``/``max`` and
    ``IfThenElse``, the same values as on numbers."""
    zero = es.Real(0.0)

    def clip(x):
        return es.min(es.max(x, 0.0), 1.0)

    def gate(t, duration, x):
        return es.IfThenElse(t < 0.0, zero, es.IfThenElse(t > duration, zero, x))

    return es.cos, es.sin, clip, gate


def _symbolic_user_function(mbs, function, name: str, item_type: str):
    """``function`` recorded as an Exudyn symbolic user function (evaluated by Exudyn itself,
    without a Python call at each Newton iteration), kept alive in ``mbs.variables``; None
    where Exudyn cannot record it (the caller then passes the Python function)."""
    from exudyn.advancedUtilities import CreateSymbolicUserFunction

    try:
        symbolic = CreateSymbolicUserFunction(mbs, function, name, itemTypeName=item_type)
    except (TypeError, ValueError, RuntimeError, AttributeError):  # pragma: no cover
        return None
    mbs.variables.setdefault("workbench symbolic user functions", []).append(symbolic)
    return symbolic


def _coordinate_user_functions(mbs, stroke: SmoothStroke, sign: float):
    """``sign · q(t)`` and its rate as the ``offsetUserFunction`` and
    ``offsetUserFunction_t`` of an ``ObjectConnectorCoordinate``: symbolic (Exudyn
    evaluates them; the same values, measured: the same trajectories bit for bit), or the
    Python functions of :func:`stroke_user_functions` where Exudyn cannot record them."""
    import exudyn as exu

    position, rate, _ = stroke.law(_symbolic_ops(exu.symbolic))

    def offset(mbs, t, itemNumber, lOffset):  # noqa: ARG001, N803 - Exudyn's names
        return sign * position(t)

    def offset_t(mbs, t, itemNumber, lOffset):  # noqa: ARG001, N803
        return sign * rate(t)

    kind = "ObjectConnectorCoordinate"
    functions = (_symbolic_user_function(mbs, offset, "offsetUserFunction", kind),
                 _symbolic_user_function(mbs, offset_t, "offsetUserFunction_t", kind))
    if None in functions:  # pragma: no cover - Exudyn could not record them
        return stroke_user_functions(stroke, sign)
    return functions


def _offset_user_function(mbs, stroke: SmoothStroke, component: int):
    """The ``offsetUserFunction`` of a generic joint driven through its offset: ``q(t)`` in
    ``component``, 0 in the others; symbolic where Exudyn can record it (as
    :func:`_coordinate_user_functions`), else a Python function."""
    import exudyn as exu

    es = exu.symbolic
    position = stroke.law(_symbolic_ops(es))[0]

    def offset(mbs, t, itemNumber, offsetUserFunctionParameters):  # noqa: ARG001, N803
        out = [es.Real(0.0)] * 6
        out[component] = position(t)
        return out

    symbolic = _symbolic_user_function(mbs, offset, "offsetUserFunction", "ObjectJointGeneric")
    if symbolic is not None:
        return symbolic

    def python_offset(mbs_, t, item_number, offset, _v=stroke.position):  # pragma: no cover # noqa: ARG001
        out = [0.0] * 6
        out[component] = _v(t)
        return out

    return python_offset


def _helical_constraint(
    mbs, mechanism: Mechanism, joint, nodes: list[int], ref_rot: np.ndarray, eu
) -> None:
    """``a·r − p φ_z = const`` for a body on a helical joint to the ground.

    The body's Rxyz node has local z along the joint axis ``a`` (so ``φ_z`` is the turn
    about the axis while the generic joint locks the other rotations); ``r`` is its position,
    ``p`` the pitch per radian. An ObjectConnectorCoordinateVector on the node's total
    coordinates (MarkerNodeCoordinates includes the reference values) imposes it.
    """
    body = joint.child if joint.parent == GROUND else joint.parent
    b = mechanism.body_index(body)
    axis = ref_rot[b][:, 2]
    row = np.array([[axis[0], axis[1], axis[2], 0.0, 0.0, -joint.pitch]])
    com = np.asarray(mechanism.bodies[b].center_of_mass, dtype=float)
    # reference rotation parameters of the node: Rxyz angles of ref_rot[b]
    from exudyn.rigidBodyUtilities import RotationMatrix2RotXYZ

    phi_ref = np.asarray(RotationMatrix2RotXYZ(ref_rot[b]), dtype=float)
    offset = float(axis @ com - joint.pitch * phi_ref[2])
    ground_node = mbs.AddNode(eu.NodePointGround())
    m0 = mbs.AddMarker(eu.MarkerNodeCoordinates(nodeNumber=ground_node))
    m1 = mbs.AddMarker(eu.MarkerNodeCoordinates(nodeNumber=nodes[b]))
    mbs.AddObject(
        eu.ObjectConnectorCoordinateVector(
            markerNumbers=[m0, m1],
            scalingMarker0=np.zeros((1, 0)),
            scalingMarker1=row,
            offset=[offset],
        )
    )


#: Largest ``|a_x|``, the global x component of a joint axis ``a``, for which a body's node
#: is aligned with that axis (an Rxyz node with local z = ``a``). Exudyn's Tait–Bryan
#: rotation is ``A = Rx Ry Rz``, so such a node's middle angle is ``asin(a_x)``, constant
#: while the body turns about ``a``; at ``|a_x| = 1`` (an axis along global x) the node is
#: singular and the solver's Jacobian with it (the first step fails). Beyond the
#: limit (middle angle above 81.9°, its cosine below 0.14) the drive or the helix is a
#: joint-coordinate constraint on Euler parameters instead.
ALIGN_LIMIT = 0.99


def _aligned_frame(frame: np.ndarray, column: int) -> np.ndarray | None:
    """The joint frame turned cyclically so that its ``column`` is z, or None when an Rxyz
    node with that reference rotation would be near its singularity (:data:`ALIGN_LIMIT`)."""
    turned = np.asarray(frame, dtype=float)[:, [(column + 1) % 3, (column + 2) % 3, column]]
    if abs(float(turned[0, 2])) > ALIGN_LIMIT:
        return None
    return turned


@dataclass(frozen=True)
class _CoordinateRow:
    """One equation of a joint-coordinate constraint (``_JointCoordinates``).

    ``component``: the joint's component whose position function
    (:func:`workbench.kinematics.rows.row_residuals`) is held: a free translation (a slide),
    a free rotation (a turn) or the helix. ``value`` and ``rate``: the prescribed coordinate
    ``q(t)`` and ``dq/dt`` of a drive; None: held at 0 (a constraint).
    """

    component: int
    value: Any = None
    rate: Any = None


@numba.njit(cache=True, nogil=True)
def _node_state(q, start, size, ref_rot, x, rot, g):  # pragma: no cover - compiled
    """Centre of mass ``x``, rotation since assembly ``rot`` (node rotation · ref_rotᵀ) and
    ``G`` (``ω = G q̇_rot``, global) of one node from its total coordinates.

    ``size``: 6 (Rxyz angles) or 7 (Euler parameters, normalised; ``G`` the exact
    differential, Exudyn's ``G(p) / |p|²``).
    """
    node = np.empty((3, 3))
    for i in range(3):
        x[i] = q[start + i]
    if size == 7:
        a0, a1, a2, a3 = q[start + 3], q[start + 4], q[start + 5], q[start + 6]
        n2 = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3
        s = 1.0 / math.sqrt(n2)
        e0, e1, e2, e3 = a0 * s, a1 * s, a2 * s, a3 * s
        node[0, 0] = 1.0 - 2.0 * (e3 * e3 + e2 * e2)
        node[0, 1] = 2.0 * (e2 * e1 - e3 * e0)
        node[0, 2] = 2.0 * (e3 * e1 + e2 * e0)
        node[1, 0] = 2.0 * (e3 * e0 + e2 * e1)
        node[1, 1] = 1.0 - 2.0 * (e3 * e3 + e1 * e1)
        node[1, 2] = 2.0 * (e3 * e2 - e1 * e0)
        node[2, 0] = 2.0 * (e3 * e1 - e2 * e0)
        node[2, 1] = 2.0 * (e3 * e2 + e1 * e0)
        node[2, 2] = 1.0 - 2.0 * (e2 * e2 + e1 * e1)
        f = 2.0 / n2
        g[0, 0], g[0, 1], g[0, 2], g[0, 3] = -f * a1, f * a0, -f * a3, f * a2
        g[1, 0], g[1, 1], g[1, 2], g[1, 3] = -f * a2, f * a3, f * a0, -f * a1
        g[2, 0], g[2, 1], g[2, 2], g[2, 3] = -f * a3, -f * a2, f * a1, f * a0
    else:
        c0, s0 = math.cos(q[start + 3]), math.sin(q[start + 3])
        c1, s1 = math.cos(q[start + 4]), math.sin(q[start + 4])
        c2, s2 = math.cos(q[start + 5]), math.sin(q[start + 5])
        node[0, 0], node[0, 1], node[0, 2] = c1 * c2, -c1 * s2, s1
        node[1, 0] = s0 * s1 * c2 + c0 * s2
        node[1, 1] = -s0 * s1 * s2 + c0 * c2
        node[1, 2] = -s0 * c1
        node[2, 0] = -c0 * s1 * c2 + s0 * s2
        node[2, 1] = c0 * s1 * s2 + s0 * c2
        node[2, 2] = c0 * c1
        g[0, 0], g[0, 1], g[0, 2] = 1.0, 0.0, s1
        g[1, 0], g[1, 1], g[1, 2] = 0.0, c0, -c1 * s0
        g[2, 0], g[2, 1], g[2, 2] = 0.0, s0, c0 * c1
    for i in range(3):
        for j in range(3):
            rot[i, j] = node[i, 0] * ref_rot[j, 0] + node[i, 1] * ref_rot[j, 1] \
                + node[i, 2] * ref_rot[j, 2]


class _JointCoordinates:
    """A joint's coordinates (slide, turn, helix) on the node coordinates of its two bodies.

    The user functions of one ``ObjectConnectorCoordinateVector``: marker 0 is the parent's
    node, marker 1 the child's (the ground: a ground node without coordinates); Exudyn hands
    over their total coordinates ``q`` (position of the centre of mass, then the rotation
    parameters: Euler parameters or Rxyz angles) and rates ``q_t``. The coordinates are the
    position functions of the joint rows (:mod:`workbench.kinematics.rows`), turns unwrapped
    against their last value; the Jacobian is the rows on the twists at the centres of mass
    composed with ``v = ẋ``, ``ω = G q̇_rot``. Position level: the coordinates minus their
    prescribed values; velocity level (index 2): the Jacobian times ``q_t`` minus the
    prescribed rates. Exudyn calls both functions at every Newton iteration.
    """

    def __init__(self, mechanism: Mechanism, joint, rows: list[_CoordinateRow],
                 sizes: tuple[int, int], ref_rot: np.ndarray) -> None:
        from workbench.kinematics.rows import ConstraintRow, row_table

        self.rows = list(rows)
        # the helix's turn is read from an extra free-rotation row about its axis
        comps = [r.component for r in rows]
        self.helix = [i for i, c in enumerate(comps) if c == HELIX]
        wanted = comps + ([5] if self.helix else [])
        self.table = row_table(mechanism, [ConstraintRow(joint.name, c) for c in wanted])
        self.turning = np.flatnonzero([3 <= c <= 5 for c in wanted])  # rows that are turns
        self.sides = [None if name == GROUND else mechanism.body_index(name)
                      for name in (joint.parent, joint.child)]
        self.sizes = sizes
        self.ref_rot = [None if b is None else np.ascontiguousarray(ref_rot[b])
                        for b in self.sides]
        nb = len(mechanism.bodies)
        self.positions = np.array([b.center_of_mass for b in mechanism.bodies],
                                  dtype=float).reshape(1, nb, 3)
        self.rotations = np.broadcast_to(np.eye(3), (1, nb, 3, 3)).copy()
        self.turns = np.zeros(len(wanted))  # last turn per row (unwrapping)
        self._drives = [(i, r.value, r.rate) for i, r in enumerate(rows) if r.value is not None]

    def evaluate(self, t: float, q) -> tuple[np.ndarray, np.ndarray]:
        """(residuals (R,), Jacobian (R, len(q))) at time t."""
        from workbench.kinematics.rows import row_blocks, row_residuals

        q = np.asarray(q, dtype=float)
        gs = []
        start = 0
        for b, size, ref in zip(self.sides, self.sizes, self.ref_rot, strict=True):
            if b is None:
                gs.append(None)
                continue
            g = np.zeros((3, 4))
            _node_state(q, start, size, ref, self.positions[0, b], self.rotations[0, b], g)
            gs.append(g[:, : size - 3])
            start += size
        wrapped = row_residuals(self.table, self.positions, self.rotations)[0]
        value = wrapped.copy()
        two_pi = 2.0 * math.pi
        for i in self.turning:  # unwrap against the last call's turn
            value[i] += two_pi * np.round((self.turns[i] - value[i]) / two_pi)
            self.turns[i] = value[i]
        for i in self.helix:  # g = slide − p θ: with the unwrapped turn of the extra row
            value[i] -= self.table.pitch[i] * (value[-1] - wrapped[-1])
        coeffs = row_blocks(self.table, self.positions, self.rotations).coeffs[0]  # (R, 2, 6)
        nr = len(self.rows)
        res = value[:nr].copy()
        for i, target, _ in self._drives:
            res[i] -= target(t)
        jac = np.zeros((nr, q.shape[0]))
        start = 0
        for s, (b, size) in enumerate(zip(self.sides, self.sizes, strict=True)):
            if b is None:
                continue
            side = 1 - s  # the rows' sides: 0 child, 1 parent
            jac[:, start : start + 3] = coeffs[:nr, side, 3:]
            jac[:, start + 3 : start + size] = coeffs[:nr, side, :3] @ gs[s]
            start += size
        return res, jac

    def constraint(self, mbs, t, item_number, q, q_t, velocity_level):  # noqa: ARG002
        """Exudyn's ``constraintUserFunction``."""
        res, jac = self.evaluate(t, q)
        if not velocity_level:
            return res
        out = jac @ np.asarray(q_t, dtype=float)
        for i, _, rate in self._drives:
            out[i] -= rate(t)
        return out

    def jacobian(self, mbs, t, item_number, q, q_t, velocity_level):  # noqa: ARG002
        """Exudyn's ``jacobianUserFunction`` (position level, also for index 2)."""
        return self.evaluate(t, q)[1]


def _joint_coordinate_constraint(mbs, mechanism: Mechanism, joint, rows, nodes: list[int],
                                 ref_rot: np.ndarray, aligned, eu) -> _JointCoordinates:
    """The joint-coordinate constraint of ``rows`` for one joint (``_JointCoordinates``)."""
    sizes, markers = [], []
    for name in (joint.parent, joint.child):
        if name == GROUND:
            sizes.append(0)
            node = mbs.AddNode(eu.NodePointGround())
        else:
            sizes.append(6 if name in aligned else 7)
            node = nodes[mechanism.body_index(name)]
        markers.append(mbs.AddMarker(eu.MarkerNodeCoordinates(nodeNumber=node)))
    functions = _JointCoordinates(mechanism, joint, rows, (sizes[0], sizes[1]), ref_rot)
    mbs.AddObject(
        eu.ObjectConnectorCoordinateVector(
            name=f"{joint.name}.coordinates",
            markerNumbers=markers,
            scalingMarker0=np.zeros((len(rows), sizes[0])),
            scalingMarker1=np.zeros((len(rows), sizes[1])),
            constraintUserFunction=functions.constraint,
            jacobianUserFunction=functions.jacobian,
        )
    )
    return functions


#: Index-3 runs: relative Newton tolerances tried in turn (from the run's own, at least the
#: first) when the solver fails within the first :data:`INDEX3_EARLY_STEPS` steps, where
#: the residual Newton can reach is a rounding floor relative to the first step's small
#: motion (the stroke starts at rest). Rationale: docs/simulation.md, section "Index-3
#: start-up".
INDEX3_TOLERANCES = (1e-8, 1e-7, 1e-6)
#: A failure within this many steps of a run is retried at the next tolerance.
INDEX3_EARLY_STEPS = 10
#: Index-2 runs: the factors by which the run's relative Newton tolerance is loosened, in
#: turn, when the solver fails within the first :data:`INDEX3_EARLY_STEPS` steps. Newton's
#: error is relative to the first iterate's residual, which shrinks with the step at a start
#: from rest, so a fine step meets the rounding floor above a tight tolerance there; the
#: loosest tried is :data:`INDEX2_LOOSEST`.
INDEX2_LOOSENING = (10.0, 100.0)
#: The loosest relative Newton tolerance an index-2 run is retried at.
INDEX2_LOOSEST = 1e-8
#: Sparse runs reuse the analysed pattern of the first factorisation
#: (``linearSolver.reuseAnalyzedPattern``): the model's Jacobian keeps its pattern along a
#: run, so the same factors at less cost; False: Exudyn's default (analyse every time).
REUSE_SPARSE_PATTERN = True


def run_segment(mech, drive, gravity, forces, twists, step, n_steps, options, n_kept=None,
                t0: float = 0.0, t_total: float | None = None):
    """One Exudyn run of a mechanism from its assembled configuration.

    An index-3 run whose Newton iteration fails within its first steps is rebuilt and run
    again at the next of :data:`INDEX3_TOLERANCES` (the one used is the trajectory's
    ``provenance.solver.newton_relative_tolerance``).

    Parameters
    ----------
    mech : Mechanism
    drive : SmoothStroke, FreeMotion or None
        A stroke is prescribed; otherwise no drive constraint.
    gravity : array-like, shape (3,), or None
        [m/s²].
    forces : mapping of str to array-like (3,) or callable, or None
        Forces at bodies' centres of mass [N] (callables of this segment's time).
    twists : ndarray, shape (B, 6), or None
        Initial ``[ω, v_com]`` of every body.
    step : float
        Fixed step [s].
    n_steps : int
        Steps to integrate.
    options : dict of str to Any
        ``index2``, ``spectral_radius``, ``newton_tolerance``, ``verbose``,
        ``linear_solver`` (an Exudyn ``LinearSolverType`` name), optionally ``progress``
        (called with the whole run's simulated time before each step).
    n_kept : int, optional
        Number of rows Exudyn gets (:func:`build_model`).
    t0, t_total : float, optional
        Where this segment starts in the whole run and the run's length [s], for the error
        message (the solver's own clock starts at 0 in every segment).

    Returns
    -------
    trajectory : Trajectory or None
        None when the sensors kept fewer than 3 steps; its provenance holds the drive, the
        loads (gravity, force names) and the solver settings.
    model : ExudynModel
    error : SimulationError or None
        The solver's failure (the trajectory then holds the steps before it).
    """
    tol = float(options["newton_tolerance"])
    first = tol
    while True:
        traj, model, error, early, index2 = _run_once(
            mech, drive, gravity, forces, twists, step, n_steps, options, n_kept, t0, t_total,
            tol)
        if index2:
            looser = [first * f for f in INDEX2_LOOSENING
                      if tol < first * f <= max(INDEX2_LOOSEST, first)]
        else:
            looser = [t for t in INDEX3_TOLERANCES if t > max(tol, INDEX3_TOLERANCES[0])]
        if error is None or not early or not looser:
            return traj, model, error
        tol = looser[0]


def _run_once(mech, drive, gravity, forces, twists, step, n_steps, options, n_kept, t0,
              t_total, newton_tolerance):
    """:func:`run_segment` at one Newton tolerance; also whether it failed within its first
    steps, and whether it ran at index 2."""
    exu, _ = exudyn_items()
    model = build_model(mech, drive=drive, gravity=gravity, forces=forces,
                        initial_twists_com=twists, n_kept=n_kept,
                        index2=bool(options["index2"]))
    use_index2 = bool(options["index2"]) and model.drive_kind != "joint-offset"
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = float(n_steps * step)
    ti.numberOfSteps = int(n_steps)
    ti.adaptiveStep = False
    ti.minimumStepSize = min(float(ti.minimumStepSize), float(step))  # steps below 1e-8 s
    ti.verboseMode = 1 if options["verbose"] else 0
    # index-3 runs (drive through a joint offset): at least INDEX3_TOLERANCES[0], above the
    # rounding floor Newton meets on larger loops
    tol = newton_tolerance if use_index2 else max(newton_tolerance, INDEX3_TOLERANCES[0])
    ti.newton.relativeTolerance = tol
    ti.newton.absoluteTolerance = tol * 1e-2
    ti.generalizedAlpha.spectralRadius = options["spectral_radius"]
    ti.generalizedAlpha.useIndex2Constraints = use_index2
    ti.generalizedAlpha.useNewmark = use_index2
    ti.generalizedAlpha.computeInitialAccelerations = True
    settings.linearSolver.solverType = getattr(exu.LinearSolverType, options["linear_solver"])
    # sparse: Eigen's SparseLU analyses the Jacobian's pattern (its column ordering) once and
    # reuses it at every later factorisation; the model's pattern never changes (rigid
    # joints, no contact), so the factors and the run are the same bit for bit, measured
    # 4-9 % less solve time (REUSE_SPARSE_PATTERN; docs/simulation.md, "Linear solver")
    settings.linearSolver.reuseAnalyzedPattern = (
        REUSE_SPARSE_PATTERN and options["linear_solver"] == "EigenSparse")
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = float(step)
    settings.solution.sensors.active = True

    error = None
    progress = options.get("progress")
    if progress is not None:  # the whole run's time: this segment starts at t0

        def pre_step(mbs, t: float) -> bool:
            progress(t0 + t)
            return True

        model.mbs.SetPreStepUserFunction(pre_step)
    previous = exu.config.printToConsole
    exu.config.printToConsole = bool(options["verbose"])
    try:
        ok = model.mbs.SolveDynamic(settings)
        reason = "Newton did not converge; check the stroke or use a smaller step"
    except Exception as exc:  # Exudyn raises its own error types
        ok = False
        reason = (f"{str(exc).strip() or type(exc).__name__}: Newton did not converge; the "
                  "drive may push the mechanism through a dead point or out of its range "
                  "(check the stroke), or the step is too large")
    finally:
        exu.config.printToConsole = previous
    early = False
    if not ok:
        total = n_steps * step if t_total is None else t_total
        error = SimulationError(
            f"Exudyn solver failed for {mech.name!r} at t = {_solver_time(model, t0)} s of "
            f"{total:g} s ({reason})"
        )
        early = _stored_steps(model) <= INDEX3_EARLY_STEPS
    try:
        loads = Loads(None if gravity is None else tuple(float(g) for g in gravity),
                      tuple(sorted(forces)) if forces else ())
        traj = _read_trajectory(model, settings, exu, index2=use_index2, drive=drive,
                                loads=loads)
    except Exception:  # nothing stored (failure at the first step)
        traj = None
    if traj is not None and traj.n_steps < 3:
        traj = None
    return traj, model, error, early, use_index2


def _stored_steps(model: ExudynModel) -> int:
    """Steps the sensors stored (0 when nothing could be read)."""
    try:
        return len(model.mbs.GetSensorStoredData(model.sensors["position"][0]))
    except Exception:  # pragma: no cover - best effort
        return 0


def _solver_time(model: ExudynModel, t0: float = 0.0) -> str:
    """Time the solver reached, from the stored sensor data, plus ``t0`` (formatted)."""
    try:
        data = model.mbs.GetSensorStoredData(model.sensors["position"][0])
        return f"{t0 + (float(data[-1, 0]) if len(data) else 0.0):.6g}"
    except Exception:  # pragma: no cover - best effort for the message
        return "?"


def _read_trajectory(model: ExudynModel, settings, exu, *, index2: bool, drive,
                     loads: Loads) -> Trajectory:
    mbs = model.mbs
    data = {k: [mbs.GetSensorStoredData(s) for s in v] for k, v in model.sensors.items()}
    time = data["position"][0][:, 0].copy()
    positions = np.stack([d[:, 1:4] for d in data["position"]], axis=1)
    velocities = np.stack([d[:, 1:4] for d in data["velocity"]], axis=1)
    omegas = np.stack([d[:, 1:4] for d in data["angular_velocity"]], axis=1)
    rotations = np.stack([d[:, 1:10].reshape(-1, 3, 3) for d in data["rotation"]], axis=1)
    # body reference frame = global axes at assembly: R = A A_ref^T, for the nodes whose
    # reference rotation is not the identity (the aligned ones; the others' A is R)
    ref = model.reference_rotations
    turned = np.flatnonzero(np.any(ref != np.eye(3), axis=(1, 2)))
    if turned.size:
        rotations[:, turned] = rotations[:, turned] @ np.swapaxes(ref[turned], -1, -2)[None]
    ti = settings.timeIntegration
    provenance = Provenance(
        starts_at_assembly=True,  # step 0 is the mechanism's assembled configuration
        solver=Solver(
            integrator="generalized-alpha",
            index2=index2,
            newmark=index2,
            step=ti.endTime / ti.numberOfSteps,
            t_end=ti.endTime,
            spectral_radius=ti.generalizedAlpha.spectralRadius,
            newton_relative_tolerance=ti.newton.relativeTolerance,
            adaptive_step=False,
            linear_solver=settings.linearSolver.solverType.name,
        ),
        drive=drive,
        loads=loads,
        released_constraints=tuple(r.label for r in model.released_rows),
        exudyn_version=exu.config.Version(),
    )
    return Trajectory(
        model.mechanism,
        time=time,
        positions=positions,
        rotations=rotations,
        velocities=velocities,
        angular_velocities=omegas,
        provenance=provenance,
    )
