"""Acceleration-level constraints: the nodal method differentiated once more.

Every joint row of the joint table is a velocity constraint ``J(q) · x = 0`` on the body
twists ``x``; along a motion it holds at every instant, so its time derivative does too:

    J(q) · ẋ = −J̇(q, x) · x =: −γ(q, x)

(the paper's ``C · u = 0`` differentiated: ``C · ü = −Ċ · u̇``). ``ẋ = [α, a]`` per body is
the angular acceleration and the acceleration of the body's reference point (the centre
of mass for ``twist_com``, node 1 for ``twist_node1``). :func:`constraint_bias` evaluates
``γ`` in closed form, row by row, for the rows of :mod:`workbench.kinematics.constraints`
and :mod:`workbench.motion.twist_constraints` (the same rows, label by label):

* translation ``e · V`` (``V = v_c + ω_c × r_c − v_p − ω_p × r_p``, the relative velocity
  at the joint point, ``e`` fixed in the parent, the arms ``r`` fixed in their bodies):
  ``γ = (ω_p × e) · V + e · (ω_c × (ω_c × r_c) − ω_p × (ω_p × r_p))``;
* helix ``e · V − p e · Ω`` (``Ω = ω_c − ω_p``): ``γ = (ω_p × e) · (V − p Ω) + e · (…)``
  with the same centripetal terms;
* rotation ``e · Ω``: ``γ = (ω_p × e) · Ω``;
* universal ``rz`` with ``e = w/|w|``, ``w = x_p × y_c``: ``γ = ė · Ω``,
  ``ė = (ẇ − e (e · ẇ))/|w|``, ``ẇ = (ω_p × x_p) × y_c + x_p × (ω_c × y_c)``.

A driven input adds its driven component as a row with the right-hand side ``q̈`` (the
input acceleration). :func:`configuration_accelerations` solves them at one configuration
of the kinematic analysis (:class:`~workbench.kinematics.KinematicAnalysis`) for a given
input rate and input acceleration; a recorded motion solves them at every stored state
with the applied forces (:mod:`workbench.motion.second_order`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from workbench.errors import MechanismError
from workbench.kinematics.constraints import joint_geometry
from workbench.model import GROUND, HELIX, Mechanism
from workbench.model.joints import frame_column

if TYPE_CHECKING:  # pragma: no cover
    from workbench.kinematics.analysis import KinematicAnalysis

__all__ = [
    "TRANSLATION",
    "ROTATION",
    "HELICAL",
    "UNIVERSAL",
    "RowTable",
    "row_table",
    "rows_along",
    "constraint_bias",
    "constraint_bias_along",
    "row_matrix",
    "ConfigurationAccelerations",
    "configuration_accelerations",
]

#: Row kinds of :class:`RowTable` (how the row's direction moves, which terms γ has).
TRANSLATION, ROTATION, HELICAL, UNIVERSAL = 0, 1, 2, 3


@dataclass(frozen=True)
class RowTable:
    """Per-row constants of joint rows, for :func:`rows_along` and :func:`constraint_bias`.

    Attributes
    ----------
    bodies : ndarray of int, shape (R, 2)
        (child, parent) body index of each row; −1 for the ground.
    kind : ndarray of int, shape (R,)
        :data:`TRANSLATION`, :data:`ROTATION`, :data:`HELICAL` or :data:`UNIVERSAL`.
    pitch : ndarray, shape (R,)
        Helical pitch per radian (0 for other rows) [m/rad].
    column : ndarray of int, shape (R,)
        Column of the joint frame along which the row acts.
    frames : ndarray, shape (R, 3, 3)
        The row's joint frame at assembly (``Joint.frame``).
    arms0 : ndarray, shape (R, 2, 3)
        Joint point minus each side's centre of mass at assembly (0 for the ground) [m].
    """

    bodies: np.ndarray
    kind: np.ndarray
    pitch: np.ndarray
    column: np.ndarray
    frames: np.ndarray
    arms0: np.ndarray


def row_table(mechanism: Mechanism, rows: Any) -> RowTable:
    """Per-row constants of ``rows`` (objects with ``.joint`` and ``.component``).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    rows : sequence of ConstraintRow-like, shape (R,)
        Joint name and joint-table component (0–6) of each row, e.g.
        :func:`workbench.motion.twist_constraints.constraint_rows`.

    Returns
    -------
    RowTable
        The constants.
    """
    nr = len(rows)
    bodies = np.full((nr, 2), -1, dtype=np.int64)
    kind = np.zeros(nr, dtype=np.int64)
    pitch = np.zeros(nr)
    column = np.zeros(nr, dtype=np.int64)
    frames = np.zeros((nr, 3, 3))
    arms0 = np.zeros((nr, 2, 3))
    for i, row in enumerate(rows):
        joint = mechanism.joint(row.joint)
        comp = int(row.component)
        column[i] = frame_column(comp)
        frames[i] = joint.frame
        if comp == HELIX:
            kind[i], pitch[i] = HELICAL, joint.pitch
        elif comp < 3:
            kind[i] = TRANSLATION
        elif joint.kind == "universal" and comp == 5:
            kind[i] = UNIVERSAL
        else:
            kind[i] = ROTATION
        for side, name in enumerate((joint.child, joint.parent)):
            if name != GROUND:
                b = mechanism.body_index(name)
                bodies[i, side] = b
                arms0[i, side] = (np.asarray(joint.point, dtype=float)
                                  - mechanism.bodies[b].center_of_mass)
    return RowTable(bodies, kind, pitch, column, frames, arms0)


def rows_along(
    table: RowTable, rotations: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Row geometry along a motion: directions, universal cross vectors and arms.

    The joint frame moves with the parent (its rotation relative to assembly), the arms
    with their own bodies, as in :func:`workbench.motion.twist_constraints.jacobian_blocks`.

    Parameters
    ----------
    table : RowTable
        Per-row constants.
    rotations : ndarray, shape (M, B, 3, 3)
        Body rotations relative to the assembled configuration.

    Returns
    -------
    e : ndarray, shape (M, R, 3)
        Row direction (universal ``rz``: ``normalize(x_p × y_c)``).
    x_parent : ndarray, shape (M, R, 3)
        ``R_p x`` (the frame's x column carried by the parent).
    y_child : ndarray, shape (M, R, 3)
        ``R_c y`` (the frame's y column carried by the child).
    arms : ndarray, shape (M, R, 2, 3)
        Joint point minus the centre of mass, per side (child, parent), carried by it [m].
    """
    m, nb = rotations.shape[:2]
    rot = np.concatenate([rotations, np.broadcast_to(np.eye(3), (m, 1, 3, 3))], axis=1)
    child = np.where(table.bodies[:, 0] >= 0, table.bodies[:, 0], nb)
    parent = np.where(table.bodies[:, 1] >= 0, table.bodies[:, 1], nb)
    rp, rc = rot[:, parent], rot[:, child]  # (M, R, 3, 3)
    col = table.frames[np.arange(len(child)), :, table.column]  # (R, 3)
    e = np.einsum("mrij,rj->mri", rp, col)
    xp = np.einsum("mrij,rj->mri", rp, table.frames[:, :, 0])
    yc = np.einsum("mrij,rj->mri", rc, table.frames[:, :, 1])
    uni = table.kind == UNIVERSAL
    if uni.any():
        cross = np.cross(xp[:, uni], yc[:, uni])
        e[:, uni] = cross / np.linalg.norm(cross, axis=-1, keepdims=True)
    arms = np.stack([np.einsum("mrij,rj->mri", rc, table.arms0[:, 0]),
                     np.einsum("mrij,rj->mri", rp, table.arms0[:, 1])], axis=2)
    return e, xp, yc, arms


