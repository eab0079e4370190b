"""The SO(3)/SE(3) logarithms of :mod:`workbench.screw.lie` against closed forms
(Rodrigues' rotation and the screw motion about a known axis)."""

from __future__ import annotations

import math

import numpy as np

from workbench.screw.lie import se3_log, so3_log


def test_so3_se3_log_against_closed_forms():
    rng = np.random.default_rng(5)
    near_pi = [math.pi - g for g in (1e-3, 1e-5, 1e-7, 1e-9)]
    for i in range(60):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        ang = near_pi[i % 4] if i >= 50 else rng.uniform(1e-9, 3.0)
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rot = np.eye(3) + math.sin(ang) * k + (1 - math.cos(ang)) * k @ k  # Rodrigues
        np.testing.assert_allclose(so3_log(rot), ang * axis, atol=1e-12)
        # screw motion: rotate about the axis through q, advance h·ang along it
        q, h = rng.normal(size=3), rng.normal()
        trans = (np.eye(3) - rot) @ q + h * ang * axis
        phi, rho = se3_log(rot, trans)
        np.testing.assert_allclose(phi, ang * axis, atol=1e-12)
        # ρ = velocity of the origin for a unit-time screw: −ω × q + h ω
        np.testing.assert_allclose(rho, -np.cross(ang * axis, q) + h * ang * axis, atol=1e-9)
