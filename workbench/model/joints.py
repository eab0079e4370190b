"""The joint table: what each joint kind locks, in which frame (one convention for all).

Both constraint formulations read this module and nothing else about joint kinds: the
paper's nodal ``C · u = 0`` (:mod:`workbench.kinematics.constraints`) and the per-step twist
Jacobian along a motion (:mod:`workbench.motion.twist_constraints`), and so does the Exudyn
model (:mod:`workbench.simulate.model`), whose generic joints get :func:`joint_frames` as
``rotationMatrixAxes`` and the locked components below as ``constrainedAxes``.

Components
----------
A joint constrains the motion of its ``child`` relative to its ``parent``, measured at the
joint point ``P`` in the **joint frame** ``F = [x y z]`` (columns; global_from_joint), which
is attached to the parent:

=========  =================================================================
component  constrained relative quantity (``v_r``: relative velocity at ``P``)
=========  =================================================================
``tx``     ``x · v_r``
``ty``     ``y · v_r``
``tz``     ``z · v_r``
``rx``     ``x · omega_r``
``ry``     ``y · omega_r``
``rz``     ``z · omega_r``
``helix``  ``z · v_r - p z · omega_r`` (the helical coupling, ``p = lead / 2 pi``)
=========  =================================================================

Component indices are the positions in :data:`COMPONENTS` (0-2 translations, 3-5
rotations, :data:`HELIX` = 6), the index order of Exudyn's ``constrainedAxes``.

Frames
------
:func:`joint_frames` is the one frame convention: ``z`` is the joint axis (rotation axis,
slide direction, plane normal); ``x = normalize(e_k × z)`` with ``e_k`` the global axis of
the smallest ``|z_k|`` (first on ties), ``y = z × x``. A universal joint is the exception:
``x = axis`` (fixed in the parent), ``y = axis2`` (fixed in the child), ``z = x × y``: the
locked rotation ``rz`` is about the normal of the cross. Along a motion the frame moves with
the parent, except that a universal joint's locked direction is ``(R_p x) × (R_c y)``
normalised (the cross's normal, with ``y`` carried by the child).

==============  ==========================  ========================  =============
kind            locked                      joint frame               driven
==============  ==========================  ========================  =============
revolute        tx ty tz rx ry              z = axis                  rz
prismatic       tx ty rx ry rz              z = slide direction       tz
cylindrical     tx ty rx ry                 z = axis                  rz
spherical       tx ty tz                    z = axis (unused)         --
universal       tx ty tz rz                 x = axis, y = axis2       --
helical         tx ty rx ry helix           z = axis                  rz
planar          tz rx ry                    z = plane normal          --
fixed           tx ty tz rx ry rz           z = axis (unused)         --
==============  ==========================  ========================  =============

*Driven*: the free component an input drive prescribes (:data:`DRIVEN_COMPONENT`).

Generic joints
--------------
Kind ``"generic"`` (:data:`GENERIC`) is outside the table: each such joint names its own
locked components among ``tx ty tz rx ry rz`` (``Joint.locked``) and may give its whole frame
(``Joint.orientation``, global_from_joint), like Exudyn's ``ObjectJointGeneric`` with its
``constrainedAxes`` and ``rotationMatrixAxes``. A loop closed with a reduced joint (a planar
four-bar's last revolute locking only ``tx ty``) is the typical use. Its rows are the plain
components of the frame (no helix, no universal cross); it can be an input only when exactly
one component is free (that one is driven).
"""

from __future__ import annotations

import numpy as np

from workbench.checks import check_vectors
from workbench.errors import MechanismError

__all__ = [
    "COMPONENTS",
    "HELIX",
    "LOCKED",
    "LOCKED_COMPONENTS",
    "CONSTRAINT_COUNT",
    "JOINT_KINDS",
    "GENERIC",
    "GENERIC_COMPONENTS",
    "DRIVEN_COMPONENT",
    "component_label",
    "frame_column",
    "joint_frames",
]

COMPONENTS: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz", "helix")
"""Component labels, in index order (module docstring)."""

HELIX = 6
"""Index of the helical coupling ``z · v_r - p z · omega_r`` in :data:`COMPONENTS`."""

