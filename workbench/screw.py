"""Instantaneous screw axes (ISA) of rigid-body twists: the closed forms of the paper.

Pure numerical code (numpy, with fused numba kernels): no Exudyn and no mechanism types,
so it can be used on marker data or on the output of any simulator.

Conventions (full page: ``docs/conventions.md``)
-------------------------------------------------
* A twist is the pair ``(omega, v_P)``: the angular velocity ψ and the velocity of the body
  point located at ``P``, both in one frame (the global frame unless said otherwise). Order
  in this API: angular part first, as in pytransform3d's ``[ω, v]`` (spatialmath ``Twist3``
  and Exudyn ``LogSE3`` use ``[v, ω]``).
* Pitch ``h = ψ·v / |ψ|²`` is length per radian; positive for a right-handed screw.
* For a rotation the stored ``point`` is the point of the axis closest to the frame origin,
  ``X = ψ × v_O / |ψ|²``.
* Pure translation (ψ = 0, v ≠ 0): ``pitch = inf``, ``direction`` = unit translation
  direction, ``magnitude`` = speed, ``point`` = the reference point of the input.
* Rest (ψ = 0, v = 0): ``magnitude = 0``, ``direction = (0, 0, 0)``, ``pitch = 0``,
  ``point`` = the reference point of the input. No field is ever NaN.
* Displacements instead of velocities (the paper's small nodal displacements u) give the same
  axes: every formula is linear in the twist and the axis is scale invariant.

Symbols of the paper: ψ^{b_i} → ``magnitude * direction``, n^{b_i} → ``direction``,
X_{S_{b_i}} → ``point``, h^{b_i} → ``pitch``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench import _screw_kernels as _k
from workbench.errors import ScrewInputError

__all__ = [
    "ScrewAxis",
    "ScrewInputError",
    "RelativeBranch",
    "axis_from_twist",
    "axis_from_point_velocities",
    "angular_velocity_from_point_velocities",
    "helper_matrices",
    "relative_axis",
    "relative_axis_from_twists",
    "check_vectors",
    "check_point_triples",
    "axis_angle",
    "axis_distance",
    "rest_below",
    "NEAR_PARALLEL",
]

#: |n_i × n_j| below which :func:`relative_axis` leaves the general closed form (whose error
#: grows like ε_machine/ε² for an angle ε between the axes) for the exact relative twist.
#: Chosen from the measured error curve in ``tests/test_screw_relative.py``.
NEAR_PARALLEL = 1e-4


class RelativeBranch:
    """Codes of the branch :func:`relative_axis` took for each sample (``return_branch``)."""

    GENERAL = 0  #: eqs. 5–10, corrected eq. 7
    AT_REST = 1  #: one body at rest
    BOTH_TRANSLATING = 2  #: relative translation t_j − t_i (or rest)
    ONE_TRANSLATING = 3  #: one body translating, the other rotating
    EQUAL_RATES = 4  #: ψ_i = ψ_j: relative translation or rest (identical motions)
    PARALLEL = 5  #: exactly parallel axes: the planar relative centre
    NEAR_PARALLEL = 6  #: near-parallel axes: exact relative twist formed directly


# --------------------------------------------------------------------------- validation
def check_vectors(value: Any, name: str, *, allow_inf: bool = False) -> np.ndarray:
    """Return ``value`` as a float64 array of shape ``(..., 3)`` or raise.

    Parameters
    ----------
    value : array-like, shape (..., 3)
        Vectors to check.
    name : str
        Argument name used in the error message.
    allow_inf : bool, default False
        Accept infinite entries (never NaN).

    Returns
    -------
    array : ndarray, shape (..., 3)
        The vectors as float64 (a view when possible).

    Raises
    ------
    ScrewInputError
        Wrong trailing dimension, not numeric, or non-finite entries.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ScrewInputError(f"{name}: expected numeric array of shape (..., 3): {exc}") from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ScrewInputError(f"{name}: expected shape (..., 3), got {arr.shape}")
    _check_finite(arr, name, allow_inf=allow_inf)
    return arr


