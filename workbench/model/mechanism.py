"""The mechanism description: bodies and joints (shapes in :mod:`workbench.model.shape`).

A :class:`Mechanism` is the single source of truth from which both the kinematic model
(:mod:`workbench.kinematics`) and the Exudyn model (:mod:`workbench.bridge`) are built.
Everything is given in the global frame of the *assembled configuration* (the pose the
builder put the mechanism in); lengths in metres, masses in kilograms, angles in radians.

The fixed frame is the body named ``"ground"``. It is implicit: a user never creates it,
it is not in :attr:`Mechanism.bodies`, and joints name it as ``parent`` (or ``child``).

Joint constraints
-----------------
Every joint constrains the relative twist of ``child`` with respect to ``parent``,
``omega_r = omega_child - omega_parent`` and ``v_r = v_child(P) - v_parent(P)`` (velocities of
the two bodies' points located at the joint point ``P``), all in global axes:

============  ===========  ==========================================================
kind          constraints  constrained relative motion (``a`` = ``axis``)
============  ===========  ==========================================================
revolute      5            ``v_r = 0`` (3), ``omega_r`` parallel to ``a`` (2)
prismatic     5            ``omega_r = 0`` (3), ``v_r`` parallel to ``a`` (2)
cylindrical   4            ``omega_r`` parallel to ``a`` (2), ``v_r`` parallel to ``a`` (2)
spherical     3            ``v_r = 0`` (3); ``axis`` unused (default z)
universal     4            ``v_r = 0`` (3), ``omega_r . (a x axis2) = 0`` (1)
helical       5            ``omega_r``, ``v_r`` parallel to ``a`` (4),
                           ``v_r . a = pitch * omega_r . a`` (1), ``pitch = lead / 2 pi``
planar        3            ``omega_r`` parallel to the normal ``a`` (2), ``v_r . a = 0`` (1)
fixed         6            ``omega_r = 0`` (3), ``v_r = 0`` (3)
generic       1-6          the components named in ``locked`` (``tx``: ``x . v_r = 0``,
                           ``rx``: ``x . omega_r = 0``, ...) in the frame ``orientation``
rolling_disc  1-3          the relative velocity of the disc's contact point along the
                           plane frame's ``x y`` (no slip, velocity level) and ``z``
                           (contact), those named in ``locked`` (default all); ``point``
                           the disc centre, ``a`` the plane normal, ``axis2`` the disc
                           axis, ``radius``
============  ===========  ==========================================================

The counts come from the joint table (:mod:`workbench.model.joints`: the components each
kind locks, their frame); :data:`CONSTRAINT_COUNT` is re-exported here. A universal joint's
``axis`` is fixed in the parent and its ``axis2`` in the child (a Cardan cross); they must be
perpendicular.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.checks import (
    check_real,
    check_unit_vector,
    check_vector,
    readonly_copy,
    triangle_sine_one,
)
from workbench.errors import MechanismError
from workbench.model.joints import (
    COMPONENTS,
    CONSTRAINT_COUNT,
    DRIVEN_COMPONENT,
    GENERIC,
    JOINT_KINDS,
    LOCKED,
    ROLLING,
    chosen_components,
    joint_frames,
)
from workbench.model.shape import (
    DEFAULT_DENSITY,
    MAX_COORDINATE,
    SHAPE_KINDS,
    Shape,
)

__all__ = [
    "GROUND",
    "MAX_BODIES",
    "MAX_COORDINATE",
    "MIN_POINT_SINE",
    "JOINT_KINDS",
    "CONSTRAINT_COUNT",
    "SHAPE_KINDS",
    "DEFAULT_DENSITY",
    "Shape",
    "Body",
    "Joint",
    "Mechanism",
]

GROUND = "ground"
"""Name of the implicit fixed body."""

MAX_BODIES = 100_000
"""Most moving bodies a mechanism may have (and joints: ``4 * MAX_BODIES``): a bound on
every request, documented so that a typo (``links=1e6``) is refused at once instead of
filling the memory (sizes: docs/description-format.md, section Limits). An open chain of
that many links is built and analysed (``workbench analyze chain --param links=100000
--pairs joined --mode 0``) in about 40 s and 1.2 GB on two cores
(``studies/benchmarks/big_chain.py``)."""

#: Largest mass [kg] and inertia entry [kg m²] a body may have (as the description format's
#: numbers): products and squares of them stay finite.
MAX_MASS_PROPERTY = 1e150

MIN_POINT_SINE = 1e-4
"""Smallest sine of an angle (dimensionless) of the triangle of a body's first three
characteristic points (its conditioning: the rotation about the triangle's long direction
is seen only through its short height) below which :class:`Body` refuses the points: 100
times the limit below which :func:`workbench.screw.axis_from_point_velocities` refuses
(``COLLINEAR_TOL``), headroom for the rest of the house (poses, accelerations). Rationale:
docs/conventions.md, section "Numerics of workbench.screw"."""


_PERPENDICULAR_ATOL = 1e-6


def _positive_definite_above(matrix: list[list[float]], shift: float) -> bool:
    """Whether the smallest eigenvalue of a symmetric 3 x 3 matrix exceeds ``shift``.

    That is whether ``matrix - shift I`` is positive definite, decided by its LDLᵀ
    factorisation (Sylvester: all three pivots positive), which is backward stable like an
    eigenvalue solver: both decide for a matrix within rounding (~1e-16 of its largest entry)
    of the given one, 1e4 times below a ``shift`` of 1e-12 of it.

    Parameters
    ----------
    matrix : list of 3 lists of 3 floats
        Symmetric, finite.
    shift : float
        The bound the eigenvalues must exceed.

    Returns
    -------
    bool
    """
    (a, b, c), (_, d, e), (_, _, f) = matrix
    d1 = a - shift
    if not d1 > 0.0:
        return False
    l21, l31 = b / d1, c / d1
    d2 = (d - shift) - l21 * b
    if not d2 > 0.0:
        return False
    l32 = (e - l31 * b) / d2
    d3 = (f - shift) - l31 * c - l32 * (e - l31 * b)
    return d3 > 0.0


def _input_range(value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise MechanismError(f"input_range must be (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise MechanismError(f"input_range must be finite with low < high, got {value!r}")
    return (lo, hi)


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body of the mechanism (a moving one; the ground is implicit).

    Mass properties default from ``shape`` filled with ``density``; explicit ``mass`` and
    ``inertia`` (and optionally ``center_of_mass``) override them. A body with neither a
    shape nor mass properties is a *kinematic* body: its ``mass`` and ``inertia`` are None
    (:attr:`has_mass_properties` is False), which the kinematic analysis and every screw
    axis of a recorded motion do not need; only what integrates motion
    (:func:`workbench.bridge.simulate`) or weighs it (energies) refuses it, naming the body.

    Attributes
    ----------
    name : str
        Unique name, not ``"ground"``.
    points : ndarray, shape (K, 3)
        K >= 3 characteristic points (the nodes of the kinematic method) in the assembled
        configuration [m]. The first three must not be (nearly) collinear: they are the
        points ``X_1, X_2, X_alpha`` of the paper's eq. 3, and the sine of their
        triangle's smallest angle must be at least :data:`MIN_POINT_SINE` (1e-4).
    mass : float or None
        Mass [kg], > 0 (None: a kinematic body).
    center_of_mass : ndarray, shape (3,)
        Centre of mass [m] (default: the shape's centroid, else the mean of ``points``); the
        body's reference point in a recorded motion, also for a kinematic body.
    inertia : ndarray, shape (3, 3), or None
        Inertia tensor about the centre of mass in global axes [kg m^2], symmetric positive
        definite (None: a kinematic body).
    shape : Shape or None
        Geometry for drawing and default mass properties.
    density : float
        Density used with ``shape`` [kg/m^3].

    Raises
    ------
    MechanismError
        Bad name, points (too few, non-finite, first three nearly collinear), no way to get
        mass properties, non-positive mass or an inertia that is not symmetric positive definite;
        the message names the body.
    """

    name: str
    points: np.ndarray
    mass: float | None = None
    center_of_mass: np.ndarray | None = None
    inertia: np.ndarray | None = None
    shape: Shape | None = None
    density: float = DEFAULT_DENSITY

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name:
            raise MechanismError(f"body name must be a non-empty string, got {name!r}")
        if name == GROUND:
            raise MechanismError(
                f"body {name!r}: 'ground' is the implicit fixed frame, not a moving body"
            )
        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            raise MechanismError(
                f"body {name!r}: points must be numbers of shape (K>=3, 3)"
            ) from None
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
            raise MechanismError(
                f"body {name!r}: points must have shape (K>=3, 3), got {pts.shape}"
            )
        # one reduction for both checks: the largest magnitude is NaN or inf unless finite
        if not float(np.abs(pts).max()) <= MAX_COORDINATE:
            if not np.all(np.isfinite(pts)):
                raise MechanismError(f"body {name!r}: points must be finite")
            raise MechanismError(
                f"body {name!r}: points must lie within ±{MAX_COORDINATE:g} m of the origin"
            )
        sine = triangle_sine_one(pts[:3])
        if not sine >= MIN_POINT_SINE:
            raise MechanismError(
                f"body {name!r}: the first three characteristic points are (nearly) "
                f"collinear: the smallest angle of their triangle has sine {sine:.3g} < "
                f"{MIN_POINT_SINE:g} (MIN_POINT_SINE), too thin to give its screw axis"
            )
        object.__setattr__(self, "points", readonly_copy(pts))
        if self.shape is not None and not isinstance(self.shape, Shape):
            raise MechanismError(f"body {name!r}: shape must be a Shape, got {self.shape!r}")

        mass, com, inertia = self.mass, self.center_of_mass, self.inertia
        density = check_real(self.density, f"body {name!r}: density", positive=True,
                             error=MechanismError)
        object.__setattr__(self, "density", density)
        if mass is not None:
            mass = check_real(mass, f"body {name!r}: mass", error=MechanismError)
        if mass is None and inertia is None and self.shape is None:  # a kinematic body
            com = pts.mean(axis=0) if com is None else com
            com = check_vector(com, f"body {name!r}: center_of_mass", error=MechanismError)
            object.__setattr__(self, "center_of_mass", readonly_copy(com))
            return
        if mass is None or inertia is None:
            if self.shape is None:
                raise MechanismError(
                    f"body {name!r}: give both mass and inertia (or a shape), or neither "
                    "for a kinematic body"
                )
            try:
                s_mass, s_com, s_inertia = self.shape.inertia(self.density)
            except MechanismError as exc:
                raise MechanismError(f"body {name!r}: {exc}") from exc
            mass = s_mass if mass is None else mass
            inertia = s_inertia if inertia is None else inertia
            com = s_com if com is None else com
        if com is None:
            com = self.shape.centroid() if self.shape is not None else pts.mean(axis=0)
        mass = float(mass)
        if not (mass > 0 and math.isfinite(mass)):
            raise MechanismError(f"body {name!r}: mass must be positive, got {mass!r}")
        com = check_vector(com, f"body {name!r}: center_of_mass", error=MechanismError)
        try:
            inertia = np.asarray(inertia, dtype=float)
        except (TypeError, ValueError):
            raise MechanismError(f"body {name!r}: inertia must be a finite (3, 3) matrix") from None
        if inertia.shape != (3, 3):
            raise MechanismError(f"body {name!r}: inertia must be a finite (3, 3) matrix")
        # nine numbers: the checks in Python floats (numpy's per-call overhead on a 3 x 3
        # matrix, an eigvalsh above all, is 20 times the arithmetic)
        rows = inertia.tolist()
        entries = rows[0] + rows[1] + rows[2]
        if not all(map(math.isfinite, entries)):
            raise MechanismError(f"body {name!r}: inertia must be a finite (3, 3) matrix")
        scale = max(max(map(abs, entries)), 1e-300)
        if scale > MAX_MASS_PROPERTY or mass > MAX_MASS_PROPERTY:
            raise MechanismError(
                f"body {name!r}: mass or inertia beyond ±{MAX_MASS_PROPERTY:g} (in SI units; "
                "products of such values overflow)")
        if max(abs(rows[i][j] - rows[j][i]) for i in range(3) for j in range(3)) > 1e-10 * scale:
            raise MechanismError(f"body {name!r}: inertia must be symmetric")
        sym = [[0.5 * rows[i][j] + 0.5 * rows[j][i] for j in range(3)] for i in range(3)]
        if not _positive_definite_above(sym, 1e-12 * scale):
            raise MechanismError(f"body {name!r}: inertia must be positive definite")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "center_of_mass", readonly_copy(com))
        object.__setattr__(self, "inertia", readonly_copy(sym))

    @property
    def has_mass_properties(self) -> bool:
        """Whether the body has a mass and an inertia (False: a kinematic body)."""
        return self.mass is not None

    def require_mass_properties(self, purpose: str) -> None:
        """Raise MechanismError naming this body if it has no mass properties.

        Parameters
        ----------
        purpose : str
            What needs them, for the message (e.g. ``"simulate integrates motion"``).
        """
        if self.mass is None:
            raise MechanismError(
                f"body {self.name!r} has no mass properties (give it a shape, or mass and "
                f"inertia): {purpose} and needs them"
            )

    @property
    def n_points(self) -> int:
        """Number K of characteristic points."""
        return int(self.points.shape[0])


