"""Classic test cases with known answers: slider-crank, RSSR, helical joint, free body.

Each builder documents its frame, input coordinate and the properties that the tests
assert (closed forms of each mechanism); the exact closure of each loop is exported
(:func:`slider_crank_points`, :func:`rssr_points`) so that tests and studies can form
reference velocities by differentiating it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from mechanisms import register, rod_body
from workbench.errors import MechanismError
from workbench.model import Body, Joint, Mechanism, Shape

__all__ = [
    "slider_crank_points",
    "slider_crank",
    "rssr_points",
    "rssr",
    "helical",
    "free_body_rotation",
    "free_body",
]

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


def _positive(name: str, **values: Any) -> None:
    """Raise MechanismError unless every value is a positive finite number."""
    for label, value in values.items():
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not (ok and value > 0 and math.isfinite(value)):
            raise MechanismError(f"{name}: {label} must be positive and finite, got {value!r}")


def _finite(name: str, **values: Any) -> None:
    """Raise MechanismError unless every value is a finite number."""
    for label, value in values.items():
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        if not (ok and math.isfinite(value)):
            raise MechanismError(f"{name}: {label} must be a finite number, got {value!r}")


def _branch(name: str, branch: Any) -> int:
    if isinstance(branch, bool) or branch not in (1, -1):
        raise MechanismError(f"{name}: branch must be +1 or -1, got {branch!r}")
    return int(branch)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about the unit ``axis`` by ``angle`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * kx @ kx


# --------------------------------------------------------------------------- slider-crank
def slider_crank_points(
    crank_angle: float, crank: float, rod: float, offset: float = 0.0, branch: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint points of a slider-crank assembled at the crank angle φ (xy plane).

    Parameters
    ----------
    crank_angle : float
        Crank angle φ from the +x axis [rad].
    crank : float
        Crank length r [m], > 0.
    rod : float
        Connecting-rod length l [m], > 0.
    offset : float
        Offset e of the slide line y = e from the crank pivot [m].
    branch : int
        +1: slider on the +x side of the crank pin, -1: on the -x side [-].

    Returns
    -------
    O, A, B : ndarray, shape (3,)
        Crank pivot (origin), crank pin ``r (cos φ, sin φ, 0)`` and slider pin
        ``(r cos φ + branch √(l² − (e − r sin φ)²), e, 0)`` [m].

    Raises
    ------
    MechanismError
        Non-positive lengths, or ``|e − r sin φ| >= l`` (the rod cannot reach the slide, or
        stands perpendicular to it: the crank cannot drive there).
    """
    _positive("slider_crank", crank=crank, rod=rod)
    _finite("slider_crank", offset=offset, crank_angle=crank_angle)
    sign = _branch("slider_crank", branch)
    r, l, e = float(crank), float(rod), float(offset)
    rise = e - r * math.sin(crank_angle)
    reach2 = l * l - rise * rise
    if reach2 <= 1e-12 * l * l:
        raise MechanismError(
            f"slider_crank: cannot close at crank_angle={crank_angle!r}: the rod (l={l}) must "
            f"be longer than the distance {abs(rise):.6g} m of the crank pin from the slide "
            f"line (|offset - crank sin(crank_angle)|)"
        )
    o = np.zeros(3)
    a = np.array([r * math.cos(crank_angle), r * math.sin(crank_angle), 0.0])
    b = np.array([a[0] + sign * math.sqrt(reach2), e, 0.0])
    return o, a, b


