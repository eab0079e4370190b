"""The Exudyn model of a mechanism: build it, solve one segment, read the trajectory back.

:func:`build_model` turns a mechanism into an Exudyn rigid-body model (one rigid body per
body, each joint a generic joint in its joint frame locking the components of the joint
table, :mod:`workbench.model.joints`), with the redundant constraints of closed loops
released so that Exudyn's linear solvers (dense ``EXUdense`` or sparse ``EigenSparse``, both
needing a regular system Jacobian) work. ``_run_segment`` integrates one such model with a
fixed step and the linear solver chosen by :func:`workbench.simulate.simulate` and returns
what the sensors stored as a
:class:`~workbench.motion.Trajectory` (the segmented run around it is
:mod:`workbench.simulate.run`).

Bodies: the node sits at the centre of mass with the global axes of the assembled
configuration (the body's *reference frame*); a body on a revolute or helical input joint to
the ground, and a body on any helical joint to the ground, uses a Tait–Bryan (Rxyz) node
whose local frame is the joint frame (local z = the joint axis), so that the drive is a
coordinate constraint on its last rotation coordinate (valid with index-2 constraints) and
the helix a linear constraint on its coordinates. All other bodies use Euler parameters (no
singular orientation).

Redundancy: the locked components of all joints are written as rows of the (sparse) twist
Jacobian at the assembled configuration; rows are kept greedily in joint order (the drive
first; :func:`workbench.kinematics.independent_rows`, linear in the size of a chain), so the
joints listed last (the loop-closing ones) give up their dependent components. This removes
exactly the physical excess (planar four-bar: 3 components of its last joint).

Exudyn is imported lazily (in ``_exudyn``), so importing this module stays cheap.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.errors import MechanismError, SimulationError
from workbench.kinematics import independent_rows
from workbench.model import GROUND, HELIX, Mechanism
from workbench.motion import Trajectory
from workbench.motion.twist_constraints import ConstraintRow, assembled_jacobian, constraint_rows
from workbench.simulate.drives import (
    Drive,
    SmoothStroke,
    _drive_meta,
    _stroke_functions,
    _stroke_user_functions,
)

__all__ = ["ExudynModel", "build_model"]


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
    drive_kind: str  # "coordinate", "joint-offset" or "none"
    sensors: dict[str, list[int]] = field(default_factory=dict)


def _exudyn():
    """Exudyn and the few item classes used here (no third-party module is patched)."""
    from types import SimpleNamespace

    import exudyn as exu
    import exudyn.itemInterface as items
    import exudyn.utilities as utilities

    names = ("NodePointGround", "MarkerNodeCoordinate", "MarkerNodeCoordinates",
             "ObjectConnectorCoordinate", "VObjectConnectorCoordinate",
             "ObjectConnectorCoordinateVector", "SensorNode")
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

    Returns
    -------
    model : ExudynModel

    Raises
    ------
    MechanismError
        A joint the Exudyn layer cannot represent (a helical joint between two moving bodies;
        a body that two joints would both need its node aligned with, about different
        axes); an unknown body in ``forces``.
    """
    for body in mechanism.bodies:
        body.require_mass_properties("the Exudyn model integrates motion")
    exu, eu = _exudyn()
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

    # reference rotation per node: a body on a ground revolute input or on a ground helical
    # joint gets an Rxyz node whose local z is the joint axis (its last rotation coordinate
    # is then the joint angle)
    ref_rot = np.broadcast_to(np.eye(3), (nb, 3, 3)).copy()
    aligned: dict[str, str] = {}  # body name -> joint name it is aligned with

    def align(joint) -> str:
        if GROUND not in (joint.parent, joint.child):
            raise MechanismError(
                f"joint {joint.name!r}: a {joint.kind} joint between two moving bodies is not "
                "supported by the Exudyn layer (only to the ground)"
            )
        body = joint.child if joint.parent == GROUND else joint.parent
        if aligned.get(body, joint.name) != joint.name and not np.allclose(
            joint.frame[:, 2], mechanism.joint(aligned[body]).frame[:, 2]
        ):
            raise MechanismError(
                f"body {body!r}: joints {aligned[body]!r} and {joint.name!r} would both need "
                "its node aligned with their axes"
            )
        aligned.setdefault(body, joint.name)
        ref_rot[mechanism.body_index(body)] = mechanism.joint(aligned[body]).frame
        return body

    for joint in mechanism.joints:
        if joint.kind == "helical":
            align(joint)
    drive_kind = "none"
    driven_body = None
    driven_sign = 1.0
    if prescribed:
        joint = mechanism.joint(mechanism.input)
        if joint.kind in ("revolute", "helical") and GROUND in (joint.parent, joint.child):
            driven_body = align(joint)
            driven_sign = 1.0 if joint.parent == GROUND else -1.0
            drive_kind = "coordinate"
        else:
            drive_kind = "joint-offset"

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

    kept_by_joint: dict[str, set[int]] = {}
    for r in kept:
        kept_by_joint.setdefault(r.joint, set()).add(r.component)
    for joint in mechanism.joints:
        comps = kept_by_joint.get(joint.name, set())
        axes = [1 if c in comps else 0 for c in range(6)]
        offset_fn = 0
        if prescribed and drive_kind == "joint-offset" and joint.name == mechanism.input:
            comp = joint.driven_component
            stroke_value = _stroke_functions(drive)[0]

            def offset_fn(mbs_, t, item_number, offset, _c=comp, _v=stroke_value):  # noqa: ARG001
                out = [0.0] * 6
                out[_c] = _v(t)
                return out
        elif prescribed and drive_kind == "coordinate" and joint.name == mechanism.input:
            axes[5] = 0  # the coordinate constraint below drives it
        if joint.kind == "helical" and HELIX in comps:
            _helical_constraint(mbs, mechanism, joint, nodes, ref_rot, eu)
        if not any(axes):
            continue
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


