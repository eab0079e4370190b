"""Exudyn time integration of a :class:`~workbench.mechanism.Mechanism`.

The only module that speaks Exudyn. :func:`build_model` turns a mechanism into an Exudyn
rigid-body model (one rigid body per body, each joint a generic joint locking the
components listed in :mod:`workbench.joint_constraints`), with the redundant constraints of
closed loops released so that Exudyn's default sparse solver works; :func:`simulate` runs it
with a fixed step and returns a :class:`~workbench.trajectory.Trajectory`.

Bodies: the node sits at the centre of mass with the global axes of the assembled
configuration (the body's *reference frame*); the input body of a revolute input joint to
the ground uses a Tait–Bryan (Rxyz) node whose local z is the joint axis, so that the drive
is a coordinate constraint on its last rotation coordinate (valid with index-2 constraints).
All other bodies use Euler parameters (no singular orientation).

Redundancy: the locked components of all joints are written as rows of the twist Jacobian
at the assembled configuration; rows are kept greedily in joint order (the drive first), so
the joints listed last (the loop-closing ones) give up their dependent components. This
removes exactly the physical excess (planar four-bar: 3 components of its last joint).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.errors import MechanismError, SimulationError, WorkbenchError
from workbench.joint_constraints import (
    DRIVEN_COMPONENT,
    HELIX,
    ConstraintRow,
    assembled_jacobian,
    constraint_rows,
    independent_rows,
    joint_frame,
    mode_basis,
)
from workbench.mechanism import GROUND, Mechanism
from workbench.trajectory import Trajectory

__all__ = [
    "SmoothStroke",
    "FreeMotion",
    "ExudynModel",
    "build_model",
    "simulate",
    "default_stroke",
]


# --------------------------------------------------------------------------- drives
@dataclass(frozen=True)
class SmoothStroke:
    """Prescribed input: ``q(t) = start + (stop − start)(1 − cos(π t / duration))/2``.

    Relative to the assembled input coordinate (``start = 0`` begins where the mechanism was
    assembled); constant after ``duration``. Zero rate at both ends.

    Parameters
    ----------
    start, stop : float
        Input coordinate change at t = 0 and at t = duration [rad or m].
    duration : float
        Length of the stroke [s].
    """

    start: float
    stop: float
    duration: float

    def value(self, t: float) -> float:
        """q(t)."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        return self.start + (self.stop - self.start) * 0.5 * (1.0 - math.cos(math.pi * tau))

    def rate(self, t: float) -> float:
        """dq/dt."""
        if t < 0.0 or t > self.duration:
            return 0.0
        w = math.pi / self.duration
        return (self.stop - self.start) * 0.5 * w * math.sin(w * t)


@dataclass(frozen=True)
class FreeMotion:
    """Free motion (no drive) from initial velocities consistent with the constraints.

    Parameters
    ----------
    input_rate : float, optional
        Initial rate of the designated input [rad/s or m/s]; the initial body velocities are
        the least-norm combination of the kinematic modes with this input rate.
    initial_twists : array-like, shape (B, 6), optional
        Instead: initial ``[ω, v_com]`` of every body (global frame); they are projected
        onto the mode space, so that they satisfy the velocity constraints.
    """

    input_rate: float | None = None
    initial_twists: Any = None

    def __post_init__(self) -> None:
        if (self.input_rate is None) == (self.initial_twists is None):
            raise WorkbenchError("FreeMotion: give exactly one of input_rate, initial_twists")
        if self.input_rate is not None and not math.isfinite(float(self.input_rate)):
            raise WorkbenchError(f"FreeMotion: input_rate must be finite, got {self.input_rate}")


Drive = SmoothStroke | FreeMotion


def default_stroke(mechanism: Mechanism) -> tuple[float, float]:
    """Default input stroke relative to the assembled input coordinate.

    Uses ``mechanism.input_range`` (absolute range of the input coordinate, as builders
    declare it) and ``mechanism.input_value`` (the assembled value) when present: the stroke
    runs from the assembled value to the farther end, kept ``5 %`` of the range away from
    it (dead points live at the ends). Otherwise a quarter turn.

    Parameters
    ----------
    mechanism : Mechanism

    Returns
    -------
    stroke : tuple of float
        (start, stop), start = 0.
    """
    rng = getattr(mechanism, "input_range", None)
    value = getattr(mechanism, "input_value", None)
    if rng is None or value is None:
        return (0.0, 0.5 * math.pi)
    lo, hi = float(rng[0]), float(rng[1])
    margin = 0.05 * (hi - lo)
    target = hi - margin if (hi - value) >= (value - lo) else lo + margin
    return (0.0, target - float(value))


