"""Joint constraints in body-twist coordinates, along a motion (pure numpy, no Exudyn).

The kinematic method (:mod:`workbench.kinematics`) writes the constraints on nodal
displacements of the assembled configuration. Along a simulated motion it is cheaper and
just as exact to write the same constraints on the **body twists**: for each moving body b
the six coordinates ``[ω_b, v_b]`` (angular velocity and velocity of its centre of mass,
global frame), ordered body by body. Each joint locks components of the relative twist in
its *joint frame* (columns x, y, z; z = the joint axis), attached to the parent body:

============  =======================  =========================================
kind          locked (t: translation,  joint frame
              r: rotation components)
============  =======================  =========================================
revolute      tx ty tz rx ry           z = axis
prismatic     tx ty rx ry rz           z = slide direction
cylindrical   tx ty rx ry              z = axis
spherical     tx ty tz                 any
universal     tx ty tz rz              x = axis (parent), y = axis2 (child)
helical       tx ty rx ry + helix      z = axis; helix: v·z − p ω·z = 0
planar        tz rx ry                 z = plane normal
fixed         tx ty tz rx ry rz        any
============  =======================  =========================================

The same component layout is what :mod:`workbench.simulate` hands to Exudyn's generic
joints, so the rows chosen here as independent are exactly the constraints Exudyn gets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.mechanism import GROUND, Joint, Mechanism

__all__ = [
    "LOCKED",
    "ConstraintRow",
    "joint_frame",
    "constraint_rows",
    "twist_jacobian",
    "position_residuals",
    "independent_rows",
]

#: Locked components per joint kind, order (tx, ty, tz, rx, ry, rz); helical adds a helix row.
LOCKED: dict[str, tuple[int, int, int, int, int, int]] = {
    "revolute": (1, 1, 1, 1, 1, 0),
    "prismatic": (1, 1, 0, 1, 1, 1),
    "cylindrical": (1, 1, 0, 1, 1, 0),
    "spherical": (1, 1, 1, 0, 0, 0),
    "universal": (1, 1, 1, 0, 0, 1),
    "helical": (1, 1, 0, 1, 1, 0),
    "planar": (0, 0, 1, 1, 1, 0),
    "fixed": (1, 1, 1, 1, 1, 1),
}

#: Component index of the free coordinate an input drive prescribes, per joint kind.
DRIVEN_COMPONENT: dict[str, int] = {"revolute": 5, "prismatic": 2, "helical": 5, "cylindrical": 5}

HELIX = 6  # component code of the helical coupling row


@dataclass(frozen=True)
class ConstraintRow:
    """One scalar constraint: ``component`` 0–2 translation, 3–5 rotation, 6 helix."""

    joint: str
    component: int

    @property
    def label(self) -> str:
        """E.g. ``"J1.tx"``."""
        names = ("tx", "ty", "tz", "rx", "ry", "rz", "helix")
        return f"{self.joint}.{names[self.component]}"


def joint_frame(joint: Joint) -> np.ndarray:
    """Joint frame at assembly, global_from_joint rotation (columns x, y, z).

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    frame : ndarray, shape (3, 3)
        z is the joint axis (universal: x = axis, y = axis2); x, y complete a right-handed
        frame deterministically.
    """
    if joint.kind == "universal":
        x = np.asarray(joint.axis, dtype=float)
        y = np.asarray(joint.axis2, dtype=float)
        y = y - (y @ x) * x
        y /= np.linalg.norm(y)
        return np.column_stack([x, y, np.cross(x, y)])
    z = np.asarray(joint.axis, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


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
            raise ValueError(f"mechanism {mechanism.name!r} has no designated input joint")
        joint = mechanism.joint(mechanism.input)
        if joint.kind not in DRIVEN_COMPONENT:
            raise ValueError(f"input joint {joint.name!r} ({joint.kind}) cannot be driven")
        rows.append(ConstraintRow(joint.name, DRIVEN_COMPONENT[joint.kind]))
    for joint in mechanism.joints:
        for comp, locked in enumerate(LOCKED[joint.kind]):
            if locked:
                rows.append(ConstraintRow(joint.name, comp))
        if joint.kind == "helical":
            rows.append(ConstraintRow(joint.name, HELIX))
    return rows


def _body_pose(
    mechanism: Mechanism, name: str, positions: np.ndarray, rotations: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R (M,3,3), r (M,3), c0 (3,)) of a body, ground included (identity, origin)."""
    m = positions.shape[0]
    if name == GROUND:
        return np.broadcast_to(np.eye(3), (m, 3, 3)), np.zeros((m, 3)), np.zeros(3)
    b = mechanism.body_index(name)
    return rotations[:, b], positions[:, b], np.asarray(mechanism.bodies[b].center_of_mass)


