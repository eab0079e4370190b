"""Joint-level quantities of the kinematic analysis: free relative rates and idle spins.

Used by :mod:`workbench.kinematics` for the input singularity (the input joint's rates on
the modes) and the idle freedoms (a body spinning about the line through its joints).
"""

from __future__ import annotations

import numpy as np

from workbench.kinematics.constraints import (
    _node1_positions,
    joint_geometry,
    layout,
)
from workbench.model import Mechanism

__all__ = ["joint_rate_rows", "spin_candidates"]


def joint_rate_rows(
    mechanism: Mechanism, joint: str, node_positions: np.ndarray | None = None
) -> tuple[np.ndarray, int]:
    """Linear functionals (rows on the body twists) of a joint's free relative rates.

    Revolute, helical: ``a · omega_r``; prismatic: ``a · v_r``; cylindrical: both;
    spherical: ``omega_r`` (3); universal: ``axis · omega_r, axis2 · omega_r``; planar:
    ``a · omega_r, x · v_r, y · v_r`` (joint frame); generic: its free components along
    its frame, rotations first; fixed: none (``v_r`` at the joint point).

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
    lay = layout(mechanism)
    j = mechanism.joint_index(joint)
    kind = mechanism.joints[j].kind
    geo = joint_geometry(mechanism, node_positions)
    x, y, a = geo.frame[j, :, 0], geo.frame[j, :, 1], geo.frame[j, :, 2]
    rot_dirs: list[np.ndarray] = []
    trans_dirs: list[np.ndarray] = []
    if kind in ("revolute", "helical", "cylindrical", "planar"):
        rot_dirs.append(a)
    if kind in ("prismatic", "cylindrical"):
        trans_dirs.append(a)
    if kind == "spherical":
        rot_dirs += list(np.eye(3))
    if kind == "universal":  # x = axis (parent), y = axis2 (child)
        rot_dirs += [x, geo.child_frame[j, :, 1]]
    if kind == "planar":
        trans_dirs += [x, y]
    if kind == "generic":  # its free components, along its frame
        free = [c for c in range(6) if c not in mechanism.joints[j].locked_components]
        rot_dirs += [geo.frame[j, :, c - 3] for c in free if c >= 3]
        trans_dirs += [geo.frame[j, :, c] for c in free if c < 3]
    node1 = _node1_positions(mechanism, lay, node_positions)
    rows = np.zeros((len(rot_dirs) + len(trans_dirs), 6 * lay.n_bodies))
    for body, sign in ((lay.child[j], 1.0), (lay.parent[j], -1.0)):
        if body < 0:
            continue
        cols = slice(6 * body, 6 * body + 6)
        for k, d in enumerate(rot_dirs):
            rows[k, cols] += sign * np.r_[d, 0.0, 0.0, 0.0]
        r = geo.point[j] - node1[body]
        for k, d in enumerate(trans_dirs, start=len(rot_dirs)):
            rows[k, cols] += sign * np.r_[np.cross(r, d), d]
    return rows, len(rot_dirs)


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
    geo = joint_geometry(mechanism, node_positions)
    node1 = _node1_positions(mechanism, lay, node_positions)
    joints_of: dict[int, list[int]] = {}
    for j in range(len(mechanism.joints)):
        for b in (lay.parent[j], lay.child[j]):
            if b >= 0:
                joints_of.setdefault(int(b), []).append(j)
    out = []
    for b, js in joints_of.items():
        if len(js) < 2:
            continue
        pts = geo.point[js]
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
