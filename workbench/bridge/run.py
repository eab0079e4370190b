"""``simulate(...)``: check the arguments, set up the drive, integrate in segments, check.

The constraints released as redundant are chosen at the assembled configuration; where a
run makes that choice ill-conditioned, ``_integrate`` re-poses the mechanism there
(:func:`reposed`), rebuilds the model (:mod:`workbench.bridge.model`) and continues; the
segments are joined into one trajectory and the reduced model is checked to have kept the
loops closed; the returned trajectory is checked to hold every joint
(:data:`JOINT_TRANSLATION_TOLERANCE`, :data:`JOINT_ROTATION_TOLERANCE`). Free motion starts
from initial twists in the mode space. :func:`integrate` is the Exudyn part alone, its
result plain data to check (:meth:`Integration.trajectory`) in another process.

``MAX_SEGMENTS``, ``SWITCH_RATIO`` and the joint tolerances are read here at run time:
patch them on this module (``workbench.bridge.run``), not on the package that re-exports
them.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from workbench.bridge.budget import check_run_size
from workbench.bridge.drive_functions import Drive, FreeMotion, SmoothStroke, default_stroke
from workbench.bridge.model import ExudynModel, exudyn_items, run_segment
from workbench.errors import SimulationError, WorkbenchError
from workbench.kinematics import analyze
from workbench.model import GENERIC, GROUND, Mechanism
from workbench.motion import Trajectory
from workbench.motion.points import mechanism_size
from workbench.motion.provenance import Segment
from workbench.motion.tables import axes_csv_pairs
from workbench.motion.twist_constraints import ConstraintRow, assembled_jacobian

__all__ = ["simulate", "integrate", "Integration", "IntegratedSegment", "reposed",
           "MAX_SEGMENTS", "SWITCH_RATIO", "JOINT_TRANSLATION_TOLERANCE",
           "JOINT_ROTATION_TOLERANCE"]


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
    linear_solver: str = "auto",
    max_memory: Any = None,
    progress: Callable[[float], None] | None = None,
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
        Relative Newton tolerance. Index-3 runs use at least 1e-8, and one that fails
        within its first steps is run again at 1e-7, then 1e-6
        (:data:`workbench.bridge.model.INDEX3_TOLERANCES`; rationale: ``docs/simulation.md``,
        "Index-3 start-up"). The tolerance used is
        ``trajectory.provenance.solver.newton_relative_tolerance``.
    verbose : bool, default False
        Let Exudyn print its solver output.
    save_to : path-like, optional
        Also save the trajectory there (NPZ). Nothing is written otherwise.
    linear_solver : {"auto", "sparse", "dense"}, default "auto"
        Exudyn's linear solver (``linearSolver.solverType``): ``"sparse"`` is
        ``EigenSparse``, ``"dense"`` ``EXUdense``; ``"auto"``: dense up to
        :data:`DENSE_MAX_BODIES` bodies, sparse above (rationale: ``docs/simulation.md``,
        "Linear solver"). Both give the same trajectory to round-off;
        ``trajectory.provenance.solver.linear_solver`` names the one used.
    max_memory : int or str, optional
        Limit of the run's estimated memory, bytes or a size such as ``"8G"`` (default
        4 GiB or ``$WORKBENCH_MAX_MEMORY``; :mod:`workbench.bridge.budget`): a longer
        run is refused before it starts, with the estimate in the message.
    progress : callable, optional
        Called with the simulated time [s] before each step (Exudyn's pre-step user
        function; e.g. :class:`workbench.app.progress.SolveProgress`). It must be quick and
        must not raise.

    Returns
    -------
    trajectory : Trajectory

    Raises
    ------
    WorkbenchError
        Bad arguments (the message names them; a ``ValueError``).
    SimulationError
        The solver failed (the message says when and why), a loop reduced to its
        independent constraints opened, or the run violates one of its joints beyond
        :data:`JOINT_TRANSLATION_TOLERANCE` / :data:`JOINT_ROTATION_TOLERANCE` (the message
        names the joint, the residual, the time and the tolerance).
    """
    traj = integrate(mechanism, t_end, step, drive, stroke=stroke, gravity=gravity,
                     forces=forces, index2=index2, spectral_radius=spectral_radius,
                     newton_tolerance=newton_tolerance, verbose=verbose,
                     linear_solver=linear_solver, max_memory=max_memory,
                     progress=progress).trajectory()
    if save_to is not None:
        traj.save(save_to)
    return traj