# --------------------------------------------------------------------------- model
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
    initial_twists: np.ndarray | None = None,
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
    initial_twists : ndarray, shape (B, 6), optional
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
        A joint the Exudyn layer cannot represent (helical joint between two moving
        bodies or about an axis that is not a global coordinate axis).
    """
    exu, eu = _exudyn()
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    bodies = mechanism.bodies
    nb = len(bodies)
    prescribed = isinstance(drive, SmoothStroke)

    # which rows Exudyn gets: drive first, then joints in order; dependent ones released
    rows = constraint_rows(mechanism, drive_input=prescribed)
    jac = assembled_jacobian(mechanism, rows)
    if n_kept is None:
        keep = set(independent_rows(jac).tolist())
    else:
        keep = set(_best_rows(jac, n_kept, first=prescribed).tolist())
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
            joint_frame(joint)[:, 2], joint_frame(mechanism.joint(aligned[body]))[:, 2]
        ):
            raise MechanismError(
                f"body {body!r}: joints {aligned[body]!r} and {joint.name!r} would both need "
                "its node aligned with their axes"
            )
        aligned.setdefault(body, joint.name)
        ref_rot[mechanism.body_index(body)] = joint_frame(mechanism.joint(aligned[body]))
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
    twists = np.zeros((nb, 6)) if initial_twists is None else np.asarray(initial_twists)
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
            comp = DRIVEN_COMPONENT[joint.kind]
            stroke = drive

            def offset_fn(mbs_, t, item_number, offset, _c=comp, _s=stroke):  # noqa: ARG001
                out = [0.0] * 6
                out[_c] = _s.value(t)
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
            rotationMatrixAxes=joint_frame(joint).tolist(),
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
                bodyNumber=body_numbers[b],
                loadVectorUserFunction=lambda mbs_, t, load, _f=force: list(
                    map(float, _f(t))
                ),
            )
        else:
            mbs.CreateForce(bodyNumber=body_numbers[b], loadVector=list(map(float, force)))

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


def _best_rows(jac: np.ndarray, count: int, *, first: bool) -> np.ndarray:
    """``count`` best-conditioned rows (QR with column pivoting on Jᵀ); row 0 kept if ``first``."""
    import scipy.linalg as sla

    rows = np.arange(jac.shape[0])
    head: list[int] = []
    a = jac.copy()
    if first:
        q = a[0] / np.linalg.norm(a[0])
        a = a[1:] - np.outer(a[1:] @ q, q)
        rows = rows[1:]
        head, count = [0], count - 1
    _, _, perm = sla.qr(a.T, mode="economic", pivoting=True)
    return np.array(head + sorted(rows[perm[:count]].tolist()), dtype=int)


def _coordinate_drive(mbs, node: int, stroke: SmoothStroke, sign: float, eu) -> None:
    """Prescribe the last Rxyz coordinate of ``node`` (rotation about the input axis)."""
    ground_node = mbs.AddNode(eu.NodePointGround())
    m0 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
    m1 = mbs.AddMarker(eu.MarkerNodeCoordinate(nodeNumber=node, coordinate=5))

    def offset(mbs_, t, item_number, value):  # noqa: ARG001
        return sign * stroke.value(t)

    def offset_t(mbs_, t, item_number, value):  # noqa: ARG001
        return sign * stroke.rate(t)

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


# --------------------------------------------------------------------------- simulate
def simulate(
    mechanism: Mechanism,
    t_end: float = 1.0,
    step: float = 1e-3,
    drive: Drive | None = None,
    *,
    stroke: tuple[float, float] | None = None,
    gravity: Any = None,
    forces: Mapping[str, Any] | None = None,
    index2: bool = True,
    spectral_radius: float = 0.9,
    newton_tolerance: float = 1e-10,
    verbose: bool = False,
    save_to: str | os.PathLike | None = None,
) -> Trajectory:
    """Integrate the motion of a mechanism with Exudyn, fixed step, every step recorded.

    Parameters
    ----------
    mechanism : Mechanism
        Starts from its assembled configuration.
    t_end : float, default 1
        End time [s].
    step : float, default 1e-3
        Fixed time step [s] (no adaptive step changes).
    drive : SmoothStroke, FreeMotion or None
        None: the input moves smoothly over ``stroke`` (default :func:`default_stroke`)
        within ``t_end``. ``FreeMotion(rate)``: no drive, initial velocities from the
        kinematic modes.
    stroke : tuple of float, optional
        (start, stop) of the default drive, relative to the assembled input coordinate.
    gravity : array-like, shape (3,), optional
        Gravitational acceleration [m/s²].
    forces : mapping of str to array-like (3,) or callable, optional
        Forces at bodies' centres of mass [N].
    index2 : bool, default True
        Index-2 (velocity-level) constraints with Newmark: velocities satisfy the velocity
        constraints to solver tolerance (the screw axes are computed from velocities).
        False: Exudyn's default index-3 generalized-α (positions exact, velocities not).
    spectral_radius : float, default 0.9
        Generalized-α / Newmark numerical damping parameter.
    newton_tolerance : float, default 1e-10
        Relative Newton tolerance (at least 1e-8 for index-3 runs, which stagnate near 1e-9
        on larger closed loops).
    verbose : bool, default False
        Let Exudyn print its solver output.
    save_to : path-like, optional
        Also save the trajectory there (NPZ). Nothing is written otherwise.

    Returns
    -------
    trajectory : Trajectory

    Raises
    ------
    WorkbenchError
        Bad arguments (the message names them).
    SimulationError
        The solver failed (the message says when and why).
    """
    exu, _ = _exudyn()
    if not isinstance(mechanism, Mechanism):
        raise WorkbenchError(f"mechanism: expected a Mechanism, got {type(mechanism).__name__}")
    for name, value in (("t_end", t_end), ("step", step)):
        if not (isinstance(value, (int, float, np.integer, np.floating))
                and not isinstance(value, bool) and math.isfinite(value) and value > 0):
            raise WorkbenchError(f"{name}: expected a finite positive number, got {value!r}")
    if gravity is not None:
        g = np.asarray(gravity, dtype=float) if _numeric(gravity) else None
        if g is None or g.shape != (3,) or not np.all(np.isfinite(g)):
            raise WorkbenchError(f"gravity: expected 3 finite numbers [m/s²], got {gravity!r}")
    for name, force in (forces or {}).items():
        if not callable(force):
            f = np.asarray(force, dtype=float) if _numeric(force) else None
            if f is None or f.shape != (3,) or not np.all(np.isfinite(f)):
                raise WorkbenchError(f"forces[{name!r}]: expected 3 finite numbers [N]")
    if stroke is not None:
        if isinstance(drive, FreeMotion):
            raise WorkbenchError("stroke: not used with drive=FreeMotion(...); give one of them")
        st = np.asarray(stroke, dtype=float) if _numeric(stroke) else None
        if st is None or st.shape != (2,) or not np.all(np.isfinite(st)):
            raise WorkbenchError(f"stroke: expected (start, stop), finite, got {stroke!r}")
    t_end, step = float(t_end), float(step)
    n_steps = int(round(t_end / step))
    if n_steps < 2 or abs(n_steps * step - t_end) > 1e-9 * t_end:
        raise WorkbenchError(f"t_end / step must be an integer >= 2, got {t_end}/{step}")

    twists = None
    if drive is None:
        if mechanism.input is None:
            raise WorkbenchError(
                f"mechanism {mechanism.name!r} has no input joint: give "
                "drive=FreeMotion(initial_twists=...)"
            )
        s0, s1 = default_stroke(mechanism) if stroke is None else stroke
        drive = SmoothStroke(float(s0), float(s1), float(t_end))
    if isinstance(drive, FreeMotion):
        if drive.initial_twists is not None:
            twists = _project_twists(mechanism, drive.initial_twists)
        else:
            twists = _mode_twists(mechanism, drive.input_rate)
    elif not isinstance(drive, SmoothStroke):
        raise WorkbenchError(f"drive: expected SmoothStroke or FreeMotion, got {drive!r}")

    options = dict(index2=index2, spectral_radius=spectral_radius,
                   newton_tolerance=newton_tolerance, verbose=verbose)
    traj = _integrate(mechanism, drive, gravity, forces, twists, step, n_steps, options)
    traj.metadata["gravity"] = None if gravity is None else [float(g) for g in gravity]
    traj.metadata["forces"] = sorted(forces) if forces else []
    if save_to is not None:
        traj.save(save_to)
    return traj


@dataclass(frozen=True)
class _ShiftedStroke(SmoothStroke):
    """A stroke continued from time ``t0`` on, relative to its value there."""

    t0: float = 0.0

    def value(self, t: float) -> float:
        return SmoothStroke.value(self, t + self.t0) - SmoothStroke.value(self, self.t0)

    def rate(self, t: float) -> float:
        return SmoothStroke.rate(self, t + self.t0)


#: Largest number of model rebuilds (re-chosen redundant constraints) in one run.
MAX_SEGMENTS = 20
#: Rebuild when (smallest / largest pivot of J Jᵀ)² of Exudyn's rows falls below this.
SWITCH_RATIO = 1e-4


def _integrate(mechanism, drive, gravity, forces, twists, step, n_steps, options):
    """Integrate in segments: rebuild the model where its released rows stop being redundant.

    The constraints released as redundant are chosen at the assembled configuration; an
    overconstrained loop (e.g. the Bennett linkage at θ1 = π) can reach configurations
    where that choice fails. The kept rows' conditioning is monitored along the run; when
    it degrades, the mechanism is re-posed at the last good step, the rows are chosen anew
    there, and the integration continues from the stored state (same step, drive shifted in
    time). The segments are joined into one trajectory relative to the original assembly.
    """
    segments = []
    mech, drv, tw = mechanism, drive, twists
    t0, remaining = 0.0, n_steps
    rot_acc = np.broadcast_to(np.eye(3), (len(mechanism.bodies), 3, 3)).copy()
    n_kept = None
    while True:
        traj, model, error = _run_segment(mech, drv, gravity, _shift_forces(forces, t0), tw,
                                          step, remaining, options, n_kept)
        n_kept = len(model.kept_rows)
        switch = _switch_step(traj, model) if traj is not None else None
        if switch is None or switch < 2 or len(segments) >= MAX_SEGMENTS:
            if error is not None:
                raise error
            segments.append((t0, traj, rot_acc, model))
            break
        k = switch - 1  # the last well-conditioned step
        segments.append((t0, traj.slice(0, k + 1), rot_acc, model))
        new_rot = traj.rotations[k] @ rot_acc
        mech = reposed(mech, traj, k)
        tw = np.concatenate([traj.angular_velocities[k], traj.velocities[k]], axis=-1)
        t0 += float(traj.time[k])
        if isinstance(drv, SmoothStroke):  # continue the original stroke from t0 on
            drv = _ShiftedStroke(drv.start, drv.stop, drv.duration, t0=t0)
        rot_acc = new_rot
        remaining -= k
    traj = _join(mechanism, segments)
    _check_reduced_model(traj, segments[-1][3], step)
    return traj


def _shift_forces(forces, t0: float):
    if not forces or t0 == 0.0:
        return forces
    return {n: ((lambda t, _f=f: _f(t + t0)) if callable(f) else f) for n, f in forces.items()}


def _run_segment(mech, drive, gravity, forces, twists, step, n_steps, options, n_kept=None):
    """One Exudyn run; returns (trajectory or None, model, error or None)."""
    exu, _ = _exudyn()
    model = build_model(mech, drive=drive, gravity=gravity, forces=forces, initial_twists=twists,
                        n_kept=n_kept)
    use_index2 = bool(options["index2"]) and model.drive_kind != "joint-offset"
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.endTime = float(n_steps * step)
    ti.numberOfSteps = int(n_steps)
    ti.adaptiveStep = False
    ti.verboseMode = 1 if options["verbose"] else 0
    # index-3 runs (drive through a joint offset) stagnate near 1e-9 on larger loops
    tol = options["newton_tolerance"] if use_index2 else max(options["newton_tolerance"], 1e-8)
    ti.newton.relativeTolerance = tol
    ti.newton.absoluteTolerance = tol * 1e-2
    ti.generalizedAlpha.spectralRadius = options["spectral_radius"]
    ti.generalizedAlpha.useIndex2Constraints = use_index2
    ti.generalizedAlpha.useNewmark = use_index2
    ti.generalizedAlpha.computeInitialAccelerations = True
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
    if not ok:
        error = SimulationError(
            f"Exudyn solver failed for {mech.name!r} at t = {_solver_time(model)} s of "
            f"{n_steps * step:g} s ({reason})"
        )
    try:
        traj = _read_trajectory(model, settings, exu, index2=use_index2, drive=drive)
    except Exception:  # nothing stored (failure at the first step)
        traj = None
    if traj is not None and traj.n_steps < 3:
        traj = None
    return traj, model, error


def _switch_step(traj: Trajectory, model: ExudynModel) -> int | None:
    """First step where Exudyn's independent rows become ill-conditioned, or None."""
    from workbench.joint_constraints import jacobian_blocks
    from workbench.projection import mode_projection

    if not model.released_rows:
        return None
    blocks = jacobian_blocks(traj.mechanism, traj.positions, traj.rotations, model.kept_rows)
    x = np.zeros((traj.n_steps, len(traj.mechanism.bodies), 6))
    ratio = mode_projection(blocks, x).conditioning
    bad = np.nonzero(ratio < SWITCH_RATIO)[0]
    return int(bad[0]) if bad.size else None


