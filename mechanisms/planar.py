"""Planar mechanisms built from spatial joints: the four-bar linkage."""

from __future__ import annotations

import math

import numpy as np

from mechanisms import register, rod_body
from workbench.errors import MechanismError
from workbench.model import Joint, Mechanism

__all__ = ["four_bar", "four_bar_points"]

_Z = np.array([0.0, 0.0, 1.0])


def four_bar_points(
    crank_angle: float,
    ground: float,
    crank: float,
    coupler: float,
    rocker: float,
    branch: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint points of a planar four-bar assembled at ``crank_angle`` (in the xy plane).

    Parameters
    ----------
    crank_angle : float
        Angle of the crank from the ground line (+x) [rad].
    ground, crank, coupler, rocker : float
        Link lengths [m], > 0.
    branch : int
        +1: coupler-rocker joint C to the left of the line B -> D ("open" assembly for
        the default lengths); -1: the other assembly.

    Returns
    -------
    A, B, C, D : ndarray, shape (3,)
        Ground pivot of the crank (origin), crank-coupler, coupler-rocker, ground pivot of
        the rocker ``(ground, 0, 0)`` [m].

    Raises
    ------
    MechanismError
        The loop cannot close at this crank angle (names the parameters).
    """
    for label, value in (
        ("ground", ground),
        ("crank", crank),
        ("coupler", coupler),
        ("rocker", rocker),
    ):
        if not (value > 0 and math.isfinite(value)):
            raise MechanismError(f"four_bar: {label} length must be positive, got {value!r}")
    if branch not in (1, -1):
        raise MechanismError(f"four_bar: branch must be +1 or -1, got {branch!r}")
    a = np.zeros(3)
    d = np.array([ground, 0.0, 0.0])
    b = crank * np.array([math.cos(crank_angle), math.sin(crank_angle), 0.0])
    bd = d - b
    dist = float(np.linalg.norm(bd))
    scale = max(ground, crank, coupler, rocker)
    if dist < 1e-12 * scale:
        raise MechanismError("four_bar: crank tip lies on the rocker pivot; the loop is undefined")
    x = (coupler**2 - rocker**2 + dist**2) / (2 * dist)
    h2 = coupler**2 - x**2
    if h2 < -1e-12 * scale**2:
        raise MechanismError(
            f"four_bar: cannot close at crank_angle={crank_angle!r} with ground={ground}, "
            f"crank={crank}, coupler={coupler}, rocker={rocker}"
        )
    h = math.sqrt(max(h2, 0.0))
    e = bd / dist
    c = b + x * e + branch * h * np.cross(_Z, e)
    return a, b, c, d


@register("four_bar", "Planar four-bar linkage on four spatial revolute joints")
def four_bar(
    *,
    crank_angle: float = 0.6,
    ground: float = 1.0,
    crank: float = 0.4,
    coupler: float = 1.0,
    rocker: float = 0.8,
    branch: int = 1,
    input_joint: str = "A",
    link_radius: float = 0.02,
) -> Mechanism:
    """Planar four-bar linkage: ground - crank - coupler - rocker, revolute joints along z.

    Joints ``A`` (ground-crank at the origin), ``B`` (crank-coupler), ``C``
    (coupler-rocker), ``D`` (rocker-ground at ``(ground, 0, 0)``). With spatial revolute
    joints it has mobility 1 and 3 redundant constraints.

    Parameters
    ----------
    crank_angle : float
        Crank angle from the ground line [rad].
    ground : float
        Distance between the ground pivots A and D [m].
    crank : float
        Crank length A-B [m].
    coupler : float
        Coupler length B-C [m].
    rocker : float
        Rocker length D-C [m].
    branch : int
        Assembly branch, +1 or -1 [-].
    input_joint : str
        Name of the input joint, ``"A"`` (crank) or ``"D"`` (rocker) [-].
    link_radius : float
        Radius of the links' cylinders (drawing and mass) [m].

    Returns
    -------
    Mechanism
        Bodies ``crank``, ``coupler``, ``rocker``.
    """
    if input_joint not in ("A", "B", "C", "D"):
        raise MechanismError(
            f"four_bar: input_joint must be one of A, B, C, D, got {input_joint!r}"
        )
    a, b, c, d = four_bar_points(crank_angle, ground, crank, coupler, rocker, branch)
    bodies = [
        rod_body("crank", a, b, radius=link_radius),
        rod_body("coupler", b, c, radius=link_radius),
        rod_body("rocker", d, c, radius=link_radius),
    ]
    joints = [
        Joint("A", "revolute", "ground", "crank", a, _Z),
        Joint("B", "revolute", "crank", "coupler", b, _Z),
        Joint("C", "revolute", "coupler", "rocker", c, _Z),
        Joint("D", "revolute", "ground", "rocker", d, _Z),
    ]
    crank_range = (
        crank_angle_range(crank_angle, ground, crank, coupler, rocker, branch)
        if input_joint == "A" else None
    )
    return Mechanism(
        bodies, joints, input=input_joint, name="four_bar",
        input_range=crank_range, input_value=crank_angle if crank_range else None,
    )


def crank_angle_range(
    crank_angle: float, ground: float, crank: float, coupler: float, rocker: float,
    branch: int = 1,
) -> tuple[float, float]:
    """The interval of crank angles around ``crank_angle`` in which the four-bar closes.

    A full turn ``(φ, φ + 2π)`` for a crank that rotates fully (Grashof with the crank
    shortest), else the interval between the two limit positions, found by sampling and
    bisection to 1e-12 rad.

    Parameters
    ----------
    crank_angle, ground, crank, coupler, rocker, branch
        As for :func:`four_bar`.

    Returns
    -------
    range : tuple of float
        (low, high) [rad], low <= crank_angle <= high.
    """

    def closes(phi: float) -> bool:
        try:
            four_bar_points(phi, ground, crank, coupler, rocker, branch)
        except MechanismError:
            return False
        return True

    n = 720
    step = 2 * math.pi / n
    ends = []
    for sign in (-1.0, 1.0):
        inside = crank_angle
        for k in range(1, n + 1):
            phi = crank_angle + sign * k * step
            if not closes(phi):
                lo, hi = inside, phi  # closes at lo, not at hi
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if closes(mid) else (lo, mid)
                    if abs(hi - lo) < 1e-12:
                        break
                ends.append(lo)
                break
            inside = phi
        else:
            return (crank_angle, crank_angle + 2 * math.pi)
    return (min(ends), max(ends))
