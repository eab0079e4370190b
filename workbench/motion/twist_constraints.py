"""Joint constraints on the body twists at the centre of mass, along a motion (no Exudyn).

The kinematic method (:mod:`workbench.kinematics`) writes the constraints on nodal
displacements of one configuration. Along a recorded motion it is cheaper and just as exact
to write the same rows on the **body twists at the centre of mass**, ``twist_com``: for each
moving body b the six coordinates ``[omega_b, v_b]`` (angular velocity, velocity of its
centre of mass; global frame), body by body.

The rows are those of the joint table (:mod:`workbench.model.joints`): each joint's locked
components, in index order, along its joint frame moved with the parent (a universal
joint's ``rz`` about the normal of its cross), with the helical coupling as a row of its
own. At a configuration they equal the nodal assembler's joint rows
(:func:`workbench.kinematics.joint_matrix`) after the change of reference point from node 1
to the centre of mass, row by row with the same labels; they are also the components handed
to Exudyn's generic joints (:mod:`workbench.simulate.model`), so the rows chosen here as
independent are exactly the constraints Exudyn gets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from workbench.errors import MechanismError
from workbench.kinematics import independent_rows
from workbench.model import GROUND, HELIX, Mechanism
from workbench.model.joints import component_label
from workbench.motion._kernels import GENERIC as GENERIC_JOINT
from workbench.motion._kernels import HELICAL as HELICAL_JOINT
from workbench.motion._kernels import UNIVERSAL as UNIVERSAL_JOINT
from workbench.motion._kernels import joint_residuals_kernel, load_side

__all__ = [
    "ConstraintRow",
    "constraint_rows",
    "twist_jacobian",
    "JacobianBlocks",
    "jacobian_blocks",
    "assembled_jacobian",
    "mode_row_indices",
    "position_residual_parts",
]


@dataclass(frozen=True)
class ConstraintRow:
    """One scalar constraint: a joint and a component of the joint table (0–6)."""

    joint: str
    component: int

    @property
    def label(self) -> str:
        """E.g. ``"J1.tx"``."""
        return f"{self.joint}.{component_label(self.component)}"


def constraint_rows(
    mechanism: Mechanism, *, drive_input: bool = False
) -> list[ConstraintRow]:
    """All locked components of all joints, in joint order (the drive row first if asked).

    Parameters
    ----------
    mechanism : Mechanism
    drive_input : bool, default False
        Prepend the input joint's driven component (its free coordinate).

    Returns
    -------
    rows : list of ConstraintRow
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
    for joint in mechanism.joints:
        rows.extend(ConstraintRow(joint.name, comp) for comp in joint.locked_components)
    return rows