def reposed(mechanism: Mechanism, traj: Trajectory, k: int) -> Mechanism:
    """The mechanism assembled at step ``k`` of a trajectory (bodies and joints moved there).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism the trajectory belongs to.
    traj : Trajectory
    k : int
        Step index.

    Returns
    -------
    mechanism : Mechanism
        Same names and kinds; points, shapes, mass properties and joint frames moved with
        their bodies (a joint's point and axis with its parent, ``axis2`` with its child).
    """
    from workbench.mechanism import Body, Joint

    def pose(name: str):
        if name == GROUND:
            return np.eye(3), np.zeros(3), np.zeros(3)
        b = mechanism.body_index(name)
        return (traj.rotations[k, b], traj.positions[k, b],
                np.asarray(mechanism.bodies[b].center_of_mass))

    bodies = []
    for body in mechanism.bodies:
        r, x, c = pose(body.name)
        shape = None if body.shape is None else body.shape.transformed(r, x - r @ c)
        bodies.append(Body(
            body.name, (np.asarray(body.points) - c) @ r.T + x, mass=body.mass,
            center_of_mass=x, inertia=r @ np.asarray(body.inertia) @ r.T, shape=shape,
            density=body.density,
        ))
    joints = []
    for joint in mechanism.joints:
        rp, xp, cp = pose(joint.parent)
        rc, _, _ = pose(joint.child)
        joints.append(Joint(
            joint.name, joint.kind, joint.parent, joint.child,
            xp + rp @ (np.asarray(joint.point) - cp), rp @ np.asarray(joint.axis),
            None if joint.axis2 is None else rc @ np.asarray(joint.axis2), joint.lead,
        ))
    return Mechanism(bodies, joints, input=mechanism.input, name=mechanism.name,
                     parameters=mechanism.parameters, allow_free=mechanism.allow_free)


