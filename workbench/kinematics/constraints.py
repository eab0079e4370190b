"""Assembly of the constraint matrices of the nodal-displacement method (no Exudyn).

Two coordinate sets are used (batch dimensions first, as everywhere):

* **nodal displacements** ``u`` (3 per node; the nodes of a body are its characteristic
  points, the ground's are fixed and eliminated): the paper's ``C · u = 0``
  (:func:`constraint_matrix`), with the rigidity rows of every body and the joint rows;
* **body twists at node 1**, ``twist_node1 = [psi, u_1]`` (6 per moving body, in the
  house order ``[omega, v]``: the rotation ``psi = T·R·u`` of eq. 3, then the displacement
  of the body's node 1): every rigid nodal field is ``u = G · t`` (:func:`twist_to_nodes`),
  and the joint rows become ``J · t = 0`` (:func:`joint_matrix`), ``J = C_joint · G``. The
  rigidity rows are eliminated exactly this way, body by body:
  ``rank C = sum(3 K_b - 6) + rank J`` and ``null C = G · null J``.

Joint rows come from their one home, :mod:`workbench.kinematics.rows`, written on the
twists at node 1 (``reference="node1"``): the same rows as along a recorded motion (on the
twists at the centre of mass) and as the components the Exudyn model enforces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from workbench.errors import MechanismError
from workbench.kinematics.rows import row_blocks, row_table
from workbench.model import GROUND, Mechanism
from workbench.screw.lie import skew

__all__ = [
    "Layout",
    "layout",
    "body_poses",
    "body_state",
    "node1_positions",
    "marker_positions",
    "joint_matrix",
    "twist_to_nodes",
    "rigidity_matrix",
    "constraint_matrix",
    "row_labels",
]

@dataclass(frozen=True)
class Layout:
    """Index bookkeeping of a mechanism's unknowns.

    Attributes
    ----------
    body_names : tuple of str
        Moving bodies in order.
    node_start : ndarray of int, shape (B + 1,)
        Body b owns nodes ``node_start[b]:node_start[b + 1]``.
    n_nodes : int
        Total number of nodes.
    joint_rows : ndarray of int, shape (J + 1,)
        Joint j owns rows ``joint_rows[j]:joint_rows[j + 1]`` of the joint matrices.
    parent, child : ndarray of int, shape (J,)
        Body index of each joint's parent and child, -1 for the ground.
    """

    body_names: tuple[str, ...]
    node_start: np.ndarray
    n_nodes: int
    joint_rows: np.ndarray
    parent: np.ndarray
    child: np.ndarray

    @property
    def n_bodies(self) -> int:
        """Number B of moving bodies."""
        return len(self.body_names)

    @property
    def n_rows(self) -> int:
        """Number of joint constraint rows."""
        return int(self.joint_rows[-1])

    def node_slice(self, body: int) -> slice:
        """Slice of body ``body``'s nodes in the node list."""
        return slice(int(self.node_start[body]), int(self.node_start[body + 1]))

    def dof_slice(self, body: int) -> slice:
        """Slice of body ``body``'s nodal displacement unknowns (3 per node)."""
        return slice(3 * int(self.node_start[body]), 3 * int(self.node_start[body + 1]))


def layout(mechanism: Mechanism) -> Layout:
    """Index bookkeeping of ``mechanism`` (see :class:`Layout`).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.

    Returns
    -------
    Layout
        Node and row offsets.
    """
    counts = np.array([b.n_points for b in mechanism.bodies], dtype=np.int64)
    node_start = np.concatenate([[0], np.cumsum(counts)])
    rows = np.array([j.n_constraints for j in mechanism.joints], dtype=np.int64)
    index = {name: i for i, name in enumerate(mechanism.body_names)}
    index[GROUND] = -1
    parent = np.array([index[j.parent] for j in mechanism.joints], dtype=np.int64)
    child = np.array([index[j.child] for j in mechanism.joints], dtype=np.int64)
    return Layout(
        mechanism.body_names,
        node_start,
        int(node_start[-1]),
        np.concatenate([[0], np.cumsum(rows)]),
        parent,
        child,
    )


