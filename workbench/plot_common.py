"""Shared pieces of :mod:`workbench.plot`: colours, body geometry, argument checks, 3D views.

Internal module: use :mod:`workbench.plot`. Everything here reads a
:class:`~workbench.trajectory.Trajectory`; nothing builds or simulates a model.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from workbench.errors import WorkbenchError
from workbench.mechanism import GROUND, Body

__all__ = [
    "PlotError",
    "BODY_AXIS_COLOR",
    "RELATIVE_AXIS_COLOR",
    "body_color",
    "body_polygons",
    "check_body",
    "check_bodies",
    "joint_positions",
    "check_steps",
    "moving_steps",
    "significant_motion",
    "MIN_RATE",
    "transform_points",
    "new_figure_3d",
    "set_equal_3d",
    "default_view",
    "clip_segment",
    "nice_floor",
    "save_figure",
]

#: Colour of body (absolute) screw axes, their triangles and translation arrows.
BODY_AXIS_COLOR = "#1f4fd8"
#: Colour of relative screw axes.
RELATIVE_AXIS_COLOR = "#d62020"

# Muted body colours that stay clear of the axis blue and red.
_BODY_COLORS = ("#e0b84f", "#8cc084", "#f0a04b", "#b5a58a", "#c5c56a", "#7fc6bc",
                "#d4a5c9", "#9e9e9e", "#a1887f", "#cfd88f")


class PlotError(WorkbenchError):
    """Invalid argument to a :mod:`workbench.plot` function (the message names it)."""


def body_color(index: int) -> str:
    """Face colour of body ``index`` (cycles through a muted palette without blue and red)."""
    return _BODY_COLORS[index % len(_BODY_COLORS)]


# --------------------------------------------------------------------------- arguments
def check_body(traj: Any, body: Any, name: str = "body") -> int:
    """Index of a moving body, or :class:`PlotError` naming argument ``name``."""
    names = tuple(traj.body_names)
    if not isinstance(body, str) or body not in names:
        raise PlotError(f"{name}: unknown body {body!r}; the bodies are {names}")
    return names.index(body)


def check_bodies(traj: Any, bodies: Iterable[str] | None) -> list[int]:
    """Indices of the selected bodies (all when ``None``)."""
    if bodies is None:
        return list(range(len(traj.body_names)))
    if isinstance(bodies, str):
        bodies = [bodies]
    out = [check_body(traj, b, "bodies") for b in bodies]
    if not out:
        raise PlotError("bodies: empty selection")
    return out


#: A body "moves" at a step when its motion rate is above this fraction of its largest rate.
MIN_RATE = 1e-3


def significant_motion(traj: Any, min_rate: float = MIN_RATE) -> np.ndarray:
    """Whether each body moves noticeably at each step, shape (M, B).

    The rate ``|ω|·ℓ + |v|`` (ℓ the body's size, v the velocity of its centre of mass) must
    exceed ``min_rate`` times its largest value over the run. Below it (e.g. the last step
    of a stroke, where velocities are round-off) the screw axis is numerically arbitrary and
    is not drawn.
    """
    sizes = np.array([max(float(np.ptp(np.asarray(b.points), axis=0).max()), 1e-12)
                      for b in traj.mechanism.bodies])
    rate = (np.linalg.norm(traj.angular_velocities, axis=-1) * sizes
            + np.linalg.norm(traj.velocities, axis=-1))
    top = rate.max(axis=0, initial=0.0)
    return (rate > min_rate * top) & (top > 0)


def moving_steps(traj: Any) -> np.ndarray:
    """Steps at which at least one body moves noticeably (else the whole run), shape (K,)."""
    idx = np.flatnonzero(significant_motion(traj).any(axis=1))
    return idx if idx.size else np.arange(traj.n_steps)


def check_steps(traj: Any, steps: Any, default: int = 4) -> np.ndarray:
    """Step indices to draw, shape (K,), sorted and unique.

    ``None``: ``default`` steps spread evenly over the steps where something moves (the
    last one included); an int ``n`` < 0 counts from the end as in Python indexing.
    """
    m = traj.n_steps
    if steps is None:
        cand = moving_steps(traj)
        pick = np.unique(np.round(np.linspace(0, cand.size - 1, min(default, cand.size))))
        return cand[pick.astype(int)]
    try:
        arr = np.atleast_1d(np.asarray(steps))
    except (TypeError, ValueError):
        raise PlotError(f"steps: expected step indices, got {steps!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise PlotError(f"steps: expected a non-empty sequence of integer indices, got {steps!r}")
    if np.any(arr >= m) or np.any(arr < -m):
        raise PlotError(f"steps: indices must be in [-{m}, {m - 1}] ({m} steps), got {steps!r}")
    return np.unique(np.where(arr < 0, arr + m, arr))


# --------------------------------------------------------------------------- geometry
def transform_points(traj: Any, k: int, b: int, points: np.ndarray) -> np.ndarray:
    """Points of body ``b`` given in the assembled configuration, moved to step ``k``.

    ``x = positions[k, b] + rotations[k, b] @ (x0 - c0)``; ``points`` shape (..., 3).
    """
    c0 = np.asarray(traj.mechanism.bodies[b].center_of_mass, dtype=float)
    x0 = np.asarray(points, dtype=float)
    return traj.positions[k, b] + (x0 - c0) @ traj.rotations[k, b].T


def _circle_frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = axis / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    e1 = np.cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def body_polygons(body: Body, segments: int = 16) -> list[np.ndarray]:
    """Faces of a body's shape in the assembled configuration, each of shape (P, 3).

    Polygon: the plate's face; box: six faces; cylinder: ``segments`` side quads and two
    caps; sphere: a coarse latitude-longitude mesh. Bodies without a shape: the triangle
    of their first three characteristic points.
    """
    shape = body.shape
    if shape is None:
        return [np.asarray(body.points[:3], dtype=float)]
    if shape.kind == "polygon":
        return [np.asarray(shape.vertices, dtype=float)]
    if shape.kind == "box":
        half = 0.5 * np.asarray(shape.size) * np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = np.asarray(shape.centre) + half @ np.asarray(shape.rotation).T
        quads = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4),
                 (1, 3, 7, 5))
        return [corners[list(q)] for q in quads]
    if shape.kind == "cylinder":
        a, b = np.asarray(shape.start), np.asarray(shape.end)
        e1, e2 = _circle_frame(b - a)
        ang = np.linspace(0.0, 2.0 * math.pi, segments + 1)
        ring = shape.radius * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
        faces = [np.array([a + ring[i], a + ring[i + 1], b + ring[i + 1], b + ring[i]])
                 for i in range(segments)]
        faces += [a + ring[:-1], b + ring[:-1]]
        return faces
    # sphere
    c, r = np.asarray(shape.centre), shape.radius
    th = np.linspace(0.0, math.pi, 7)
    ph = np.linspace(0.0, 2.0 * math.pi, 13)

    def pt(t: float, p: float) -> np.ndarray:
        return c + r * np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p),
                                 math.cos(t)])

    return [np.array([pt(th[i], ph[j]), pt(th[i + 1], ph[j]), pt(th[i + 1], ph[j + 1]),
                      pt(th[i], ph[j + 1])]) for i in range(6) for j in range(12)]


def joint_positions(traj: Any, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Joint points at step ``k``, shape (J, 3), and whether each joint touches the ground."""
    names = tuple(traj.body_names)
    pts, grounded = [], []
    for joint in traj.mechanism.joints:
        owner = joint.child if joint.child != GROUND else joint.parent
        p = np.asarray(joint.point, dtype=float)
        if owner != GROUND:
            p = transform_points(traj, k, names.index(owner), p)
        pts.append(p)
        grounded.append(GROUND in (joint.parent, joint.child))
    return np.reshape(np.array(pts, dtype=float), (-1, 3)), np.array(grounded, dtype=bool)


def clip_segment(a: np.ndarray, b: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Part of segment ``a``–``b`` inside the box [lo, hi] (Liang–Barsky), or None."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for i in range(3):
        if abs(d[i]) < 1e-15:
            if a[i] < lo[i] or a[i] > hi[i]:
                return None
            continue
        u0, u1 = (lo[i] - a[i]) / d[i], (hi[i] - a[i]) / d[i]
        if u0 > u1:
            u0, u1 = u1, u0
        t0, t1 = max(t0, u0), min(t1, u1)
        if t0 > t1:
            return None
    return a + t0 * d, a + t1 * d


def nice_floor(x: float) -> float:
    """Largest number of the form {1, 2, 5}·10^n not above ``x`` (x > 0)."""
    e = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**e <= x * (1 + 1e-12):
            return m * 10.0**e
    return 10.0**e


# --------------------------------------------------------------------------- 3D axes
def new_figure_3d(size: tuple[float, float] = (10.0, 7.5),
                  rect: Sequence[float] = (0.0, 0.07, 0.7, 0.87)) -> tuple[Figure, Any]:
    """A pyplot-free figure (never opens a window) with one 3D axes in ``rect``."""
    fig = Figure(figsize=size, layout="none")
    ax = fig.add_axes(rect, projection="3d")
    return fig, ax


def default_view(lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    """``view_init`` arguments that look along the thinnest direction of the scene, tilted.

    A mechanism in the x–y plane (the door's wall, planar linkages) is seen from +z with y
    up, from slightly above and to the side; otherwise z is up.
    """
    ext = np.asarray(hi) - np.asarray(lo)
    thin = int(np.argmin(ext))
    if thin == 2:  # x right, y up, z toward the viewer
        return {"elev": 24.0, "azim": -32.0, "vertical_axis": "y"}
    if thin == 0:  # y right, z up, x toward the viewer
        return {"elev": 24.0, "azim": -32.0, "vertical_axis": "z"}
    return {"elev": 24.0, "azim": -58.0, "vertical_axis": "z"}  # x right, z up


def set_equal_3d(ax: Any, lo: np.ndarray, hi: np.ndarray, pad: float = 0.04) -> None:
    """Limits [lo, hi] (padded) with equal scaling on the three axes, labels in metres."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    ext = hi - lo
    big = max(float(ext.max()), 1e-9)
    ext = np.maximum(ext, 0.06 * big)
    mid = 0.5 * (lo + hi)
    lo, hi = mid - 0.5 * ext * (1 + 2 * pad), mid + 0.5 * ext * (1 + 2 * pad)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_proj_type("persp", focal_length=0.6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.tick_params(labelsize=7)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.pane.set_alpha(0.25)
        axis.label.set_fontsize(9)


# --------------------------------------------------------------------------- output
def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, parent folders created) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        Output file, e.g. ``results/door/scene.png`` (PNG, PDF, SVG, ... by suffix).
    dpi : int, default 150
        Resolution of raster formats.

    Returns
    -------
    path : pathlib.Path
        The written file.
    """
    out = Path(path)
    if not out.suffix:
        raise PlotError(f"path: needs a file suffix such as .png, got {os.fspath(path)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        fig.savefig(out, dpi=dpi)
    finally:
        _close(fig)
    return out


def _close(fig: Figure) -> None:
    """Close a figure whether or not pyplot manages it."""
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None and fig.canvas.manager is not None:
        plt.close(fig)
    else:
        fig.clear()
