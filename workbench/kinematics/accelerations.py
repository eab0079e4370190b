"""Acceleration-level constraints at one configuration of the nodal method.

Every joint row is a velocity constraint ``J(q) · x = 0`` on the body twists ``x``; along a
motion it holds at every instant, so its time derivative does too:

    J(q) · ẋ = −J̇(q, x) · x =: −γ(q, x)

(the paper's ``C · u = 0`` differentiated: ``C · ü = −Ċ · u̇``). ``ẋ = [α, a]`` per body is
the angular acceleration and the acceleration of the body's reference point. The rows and
their bias ``γ`` come from their one home, :mod:`workbench.kinematics.rows`
(:func:`~workbench.kinematics.rows.row_bias`). A driven input adds its driven component as a
row with the right-hand side ``q̈`` (the input acceleration).
:func:`configuration_accelerations` solves them at one configuration of the kinematic
analysis (:class:`~workbench.kinematics.KinematicAnalysis`) for a given input rate and input
acceleration (the analysis does not call back: this module reads it, one way); a recorded
motion solves them at every stored state with the applied forces
(:mod:`workbench.motion.second_order`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import MechanismError
from workbench.kinematics.constraints import body_poses
from workbench.kinematics.rows import (
    constraint_rows,
    row_bias,
    row_blocks,
    row_table,
)

if TYPE_CHECKING:  # pragma: no cover
    from workbench.kinematics.analysis import KinematicAnalysis

__all__ = [
    "ConfigurationAccelerations",
    "configuration_accelerations",
]


@dataclass(frozen=True)
class ConfigurationAccelerations:
    """Velocities and accelerations of a configuration for a given input rate and acceleration.

    Attributes
    ----------
    twists_com : ndarray, shape (B, 6)
        ``[ω, v_com]`` per body: the modes' least-norm combination with the input rate.
    accelerations_com : ndarray, shape (B, 6)
        ``[α, a_com]`` per body: the least-norm solution (rotations weighted by the body
        size) of the acceleration constraints with the input acceleration; unique when the
        input drives every freedom (mobility 1).
    residual : float
        ``max |J ẋ + γ − rhs|`` over all rows (redundant ones included), the rounding of
        the solve [rad/s², m/s²].
    """

    twists_com: np.ndarray
    accelerations_com: np.ndarray
    residual: float


def configuration_accelerations(
    analysis: KinematicAnalysis, input_rate: float = 1.0, input_acceleration: float = 0.0,
) -> ConfigurationAccelerations:
    """Accelerations at the analysed configuration for an input rate and input acceleration.

    Solves ``J ẋ = −γ`` with the input's driven component as an extra row
    ``J_d ẋ = q̈ − γ_d`` (module docstring), at the configuration of ``analysis``, from the
    velocity with input rate ``q̇`` (least-norm combination of its modes).

    Parameters
    ----------
    analysis : KinematicAnalysis
        The configuration and its modes; its mechanism needs a drivable input joint.
    input_rate : float, default 1
        ``q̇`` of the input joint's driven component [rad/s or m/s].
    input_acceleration : float, default 0
        ``q̈`` [rad/s² or m/s²].

    Returns
    -------
    ConfigurationAccelerations
        Twists and accelerations at the centres of mass.

    Raises
    ------
    MechanismError
        No input joint, an input without a single driven coordinate, mobility 0, or an
        input-singular configuration (the input has zero rate in every mode).
    """
    mech = analysis.mechanism
    if mech.input is None:
        raise MechanismError("accelerations: the mechanism has no designated input joint")
    joint = mech.joint(mech.input)
    comp = joint.driven_component
    if comp is None:
        raise MechanismError(
            f"accelerations: input joint {joint.name!r} ({joint.kind}) has no single driven "
            "coordinate")
    for name, value in (("input_rate", input_rate), ("input_acceleration", input_acceleration)):
        if not np.isfinite(float(value)):
            raise MechanismError(f"accelerations: {name} must be finite, got {value!r}")

    rows = constraint_rows(mech, drive_input=True)  # the drive row first
    table = row_table(mech, rows)
    nb = len(mech.bodies)
    nodes = None if analysis.at_assembly else analysis.node_positions
    rotation, _ = body_poses(mech, nodes)
    com = analysis.center_of_mass_positions
    jac = row_blocks(table, com[None], rotation[None]).dense()[0]
    if analysis.mobility == 0:
        raise MechanismError(f"accelerations: {mech.name!r} has mobility 0: nothing moves")
    modes = analysis.twists_com().reshape(analysis.mobility, 6 * nb).T  # (6B, k)
    q, _ = np.linalg.qr(modes)
    rates = jac[0] @ q
    norm2 = float(rates @ rates)
    if norm2 <= 1e-18 * max(1.0, float(np.abs(jac[0]).max()) ** 2):
        raise MechanismError(
            f"accelerations: input joint {joint.name!r} has zero rate in every mode "
            "(input-singular configuration)")
    x = (q @ (rates * (float(input_rate) / norm2))).reshape(nb, 6)
    gamma = row_bias(table, com[None], rotation[None], x[None, :, :3], x[None, :, 3:])[0]
    rhs = -gamma
    rhs[0] += float(input_acceleration)
    # least norm with rotations weighted by the body size (|L α|² + |a|²)
    scale = np.ones((nb, 6))
    scale[:, :3] = 1.0 / np.maximum(analysis.body_scale, 1e-300)[:, None]
    d = scale.ravel()
    sol, *_ = np.linalg.lstsq(jac * d[None, :], rhs, rcond=1e-12)
    acc = sol * d
    residual = float(np.abs(jac @ acc - rhs).max(initial=0.0))
    return ConfigurationAccelerations(x, acc.reshape(nb, 6), residual)