@numba.njit(cache=True, nogil=True, inline="always")
def _cross(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0  # pragma: no cover


@numba.njit(cache=True, nogil=True, inline="always")
def _load_side(w: np.ndarray, v: np.ndarray, k: int, b: int, a0: float, a1: float,
               a2: float, s: int, ws: np.ndarray, vel: np.ndarray,
               cen: np.ndarray) -> None:  # pragma: no cover - compiled
    """Side s of a row at step k: ω, ``v + ω × r`` and ``ω × (ω × r)`` (b < 0: ground)."""
    w0 = w[k, b, 0] if b >= 0 else 0.0
    w1 = w[k, b, 1] if b >= 0 else 0.0
    w2 = w[k, b, 2] if b >= 0 else 0.0
    ws[s, 0], ws[s, 1], ws[s, 2] = w0, w1, w2
    c0, c1, c2 = _cross(w0, w1, w2, a0, a1, a2)
    vel[s, 0] = (v[k, b, 0] if b >= 0 else 0.0) + c0
    vel[s, 1] = (v[k, b, 1] if b >= 0 else 0.0) + c1
    vel[s, 2] = (v[k, b, 2] if b >= 0 else 0.0) + c2
    d0, d1, d2 = _cross(w0, w1, w2, c0, c1, c2)
    cen[s, 0], cen[s, 1], cen[s, 2] = d0, d1, d2


@numba.njit(cache=True, nogil=True, inline="always")
def _row_bias(kd: int, pitch: float, e0: float, e1: float, e2: float, x0: float, x1: float,
              x2: float, y0: float, y1: float, y2: float, ws: np.ndarray, vel: np.ndarray,
              cen: np.ndarray) -> float:  # pragma: no cover - compiled
    """γ of one row from its direction e (universal: the cross vectors x_p, y_c) and the
    sides' kinematics (:func:`_load_side`), by the module docstring's formulas."""
    om0, om1, om2 = ws[0, 0] - ws[1, 0], ws[0, 1] - ws[1, 1], ws[0, 2] - ws[1, 2]
    if kd == 3:  # universal rz: e = n / |n|, n = x_p × y_c
        n0, n1, n2 = _cross(x0, x1, x2, y0, y1, y2)
        nw = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        px0, px1, px2 = _cross(ws[1, 0], ws[1, 1], ws[1, 2], x0, x1, x2)
        t0, t1, t2 = _cross(px0, px1, px2, y0, y1, y2)
        py0, py1, py2 = _cross(ws[0, 0], ws[0, 1], ws[0, 2], y0, y1, y2)
        u0, u1, u2 = _cross(x0, x1, x2, py0, py1, py2)
        wd0, wd1, wd2 = t0 + u0, t1 + u1, t2 + u2
        ew = e0 * wd0 + e1 * wd1 + e2 * wd2
        return ((wd0 - e0 * ew) * om0 + (wd1 - e1 * ew) * om1 + (wd2 - e2 * ew) * om2) / nw
    f0, f1, f2 = _cross(ws[1, 0], ws[1, 1], ws[1, 2], e0, e1, e2)  # ė = ω_p × e
    if kd == 1:
        return f0 * om0 + f1 * om1 + f2 * om2
    vr0 = vel[0, 0] - vel[1, 0]
    vr1 = vel[0, 1] - vel[1, 1]
    vr2 = vel[0, 2] - vel[1, 2]
    if kd == 2:
        vr0 -= pitch * om0
        vr1 -= pitch * om1
        vr2 -= pitch * om2
    acc = f0 * vr0 + f1 * vr1 + f2 * vr2
    return acc + (e0 * (cen[0, 0] - cen[1, 0]) + e1 * (cen[0, 1] - cen[1, 1])
                  + e2 * (cen[0, 2] - cen[1, 2]))


@numba.njit(cache=True, nogil=True)
def _bias_kernel(
    bodies: np.ndarray, kind: np.ndarray, pitch: np.ndarray, e: np.ndarray, xp: np.ndarray,
    yc: np.ndarray, arms: np.ndarray, w: np.ndarray, v: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """γ = J̇ x per step and row (module docstring); (M, R)."""
    m, nr = e.shape[0], e.shape[1]
    out = np.zeros((m, nr))
    ws = np.zeros((2, 3))
    cen = np.zeros((2, 3))  # ω × (ω × r) per side
    vel = np.zeros((2, 3))  # v + ω × r per side
    for k in range(m):
        for r in range(nr):
            for s in range(2):
                _load_side(w, v, k, bodies[r, s], arms[k, r, s, 0], arms[k, r, s, 1],
                           arms[k, r, s, 2], s, ws, vel, cen)
            out[k, r] = _row_bias(kind[r], pitch[r], e[k, r, 0], e[k, r, 1], e[k, r, 2],
                                  xp[k, r, 0], xp[k, r, 1], xp[k, r, 2], yc[k, r, 0],
                                  yc[k, r, 1], yc[k, r, 2], ws, vel, cen)
    return out


def constraint_bias(
    table: RowTable, e: np.ndarray, x_parent: np.ndarray, y_child: np.ndarray,
    arms: np.ndarray, omega: np.ndarray, velocity: np.ndarray,
) -> np.ndarray:
    """``γ = J̇(q, x) · x`` of every row at every step (module docstring).

    Parameters
    ----------
    table : RowTable
        Per-row constants (bodies, kinds, pitches).
    e : ndarray, shape (M, R, 3)
        Row directions (:func:`rows_along`).
    x_parent, y_child : ndarray, shape (M, R, 3)
        The universal joints' cross vectors (used by :data:`UNIVERSAL` rows only).
    arms : ndarray, shape (M, R, 2, 3)
        Joint point minus each side's reference point (child, parent) [m].
    omega : ndarray, shape (M, B, 3)
        Angular velocities [rad/s].
    velocity : ndarray, shape (M, B, 3)
        Velocities of the reference points the arms start from [m/s].

    Returns
    -------
    ndarray, shape (M, R)
        γ, so that ``J · [α, a] = rhs − γ`` [m/s² for translation rows, rad/s² for
        rotation rows].
    """
    return _bias_kernel(
        table.bodies, table.kind, table.pitch, np.ascontiguousarray(e, dtype=float),
        np.ascontiguousarray(x_parent, dtype=float), np.ascontiguousarray(y_child, dtype=float),
        np.ascontiguousarray(arms, dtype=float), np.ascontiguousarray(omega, dtype=float),
        np.ascontiguousarray(velocity, dtype=float),
    )


@numba.njit(cache=True, nogil=True)
def _bias_along_kernel(
    bodies: np.ndarray, kind: np.ndarray, pitch: np.ndarray, column: np.ndarray,
    frames: np.ndarray, arms0: np.ndarray, same: np.ndarray, rotations: np.ndarray,
    w: np.ndarray, v: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """:func:`rows_along` and :func:`_bias_kernel` fused, step by step; (M, R).

    The same arithmetic as the two, row by row; a row with ``same[r]`` (the bodies, lever
    arms and frame of row r − 1: another component of the same joint) reuses that row's
    rotated frame, arms and side kinematics instead of recomputing them.
    """
    m, nr = rotations.shape[0], bodies.shape[0]
    out = np.zeros((m, nr))
    rot = np.zeros((2, 3, 3))
    xp = np.zeros(3)
    yc = np.zeros(3)
    arm = np.zeros((2, 3))
    ws = np.zeros((2, 3))
    vel = np.zeros((2, 3))  # v + ω × r per side
    cen = np.zeros((2, 3))  # ω × (ω × r) per side
    for k in range(m):
        for r in range(nr):
            if not (r > 0 and same[r]):
                for side in range(2):
                    b = bodies[r, side]
                    for i in range(3):
                        for j in range(3):
                            rot[side, i, j] = rotations[k, b, i, j] if b >= 0 else (
                                1.0 if i == j else 0.0)
                for i in range(3):
                    cx = 0.0
                    cy = 0.0
                    a_c = 0.0
                    a_p = 0.0
                    for j in range(3):
                        cx += rot[1, i, j] * frames[r, j, 0]
                        cy += rot[0, i, j] * frames[r, j, 1]
                        a_c += rot[0, i, j] * arms0[r, 0, j]
                        a_p += rot[1, i, j] * arms0[r, 1, j]
                    xp[i] = cx
                    yc[i] = cy
                    arm[0, i] = a_c
                    arm[1, i] = a_p
                for side in range(2):
                    _load_side(w, v, k, bodies[r, side], arm[side, 0], arm[side, 1],
                               arm[side, 2], side, ws, vel, cen)
            if kind[r] == 3:
                n0, n1, n2 = _cross(xp[0], xp[1], xp[2], yc[0], yc[1], yc[2])
                nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                e0, e1, e2 = n0 / nn, n1 / nn, n2 / nn
            else:
                col = column[r]
                e0 = rot[1, 0, 0] * frames[r, 0, col]
                e1 = rot[1, 1, 0] * frames[r, 0, col]
                e2 = rot[1, 2, 0] * frames[r, 0, col]
                for j in range(1, 3):
                    e0 += rot[1, 0, j] * frames[r, j, col]
                    e1 += rot[1, 1, j] * frames[r, j, col]
                    e2 += rot[1, 2, j] * frames[r, j, col]
            out[k, r] = _row_bias(kind[r], pitch[r], e0, e1, e2, xp[0], xp[1], xp[2], yc[0],
                                  yc[1], yc[2], ws, vel, cen)
    return out


def _same_as_previous(table: RowTable) -> np.ndarray:
    """(R,) bool: row r has the bodies, lever arms and frame of row r − 1."""
    same = np.zeros(len(table.kind), dtype=np.bool_)
    if same.size > 1:
        same[1:] = (np.all(table.bodies[1:] == table.bodies[:-1], axis=1)
                    & np.all(table.arms0[1:] == table.arms0[:-1], axis=(1, 2))
                    & np.all(table.frames[1:] == table.frames[:-1], axis=(1, 2)))
    return same


def constraint_bias_along(
    table: RowTable, rotations: np.ndarray, omega: np.ndarray, velocity: np.ndarray,
) -> np.ndarray:
    """:func:`constraint_bias` of the rows along a motion (:func:`rows_along` fused in).

    Parameters
    ----------
    table : RowTable
        Per-row constants.
    rotations : ndarray, shape (M, B, 3, 3)
        Body rotations relative to the assembled configuration.
    omega : ndarray, shape (M, B, 3)
        Angular velocities [rad/s].
    velocity : ndarray, shape (M, B, 3)
        Velocities of the centres of mass [m/s].

    Returns
    -------
    ndarray, shape (M, R)
        γ per step and row.
    """
    return _bias_along_kernel(
        table.bodies, table.kind, table.pitch, table.column, table.frames, table.arms0,
        _same_as_previous(table), np.ascontiguousarray(rotations, dtype=float),
        np.ascontiguousarray(omega, dtype=float),
        np.ascontiguousarray(velocity, dtype=float),
    )


def row_matrix(table: RowTable, e: np.ndarray, arms: np.ndarray, n_bodies: int) -> np.ndarray:
    """The rows on ``[ω, v]`` per body at one configuration, dense, shape (R, 6 B).

    A translation row puts ``±[r × e, e]`` on the child (+) and parent (−) columns, a
    helix ``±[r × e − p e, e]``, a rotation row ``±[e, 0]`` (the joint table's rule).

    Parameters
    ----------
    table : RowTable
        Per-row constants.
    e : ndarray, shape (R, 3)
        Row directions.
    arms : ndarray, shape (R, 2, 3)
        Joint point minus each side's reference point [m].
    n_bodies : int
        B.

    Returns
    -------
    ndarray, shape (R, 6 B)
        J.
    """
    nr = len(table.kind)
    out = np.zeros((nr, 6 * n_bodies))
    for r in range(nr):
        for side, sign in ((0, 1.0), (1, -1.0)):
            b = int(table.bodies[r, side])
            if b < 0:
                continue
            if table.kind[r] in (TRANSLATION, HELICAL):
                rot = np.cross(arms[r, side], e[r])
                if table.kind[r] == HELICAL:
                    rot = rot - table.pitch[r] * e[r]
                out[r, 6 * b:6 * b + 3] += sign * rot
                out[r, 6 * b + 3:6 * b + 6] += sign * e[r]
            else:
                out[r, 6 * b:6 * b + 3] += sign * e[r]
    return out


@dataclass(frozen=True)
class ConfigurationAccelerations:
    """Velocities and accelerations of a configuration for a given input rate and acceleration.

    Attributes
    ----------
    twists_com : ndarray, shape (B, 6)
        ``[ω, v_com]`` per body: the modes' least-norm combination with the input rate.
    accelerations_com : ndarray, shape (B, 6)
        ``[α, a_com]`` per body: the least-norm solution (rotations weighted by the body
        size) of the acceleration constraints with the input acceleration; unique when the
        input drives every freedom (mobility 1).
    residual : float
        ``max |J ẋ + γ − rhs|`` over all rows (redundant ones included), the rounding of
        the solve [rad/s², m/s²].
    """

    twists_com: np.ndarray
    accelerations_com: np.ndarray
    residual: float


def configuration_accelerations(
    analysis: KinematicAnalysis, input_rate: float = 1.0, input_acceleration: float = 0.0,
) -> ConfigurationAccelerations:
    """Accelerations at the analysed configuration for an input rate and input acceleration.

    Solves ``J ẋ = −γ`` with the input's driven component as an extra row
    ``J_d ẋ = q̈ − γ_d`` (module docstring), at the configuration of ``analysis``, from the
    velocity with input rate ``q̇`` (least-norm combination of its modes).

    Parameters
    ----------
    analysis : KinematicAnalysis
        The configuration and its modes; its mechanism needs a drivable input joint.
    input_rate : float, default 1
        ``q̇`` of the input joint's driven component [rad/s or m/s].
    input_acceleration : float, default 0
        ``q̈`` [rad/s² or m/s²].

    Returns
    -------
    ConfigurationAccelerations
        Twists and accelerations at the centres of mass.

    Raises
    ------
    MechanismError
        No input joint, an input without a single driven coordinate, mobility 0, or an
        input-singular configuration (the input has zero rate in every mode).
    """
    mech = analysis.mechanism
    if mech.input is None:
        raise MechanismError("accelerations: the mechanism has no designated input joint")
    joint = mech.joint(mech.input)
    comp = joint.driven_component
    if comp is None:
        raise MechanismError(
            f"accelerations: input joint {joint.name!r} ({joint.kind}) has no single driven "
            "coordinate")
    for name, value in (("input_rate", input_rate), ("input_acceleration", input_acceleration)):
        if not np.isfinite(float(value)):
            raise MechanismError(f"accelerations: {name} must be finite, got {value!r}")

    class _Row:  # the drive row first, then every locked component
        def __init__(self, joint: str, component: int) -> None:
            self.joint, self.component = joint, component

    rows = [_Row(joint.name, comp)] + [
        _Row(j.name, c) for j in mech.joints for c in j.locked_components]
    table = row_table(mech, rows)
    nb = len(mech.bodies)
    nodes = None if analysis._reference else analysis.node_positions
    geo = joint_geometry(mech, nodes)
    com = analysis.center_of_mass_positions
    j_of = [mech.joint_index(r.joint) for r in rows]
    point = geo.point[j_of]  # joint points, moved with the parent (as the nodal rows)
    frame = geo.frame[j_of]
    e = frame[np.arange(len(rows)), :, table.column]
    xp = frame[:, :, 0]
    yc = geo.child_frame[j_of][:, :, 1]
    uni = table.kind == UNIVERSAL
    if uni.any():
        cross = np.cross(xp[uni], yc[uni])
        e[uni] = cross / np.linalg.norm(cross, axis=-1, keepdims=True)
    arms = np.zeros((len(rows), 2, 3))
    for side in range(2):
        b = table.bodies[:, side]
        arms[b >= 0, side] = point[b >= 0] - com[b[b >= 0]]
    jac = row_matrix(table, e, arms, nb)
    if analysis.mobility == 0:
        raise MechanismError(f"accelerations: {mech.name!r} has mobility 0: nothing moves")
    modes = analysis.twists_com().reshape(analysis.mobility, 6 * nb).T  # (6B, k)
    q, _ = np.linalg.qr(modes)
    rates = jac[0] @ q
    norm2 = float(rates @ rates)
    if norm2 <= 1e-18 * max(1.0, float(np.abs(jac[0]).max()) ** 2):
        raise MechanismError(
            f"accelerations: input joint {joint.name!r} has zero rate in every mode "
            "(input-singular configuration)")
    x = (q @ (rates * (float(input_rate) / norm2))).reshape(nb, 6)
    gamma = constraint_bias(table, e[None], xp[None], yc[None], arms[None], x[None, :, :3],
                            x[None, :, 3:])[0]
    rhs = -gamma
    rhs[0] += float(input_acceleration)
    # least norm with rotations weighted by the body size (|L α|² + |a|²)
    scale = np.ones((nb, 6))
    scale[:, :3] = 1.0 / np.maximum(analysis.body_scale, 1e-300)[:, None]
    d = scale.ravel()
    sol, *_ = np.linalg.lstsq(jac * d[None, :], rhs, rcond=1e-12)
    acc = sol * d
    residual = float(np.abs(jac @ acc - rhs).max(initial=0.0))
    return ConfigurationAccelerations(x, acc.reshape(nb, 6), residual)
