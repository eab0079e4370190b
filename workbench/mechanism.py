"""The mechanism description: bodies, joints and shapes, independent of any simulator.

A :class:`Mechanism` is the single source of truth from which both the kinematic model
(:mod:`workbench.kinematics`) and the Exudyn model (:mod:`workbench.simulate`) are built.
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
============  ===========  ==========================================================

See :data:`CONSTRAINT_COUNT`. A universal joint's ``axis`` is fixed in the parent and its
``axis2`` in the child (a Cardan cross); they must be perpendicular.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import MechanismError

__all__ = [
    "GROUND",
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

CONSTRAINT_COUNT: dict[str, int] = {
    "revolute": 5,
    "prismatic": 5,
    "cylindrical": 4,
    "spherical": 3,
    "universal": 4,
    "helical": 5,
    "planar": 3,
    "fixed": 6,
}
"""Number of scalar velocity constraints each joint kind imposes on the relative twist."""

JOINT_KINDS: tuple[str, ...] = tuple(CONSTRAINT_COUNT)
"""The supported joint kinds."""

SHAPE_KINDS: tuple[str, ...] = ("polygon", "box", "cylinder", "sphere")
"""The supported shape kinds."""

DEFAULT_DENSITY = 1000.0
"""Default density of a body made from its shape [kg/m^3] (water; plates too: per volume)."""

_COLLINEAR_RTOL = 1e-9
_PERPENDICULAR_ATOL = 1e-6


def _vector(value: Any, what: str, length: int = 3) -> np.ndarray:
    """Return ``value`` as a finite float vector of ``length`` or raise naming ``what``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise MechanismError(f"{what} must be a vector of {length} numbers, got {value!r}") from exc
    if array.shape != (length,):
        raise MechanismError(f"{what} must have shape ({length},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise MechanismError(f"{what} must be finite, got {array.tolist()}")
    return array


def _unit(value: Any, what: str) -> np.ndarray:
    """Return ``value`` normalised to unit length or raise naming ``what`` if it is zero."""
    array = _vector(value, what)
    norm = float(np.linalg.norm(array))
    if norm < 1e-12:
        raise MechanismError(f"{what} must be non-zero, got {array.tolist()}")
    return array / norm


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _input_range(value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise MechanismError(f"input_range must be (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise MechanismError(f"input_range must be finite with low < high, got {value!r}")
    return (lo, hi)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of vectors (..., 3) (faster than np.cross for small arrays)."""
    if a.ndim == 1 and b.ndim == 1:
        a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
        b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _polygon_frame(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (origin (3,), frame (3,3) with rows e1, e2, n) of a planar polygon."""
    origin = vertices.mean(axis=0)
    centred = vertices - origin
    # Newell's method: robust normal of a (possibly non-convex) planar polygon.
    rolled = np.concatenate([centred[1:], centred[:1]])
    normal = _cross(centred, rolled).sum(axis=0)
    norm = math.sqrt(float(normal @ normal))
    if norm < 1e-14 * max(1.0, float(np.abs(centred).max()) ** 2):
        raise MechanismError("polygon shape has zero area (collinear vertices)")
    normal = normal / norm
    e1 = centred[np.argmax(np.einsum("ij,ij->i", centred, centred))]
    e1 = e1 - normal * (e1 @ normal)
    e1 = e1 / math.sqrt(float(e1 @ e1))
    e2 = _cross(normal, e1)
    return origin, np.array([e1, e2, normal])


@dataclass(frozen=True, eq=False)
class Shape:
    """Geometry of a body for drawing and for default mass properties (global frame).

    Create shapes with the class methods :meth:`polygon`, :meth:`box`, :meth:`cylinder` and
    :meth:`sphere`; only the fields of the chosen ``kind`` are set (the others are None).

    Attributes
    ----------
    kind : str
        One of :data:`SHAPE_KINDS`.
    vertices : ndarray, shape (P, 3), or None
        Polygon: the corners in order, in one plane (a plate of ``thickness``, centred on
        that plane).
    thickness : float or None
        Polygon: plate thickness [m].
    centre : ndarray, shape (3,), or None
        Box and sphere: the centre [m].
    rotation : ndarray, shape (3, 3), or None
        Box: global_from_box rotation; its columns are the box's edge directions.
    size : ndarray, shape (3,), or None
        Box: edge lengths along the columns of ``rotation`` [m].
    start, end : ndarray, shape (3,), or None
        Cylinder: centres of the two end faces [m].
    radius : float or None
        Cylinder and sphere: radius [m].
    """

    kind: str
    vertices: np.ndarray | None = None
    thickness: float | None = None
    centre: np.ndarray | None = None
    rotation: np.ndarray | None = None
    size: np.ndarray | None = None
    start: np.ndarray | None = None
    end: np.ndarray | None = None
    radius: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in SHAPE_KINDS:
            raise MechanismError(f"unknown shape kind {self.kind!r}; expected one of {SHAPE_KINDS}")

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def polygon(cls, vertices: Any, thickness: float) -> Shape:
        """A planar plate.

        Parameters
        ----------
        vertices : array_like, shape (P, 3)
            P >= 3 corners in order, all in one plane [m].
        thickness : float
            Plate thickness [m], > 0.

        Returns
        -------
        Shape
            A ``"polygon"`` shape.
        """
        verts = np.asarray(vertices, dtype=float)
        if verts.ndim != 2 or verts.shape[1] != 3 or verts.shape[0] < 3:
            raise MechanismError(f"polygon vertices must have shape (P>=3, 3), got {verts.shape}")
        if not np.all(np.isfinite(verts)):
            raise MechanismError("polygon vertices must be finite")
        if not (thickness > 0 and math.isfinite(thickness)):
            raise MechanismError(f"polygon thickness must be positive, got {thickness!r}")
        origin, frame = _polygon_frame(verts)
        offplane = np.abs((verts - origin) @ frame[2]).max()
        if offplane > 1e-9 * max(1.0, float(np.ptp(verts, axis=0).max())):
            raise MechanismError(f"polygon vertices are not planar (off by {offplane:.3g} m)")
        shape = cls("polygon", vertices=_readonly(verts), thickness=float(thickness))
        object.__setattr__(shape, "_moments", shape._compute_polygon_moments(origin, frame))
        return shape

    @classmethod
    def box(cls, centre: Any, size: Any, rotation: Any = None) -> Shape:
        """A rectangular box.

        Parameters
        ----------
        centre : array_like, shape (3,)
            Centre [m].
        size : array_like, shape (3,)
            Edge lengths [m], all > 0, along the columns of ``rotation``.
        rotation : array_like, shape (3, 3), optional
            global_from_box rotation matrix; identity by default.

        Returns
        -------
        Shape
            A ``"box"`` shape.
        """
        c = _vector(centre, "box centre")
        s = _vector(size, "box size")
        if np.any(s <= 0):
            raise MechanismError(f"box size must be positive, got {s.tolist()}")
        r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        if (
            r.shape != (3, 3)
            or not np.allclose(r.T @ r, np.eye(3), atol=1e-9)
            or (np.linalg.det(r) < 0)
        ):
            raise MechanismError("box rotation must be a proper rotation matrix (3, 3)")
        return cls("box", centre=_readonly(c), size=_readonly(s), rotation=_readonly(r))

    @classmethod
    def cylinder(cls, start: Any, end: Any, radius: float) -> Shape:
        """A solid circular cylinder (e.g. a rod between two joints).

        Parameters
        ----------
        start, end : array_like, shape (3,)
            Centres of the end faces [m], distinct.
        radius : float
            Radius [m], > 0.

        Returns
        -------
        Shape
            A ``"cylinder"`` shape.
        """
        a = _vector(start, "cylinder start")
        b = _vector(end, "cylinder end")
        if np.linalg.norm(b - a) < 1e-12:
            raise MechanismError("cylinder start and end must differ")
        if not (radius > 0 and math.isfinite(radius)):
            raise MechanismError(f"cylinder radius must be positive, got {radius!r}")
        return cls("cylinder", start=_readonly(a), end=_readonly(b), radius=float(radius))

    @classmethod
    def sphere(cls, centre: Any, radius: float) -> Shape:
        """A solid sphere.

        Parameters
        ----------
        centre : array_like, shape (3,)
            Centre [m].
        radius : float
            Radius [m], > 0.

        Returns
        -------
        Shape
            A ``"sphere"`` shape.
        """
        c = _vector(centre, "sphere centre")
        if not (radius > 0 and math.isfinite(radius)):
            raise MechanismError(f"sphere radius must be positive, got {radius!r}")
        return cls("sphere", centre=_readonly(c), radius=float(radius))

    # -- geometry and mass properties -----------------------------------------------------
    def volume(self) -> float:
        """Volume [m^3] (polygon: area x thickness).

        Returns
        -------
        float
            The volume.
        """
        if self.kind == "polygon":
            return self.area() * float(self.thickness)
        if self.kind == "box":
            return float(np.prod(self.size))
        if self.kind == "cylinder":
            return math.pi * self.radius**2 * float(np.linalg.norm(self.end - self.start))
        return 4.0 / 3.0 * math.pi * self.radius**3

    def area(self) -> float:
        """Area of a polygon's face [m^2] (other kinds: surface area).

        Returns
        -------
        float
            The area.
        """
        if self.kind == "polygon":
            return self._polygon_moments()[0]
        if self.kind == "box":
            a, b, c = self.size
            return float(2 * (a * b + b * c + a * c))
        if self.kind == "cylinder":
            length = float(np.linalg.norm(self.end - self.start))
            return 2 * math.pi * self.radius * (self.radius + length)
        return 4 * math.pi * self.radius**2

    def centroid(self) -> np.ndarray:
        """Centre of volume [m].

        Returns
        -------
        ndarray, shape (3,)
            The centroid in global coordinates.
        """
        if self.kind == "polygon":
            return self._polygon_moments()[1]
        if self.kind == "cylinder":
            return 0.5 * (self.start + self.end)
        return np.array(self.centre, dtype=float)

    def inertia(self, density: float = DEFAULT_DENSITY) -> tuple[float, np.ndarray, np.ndarray]:
        """Mass properties of the shape filled with a uniform ``density``.

        Parameters
        ----------
        density : float
            Density [kg/m^3], > 0.

        Returns
        -------
        mass : float
            Mass [kg].
        center_of_mass : ndarray, shape (3,)
            Centre of mass [m].
        inertia : ndarray, shape (3, 3)
            Inertia tensor about the centre of mass in global axes [kg m^2].
        """
        if not (density > 0 and math.isfinite(density)):
            raise MechanismError(f"density must be positive, got {density!r}")
        mass = density * self.volume()
        com = self.centroid()
        if self.kind == "polygon":
            area, _, second, frame = self._polygon_moments()
            t = float(self.thickness)
            # second = [[Sxx, Sxy], [Sxy, Syy]] = int x_i x_j dA about the centroid (2D frame)
            sxx, sxy, syy = second[0, 0], second[0, 1], second[1, 1]
            rho_t = density * t
            local = rho_t * np.array(
                [
                    [syy + area * t**2 / 12, -sxy, 0.0],
                    [-sxy, sxx + area * t**2 / 12, 0.0],
                    [0.0, 0.0, sxx + syy],
                ]
            )
            rot = frame.T  # global_from_local (columns e1, e2, n)
        elif self.kind == "box":
            a, b, c = self.size
            local = mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
            rot = self.rotation
        elif self.kind == "cylinder":
            axis = self.end - self.start
            length = float(np.linalg.norm(axis))
            axis = axis / length
            r2 = self.radius**2
            transverse = mass * (3 * r2 + length**2) / 12.0
            tensor = transverse * np.eye(3) + (mass * r2 / 2 - transverse) * np.outer(axis, axis)
            return float(mass), com, tensor
        else:
            return float(mass), com, 0.4 * mass * self.radius**2 * np.eye(3)
        tensor = rot @ local @ rot.T
        return float(mass), com, 0.5 * (tensor + tensor.T)

    def transformed(self, rotation: Any, translation: Any) -> Shape:
        """The same shape moved by ``x -> rotation @ x + translation``.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation matrix (target_from_source).
        translation : array_like, shape (3,)
            Translation [m].

        Returns
        -------
        Shape
            The moved shape (e.g. into a body frame for a renderer).
        """
        r = np.asarray(rotation, dtype=float)
        p = np.asarray(translation, dtype=float)
        if self.kind == "polygon":
            return Shape.polygon(self.vertices @ r.T + p, float(self.thickness))
        if self.kind == "box":
            return Shape.box(r @ self.centre + p, self.size, r @ self.rotation)
        if self.kind == "cylinder":
            return Shape.cylinder(r @ self.start + p, r @ self.end + p, float(self.radius))
        return Shape.sphere(r @ self.centre + p, float(self.radius))

    def _polygon_moments(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Area, centroid (3,), second moments (2,2) about the centroid, frame (3,3)."""
        cached = self.__dict__.get("_moments")
        if cached is None:
            cached = self._compute_polygon_moments()
            object.__setattr__(self, "_moments", cached)
        return cached

    def _compute_polygon_moments(
        self, origin: np.ndarray | None = None, frame: np.ndarray | None = None
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        if origin is None or frame is None:
            origin, frame = _polygon_frame(self.vertices)
        xy = (self.vertices - origin) @ frame[:2].T
        x, y = xy[:, 0], xy[:, 1]
        xn, yn = np.concatenate([x[1:], x[:1]]), np.concatenate([y[1:], y[:1]])
        cross = x * yn - xn * y
        area = 0.5 * cross.sum()
        sign = 1.0 if area > 0 else -1.0
        area *= sign
        cross = cross * sign
        cx = ((x + xn) * cross).sum() / (6 * area)
        cy = ((y + yn) * cross).sum() / (6 * area)
        ixx = ((x * x + x * xn + xn * xn) * cross).sum() / 12  # int x^2 dA about origin
        iyy = ((y * y + y * yn + yn * yn) * cross).sum() / 12
        ixy = ((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross).sum() / 24
        second = np.array(
            [
                [ixx - area * cx * cx, ixy - area * cx * cy],
                [ixy - area * cx * cy, iyy - area * cy * cy],
            ]
        )
        centroid = origin + cx * frame[0] + cy * frame[1]
        return float(area), centroid, second, frame


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body of the mechanism (a moving one; the ground is implicit).

    Mass properties default from ``shape`` filled with ``density``; explicit ``mass`` and
    ``inertia`` (and optionally ``center_of_mass``) override them.

    Attributes
    ----------
    name : str
        Unique name, not ``"ground"``.
    points : ndarray, shape (K, 3)
        K >= 3 characteristic points (the nodes of the kinematic method) in the assembled
        configuration [m]. The first three must not be collinear: they are the points
        ``X_1, X_2, X_alpha`` of the paper's eq. 3.
    mass : float
        Mass [kg], > 0.
    center_of_mass : ndarray, shape (3,)
        Centre of mass [m] (default: the shape's centroid, else the mean of ``points``).
    inertia : ndarray, shape (3, 3)
        Inertia tensor about the centre of mass in global axes [kg m^2], symmetric positive
        definite.
    shape : Shape or None
        Geometry for drawing and default mass properties.
    density : float
        Density used with ``shape`` [kg/m^3].

    Raises
    ------
    MechanismError
        Bad name, points (too few, non-finite, first three collinear), no way to get mass
        properties, non-positive mass or an inertia that is not symmetric positive definite;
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
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 3:
            raise MechanismError(
                f"body {name!r}: points must have shape (K>=3, 3), got {pts.shape}"
            )
        if not np.all(np.isfinite(pts)):
            raise MechanismError(f"body {name!r}: points must be finite")
        a, b = pts[1] - pts[0], pts[2] - pts[0]
        spread = max(float(np.linalg.norm(a)), float(np.linalg.norm(b)))
        if spread == 0 or np.linalg.norm(_cross(a, b)) <= _COLLINEAR_RTOL * spread**2:
            raise MechanismError(
                f"body {name!r}: the first three characteristic points are collinear"
            )
        object.__setattr__(self, "points", _readonly(pts))
        if self.shape is not None and not isinstance(self.shape, Shape):
            raise MechanismError(f"body {name!r}: shape must be a Shape, got {self.shape!r}")

        mass, com, inertia = self.mass, self.center_of_mass, self.inertia
        if mass is None or inertia is None:
            if self.shape is None:
                raise MechanismError(f"body {name!r}: give a shape or explicit mass and inertia")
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
        com = _vector(com, f"body {name!r}: center_of_mass")
        inertia = np.asarray(inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise MechanismError(f"body {name!r}: inertia must be a finite (3, 3) matrix")
        scale = max(float(np.abs(inertia).max()), 1e-300)
        if float(np.abs(inertia - inertia.T).max()) > 1e-10 * scale:
            raise MechanismError(f"body {name!r}: inertia must be symmetric")
        inertia = 0.5 * (inertia + inertia.T)
        if np.linalg.eigvalsh(inertia).min() <= 1e-12 * scale:
            raise MechanismError(f"body {name!r}: inertia must be positive definite")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "center_of_mass", _readonly(com))
        object.__setattr__(self, "inertia", _readonly(inertia))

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
        Universal joint only: the child's axis, perpendicular to ``axis`` (unit).
    lead : float or None
        Helical joint only: advance per turn [m/turn], finite and non-zero (positive:
        right-handed). The pitch per radian is ``lead / (2 pi)``.

    Raises
    ------
    MechanismError
        Unknown kind, empty name, parent == child, zero or non-finite point/axis, helical
        without a finite non-zero lead, universal without a perpendicular ``axis2``; the
        message names the joint.
    """

    name: str
    kind: str
    parent: str
    child: str
    point: np.ndarray
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    lead: float | None = None

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name:
            raise MechanismError(f"joint name must be a non-empty string, got {name!r}")
        if self.kind not in CONSTRAINT_COUNT:
            raise MechanismError(
                f"joint {name!r}: unknown kind {self.kind!r}; expected one of {JOINT_KINDS}"
            )
        for role in ("parent", "child"):
            value = getattr(self, role)
            if not isinstance(value, str) or not value:
                raise MechanismError(f"joint {name!r}: {role} must be a body name, got {value!r}")
        if self.parent == self.child:
            raise MechanismError(
                f"joint {name!r}: parent and child are the same body {self.parent!r}"
            )
        object.__setattr__(self, "point", _readonly(_vector(self.point, f"joint {name!r}: point")))
        axis = (0.0, 0.0, 1.0) if self.axis is None else self.axis
        if self.axis is None and self.kind not in ("spherical", "fixed"):
            raise MechanismError(f"joint {name!r}: a {self.kind} joint needs an axis")
        object.__setattr__(self, "axis", _readonly(_unit(axis, f"joint {name!r}: axis")))
        if self.kind == "universal":
            if self.axis2 is None:
                raise MechanismError(f"joint {name!r}: a universal joint needs axis2")
            axis2 = _unit(self.axis2, f"joint {name!r}: axis2")
            if abs(float(axis2 @ self.axis)) > _PERPENDICULAR_ATOL:
                raise MechanismError(
                    f"joint {name!r}: axis2 must be perpendicular to axis "
                    f"(cosine {float(axis2 @ self.axis):.3g})"
                )
            object.__setattr__(self, "axis2", _readonly(axis2))
        elif self.axis2 is not None:
            axis2 = _unit(self.axis2, f"joint {name!r}: axis2")
            object.__setattr__(self, "axis2", _readonly(axis2))
        if self.kind == "helical":
            lead = self.lead
            if lead is None or not math.isfinite(float(lead)) or float(lead) == 0.0:
                raise MechanismError(
                    f"joint {name!r}: a helical joint needs a finite non-zero lead, got {lead!r}"
                )
            object.__setattr__(self, "lead", float(lead))
        elif self.lead is not None:
            lead = float(self.lead)
            if not math.isfinite(lead):
                raise MechanismError(f"joint {name!r}: lead must be finite, got {lead!r}")
            object.__setattr__(self, "lead", lead)

    @property
    def n_constraints(self) -> int:
        """Number of scalar constraints of this joint (:data:`CONSTRAINT_COUNT`)."""
        return CONSTRAINT_COUNT[self.kind]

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
        self._allow_free = bool(allow_free)
        self._input_range = None if input_range is None else _input_range(input_range)
        self._input_value = None if input_value is None else float(input_value)
        if self._input_value is not None and not math.isfinite(self._input_value):
            raise MechanismError(f"input_value must be finite, got {input_value!r}")
        if self._input_range is not None and self._input_value is not None:
            lo, hi = self._input_range
            if not lo - 1e-12 <= self._input_value <= hi + 1e-12:
                raise MechanismError(
                    f"input_value {self._input_value!r} outside input_range {self._input_range}"
                )
        self._bodies: tuple[Body, ...] = tuple(bodies)
        self._joints: tuple[Joint, ...] = tuple(joints)
        self._input = input
        self._name = str(name)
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
        return tuple(b.name for b in self._bodies)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints, in order."""
        return tuple(j.name for j in self._joints)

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
        try:
            return self._joints[self._joint_index[name]]
        except KeyError:
            raise MechanismError(f"no joint named {name!r}") from None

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
        except KeyError:
            raise MechanismError(f"no body named {name!r}") from None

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
        """Spatial Grübler–Kutzbach count ``6 B - sum of joint constraints``."""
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