def _coordinate_drive(mbs, node: int, stroke: SmoothStroke, sign: float, eu) -> None:
    """Prescribe the last Rxyz coordinate of ``node`` (rotation about the input axis)."""
    ground_node = mbs.AddNode(eu.NodePointGround())
    m0 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    m1 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=node, coordinate=5))

    offset, offset_t = _stroke_user_functions(stroke, sign)
    mbs.AddObject(
        eu.ObjectConnectorCoordinate(
            markerNumbers=[m0, m1],
            offsetUserFunction=offset,
            offsetUserFunction_t=offset_t,
            visualization=eu.VObjectConnectorCoordinate(show=False),
        )
    )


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


#: Index-3 runs: relative Newton tolerances tried in turn (from the run's own, at least the
#: first) when the solver fails within the first ``INDEX3_EARLY_STEPS`` steps. There the
#: residual Newton can reach is a rounding floor relative to the first step's small motion
#: (the stroke starts at rest): measured for the rotating-squares lattice at h = 1e-3 over a
#: 1 s stroke, 3e-9 (10 x 10), 1.2e-8 (20 x 20), 3e-8 (30 x 30), growing with the steps
#: per stroke squared (30 x 30 over 0.3 s: 4e-9, over 3 s: 2.6e-7), as cond(J) of the kept
#: rows grows with the lattice (2e3, 2e4, 8e4). Exudyn's own joints fail the same way
#: (``studies/benchmarks/exudyn_baseline.py``).
INDEX3_TOLERANCES = (1e-8, 1e-7, 1e-6)
#: A failure within this many steps of an index-3 run is retried at the next tolerance.
INDEX3_EARLY_STEPS = 10


def _run_segment(mech, drive, gravity, forces, twists, step, n_steps, options, n_kept=None,
                 t0: float = 0.0, t_total: float | None = None):
    """One Exudyn run; returns (trajectory or None, model, error or None).

    ``t0`` and ``t_total``: where this segment starts in the whole run and the run's length
    [s], for the error message (the solver's own clock starts at 0 in every segment).
    An index-3 run whose Newton iteration fails within its first steps is rebuilt and run
    again at the next of :data:`INDEX3_TOLERANCES` (the one used is in the trajectory's
    ``metadata["solver"]["newton_relative_tolerance"]``).
    """
    tol = float(options["newton_tolerance"])
    while True:
        traj, model, error, early = _run_once(mech, drive, gravity, forces, twists, step,
                                              n_steps, options, n_kept, t0, t_total, tol)
        looser = [t for t in INDEX3_TOLERANCES if t > max(tol, INDEX3_TOLERANCES[0])]
        if error is None or not early or not looser:
            return traj, model, error
        tol = looser[0]