@dataclass(frozen=True)
class JacobianBlocks:
    """Sparse constraint Jacobian on body twists along a motion.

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
        """The Jacobian as a dense array, shape (M, R, 6 B)."""
        m, nr = self.coeffs.shape[:2]
        jac = np.zeros((m, nr, 6 * self.n_bodies))
        for side in range(2):
            for r in range(nr):
                b = self.bodies[r, side]
                if b >= 0:
                    jac[:, r, 6 * b : 6 * b + 6] += self.coeffs[:, r, side]
        return jac

    def apply(self, x: np.ndarray) -> np.ndarray:
        """J·x for twists at the centre of mass ``x`` (``twist_com``), (M, B, 6); returns (M, R)."""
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

        Built directly in CSR form: every row has 12 stored entries (its two sides; a
        ground side is stored as explicit zeros on the other side's columns).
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


def jacobian_blocks(
    mechanism: Mechanism,
    positions: np.ndarray,
    rotations: np.ndarray,
    rows: list[ConstraintRow] | None = None,
) -> JacobianBlocks:
    """Constraint Jacobian on body twists along a motion, in sparse blocks.

    Parameters
    ----------
    mechanism : Mechanism
    positions : ndarray, shape (M, B, 3)
        Centre-of-mass positions of the B moving bodies [m].
    rotations : ndarray, shape (M, B, 3, 3)
        Rotations of the bodies relative to the assembled configuration.
    rows : list of ConstraintRow, optional
        Which constraints (default: :func:`constraint_rows`).

    Returns
    -------
    blocks : JacobianBlocks
        ``J(q)·[ω_b, v_b]_b = 0`` with twist coordinates ordered (ω, v) per body.
    """
    rows = constraint_rows(mechanism) if rows is None else rows
    m, nb = positions.shape[:2]
    nr = len(rows)
    # per-row constants for the compiled kernel
    bodies = np.full((nr, 2), -1, dtype=np.int64)  # (child, parent); -1 = ground
    comp = np.zeros(nr, dtype=np.int64)
    pitch = np.zeros(nr)
    universal = np.zeros(nr, dtype=np.bool_)
    frames = np.zeros((nr, 3, 3))
    arms0 = np.zeros((nr, 2, 3))  # joint point minus each side's centre of mass, assembled
    frame_of: dict[str, np.ndarray] = {}
    joint_of = np.full(nr, -1, dtype=np.int64)  # rows of one joint in a run share its frame
    number: dict[str, int] = {}
    for i, row in enumerate(rows):
        joint = mechanism.joint(row.joint)
        joint_of[i] = number.setdefault(row.joint, len(number))
        comp[i] = row.component
        pitch[i] = joint.pitch
        universal[i] = joint.kind == "universal"
        if joint.name not in frame_of:
            frame_of[joint.name] = joint.frame
        frames[i] = frame_of[joint.name]
        for side, name in enumerate((joint.child, joint.parent)):
            if name != GROUND:
                b = mechanism.body_index(name)
                bodies[i, side] = b
                arms0[i, side] = np.asarray(joint.point) - mechanism.bodies[b].center_of_mass
    coeffs = _blocks_kernel(
        bodies, comp, pitch, universal, frames, arms0,
        np.ascontiguousarray(rotations, dtype=np.float64), HELIX, joint_of,
    )
    return JacobianBlocks(bodies=bodies, coeffs=coeffs, n_bodies=nb)


@numba.njit(cache=True, nogil=True)
def _blocks_kernel(
    bodies: np.ndarray, comp: np.ndarray, pitch: np.ndarray, universal: np.ndarray,
    frames: np.ndarray, arms0: np.ndarray, rotations: np.ndarray, helix: int,
    joint_of: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """Coefficients (M, R, 2, 6) of the twist Jacobian rows (see :func:`jacobian_blocks`).

    The rotated joint frame and arms are computed once per joint and step (``joint_of``:
    consecutive rows of one joint share them).
    """
    m = rotations.shape[0]
    nr = bodies.shape[0]
    out = np.empty((m, nr, 2, 6))
    rot = np.empty((2, 3, 3))
    arm = np.empty((2, 3))
    fr = np.empty((3, 3))  # the joint frame moved with the parent: columns x, y, z
    e = np.empty(3)
    for k in range(m):
        last = -1
        for i in range(nr):
            if joint_of[i] != last or joint_of[i] < 0:
                last = joint_of[i]
                for side in range(2):
                    load_side(rotations, k, bodies[i, side], arms0[i, side], rot[side],
                              arm[side])
                for r in range(3):
                    for col in range(3):
                        fr[r, col] = (rot[1, r, 0] * frames[i, 0, col]
                                      + rot[1, r, 1] * frames[i, 1, col]
                                      + rot[1, r, 2] * frames[i, 2, col])
            c_ = comp[i]
            if universal[i] and c_ == 5:
                # x on the parent, y on the child: e = (R_p x) × (R_c y), normalised
                xp = np.empty(3)
                yc = np.empty(3)
                for r in range(3):
                    xp[r] = (rot[1, r, 0] * frames[i, 0, 0] + rot[1, r, 1] * frames[i, 1, 0]
                             + rot[1, r, 2] * frames[i, 2, 0])
                    yc[r] = (rot[0, r, 0] * frames[i, 0, 1] + rot[0, r, 1] * frames[i, 1, 1]
                             + rot[0, r, 2] * frames[i, 2, 1])
                e[0] = xp[1] * yc[2] - xp[2] * yc[1]
                e[1] = xp[2] * yc[0] - xp[0] * yc[2]
                e[2] = xp[0] * yc[1] - xp[1] * yc[0]
                n = np.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)
                for r in range(3):
                    e[r] /= n
            else:
                col = 2 if c_ == helix else c_ % 3
                for r in range(3):
                    e[r] = fr[r, col]
            for side in range(2):
                if bodies[i, side] < 0:
                    for c in range(6):
                        out[k, i, side, c] = 0.0
                    continue
                sgn = 1.0 if side == 0 else -1.0
                if c_ < 3 or c_ == helix:
                    # e · (v ± ω × arm): ω-coefficients arm × e, v-coefficients e
                    a0, a1, a2 = arm[side, 0], arm[side, 1], arm[side, 2]
                    w0 = a1 * e[2] - a2 * e[1]
                    w1 = a2 * e[0] - a0 * e[2]
                    w2 = a0 * e[1] - a1 * e[0]
                    if c_ == helix:
                        w0 -= pitch[i] * e[0]
                        w1 -= pitch[i] * e[1]
                        w2 -= pitch[i] * e[2]
                    out[k, i, side, 0] = sgn * w0
                    out[k, i, side, 1] = sgn * w1
                    out[k, i, side, 2] = sgn * w2
                    out[k, i, side, 3] = sgn * e[0]
                    out[k, i, side, 4] = sgn * e[1]
                    out[k, i, side, 5] = sgn * e[2]
                else:
                    out[k, i, side, 0] = sgn * e[0]
                    out[k, i, side, 1] = sgn * e[1]
                    out[k, i, side, 2] = sgn * e[2]
                    out[k, i, side, 3] = 0.0
                    out[k, i, side, 4] = 0.0
                    out[k, i, side, 5] = 0.0
    return out


def twist_jacobian(
    mechanism: Mechanism,
    positions: np.ndarray,
    rotations: np.ndarray,
    rows: list[ConstraintRow] | None = None,
) -> np.ndarray:
    """Dense constraint Jacobian on body twists, shape (M, len(rows), 6 B).

    See :func:`jacobian_blocks` (the same rows; columns ``6b:6b+3`` multiply ω_b and
    ``6b+3:6b+6`` multiply v_b).
    """
    return jacobian_blocks(mechanism, positions, rotations, rows).dense()


def assembled_jacobian(mechanism: Mechanism, rows: list[ConstraintRow] | None = None,
                       *, sparse: bool = False):
    """Twist Jacobian at the assembled configuration, shape (len(rows), 6 B).

    Dense by default; ``sparse=True``: a scipy CSR matrix (12 stored entries per row at
    most), what :func:`workbench.kinematics.independent_rows` takes at scale.
    """
    nb = len(mechanism.bodies)
    eye = np.broadcast_to(np.eye(3), (1, nb, 3, 3))
    com = np.array([b.center_of_mass for b in mechanism.bodies]).reshape(1, nb, 3)
    blocks = jacobian_blocks(mechanism, com, eye, rows)
    return blocks.sparse() if sparse else blocks.dense()[0]


def mode_row_indices(mechanism: Mechanism, *, drive_input: bool = False) -> np.ndarray:
    """Indices into :func:`constraint_rows` of the independent rows at assembly.

    Kept greedily in joint order (redundant ones out;
    :func:`workbench.kinematics.independent_rows`, on the sparse Jacobian), as
    :mod:`workbench.simulate` hands them to Exudyn; ``drive_input=True``: with the drive
    row first (``constraint_rows(mechanism, drive_input=True)``), the rows Exudyn gets in a
    driven run. Computed once per mechanism (read-only array).
    """
    key = ("mode_row_indices", bool(drive_input))
    derived = mechanism._derived
    if key not in derived:  # the mechanism is immutable: once per mechanism
        rows = constraint_rows(mechanism, drive_input=drive_input)
        idx = np.asarray(independent_rows(assembled_jacobian(mechanism, rows, sparse=True)))
        idx.setflags(write=False)
        derived[key] = idx
    return derived[key]


@numba.njit(cache=True, nogil=True, inline="always")
def _row_times(
    bodies: np.ndarray, coeffs: np.ndarray, x: np.ndarray, k: int, r: int
) -> float:  # pragma: no cover - compiled
    """(J x)_r at step k."""
    acc = 0.0
    for side in range(2):
        b = bodies[r, side]
        if b >= 0:
            for c in range(6):
                acc += coeffs[k, r, side, c] * x[k, b, c]
    return acc


@numba.njit(cache=True, nogil=True)
def _apply_blocks(
    bodies: np.ndarray, coeffs: np.ndarray, x: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """J·x per step from the blocks; (M, R)."""
    m, nr = coeffs.shape[0], coeffs.shape[1]
    out = np.zeros((m, nr))
    for k in range(m):
        for r in range(nr):
            out[k, r] = _row_times(bodies, coeffs, x, k, r)
    return out


def run_residual_parts(traj: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """:func:`position_residual_parts` of a Trajectory's run (every locked component), kept
    in its cache: :meth:`Trajectory.validate` and the axodes' drift share them."""
    key = "position_residual_parts"
    if key not in traj._cache:
        traj._cache[key] = position_residual_parts(traj.mechanism, traj.positions,
                                                   traj.rotations)
    return traj._cache[key]


