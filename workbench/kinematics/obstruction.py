"""Position-level joint residuals: the second-order singularity test of the kinematics.

Each joint row of :mod:`workbench.kinematics.constraints` has a position-level residual
that vanishes on the joint's finite motion and whose first derivative is the row itself;
central differences of these along a mode give the second-order constraint term Φ''.
A row with no position function (rolling without slip,
:data:`~workbench.kinematics.rows.ROLLING`) gives instead its second-order expansion along
the same motion, ``s (J ξ) + s²/2 γ(ξ)`` with its bias ``γ``
(:func:`~workbench.kinematics.rows.row_bias`): on that motion (constant twist at node 1) a
position function's second derivative is ``γ(ξ)`` too, so the test treats both kinds of rows
alike.
"""

from __future__ import annotations

import numpy as np

from workbench.kinematics.constraints import body_state
from workbench.kinematics.rows import row_bias, row_blocks, row_residuals, row_table
from workbench.model import Mechanism
from workbench.screw.lie import so3_exp

__all__ = ["joint_residuals"]


def joint_residuals(
    mechanism: Mechanism,
    twists: np.ndarray,
    scale: float,
    node_positions: np.ndarray | None = None,
) -> np.ndarray:
    """Position-level joint residuals after moving every body by ``scale * twist``.

    Body b is moved rigidly: rotation ``exp(scale psi_b)`` about its node 1, which moves by
    ``scale u_1b``. The residuals are the position functions of
    :mod:`workbench.kinematics.rows` (turns counted on from the configuration), whose
    derivative with respect to ``scale`` at 0 is the row of :func:`joint_matrix`, so
    ``(g(e) + g(-e) - 2 g(0)) / e^2`` approximates the second-order term of the constraints.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism in its assembled configuration.
    twists : ndarray, shape (B, 6)
        Body twists at node 1, ``[psi, u_1]``.
    scale : float
        Step along the twists.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Configuration moved from (None: the assembled one).

    Returns
    -------
    ndarray, shape (n_rows,)
        Residuals in joint-row order (lengths for translation rows, radians for rotation;
        a row without a position function: its second-order expansion, module docstring).
    """
    node1, rotation = body_state(mechanism, node_positions)
    twists = np.asarray(twists, dtype=float).reshape(-1, 6)
    moved = so3_exp(scale * twists[:, :3]) @ rotation
    positions = np.stack([node1, node1 + scale * twists[:, 3:]])
    rotations = np.stack([rotation, moved])
    table = row_table(mechanism, reference="node1")
    g = row_residuals(table, positions, rotations)[1]
    velocity_only = ~table.has_position
    if velocity_only.any():
        x = twists[None]  # (1, B, 6): [psi, u_1] at node 1
        rate = row_blocks(table, positions[:1], rotations[:1]).apply(x)[0]
        gamma = row_bias(table, positions[:1], rotations[:1], x[..., :3], x[..., 3:])[0]
        g = np.where(velocity_only, scale * rate + 0.5 * scale**2 * gamma, g)
    return g