@dataclass(frozen=True, eq=False)
class Joint:
    """A joint between two bodies (see the module docstring for each kind's constraints).

    Attributes
    ----------
    name : str
        Unique name among the joints.
    kind : str
        One of :data:`JOINT_KINDS`.
    parent, child : str
        Names of the two bodies (either may be ``"ground"``); the constraint acts on the
        motion of ``child`` relative to ``parent``.
    point : ndarray, shape (3,)
        Joint point [m] (revolute/helical/cylindrical: a point of the axis; spherical and
        universal: the centre; prismatic/planar/fixed: a reference point).
    axis : ndarray, shape (3,)
        Unit joint axis (normalised on construction): rotation axis, slide direction,
        planar: the plane normal; spherical and fixed: unused, default z.
    axis2 : ndarray, shape (3,), or None
        Universal joint: the child's axis, perpendicular to ``axis`` (unit); rolling disc:
        the disc's axis (unit, not parallel to ``axis``, the plane normal).
    lead : float or None
        Helical joint only: advance per turn [m/turn], finite and non-zero (positive:
        right-handed). The pitch per radian is ``lead / (2 pi)``.
    locked : tuple of str
        The locked components, labels of :data:`~workbench.model.joints.COMPONENTS` in index
        order. Given only for a ``"generic"`` joint (some of ``tx ty tz rx ry rz``, at least
        one); for the other kinds it is filled in from the joint table.
    orientation : ndarray, shape (3, 3), or None
        Generic joint only: its frame at assembly, global_from_joint (columns x, y, z; a
        rotation matrix), e.g. Exudyn's ``rotationMatrixAxes``. Default: the table's frame
        convention from ``axis``; given, ``axis`` is its z column.
    radius : float or None
        Rolling disc only: the disc's radius [m], finite and positive (its ``point`` is the
        disc's centre, ``locked`` some of ``tx ty tz``, default all).

    Raises
    ------
    MechanismError
        Unknown kind, empty name, parent == child, zero or non-finite point/axis, helical
        without a finite non-zero lead, universal without a perpendicular ``axis2``, a
        generic joint without valid ``locked`` components or with an ``orientation`` that is
        no rotation matrix; the message names the joint.
    """

    name: str
    kind: str
    parent: str
    child: str
    point: np.ndarray
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    lead: float | None = None
    locked: tuple[str, ...] | None = None
    orientation: np.ndarray | None = None
    radius: float | None = None

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name:
            raise MechanismError(f"joint name must be a non-empty string, got {name!r}")
        if self.kind not in CONSTRAINT_COUNT and self.kind not in (GENERIC, ROLLING):
            raise MechanismError(
                f"joint {name!r}: unknown kind {self.kind!r}; expected one of "
                f"{JOINT_KINDS + (GENERIC, ROLLING)}"
            )
        self._check_locked()
        object.__setattr__(self, "_locked_components",  # asked for per row: found once
                           tuple(COMPONENTS.index(label) for label in self.locked))
        for role in ("parent", "child"):
            value = getattr(self, role)
            if not isinstance(value, str) or not value:
                raise MechanismError(f"joint {name!r}: {role} must be a body name, got {value!r}")
        if self.parent == self.child:
            raise MechanismError(
                f"joint {name!r}: parent and child are the same body {self.parent!r}"
            )
        point = check_vector(self.point, f"joint {name!r}: point", error=MechanismError)
        if max(map(abs, point.tolist())) > MAX_COORDINATE:  # finite: checked
            raise MechanismError(
                f"joint {name!r}: point must lie within ±{MAX_COORDINATE:g} m of the origin"
            )
        object.__setattr__(self, "point", readonly_copy(point))
        orientation = self._check_orientation()
        axis = (0.0, 0.0, 1.0) if self.axis is None else self.axis
        if orientation is not None:
            axis = orientation[:, 2]
        elif self.axis is None and self.kind not in ("spherical", "fixed", GENERIC):
            raise MechanismError(f"joint {name!r}: a {self.kind} joint needs an axis")
        axis = check_unit_vector(axis, f"joint {name!r}: axis", error=MechanismError)
        object.__setattr__(self, "axis", readonly_copy(axis))
        if self.kind == "universal":
            if self.axis2 is None:
                raise MechanismError(f"joint {name!r}: a universal joint needs axis2")
            axis2 = check_unit_vector(self.axis2, f"joint {name!r}: axis2", error=MechanismError)
            if abs(float(axis2 @ self.axis)) > _PERPENDICULAR_ATOL:
                raise MechanismError(
                    f"joint {name!r}: axis2 must be perpendicular to axis "
                    f"(cosine {float(axis2 @ self.axis):.3g})"
                )
            object.__setattr__(self, "axis2", readonly_copy(axis2))
        elif self.kind == ROLLING:
            self._check_disc()
        elif self.axis2 is not None:
            raise MechanismError(
                f"joint {name!r}: axis2 is only for universal joints and rolling discs, not "
                f"{self.kind}"
            )
        if self.kind != ROLLING and self.radius is not None:
            raise MechanismError(
                f"joint {name!r}: radius is only for rolling discs, not {self.kind}")
        if orientation is not None:
            frame = orientation.copy()
        else:  # read-only, computed once
            frame = joint_frames(self.axis, self.axis2 if self.kind == "universal" else None)
        frame.setflags(write=False)
        object.__setattr__(self, "_frame", frame)
        if self.kind == "helical":
            if self.lead is None:
                raise MechanismError(
                    f"joint {name!r}: a helical joint needs a finite non-zero lead, got None"
                )
            lead = check_real(self.lead, f"joint {name!r}: lead", nonzero=True,
                              error=MechanismError)
            object.__setattr__(self, "lead", lead)
        elif self.lead is not None:
            lead = check_real(self.lead, f"joint {name!r}: lead", error=MechanismError)
            object.__setattr__(self, "lead", lead)

    def _check_disc(self) -> None:
        name = self.name
        if self.child == GROUND:
            raise MechanismError(f"joint {name!r}: the rolling disc (child) must be a body, "
                                 "not the ground")
        if self.axis2 is None:
            raise MechanismError(f"joint {name!r}: a rolling disc needs axis2, the disc's axis")
        axis2 = check_unit_vector(self.axis2, f"joint {name!r}: axis2", error=MechanismError)
        if abs(float(axis2 @ self.axis)) > 1 - 1e-9:
            raise MechanismError(
                f"joint {name!r}: the disc's axis2 is parallel to the plane normal axis (no "
                "contact point)")
        object.__setattr__(self, "axis2", readonly_copy(axis2))
        if self.radius is None:
            raise MechanismError(f"joint {name!r}: a rolling disc needs a radius")
        radius = check_real(self.radius, f"joint {name!r}: radius", error=MechanismError)
        if not 0 < radius <= MAX_COORDINATE:
            raise MechanismError(f"joint {name!r}: radius must be positive and at most "
                                 f"{MAX_COORDINATE:g} m, got {radius!r}")
        object.__setattr__(self, "radius", radius)

    def _check_locked(self) -> None:
        name = self.name
        choice = chosen_components(self.kind)
        if self.kind == ROLLING and self.locked is None:
            object.__setattr__(self, "locked", choice)
        if choice is None:
            given = self.locked
            same = isinstance(given, (list, tuple)) and tuple(given) == LOCKED[self.kind]
            if given is not None and not same:
                raise MechanismError(
                    f"joint {name!r}: locked is given only for a generic joint (a {self.kind} "
                    f"joint locks {' '.join(LOCKED[self.kind])})"
                )
            object.__setattr__(self, "locked", LOCKED[self.kind])
            return
        labels = self.locked
        if isinstance(labels, str) or labels is None:
            raise MechanismError(
                f"joint {name!r}: a {self.kind} joint needs locked, a list of components among "
                f"{' '.join(choice)}, got {labels!r}"
            )
        try:
            labels = tuple(labels)
        except TypeError:
            raise MechanismError(f"joint {name!r}: locked must be a list of labels") from None
        bad = [lab for lab in labels if lab not in choice]
        if bad or not labels or len(set(labels)) != len(labels):
            raise MechanismError(
                f"joint {name!r}: locked must name distinct components among "
                f"{' '.join(choice)}, got {list(labels)!r}"
            )
        object.__setattr__(self, "locked", tuple(sorted(labels, key=COMPONENTS.index)))

    def _check_orientation(self) -> np.ndarray | None:
        name = self.name
        if self.orientation is None:
            if self.kind == GENERIC and self.axis is None:  # locked in global axes
                object.__setattr__(self, "orientation", readonly_copy(np.eye(3)))
                return np.eye(3)
            return None
        if self.kind != GENERIC:
            raise MechanismError(
                f"joint {name!r}: orientation is only for generic joints (a {self.kind} "
                "joint's frame follows from its axis)"
            )
        rot = np.asarray(self.orientation, dtype=float)
        if rot.shape != (3, 3) or not np.all(np.isfinite(rot)):
            raise MechanismError(
                f"joint {name!r}: orientation: expected a finite (3, 3) rotation matrix, "
                f"got shape {rot.shape}"
            )
        if (float(np.abs(rot.T @ rot - np.eye(3)).max()) > 1e-9
                or float(np.linalg.det(rot)) <= 0):
            raise MechanismError(
                f"joint {name!r}: orientation is not a rotation matrix (orthonormal, det +1)"
            )
        if self.axis is not None:
            axis = check_unit_vector(self.axis, f"joint {name!r}: axis", error=MechanismError)
            if float(axis @ rot[:, 2]) < 1 - 1e-9:
                raise MechanismError(
                    f"joint {name!r}: axis differs from the z column of orientation"
                )
        # polish to orthonormal to rounding (the rows are then exact unit vectors)
        u, _, vt = np.linalg.svd(rot)
        rot = u @ vt
        object.__setattr__(self, "orientation", readonly_copy(rot))
        return rot

    @property
    def n_constraints(self) -> int:
        """Number of scalar constraints of this joint (its locked components)."""
        return len(self.locked)

    @property
    def locked_components(self) -> tuple[int, ...]:
        """Indices (into :data:`~workbench.model.joints.COMPONENTS`) of :attr:`locked`."""
        return self._locked_components

    @property
    def driven_component(self) -> int | None:
        """The component an input drive prescribes, or None if this joint cannot be driven.

        The joint table's (:data:`~workbench.model.joints.DRIVEN_COMPONENT`); a generic
        joint: its free component when exactly one is free.
        """
        if self.kind == GENERIC:
            free = [c for c in range(6) if COMPONENTS[c] not in self.locked]
            return free[0] if len(free) == 1 else None
        return DRIVEN_COMPONENT.get(self.kind)

    @property
    def frame(self) -> np.ndarray:
        """Joint frame at assembly, global_from_joint, shape (3, 3) (the joint table's)."""
        return self._frame

    @property
    def pitch(self) -> float:
        """Helical pitch per radian ``lead / (2 pi)`` [m/rad]; 0 for other kinds."""
        return float(self.lead) / (2 * math.pi) if self.kind == "helical" else 0.0

    @property
    def bodies(self) -> tuple[str, str]:
        """``(parent, child)``."""
        return (self.parent, self.child)


