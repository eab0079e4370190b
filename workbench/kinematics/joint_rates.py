"""Joint-level quantities of the kinematic analysis: free relative rates and idle spins.

Used by :mod:`workbench.kinematics` for the input singularity (the input joint's rates on
the modes) and the idle freedoms (a body spinning about the line through its joints).
"""

from __future__ import annotations

import numpy as np

from workbench.kinematics.constraints import body_state, layout, marker_positions, node1_positions
from workbench.kinematics.rows import free_rate_rows, row_blocks, row_table
from workbench.model import Mechanism

__all__ = ["joint_rate_rows", "spin_candidates"]


def joint_rate_rows(
    mechanism: Mechanism, joint: str, node_positions: np.ndarray | None = None
) -> tuple[np.ndarray, int]:
    """Linear functionals (rows on the body twists) of a joint's free relative rates.

    One row per free component of the joint's record
    (:func:`~workbench.model.joints.free_components`: rotations first), written as in
    :mod:`workbench.kinematics.rows` (a free translation ``f · W`` at the child's marker, a
    free rotation ``f · omega_r``; a universal joint's ``axis2`` rate about the child's axis).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    joint : str
        Joint name.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Configuration (None: the assembled one).

    Returns
    -------
    rows : ndarray, shape (k, 6 B)
        The functionals on the twists at node 1 (``[psi, u_1]`` per body), rotation rates
        first.
    n_rotation : int
        How many of the rows are rotation rates (the rest are translation rates).
    """
    rows, n_rot = free_rate_rows(mechanism, joint)
    table = row_table(mechanism, rows, reference="node1")
    node1, rotation = body_state(mechanism, node_positions)
    return row_blocks(table, node1[None], rotation[None]).dense()[0], n_rot


def spin_candidates(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> list[tuple[int, np.ndarray]]:
    """Bodies whose joint points are collinear, with the twist of a spin about that line.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Configuration (None: the assembled one).

    Returns
    -------
    list of (int, ndarray of shape (6,))
        Body index and the body twist at node 1, ``[psi, u_1]``, of a unit-rate spin about
        the line through its (at least two, distinct, collinear) joint points.
    """
    lay = layout(mechanism)
    markers = marker_positions(mechanism, node_positions)  # (J, 2, 3): child, parent
    node1 = node1_positions(mechanism, lay, node_positions)
    joints_of: dict[int, list[tuple[int, int]]] = {}
    for j in range(len(mechanism.joints)):
        for side, b in enumerate((lay.child[j], lay.parent[j])):
            if b >= 0:
                joints_of.setdefault(int(b), []).append((j, side))
    out = []
    for b, js in joints_of.items():
        if len(js) < 2:
            continue
        pts = np.array([markers[j, side] for j, side in js])
        p = pts[0]
        q = pts[int(np.argmax(np.linalg.norm(pts - p, axis=1)))]
        length = float(np.linalg.norm(q - p))
        size = float(np.ptp(mechanism.bodies[b].points, axis=0).max())
        if length <= 1e-9 * size:
            continue
        e = (q - p) / length
        off = pts - p - np.outer((pts - p) @ e, e)
        if np.abs(off).max() > 1e-9 * length:
            continue
        out.append((b, np.r_[e, np.cross(e, node1[b] - p)]))
    return out