@register("slider_crank", "Slider-crank: crank, connecting rod and a slider on a straight slide")
def slider_crank(
    *,
    crank_angle: float = 0.5,
    crank: float = 0.1,
    rod: float = 0.35,
    offset: float = 0.0,
    branch: int = 1,
    link_radius: float = 0.01,
    slider_size: float = 0.05,
) -> Mechanism:
    """Slider-crank mechanism in the xy plane: ground - crank - rod - slider - ground.

    Joints ``crank_pivot`` (revolute ground-crank, z through the origin O; the input, its
    coordinate the crank angle φ from +x), ``crank_pin`` (revolute crank-rod at A),
    ``wrist_pin`` (revolute rod-slider at B), ``slide`` (prismatic ground-slider along x on
    the line y = ``offset``). Bodies ``crank``, ``rod``, ``slider`` (a cube on the slide).

    Known properties: mobility 1 and 3 redundant constraints (a planar loop on spatial
    joints: Grübler-Kutzbach 6·3 − 20 = −2); slider velocity (offset 0)
    ``v_B = −r ω sin φ [1 + r cos φ / √(l² − r² sin² φ)]``; the rod's instant centre lies
    on the crank line OA and on the normal to the slide at B; the crank turns fully when
    ``rod > crank + |offset|``, else it rocks between the angles where the rod stands
    perpendicular to the slide.

    Parameters
    ----------
    crank_angle : float
        Crank angle φ of the input joint crank_pivot, from +x [rad].
    crank : float
        Crank length r = |OA| [m].
    rod : float
        Connecting-rod length l = |AB| [m].
    offset : float
        Offset e of the slide line y = e from the crank pivot [m].
    branch : int
        Assembly: +1 slider on the +x side of the crank pin, -1 on the -x side [-].
    link_radius : float
        Radius of the crank and rod cylinders (drawing and mass) [m].
    slider_size : float
        Edge length of the cubic slider (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Bodies ``crank``, ``rod``, ``slider``; input ``crank_pivot``.

    Raises
    ------
    MechanismError
        Non-positive lengths or sizes, ``branch`` not ±1, or a loop that cannot close at
        ``crank_angle`` (the message gives the reason).
    """
    _positive("slider_crank", link_radius=link_radius, slider_size=slider_size)
    o, a, b = slider_crank_points(crank_angle, crank, rod, offset, branch)
    half = 0.5 * float(slider_size)
    slider = Body(
        "slider",
        np.array([b, b + half * _X, b + half * _Y]),
        shape=Shape.box(b, [slider_size] * 3),
    )
    bodies = [
        rod_body("crank", o, a, radius=link_radius),
        rod_body("rod", a, b, radius=link_radius),
        slider,
    ]
    joints = [
        Joint("crank_pivot", "revolute", "ground", "crank", o, _Z),
        Joint("crank_pin", "revolute", "crank", "rod", a, _Z),
        Joint("wrist_pin", "revolute", "rod", "slider", b, _Z),
        Joint("slide", "prismatic", "ground", "slider", b, _X),
    ]
    return Mechanism(
        bodies, joints, input="crank_pivot", name="slider_crank",
        input_range=_full_turn(crank_angle), input_value=crank_angle,
    )