def twist_jacobian(
    mechanism: Mechanism,
    positions: np.ndarray,
    rotations: np.ndarray,
    rows: list[ConstraintRow] | None = None,
) -> np.ndarray:
    """Constraint Jacobian on body twists along a motion: ``J(q) · [ω_b, v_b]_b = 0``.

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
    jacobian : ndarray, shape (M, len(rows), 6 B)
        Columns ``6b:6b+3`` multiply ω_b, ``6b+3:6b+6`` multiply v_b.
    """
    rows = constraint_rows(mechanism) if rows is None else rows
    m, nb = positions.shape[:2]
    jac = np.zeros((m, len(rows), 6 * nb))
    for i, row in enumerate(rows):
        joint = mechanism.joint(row.joint)
        rp, xp, cp = _body_pose(mechanism, joint.parent, positions, rotations)
        rc, xc, cc = _body_pose(mechanism, joint.child, positions, rotations)
        frame = joint_frame(joint)
        p0 = np.asarray(joint.point, dtype=float)
        arm_p = np.einsum("mij,j->mi", rp, p0 - cp)  # joint point minus COM, parent
        arm_c = np.einsum("mij,j->mi", rc, p0 - cc)
        comp = row.component
        if joint.kind == "universal" and comp == 5:
            e = np.cross(rp @ frame[:, 0], rc @ frame[:, 1])
            e /= np.linalg.norm(e, axis=-1, keepdims=True)
        else:
            e = rp @ frame[:, 2 if comp == HELIX else comp % 3]
        coeffs = []
        if comp < 3 or comp == HELIX:
            # e · (v_c + ω_c × arm_c − v_p − ω_p × arm_p); e·(ω × a) = ω·(a × e)
            w_c, v_c, w_p, v_p = np.cross(arm_c, e), e, -np.cross(arm_p, e), -e
            if comp == HELIX:
                w_c = w_c - joint.pitch * e
                w_p = w_p + joint.pitch * e
            coeffs = [(joint.child, w_c, v_c), (joint.parent, w_p, v_p)]
        else:
            coeffs = [(joint.child, e, 0.0 * e), (joint.parent, -e, 0.0 * e)]
        for name, w, v in coeffs:
            if name == GROUND:
                continue
            b = mechanism.body_index(name)
            jac[:, i, 6 * b : 6 * b + 3] += w
            jac[:, i, 6 * b + 3 : 6 * b + 6] += v
    return jac


