"""A body turning about a constant screw, the closed-form motion the measure tests use."""

from __future__ import annotations

import numpy as np


def rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (M, 3, 3) about a unit axis by angles (M,)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    a = np.asarray(angle, dtype=float)[:, None, None]
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


#: A constant screw: axis direction, a point of it, pitch [m/rad], rate [rad/s].
N = np.array([1.0, 2.0, 2.0]) / 3.0
C = np.array([0.1, -0.2, 0.05])
H = 0.02
W = 1.5
CLUSTER = np.array([[0.3, 0.0, 0.0], [0.35, 0.08, 0.0], [0.3, 0.05, 0.07], [0.38, 0.02, 0.05]])


def screw_markers(t: np.ndarray, cluster: np.ndarray = CLUSTER) -> np.ndarray:
    """Markers (M, K, 3) of a body turning about the constant screw (N, C, H, W)."""
    r = rodrigues(N, W * t)
    return (np.einsum("mij,kj->mki", r, cluster - C) + C
            + (H * W * t)[:, None, None] * N)