def body_poses(
    mechanism: Mechanism, node_positions: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid pose of each body from reference to current nodes (least squares, Kabsch).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism (reference = assembled configuration).
    node_positions : ndarray, shape (n_nodes, 3), or None
        Current node positions in node order; None: the reference configuration.

    Returns
    -------
    rotation : ndarray, shape (B, 3, 3)
        current_from_reference rotation of each body.
    translation : ndarray, shape (B, 3)
        Such that ``x_current = rotation @ x_reference + translation``.
    """
    n_b = len(mechanism.bodies)
    if node_positions is None:
        return np.broadcast_to(np.eye(3), (n_b, 3, 3)).copy(), np.zeros((n_b, 3))
    lay = layout(mechanism)
    x = np.asarray(node_positions, dtype=float)
    if x.shape != (lay.n_nodes, 3):
        raise MechanismError(f"node_positions must have shape ({lay.n_nodes}, 3), got {x.shape}")
    rot = np.empty((n_b, 3, 3))
    trans = np.empty((n_b, 3))
    for b, body in enumerate(mechanism.bodies):
        ref = body.points
        cur = x[lay.node_slice(b)]
        rc, cc = ref.mean(axis=0), cur.mean(axis=0)
        h = (ref - rc).T @ (cur - cc)
        u, _, vt = np.linalg.svd(h)
        d = np.sign(np.linalg.det(vt.T @ u.T))
        r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
        rot[b] = r
        trans[b] = cc - r @ rc
    return rot, trans


def body_state(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Node 1 of every body and its rotation since assembly, for the joint rows.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Current node positions in node order; None: the assembled configuration.

    Returns
    -------
    node1 : ndarray, shape (B, 3)
        Position of each body's first characteristic point [m].
    rotation : ndarray, shape (B, 3, 3)
        current_from_reference rotation (:func:`body_poses`).
    """
    lay = layout(mechanism)
    rotation, _ = body_poses(mechanism, node_positions)
    return node1_positions(mechanism, lay, node_positions), rotation


def marker_positions(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> np.ndarray:
    """Where each joint's two markers are: the joint point carried by child and parent.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Current node positions; None: the assembled configuration.

    Returns
    -------
    ndarray, shape (J, 2, 3)
        (child, parent) marker positions [m]; equal at assembly.
    """
    lay = layout(mechanism)
    points = np.array([j.point for j in mechanism.joints], dtype=float).reshape(-1, 3)
    out = np.repeat(points[:, None, :], 2, axis=1)
    if node_positions is None:
        return out
    node1, rotation = body_state(mechanism, node_positions)
    ref1 = node1_positions(mechanism, lay, None)
    for side, bodies in enumerate((lay.child, lay.parent)):
        moving = bodies >= 0
        b = bodies[moving]
        out[moving, side] = node1[b] + np.einsum(
            "jab,jb->ja", rotation[b], points[moving] - ref1[b])
    return out


def row_labels(mechanism: Mechanism) -> list[tuple[str, str]]:
    """(joint name, row kind) of every joint row, in row order.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.

    Returns
    -------
    list of (str, str)
        E.g. ``("D", "tz")``: the joint's locked components of the joint table.
    """
    return [(j.name, label) for j in mechanism.joints for label in j.locked]


def joint_matrix(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> tuple[sp.csr_matrix, Layout]:
    """Joint constraint rows on the body twists at node 1, ``J · twist_node1 = 0``.

    Column ``6 b + (0, 1, 2)`` is body b's rotation psi, ``6 b + (3, 4, 5)`` the
    displacement of its node 1 (``[omega, v]`` order); the rows are those of
    :mod:`workbench.kinematics.rows` at the configuration (bodies posed by :func:`body_poses`).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Current node positions (None: the assembled configuration).

    Returns
    -------
    J : scipy.sparse.csr_matrix, shape (n_rows, 6 B)
        The joint rows (unscaled, SI units).
    layout : Layout
        Index bookkeeping.
    """
    lay = layout(mechanism)
    table = row_table(mechanism, reference="node1")
    node1, rotation = body_state(mechanism, node_positions)
    coeffs = row_blocks(table, node1[None], rotation[None]).coeffs[0]  # (R, 2, 6)
    rows_idx, cols_idx, data = [], [], []
    for side in range(2):
        body = table.bodies[:, side]
        moving = body >= 0
        rows_idx.append(np.repeat(np.nonzero(moving)[0], 6))
        cols_idx.append((6 * body[moving][:, None] + np.arange(6)).ravel())
        data.append(coeffs[moving, side].ravel())
    matrix = sp.csr_matrix(
        (np.concatenate(data), (np.concatenate(rows_idx), np.concatenate(cols_idx))),
        shape=(lay.n_rows, 6 * lay.n_bodies),
    )
    matrix.sum_duplicates()
    return matrix, lay


def node1_positions(
    mechanism: Mechanism, lay: Layout, node_positions: np.ndarray | None
) -> np.ndarray:
    """Node 1 of every body, shape (B, 3) [m]: from ``node_positions`` (n_nodes, 3), or
    the assembled configuration's (None)."""
    if node_positions is None:
        return np.array([b.points[0] for b in mechanism.bodies]).reshape(-1, 3)
    return np.asarray(node_positions, dtype=float)[lay.node_start[:-1]]


def _all_nodes(mechanism: Mechanism, node_positions: np.ndarray | None) -> np.ndarray:
    if node_positions is None:
        return np.concatenate([b.points for b in mechanism.bodies]).reshape(-1, 3)
    return np.asarray(node_positions, dtype=float)


def twist_to_nodes(mechanism: Mechanism, node_positions: np.ndarray | None = None) -> sp.csr_matrix:
    """The matrix G with ``u = G · twist_node1``: nodal displacements of rigid motions.

    Node p of body b moves by ``u_1 + psi x (X_p - X_1)``; columns ``[psi, u_1]`` per body.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Node positions (None: the assembled configuration).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (3 n_nodes, 6 B)
        G.
    """
    lay = layout(mechanism)
    x = _all_nodes(mechanism, node_positions)
    body_of = np.repeat(np.arange(lay.n_bodies), np.diff(lay.node_start))
    r = x - x[lay.node_start[:-1]][body_of]
    # rows of node p: [-[r]x, I]
    hat = skew(r)
    block = np.concatenate([-hat, np.broadcast_to(np.eye(3), hat.shape)], axis=2)  # (N,3,6)
    rows = np.repeat(np.arange(3 * lay.n_nodes), 6)
    cols = (6 * body_of[:, None, None] + np.arange(6)[None, None, :]).repeat(3, axis=1).ravel()
    return sp.csr_matrix((block.ravel(), (rows, cols)), shape=(3 * lay.n_nodes, 6 * lay.n_bodies))


def _psi_operators(points3: np.ndarray) -> np.ndarray:
    """psi = TR u_123 for each body: (B, 3, 9) from the first three nodes (B, 3, 3)."""
    a = points3[:, 1] - points3[:, 0]
    b = points3[:, 2] - points3[:, 0]
    eye = np.eye(3)
    m = (np.sum(a * a, 1) + np.sum(b * b, 1))[:, None, None] * eye
    m = m - a[:, :, None] * a[:, None, :] - b[:, :, None] * b[:, None, :]
    minv = np.linalg.inv(m)
    sa, sb = skew(a), skew(b)
    # psi = M^-1 (a x (u2 - u1) + b x (u3 - u1))
    op = np.concatenate([-(sa + sb), sa, sb], axis=2)  # (B, 3, 9)
    return minv @ op


def rigidity_matrix(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> sp.csr_matrix:
    """Rigidity rows of every body's node set: ``3 K - 6`` independent rows per body.

    Nodes 1-3: the three distance rows ``(X_a - X_b) · (u_a - u_b) = 0``; every further node
    p: ``u_p - u_1 - psi x (X_p - X_1) = 0`` with ``psi = T·R·u_123`` (eq. 3), 3 rows.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Node positions (None: the assembled configuration).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (sum(3 K - 6), 3 n_nodes)
        The rigidity rows.
    """
    lay = layout(mechanism)
    x = _all_nodes(mechanism, node_positions)
    first = lay.node_start[:-1]
    data, rows, cols = [], [], []
    row = 0
    n_b = lay.n_bodies
    # distance rows of nodes 1-3, vectorised: 3 rows per body, 6 non-zeros each
    pairs = ((0, 1), (0, 2), (1, 2))
    for k, (ia, ib) in enumerate(pairs):
        d = x[first + ia] - x[first + ib]
        r_idx = row + 3 * np.arange(n_b) + k
        for node, sign in ((ia, 1.0), (ib, -1.0)):
            data.append((sign * d).ravel())
            rows.append(np.repeat(r_idx, 3))
            cols.append((3 * (first + node)[:, None] + np.arange(3)).ravel())
    row += 3 * n_b
    counts = np.diff(lay.node_start)
    extra_bodies = np.nonzero(counts > 3)[0]
    if len(extra_bodies):
        p3 = np.stack([x[first[extra_bodies] + i] for i in range(3)], axis=1)
        ops = _psi_operators(p3)
        for e, b in enumerate(extra_bodies):
            n0 = int(first[b])
            for p in range(3, int(counts[b])):
                r = x[n0 + p] - x[n0]
                # u_p - u_1 + [r]x psi  (since -psi x r = r x psi = [r]x psi)
                block = skew(r) @ ops[e]  # (3, 9) on u_123
                block[:, 0:3] -= np.eye(3)
                full = np.concatenate([block, np.eye(3)], axis=1)  # (3, 12)
                node_cols = np.concatenate([3 * (n0 + i) + np.arange(3) for i in (0, 1, 2, p)])
                data.append(full.ravel())
                rows.append(np.repeat(row + np.arange(3), 12))
                cols.append(np.tile(node_cols, 3))
                row += 3
    return sp.csr_matrix(
        (np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
        shape=(row, 3 * lay.n_nodes),
    )


def constraint_matrix(
    mechanism: Mechanism, node_positions: np.ndarray | None = None
) -> sp.csr_matrix:
    """The paper's constraint matrix C of ``C · u = 0`` (eq. 2) in nodal displacements.

    Rows: the rigidity rows of every body (:func:`rigidity_matrix`), then the joint rows
    (:func:`joint_matrix`, in joint order) with ``u_1`` and ``psi = T·R·u_123`` of each body
    written in its nodal displacements. Ground nodes are eliminated (the ground has none).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Node positions (None: the assembled configuration).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_rigid + n_joint_rows, 3 n_nodes)
        C.
    """
    lay = layout(mechanism)
    jm, _ = joint_matrix(mechanism, node_positions)
    x = _all_nodes(mechanism, node_positions)
    first = lay.node_start[:-1]
    p3 = np.stack([x[first + i] for i in range(3)], axis=1)
    ops = _psi_operators(p3)  # (B, 3, 9)
    # twist_from_nodes: t_b = [psi; u_1] = S_b u_123, (6, 9)
    s_blocks = np.zeros((lay.n_bodies, 6, 9))
    s_blocks[:, 0:3, :] = ops
    s_blocks[:, 3:6, 0:3] = np.eye(3)
    rows = np.repeat(np.arange(6 * lay.n_bodies), 9)
    cols = (3 * first[:, None, None] + np.arange(9)[None, None, :]).repeat(6, axis=1).ravel()
    twist_from_nodes = sp.csr_matrix(
        (s_blocks.ravel(), (rows, cols)), shape=(6 * lay.n_bodies, 3 * lay.n_nodes)
    )
    return sp.vstack([rigidity_matrix(mechanism, node_positions), jm @ twist_from_nodes]).tocsr()
