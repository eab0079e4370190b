"""Time plots of a run: pitch, axis position and validation errors per body.

Internal module: use :func:`workbench.draw.plot_time_series`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from workbench import screw
from workbench.draw.common import PlotError, check_bodies

__all__ = ["plot_time_series"]

_FLOOR = 1e-17  # errors below this are drawn at this value on the log scale


def _errors(closed: Any, other: Any, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle [rad] and distance [m] between two axis batches (M,), NaN outside ``mask``."""
    ok = mask & other.is_rotation
    ang = np.where(ok, screw.axis_angle(closed, other), np.nan)
    dist = np.where(ok, screw.axis_distance(closed, other), np.nan)
    return np.maximum(ang, _FLOOR), np.maximum(dist, _FLOOR)


def plot_time_series(traj: Any, report: Any = None, *, bodies: Any = None) -> Figure:
    """Pitch, axis position and validation errors of each body over the run.

    Rows: (1) pitch h [m/rad] of the closed-form ISA; (2) distance of the ISA from the
    body's centre of mass [m]; (3) angle [rad] and (4) distance [m] between the closed-form
    axis and the axis of the numerically differentiated twist (solid) and of the
    kinematic-mode projection (dashed), per step, log scale. Steps without a finite axis
    (translation, rest) and steps where a body barely turns (|ω| ≤ min_rate·max|ω|: its
    axis is round-off) are gaps, and for the numerical twists the first and last step are
    left out, as in :meth:`Trajectory.validate`. Row 2 switches to a log scale when axes
    near infinity (near-translations) dominate it.

    Parameters
    ----------
    traj : Trajectory
    report : ValidationReport, optional
        Its ``settings`` (``min_rate``, ``order``) are used and its worst values are printed
        in the title of the error rows; default ``min_rate = 1e-3``, ``order = 2``.
    bodies : sequence of str, optional
        Bodies to plot (default all).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    PlotError
        Unknown body.
    """
    idx = check_bodies(traj, bodies)
    settings = getattr(report, "settings", None) or {}
    if report is not None and not hasattr(report, "bodies"):
        raise PlotError(f"report: expected a ValidationReport, got {type(report).__name__}")
    min_rate = float(settings.get("min_rate", 1e-3))
    order = int(settings.get("order", 2))
    closed = traj.body_axes()
    numerical = traj.numerical_axes(order)
    modes = traj.mode_axes()
    _, _, valid = traj.numerical_twists(order)
    t = traj.time
    fig = Figure(figsize=(9.0, 10.0), layout="constrained")
    axs = fig.subplots(4, 1, sharex=True)
    colors = [f"C{i % 10}" for i in range(len(idx))]
    positive = False
    notes: list[str] = []
    lines: list[Any] = []
    spread: list[np.ndarray] = []
    # later bodies thinner, so that coinciding curves (symmetric bodies) stay visible
    width = np.linspace(2.8, 1.2, len(idx)) if len(idx) > 1 else np.array([1.6])
    for color, b in zip(colors, idx, strict=True):
        name = traj.body_names[b]
        c = closed[name]
        rot = c.is_rotation
        if not rot.any():
            notes.append(f"{name}: {'translation' if c.is_translation.any() else 'rest'}")
        rate = np.where(rot, c.magnitude, 0.0)
        turning = rate > min_rate * max(float(rate.max(initial=0.0)), 1e-300)
        lw = width[len(lines)]
        (line,) = axs[0].plot(t, np.where(turning, c.pitch, np.nan), color=color, lw=lw,
                              label=name)
        lines.append(line)
        x, n, r = c.point, c.direction, traj.positions[:, b]
        d = (r - x) - np.sum((r - x) * n, axis=-1, keepdims=True) * n
        dist_com = np.where(turning, np.linalg.norm(d, axis=-1), np.nan)
        spread.append(dist_com)
        axs[1].plot(t, dist_com, color=color, lw=lw)
        for other, mask, ls in ((numerical[name], turning & valid, "-"),
                                (modes[name], turning, "--")):
            ang, dist = _errors(c, other, mask)
            positive |= bool(np.isfinite(ang).any() or np.isfinite(dist).any())
            axs[2].plot(t, ang, color=color, lw=1.0, ls=ls)
            axs[3].plot(t, dist, color=color, lw=1.0, ls=ls)
    axs[0].set_ylabel("pitch h [m/rad]")
    axs[0].axhline(0.0, color="0.6", lw=0.6)
    axs[1].set_ylabel("distance of the ISA\nfrom the centre of mass [m]")
    axs[2].set_ylabel("axis angle error [rad]")
    axs[3].set_ylabel("axis distance error [m]")
    axs[3].set_xlabel("time t [s]")
    if positive:
        for a in axs[2:]:
            a.set_yscale("log")
        axs[3].text(0.99, 0.02, f"values ≤ {_FLOOR:g} drawn at {_FLOOR:g}",
                    transform=axs[3].transAxes, ha="right", va="bottom", fontsize=7,
                    color="0.4")
    dist = np.concatenate(spread) if spread else np.array([])
    dist = dist[np.isfinite(dist) & (dist > 0)]
    if dist.size and dist.max() > 20.0 * np.percentile(dist, 90):
        axs[1].set_yscale("log")  # axes near infinity (near-translations) dominate
    for a in axs:
        a.grid(True, alpha=0.3)
    axs[0].legend(loc="best", fontsize=8, ncol=min(len(idx), 5),
                  title="; ".join(notes) if notes else None, title_fontsize=8)
    style = [Line2D([], [], color="0.3", ls="-", label="closed form vs numerical twists"),
             Line2D([], [], color="0.3", ls="--", label="closed form vs kinematic modes")]
    axs[2].legend(handles=style, loc="best", fontsize=8)
    title = f"{traj.mechanism.name}: screw axes over the run"
    if report is not None:
        wn, wm = report.worst("numerical"), report.worst("modes")
        axs[2].set_title(f"worst: vs numerical {wn['angle']:.2e} rad, {wn['distance']:.2e} m; "
                         f"vs modes {wm['angle']:.2e} rad, {wm['distance']:.2e} m",
                         fontsize=9)
    fig.suptitle(title, fontsize=12)
    return fig
