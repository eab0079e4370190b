"""The joint rows: the one home of every joint's constraint rows, their bias and residuals.

Every consumer reads a joint's rows here: the nodal assembler (:func:`joint_matrix` of
:mod:`workbench.kinematics.constraints`, on the twists at node 1), the rows along a recorded
motion and the mode projection (on the twists at the centre of mass), the accelerations
(the bias ``γ = J̇ x``), the second-order singularity test and the validation of a run (the
position residuals). Which components a joint locks, and its frame, come from the joint
records of :mod:`workbench.model.joints`; what the rows are is decided here, once.

Position constraints
--------------------
A joint connects a marker on its parent and one on its child: both start at the joint point
``P`` with the joint frame ``F = [f_x f_y f_z]`` (``Joint.frame``) and are carried by their
bodies, ``P_s = X_s + R_s a_s`` (``X_s`` the side's reference point, ``R_s`` its rotation
since assembly, ``a_s = P − X_s`` at assembly; the ground has ``X = 0``, ``R = I``). With
``d = P_c − P_p`` and ``p_i = R_p f_i``, ``c_i = R_c f_i`` each row ``r`` is the time
derivative of one position function ``g_r`` (``docs/conventions.md``, The joint rows):

===================  ==================================================  ======================
form                 ``g``                                               row ``dg/dt``
===================  ==================================================  ======================
translation ``t_i``  ``p_i · d`` (Exudyn: in marker 0's frame)           ``p_i · W``
locked rotation      ``ε_ijk p_k · c_j`` (Exudyn's pairs, see            ``ε_ijk (c_j × p_k)·Ω``
                     :func:`~workbench.model.joints.rotation_row_axes`)
helix                ``p_z · d − p θ``                                   ``p_z · W − p p_z · Ω``
free rotation        the turn ``θ`` about ``p_i`` (unwrapped)            ``p_i · Ω``
===================  ==================================================  ======================

with ``Ω = ω_c − ω_p`` and ``W = ḋ − ω_p × d_f``: the relative velocity of the child's
marker against the parent's body point at the slid marker ``P_p + d_f``, where
``d_f = Σ_free (p_i · d) p_i`` is the slide, the part of ``d`` along the joint's free
translations. On the joint's motion ``d = d_f`` and the rows are exactly ``dg/dt``; the
locked part of ``d`` is the constraint's own position residual, which the row leaves out
(``dg/dt = row + (ω_p × p_i) · (d − d_f)``), so that a run drifted off its positions is
measured by its velocity error alone (Exudyn's index-2 rows ``p_i · ḋ`` of joints that do
not slide are these rows). On the joint's own motion the helix's ``θ̇`` is ``p_z · Ω``.
A free rotation row is a drive row (the input's coordinate) or a rate of
:func:`free_rate_rows`.

On a body's twist ``[ω, v_X]`` at its reference point ``X`` a row puts on the child (+) and
the parent (−) the coefficients ``[(Q − X) × e + m, e]`` (translation and helix rows,
``e = p_i``, ``m = −p p_z`` for the helix, else 0; ``Q = P_c`` on the child, ``P_p + d_f``
on the parent) or ``[n, 0]`` (rotation rows, ``n`` the row's direction).

Rolling contact
---------------
A rolling disc (:data:`~workbench.model.joints.ROLLING`: ``P`` its centre, ``a`` its axis
``axis2``, ``r`` its radius, the frame's ``z`` the plane normal) has its translation rows at
the **contact point** ``C = P_c + r w3`` (:func:`~workbench.model.joints.contact_point`:
``w1 = R_c a``, ``w2 = normalize(w1 × p_z)``, ``w3 = w1 × w2``), which moves along the disc:
row ``i`` is ``p_i · (v_c(C) − v_p(C))``, the coefficients those of a translation row with
``Q = C`` on both sides. Along the plane (``tx ty``, form :data:`ROLLING`: rolling without
slip) the rows are **velocity-level only**: no position function ``g`` exists (the
constraint is non-holonomic); :func:`row_residuals` gives 0 for them
(:attr:`RowTable.has_position` is False), their violation is their velocity error alone.
Along the normal (``tz``, form :data:`CONTACT`) ``g = p_z · (C − C_p)``, the height of the
contact point over the parent-carried plane through it at assembly (the rim point lowest
along ``p_z``: its rate is the row). The bias of both is ``γ = ė · (u_c − u_p) + e · (ω_c ×
L̇_c − ω_p × L̇_p)`` with ``u_s = v_s + ω_s × L_s``, ``L_s = C − X_s``, ``Ċ = v_c + ω_c ×
(P_c − X_c) + r ẇ3`` and ``ė = ω_p × e``: ``d/dt (J x) = J ẋ + γ`` holds for
non-holonomic rows too. A disc lying flat on its plane (``|w1 × p_z|`` below
:data:`FLAT_DISC`, 1e-9) has no contact point: :func:`row_blocks`, :func:`row_bias` and
:func:`row_residuals` (so :func:`jacobian_blocks` too) refuse such a step with a
:class:`~workbench.errors.MechanismError` naming the joint and the step, never NaN rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from workbench.errors import MechanismError
from workbench.jit import one_off
from workbench.model import GROUND, HELIX, Mechanism
from workbench.model.joints import (
    component_label,
    frame_column,
    free_components,
    rolls,
    rotation_row_axes,
)

__all__ = [
    "TRANSLATION",
    "ROTATION",
    "CROSS",
    "HELICAL",
    "ROLLING",
    "CONTACT",
    "REFERENCES",
    "FLAT_DISC",
    "ConstraintRow",
    "constraint_rows",
    "free_rate_rows",
    "RowTable",
    "row_table",
    "JacobianBlocks",
    "row_blocks",
    "row_bias",
    "row_residuals",
    "jacobian_blocks",
    "row_dot",
]

#: Row forms (:attr:`RowTable.form`); :data:`ROLLING` rows have no position function.
TRANSLATION, ROTATION, CROSS, HELICAL, ROLLING, CONTACT = 0, 1, 2, 3, 4, 5

#: Reference points a table's twists can be taken at.
REFERENCES = ("com", "node1")

#: A rolling disc with ``|w1 × n|`` (the sine between its axis and the plane normal) below
#: this lies flat on its plane: no contact point, refused (module docstring, Rolling contact).
FLAT_DISC = 1e-9

_NJIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}


@dataclass(frozen=True)
class ConstraintRow:
    """One scalar row: a joint and a component of the joint table (0–6)."""

    joint: str
    component: int

    @property
    def label(self) -> str:
        """E.g. ``"J1.tx"``."""
        return f"{self.joint}.{component_label(self.component)}"


def constraint_rows(mechanism: Mechanism, *, drive_input: bool = False) -> list[ConstraintRow]:
    """All locked components of all joints, in joint order (the drive row first if asked).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    drive_input : bool, default False
        Prepend the input joint's driven component (its coordinate).

    Returns
    -------
    list of ConstraintRow
        The rows.

    Raises
    ------
    MechanismError
        ``drive_input`` without an input joint, or with one that has no coordinate.
    """
    rows: list[ConstraintRow] = []
    if drive_input:
        if mechanism.input is None:
            raise MechanismError(f"mechanism {mechanism.name!r} has no designated input joint")
        joint = mechanism.joint(mechanism.input)
        if joint.driven_component is None:
            raise MechanismError(
                f"input joint {joint.name!r} ({joint.kind}) cannot be driven: it has no single "
                "coordinate (revolute, prismatic, cylindrical, helical, or generic with one free "
                "component)"
            )
        rows.append(ConstraintRow(joint.name, joint.driven_component))
    # the joints' rows are found once per (immutable) mechanism: 5·10^5 rows for a chain of
    # 10^5 links, asked for by every table of its analysis; the rows are immutable too
    rows.extend(mechanism.derived(("constraint_rows",), lambda: tuple(
        ConstraintRow(joint.name, comp)
        for joint in mechanism.joints for comp in joint.locked_components)))
    return rows


def free_rate_rows(mechanism: Mechanism, joint: str) -> tuple[list[ConstraintRow], int]:
    """The free relative rates of a joint as rows (rotations first).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    joint : str
        Joint name.

    Returns
    -------
    rows : list of ConstraintRow
        One per free component (:func:`~workbench.model.joints.free_components`).
    n_rotation : int
        How many of them are rotation rates.
    """
    comps = free_components(mechanism.joint(joint).locked_components)
    return [ConstraintRow(joint, c) for c in comps], sum(1 for c in comps if c >= 3)


@dataclass(frozen=True)
class RowTable:
    """Per-row constants of a list of rows (:func:`row_table`), for the compiled kernels.

    Attributes
    ----------
    rows : tuple of ConstraintRow
        The rows, in order.
    bodies : ndarray of int, shape (R, 2)
        (child, parent) body index of each row; −1 for the ground.
    form : ndarray of int, shape (R,)
        :data:`TRANSLATION`, :data:`ROTATION`, :data:`CROSS`, :data:`HELICAL`,
        :data:`ROLLING` or :data:`CONTACT` (module docstring, Rolling contact).
    column : ndarray of int, shape (R,)
        Frame column carried by the parent (the row's axis; ``k`` of a cross row).
    child_column : ndarray of int, shape (R,)
        Frame column carried by the child (``j`` of a cross row; a free rotation about a
        child-carried axis), −1 where none.
    sign : ndarray, shape (R,)
        ``ε_ijk`` of a cross row, 1 otherwise.
    pitch : ndarray, shape (R,)
        Helical pitch per radian of a helix row, 0 otherwise [m/rad].
    frames : ndarray, shape (R, 3, 3)
        The row's joint frame at assembly (``Joint.frame``).
    arms0 : ndarray, shape (R, 2, 3)
        Joint point minus each side's reference point at assembly (the ground: the joint
        point) [m].
    free : ndarray of bool, shape (R, 3)
        The joint's free translation columns (along which its markers may slide apart).
    same : ndarray of bool, shape (R,)
        Row r has the joint of row r − 1 (its sides' kinematics are reused).
    disc_axis : ndarray, shape (R, 3)
        A rolling disc's axis at assembly (``Joint.axis2``, carried by the child); 0 for
        other rows.
    radius : ndarray, shape (R,)
        A rolling disc's radius [m]; 0 for other rows.
    reference : str
        ``"com"`` or ``"node1"``: where the twists' ``v`` is taken.
    n_bodies : int
        B.
    """

    rows: tuple[ConstraintRow, ...]
    bodies: np.ndarray
    form: np.ndarray
    column: np.ndarray
    child_column: np.ndarray
    sign: np.ndarray
    pitch: np.ndarray
    frames: np.ndarray
    arms0: np.ndarray
    free: np.ndarray
    same: np.ndarray
    disc_axis: np.ndarray
    radius: np.ndarray
    reference: str
    n_bodies: int

    @property
    def n_rows(self) -> int:
        """R."""
        return len(self.rows)

    @property
    def has_position(self) -> np.ndarray:
        """Whether each row has a position function ``g`` (False: a :data:`ROLLING` row,
        velocity level only), shape (R,)."""
        return self.form != ROLLING

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The constants in the kernels' argument order."""
        return (self.bodies, self.form, self.column, self.child_column, self.sign,
                self.pitch, self.frames, self.arms0, self.free, self.same, self.disc_axis,
                self.radius)


def _reference_points(mechanism: Mechanism, reference: str) -> np.ndarray:
    if reference == "com":
        return np.array([b.center_of_mass for b in mechanism.bodies], dtype=float).reshape(-1, 3)
    if reference == "node1":
        return np.array([b.points[0] for b in mechanism.bodies], dtype=float).reshape(-1, 3)
    raise MechanismError(f"reference: expected one of {REFERENCES}, got {reference!r}")


def _row_rule(locked: tuple[int, ...], comp: int, rolling: bool) -> tuple[int, int, int,
                                                                         float]:
    """(form, column, child column, sign) of the row of component ``comp`` of a joint
    locking ``locked`` (:class:`RowTable`): the same for every joint of that locked set
    (and kind of contact: ``rolling``, a rolling disc's)."""
    col, child_col, sgn = frame_column(comp), -1, 1.0
    if rolling and comp < 3:  # at the contact point: tangential, or along the normal z
        kind = CONTACT if comp == 2 else ROLLING
    elif comp == HELIX:
        kind = HELICAL
    elif comp < 3:
        kind = TRANSLATION
    elif comp in locked:
        kind = CROSS
        child_col, col, sgn = rotation_row_axes(locked, comp)
    else:  # a free rotation: about the parent's axis, or the child's (the larger free
        # axis of a joint locking one rotation, e.g. a universal joint's axis2)
        kind = ROTATION
        n_locked_rot = sum(1 for c in locked if 3 <= c <= 5)
        free_rot = sorted(c for c in range(3, 6) if c not in locked)
        if n_locked_rot == 1 and comp == free_rot[-1]:
            child_col = comp - 3
    return kind, col, child_col, sgn


def row_table(
    mechanism: Mechanism, rows: Any = None, *, reference: str = "com"
) -> RowTable:
    """Per-row constants of ``rows`` of ``mechanism`` (module docstring).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism (its assembled configuration is where ``R = I``).
    rows : sequence of ConstraintRow-like, shape (R,), optional
        Objects with ``.joint`` and ``.component``: locked components (constraint rows),
        or free ones (a drive row, free rates). Default: :func:`constraint_rows`.
    reference : {"com", "node1"}, default "com"
        The bodies' reference point: the centre of mass (``twist_com``) or the first
        characteristic point (``twist_node1``).

    Returns
    -------
    RowTable
        The constants.

    Raises
    ------
    MechanismError
        An unknown joint, a component a joint cannot have (the helix of a joint without
        it), or an unknown reference.
    """
    rows = constraint_rows(mechanism) if rows is None else list(rows)
    xref = _reference_points(mechanism, reference)
    # per row: Python lists, made arrays once at the end (an element assignment into numpy
    # costs a microsecond; a chain of 10^5 joints has 5·10^5 rows); what a joint's rows
    # share, found once per joint, and a row's form and columns once per (locked set,
    # component)
    form: list[int] = []
    column: list[int] = []
    child_column: list[int] = []
    sign: list[float] = []
    pitch: list[float] = []
    same: list[bool] = []
    row_joint: list[int] = []  # the row's joint, as a position in the per-joint lists
    joint_frames_: list[np.ndarray] = []
    joint_free: list[list[bool]] = []
    joint_bodies: list[list[int]] = []
    joint_points: list[np.ndarray] = []
    joint_discs: list[tuple[float, float, float, float]] = []
    kept = []
    previous = None
    per_joint: dict[str, tuple[Any, tuple[int, ...], int, bool]] = {}
    row_rule: dict[tuple[tuple[int, ...], int, bool], tuple[int, int, int, float]] = {}
    for row in rows:
        shared = per_joint.get(row.joint)
        if shared is None:
            joint = mechanism.joint(row.joint)
            locked = joint.locked_components
            rolling = rolls(joint.kind)
            shared = (joint, locked, len(joint_frames_), rolling)
            joint_frames_.append(joint.frame)
            joint_points.append(joint.point)
            # a rolling disc's centre moves freely against the parent (its rows are at the
            # contact point)
            joint_free.append([rolling or c not in locked for c in range(3)])
            joint_discs.append((*joint.axis2.tolist(), joint.radius) if rolling
                               else (0.0, 0.0, 0.0, 0.0))
            joint_bodies.append([-1 if name == GROUND else mechanism.body_index(name)
                                 for name in (joint.child, joint.parent)])
            per_joint[joint.name] = shared
        joint, locked, slot, rolling = shared
        comp = row.component
        if type(comp) is not int:
            comp = int(comp)
        rule = row_rule.get((locked, comp, rolling))
        if rule is None:
            if comp == HELIX and HELIX not in locked:
                raise MechanismError(f"joint {joint.name!r} ({joint.kind}) has no helical row")
            if not 0 <= comp <= HELIX:
                raise MechanismError(f"joint {joint.name!r}: no component {comp}")
            rule = row_rule[locked, comp, rolling] = _row_rule(locked, comp, rolling)
        # a ConstraintRow is immutable: the given one is kept as it is
        kept.append(row if type(row) is ConstraintRow and row.component is comp
                    else ConstraintRow(joint.name, comp))
        row_joint.append(slot)
        kind, col, child_col, sgn = rule
        form.append(kind)
        column.append(col)
        child_column.append(child_col)
        sign.append(sgn)
        pitch.append(joint.pitch if kind == HELICAL else 0.0)
        same.append(previous == joint.name)
        previous = joint.name
    at = np.array(row_joint, dtype=np.int64)
    frames = np.array(joint_frames_, dtype=float).reshape(-1, 3, 3)[at]
    free = np.array(joint_free, dtype=np.bool_).reshape(-1, 3)[at]
    sides = np.array(joint_bodies, dtype=np.int64).reshape(-1, 2)
    bodies = sides[at]
    # the arms: joint point minus each side's reference point (the ground: the point)
    points = np.array(joint_points, dtype=float).reshape(-1, 1, 3)
    arms = np.repeat(points, 2, axis=1)
    moving = sides >= 0
    arms[moving] -= xref[sides[moving]]
    arms0 = arms[at]
    form = np.array(form, dtype=np.int64)
    column = np.array(column, dtype=np.int64)
    child_column = np.array(child_column, dtype=np.int64)
    sign = np.array(sign, dtype=float)
    pitch = np.array(pitch, dtype=float)
    same = np.array(same, dtype=np.bool_)
    discs = np.array(joint_discs, dtype=float).reshape(-1, 4)[at]
    return RowTable(tuple(kept), bodies, form, column, child_column, sign, pitch, frames,
                    arms0, free, same, np.ascontiguousarray(discs[:, :3]),
                    np.ascontiguousarray(discs[:, 3]), reference, len(mechanism.bodies))


# ----------------------------------------------------------------------------- kernels
@numba.njit(inline="always", **_NJIT)
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # pragma: no cover


@numba.njit(inline="always", **_NJIT)
def _load_sides(
    positions: np.ndarray, rotations: np.ndarray, k: int, bodies: np.ndarray,
    arms0: np.ndarray, frames: np.ndarray, free: np.ndarray, r: int, fr: np.ndarray,
    arm: np.ndarray, d: np.ndarray, df: np.ndarray, lever: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Side kinematics of row r at step k (index 0 child, 1 parent): the carried frames
    ``fr[s] = R_s F``, arms ``R_s a_s``, ``d = P_c − P_p``, the slide ``d_f`` (``d`` along
    the joint's free translations, parent-carried) and the levers ``P_c − X_c`` and
    ``P_p + d_f − X_p``."""
    for s in range(2):
        b = bodies[r, s]
        if b >= 0:
            r00, r01, r02 = rotations[k, b, 0, 0], rotations[k, b, 0, 1], rotations[k, b, 0, 2]
            r10, r11, r12 = rotations[k, b, 1, 0], rotations[k, b, 1, 1], rotations[k, b, 1, 2]
            r20, r21, r22 = rotations[k, b, 2, 0], rotations[k, b, 2, 1], rotations[k, b, 2, 2]
        else:
            r00, r01, r02 = 1.0, 0.0, 0.0
            r10, r11, r12 = 0.0, 1.0, 0.0
            r20, r21, r22 = 0.0, 0.0, 1.0
        a0, a1, a2 = arms0[r, s, 0], arms0[r, s, 1], arms0[r, s, 2]
        arm[s, 0] = r00 * a0 + r01 * a1 + r02 * a2
        arm[s, 1] = r10 * a0 + r11 * a1 + r12 * a2
        arm[s, 2] = r20 * a0 + r21 * a1 + r22 * a2
        for c in range(3):
            f0, f1, f2 = frames[r, 0, c], frames[r, 1, c], frames[r, 2, c]
            fr[s, c, 0] = r00 * f0 + r01 * f1 + r02 * f2
            fr[s, c, 1] = r10 * f0 + r11 * f1 + r12 * f2
            fr[s, c, 2] = r20 * f0 + r21 * f1 + r22 * f2
    bc, bp = bodies[r, 0], bodies[r, 1]
    for i in range(3):
        xc = positions[k, bc, i] if bc >= 0 else 0.0
        xp = positions[k, bp, i] if bp >= 0 else 0.0
        d[i] = (xc + arm[0, i]) - (xp + arm[1, i])
        df[i] = 0.0
    for c in range(3):
        if free[r, c]:
            t = fr[1, c, 0] * d[0] + fr[1, c, 1] * d[1] + fr[1, c, 2] * d[2]
            df[0] += t * fr[1, c, 0]
            df[1] += t * fr[1, c, 1]
            df[2] += t * fr[1, c, 2]
    for i in range(3):
        lever[0, i] = arm[0, i]
        lever[1, i] = arm[1, i] + df[i]


@numba.njit(inline="always", **_NJIT)
def _directions(
    form: int, col: int, ccol: int, sgn: float, fr: np.ndarray, vec: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """vec[0] ← the row direction ``e`` (translation, helix, rotation) or ``n`` (cross);
    vec[1], vec[2] ← ``c_j`` and ``p_k`` of a cross row."""
    if form == 2:
        for i in range(3):
            vec[1, i] = fr[0, ccol, i]
            vec[2, i] = fr[1, col, i]
        n0, n1, n2 = _cross(vec[1, 0], vec[1, 1], vec[1, 2], vec[2, 0], vec[2, 1], vec[2, 2])
        vec[0, 0], vec[0, 1], vec[0, 2] = sgn * n0, sgn * n1, sgn * n2
    elif form == 1 and ccol >= 0:
        for i in range(3):
            vec[0, i] = fr[0, ccol, i]
    else:
        for i in range(3):
            vec[0, i] = fr[1, col, i]


@numba.njit(inline="always", **_NJIT)
def _contact(
    rotations: np.ndarray, k: int, b: int, r: int, disc_axis: np.ndarray, fr: np.ndarray,
    cw: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """A rolling row's contact directions at step k (``b`` the disc): cw[0] ← the disc axis
    ``w1 = R_c a``, cw[1] ← the rolling direction ``w2 = (w1 × n) / |w1 × n|``, cw[2] ←
    ``w3 = w1 × w2`` (centre to contact point), ``n = fr[1, 2]`` the parent-carried normal;
    returns ``|w1 × n|``."""
    a0, a1, a2 = disc_axis[r, 0], disc_axis[r, 1], disc_axis[r, 2]
    for i in range(3):
        cw[0, i] = rotations[k, b, i, 0] * a0 + rotations[k, b, i, 1] * a1 + \
            rotations[k, b, i, 2] * a2
    u0, u1, u2 = _cross(cw[0, 0], cw[0, 1], cw[0, 2], fr[1, 2, 0], fr[1, 2, 1], fr[1, 2, 2])
    nu = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    cw[1, 0], cw[1, 1], cw[1, 2] = u0 / nu, u1 / nu, u2 / nu
    cw[2, 0], cw[2, 1], cw[2, 2] = _cross(cw[0, 0], cw[0, 1], cw[0, 2], cw[1, 0], cw[1, 1],
                                          cw[1, 2])
    return nu


@numba.njit(**_NJIT)
def _blocks_kernel(
    bodies: np.ndarray, form: np.ndarray, column: np.ndarray, child_column: np.ndarray,
    sign: np.ndarray, pitch: np.ndarray, frames: np.ndarray, arms0: np.ndarray,
    free: np.ndarray, same: np.ndarray, disc_axis: np.ndarray, radius: np.ndarray,
    positions: np.ndarray, rotations: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """Coefficients (M, R, 2, 6) of the rows on ``[ω, v_X]`` (module docstring)."""
    m, nr = rotations.shape[0], bodies.shape[0]
    out = np.empty((m, nr, 2, 6))
    fr = np.empty((2, 3, 3))  # carried frames: fr[s, column] (child 0, parent 1)
    arm = np.empty((2, 3))
    lever = np.empty((2, 3))
    d = np.empty(3)
    df = np.empty(3)
    vec = np.empty((3, 3))
    cw = np.empty((3, 3))
    for k in range(m):
        for r in range(nr):
            if not (r > 0 and same[r]):
                _load_sides(positions, rotations, k, bodies, arms0, frames, free, r, fr, arm, d,
                            df, lever)
            f = form[r]
            _directions(f, column[r], child_column[r], sign[r], fr, vec)
            e0, e1, e2 = vec[0, 0], vec[0, 1], vec[0, 2]
            c0 = c1 = c2 = 0.0  # from the lever's point to the contact point
            if f >= 4:
                _contact(rotations, k, bodies[r, 0], r, disc_axis, fr, cw)
                c0, c1, c2 = radius[r] * cw[2, 0], radius[r] * cw[2, 1], radius[r] * cw[2, 2]
            for s in range(2):
                sg = 1.0 if s == 0 else -1.0
                if bodies[r, s] < 0:
                    for c in range(6):
                        out[k, r, s, c] = 0.0
                elif f == 0 or f == 3 or f >= 4:
                    w0, w1, w2 = _cross(lever[s, 0] + c0, lever[s, 1] + c1, lever[s, 2] + c2,
                                        e0, e1, e2)
                    if f == 3:
                        w0 -= pitch[r] * e0
                        w1 -= pitch[r] * e1
                        w2 -= pitch[r] * e2
                    out[k, r, s, 0] = sg * w0
                    out[k, r, s, 1] = sg * w1
                    out[k, r, s, 2] = sg * w2
                    out[k, r, s, 3] = sg * e0
                    out[k, r, s, 4] = sg * e1
                    out[k, r, s, 5] = sg * e2
                else:
                    out[k, r, s, 0] = sg * e0
                    out[k, r, s, 1] = sg * e1
                    out[k, r, s, 2] = sg * e2
                    out[k, r, s, 3] = 0.0
                    out[k, r, s, 4] = 0.0
                    out[k, r, s, 5] = 0.0
    return out


@numba.njit(inline="always", **_NJIT)
def _rolling_bias(
    rotations: np.ndarray, velocity: np.ndarray, k: int, bodies: np.ndarray, r: int,
    disc_axis: np.ndarray, radius: np.ndarray, fr: np.ndarray, arm: np.ndarray,
    lever: np.ndarray, w: np.ndarray, vec: np.ndarray, cw: np.ndarray,
) -> float:  # pragma: no cover - compiled
    """γ of a rolling or contact row (module docstring, Rolling contact):
    ``ė · (u_c − u_p) + e · (ω_c × L̇_c − ω_p × L̇_p)``."""
    bc, bp = bodies[r, 0], bodies[r, 1]
    nu = _contact(rotations, k, bc, r, disc_axis, fr, cw)
    rad = radius[r]
    n0, n1, n2 = fr[1, 2, 0], fr[1, 2, 1], fr[1, 2, 2]
    x0, x1, x2 = cw[0, 0], cw[0, 1], cw[0, 2]  # w1
    y0, y1, y2 = cw[1, 0], cw[1, 1], cw[1, 2]  # w2
    p0, p1, p2 = _cross(w[0, 0], w[0, 1], w[0, 2], x0, x1, x2)  # ẇ1 = ω_c × w1
    q0, q1, q2 = _cross(w[1, 0], w[1, 1], w[1, 2], n0, n1, n2)  # ṅ = ω_p × n
    a0, a1, a2 = _cross(p0, p1, p2, n0, n1, n2)
    b0, b1, b2 = _cross(x0, x1, x2, q0, q1, q2)
    du0, du1, du2 = a0 + b0, a1 + b1, a2 + b2  # u̇, u = w1 × n
    t = y0 * du0 + y1 * du1 + y2 * du2
    s0, s1, s2 = (du0 - y0 * t) / nu, (du1 - y1 * t) / nu, (du2 - y2 * t) / nu  # ẇ2
    a0, a1, a2 = _cross(p0, p1, p2, y0, y1, y2)
    b0, b1, b2 = _cross(x0, x1, x2, s0, s1, s2)
    h0, h1, h2 = rad * (a0 + b0), rad * (a1 + b1), rad * (a2 + b2)  # r ẇ3
    c0, c1, c2 = rad * cw[2, 0], rad * cw[2, 1], rad * cw[2, 2]  # r w3
    vc0 = velocity[k, bc, 0]
    vc1 = velocity[k, bc, 1]
    vc2 = velocity[k, bc, 2]
    vp0 = velocity[k, bp, 0] if bp >= 0 else 0.0
    vp1 = velocity[k, bp, 1] if bp >= 0 else 0.0
    vp2 = velocity[k, bp, 2] if bp >= 0 else 0.0
    # u_c − u_p: the contact's relative velocity
    a0, a1, a2 = _cross(w[0, 0], w[0, 1], w[0, 2], lever[0, 0] + c0, lever[0, 1] + c1,
                        lever[0, 2] + c2)
    b0, b1, b2 = _cross(w[1, 0], w[1, 1], w[1, 2], lever[1, 0] + c0, lever[1, 1] + c1,
                        lever[1, 2] + c2)
    rel0, rel1, rel2 = vc0 + a0 - vp0 - b0, vc1 + a1 - vp1 - b1, vc2 + a2 - vp2 - b2
    # L̇_c = ω_c × arm_c + r ẇ3; L̇_p = ṗC − v_p = v_c + L̇_c − v_p
    a0, a1, a2 = _cross(w[0, 0], w[0, 1], w[0, 2], arm[0, 0], arm[0, 1], arm[0, 2])
    lc0, lc1, lc2 = a0 + h0, a1 + h1, a2 + h2
    lp0, lp1, lp2 = vc0 + lc0 - vp0, vc1 + lc1 - vp1, vc2 + lc2 - vp2
    a0, a1, a2 = _cross(w[0, 0], w[0, 1], w[0, 2], lc0, lc1, lc2)
    b0, b1, b2 = _cross(w[1, 0], w[1, 1], w[1, 2], lp0, lp1, lp2)
    e0, e1, e2 = vec[0, 0], vec[0, 1], vec[0, 2]
    f0, f1, f2 = _cross(w[1, 0], w[1, 1], w[1, 2], e0, e1, e2)  # ė = ω_p × e
    return (f0 * rel0 + f1 * rel1 + f2 * rel2
            + e0 * (a0 - b0) + e1 * (a1 - b1) + e2 * (a2 - b2))


@numba.njit(**_NJIT)
def _bias_kernel(
    bodies: np.ndarray, form: np.ndarray, column: np.ndarray, child_column: np.ndarray,
    sign: np.ndarray, pitch: np.ndarray, frames: np.ndarray, arms0: np.ndarray,
    free: np.ndarray, same: np.ndarray, disc_axis: np.ndarray, radius: np.ndarray,
    positions: np.ndarray, rotations: np.ndarray,
    omega: np.ndarray, velocity: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """γ = J̇ x per step and row, (M, R): ``d/dt (J x) = J ẋ + γ`` (module docstring)."""
    m, nr = rotations.shape[0], bodies.shape[0]
    out = np.empty((m, nr))
    fr = np.empty((2, 3, 3))  # carried frames: fr[s, column] (child 0, parent 1)
    arm = np.empty((2, 3))
    lever = np.empty((2, 3))
    d = np.empty(3)
    df = np.empty(3)
    vec = np.empty((3, 3))
    w = np.empty((2, 3))
    cen = np.empty(3)  # e · (ω_c × (ω_c × r_c) − ω_p × (ω_p × r_p)) needs this difference
    dd = np.empty(3)  # ḋ
    ddf = np.empty(3)  # ḋ_f
    cw = np.empty((3, 3))
    for k in range(m):
        for r in range(nr):
            if not (r > 0 and same[r]):
                _load_sides(positions, rotations, k, bodies, arms0, frames, free, r, fr, arm, d,
                            df, lever)
                for s in range(2):
                    b = bodies[r, s]
                    for i in range(3):
                        w[s, i] = omega[k, b, i] if b >= 0 else 0.0
                for i in range(3):
                    dd[i] = 0.0
                    cen[i] = 0.0
                for s in range(2):
                    b = bodies[r, s]
                    sg = 1.0 if s == 0 else -1.0
                    c0, c1, c2 = _cross(w[s, 0], w[s, 1], w[s, 2], arm[s, 0], arm[s, 1],
                                        arm[s, 2])
                    q0, q1, q2 = _cross(w[s, 0], w[s, 1], w[s, 2], c0, c1, c2)
                    dd[0] += sg * ((velocity[k, b, 0] if b >= 0 else 0.0) + c0)
                    dd[1] += sg * ((velocity[k, b, 1] if b >= 0 else 0.0) + c1)
                    dd[2] += sg * ((velocity[k, b, 2] if b >= 0 else 0.0) + c2)
                    cen[0] += sg * q0
                    cen[1] += sg * q1
                    cen[2] += sg * q2
                # ḋ_f = Σ_free ((ω_p × p_i)·d + p_i·ḋ) p_i + (p_i·d) ω_p × p_i
                for i in range(3):
                    ddf[i] = 0.0
                for c in range(3):
                    if free[r, c]:
                        u0, u1, u2 = fr[1, c, 0], fr[1, c, 1], fr[1, c, 2]
                        q0, q1, q2 = _cross(w[1, 0], w[1, 1], w[1, 2], u0, u1, u2)
                        a = (q0 * d[0] + q1 * d[1] + q2 * d[2] + u0 * dd[0] + u1 * dd[1]
                             + u2 * dd[2])
                        t = u0 * d[0] + u1 * d[1] + u2 * d[2]
                        ddf[0] += a * u0 + t * q0
                        ddf[1] += a * u1 + t * q1
                        ddf[2] += a * u2 + t * q2
            f = form[r]
            _directions(f, column[r], child_column[r], sign[r], fr, vec)
            om0, om1, om2 = w[0, 0] - w[1, 0], w[0, 1] - w[1, 1], w[0, 2] - w[1, 2]
            if f >= 4:
                out[k, r] = _rolling_bias(rotations, velocity, k, bodies, r, disc_axis,
                                          radius, fr, arm, lever, w, vec, cw)
                continue
            if f == 2:  # ε Ω · (ċ × p + c × ṗ)
                cd0, cd1, cd2 = _cross(w[0, 0], w[0, 1], w[0, 2], vec[1, 0], vec[1, 1],
                                       vec[1, 2])
                pd0, pd1, pd2 = _cross(w[1, 0], w[1, 1], w[1, 2], vec[2, 0], vec[2, 1],
                                       vec[2, 2])
                a0, a1, a2 = _cross(cd0, cd1, cd2, vec[2, 0], vec[2, 1], vec[2, 2])
                b0, b1, b2 = _cross(vec[1, 0], vec[1, 1], vec[1, 2], pd0, pd1, pd2)
                out[k, r] = sign[r] * (om0 * (a0 + b0) + om1 * (a1 + b1) + om2 * (a2 + b2))
                continue
            e0, e1, e2 = vec[0, 0], vec[0, 1], vec[0, 2]
            s_e = 0 if (f == 1 and child_column[r] >= 0) else 1  # the body carrying e
            f0, f1, f2 = _cross(w[s_e, 0], w[s_e, 1], w[s_e, 2], e0, e1, e2)  # ė
            if f == 1:  # ė · Ω
                out[k, r] = f0 * om0 + f1 * om1 + f2 * om2
                continue
            # translation: ė·ḋ + e·(centripetal difference) + (ω_p × ė)·d_f + ė·ḋ_f
            g0, g1, g2 = _cross(w[1, 0], w[1, 1], w[1, 2], f0, f1, f2)
            acc = (f0 * dd[0] + f1 * dd[1] + f2 * dd[2]
                   + e0 * cen[0] + e1 * cen[1] + e2 * cen[2]
                   + g0 * df[0] + g1 * df[1] + g2 * df[2]
                   + f0 * ddf[0] + f1 * ddf[1] + f2 * ddf[2])
            if f == 3:  # − p ė · Ω
                acc -= pitch[r] * (f0 * om0 + f1 * om1 + f2 * om2)
            out[k, r] = acc
    return out


@numba.njit(**_NJIT)
def _residual_kernel(
    bodies: np.ndarray, form: np.ndarray, column: np.ndarray, child_column: np.ndarray,
    sign: np.ndarray, pitch: np.ndarray, frames: np.ndarray, arms0: np.ndarray,
    free: np.ndarray, same: np.ndarray, disc_axis: np.ndarray, radius: np.ndarray,
    positions: np.ndarray, rotations: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """Position functions g (M, R); turns unwrapped along the steps (module docstring)."""
    m, nr = rotations.shape[0], bodies.shape[0]
    out = np.empty((m, nr))
    fr = np.empty((2, 3, 3))  # carried frames: fr[s, column] (child 0, parent 1)
    arm = np.empty((2, 3))
    lever = np.empty((2, 3))
    d = np.empty(3)
    df = np.empty(3)
    vec = np.empty((3, 3))
    aux = np.empty((2, 3))
    cw = np.empty((3, 3))
    last = np.zeros(nr)
    turns = np.zeros(nr)
    for k in range(m):
        for r in range(nr):
            if not (r > 0 and same[r]):
                _load_sides(positions, rotations, k, bodies, arms0, frames, free, r, fr, arm, d,
                            df, lever)
            f = form[r]
            col = column[r]
            if f == 4:  # rolling without slip: no position function
                out[k, r] = 0.0
                continue
            if f == 5:  # the contact point's height over the plane through it at assembly
                nu = _contact(rotations, k, bodies[r, 0], r, disc_axis, fr, cw)
                a0, a1, a2 = disc_axis[r, 0], disc_axis[r, 1], disc_axis[r, 2]
                u0, u1, u2 = _cross(a0, a1, a2, frames[r, 0, 2], frames[r, 1, 2],
                                    frames[r, 2, 2])
                nu0 = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
                out[k, r] = (fr[1, 2, 0] * d[0] + fr[1, 2, 1] * d[1] + fr[1, 2, 2] * d[2]
                             - radius[r] * (nu - nu0))
                continue
            _directions(f, col, child_column[r], sign[r], fr, vec)
            if f == 2:
                out[k, r] = sign[r] * (vec[1, 0] * vec[2, 0] + vec[1, 1] * vec[2, 1]
                                       + vec[1, 2] * vec[2, 2])
                continue
            e0, e1, e2 = vec[0, 0], vec[0, 1], vec[0, 2]
            g = 0.0
            if f == 0 or f == 3:
                g = e0 * d[0] + e1 * d[1] + e2 * d[2]
            if f == 1 or f == 3:
                # the turn about e: of the next frame column, child against parent
                nxt = (col + 1) % 3
                for i in range(3):
                    aux[0, i] = fr[1, nxt, i]
                    aux[1, i] = fr[0, nxt, i]
                x0, x1, x2 = _cross(aux[0, 0], aux[0, 1], aux[0, 2], aux[1, 0], aux[1, 1],
                                    aux[1, 2])
                ang = np.arctan2(x0 * e0 + x1 * e1 + x2 * e2,
                                 aux[0, 0] * aux[1, 0] + aux[0, 1] * aux[1, 1]
                                 + aux[0, 2] * aux[1, 2])
                if k > 0:
                    step = ang - last[r]
                    while step > np.pi:  # jumps larger than π are 2π wraps
                        step -= 2.0 * np.pi
                        turns[r] -= 2.0 * np.pi
                    while step < -np.pi:
                        step += 2.0 * np.pi
                        turns[r] += 2.0 * np.pi
                last[r] = ang
                theta = ang + turns[r]
                g = theta if f == 1 else g - pitch[r] * theta
            out[k, r] = g
    return out


@numba.njit(inline="always", **_NJIT)
def row_dot(
    bodies: np.ndarray, coeffs: np.ndarray, x: np.ndarray, k: int, r: int
) -> float:  # pragma: no cover - compiled
    """``(J x)_r`` at step k from blocks (:class:`JacobianBlocks`), for compiled callers."""
    acc = 0.0
    for side in range(2):
        b = bodies[r, side]
        if b >= 0:
            for c in range(6):
                acc += coeffs[k, r, side, c] * x[k, b, c]
    return acc


@numba.njit(**_NJIT)
def _apply_blocks(
    bodies: np.ndarray, coeffs: np.ndarray, x: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """J·x per step from the blocks; (M, R)."""
    m, nr = coeffs.shape[0], coeffs.shape[1]
    out = np.zeros((m, nr))
    for k in range(m):
        for r in range(nr):
            out[k, r] = row_dot(bodies, coeffs, x, k, r)
    return out


# ----------------------------------------------------------------------------- public
def _state(table: RowTable, positions: Any, rotations: Any) -> tuple[np.ndarray, np.ndarray]:
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    rot = np.ascontiguousarray(rotations, dtype=np.float64)
    nb = table.n_bodies
    if pos.ndim != 3 or pos.shape[1:] != (nb, 3):
        raise MechanismError(f"positions: expected shape (M, {nb}, 3), got {pos.shape}")
    if rot.shape != pos.shape[:2] + (3, 3):
        raise MechanismError(
            f"rotations: expected shape {pos.shape[:2] + (3, 3)}, got {rot.shape}")
    return pos, rot


def _refuse_flat_discs(table: RowTable, rot: np.ndarray) -> None:
    """Raise where a rolling disc of ``table`` lies flat at a step of ``rot`` (M, B, 3, 3).

    Checked once per joint on its first rolling row, in numpy; nothing is done for tables
    without rolling rows.

    Raises
    ------
    MechanismError
        ``|w1 × n| < FLAT_DISC`` at some step: the joint, the first such step and the reason.
    """
    rolling = np.flatnonzero(table.form >= ROLLING)
    if rolling.size == 0:
        return
    first: dict[str, int] = {}
    for r in rolling.tolist():
        first.setdefault(table.rows[r].joint, r)
    at = np.fromiter(first.values(), dtype=np.int64, count=len(first))
    child, parent = table.bodies[at, 0], table.bodies[at, 1]
    axis = table.disc_axis[at]  # (D, 3)
    normal0 = table.frames[at, :, 2]  # (D, 3)
    w1 = np.einsum("mdij,dj->mdi", rot[:, child], axis)  # (M, D, 3)
    n = np.broadcast_to(normal0, w1.shape)
    moving = parent >= 0
    if moving.any():
        n = n.copy()
        n[:, moving] = np.einsum("mdij,dj->mdi", rot[:, parent[moving]], normal0[moving])
    sine = np.linalg.norm(np.cross(w1, n), axis=-1)  # (M, D)
    flat = sine < FLAT_DISC
    if flat.any():
        k, d = np.argwhere(flat)[0]
        name = table.rows[int(at[d])].joint
        raise MechanismError(
            f"joint {name!r}: at step {k} (of the {rot.shape[0]} given) the disc lies flat "
            "on its plane: its contact point is undefined (|axis × normal| = "
            f"{sine[k, d]:.3g} < {FLAT_DISC:g})")


@dataclass(frozen=True)
class JacobianBlocks:
    """Sparse rows on body twists along a motion.

    Row ``r`` is ``Σ_s coeffs[:, r, s] · [ω_b, v_b]`` over its two sides s (child, parent)
    with ``b = bodies[r, s]`` (−1: the ground, no columns).

    Attributes
    ----------
    bodies : ndarray of int, shape (R, 2)
    coeffs : ndarray, shape (M, R, 2, 6)
    n_bodies : int
    """

    bodies: np.ndarray
    coeffs: np.ndarray
    n_bodies: int

    def dense(self) -> np.ndarray:
        """The rows as a dense array, shape (M, R, 6 B)."""
        m, nr = self.coeffs.shape[:2]
        jac = np.zeros((m, nr, 6 * self.n_bodies))
        for side in range(2):
            for r in range(nr):
                b = self.bodies[r, side]
                if b >= 0:
                    jac[:, r, 6 * b : 6 * b + 6] += self.coeffs[:, r, side]
        return jac

    def apply(self, x: np.ndarray) -> np.ndarray:
        """J·x for twists ``x`` at the table's reference points, (M, B, 6); returns (M, R)."""
        return _apply_blocks(
            self.bodies.astype(np.int64), np.ascontiguousarray(self.coeffs),
            np.ascontiguousarray(x, dtype=np.float64),
        )

    def select(self, rows: np.ndarray) -> JacobianBlocks:
        """The blocks of a subset of rows (indices into the rows)."""
        idx = np.asarray(rows, dtype=int)
        if idx.shape == (self.bodies.shape[0],) and np.array_equal(idx, np.arange(idx.size)):
            return self  # all rows, in order: no copy
        return JacobianBlocks(
            # np.take: C-contiguous (coeffs[:, idx] is not: the kernels would copy it)
            bodies=self.bodies[idx], coeffs=np.take(self.coeffs, idx, axis=1),
            n_bodies=self.n_bodies,
        )

    def sparse(self):
        """Block-diagonal scipy CSR matrix of all steps, shape (M R, M 6 B).

        Every row has 12 stored entries (its two sides; a ground side is stored as
        explicit zeros on the other side's columns).
        """
        import scipy.sparse as sp

        m, nr = self.coeffs.shape[:2]
        ncol = 6 * self.n_bodies
        b = self.bodies.copy()
        b[:, 0] = np.where(b[:, 0] < 0, b[:, 1], b[:, 0])
        b[:, 1] = np.where(b[:, 1] < 0, b[:, 0], b[:, 1])
        local = (6 * b[:, :, None] + np.arange(6)).reshape(nr, 12)  # (R, 12)
        cols = (np.arange(m)[:, None, None] * ncol + local[None]).reshape(-1)
        data = self.coeffs.reshape(-1)
        indptr = np.arange(0, 12 * m * nr + 1, 12)
        return sp.csr_matrix((data, cols, indptr), shape=(m * nr, m * ncol))


def row_blocks(table: RowTable, positions: Any, rotations: Any, *,
               once: bool = False) -> JacobianBlocks:
    """The rows on the twists at the table's reference points, along a motion.

    Parameters
    ----------
    table : RowTable
        The rows (:func:`row_table`).
    positions : array-like, shape (M, B, 3)
        Reference points of the B moving bodies (centres of mass or node 1, as the
        table's ``reference``) [m].
    rotations : array-like, shape (M, B, 3, 3)
        Body rotations since the assembled configuration.
    once : bool, default False
        A single evaluation in this process (a model's rows at assembly): computed by the
        interpreter where numba has not started and the rows are few
        (:func:`workbench.jit.one_off`), the same values without numba's start-up. Not for
        repeated calls (a solver's user function).

    Returns
    -------
    JacobianBlocks
        ``J(q) · x`` with ``x = [ω_b, v_b]`` per body.

    Raises
    ------
    MechanismError
        Arrays of the wrong shapes; a rolling disc lying flat on its plane at a step
        (module docstring, Rolling contact).
    """
    pos, rot = _state(table, positions, rotations)
    _refuse_flat_discs(table, rot)
    kernel = one_off(_blocks_kernel, len(table.rows) * pos.shape[0]) if once else _blocks_kernel
    coeffs = kernel(*table.kernel_args(), pos, rot)
    return JacobianBlocks(bodies=table.bodies, coeffs=coeffs, n_bodies=table.n_bodies)


def row_bias(
    table: RowTable, positions: Any, rotations: Any, omega: Any, velocity: Any
) -> np.ndarray:
    """The bias ``γ = J̇(q, x) · x`` of every row at every step.

    Along a motion ``d/dt (J x) = J ẋ + γ``: on the joint's own motion ``J x = 0`` and the
    accelerations ``ẋ = [α, a_X]`` solve ``J ẋ = rhs − γ`` (``rhs = q̈`` for a drive row).

    Parameters
    ----------
    table : RowTable
        The rows.
    positions : array-like, shape (M, B, 3)
        Reference points [m].
    rotations : array-like, shape (M, B, 3, 3)
        Rotations since assembly.
    omega : array-like, shape (M, B, 3)
        Angular velocities [rad/s].
    velocity : array-like, shape (M, B, 3)
        Velocities of the reference points [m/s].

    Returns
    -------
    ndarray, shape (M, R)
        γ [m/s² for translation and helix rows, rad/s² for rotation rows].

    Raises
    ------
    MechanismError
        Arrays of the wrong shapes; a rolling disc lying flat on its plane at a step
        (module docstring, Rolling contact).
    """
    pos, rot = _state(table, positions, rotations)
    w = np.ascontiguousarray(omega, dtype=np.float64)
    v = np.ascontiguousarray(velocity, dtype=np.float64)
    if w.shape != pos.shape or v.shape != pos.shape:
        raise MechanismError(
            f"omega, velocity: expected shape {pos.shape}, got {w.shape} and {v.shape}")
    _refuse_flat_discs(table, rot)
    return _bias_kernel(*table.kernel_args(), pos, rot, w, v)


def row_residuals(table: RowTable, positions: Any, rotations: Any) -> np.ndarray:
    """The position functions ``g`` of the rows (module docstring) at every step.

    Locked rows vanish on the joint's motion; a free rotation row (a drive) gives the
    joint's turn and a free translation row its slide, both relative to assembly. Turns
    are unwrapped along the steps (as numpy's ``unwrap``), so give steps in time order.

    Parameters
    ----------
    table : RowTable
        The rows.
    positions : array-like, shape (M, B, 3)
        Reference points [m].
    rotations : array-like, shape (M, B, 3, 3)
        Rotations since assembly.

    Returns
    -------
    ndarray, shape (M, R)
        Lengths [m] for translation and helix rows; the sine-like products of unit vectors
        of locked rotations (≈ the misalignment angle [rad]); turns [rad].

    Raises
    ------
    MechanismError
        Arrays of the wrong shapes; a rolling disc lying flat on its plane at a step
        (module docstring, Rolling contact).
    """
    pos, rot = _state(table, positions, rotations)
    _refuse_flat_discs(table, rot)
    return _residual_kernel(*table.kernel_args(), pos, rot)


def jacobian_blocks(
    mechanism: Mechanism, positions: Any, rotations: Any,
    rows: list[ConstraintRow] | None = None, *, once: bool = False,
) -> JacobianBlocks:
    """The rows (default :func:`constraint_rows`) on ``twist_com`` along a motion.

    ``row_blocks(row_table(mechanism, rows), positions, rotations, once=once)`` with the
    centres of mass as ``positions``; see :func:`row_blocks`.
    """
    return row_blocks(row_table(mechanism, rows), positions, rotations, once=once)