def _rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Rotation vector of rotation matrices (..., 3, 3), accurate near 0."""
    w = np.stack(
        [rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0],
         rot[..., 1, 0] - rot[..., 0, 1]], axis=-1
    ) / 2.0
    s = np.linalg.norm(w, axis=-1)
    c = (np.trace(rot, axis1=-2, axis2=-1) - 1.0) / 2.0
    ang = np.arctan2(s, c)
    scale = np.where(s > 1e-12, ang / np.where(s > 1e-12, s, 1.0), 1.0)
    return w * scale[..., None]


def position_residuals(
    mechanism: Mechanism, positions: np.ndarray, rotations: np.ndarray
) -> dict[str, np.ndarray]:
    """Position-level constraint violation of each joint along a motion.

    Parameters
    ----------
    mechanism : Mechanism
    positions : ndarray, shape (M, B, 3)
    rotations : ndarray, shape (M, B, 3, 3)

    Returns
    -------
    residuals : dict of str to ndarray, shape (M,)
        Per joint: the largest locked translation offset [m] and locked rotation [rad]
        combined as ``max(|Δx|, |Δφ|·L)`` with L = 1 m (they are reported separately by
        :func:`position_residual_parts`).
    """
    out = {}
    for name, (dx, dphi) in position_residual_parts(mechanism, positions, rotations).items():
        out[name] = np.maximum(dx, dphi)
    return out


def position_residual_parts(
    mechanism: Mechanism, positions: np.ndarray, rotations: np.ndarray
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per joint: (largest locked translation offset [m], largest locked rotation [rad]).

    Parameters
    ----------
    mechanism : Mechanism
    positions : ndarray, shape (M, B, 3)
    rotations : ndarray, shape (M, B, 3, 3)

    Returns
    -------
    parts : dict of str to (ndarray (M,), ndarray (M,))
    """
    out = {}
    for joint in mechanism.joints:
        rp, xp, cp = _body_pose(mechanism, joint.parent, positions, rotations)
        rc, xc, cc = _body_pose(mechanism, joint.child, positions, rotations)
        frame = joint_frame(joint)
        p0 = np.asarray(joint.point, dtype=float)
        pp = xp + np.einsum("mij,j->mi", rp, p0 - cp)
        pc = xc + np.einsum("mij,j->mi", rc, p0 - cc)
        fr = rp @ frame  # (M, 3, 3) joint frame on the parent
        d_local = np.einsum("mji,mj->mi", fr, pc - pp)
        locked = np.array(LOCKED[joint.kind], dtype=bool)
        if joint.kind == "helical":
            rel = np.einsum("mji,mjk->mik", fr, rc @ frame)
            phi = _rotation_vector(rel)[:, 2]
            d_local = d_local.copy()
            d_local[:, 2] -= joint.pitch * phi
            locked = locked.copy()
            locked[2] = True
        dx = np.abs(d_local[:, locked[:3]]).max(axis=1, initial=0.0)
        if joint.kind == "universal":
            dphi = np.abs(np.einsum("mi,mi->m", rp @ frame[:, 0], rc @ frame[:, 1]))
        else:
            rel = np.einsum("mji,mjk->mik", fr, rc @ frame)  # child joint frame in parent's
            rv = _rotation_vector(rel)
            dphi = np.abs(rv[:, locked[3:]]).max(axis=1, initial=0.0)
        out[joint.name] = (dx, dphi)
    return out


def independent_rows(jacobian: np.ndarray, *, rtol: float = 1e-9) -> np.ndarray:
    """Indices of a maximal set of independent rows, chosen greedily in row order.

    Parameters
    ----------
    jacobian : ndarray, shape (R, N)
        One configuration's constraint Jacobian.
    rtol : float, default 1e-9
        A row is dependent when its component orthogonal to the kept rows is below
        ``rtol`` times its norm.

    Returns
    -------
    keep : ndarray of int, shape (K,)
        Rows kept; earlier rows win, so list the joints that must stay whole first
        (tree joints, the drive) and the loop-closing ones last.
    """
    basis: list[np.ndarray] = []
    keep = []
    for i, row in enumerate(jacobian):
        norm = np.linalg.norm(row)
        if norm == 0.0:
            continue
        r = row / norm
        for _ in range(2):  # twice is enough (re-orthogonalisation)
            for q in basis:
                r = r - (q @ r) * q
        res = np.linalg.norm(r)
        if res > rtol:
            basis.append(r / res)
            keep.append(i)
    return np.asarray(keep, dtype=int)