LOCKED: dict[str, tuple[str, ...]] = {
    "revolute": ("tx", "ty", "tz", "rx", "ry"),
    "prismatic": ("tx", "ty", "rx", "ry", "rz"),
    "cylindrical": ("tx", "ty", "rx", "ry"),
    "spherical": ("tx", "ty", "tz"),
    "universal": ("tx", "ty", "tz", "rz"),
    "helical": ("tx", "ty", "rx", "ry", "helix"),
    "planar": ("tz", "rx", "ry"),
    "fixed": ("tx", "ty", "tz", "rx", "ry", "rz"),
}
"""Locked components of each joint kind, in index order: the rows of a joint, in order."""

LOCKED_COMPONENTS: dict[str, tuple[int, ...]] = {
    kind: tuple(COMPONENTS.index(label) for label in labels) for kind, labels in LOCKED.items()
}
""":data:`LOCKED` as component indices."""

CONSTRAINT_COUNT: dict[str, int] = {kind: len(labels) for kind, labels in LOCKED.items()}
"""Number of scalar constraints each joint kind imposes on the relative twist."""

JOINT_KINDS: tuple[str, ...] = tuple(LOCKED)
"""The joint kinds of the table (besides them, :data:`GENERIC`)."""

GENERIC = "generic"
"""The kind of a joint that names its own locked components (module docstring)."""

GENERIC_COMPONENTS: tuple[str, ...] = COMPONENTS[:6]
"""The components a generic joint may lock (Exudyn's ``constrainedAxes`` order)."""

DRIVEN_COMPONENT: dict[str, int] = {"revolute": 5, "prismatic": 2, "helical": 5,
                                    "cylindrical": 5}
"""Component index an input drive prescribes, for the kinds that can be driven."""


def component_label(component: int) -> str:
    """The label of a component index, e.g. ``5 -> "rz"``.

    Parameters
    ----------
    component : int
        Index into :data:`COMPONENTS`.

    Returns
    -------
    str
        The label.
    """
    return COMPONENTS[int(component)]


def frame_column(component: int) -> int:
    """Column of the joint frame a component acts along (``tx, rx -> 0``; ``helix -> 2``).

    Parameters
    ----------
    component : int
        Index into :data:`COMPONENTS`.

    Returns
    -------
    int
        0, 1 or 2.
    """
    return 2 if component == HELIX else int(component) % 3


def joint_frames(axis: np.ndarray, axis2: np.ndarray | None = None) -> np.ndarray:
    """Joint frames, global_from_joint (columns x, y, z), batched; the one convention.

    Parameters
    ----------
    axis : array-like, shape (..., 3)
        Unit joint axes (rotation axis, slide direction, plane normal; universal: the
        parent's axis).
    axis2 : array-like, shape (..., 3), or None
        Universal joints: the child's axis, perpendicular to ``axis``. Rows of NaN (or None
        for all) mark joints that are not universal.

    Raises
    ------
    MechanismError
        Axes not of shape (..., 3), non-finite or zero; ``axis2`` of another shape, or
        parallel to its axis.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        Right-handed orthonormal frames: ``z = axis``, ``x = normalize(e_k × z)`` with
        ``k = argmin |axis_k|``, ``y = z × x``; where ``axis2`` is given: ``x = axis``,
        ``y = axis2`` (made perpendicular to ``x``), ``z = x × y``.
    """
    a = check_vectors(axis, "axis", error=MechanismError)
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise MechanismError("axis: zero vector, a joint axis needs a direction")
    a = a / norm
    helper = np.zeros_like(a)
    np.put_along_axis(helper, np.argmin(np.abs(a), axis=-1)[..., None], 1.0, axis=-1)
    x = np.cross(helper, a)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    frames = np.stack([x, np.cross(a, x), a], axis=-1)
    if axis2 is not None:
        b = check_vectors(axis2, "axis2", allow_inf=True, finite=False, error=MechanismError)
        try:
            b = np.broadcast_to(b, a.shape)
        except ValueError:
            raise MechanismError(
                f"axis2: shape {b.shape} does not match the axes' shape {a.shape}"
            ) from None
        use = np.isfinite(b).all(axis=-1)
        if np.any(use):
            xu = a[use]
            yu = b[use] - xu * np.sum(b[use] * xu, axis=-1, keepdims=True)
            ynorm = np.linalg.norm(yu, axis=-1, keepdims=True)
            if np.any(ynorm <= 1e-9 * np.linalg.norm(b[use], axis=-1, keepdims=True)):
                raise MechanismError("axis2: parallel to axis (or zero); it must be across it")
            yu = yu / ynorm
            frames[use] = np.stack([xu, yu, np.cross(xu, yu)], axis=-1)
    return frames