def integrate(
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
    linear_solver: str = "auto",
    max_memory: Any = None,
    progress: Callable[[float], None] | None = None,
) -> Integration:
    """Exudyn's part of :func:`simulate`: the run integrated, in segments, not yet checked.

    ``simulate(...)`` is ``integrate(...).trajectory()`` (then saved with ``save_to``).
    The result is plain data (picklable): a run solved in another process
    (:func:`workbench.app.main_job.run`) is handed over as it is, and checked where it is
    read; the checks need compiled kernels that the integration itself does not.

    Parameters
    ----------
    mechanism, t_end, step, drive, stroke, gravity, forces, index2, spectral_radius, \
newton_tolerance, verbose, linear_solver, max_memory, progress
        As :func:`simulate`.

    Returns
    -------
    Integration

    Raises
    ------
    WorkbenchError
        Bad arguments (as :func:`simulate`).
    SimulationError
        The solver failed (the message says when and why).
    """
    exu, _ = exudyn_items()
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
    n_steps = check_run_size(len(mechanism.bodies), t_end, step, max_memory,
                             n_pairs=len(axes_csv_pairs(mechanism)))
    if n_steps < 2 or abs(n_steps * step - t_end) > 1e-9 * t_end:
        raise WorkbenchError(f"t_end / step must be an integer >= 2, got {t_end}/{step}")

    twists = None
    if drive is None:
        if mechanism.input is None:
            raise WorkbenchError(
                f"mechanism {mechanism.name!r} has no input joint: give "
                "drive=FreeMotion(initial_twists_com=...)"
            )
        s0, s1 = default_stroke(mechanism) if stroke is None else stroke
        drive = SmoothStroke(float(s0), float(s1), float(t_end))
    if isinstance(drive, FreeMotion):
        if drive.initial_twists_com is not None:
            twists = _project_twists(mechanism, drive.initial_twists_com)
        else:
            twists = _mode_twists(mechanism, drive.input_rate)
    elif not isinstance(drive, SmoothStroke):
        raise WorkbenchError(f"drive: expected SmoothStroke or FreeMotion, got {drive!r}")

    options = dict(index2=index2, spectral_radius=spectral_radius,
                   newton_tolerance=newton_tolerance, verbose=verbose,
                   linear_solver=_exudyn_linear_solver(linear_solver, mechanism),
                   progress=progress)
    return _integrate(mechanism, drive, gravity, forces, twists, step, n_steps, options)


#: Exudyn's linear solvers by the names ``simulate(linear_solver=...)`` accepts.
LINEAR_SOLVERS = {"sparse": "EigenSparse", "dense": "EXUdense"}
#: ``linear_solver="auto"``: Exudyn's dense solver up to this many moving bodies, sparse
#: above (rationale: docs/simulation.md, section "Linear solver").
DENSE_MAX_BODIES = 3


def _exudyn_linear_solver(choice: Any, mechanism: Mechanism) -> str:
    """The Exudyn ``LinearSolverType`` name for ``simulate(linear_solver=choice)``."""
    if not isinstance(choice, str) or choice not in ("auto", *LINEAR_SOLVERS):
        raise WorkbenchError(
            f"linear_solver: expected 'auto', 'sparse' or 'dense', got {choice!r}"
        )
    if choice == "auto":
        choice = "dense" if len(mechanism.bodies) <= DENSE_MAX_BODIES else "sparse"
    return LINEAR_SOLVERS[choice]


