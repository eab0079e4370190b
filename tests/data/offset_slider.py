"""Offset slider-crank: a crank turning a slider on a line beside its pivot.

A user's description file, outside the library: ``build(**params) -> Mechanism``.
"""

import math

import numpy as np

from workbench.errors import MechanismError
from workbench.model import Body, Joint, Mechanism, Shape


def build(*, crank: float = 0.1, rod: float = 0.35, offset: float = 0.03,
          angle: float = 0.7) -> Mechanism:
    """Offset slider-crank assembled at the crank angle.

    Parameters
    ----------
    crank : float
        Crank length A-B [m].
    rod : float
        Connecting rod length B-C [m].
    offset : float
        Distance of the slider's line from the crank pivot [m].
    angle : float
        Crank angle from the slider's line [rad].
    """
    b = np.array([crank * math.cos(angle), crank * math.sin(angle), 0.0])
    reach = rod**2 - (offset - b[1]) ** 2
    if reach <= 0:
        raise MechanismError(f"rod {rod} m cannot reach the slider line at offset {offset} m")
    c = np.array([b[0] + math.sqrt(reach), offset, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    up = 0.05 * z
    bodies = [
        Body("crank", [[0, 0, 0], b, up], shape=Shape.cylinder([0, 0, 0], b, 0.01)),
        Body("rod", [b, c, b + up], shape=Shape.cylinder(b, c, 0.008)),
        Body("slider", [c, c + [0.05, 0, 0], c + up],
             shape=Shape.box(c, [0.06, 0.03, 0.03])),
    ]
    joints = [
        Joint("A", "revolute", "ground", "crank", [0, 0, 0], z),
        Joint("B", "revolute", "crank", "rod", b, z),
        Joint("C", "revolute", "rod", "slider", c, z),
        Joint("P", "prismatic", "ground", "slider", c, [1.0, 0.0, 0.0]),
    ]
    return Mechanism(bodies, joints, input="A", input_range=(angle - 1.0, angle + 1.0),
                     input_value=angle)