def _join(mechanism: Mechanism, segments) -> Trajectory:
    """One trajectory from segments (t0, traj, rotation at segment start, model)."""
    if len(segments) == 1:
        return segments[0][1]
    parts = {k: [] for k in ("time", "positions", "rotations", "velocities",
                             "angular_velocities")}
    for i, (t0, traj, rot0, _) in enumerate(segments):
        sl = slice(0 if i == 0 else 1, None)  # the first step repeats the previous last
        parts["time"].append(traj.time[sl] + t0)
        parts["positions"].append(traj.positions[sl])
        parts["rotations"].append(traj.rotations[sl] @ rot0[None])
        parts["velocities"].append(traj.velocities[sl])
        parts["angular_velocities"].append(traj.angular_velocities[sl])
    meta = dict(segments[0][1].metadata)
    meta["segments"] = [
        {"t0": float(t0), "released_constraints": [r.label for r in model.released_rows]}
        for t0, _, _, model in segments
    ]
    return Trajectory(mechanism, metadata=meta,
                      **{k: np.concatenate(v) for k, v in parts.items()})


def _numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _check_reduced_model(traj: Trajectory, model: ExudynModel, step: float) -> None:
    """Raise when the reduced loops did not stay closed along the run.

    The released components are re-chosen where their conditioning degrades (see
    :func:`_integrate`), but near a singular configuration an index-2 run can still let the
    joints separate. The joint position residual (all components, released ones included)
    then grows far beyond the O(h²) drift of index-2 integration, and the run is refused
    with a clear message rather than returned.
    """
    if not model.released_rows:
        return
    from workbench.joint_constraints import position_residual_parts

    parts = position_residual_parts(traj.mechanism, traj.positions, traj.rotations)
    size = traj.size()
    worst = np.zeros(traj.n_steps)
    for dx, dphi in parts.values():
        worst = np.maximum(worst, np.maximum(dx / size, dphi))
    limit = max(1e-5, 100.0 * step**2)
    bad = np.nonzero(worst > limit)[0]
    if bad.size:
        k = int(bad[0])
        raise SimulationError(
            f"{traj.mechanism.name!r}: the loop opened at t = {traj.time[k]:.4g} s (joint "
            f"residual {worst[k]:.2e} relative): the constraints released as redundant "
            f"({', '.join(r.label for r in model.released_rows)}) do not close the loop "
            "accurately there (near a singular configuration); use a smaller step or keep "
            "the motion within the input range"
        )