#: A returned run holds every joint to this translation residual, relative to the
#: mechanism's size (:func:`workbench.motion.points.mechanism_size`): the largest locked
#: translation of any joint
#: (:func:`workbench.motion.twist_constraints.position_residual_parts`, all locked
#: components, enforced and released) at any step. A check for violated joints (a joint
#: driven along the wrong direction, a constraint the model lost: residuals of the order of
#: the motion itself), not for accuracy, which :func:`workbench.motion.validate` reports.
#: Rationale: docs/simulation.md, section "Joint tolerances".
JOINT_TRANSLATION_TOLERANCE = 1e-2
#: A returned run holds every joint to this rotation residual [rad] (the largest locked
#: rotation of any joint at any step; see :data:`JOINT_TRANSLATION_TOLERANCE`).
JOINT_ROTATION_TOLERANCE = 1e-2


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
        traj, model, error = run_segment(mech, drv, gravity, _shift_forces(forces, t0), tw,
                                         step, remaining, options, n_kept, t0=t0,
                                         t_total=n_steps * step)
        n_kept = len(model.kept_rows)
        if traj is None and error is None:  # solved, but the sensors kept too few samples
            error = SimulationError(
                f"Exudyn recorded no usable trajectory for {mechanism.name!r} with step "
                f"{step:g} s (its sensors missed the steps); use a larger step"
            )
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
            drv = dataclasses.replace(drv, shift=t0)
        rot_acc = new_rot
        remaining -= k
    return Integration(mechanism, float(step), tuple(
        IntegratedSegment(float(seg_t0), seg_traj, rot0, tuple(seg_model.kept_rows),
                          tuple(seg_model.released_rows))
        for seg_t0, seg_traj, rot0, seg_model in segments))


@dataclasses.dataclass(frozen=True, eq=False)
class IntegratedSegment:
    """One segment of an :class:`Integration`: a model's run from ``t0`` on.

    Attributes
    ----------
    t0 : float
        Where the segment starts in the whole run [s] (its trajectory's clock starts at 0).
    trajectory : Trajectory
        The segment's run, of its own (re-posed) mechanism.
    rotation : ndarray, shape (B, 3, 3)
        Each body's rotation from the original assembly to the segment's mechanism.
    kept_rows, released_rows : tuple of ConstraintRow
        The rows Exudyn enforced and those released as redundant.
    """

    t0: float
    trajectory: Trajectory
    rotation: np.ndarray
    kept_rows: tuple[ConstraintRow, ...]
    released_rows: tuple[ConstraintRow, ...]


@dataclasses.dataclass(frozen=True, eq=False)
class Integration:
    """A run as Exudyn integrated it (:func:`integrate`): segments, not yet checked.

    Attributes
    ----------
    mechanism : Mechanism
        The mechanism as given (the first segment's).
    step : float
        The fixed step [s].
    segments : tuple of IntegratedSegment
        In time order; more than one where the released rows were chosen anew
        (:data:`MAX_SEGMENTS`).
    """

    mechanism: Mechanism
    step: float
    segments: tuple[IntegratedSegment, ...]

    def trajectory(self) -> Trajectory:
        """The run as one trajectory, checked: what :func:`simulate` returns.

        Each segment is checked against its own model, in its own (re-posed) mechanism's
        joint frames (the reduced loops stayed closed); the joined trajectory is checked to
        hold every joint (:data:`JOINT_TRANSLATION_TOLERANCE`,
        :data:`JOINT_ROTATION_TOLERANCE`).

        Returns
        -------
        Trajectory

        Raises
        ------
        SimulationError
            A loop reduced to its independent constraints opened, or the run violates one
            of its joints beyond the tolerances (the message names the joint, the residual,
            the time and the tolerance).
        """
        segments = self.segments
        # one segment: the residuals of every locked row computed once for both checks
        # (the joined trajectory is the segment's)
        residuals = (_LockedResiduals(segments[0].trajectory) if len(segments) == 1
                     else None)
        for seg in segments:
            _check_reduced_model(seg.trajectory, seg, self.step, t0=seg.t0,
                                 residuals=residuals)
        traj = _join(self.mechanism, segments)
        _check_joints(traj, residuals=residuals)
        return traj