def position_residual_parts(
    mechanism: Mechanism, positions: np.ndarray, rotations: np.ndarray,
    rows: list[ConstraintRow] | None = None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per joint: (largest locked translation offset [m], largest locked rotation [rad]).

    Parameters
    ----------
    mechanism : Mechanism
    positions : ndarray, shape (M, B, 3)
    rotations : ndarray, shape (M, B, 3, 3)
    rows : list of ConstraintRow, optional
        Only these components (e.g. the ones released as redundant; free components such
        as a drive's are ignored); joints without any of them are left out. Default: every
        locked component of every joint.

    Returns
    -------
    parts : dict of str to (ndarray (M,), ndarray (M,))
        Translations in the parent's joint frame (helical: ``tz − p·turn``); rotations as
        components of the rotation vector of the child's joint frame relative to the
        parent's (universal ``rz``: ``|x_parent · y_child|``).
    """
    if rows is None:
        chosen = {j.name: set(j.locked_components) for j in mechanism.joints}
    else:
        chosen = {}
        for row in rows:
            joint = mechanism.joint(row.joint)
            # a driven (free) component, e.g. the input's rotation, is no constraint
            if row.component in joint.locked_components:
                chosen.setdefault(row.joint, set()).add(row.component)
    joints = [j for j in mechanism.joints if chosen.get(j.name)]
    nj = len(joints)
    sides = np.full((nj, 2), -1, dtype=np.int64)  # (parent, child); -1 = ground
    arms = np.zeros((nj, 2, 3))
    frames = np.zeros((nj, 3, 3))
    locked = np.zeros((nj, 6), dtype=np.bool_)
    codes = np.zeros(nj, dtype=np.int64)
    pitch = np.zeros(nj)
    for j, joint in enumerate(joints):
        for s, name in enumerate((joint.parent, joint.child)):
            if name != GROUND:
                b = mechanism.body_index(name)
                sides[j, s] = b
                arms[j, s] = np.asarray(joint.point, dtype=float) - mechanism.bodies[
                    b].center_of_mass
            else:
                arms[j, s] = np.asarray(joint.point, dtype=float)
        frames[j] = joint.frame
        comps = chosen[joint.name]
        locked[j] = [c in comps for c in range(6)]
        if joint.kind == "helical" and HELIX in comps:
            codes[j] = HELICAL_JOINT
        elif joint.kind == "universal" and 5 in comps:
            codes[j] = UNIVERSAL_JOINT
        else:
            codes[j] = GENERIC_JOINT
        pitch[j] = joint.pitch
    if nj == 0:
        return {}
    offset, rotation = joint_residuals_kernel(
        np.ascontiguousarray(positions, dtype=float), np.ascontiguousarray(rotations, dtype=float),
        sides, arms, frames, locked, codes, pitch,
    )
    return {joint.name: (offset[:, j], rotation[:, j]) for j, joint in enumerate(joints)}
