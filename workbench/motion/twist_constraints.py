"""The joint rows along a recorded motion, on the twists at the centre of mass (no Exudyn).

The rows themselves live in :mod:`workbench.kinematics.rows` (one home for every consumer);
this module adds what a motion needs of them: the rows at the assembled configuration and
the independent ones chosen there (the rows Exudyn gets, :func:`mode_row_indices`), and the
position residuals per joint (:func:`position_residual_parts`).
"""

from __future__ import annotations

import numpy as np

from workbench.kinematics import independent_rows
from workbench.kinematics.rows import (
    CROSS,
    ROTATION,
    ConstraintRow,
    JacobianBlocks,
    constraint_rows,
    jacobian_blocks,
    row_residuals,
    row_table,
)
from workbench.model import Mechanism

__all__ = [
    "ConstraintRow",
    "constraint_rows",
    "JacobianBlocks",
    "jacobian_blocks",
    "assembled_jacobian",
    "independent_row_indices",
    "mode_row_indices",
    "position_residual_parts",
]


def assembled_jacobian(mechanism: Mechanism, rows: list[ConstraintRow] | None = None,
                       *, sparse: bool = False):
    """Twist Jacobian at the assembled configuration, shape (len(rows), 6 B).

    Dense by default; ``sparse=True``: a scipy CSR matrix (12 stored entries per row at
    most), what :func:`workbench.kinematics.independent_rows` takes at scale. One
    evaluation (``once``, :func:`workbench.kinematics.rows.row_blocks`): a model built in a
    process where numba has not started does not start it here.
    """
    nb = len(mechanism.bodies)
    eye = np.broadcast_to(np.eye(3), (1, nb, 3, 3))
    com = np.array([b.center_of_mass for b in mechanism.bodies]).reshape(1, nb, 3)
    blocks = jacobian_blocks(mechanism, com, eye, rows, once=True)
    return blocks.sparse() if sparse else blocks.dense()[0]


def independent_row_indices(mechanism: Mechanism, rows: list[ConstraintRow]) -> np.ndarray:
    """Indices into ``rows`` of those independent at the assembled configuration.

    Kept greedily in the order given (a row dependent on the ones before it is left out;
    :func:`workbench.kinematics.independent_rows`, on the sparse Jacobian). Computed once
    per mechanism and rows (read-only array).
    """
    rows = list(rows)

    def compute() -> np.ndarray:
        idx = np.asarray(independent_rows(assembled_jacobian(mechanism, rows, sparse=True)))
        idx.setflags(write=False)
        return idx

    key = ("independent_row_indices", tuple((str(r.joint), int(r.component)) for r in rows))
    return mechanism.derived(key, compute)


def mode_row_indices(mechanism: Mechanism, *, drive_input: bool = False) -> np.ndarray:
    """Indices into :func:`constraint_rows` of the independent rows at assembly.

    Kept greedily in joint order (redundant ones out; :func:`independent_row_indices`), as
    :mod:`workbench.bridge` hands them to Exudyn; ``drive_input=True``: with the drive
    row first (``constraint_rows(mechanism, drive_input=True)``), the rows Exudyn gets in a
    driven run. Computed once per mechanism (read-only array).
    """
    def compute() -> np.ndarray:
        rows = constraint_rows(mechanism, drive_input=drive_input)
        return independent_row_indices(mechanism, rows)

    return mechanism.derived(("mode_row_indices", bool(drive_input)), compute)


def position_residual_parts(
    mechanism: Mechanism, positions: np.ndarray, rotations: np.ndarray,
    rows: list[ConstraintRow] | None = None,
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per joint: (largest locked translation residual [m], largest locked rotation [rad]).

    The position functions of :mod:`workbench.kinematics.rows` of the joint's locked rows:
    translations of the child's marker from the parent's in the parent-carried joint frame
    (the helix: ``tz − p·turn``, the turn unwrapped along the motion), rotations as the
    products of unit vectors that vanish on the joint (the sine of a small misalignment).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    positions : ndarray, shape (M, B, 3)
        Centre-of-mass positions [m].
    rotations : ndarray, shape (M, B, 3, 3)
        Rotations since assembly.
    rows : list of ConstraintRow, optional
        Only these components (e.g. the ones released as redundant; free components such
        as a drive's are ignored); joints without any of them are left out. Default: every
        locked component of every joint.

    Returns
    -------
    dict of str to (ndarray (M,), ndarray (M,))
        Per joint name, in joint order.
    """
    if rows is None:
        rows = constraint_rows(mechanism)
    else:  # a driven (free) component, e.g. the input's rotation, is no constraint
        rows = [r for r in rows
                if int(r.component) in mechanism.joint(r.joint).locked_components]
    if not rows:
        return {}
    table = row_table(mechanism, rows)
    g = np.abs(row_residuals(table, positions, rotations))  # (M, R)
    rotation = (table.form == CROSS) | (table.form == ROTATION)
    m = g.shape[0]
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    names = [r.joint for r in table.rows]
    for name in dict.fromkeys(names):
        sel = np.array([n == name for n in names])
        t, r = sel & ~rotation, sel & rotation
        out[name] = (g[:, t].max(axis=1) if t.any() else np.zeros(m),
                     g[:, r].max(axis=1) if r.any() else np.zeros(m))
    return out