class _LockedResiduals:
    """The position residuals of every locked row of a trajectory's mechanism, computed
    once (:func:`workbench.kinematics.rows.row_residuals`, the functions
    :func:`workbench.motion.twist_constraints.position_residual_parts` reads), for
    :func:`_check_reduced_model` and :func:`_check_joints`.

    ``scaled`` (M, R): ``|g|`` of each row, translations divided by the mechanism's size;
    ``column``: (joint, component) -> its column.
    """

    def __init__(self, traj: Trajectory) -> None:
        from workbench.kinematics.rows import CROSS, ROTATION, row_residuals, row_table
        from workbench.motion.twist_constraints import constraint_rows

        mech = traj.mechanism
        rows = constraint_rows(mech)
        self.mechanism = mech
        self.size = mechanism_size(mech)
        self.column = {(r.joint, int(r.component)): i for i, r in enumerate(rows)}
        self.n_steps = traj.n_steps
        if rows:
            table = row_table(mech, rows)
            g = np.abs(row_residuals(table, traj.positions, traj.rotations))
            self.rotation = (table.form == CROSS) | (table.form == ROTATION)
        else:
            g = np.zeros((traj.n_steps, 0))
            self.rotation = np.zeros(0, dtype=bool)
        self.scaled = g / np.where(self.rotation, 1.0, self.size)

    def worst(self, rows) -> np.ndarray:
        """Per step: the largest scaled residual of those of ``rows`` that are locked
        (a drive's free component is none), shape (M,); zeros without any."""
        cols = sorted({self.column[key] for r in rows
                       if (key := (r.joint, int(r.component))) in self.column})
        if not cols:
            return np.zeros(self.n_steps)
        return self.scaled[:, cols].max(axis=1)

    def all_within(self, translation: float, rotation: float) -> bool:
        """Whether every row at every step is within the tolerances (relative to the
        size for translations, [rad] for rotations; NaN is not)."""
        limit = np.where(self.rotation, rotation, translation)
        return bool(np.all(self.scaled <= limit))


def _shift_forces(forces, t0: float):
    if not forces or t0 == 0.0:
        return forces
    return {n: ((lambda t, _f=f: _f(t + t0)) if callable(f) else f) for n, f in forces.items()}