def _solver_time(model: ExudynModel) -> str:
    """Time the solver reached, from the stored sensor data (formatted)."""
    try:
        data = model.mbs.GetSensorStoredData(model.sensors["position"][0])
        return f"{float(data[-1, 0]):.6g}" if len(data) else "0"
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
        "solver": {
            "integrator": "generalized-alpha",
            "index2": index2,
            "newmark": index2,
            "step": settings.timeIntegration.endTime / settings.timeIntegration.numberOfSteps,
            "t_end": settings.timeIntegration.endTime,
            "spectral_radius": settings.timeIntegration.generalizedAlpha.spectralRadius,
            "newton_relative_tolerance": settings.timeIntegration.newton.relativeTolerance,
            "adaptive_step": False,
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


def _drive_meta(drive) -> dict[str, Any]:
    if isinstance(drive, SmoothStroke):
        return {"kind": "smooth_stroke", "start": drive.start, "stop": drive.stop,
                "duration": drive.duration}
    twists = None if drive.initial_twists is None else np.asarray(drive.initial_twists).tolist()
    return {"kind": "free", "input_rate": drive.input_rate, "initial_twists": twists}


def _project_twists(mechanism: Mechanism, twists: Any) -> np.ndarray:
    """Initial twists (B, 6) projected onto the mode space at the assembled configuration."""
    nb = len(mechanism.bodies)
    x = np.asarray(twists, dtype=float)
    if x.shape != (nb, 6) or not np.all(np.isfinite(x)):
        raise WorkbenchError(
            f"FreeMotion.initial_twists: expected finite shape ({nb}, 6), got {x.shape}"
        )
    row, _ = mode_basis(mechanism)
    flat = x.reshape(-1)
    return (flat - row.T @ (row @ flat)).reshape(nb, 6)


def _mode_twists(mechanism: Mechanism, input_rate: float) -> np.ndarray:
    """Initial body twists [ω, v_com] (B, 6) from the kinematic modes, input at ``input_rate``.

    The least-norm combination of the modes (null space of the twist Jacobian at the
    assembled configuration) whose input-joint rate is ``input_rate``.
    """
    nb = len(mechanism.bodies)
    _, modes = mode_basis(mechanism)  # (6B, mobility)
    if modes.shape[1] == 0:
        raise SimulationError(f"{mechanism.name!r} has mobility 0: nothing can move")
    if mechanism.input is None:
        raise WorkbenchError("FreeMotion needs a mechanism with a designated input joint")
    joint = mechanism.joint(mechanism.input)
    comp = DRIVEN_COMPONENT.get(joint.kind)
    if comp is None:
        raise WorkbenchError(f"input joint {joint.name!r} ({joint.kind}) has no rate")
    drive_row = assembled_jacobian(mechanism, [ConstraintRow(joint.name, comp)])[0]
    rates = drive_row @ modes  # input rate of each mode
    norm2 = float(rates @ rates)
    if norm2 <= 1e-18 * max(1.0, float(np.abs(drive_row).max()) ** 2):
        raise SimulationError(
            f"input joint {joint.name!r} has zero rate in every mode (input-singular)"
        )
    coeff = rates * (float(input_rate) / norm2)
    x = modes @ coeff
    return x.reshape(nb, 6)