class Mechanism:
    """A mechanism: moving bodies and the joints between them and the implicit ground.

    Parameters
    ----------
    bodies : iterable of Body
        The moving bodies, in order (node order of the kinematic analysis).
    joints : iterable of Joint
        The joints; ``"ground"`` may appear as parent or child.
    input : str or None
        Name of the designated input joint (whose coordinate drives the mechanism).
    name : str
        Name of the mechanism (e.g. the builder's registry name).
    parameters : mapping or None
        The builder parameters it was assembled with (copied).
    input_range : tuple of float or None
        Admissible range ``(low, high)`` of the input coordinate [rad or m], as the builder
        knows it (e.g. the door's opening angle ``(0, π/2)``); simulations derive their
        default stroke from it.
    input_value : float or None
        Value of the input coordinate in the assembled configuration.
    allow_free : bool, default False
        Accept bodies connected to nothing (a free body: six freedoms each).

    Raises
    ------
    MechanismError
        Duplicate body or joint names, a joint naming an unknown body, a body not reachable
        from the ground through joints (unless ``allow_free``), ``input`` naming no joint, or
        an input value outside its range (the message names the culprit). Per-body and
        per-joint checks happen in :class:`Body` and :class:`Joint`.
    """

    def __init__(
        self,
        bodies: Iterable[Body],
        joints: Iterable[Joint],
        *,
        input: str | None = None,
        name: str = "",
        parameters: Mapping[str, Any] | None = None,
        input_range: tuple[float, float] | None = None,
        input_value: float | None = None,
        allow_free: bool = False,
    ) -> None:
        #: quantities other modules derive from this (immutable) mechanism, kept on first
        #: use (e.g. the independent constraint rows at assembly)
        self._derived: dict[Any, Any] = {}
        self._allow_free = bool(allow_free)
        self._input_range = None if input_range is None else _input_range(input_range)
        self._input_value = (None if input_value is None else
                             check_real(input_value, "input_value", error=MechanismError))
        if self._input_range is not None and self._input_value is not None:
            lo, hi = self._input_range
            if not lo - 1e-12 <= self._input_value <= hi + 1e-12:
                raise MechanismError(
                    f"input_value {self._input_value!r} outside input_range {self._input_range}"
                )
        for label, kind, items in (("bodies", "Body", bodies), ("joints", "Joint", joints)):
            if isinstance(items, (str, bytes, Mapping)) or not isinstance(items, Iterable):
                raise MechanismError(
                    f"{label} must be a list of {kind} objects, got {type(items).__name__}"
                )
        self._bodies: tuple[Body, ...] = tuple(bodies)
        self._joints: tuple[Joint, ...] = tuple(joints)
        if len(self._bodies) > MAX_BODIES or len(self._joints) > 4 * MAX_BODIES:
            raise MechanismError(
                f"{len(self._bodies)} bodies and {len(self._joints)} joints: more than a "
                f"mechanism may have (MAX_BODIES = {MAX_BODIES}, joints 4 * MAX_BODIES)"
            )
        if input is not None and not isinstance(input, str):
            raise MechanismError(f"input must be a joint name, got {input!r}")
        self._input = input
        if not isinstance(name, str):
            raise MechanismError(f"name must be a string, got {name!r}")
        self._name = name
        if parameters is not None and not isinstance(parameters, Mapping):
            raise MechanismError(f"parameters must be a mapping, got {type(parameters).__name__}")
        self._parameters: dict[str, Any] = dict(parameters or {})
        self._validate()

    def _validate(self) -> None:
        body_index: dict[str, int] = {}
        for i, body in enumerate(self._bodies):
            if not isinstance(body, Body):
                raise MechanismError(f"bodies[{i}] must be a Body, got {type(body).__name__}")
            if body.name in body_index:
                raise MechanismError(f"duplicate body name {body.name!r}")
            body_index[body.name] = i
        joint_index: dict[str, int] = {}
        for i, joint in enumerate(self._joints):
            if not isinstance(joint, Joint):
                raise MechanismError(f"joints[{i}] must be a Joint, got {type(joint).__name__}")
            if joint.name in joint_index:
                raise MechanismError(f"duplicate joint name {joint.name!r}")
            joint_index[joint.name] = i
            for role in ("parent", "child"):
                other = getattr(joint, role)
                if other != GROUND and other not in body_index:
                    raise MechanismError(f"joint {joint.name!r}: unknown {role} body {other!r}")
        if self._input is not None and self._input not in joint_index:
            raise MechanismError(f"input {self._input!r} names no joint")
        self._body_index = body_index
        self._joint_index = joint_index
        self._body_names = tuple(body_index)
        self._joint_names = tuple(joint_index)
        # reachability from the ground
        neighbours: dict[str, list[str]] = {GROUND: []}
        for body in self._bodies:
            neighbours[body.name] = []
        for joint in self._joints:
            neighbours[joint.parent].append(joint.child)
            neighbours[joint.child].append(joint.parent)
        seen = {GROUND}
        queue = deque([GROUND])
        while queue:
            for other in neighbours[queue.popleft()]:
                if other not in seen:
                    seen.add(other)
                    queue.append(other)
        for body in self._bodies:
            if body.name not in seen and not self._allow_free:
                raise MechanismError(
                    f"body {body.name!r} is not connected to the ground through joints"
                )

    # -- access -------------------------------------------------------------------------
    @property
    def bodies(self) -> tuple[Body, ...]:
        """The moving bodies in order (the ground is not among them)."""
        return self._bodies

    @property
    def joints(self) -> tuple[Joint, ...]:
        """The joints in order."""
        return self._joints

    @property
    def body_names(self) -> tuple[str, ...]:
        """Names of the moving bodies, in order."""
        return self._body_names  # built once (per-step callers)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints, in order."""
        return self._joint_names

    @property
    def input(self) -> str | None:
        """Name of the designated input joint, or None."""
        return self._input

    @property
    def name(self) -> str:
        """Name of the mechanism."""
        return self._name

    @property
    def parameters(self) -> dict[str, Any]:
        """The builder parameters (a copy)."""
        return dict(self._parameters)

    @property
    def input_range(self) -> tuple[float, float] | None:
        """Admissible range of the input coordinate, or None."""
        return self._input_range

    @property
    def input_value(self) -> float | None:
        """Input coordinate in the assembled configuration, or None."""
        return self._input_value

    @property
    def allow_free(self) -> bool:
        """Whether bodies connected to nothing are accepted."""
        return self._allow_free

    def body(self, name: str) -> Body:
        """The moving body called ``name``.

        Parameters
        ----------
        name : str
            Body name (not ``"ground"``: the ground is no Body).

        Returns
        -------
        Body
            The body.

        Raises
        ------
        MechanismError
            No such body (names it).
        """
        try:
            return self._bodies[self._body_index[name]]
        except KeyError:
            raise MechanismError(f"no body named {name!r}") from None

    def derived(self, key: Any, compute: Any) -> Any:
        """A quantity derived from this (immutable) mechanism, computed once on first use.

        Parameters
        ----------
        key : hashable
            Names the quantity (e.g. ``("mode_row_indices", True)``).
        compute : callable
            ``compute() -> value``, called only the first time.

        Returns
        -------
        object
            The value (the same object at every later call).
        """
        if key not in self._derived:
            self._derived[key] = compute()
        return self._derived[key]

    def joint(self, name: str) -> Joint:
        """The joint called ``name``.

        Parameters
        ----------
        name : str
            Joint name.

        Returns
        -------
        Joint
            The joint.

        Raises
        ------
        MechanismError
            No such joint (names it).
        """
        return self._joints[self.joint_index(name)]

    def body_index(self, name: str) -> int:
        """Position of the moving body ``name`` in :attr:`bodies`.

        Parameters
        ----------
        name : str
            Body name.

        Returns
        -------
        int
            Index into :attr:`bodies` (MechanismError if there is no such body).
        """
        try:
            return self._body_index[name]
        except (KeyError, TypeError):
            names = self.body_names
            shown = ", ".join(names[:10]) + (f", ... ({len(names)} bodies)" if len(names) > 10
                                             else "")
            raise MechanismError(f"no body named {name!r}; bodies: {shown or 'none'}") from None

    def joint_index(self, name: str) -> int:
        """Position of the joint ``name`` in :attr:`joints`.

        Parameters
        ----------
        name : str
            Joint name.

        Returns
        -------
        int
            Index into :attr:`joints` (MechanismError if there is no such joint).
        """
        try:
            return self._joint_index[name]
        except KeyError:
            raise MechanismError(f"no joint named {name!r}") from None

    def joints_of(self, body: str) -> tuple[Joint, ...]:
        """The joints that have ``body`` as parent or child.

        Parameters
        ----------
        body : str
            A moving body's name or ``"ground"``.

        Returns
        -------
        tuple of Joint
            In joint order.
        """
        return tuple(j for j in self._joints if body in (j.parent, j.child))

    @property
    def grubler(self) -> int:
        """Spatial Grübler–Kutzbach count ``6 B - sum of joint constraints`` (joint table).

        A count, not the mobility: the mobility is the rank-based one of the kinematic
        analysis (:func:`workbench.kinematics.analyze`), ``mobility = grubler + redundant``.
        """
        return 6 * len(self._bodies) - sum(j.n_constraints for j in self._joints)

    def renamed(self, name: str, parameters: Mapping[str, Any] | None = None) -> Mechanism:
        """A copy with another name and parameters (bodies and joints shared, not re-checked).

        Parameters
        ----------
        name : str
            New name.
        parameters : mapping or None
            New builder parameters (None: keep the current ones).

        Returns
        -------
        Mechanism
            The renamed copy.
        """
        copy = object.__new__(type(self))
        copy.__dict__.update(self.__dict__)
        copy._name = str(name)
        if parameters is not None:
            copy._parameters = dict(parameters)
        return copy

    def __repr__(self) -> str:
        return (
            f"Mechanism(name={self._name!r}, bodies={len(self._bodies)}, "
            f"joints={len(self._joints)}, input={self._input!r})"
        )