def _switch_step(traj: Trajectory, model: ExudynModel) -> int | None:
    """First step where Exudyn's independent rows become ill-conditioned, or None."""
    from workbench.motion.projection import row_conditioning

    if not model.released_rows:
        return None
    ratio = row_conditioning(traj.mechanism, traj.positions, traj.rotations, model.kept_rows,
                             below=SWITCH_RATIO)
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
        their bodies (a joint's point and axis with its parent, ``axis2`` with its child; a
        generic joint keeps its ``locked`` components and its whole frame, ``orientation``,
        moves with its parent).
    """
    from workbench.model import Body, Joint

    def pose(name: str):
        # the stored rotation made orthonormal (it is only to the integration's accuracy;
        # shapes and a generic joint's orientation are checked to 1e-9)
        if name == GROUND:
            return np.eye(3), np.zeros(3), np.zeros(3)
        b = mechanism.body_index(name)
        return (_orthonormal(traj.rotations[k, b]), traj.positions[k, b],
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
        point = xp + rp @ (np.asarray(joint.point) - cp)
        if joint.kind == GENERIC:
            # its own locked components, and its whole frame moved with the parent
            joints.append(Joint(
                joint.name, joint.kind, joint.parent, joint.child, point,
                locked=joint.locked, orientation=rp @ joint.frame,
            ))
            continue
        joints.append(Joint(
            joint.name, joint.kind, joint.parent, joint.child, point,
            rp @ np.asarray(joint.axis),
            None if joint.axis2 is None else rc @ np.asarray(joint.axis2), joint.lead,
        ))
    return Mechanism(bodies, joints, input=mechanism.input, name=mechanism.name,
                     parameters=mechanism.parameters, allow_free=mechanism.allow_free)


def _orthonormal(rot: np.ndarray) -> np.ndarray:
    """The rotation matrix nearest to ``rot`` (polar factor; stored rotations are orthonormal
    only to the integration's accuracy)."""
    u, _, vt = np.linalg.svd(np.asarray(rot, dtype=float))
    return u @ vt


def _join(mechanism: Mechanism, segments: tuple[IntegratedSegment, ...]) -> Trajectory:
    """One trajectory from the segments of an :class:`Integration`."""
    if len(segments) == 1:
        return segments[0].trajectory
    parts = {k: [] for k in ("time", "positions", "rotations", "velocities",
                             "angular_velocities")}
    for i, seg in enumerate(segments):
        t0, traj, rot0 = seg.t0, seg.trajectory, seg.rotation
        sl = slice(0 if i == 0 else 1, None)  # the first step repeats the previous last
        parts["time"].append(traj.time[sl] + t0)
        parts["positions"].append(traj.positions[sl])
        parts["rotations"].append(traj.rotations[sl] @ rot0[None])
        parts["velocities"].append(traj.velocities[sl])
        parts["angular_velocities"].append(traj.angular_velocities[sl])
    provenance = dataclasses.replace(segments[0].trajectory.provenance, segments=tuple(
        Segment(t0=float(seg.t0), released_constraints=tuple(r.label for r in seg.released_rows))
        for seg in segments))
    return Trajectory(mechanism, provenance=provenance,
                      **{k: np.concatenate(v) for k, v in parts.items()})


def _numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _check_reduced_model(
    traj: Trajectory, model: Any, step: float, *, t0: float = 0.0,
    residuals: _LockedResiduals | None = None,
) -> None:
    """Raise when the reduced loops did not stay closed along the run.

    The released components are re-chosen where their conditioning degrades (see
    :func:`_integrate`), but near a singular configuration the joints can still separate
    along a released component, which Exudyn does not enforce. The components Exudyn
    enforces drift by O(h²) in index-2 integration (more for a fast motion), and released
    components that are truly redundant follow them; a loop that opens shows as released
    components far above that drift. The run is refused with a clear message then.
    ``model``: its ``kept_rows`` and ``released_rows`` (an :class:`IntegratedSegment`, an
    :class:`~workbench.bridge.model.ExudynModel`). ``residuals``: those of the trajectory's
    rows, already computed (:class:`_LockedResiduals`).
    """
    if not model.released_rows:
        return
    from workbench.motion.twist_constraints import position_residual_parts

    size = mechanism_size(traj.mechanism)

    def worst(rows) -> np.ndarray:
        if residuals is not None:
            return residuals.worst(rows)
        out = np.zeros(traj.n_steps)
        parts = position_residual_parts(traj.mechanism, traj.positions, traj.rotations, rows)
        for dx, dphi in parts.values():
            out = np.maximum(out, np.maximum(dx / size, dphi))
        return out

    released = worst(model.released_rows)
    drift = worst(model.kept_rows)
    limit = np.maximum(max(1e-5, 100.0 * step**2), 10.0 * np.maximum.accumulate(drift))
    bad = np.nonzero(released > limit)[0]
    if bad.size:
        k = int(bad[0])
        raise SimulationError(
            f"{traj.mechanism.name!r}: the loop opened at t = {t0 + traj.time[k]:.4g} s "
            f"(residual "
            f"{released[k]:.2e} relative in the constraints released as redundant, "
            f"{', '.join(r.label for r in model.released_rows)}, against {drift[k]:.2e} in "
            "the enforced ones): they do not close the loop there (near a singular "
            "configuration); use a smaller step or keep the motion within the input range"
        )


def _check_joints(traj: Trajectory, residuals: _LockedResiduals | None = None) -> None:
    """Raise when the returned run violates one of its own joints beyond the tolerances.

    Every locked component of every joint, the ones Exudyn enforced and the ones released
    as redundant, along the whole (joined) run in the mechanism's own joint frames:
    translations relative to the mechanism's size (:func:`workbench.motion.points.mechanism_size`)
    against :data:`JOINT_TRANSLATION_TOLERANCE`,
    rotations against :data:`JOINT_ROTATION_TOLERANCE` [rad]. The first joint and step
    beyond either is named in the error. ``residuals``: the trajectory's, already computed
    (:class:`_LockedResiduals`): a run within the tolerances is accepted from them.
    """
    from workbench.motion.twist_constraints import position_residual_parts

    if residuals is not None and residuals.all_within(JOINT_TRANSLATION_TOLERANCE,
                                                      JOINT_ROTATION_TOLERANCE):
        return

    parts = position_residual_parts(traj.mechanism, traj.positions, traj.rotations)
    size = mechanism_size(traj.mechanism)
    worst = None  # (step, joint, what, value, limit)
    for name, (dx, dphi) in parts.items():
        for what, values, limit in (("translation", dx, JOINT_TRANSLATION_TOLERANCE * size),
                                    ("rotation", dphi, JOINT_ROTATION_TOLERANCE)):
            bad = np.nonzero(~(np.asarray(values) <= limit))[0]  # NaN counts as bad
            if bad.size and (worst is None or bad[0] < worst[0]):
                worst = (int(bad[0]), name, what, float(values[bad[0]]), limit)
    if worst is None:
        return
    k, name, what, value, limit = worst
    if what == "translation":
        detail = (f"locked translation residual {value:.3g} m ({value / size:.2e} of the "
                  f"mechanism size {size:.3g} m), above the tolerance "
                  f"{JOINT_TRANSLATION_TOLERANCE:g} relative (JOINT_TRANSLATION_TOLERANCE)")
    else:
        detail = (f"locked rotation residual {value:.3g} rad, above the tolerance "
                  f"{JOINT_ROTATION_TOLERANCE:g} rad (JOINT_ROTATION_TOLERANCE)")
    raise SimulationError(
        f"{traj.mechanism.name!r}: the run violates joint {name!r} at t = {traj.time[k]:.4g} s: "
        f"{detail}; the trajectory is not returned (use a smaller step or a slower stroke)"
    )


def _project_twists(mechanism: Mechanism, twists: Any) -> np.ndarray:
    """Initial twists (B, 6) projected onto the mode space at the assembled configuration."""
    nb = len(mechanism.bodies)
    x = np.asarray(twists, dtype=float)
    if x.shape != (nb, 6) or not np.all(np.isfinite(x)):
        raise WorkbenchError(
            f"FreeMotion.initial_twists_com: expected finite shape ({nb}, 6), got {x.shape}"
        )
    modes = _mode_space_com(mechanism)
    flat = x.reshape(-1)
    return (modes @ (modes.T @ flat)).reshape(nb, 6)


def _mode_space_com(mechanism: Mechanism) -> np.ndarray:
    """Orthonormal basis (6B, mobility) of the modes' ``twist_com`` at assembly.

    The mode space is the kinematic analysis' (:func:`workbench.kinematics.analyze`), moved
    to the centre of mass and orthonormalised.
    """
    nb = len(mechanism.bodies)
    ana = analyze(mechanism)
    if ana.mobility == 0:
        return np.zeros((6 * nb, 0))
    twists = ana.twists_com().reshape(ana.mobility, 6 * nb).T  # (6B, mobility)
    q, _ = np.linalg.qr(twists)
    return q


def _mode_twists(mechanism: Mechanism, input_rate: float) -> np.ndarray:
    """Initial body twists [ω, v_com] (B, 6) from the kinematic modes, input at ``input_rate``.

    The least-norm combination of the modes (null space of the twist Jacobian at the
    assembled configuration) whose input-joint rate is ``input_rate``.
    """
    nb = len(mechanism.bodies)
    modes = _mode_space_com(mechanism)  # (6B, mobility)
    if modes.shape[1] == 0:
        raise SimulationError(f"{mechanism.name!r} has mobility 0: nothing can move")
    if mechanism.input is None:
        raise WorkbenchError("FreeMotion needs a mechanism with a designated input joint")
    joint = mechanism.joint(mechanism.input)
    comp = joint.driven_component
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