def check_point_triples(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a float64 array of shape ``(..., 3, 3)`` (three rows) or raise.

    Parameters
    ----------
    value : array-like, shape (..., 3, 3)
        Three points (or velocities) per sample, one per row.
    name : str
        Argument name used in the error message.

    Returns
    -------
    array : ndarray, shape (..., 3, 3)

    Raises
    ------
    ScrewInputError
        Wrong trailing shape or not numeric (finiteness is checked by the kernel).
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ScrewInputError(
            f"{name}: expected numeric array of shape (..., 3, 3): {exc}"
        ) from None
    if arr.ndim < 2 or arr.shape[-2:] != (3, 3):
        raise ScrewInputError(f"{name}: expected shape (..., 3, 3) (three rows), got {arr.shape}")
    return arr


def _check_finite(arr: np.ndarray, name: str, *, allow_inf: bool = False) -> None:
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        what = "NaN" if allow_inf else "non-finite"
        raise ScrewInputError(f"{name}: {what} value at index {tuple(int(i) for i in idx)}")


def _check_scalars(value: Any, name: str, *, allow_inf: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ScrewInputError(f"{name}: expected a numeric array: {exc}") from None
    _check_finite(arr, name, allow_inf=allow_inf)
    return arr


def _check_tol(value: float, name: str) -> float:
    tol = float(value)
    if not np.isfinite(tol) or tol < 0.0:
        raise ScrewInputError(f"{name}: expected a finite tolerance >= 0, got {value!r}")
    return tol


def _flat(arr: np.ndarray, shape: tuple[int, ...], trailing: tuple[int, ...]) -> np.ndarray:
    """Flatten to (n, *trailing) for the kernels; a batch-less input stays a single row."""
    if arr.shape[: arr.ndim - len(trailing)] == shape:
        return np.ascontiguousarray(arr.reshape((-1, *trailing)))
    if arr.ndim == len(trailing):
        return np.ascontiguousarray(arr.reshape((1, *trailing)))
    return np.ascontiguousarray(np.broadcast_to(arr, shape + trailing).reshape((-1, *trailing)))


def _batch_shape(args: Sequence[tuple[str, np.ndarray, int]]) -> tuple[int, ...]:
    try:
        return np.broadcast_shapes(*(a.shape[: a.ndim - nt] for _, a, nt in args))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a, _ in args)
        raise ScrewInputError(f"batch shapes do not broadcast: {shapes}") from None


def _empty(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    return np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n)


def _raise_kernel(code: int, names: Sequence[str], shape: tuple[int, ...], what: str) -> None:
    index, arg = divmod(int(code), 8)
    where = np.unravel_index(index, shape) if shape else ()
    where_txt = f" at batch index {tuple(int(i) for i in where)}" if shape else ""
    raise ScrewInputError(f"{names[arg]}: {what}{where_txt}")


# --------------------------------------------------------------------------- ScrewAxis
@dataclass(frozen=True, eq=False)
class ScrewAxis:
    """A batch of instantaneous screw axes.

    Parameters
    ----------
    direction : ndarray, shape (..., 3)
        Unit direction n of the axis (sense of the rotation, right hand). For a pure
        translation the unit translation direction; for rest ``(0, 0, 0)``.
    point : ndarray, shape (..., 3)
        A point of the axis (the one closest to the frame origin for results of this module).
        For a pure translation or rest: the reference point of the input.
    pitch : ndarray, shape (...)
        Pitch h, length per radian; ``inf`` for a pure translation, ``0`` at rest.
    magnitude : ndarray, shape (...)
        |ψ| (rad/s, or rad for displacements); the speed for a pure translation; 0 at rest.

    Notes
    -----
    The twist is recovered at any point Q as ``ψ = magnitude·direction`` and
    ``v_Q = ψ × (Q − point) + pitch·ψ`` (see :meth:`twist_at`).
    """

    direction: np.ndarray
    point: np.ndarray
    pitch: np.ndarray
    magnitude: np.ndarray

    def __post_init__(self) -> None:
        d = check_vectors(self.direction, "direction")
        p = check_vectors(self.point, "point")
        h = _check_scalars(self.pitch, "pitch", allow_inf=True)
        m = _check_scalars(self.magnitude, "magnitude")
        try:
            shape = np.broadcast_shapes(d.shape[:-1], p.shape[:-1], h.shape, m.shape)
        except ValueError:
            raise ScrewInputError(
                f"ScrewAxis fields do not broadcast: direction {d.shape}, point {p.shape}, "
                f"pitch {h.shape}, magnitude {m.shape}"
            ) from None
        if np.any(m < 0):
            raise ScrewInputError("magnitude: must be >= 0")
        norm = np.linalg.norm(d, axis=-1)
        moving = np.broadcast_to(m > 0, shape)
        if np.any(np.abs(np.broadcast_to(norm, shape)[moving] - 1.0) > 1e-9):
            raise ScrewInputError("direction: must be a unit vector where magnitude > 0")
        object.__setattr__(self, "direction", np.broadcast_to(d, (*shape, 3)))
        object.__setattr__(self, "point", np.broadcast_to(p, (*shape, 3)))
        object.__setattr__(self, "pitch", np.broadcast_to(h, shape))
        object.__setattr__(self, "magnitude", np.broadcast_to(m, shape))

    @classmethod
    def _trusted(
        cls, direction: np.ndarray, point: np.ndarray, pitch: np.ndarray, magnitude: np.ndarray
    ) -> ScrewAxis:
        """Wrap kernel output without re-validating it (internal fast path)."""
        obj = object.__new__(cls)
        object.__setattr__(obj, "direction", direction)
        object.__setattr__(obj, "point", point)
        object.__setattr__(obj, "pitch", pitch)
        object.__setattr__(obj, "magnitude", magnitude)
        return obj

    # ----------------------------------------------------------------- batch protocol
    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape ``(...)``."""
        return self.pitch.shape

    @property
    def ndim(self) -> int:
        """Number of batch dimensions."""
        return self.pitch.ndim

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("len() of an unbatched ScrewAxis")
        return self.shape[0]

    def __getitem__(self, index: Any) -> ScrewAxis:
        idx = index if isinstance(index, tuple) else (index,)
        return ScrewAxis._trusted(
            self.direction[(*idx, slice(None))],
            self.point[(*idx, slice(None))],
            self.pitch[idx],
            self.magnitude[idx],
        )

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def reshape(self, *shape: int) -> ScrewAxis:
        """Return the same axes with batch shape ``shape``."""
        shp = shape[0] if len(shape) == 1 and isinstance(shape[0], tuple) else shape
        return ScrewAxis._trusted(
            self.direction.reshape((*shp, 3)),
            self.point.reshape((*shp, 3)),
            self.pitch.reshape(shp),
            self.magnitude.reshape(shp),
        )

    @classmethod
    def stack(cls, axes: Sequence[ScrewAxis], axis: int = 0) -> ScrewAxis:
        """Stack equally shaped batches along a new batch dimension ``axis``."""
        if not axes:
            raise ScrewInputError("axes: need at least one ScrewAxis to stack")
        nd = axes[0].ndim
        ax = axis if axis >= 0 else axis + nd + 1
        return cls._trusted(
            np.stack([a.direction for a in axes], axis=ax),
            np.stack([a.point for a in axes], axis=ax),
            np.stack([a.pitch for a in axes], axis=ax),
            np.stack([a.magnitude for a in axes], axis=ax),
        )

    # ----------------------------------------------------------------- kinematics
    @property
    def is_rest(self) -> np.ndarray:
        """Bool array, shape (...): zero twist."""
        return self.magnitude == 0.0

    @property
    def is_translation(self) -> np.ndarray:
        """Bool array, shape (...): pure translation (pitch = inf)."""
        return np.isinf(self.pitch)

    @property
    def is_rotation(self) -> np.ndarray:
        """Bool array, shape (...): finite axis (rotation, possibly with translation)."""
        return ~self.is_rest & ~self.is_translation

    @property
    def angular_velocity(self) -> np.ndarray:
        """ψ, shape (..., 3): zero for a pure translation and at rest."""
        rate = np.where(self.is_rotation, self.magnitude, 0.0)
        return rate[..., None] * self.direction

    def twist_at(self, point: Any) -> tuple[np.ndarray, np.ndarray]:
        """The twist (ψ, v_Q) with the velocity of the body point located at ``point``.

        Parameters
        ----------
        point : array-like, shape (..., 3)
            Points Q (broadcast against the batch).

        Returns
        -------
        omega : ndarray, shape (..., 3)
            Angular velocity ψ.
        velocity : ndarray, shape (..., 3)
            v_Q = ψ × (Q − X) + h ψ; the translation velocity for a pure translation.
        """
        q = check_vectors(point, "point")
        try:
            np.broadcast_shapes(q.shape[:-1], self.shape)
        except ValueError:
            raise ScrewInputError(
                f"point: batch shape {q.shape[:-1]} does not broadcast with {self.shape}"
            ) from None
        omega = self.angular_velocity
        rot = self.is_rotation
        h = np.where(rot, self.pitch, 0.0)[..., None]
        v = np.cross(omega, q - self.point) + h * omega
        trans = np.where(self.is_translation, self.magnitude, 0.0)[..., None] * self.direction
        return np.broadcast_to(omega, v.shape).copy(), v + trans

    def transform(self, rotation: Any, translation: Any) -> ScrewAxis:
        """The same motion seen in another frame (target_from_source rigid transformation).

        Parameters
        ----------
        rotation : array-like, shape (..., 3, 3)
            Rotation matrix R (target_from_source).
        translation : array-like, shape (..., 3)
            Position of the source origin in the target frame.

        Returns
        -------
        axes : ScrewAxis
            Direction ``R n``, points ``R X + t`` (re-projected to the point closest to the
            new origin for rotations), pitch and magnitude unchanged.
        """
        rot = np.asarray(rotation, dtype=np.float64)
        if rot.ndim < 2 or rot.shape[-2:] != (3, 3):
            raise ScrewInputError(f"rotation: expected shape (..., 3, 3), got {rot.shape}")
        _check_finite(rot, "rotation")
        eye = np.eye(3)
        if np.max(np.abs(np.swapaxes(rot, -1, -2) @ rot - eye), initial=0.0) > 1e-9 or np.any(
            np.linalg.det(rot) < 0
        ):
            raise ScrewInputError("rotation: not a proper rotation matrix")
        t = check_vectors(translation, "translation")
        try:
            np.broadcast_shapes(rot.shape[:-2], t.shape[:-1], self.shape)
        except ValueError:
            raise ScrewInputError(
                f"rotation {rot.shape[:-2]} and translation {t.shape[:-1]}: batch shapes do "
                f"not broadcast with the axes {self.shape}"
            ) from None
        d = np.einsum("...ij,...j->...i", rot, self.direction)
        p = np.einsum("...ij,...j->...i", rot, self.point) + t
        rotating = self.is_rotation[..., None]
        p = np.where(rotating, p - np.sum(p * d, axis=-1, keepdims=True) * d, p)
        shape = np.broadcast_shapes(d.shape, p.shape)
        h = np.broadcast_to(self.pitch, shape[:-1])
        m = np.broadcast_to(self.magnitude, shape[:-1])
        return ScrewAxis._trusted(
            np.broadcast_to(d, shape), np.broadcast_to(p, shape), h, m
        )

    def reversed(self) -> ScrewAxis:
        """The opposite motion (−ψ, −v): body i relative to j from j relative to i."""
        return ScrewAxis._trusted(-self.direction, self.point, self.pitch, self.magnitude)

    def __repr__(self) -> str:
        if self.shape:
            return f"ScrewAxis(shape={self.shape})"
        return (
            f"ScrewAxis(direction={np.array2string(self.direction, precision=6)}, "
            f"point={np.array2string(self.point, precision=6)}, pitch={float(self.pitch):.6g}, "
            f"magnitude={float(self.magnitude):.6g})"
        )


# --------------------------------------------------------------------------- constructors
def axis_from_twist(
    omega: Any, velocity: Any, point: Any = (0.0, 0.0, 0.0), *, atol: float = 0.0
) -> ScrewAxis:
    """Instantaneous screw axis of a twist (paper eq. 1).

    Parameters
    ----------
    omega : array-like, shape (..., 3)
        Angular velocity ψ.
    velocity : array-like, shape (..., 3)
        Velocity v_P of the body point located at ``point``.
    point : array-like, shape (..., 3), default origin
        The reference point P.
    atol : float, default 0
        |ψ| <= atol is treated as ψ = 0 (pure translation or rest).

    Returns
    -------
    axes : ScrewAxis
        Batch shape: the broadcast of the inputs' batch shapes.

    Notes
    -----
    ``n = ψ/|ψ|``, ``h = ψ·v_P/|ψ|²``, ``X = ψ × v_O/|ψ|²`` with ``v_O = v_P − ψ × P``.
    A rotation whose axis point would overflow is reported as a translation.
    """
    w = check_vectors_shape(omega, "omega")
    v = check_vectors_shape(velocity, "velocity")
    p = check_vectors_shape(point, "point")
    tol = _check_tol(atol, "atol")
    shape = _batch_shape([("omega", w, 1), ("velocity", v, 1), ("point", p, 1)])
    n = int(np.prod(shape))
    out = _empty(n)
    code = _k.axis_from_twist_kernel(
        _flat(w, shape, (3,)), _flat(v, shape, (3,)), _flat(p, shape, (3,)), tol, *out
    )
    if code >= 0:
        _raise_kernel(code, ("omega", "velocity", "point"), shape, "non-finite value")
    return _reshape(out, shape)


def check_vectors_shape(value: Any, name: str) -> np.ndarray:
    """Like :func:`check_vectors` without the finiteness pass (the kernels check that).

    Parameters
    ----------
    value : array-like, shape (..., 3)
    name : str

    Returns
    -------
    array : ndarray, shape (..., 3)
    """
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        arr = value
    else:
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ScrewInputError(
                f"{name}: expected numeric array of shape (..., 3): {exc}"
            ) from None
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ScrewInputError(f"{name}: expected shape (..., 3), got {arr.shape}")
    return arr


def _reshape(
    out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], shape: tuple[int, ...]
) -> ScrewAxis:
    d, p, h, m = out
    return ScrewAxis._trusted(
        d.reshape((*shape, 3)), p.reshape((*shape, 3)), h.reshape(shape), m.reshape(shape)
    )


def helper_matrices(points: Any) -> tuple[np.ndarray, np.ndarray]:
    """The paper's helper matrices T and R of eq. 3 (ψ = T·R·u).

    Parameters
    ----------
    points : array-like, shape (..., 3, 3)
        Body points X_1, X_2, X_α (rows), not collinear.

    Returns
    -------
    T : ndarray, shape (..., 3, 6)
        ``T = (AᵀA)⁻¹Aᵀ`` with ``A = [−[a]×; −[b]×]``, ``a = X_2 − X_1``, ``b = X_α − X_1``.
    R : ndarray, shape (6, 9)
        Difference operator ``[[−I, I, 0], [−I, 0, I]]`` acting on ``[u_1; u_2; u_α]``.
    """
    x = check_point_triples(points, "points")
    _check_finite(x, "points")
    _check_not_collinear(x)
    a = x[..., 1, :] - x[..., 0, :]
    b = x[..., 2, :] - x[..., 0, :]
    amat = np.concatenate([-_skew(a), -_skew(b)], axis=-2)
    ata = np.swapaxes(amat, -1, -2) @ amat
    t = np.linalg.solve(ata, np.swapaxes(amat, -1, -2))
    eye = np.eye(3)
    zero = np.zeros((3, 3))
    r = np.block([[-eye, eye, zero], [-eye, zero, eye]])
    return t, r


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


#: Points count as collinear when |a × b| <= COLLINEAR_TOL·|a|·|b| (sine of the angle).
COLLINEAR_TOL = 1e-9


def _check_not_collinear(x: np.ndarray) -> None:
    a = x[..., 1, :] - x[..., 0, :]
    b = x[..., 2, :] - x[..., 0, :]
    c = np.linalg.norm(np.cross(a, b), axis=-1)
    bad = ~(c > COLLINEAR_TOL * np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    if np.any(bad):
        where = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if bad.ndim else ()
        raise ScrewInputError(f"points: the three points are collinear (batch index {where})")


def angular_velocity_from_point_velocities(points: Any, velocities: Any) -> np.ndarray:
    """ψ = T·R·u of paper eq. 3, literally, with the helper matrices of :func:`helper_matrices`.

    Parameters
    ----------
    points : array-like, shape (..., 3, 3)
        Body points X_1, X_2, X_α (rows).
    velocities : array-like, shape (..., 3, 3)
        Their velocities (or small displacements) u_1, u_2, u_α (rows).

    Returns
    -------
    omega : ndarray, shape (..., 3)
        Angular velocity (rotation) ψ; the least-squares fit for a non-rigid field.
    """
    t, r = helper_matrices(points)
    u = check_point_triples(velocities, "velocities")
    _check_finite(u, "velocities")
    _batch_shape([("points", t, 2), ("velocities", u, 2)])
    flat_u = u.reshape((*u.shape[:-2], 9))
    return np.einsum("...ij,jk,...k->...i", t, r, flat_u)


def axis_from_point_velocities(points: Any, velocities: Any, *, rtol: float = 1e-10) -> ScrewAxis:
    """Body ISA from the velocities (or small displacements) of three body points (eq. 3).

    Parameters
    ----------
    points : array-like, shape (..., 3, 3)
        Non-collinear body points X_1, X_2, X_α (rows).
    velocities : array-like, shape (..., 3, 3)
        Velocities or displacements u_1, u_2, u_α of those points (rows).
    rtol : float, default 1e-10
        ψ is treated as zero when ``|ψ|·L <= rtol·max|u_k|`` (L: the larger of |a|, |b|),
        and the motion as rest when ``|u_1| <= rtol·max|u_k|``.

    Returns
    -------
    axes : ScrewAxis

    Notes
    -----
    ``ψ = T·R·u`` reduces to ``ψ = M⁻¹(a × (u_2 − u_1) + b × (u_α − u_1))`` with
    ``M = (|a|² + |b|²)I − aaᵀ − bbᵀ`` (symmetric positive definite for non-collinear
    points). Unlike ψ ∝ (u_2 − u_1) × (u_α − u_1), this is exact when the three vectors are
    linearly dependent (rotation about a line through two of the points, an axis in the plane
    of the points, pure translation). Then ``n = ψ/|ψ|``, the pitch ``h = n·u_1/|ψ|`` (the
    printed ``h = n·u_1`` is the translation along the axis, equal to the pitch only for
    |ψ| = 1), and the axis point from ``X_S = X_1 + n × u_1/|ψ|``, stored as the point of the
    axis closest to the origin.
    """
    x = check_point_triples(points, "points")
    u = check_point_triples(velocities, "velocities")
    tol = _check_tol(rtol, "rtol")
    shape = _batch_shape([("points", x, 2), ("velocities", u, 2)])
    n = int(np.prod(shape))
    out = _empty(n)
    code = _k.point_velocities_kernel(
        _flat(x, shape, (3, 3)), _flat(u, shape, (3, 3)), tol, COLLINEAR_TOL, *out
    )
    if code >= 0:
        what = "non-finite value" if code % 8 < 2 else "the three points are collinear"
        names = ("points", "velocities", "points")
        _raise_kernel(code, names, shape, what)
    return _reshape(out, shape)


def relative_axis(
    axis_i: ScrewAxis,
    axis_j: ScrewAxis,
    *,
    rtol: float = 1e-10,
    near_parallel: float = NEAR_PARALLEL,
    return_branch: bool = False,
) -> ScrewAxis | tuple[ScrewAxis, np.ndarray]:
    """Relative ISA of body j with respect to body i from their ISAs (paper eqs. 4–10).

    Parameters
    ----------
    axis_i, axis_j : ScrewAxis
        ISAs of bodies i and j in one frame (batch shapes broadcast).
    rtol : float, default 1e-10
        |ψ_j − ψ_i| <= rtol·(|ψ_i| + |ψ_j|) counts as equal rates (relative translation or,
        when also the relative velocity is below rtol times its scale, relative rest).
    near_parallel : float, default :data:`NEAR_PARALLEL`
        Below this |n_i × n_j| (and above zero) the exact relative twist is formed directly
        instead of the general closed form.
    return_branch : bool, default False
        Also return the :class:`RelativeBranch` code taken per sample.

    Returns
    -------
    axes : ScrewAxis
        ψ_ij = ψ_j − ψ_i and the axis/pitch of the relative motion.
    branch : ndarray of int8, shape (...)
        Only when ``return_branch``.

    Notes
    -----
    With γ = arccos(−n_i·n_j) (eq. 5), δ = atan2(|ψ_j| sin γ, |ψ_i| + |ψ_j| cos γ) (eq. 6),
    e = n_j × n_i / |n_i × n_j| and the corrected eq. 7
    ``[n_i n_j e]·[α, β, Δ]ᵀ = X_Sj − X_Si`` (the printed right-hand side X_Si does not
    reproduce the relative twist; e has the opposite sign of the printed one), H = h_i − h_j:

    * eq. 8: ``z = (Δ cot γ − H) sin δ cos δ + (Δ + H cot γ) sin² δ``
    * eq. 9: ``h_ij = h_i + (Δ cot γ − H) sin² δ − (Δ + H cot γ) sin δ cos δ``
    * eq. 10: ``X_Sij = X_Si + α n_i + z e``

    Special cases (own branches): a body at rest, one or both translating, equal rates,
    exactly parallel axes (planar relative centre ``(a_j P_j − a_i P_i)/(a_j − a_i)`` with
    signed rates a = ψ·n_i) and near-parallel axes.
    """
    for name, ax in (("axis_i", axis_i), ("axis_j", axis_j)):
        if not isinstance(ax, ScrewAxis):
            raise ScrewInputError(f"{name}: expected a ScrewAxis, got {type(ax).__name__}")
    tol = _check_tol(rtol, "rtol")
    par = _check_tol(near_parallel, "near_parallel")
    try:
        shape = np.broadcast_shapes(axis_i.shape, axis_j.shape)
    except ValueError:
        raise ScrewInputError(
            f"axis_i {axis_i.shape} and axis_j {axis_j.shape}: batch shapes do not broadcast"
        ) from None
    n = int(np.prod(shape))
    out = _empty(n)
    branch = np.empty(n, dtype=np.int8)
    args = []
    for ax in (axis_i, axis_j):
        args += [
            _flat(ax.direction, shape, (3,)),
            _flat(ax.point, shape, (3,)),
            _flat(ax.pitch, shape, ()),
            _flat(ax.magnitude, shape, ()),
        ]
    _k.relative_axis_kernel(*args, tol, par, *out, branch)
    result = _reshape(out, shape)
    if return_branch:
        return result, branch.reshape(shape)
    return result


def relative_axis_from_twists(
    omega_i: Any,
    velocity_i: Any,
    omega_j: Any,
    velocity_j: Any,
    point: Any = (0.0, 0.0, 0.0),
    *,
    rtol: float = 1e-10,
) -> ScrewAxis:
    """Relative ISA of body j w.r.t. body i from the direct relative twist.

    Parameters
    ----------
    omega_i, omega_j : array-like, shape (..., 3)
        Angular velocities of bodies i and j.
    velocity_i, velocity_j : array-like, shape (..., 3)
        Velocities of the body points of i and j located at the common ``point``.
    point : array-like, shape (..., 3), default origin
        The common reference point P.
    rtol : float, default 1e-10
        |ψ_j − ψ_i| <= rtol·(|ψ_i| + |ψ_j|) counts as zero, and the relative velocity as
        zero when <= rtol·(|v_i| + |v_j|).

    Returns
    -------
    axes : ScrewAxis
        The ISA of the twist (ψ_j − ψ_i, v_j(P) − v_i(P)): the independent cross-check of
        :func:`relative_axis`, and its robust alternative.
    """
    names = ("omega_i", "velocity_i", "omega_j", "velocity_j", "point")
    arrs = [check_vectors_shape(a, nm) for a, nm in zip(
        (omega_i, velocity_i, omega_j, velocity_j, point), names, strict=True)]
    tol = _check_tol(rtol, "rtol")
    shape = _batch_shape([(nm, a, 1) for nm, a in zip(names, arrs, strict=True)])
    n = int(np.prod(shape))
    out = _empty(n)
    code = _k.relative_twist_kernel(*(_flat(a, shape, (3,)) for a in arrs), tol, *out)
    if code >= 0:
        _raise_kernel(code, names, shape, "non-finite value")
    return _reshape(out, shape)


def rest_below(axes: ScrewAxis, speed_tol: Any) -> ScrewAxis:
    """Turn pure translations slower than ``speed_tol`` into rest.

    Round-off of a motion whose parts move together (two links turning as one, a body that
    stands still in a mode) leaves translations of ~1e-16 that no relative test inside this
    module can tell from real ones without a length scale; the caller knows the scale.

    Parameters
    ----------
    axes : ScrewAxis
    speed_tol : float or array-like, shape (...)
        Speed [m/s] at or below which a translation counts as rest.

    Returns
    -------
    axes : ScrewAxis
        The same axes with those translations replaced by rest (point kept).
    """
    tol = _check_scalars(speed_tol, "speed_tol")
    slow = axes.is_translation & (axes.magnitude <= tol)
    if not np.any(slow):
        return axes
    return ScrewAxis._trusted(
        np.where(slow[..., None], 0.0, axes.direction),
        axes.point,
        np.where(slow, 0.0, axes.pitch),
        np.where(slow, 0.0, axes.magnitude),
    )


# --------------------------------------------------------------------------- comparisons
def axis_angle(axis_a: ScrewAxis, axis_b: ScrewAxis) -> np.ndarray:
    """Angle between the directions of two axis batches, shape (...), in [0, π].

    Parameters
    ----------
    axis_a, axis_b : ScrewAxis

    Returns
    -------
    angle : ndarray, shape (...)
        Computed as atan2(|a × b|, a·b) (accurate for small angles).
    """
    a, b = axis_a.direction, axis_b.direction
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def axis_distance(axis_a: ScrewAxis, axis_b: ScrewAxis) -> np.ndarray:
    """Distance of axis a's stored point from the line of axis b, shape (...).

    Parameters
    ----------
    axis_a, axis_b : ScrewAxis

    Returns
    -------
    distance : ndarray, shape (...)
        Zero when a's point lies on b's line; together with :func:`axis_angle` it measures
        how far two axes are apart near a's point.
    """
    r = axis_a.point - axis_b.point
    n = axis_b.direction
    return np.linalg.norm(r - np.sum(r * n, axis=-1, keepdims=True) * n, axis=-1)
