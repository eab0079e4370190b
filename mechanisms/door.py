"""The Evolution Door (Klemens Torggler, 2012): the paper's flagship example.

Exact geometry and closure relation, derived below.

Frame: x along the wall, y up, z the wall normal toward the user; side ``a``. Closed, the
leaf fills [0, a] x [0, 2a] (upper square on top of the lower one); open, [a, 2a] x [0, 2a].
Each square folds along a diagonal into two right isosceles triangles:

====  ==================  ======================
body  vertices (rows)     role
====  ==================  ======================
U1    P_t, Q_u, R_u       upper pivot panel
U2    Q_u, R_u, M         upper handle panel
L1    P_b, Q_l, R_l       lower pivot panel
L2    Q_l, R_l, M         lower handle panel
====  ==================  ======================

Closed: P_t = (a, 2a, 0), P_b = (a, 0, 0), M = (0, a, 0), Q_u = (0, 2a, 0), Q_l = (0, 0, 0),
R_u = R_l = (a, a, 0). The opening angle θ turns U1 by +θ about z through P_t and L1 by −θ
about z through P_b (the pivots counter-rotate). With ψ = π/4 − θ the common fold angle β
of both squares obeys ``cos β = √2 / cos ψ − 1`` and the handle corner moves in the plane
y = a: ``M = (a (1 − tan ψ), a, fold_sign (a/√2) sin β)``.

For numerical accuracy near the dead points the closure is evaluated in the equivalent form
``sin²(β/2) = 2 sin(θ/2) sin((π/2 − θ)/2) / cos(π/4 − θ)`` (obtained from the printed one with
``cos ψ − cos(π/4) = 2 sin(θ/2) sin((π/2 − θ)/2)``); it shows β ≈ 2√θ near closed and
β ≈ 2√(π/2 − θ) near open.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mechanisms import register
from workbench.errors import MechanismError
from workbench.model import Body, Joint, Mechanism, Shape

__all__ = [
    "DEAD_POINTS",
    "FOLD_ANGLE_MAX",
    "PANELS",
    "door_closure",
    "opening_from_phase",
    "handle_position",
    "evolution_door_pose",
    "evolution_door",
]

DEAD_POINTS: tuple[float, float] = (0.0, math.pi / 2)
"""Opening angles [rad] of the closed and the open dead point (pure folding, input-singular)."""

FOLD_ANGLE_MAX: float = math.acos(math.sqrt(2.0) - 1.0)
"""Largest fold angle β [rad] (≈ 65.53°), reached at mid-stroke θ = π/4."""

PANELS: tuple[str, str, str, str] = ("U1", "U2", "L1", "L2")
"""Body names of one leaf, in body order."""

_Z = np.array([0.0, 0.0, 1.0])


def _opening_array(opening: Any) -> np.ndarray:
    """``opening`` as a float array, checked to lie in [0, π/2] (MechanismError otherwise)."""
    theta = np.asarray(opening, dtype=float)
    if not np.all(np.isfinite(theta)) or np.any(theta < 0.0) or np.any(theta > math.pi / 2):
        raise MechanismError(
            f"evolution_door: opening must be in [0, pi/2] rad (0 closed, pi/2 open), "
            f"got {opening!r}"
        )
    return theta


def _check_side(side: float) -> float:
    try:
        value = float(side)
    except (TypeError, ValueError):
        raise MechanismError(f"evolution_door: side must be a number, got {side!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise MechanismError(f"evolution_door: side must be positive and finite, got {side!r}")
    return value


def _check_fold_sign(fold_sign: Any) -> float:
    if isinstance(fold_sign, bool) or fold_sign not in (1, -1):
        raise MechanismError(
            f"evolution_door: fold_sign must be +1 (toward the user) or -1 (away), "
            f"got {fold_sign!r}"
        )
    return float(fold_sign)


def door_closure(opening: Any) -> np.ndarray | float:
    """Fold angle β of both squares at the opening angle θ (the closure relation).

    ``cos β = √2 / cos ψ − 1`` with ψ = π/4 − θ, evaluated as
    ``sin²(β/2) = 2 sin(θ/2) sin((π/2 − θ)/2) / cos(π/4 − θ)`` (exact, accurate near the
    dead points).

    Parameters
    ----------
    opening : float or array_like, shape (...)
        Opening angle θ ∈ [0, π/2] [rad].

    Returns
    -------
    beta : float or ndarray, shape (...)
        Fold angle β ∈ [0, :data:`FOLD_ANGLE_MAX`] [rad]; 0 at both dead points.

    Raises
    ------
    MechanismError
        ``opening`` outside [0, π/2].
    """
    theta = _opening_array(opening)
    s2 = 2.0 * np.sin(theta / 2) * np.sin((math.pi / 2 - theta) / 2) / np.cos(math.pi / 4 - theta)
    beta = 2.0 * np.arcsin(np.sqrt(np.clip(s2, 0.0, 1.0)))
    return float(beta) if beta.ndim == 0 else beta


def opening_from_phase(phase: Any) -> np.ndarray | float:
    """Smooth drive through both dead points: θ = (π/4)(1 − cos τ).

    Parameters
    ----------
    phase : float or array_like, shape (...)
        Phase τ [rad]; τ ∈ [0, π] runs from closed to open (β is then smooth in τ).

    Returns
    -------
    opening : float or ndarray, shape (...)
        Opening angle θ [rad].
    """
    theta = 0.25 * math.pi * (1.0 - np.cos(np.asarray(phase, dtype=float)))
    return float(theta) if theta.ndim == 0 else theta


def handle_position(opening: Any, side: float = 1.0, fold_sign: int = 1) -> np.ndarray:
    """Position of the handle corner M (ball joint J3) of the first leaf.

    Parameters
    ----------
    opening : float or array_like, shape (...)
        Opening angle θ ∈ [0, π/2] [rad].
    side : float
        Side a of the squares [m].
    fold_sign : int
        +1: the handle swings toward the user (z > 0), −1: away from the user [-].

    Returns
    -------
    M : ndarray, shape (..., 3)
        ``(a (1 − tan ψ), a, fold_sign (a/√2) sin β)`` with ψ = π/4 − θ [m].
    """
    theta = _opening_array(opening)
    a = _check_side(side)
    sign = _check_fold_sign(fold_sign)
    beta = np.asarray(door_closure(theta))
    # 1 − tan(π/4 − θ) = 2 sin θ / (cos θ + sin θ): exact at both dead points
    x = 2.0 * a * np.sin(theta) / (np.cos(theta) + np.sin(theta))
    return np.stack(
        [x, np.full_like(theta, a), sign * a / math.sqrt(2.0) * np.sin(beta)], axis=-1
    )


def evolution_door_pose(
    opening: Any, side: float = 1.0, fold_sign: int = 1, leaves: int = 1
) -> dict[str, np.ndarray]:
    """Exact vertex positions of every panel at the opening angle θ.

    Parameters
    ----------
    opening : float or array_like, shape (...)
        Opening angle θ ∈ [0, π/2] [rad] (both leaves of a double door at the same θ).
    side : float
        Side a of the squares [m].
    fold_sign : int
        +1: the handle swings toward the user (z > 0), −1: away from the user [-].
    leaves : int
        1, or 2 for the double door (second leaf mirrored about the plane x = 0, bodies
        with the suffix ``_b``) [-].

    Returns
    -------
    pose : dict of str to ndarray, shape (..., 3, 3)
        Body name -> its three vertices (rows) in the order of the module table:
        U1 (P_t, Q_u, R_u), U2 (Q_u, R_u, M), L1 (P_b, Q_l, R_l), L2 (Q_l, R_l, M) [m].

    Raises
    ------
    MechanismError
        ``opening`` outside [0, π/2], ``side`` <= 0, ``fold_sign`` not ±1 or ``leaves``
        not 1 or 2.
    """
    theta = _opening_array(opening)
    a = _check_side(side)
    _check_fold_sign(fold_sign)
    if isinstance(leaves, bool) or leaves not in (1, 2):
        raise MechanismError(f"evolution_door: leaves must be 1 or 2, got {leaves!r}")
    c, s = np.cos(theta), np.sin(theta)
    zero = np.zeros_like(theta)

    def point(x: Any, y: Any) -> np.ndarray:
        return np.stack(np.broadcast_arrays(x, y, zero), axis=-1).astype(float)

    p_t = point(a, 2 * a)
    q_u = point(a - a * c, 2 * a - a * s)
    r_u = point(a + a * s, 2 * a - a * c)
    p_b = point(a, 0.0)
    q_l = point(a - a * c, a * s)
    r_l = point(a + a * s, a * c)
    m = handle_position(theta, a, fold_sign)
    pose = {
        "U1": np.stack([p_t, q_u, r_u], axis=-2),
        "U2": np.stack([q_u, r_u, m], axis=-2),
        "L1": np.stack([p_b, q_l, r_l], axis=-2),
        "L2": np.stack([q_l, r_l, m], axis=-2),
    }
    if leaves == 2:
        mirror = np.array([-1.0, 1.0, 1.0])
        pose.update({f"{name}_b": verts * mirror for name, verts in list(pose.items())})
    return pose


def _leaf_joints(pose: dict[str, np.ndarray], suffix: str) -> list[Joint]:
    """Joints J1..J5 of one leaf from its vertex positions."""
    u1, u2, l1, l2 = (pose[name + suffix] for name in PANELS)
    p_t, q_u, r_u = u1
    p_b, q_l, r_l = l1
    m = u2[2]
    return [
        Joint(f"J1{suffix}", "revolute", "ground", f"U1{suffix}", p_t, _Z),
        Joint(f"J2{suffix}", "revolute", f"U1{suffix}", f"U2{suffix}", q_u, r_u - q_u),
        Joint(f"J3{suffix}", "spherical", f"U2{suffix}", f"L2{suffix}", m),
        Joint(f"J4{suffix}", "revolute", f"L1{suffix}", f"L2{suffix}", q_l, r_l - q_l),
        Joint(f"J5{suffix}", "revolute", "ground", f"L1{suffix}", p_b, _Z),
    ]


@register("evolution_door", "Evolution Door: two folding squares on two pivots, 1 DOF per leaf")
def evolution_door(
    *,
    opening: float = math.pi / 8,
    side: float = 1.0,
    fold_sign: int = 1,
    leaves: int = 1,
    thickness: float = 0.02,
    density: float = 700.0,
) -> Mechanism:
    """The Evolution Door assembled at the opening angle θ (exact closure, no iteration).

    Frame: x along the wall, y up, z toward the user. Bodies ``U1, U2, L1, L2`` (triangular
    plates, vertices = characteristic points, see the module docstring); joints ``J1``
    (revolute ground-U1, z through P_t), ``J2`` (revolute U1-U2 along Q_u R_u), ``J3``
    (spherical U2-L2 at M), ``J4`` (revolute L1-L2 along Q_l R_l), ``J5`` (revolute
    ground-L1, z through P_b). Input: ``J1`` (the opening angle θ, U1 turns by +θ about +z).

    Known properties: Grübler-Kutzbach 6·4 − 23 = 1, mobility 1 and no redundant constraint
    over the whole stroke; dead points θ = 0 and π/2 (:data:`DEAD_POINTS`: pure folding,
    J1 no admissible input there); U1 and L1 turn about their pivots (pitch 0); U2 and L2
    have non-zero pitch inside the stroke, of opposite sign in the two halves and opposite
    to each other (mirror images about y = a); gravity-neutral (the sum of the panel centre
    heights is 2a for every θ). A double door (``leaves=2``) adds a second leaf mirrored
    about the plane x = 0 (bodies and joints with the suffix ``_b``, its U1_b turning by −θ
    about +z): the doorway is [−a, a] and the two handles meet at (0, a, 0) when closed.
    The leaves are independent: mobility 2, input ``J1`` of the first leaf.

    Parameters
    ----------
    opening : float
        Opening angle θ of the input joint J1, in [0, pi/2] (0 closed) [rad].
    side : float
        Side a of each square panel pair (leaf width a, height 2a) [m].
    fold_sign : int
        Side the panels fold to: +1 toward the user (+z), -1 away from the user [-].
    leaves : int
        1 (single leaf) or 2 (double door mirrored about x = 0) [-].
    thickness : float
        Panel thickness (mass properties and drawing) [m].
    density : float
        Panel density (default: wood) [kg/m^3].

    Returns
    -------
    Mechanism
        Bodies ``U1, U2, L1, L2`` (then ``U1_b, ...`` for ``leaves=2``); input ``J1``.

    Raises
    ------
    MechanismError
        ``opening`` outside [0, pi/2], ``side`` <= 0, ``fold_sign`` not ±1, ``leaves`` not
        1 or 2, ``thickness`` or ``density`` not positive (the message names the parameter).
    """
    for label, value in (("thickness", thickness), ("density", density)):
        if not (isinstance(value, int | float) and value > 0 and math.isfinite(value)):
            raise MechanismError(f"evolution_door: {label} must be positive, got {value!r}")
    if np.ndim(opening) != 0:
        raise MechanismError(f"evolution_door: opening must be a scalar, got {opening!r}")
    pose = evolution_door_pose(float(opening), side, fold_sign, leaves)
    bodies = [
        Body(name, verts, shape=Shape.polygon(verts, float(thickness)), density=float(density))
        for name, verts in pose.items()
    ]
    joints = _leaf_joints(pose, "")
    if leaves == 2:
        joints += _leaf_joints(pose, "_b")
    return Mechanism(
        bodies, joints, input="J1", name="evolution_door",
        input_range=DEAD_POINTS, input_value=float(opening),
    )
