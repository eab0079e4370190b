"""Spatial closed loops: spherical four-bar, Bennett linkage, Sarrus linkage."""

from __future__ import annotations

import math

import numpy as np

from mechanisms import register, rod_body
from workbench.errors import MechanismError
from workbench.model import Body, Joint, Mechanism, Shape

__all__ = ["spherical_four_bar", "bennett", "bennett_theta2", "dh_frames", "sarrus"]


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) about the unit ``axis`` by ``angle`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


# --------------------------------------------------------------------- spherical four-bar
@register("spherical_four_bar", "Spherical four-bar: four revolute axes through one centre")
def spherical_four_bar(
    *,
    crank_angle: float = 0.8,
    ground: float = math.radians(70.0),
    crank: float = math.radians(25.0),
    coupler: float = math.radians(60.0),
    rocker: float = math.radians(50.0),
    branch: int = 1,
    radius: float = 1.0,
    link_radius: float = 0.02,
) -> Mechanism:
    """Spherical four-bar linkage; all joint axes pass through the origin O.

    The link "lengths" are the angles between the axes of a link's two joints. Joints ``A``
    (ground-crank), ``B`` (crank-coupler), ``C`` (coupler-rocker), ``D`` (rocker-ground);
    the joint points lie on the sphere of ``radius`` about O. Mobility 1, 3 redundant.

    Parameters
    ----------
    crank_angle : float
        Rotation of the crank about axis A from the plane of axes A and D [rad].
    ground : float
        Angle between axes A and D [rad].
    crank : float
        Angle between axes A and B [rad].
    coupler : float
        Angle between axes B and C [rad].
    rocker : float
        Angle between axes D and C [rad].
    branch : int
        Assembly branch, +1 or -1 [-].
    radius : float
        Radius of the sphere on which the joint points are placed [m].
    link_radius : float
        Radius of the links' cylinders (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Bodies ``crank``, ``coupler``, ``rocker``; input joint ``A``.
    """
    for label, value in (
        ("ground", ground),
        ("crank", crank),
        ("coupler", coupler),
        ("rocker", rocker),
    ):
        if not (0 < value < math.pi):
            raise MechanismError(f"spherical_four_bar: {label} must be in (0, pi), got {value!r}")
    if branch not in (1, -1):
        raise MechanismError(f"spherical_four_bar: branch must be +1 or -1, got {branch!r}")
    y = np.array([0.0, 1.0, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    a_axis = _rotation(y, -ground / 2) @ z
    d_axis = _rotation(y, ground / 2) @ z
    b_axis = _rotation(a_axis, crank_angle) @ (_rotation(y, crank) @ a_axis)
    cos_bd = float(b_axis @ d_axis)
    gram = np.array([[1.0, cos_bd], [cos_bd, 1.0]])
    normal = np.cross(b_axis, d_axis)
    if np.linalg.norm(normal) < 1e-12:
        raise MechanismError("spherical_four_bar: axes B and D coincide; the loop is undefined")
    xy = np.linalg.solve(gram, [math.cos(coupler), math.cos(rocker)])
    in_plane = xy[0] * b_axis + xy[1] * d_axis
    rest = 1.0 - float(in_plane @ in_plane)
    if rest < -1e-12:
        raise MechanismError(
            f"spherical_four_bar: cannot close at crank_angle={crank_angle!r} with "
            f"ground={ground}, crank={crank}, coupler={coupler}, rocker={rocker}"
        )
    c_axis = in_plane + branch * math.sqrt(max(rest, 0.0)) * normal / np.linalg.norm(normal)
    c_axis /= np.linalg.norm(c_axis)
    pa, pb, pc, pd = (radius * v for v in (a_axis, b_axis, c_axis, d_axis))
    origin = np.zeros(3)

    def link(name: str, p: np.ndarray, q: np.ndarray) -> Body:
        rod = rod_body(name, p, q, radius=link_radius)
        # third characteristic point: the centre O (on both joint axes of the link)
        return Body(name, np.array([p, q, origin]), shape=rod.shape)

    bodies = [link("crank", pa, pb), link("coupler", pb, pc), link("rocker", pd, pc)]
    joints = [
        Joint("A", "revolute", "ground", "crank", pa, a_axis),
        Joint("B", "revolute", "crank", "coupler", pb, b_axis),
        Joint("C", "revolute", "coupler", "rocker", pc, c_axis),
        Joint("D", "revolute", "ground", "rocker", pd, d_axis),
    ]
    return Mechanism(bodies, joints, input="A", name="spherical_four_bar")


# -------------------------------------------------------------------------------- Bennett
def bennett_theta2(theta1: float, alpha: float, beta: float) -> float:
    """Second joint angle of a Bennett linkage from the closure equation [rad].

    ``tan(theta1/2) tan(theta2/2) = sin((beta + alpha)/2) / sin((beta - alpha)/2)``.

    Parameters
    ----------
    theta1 : float
        First joint angle [rad], not a multiple of 2 pi.
    alpha, beta : float
        Twist angles of the links a and b [rad], alpha != beta.

    Returns
    -------
    float
        theta2 [rad] (meaningful modulo 2 pi).
    """
    ratio = math.sin((beta + alpha) / 2) / math.sin((beta - alpha) / 2)
    return 2 * math.atan2(ratio, math.tan(theta1 / 2))


def dh_frames(links: list[tuple[float, float]], thetas: list[float]) -> list[np.ndarray]:
    """Standard Denavit-Hartenberg frames ``F_i = T_1 ... T_i`` with offsets d = 0.

    Parameters
    ----------
    links : list of (a, alpha)
        Link length [m] and twist [rad] of each link i = 1..n.
    thetas : list of float
        Joint angles theta_i [rad], ``T_i = Rz(theta_i) Tx(a_i) Rx(alpha_i)``.

    Returns
    -------
    list of ndarray, shape (4, 4)
        ``F_0 = I, F_1, ..., F_n`` (homogeneous transforms, global_from_frame).
    """
    frames = [np.eye(4)]
    for (a, alpha), theta in zip(links, thetas, strict=True):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        t = np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        frames.append(frames[-1] @ t)
    return frames


@register("bennett", "Bennett linkage: the overconstrained spatial 4R loop")
def bennett(
    *,
    theta1: float = math.radians(50.0),
    a: float = 1.0,
    alpha: float = math.radians(40.0),
    beta: float = math.radians(70.0),
    b: float | None = None,
    link_radius: float = 0.02,
) -> Mechanism:
    """Bennett linkage in standard DH form (offsets 0): links (a, alpha), (b, beta) twice.

    Link 4 (b, beta) is the ground. Joint ``J1`` (ground-link1) is the z-axis through the
    origin; ``Ji`` is the z-axis of DH frame i-1. Closure: theta3 = -theta1,
    theta4 = -theta2 and :func:`bennett_theta2`. Mobility 1, 3 redundant constraints.

    Parameters
    ----------
    theta1 : float
        Input joint angle of ``J1`` [rad].
    a : float
        Length of links 1 and 3 [m].
    alpha : float
        Twist of links 1 and 3 [rad].
    beta : float
        Twist of links 2 and 4 [rad], != alpha.
    b : float or None
        Length of links 2 and 4 [m]; None: from Bennett's condition a/sin(alpha) = b/sin(beta).
    link_radius : float
        Radius of the links' cylinders (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Bodies ``link1``, ``link2``, ``link3``; input joint ``J1``.

    Raises
    ------
    MechanismError
        Bennett's condition violated by an explicit ``b``, or alpha == beta.
    """
    if not (a > 0 and 0 < alpha < math.pi and 0 < beta < math.pi):
        raise MechanismError(f"bennett: need a > 0 and twists in (0, pi), got {a}, {alpha}, {beta}")
    if math.isclose(alpha, beta):
        raise MechanismError("bennett: alpha and beta must differ")
    b_condition = a * math.sin(beta) / math.sin(alpha)
    if b is None:
        b = b_condition
    elif not math.isclose(b, b_condition, rel_tol=1e-9):
        raise MechanismError(
            f"bennett: b={b!r} violates Bennett's condition a/sin(alpha) = b/sin(beta) "
            f"(needs b={b_condition!r})"
        )
    theta2 = bennett_theta2(theta1, alpha, beta)
    links = [(a, alpha), (b, beta), (a, alpha), (b, beta)]
    frames = dh_frames(links, [theta1, theta2, -theta1, -theta2])
    if not np.allclose(frames[4], np.eye(4), atol=1e-9 * max(a, b, 1.0)):
        raise MechanismError(f"bennett: the loop does not close at theta1={theta1!r}")
    origins = [f[:3, 3] for f in frames[:4]]
    axes = [f[:3, 2] for f in frames[:4]]
    bodies = []
    for i in range(3):
        rod = rod_body(f"link{i + 1}", origins[i], origins[i + 1], radius=link_radius)
        third = origins[i] + 0.25 * a * axes[i]
        bodies.append(
            Body(f"link{i + 1}", np.array([origins[i], origins[i + 1], third]), shape=rod.shape)
        )
    names = ["ground", "link1", "link2", "link3", "ground"]
    joints = [
        Joint(f"J{i + 1}", "revolute", names[i], names[i + 1], origins[i], axes[i])
        for i in range(4)
    ]
    return Mechanism(
        bodies, joints, input="J1", name="bennett",
        # θ1 = kπ are folded (singular) configurations: the regular range around θ1
        input_range=(math.floor(theta1 / math.pi) * math.pi,
                     (math.floor(theta1 / math.pi) + 1) * math.pi),
        input_value=theta1,
    )


# --------------------------------------------------------------------------------- Sarrus
@register("sarrus", "Sarrus linkage: two legs of three parallel revolute joints")
def sarrus(
    *,
    angle: float = 0.6,
    link_length: float = 1.0,
    offset: float = 0.5,
    link_radius: float = 0.02,
    plate_thickness: float = 0.02,
) -> Mechanism:
    """Sarrus linkage: the top plate translates along z relative to the ground.

    Leg 1 lies in the plane y = 0 (joint axes along y), leg 2 in the plane x = 0 (axes
    along x); each leg is two links of ``link_length`` with joints at the base, the knee and
    the plate. Joints ``A1, K1, T1`` (leg 1) and ``A2, K2, T2`` (leg 2). Mobility 1,
    1 redundant constraint.

    Parameters
    ----------
    angle : float
        Angle of the lower links from the vertical [rad], in (0, pi/2).
    link_length : float
        Length of each leg link [m].
    offset : float
        Horizontal distance of the base and plate joints from the z-axis [m].
    link_radius : float
        Radius of the links' cylinders (drawing and mass) [m].
    plate_thickness : float
        Thickness of the top plate [m].

    Returns
    -------
    Mechanism
        Bodies ``lower1, upper1, lower2, upper2, plate``; input joint ``A1``.
    """
    if not (0 < angle < math.pi / 2):
        raise MechanismError(f"sarrus: angle must be in (0, pi/2), got {angle!r}")
    if not (link_length > 0 and offset > 0):
        raise MechanismError("sarrus: link_length and offset must be positive")
    height = 2 * link_length * math.cos(angle)
    reach = link_length * math.sin(angle)
    bodies: list[Body] = []
    joints: list[Joint] = []
    plate_points = []
    for leg, (radial, axis) in enumerate(
        (
            (np.array([1.0, 0, 0]), np.array([0, 1.0, 0])),
            (np.array([0, 1.0, 0]), np.array([1.0, 0, 0])),
        ),
        start=1,
    ):
        base = offset * radial
        knee = (offset + reach) * radial + np.array([0, 0, height / 2])
        top = offset * radial + np.array([0, 0, height])
        plate_points.append(top)
        bodies.append(rod_body(f"lower{leg}", base, knee, radius=link_radius, side=axis))
        bodies.append(rod_body(f"upper{leg}", knee, top, radius=link_radius, side=axis))
        joints += [
            Joint(f"A{leg}", "revolute", "ground", f"lower{leg}", base, axis),
            Joint(f"K{leg}", "revolute", f"lower{leg}", f"upper{leg}", knee, axis),
            Joint(f"T{leg}", "revolute", f"upper{leg}", "plate", top, axis),
        ]
    centre = np.array([0, 0, height])
    corners = centre + 1.2 * offset * np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]])
    plate = Body(
        "plate",
        np.array([plate_points[0], plate_points[1], centre]),
        shape=Shape.polygon(corners, plate_thickness),
    )
    return Mechanism(
        [*bodies, plate], joints, input="A1", name="sarrus",
        input_range=(0.0, math.pi / 2), input_value=angle,
    )
