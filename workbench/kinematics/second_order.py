"""Position-level joint residuals: the second-order singularity test of the kinematics.

Each joint row of :mod:`workbench.kinematics.constraints` has a position-level residual
that vanishes on the joint's finite motion and whose first derivative is the row itself;
central differences of these along a mode give the second-order constraint term Φ''.
"""

from __future__ import annotations

import numpy as np

from workbench.kinematics.constraints import (
    _node1_positions,
    joint_geometry,
    layout,
)
from workbench.model import COMPONENTS, Mechanism
from workbench.model.joints import frame_column

__all__ = ["joint_residuals"]


def _rodrigues(rotvec: np.ndarray, minus_identity: bool = False) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of rotation vectors (N, 3) (or ``R - I``)."""
    angle = np.linalg.norm(rotvec, axis=1)
    safe = np.where(angle > 0, angle, 1.0)
    k = rotvec / safe[:, None]
    kx = np.zeros((len(k), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2] = -k[:, 2], k[:, 1]
    kx[:, 1, 0], kx[:, 1, 2] = k[:, 2], -k[:, 0]
    kx[:, 2, 0], kx[:, 2, 1] = -k[:, 1], k[:, 0]
    s = np.sin(angle)[:, None, None]
    c = (2 * np.sin(angle / 2) ** 2)[:, None, None]  # 1 - cos, without cancellation
    out = s * kx + c * (kx @ kx)
    return out if minus_identity else out + np.eye(3)


def joint_residuals(
    mechanism: Mechanism,
    twists: np.ndarray,
    scale: float,
    node_positions: np.ndarray | None = None,
) -> np.ndarray:
    """Position-level joint residuals after moving every body by ``scale * twist``.

    Body b is moved rigidly: rotation ``exp(scale psi_b)`` about its node 1, which moves by
    ``scale u_1b``. The residual of each row vanishes on the joint's finite motion and its
    derivative with respect to ``scale`` at 0 is the row of :func:`joint_matrix`, so
    ``(g(e) + g(-e)) / e^2`` approximates the second-order term of the constraints.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism in its assembled configuration.
    twists : ndarray, shape (B, 6)
        Body twists at node 1, ``[psi, u_1]``.
    scale : float
        Step along the twists.
    node_positions : ndarray, shape (n_nodes, 3), or None
        Configuration moved from (None: the assembled one); joint points and frames move
        with the bodies as in :func:`workbench.kinematics.constraints.joint_matrix`.

    Returns
    -------
    ndarray, shape (n_rows,)
        Residuals in joint-row order (lengths for translation rows, radians for rotation).
    """
    lay = layout(mechanism)
    geometry = joint_geometry(mechanism, node_positions)
    node1 = _node1_positions(mechanism, lay, node_positions)
    n_b = lay.n_bodies
    # R - I kept separately: the joint gap is formed from lever arms P - X_1 (body-sized),
    # never from absolute positions, so round-off scales with the bodies, not the mechanism
    rot_minus_eye = np.concatenate(
        [_rodrigues(scale * twists[:, :3], minus_identity=True), np.zeros((1, 3, 3))], axis=0
    )
    rot = rot_minus_eye + np.eye(3)
    disp = np.concatenate([scale * twists[:, 3:], np.zeros((1, 3))], axis=0)
    origin = np.concatenate([node1, np.zeros((1, 3))], axis=0)
    p_idx = np.where(lay.parent >= 0, lay.parent, n_b)
    c_idx = np.where(lay.child >= 0, lay.child, n_b)
    pt = geometry.point

    def motion(idx: np.ndarray) -> np.ndarray:
        """Displacement of the body points at the joint points."""
        return np.einsum("jab,jb->ja", rot_minus_eye[idx], pt - origin[idx]) + disp[idx]

    gap = motion(c_idx) - motion(p_idx)
    rp, rc = rot[p_idx], rot[c_idx]
    fp = rp @ geometry.frame  # parent-attached frames (J, 3, 3)
    fc = rc @ geometry.frame
    fc_child = rc @ geometry.child_frame  # a universal joint's y = axis2 is the child's
    # row table: joint, axis index and the formula of every row
    joint_of = np.repeat(np.arange(len(mechanism.joints)), np.diff(lay.joint_rows))
    labels = [lab for jt in mechanism.joints for lab in jt.locked]
    # a generic joint locking rz uses the rotation-lock form for its rotation rows (with rz
    # free, the tilt forms of a revolute's rx/ry are exact)
    kinds = [
        "fixed" if jt.kind == "generic" and "rz" in jt.locked else jt.kind
        for jt in mechanism.joints for _ in jt.locked
    ]
    axis_of = np.array([frame_column(COMPONENTS.index(lab)) for lab in labels], dtype=np.int64)
    is_t = np.array([lab[0] == "t" for lab in labels], dtype=bool)
    is_helix = np.array([lab == "helix" for lab in labels], dtype=bool)
    is_lock = np.array(
        [
            lab[0] == "r" and k in ("prismatic", "fixed")
            for lab, k in zip(labels, kinds, strict=True)
        ]
    )
    is_universal = np.array(
        [lab[0] == "r" and k == "universal" for lab, k in zip(labels, kinds, strict=True)]
    )
    is_rx = np.array([lab == "rx" for lab in labels]) & ~is_lock & ~is_universal
    is_ry = np.array([lab == "ry" for lab in labels]) & ~is_lock & ~is_universal
    frame_p = fp[joint_of, :, axis_of]  # (rows, 3): the row's axis fixed in the parent
    out = np.zeros(lay.n_rows)
    out[is_t] = np.sum(frame_p[is_t] * gap[joint_of[is_t]], axis=1)
    if is_helix.any():
        jh = joint_of[is_helix]
        w1p, w1c, ap = fp[jh, :, 0], fc[jh, :, 0], fp[jh, :, 2]
        theta = np.arctan2(np.sum(np.cross(w1p, w1c) * ap, axis=1), np.sum(w1p * w1c, axis=1))
        out[is_helix] = np.sum(ap * gap[jh], axis=1) - geometry.pitch[jh] * theta
    if is_lock.any():
        jl = joint_of[is_lock]
        axial = 0.5 * np.cross(rp[jl], rc[jl], axis=1).sum(axis=2)  # (rows, 3)
        out[is_lock] = np.sum(frame_p[is_lock] * axial, axis=1)
    if is_universal.any():  # rz: -(R_p x) . (R_c y), x = axis (parent), y = axis2 (child)
        ju = joint_of[is_universal]
        out[is_universal] = -np.sum(fp[ju, :, 0] * fc_child[ju, :, 1], axis=1)
    jx, jy = joint_of[is_rx], joint_of[is_ry]
    out[is_rx] = -np.sum(fp[jx, :, 1] * fc[jx, :, 2], axis=1)
    out[is_ry] = np.sum(fp[jy, :, 0] * fc[jy, :, 2], axis=1)
    return out
