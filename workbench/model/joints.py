"""The joint table: the joint kinds as records (:class:`JointKind`, :data:`KINDS`).

A record says what its kind locks, its driven component, its frame rule and its special row;
its free components and the rule of each locked rotation follow from the locked set
(:func:`free_components`, :func:`rotation_row_axes`). This is the only module that knows
joint kinds by name: the rows (:mod:`workbench.kinematics.rows`) read the locked sets and
frames, the Exudyn model (:mod:`workbench.bridge.model`) hands :func:`joint_frames` to its
generic joints as ``rotationMatrixAxes`` and the locked components as ``constrainedAxes``,
and the Exudyn importer matches locked sets against the records (:func:`match_locked`).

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
locked rotation ``rz`` is about the normal of the cross. Along a motion each of the joint's
two markers carries the frame with its body (``docs/conventions.md``, The joint rows).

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

Rolling discs
-------------
Kind ``"rolling_disc"`` (:data:`ROLLING`, record :data:`ROLLING_DISC`) is outside the table
too: a rigid disc (the ``child``) rolling without slip on a plane of the ``parent`` (the
ground, or a body carrying the plane), as Exudyn's ``ObjectJointRollingDisc``. Its
``point`` is the disc's centre (carried by the disc), ``axis`` the plane normal (the joint
frame's ``z``, carried by the parent; :func:`joint_frames`), ``axis2`` the disc's axis
(carried by the disc, not parallel to the normal) and ``radius`` the disc's radius. Its
rows are the relative velocity, along the parent-carried frame columns, of the disc's
**contact point** :func:`contact_point`, which is no material point of the disc: the rows
along ``tx`` and ``ty`` (rolling without slip) are *velocity-level* (non-holonomic) rows
with no position function; the row along ``tz`` (contact) is the rate of the contact
point's height above the plane. Each such joint names its locked components among
``tx ty tz`` (:data:`ROLLING_COMPONENTS`, default all three; Exudyn's ``constrainedAxes``),
its free ones are its relative rotations (and a free ``tz``: lifting off). It has no
coordinate and cannot be an input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.checks import check_vectors
from workbench.errors import MechanismError

__all__ = [
    "COMPONENTS",
    "HELIX",
    "JointKind",
    "KINDS",
    "LOCKED",
    "LOCKED_COMPONENTS",
    "CONSTRAINT_COUNT",
    "JOINT_KINDS",
    "GENERIC",
    "GENERIC_COMPONENTS",
    "DRIVEN_COMPONENT",
    "component_label",
    "frame_column",
    "free_components",
    "rotation_row_axes",
    "joint_frames",
    "match_locked",
    "helical_kind",
    "ROLLING",
    "ROLLING_COMPONENTS",
    "ROLLING_DISC",
    "kind_record",
    "chosen_components",
    "rolls",
    "contact_point",
]

COMPONENTS: tuple[str, ...] = ("tx", "ty", "tz", "rx", "ry", "rz", "helix")
"""Component labels, in index order (module docstring)."""

HELIX = 6
"""Index of the helical coupling ``z · v_r - p z · omega_r`` in :data:`COMPONENTS`."""

GENERIC = "generic"
"""The kind of a joint that names its own locked components (module docstring)."""

GENERIC_COMPONENTS: tuple[str, ...] = COMPONENTS[:6]
"""The components a generic joint may lock (Exudyn's ``constrainedAxes`` order)."""


@dataclass(frozen=True)
class JointKind:
    """One joint kind: everything the rest of the workbench may know about it.

    Attributes
    ----------
    name : str
        The kind's name (``Joint.kind``).
    locked : tuple of str
        The locked components, labels of :data:`COMPONENTS` in index order: the joint's
        rows, in order.
    driven : str or None
        The free component an input drive prescribes (its coordinate), or None.
    frame_rule : str
        ``"axis"``: ``z = axis`` (:func:`joint_frames`); ``"cross"``: ``x = axis`` carried
        by the parent, ``y = axis2`` carried by the child.
    special_row : str or None
        ``"helix"``: the helical coupling ``z · v_r − p z · omega_r`` is one of its rows
        (its ``tz`` and ``rz`` are then one freedom); ``"rolling"``: its translation rows
        are taken at the rolling disc's contact point (:data:`ROLLING_DISC`).
    """

    name: str
    locked: tuple[str, ...]
    driven: str | None = None
    frame_rule: str = "axis"
    special_row: str | None = None

    @property
    def locked_components(self) -> tuple[int, ...]:
        """:attr:`locked` as component indices."""
        return tuple(COMPONENTS.index(label) for label in self.locked)

    @property
    def driven_component(self) -> int | None:
        """:attr:`driven` as a component index, or None."""
        return None if self.driven is None else COMPONENTS.index(self.driven)

    @property
    def has_coordinate(self) -> bool:
        """Whether the kind has one coordinate a drive can prescribe."""
        return self.driven is not None

    @property
    def drives_rotation(self) -> bool:
        """Whether its coordinate is a rotation (a turn about the axis)."""
        return self.driven is not None and self.driven.startswith("r")

    @property
    def free_components(self) -> tuple[int, ...]:
        """The free relative rates (:func:`free_components` of :attr:`locked`)."""
        return free_components(self.locked_components)


def free_components(locked: tuple[int, ...] | list[int]) -> tuple[int, ...]:
    """The free relative rates of a locked set, rotations first (component indices).

    The components ``tx..rz`` not in ``locked``; with the helical coupling locked its
    ``tz`` follows ``rz`` and is no freedom of its own.

    Parameters
    ----------
    locked : sequence of int, shape (n,)
        Locked component indices.

    Returns
    -------
    tuple of int
        Free rotations (3-5), then free translations (0-2), each in index order.
    """
    gone = set(int(c) for c in locked)
    if HELIX in gone:
        gone.add(2)
    free = [c for c in range(6) if c not in gone]
    return tuple([c for c in free if c >= 3] + [c for c in free if c < 3])


def rotation_row_axes(locked: tuple[int, ...] | list[int], component: int) -> tuple[int, int,
                                                                                  float]:
    """The position constraint of a locked rotation: ``g = sign · (R_p f_k) · (R_c f_j)``.

    ``f`` are the joint frame's columns at assembly, carried by the parent (``k``) and the
    child (``j``); the row (``dg/dt``) is ``sign · ((R_c f_j) × (R_p f_k)) · omega_r``, which
    is ``f_i · omega_r`` at assembly. The pairs follow Exudyn's ``ObjectJointGeneric`` for the
    number of locked rotations (``docs/conventions.md``, The joint rows).

    Parameters
    ----------
    locked : sequence of int
        The joint's locked components (its rotations decide the rule).
    component : int
        The locked rotation ``i`` (3, 4 or 5).

    Returns
    -------
    j : int
        Frame column carried by the child.
    k : int
        Frame column carried by the parent.
    sign : float
        ``±1``, the Levi-Civita sign ``ε_ijk``.
    """
    i = int(component) - 3
    rot = sorted(int(c) - 3 for c in locked if 3 <= int(c) <= 5)
    if i not in rot:
        raise ValueError(f"component {component} is not a locked rotation of {locked}")
    if len(rot) == 3:  # Exudyn: z_p·y_c, z_p·x_c, x_p·y_c
        j, k = ((1, 2), (0, 2), (1, 0))[i]
    elif len(rot) == 2:  # the free axis on the parent, the other locked one on the child
        k = 3 - sum(rot)
        j = 3 - i - k
    else:  # one locked: the free axes, the smaller on the parent, the larger on the child
        k, j = sorted({0, 1, 2} - {i})
    sign = float(np.sign(np.linalg.det(np.eye(3)[[i, j, k]])))
    return j, k, sign


KINDS: dict[str, JointKind] = {
    kind.name: kind
    for kind in (
        JointKind("revolute", ("tx", "ty", "tz", "rx", "ry"), driven="rz"),
        JointKind("prismatic", ("tx", "ty", "rx", "ry", "rz"), driven="tz"),
        JointKind("cylindrical", ("tx", "ty", "rx", "ry"), driven="rz"),
        JointKind("spherical", ("tx", "ty", "tz")),
        JointKind("universal", ("tx", "ty", "tz", "rz"), frame_rule="cross"),
        JointKind("helical", ("tx", "ty", "rx", "ry", "helix"), driven="rz",
                  special_row="helix"),
        JointKind("planar", ("tz", "rx", "ry")),
        JointKind("fixed", ("tx", "ty", "tz", "rx", "ry", "rz")),
    )
}
"""The joint kinds as records (besides them, :data:`GENERIC` and :data:`ROLLING`)."""

ROLLING = "rolling_disc"
"""The kind of a disc rolling without slip on a plane (module docstring, Rolling discs)."""

ROLLING_COMPONENTS: tuple[str, ...] = COMPONENTS[:3]
"""The components a rolling disc may lock: the contact point's relative velocity along the
plane's frame columns (``tx ty``: rolling without slip, ``tz``: contact)."""

ROLLING_DISC = JointKind(ROLLING, ROLLING_COMPONENTS, special_row="rolling")
"""The rolling disc's record (outside :data:`KINDS`: it names its own locked components)."""


def kind_record(kind: str) -> JointKind | None:
    """The record of a kind: :data:`KINDS`' or :data:`ROLLING_DISC`; None for a generic joint
    (or an unknown kind).

    Parameters
    ----------
    kind : str
        A joint kind.

    Returns
    -------
    JointKind or None
        The record.
    """
    return ROLLING_DISC if kind == ROLLING else KINDS.get(kind)


def chosen_components(kind: str) -> tuple[str, ...] | None:
    """The components a joint of ``kind`` chooses its locked set among, or None.

    Parameters
    ----------
    kind : str
        A joint kind.

    Returns
    -------
    tuple of str or None
        :data:`GENERIC_COMPONENTS` for a generic joint, :data:`ROLLING_COMPONENTS` for a
        rolling disc (default: all of them); None for a kind of the table (its record's
        locked set).
    """
    if kind == GENERIC:
        return GENERIC_COMPONENTS
    if kind == ROLLING:
        return ROLLING_COMPONENTS
    return None


def rolls(kind: str) -> bool:
    """Whether ``kind``'s translation rows are taken at a rolling contact point.

    Parameters
    ----------
    kind : str
        A joint kind.

    Returns
    -------
    bool
        True for :data:`ROLLING`.
    """
    record = kind_record(kind)
    return record is not None and record.special_row == "rolling"


def contact_point(centre: np.ndarray, disc_axis: np.ndarray, normal: np.ndarray,
                  radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The contact point of a disc on a plane, batched (Exudyn's ``ObjectJointRollingDisc``).

    With ``w1`` the disc axis and ``n`` the plane normal, ``w2 = normalize(w1 × n)`` is the
    rolling direction and ``w3 = w1 × w2`` the unit vector in the disc's plane pointing
    most against ``n``: the contact point is ``centre + radius · w3``, the disc's rim point
    lowest along ``n``.

    Parameters
    ----------
    centre : array-like, shape (..., 3)
        Disc centres [m].
    disc_axis : array-like, shape (..., 3)
        Unit disc axes, not parallel to ``normal``.
    normal : array-like, shape (..., 3)
        Unit plane normals.
    radius : float or array-like, shape (...)
        Disc radii [m].

    Returns
    -------
    point : ndarray, shape (..., 3)
        Contact points [m].
    w3 : ndarray, shape (..., 3)
        Unit vectors from the centre to the contact point.

    Raises
    ------
    MechanismError
        A disc axis parallel to the normal (no contact point).
    """
    w1 = np.asarray(disc_axis, dtype=float)
    n = np.asarray(normal, dtype=float)
    u = _cross3(w1, n)
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    if np.any(norm <= 1e-12):
        raise MechanismError("a disc axis parallel to its plane normal has no contact point")
    w3 = _cross3(w1, u / norm)
    return np.asarray(centre, dtype=float) + np.asarray(radius, dtype=float)[..., None] * w3, w3

LOCKED: dict[str, tuple[str, ...]] = {name: kind.locked for name, kind in KINDS.items()}
"""Locked components of each joint kind, in index order: the rows of a joint, in order."""

LOCKED_COMPONENTS: dict[str, tuple[int, ...]] = {
    name: kind.locked_components for name, kind in KINDS.items()
}
""":data:`LOCKED` as component indices."""

CONSTRAINT_COUNT: dict[str, int] = {name: len(kind.locked) for name, kind in KINDS.items()}
"""Number of scalar constraints each joint kind imposes on the relative twist."""

JOINT_KINDS: tuple[str, ...] = tuple(KINDS)
"""The joint kinds of the table (besides them, :data:`GENERIC` and :data:`ROLLING`)."""

DRIVEN_COMPONENT: dict[str, int] = {
    name: kind.driven_component for name, kind in KINDS.items() if kind.has_coordinate
}
"""Component index an input drive prescribes, for the kinds that can be driven."""


def match_locked(locked: set[int] | tuple[int, ...] | list[int]) -> tuple[str, int] | None:
    """The joint record whose locked set is ``locked`` in some frame axis, and that axis.

    A record's locked set is written for its axis along the frame's z column; here the
    frame's columns may be relabelled cyclically (right-handed), so that a generic joint
    locking ``tx tz rx rz`` of its frame is a cylindrical joint about its y column. The
    helical coupling is not matched (see :func:`helical_kind`).

    Parameters
    ----------
    locked : collection of int
        Locked components 0-5.

    Returns
    -------
    (str, int) or None
        The kind and the frame column its axis is (for ``frame_rule == "cross"``: the
        column of its locked rotation); None when no record matches (a generic joint).
    """
    want = {int(c) for c in locked}
    for kind in KINDS.values():
        if kind.special_row is not None:
            continue
        for k in (2, 0, 1):  # z first: the frame as given, where it matches
            perm = [(c + k + 1) % 3 for c in range(3)]  # record column c -> column perm[c]
            mapped = {perm[c] if c < 3 else 3 + perm[c - 3] for c in kind.locked_components}
            if mapped == want:
                return kind.name, k
    return None


def helical_kind(kind: str) -> str | None:
    """The kind that is ``kind`` plus the helical coupling (its screw), or None.

    Parameters
    ----------
    kind : str
        A kind whose locked set a helix may be added to.

    Returns
    -------
    str or None
        The record with the helical special row whose other locked components are
        ``kind``'s.
    """
    base = KINDS.get(kind)
    if base is None:
        return None
    for other in KINDS.values():
        if other.special_row == "helix" and tuple(
                c for c in other.locked_components if c != HELIX) == base.locked_components:
            return other.name
    return None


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


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over the last axis (3) by components: np.cross's own cost is 20 times this
    for one joint's frame (every joint is built through :func:`joint_frames`)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _frame_one(axis: list[float], axis2: np.ndarray | None) -> np.ndarray:
    """:func:`joint_frames` of one joint in Python floats: the same operations in the same
    order as the batched path (the same frame, bit for bit: tested), without numpy's
    per-call overhead (20 times the arithmetic on one 3-vector)."""
    a0, a1, a2 = axis
    norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if norm < 1e-12:
        raise MechanismError("axis: zero vector, a joint axis needs a direction")
    a0, a1, a2 = a0 / norm, a1 / norm, a2 / norm
    m = [abs(a0), abs(a1), abs(a2)]
    h = [0.0, 0.0, 0.0]
    h[m.index(min(m))] = 1.0  # argmin, first on ties
    h0, h1, h2 = h
    x0, x1, x2 = _cross_one(h0, h1, h2, a0, a1, a2)
    xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / xn, x1 / xn, x2 / xn
    y0, y1, y2 = _cross_one(a0, a1, a2, x0, x1, x2)
    z0, z1, z2 = a0, a1, a2
    if axis2 is not None:
        axis2 = check_vectors(axis2, "axis2", allow_inf=True, finite=False,
                              error=MechanismError).tolist()
    if axis2 is not None and all(map(math.isfinite, axis2)):
        b0, b1, b2 = axis2
        x0, x1, x2 = a0, a1, a2
        dot = b0 * x0 + b1 * x1 + b2 * x2
        y0, y1, y2 = b0 - x0 * dot, b1 - x1 * dot, b2 - x2 * dot
        yn = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
        if yn <= 1e-9 * math.sqrt(b0 * b0 + b1 * b1 + b2 * b2):
            raise MechanismError("axis2: parallel to axis (or zero); it must be across it")
        y0, y1, y2 = y0 / yn, y1 / yn, y2 / yn
        z0, z1, z2 = _cross_one(x0, x1, x2, y0, y1, y2)
    return np.array([[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]])


def _cross_one(a0: float, a1: float, a2: float, b0: float, b1: float,
               b2: float) -> tuple[float, float, float]:
    """``a × b`` of two 3-vectors given by components (as :func:`_cross3`)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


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
    if a.ndim == 1 and (axis2 is None or isinstance(axis2, np.ndarray) and axis2.ndim == 1):
        return _frame_one(a.tolist(), axis2)  # one joint (every Joint is built through this)
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise MechanismError("axis: zero vector, a joint axis needs a direction")
    a = a / norm
    helper = np.zeros_like(a)
    np.put_along_axis(helper, np.argmin(np.abs(a), axis=-1)[..., None], 1.0, axis=-1)
    x = _cross3(helper, a)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    frames = np.stack([x, _cross3(a, x), a], axis=-1)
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
            frames[use] = np.stack([xu, yu, _cross3(xu, yu)], axis=-1)
    return frames