# --------------------------------------------------------------------------------- RSSR
def rssr_points(
    crank_angle: float,
    crank: float,
    coupler: float,
    rocker: float,
    ground: float,
    height: float = 0.0,
    twist: float = math.pi / 2,
    branch: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Joint points of an RSSR linkage assembled at the crank angle φ.

    The crank turns about the z-axis through the origin A0: ``B = r (cos φ, sin φ, 0)``.
    The rocker axis passes through ``D0 = (g, 0, h)`` with direction
    ``u = (0, −sin α, cos α)`` (z turned by the twist α about x), so the common
    perpendicular of the two axes is the x-axis segment at height h, of length g. The rocker
    tip is ``C = D0 + ρ (cos χ e1 + sin χ e2)`` with ``e1 = −x``, ``e2 = u × e1``, and the
    rocker angle χ solves ``|C − B| = l``.

    Parameters
    ----------
    crank_angle : float
        Crank angle φ from +x about +z [rad].
    crank, coupler, rocker : float
        Crank r = |A0 B|, coupler l = |B C| and rocker ρ = |D0 C| lengths [m], > 0.
    ground : float
        Distance g between the two revolute axes [m], > 0.
    height : float
        Height h of the common perpendicular above the crank plane [m].
    twist : float
        Angle α between the crank and rocker axes, in (0, π) [rad].
    branch : int
        Which of the two rocker angles χ, +1 or -1 [-].

    Returns
    -------
    A0, B, C, D0, u : ndarray, shape (3,)
        Crank pivot, ball centres B and C, rocker pivot, unit rocker axis.
    chi : float
        Rocker angle χ [rad].

    Raises
    ------
    MechanismError
        Non-positive lengths, twist outside (0, π), or a loop that cannot close at this
        crank angle.
    """
    _positive("rssr", crank=crank, coupler=coupler, rocker=rocker, ground=ground)
    _finite("rssr", height=height, crank_angle=crank_angle, twist=twist)
    if not 0.0 < twist < math.pi:
        raise MechanismError(f"rssr: twist must be in (0, pi), got {twist!r}")
    sign = _branch("rssr", branch)
    a0 = np.zeros(3)
    b = float(crank) * np.array([math.cos(crank_angle), math.sin(crank_angle), 0.0])
    d0 = np.array([float(ground), 0.0, float(height)])
    u = np.array([0.0, -math.sin(twist), math.cos(twist)])
    e1 = -_X
    e2 = np.cross(u, e1)
    w = d0 - b
    p, q = float(w @ e1), float(w @ e2)
    k = (coupler**2 - float(w @ w) - rocker**2) / (2.0 * rocker)
    amplitude = math.hypot(p, q)
    if amplitude < 1e-12 * max(crank, coupler, rocker, ground) or abs(k) >= amplitude:
        raise MechanismError(
            f"rssr: cannot close at crank_angle={crank_angle!r}: no rocker angle puts the "
            f"balls at the coupler distance {coupler} (crank={crank}, rocker={rocker}, "
            f"ground={ground}, height={height}, twist={twist})"
        )
    chi = math.atan2(q, p) + sign * math.acos(k / amplitude)
    c = d0 + rocker * (math.cos(chi) * e1 + math.sin(chi) * e2)
    return a0, b, c, d0, u, chi


@register("rssr", "RSSR spatial four-bar: revolute-spherical-spherical-revolute, with idle spin")
def rssr(
    *,
    crank_angle: float = 0.5,
    crank: float = 0.1,
    coupler: float = 0.4,
    rocker: float = 0.2,
    ground: float = 0.3,
    height: float = 0.15,
    twist: float = math.pi / 2,
    branch: int = 1,
    link_radius: float = 0.01,
) -> Mechanism:
    """RSSR linkage: ground - crank (R) - coupler (between two balls) - rocker (R) - ground.

    Frame and geometry of :func:`rssr_points`: the crank turns about z through the origin,
    the rocker about the axis u through (ground, 0, height). Joints ``A`` (revolute
    ground-crank, the input, coordinate φ), ``B`` (spherical crank-coupler), ``C``
    (spherical coupler-rocker), ``D`` (revolute ground-rocker). Bodies ``crank``,
    ``coupler``, ``rocker``.

    Known properties: Grübler-Kutzbach 6·3 − 16 = 2 = mobility, no redundant constraint;
    one freedom is the idle spin of the coupler about the line BC through its ball centres
    (crank and rocker at rest, coupler ISA = line BC with pitch 0), the other the
    input-output motion. With the defaults the crank turns fully (the loop closes for every
    φ).

    Parameters
    ----------
    crank_angle : float
        Crank angle φ of the input joint A, from +x about +z [rad].
    crank : float
        Crank length |A0 B| [m].
    coupler : float
        Coupler length |B C| between the ball centres [m].
    rocker : float
        Rocker length |D0 C| [m].
    ground : float
        Distance between the crank and the rocker axes (common perpendicular) [m].
    height : float
        Height of the common perpendicular above the crank plane z = 0 [m].
    twist : float
        Angle between the crank axis and the rocker axis, in (0, pi) [rad].
    branch : int
        Assembly branch of the rocker angle, +1 or -1 [-].
    link_radius : float
        Radius of the links' cylinders (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Bodies ``crank``, ``coupler``, ``rocker``; input ``A``.

    Raises
    ------
    MechanismError
        Non-positive lengths, twist outside (0, pi), ``branch`` not ±1, or a loop that
        cannot close at ``crank_angle`` (the message gives the reason).
    """
    _positive("rssr", link_radius=link_radius)
    a0, b, c, d0, u, _ = rssr_points(
        crank_angle, crank, coupler, rocker, ground, height, twist, branch
    )
    bodies = [
        rod_body("crank", a0, b, radius=link_radius, side=_Z),
        rod_body("coupler", b, c, radius=link_radius, side=_Z),
        rod_body("rocker", d0, c, radius=link_radius, side=u),
    ]
    joints = [
        Joint("A", "revolute", "ground", "crank", a0, _Z),
        Joint("B", "spherical", "crank", "coupler", b),
        Joint("C", "spherical", "coupler", "rocker", c),
        Joint("D", "revolute", "ground", "rocker", d0, u),
    ]
    return Mechanism(
        bodies, joints, input="A", name="rssr",
        input_range=_full_turn(crank_angle), input_value=crank_angle,
    )


# ------------------------------------------------------------------------------ helical
@register("helical", "A nut on a helical (screw) joint of given lead along z")
def helical(
    *,
    angle: float = 0.0,
    lead: float = 0.005,
    radius: float = 0.02,
    length: float = 0.05,
) -> Mechanism:
    """One body (a nut, drawn as a cylinder) on a helical joint to the ground along z.

    Joint ``screw`` (helical ground-nut, axis z through the origin; the input, coordinate
    the rotation angle φ). At φ the nut is turned by φ about z and advanced by
    ``lead φ / 2π`` along z from its position at φ = 0 (bottom face centred at the origin).

    Known properties: mobility 1, no redundant constraint; the nut's ISA is the z-axis with
    pitch ``lead / 2π`` per radian (5 mm per turn -> 7.958e-4 m/rad), for every φ.

    Parameters
    ----------
    angle : float
        Rotation φ of the input joint screw about +z [rad].
    lead : float
        Advance per turn along +z, non-zero (> 0: right-handed thread) [m/turn].
    radius : float
        Radius of the nut's cylinder (drawing and mass) [m].
    length : float
        Length of the nut's cylinder along z (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Body ``nut``; input ``screw``.

    Raises
    ------
    MechanismError
        Zero or non-finite lead, non-positive radius or length.
    """
    _finite("helical", lead=lead, angle=angle)
    if lead == 0:
        raise MechanismError("helical: lead must be non-zero (a zero lead is a revolute joint)")
    _positive("helical", radius=radius, length=length)
    rotation = _rotation(_Z, angle)
    base = np.array([0.0, 0.0, lead * angle / (2.0 * math.pi)])
    top = base + length * _Z
    points = np.array([base + radius * rotation @ _X, base, base + radius * rotation @ _Y, top])
    nut = Body("nut", points, shape=Shape.cylinder(base, top, radius))
    joints = [Joint("screw", "helical", "ground", "nut", np.zeros(3), _Z, lead=lead)]
    return Mechanism(
        [nut], joints, input="screw", name="helical",
        input_range=_full_turn(angle), input_value=angle,
    )


def _full_turn(value: float) -> tuple[float, float]:
    """Input range of a fully rotating crank: one turn starting at the assembled angle."""
    return (float(value), float(value) + 2.0 * math.pi)


# ---------------------------------------------------------------------------- free body
def free_body_rotation(angle: float) -> np.ndarray:
    """Attitude of the free body: rotation by ``angle`` about the axis (1, 1, 1)/√3.

    Parameters
    ----------
    angle : float
        Rotation angle [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        global_from_body rotation; its columns are the box's edge (principal) directions.
    """
    return _rotation(np.ones(3), angle)


@register("free_body", "Torque-free asymmetric rigid body (a box) with no joint: Poinsot motion")
def free_body(
    *,
    angle: float = 0.4,
    size_x: float = 0.3,
    size_y: float = 0.2,
    size_z: float = 0.1,
    density: float = 1000.0,
) -> Mechanism:
    """A rigid box connected to nothing (torque-free motion, Poinsot).

    The box's centre is at the origin; its edges, of lengths ``size_x > size_y > size_z`` by
    default (three distinct principal moments of inertia: an asymmetric body), lie along the
    columns of :func:`free_body_rotation` (``angle`` about (1, 1, 1)/√3). Characteristic
    points: the centre and the centres of three faces. No joints and no input.

    Known properties: mobility 6, no constraint; a velocity state with the centre of mass at
    rest has its ISA through the centre of mass with pitch 0; torque-free, the angular
    momentum is constant in space and ``ω · L / |L| = 2T / |L|`` is constant.

    Parameters
    ----------
    angle : float
        Attitude: rotation of the box about the axis (1, 1, 1)/sqrt(3) [rad].
    size_x : float
        Edge length along the first principal axis [m].
    size_y : float
        Edge length along the second principal axis [m].
    size_z : float
        Edge length along the third principal axis [m].
    density : float
        Density of the box [kg/m^3].

    Returns
    -------
    Mechanism
        Body ``body``; no joints, no input (built with ``allow_free=True``).

    Raises
    ------
    MechanismError
        Non-positive sizes or density.
    """
    _finite("free_body", angle=angle)
    _positive("free_body", size_x=size_x, size_y=size_y, size_z=size_z, density=density)
    rotation = free_body_rotation(angle)
    half = 0.5 * np.array([size_x, size_y, size_z], dtype=float)
    points = np.vstack([np.zeros(3), (rotation * half).T])
    body = Body(
        "body",
        points,
        shape=Shape.box(np.zeros(3), [size_x, size_y, size_z], rotation),
        density=float(density),
    )
    joints: Iterable[Joint] = ()
    return Mechanism([body], joints, input=None, name="free_body", allow_free=True)