def _run_once(mech, drive, gravity, forces, twists, step, n_steps, options, n_kept, t0,
              t_total, newton_tolerance):
    """:func:`_run_segment` at one Newton tolerance; also whether an index-3 run failed early."""
    exu, _ = _exudyn()
    model = build_model(mech, drive=drive, gravity=gravity, forces=forces,
                        initial_twists_com=twists, n_kept=n_kept)
    use_index2 = bool(options["index2"]) and model.drive_kind != "joint-offset"
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = float(n_steps * step)
    ti.numberOfSteps = int(n_steps)
    ti.adaptiveStep = False
    ti.minimumStepSize = min(float(ti.minimumStepSize), float(step))  # steps below 1e-8 s
    ti.verboseMode = 1 if options["verbose"] else 0
    # index-3 runs (drive through a joint offset) stagnate near 1e-9 on larger loops
    tol = newton_tolerance if use_index2 else max(newton_tolerance, INDEX3_TOLERANCES[0])
    ti.newton.relativeTolerance = tol
    ti.newton.absoluteTolerance = tol * 1e-2
    ti.generalizedAlpha.spectralRadius = options["spectral_radius"]
    ti.generalizedAlpha.useIndex2Constraints = use_index2
    ti.generalizedAlpha.useNewmark = use_index2
    ti.generalizedAlpha.computeInitialAccelerations = True
    settings.linearSolver.solverType = getattr(exu.LinearSolverType, options["linear_solver"])
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = float(step)
    settings.solution.sensors.active = True

    error = None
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
        early = not use_index2 and _stored_steps(model) <= INDEX3_EARLY_STEPS
    try:
        traj = _read_trajectory(model, settings, exu, index2=use_index2, drive=drive)
    except Exception:  # nothing stored (failure at the first step)
        traj = None
    if traj is not None and traj.n_steps < 3:
        traj = None
    return traj, model, error, early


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


def _read_trajectory(model: ExudynModel, settings, exu, *, index2: bool, drive) -> Trajectory:
    mbs = model.mbs
    data = {k: [mbs.GetSensorStoredData(s) for s in v] for k, v in model.sensors.items()}
    time = data["position"][0][:, 0].copy()
    positions = np.stack([d[:, 1:4] for d in data["position"]], axis=1)
    velocities = np.stack([d[:, 1:4] for d in data["velocity"]], axis=1)
    omegas = np.stack([d[:, 1:4] for d in data["angular_velocity"]], axis=1)
    node_rot = np.stack([d[:, 1:10].reshape(-1, 3, 3) for d in data["rotation"]], axis=1)
    # body reference frame = global axes at assembly: R = A A_ref^T
    rotations = node_rot @ np.swapaxes(model.reference_rotations, -1, -2)[None]
    meta = {
        "starts_at_assembly": True,  # step 0 is the mechanism's assembled configuration
        "solver": {
            "integrator": "generalized-alpha",
            "index2": index2,
            "newmark": index2,
            "step": settings.timeIntegration.endTime / settings.timeIntegration.numberOfSteps,
            "t_end": settings.timeIntegration.endTime,
            "spectral_radius": settings.timeIntegration.generalizedAlpha.spectralRadius,
            "newton_relative_tolerance": settings.timeIntegration.newton.relativeTolerance,
            "adaptive_step": False,
            "linear_solver": settings.linearSolver.solverType.name,
        },
        "drive": _drive_meta(drive),
        "released_constraints": [r.label for r in model.released_rows],
        "exudyn_version": exu.config.Version(),
    }
    return Trajectory(
        model.mechanism,
        time=time,
        positions=positions,
        rotations=rotations,
        velocities=velocities,
        angular_velocities=omegas,
        metadata=meta,
    )
