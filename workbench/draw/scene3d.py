"""The 3D scene of the paper's Fig. 1 (bodies, screw axes, pitch triangles) and its animation.

Internal module: use :func:`workbench.draw.plot_scene` and :func:`workbench.draw.animate`.

Drawing rules (the legend and caption of every figure repeat them)
-----------------------------------------------------------------
* Bodies are drawn from their shapes at each chosen step; earlier configurations fainter.
* A body's ISA is a blue line, a relative ISA (body j w.r.t. body i) a red one. Each line is
  the segment of length ``axis_length`` (default: the scene size, the largest extent of the
  bodies over the drawn steps) centred on the foot F of the perpendicular from the body's
  centre of mass c (for a relative axis: the midpoint of the two centres). Axes whose foot
  lies more than ``axis_length / 2`` outside the bodies' bounding box are not drawn (they
  are counted in the caption).
* The triangle (c, F − w/2·n, F + w/2·n) links each axis to its body; its base
  ``w = k·|h|`` along the axis shows the pitch h [m/rad], with the scale k [m per m/rad]
  stated in the legend. Filled: h > 0 (right-handed screw); hatched: h < 0; h ≈ 0 (base
  below 0.5 % of ``axis_length``): a thin line c–F and a dot at F. The default k is a
  1-2-5 number mapping the largest |h| drawn (at least 1 % of ``axis_length`` per rad, so
  that round-off pitches stay invisible) to 0.3·``axis_length``.
* A pure translation is an arrow at the body's centre of mass; rest is drawn as nothing, and
  so is the axis of a body whose rate is below ``workbench.motion.scene.MIN_RATE`` (1e-3) of its
  largest over the run (its axis is round-off; see ``significant_motion``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from workbench.draw.common import (
    BODY_AXIS_COLOR,
    RELATIVE_AXIS_COLOR,
    PlotError,
    body_color,
    check_steps,
    default_view,
    joint_positions,
    new_figure_3d,
    nice_floor,
    set_equal_3d,
    transform_points,
)
from workbench.motion.scene import (
    SMALL_BASE,
    AxisPrimitive,
    Scene,
    prepare_scene,
    scene_limits,
    step_primitives,
)

__all__ = ["plot_scene", "animate"]

# --------------------------------------------------------------------------- drawing
def _draw_bodies(ax: Any, scene: Scene, k: int, fade: float, label: bool = False) -> None:
    traj = scene.traj
    for b, faces in zip(scene.bodies, scene.faces, strict=True):
        body = traj.mechanism.bodies[b]
        moved = [transform_points(traj, k, b, f) for f in faces]
        kind = body.shape.kind if body.shape is not None else "polygon"
        face_alpha = (0.06 + 0.5 * fade**2) if kind == "polygon" else (0.1 + 0.7 * fade**2)
        edge = "none" if kind in ("cylinder", "sphere") else to_rgba("0.2", 0.15 + 0.75 * fade**2)
        coll = Poly3DCollection(moved, facecolors=to_rgba(body_color(b), face_alpha),
                                edgecolors=edge, linewidths=0.8)
        coll.set_gid(f"body:{body.name}:{k}")
        ax.add_collection3d(coll)
        if kind == "cylinder":
            ends = transform_points(traj, k, b, np.array([body.shape.start, body.shape.end]))
            ax.plot(*ends.T, color=body_color(b), lw=3.0, alpha=0.4 + 0.6 * fade,
                    solid_capstyle="round")


def _draw_labels(ax: Any, scene: Scene, k: int) -> None:
    """Body names at the centres of mass and joint points (ground joints as squares)."""
    traj = scene.traj
    for b in scene.bodies:
        ax.text(*traj.positions[k, b], f"  {traj.body_names[b]}", fontsize=9,
                fontweight="bold", color="0.1")
    ax.scatter(*traj.positions[k, scene.bodies].T, s=12, c="0.1", depthshade=False)
    pts, grounded = joint_positions(traj, k)
    if pts.size:
        ax.scatter(*pts[~grounded].T, s=18, facecolors="white", edgecolors="0.1",
                   depthshade=False)
        ax.scatter(*pts[grounded].T, s=34, c="0.1", marker="s", depthshade=False)


def _draw_primitive(ax: Any, p: AxisPrimitive, fade: float) -> None:
    alpha = 0.25 + 0.75 * fade**2
    if p.arrow is not None:
        q = ax.quiver(*p.arrow[0], *p.arrow[1], color=p.color, lw=2.5, alpha=alpha,
                      arrow_length_ratio=0.3)
        q.set_gid(f"{p.kind}-translation")
        return
    if p.segment is not None:
        (line,) = ax.plot(*np.array(p.segment).T, color=p.color, lw=0.8 + 1.6 * fade**2,
                          alpha=alpha)
        line.set_gid(f"{p.kind}-axis")
    tri = p.triangle
    if p.pitch_sign == 0:
        ax.plot(*tri[:2].T, color=p.color, lw=0.8, alpha=0.8 * alpha)
        ax.scatter(*tri[1], s=14, color=p.color, alpha=alpha, depthshade=False)
        return
    face = to_rgba(p.color, 0.3 * alpha) if p.pitch_sign > 0 else "none"
    coll = Poly3DCollection([tri], facecolors=face, edgecolors=to_rgba(p.color, alpha),
                            linewidths=1.0, hatch=None if p.pitch_sign > 0 else "////")
    coll.set_gid(f"{p.kind}-triangle")
    ax.add_collection3d(coll)


def _draw_paths(ax: Any, scene: Scene) -> None:
    traj = scene.traj
    for b in scene.bodies:
        ax.plot(*traj.positions[:, b].T, color=body_color(b), lw=1.0, ls=":", alpha=0.9)


def _legend_handles(scene: Scene, prims: list[AxisPrimitive]) -> list[Any]:
    """Legend entries for what is drawn: axis kinds, pitch encodings, translations."""
    signs = {p.pitch_sign for p in prims if p.triangle is not None}
    handles = [Line2D([], [], color=BODY_AXIS_COLOR, lw=2.2, label="body ISA")]
    if any(p.kind == "relative" for p in prims):
        handles.append(Line2D([], [], color=RELATIVE_AXIS_COLOR, lw=2.2,
                              label="relative ISA (joined bodies)"))
    tri = dict(color=BODY_AXIS_COLOR, ls="none", markersize=11, marker="<")
    if 1 in signs:
        handles.append(Line2D([], [], markerfacecolor=to_rgba(BODY_AXIS_COLOR, 0.35), **tri,
                              label="h > 0 (right-handed)"))
    if -1 in signs:
        handles.append(Patch(facecolor="none", edgecolor=BODY_AXIS_COLOR, hatch="////",
                             label="h < 0 (left-handed)"))
    if scene.scale is not None and signs - {0}:
        ref = nice_floor(0.3 * scene.length / scene.scale)
        handles.append(Line2D([], [], ls="none", label=f"triangle base = {scene.scale:g}·|h|\n"
                              f"(|h| = {ref:g} m/rad → {scene.scale * ref:.3g} m)"))
    if 0 in signs:
        small = "h = 0" if scene.scale is None else \
            f"|h| < {SMALL_BASE * scene.length / scene.scale:.2g} m/rad"
        handles.append(Line2D([], [], color=BODY_AXIS_COLOR, marker="o", markersize=4, lw=0.8,
                              label=f"{small}: line to the foot"))
    if any(p.arrow is not None for p in prims):
        handles.append(Line2D([], [], color=BODY_AXIS_COLOR, marker=">", lw=2.5,
                              label="pure translation"))
    return handles


def _caption(scene: Scene, times: np.ndarray) -> str:
    ts = ", ".join(f"{t:.3g}" for t in times)
    text = (f"Configurations at t = {ts} s (earlier ones fainter). Triangles link each axis "
            f"to its body's centre of mass (relative: midpoint of the two); axes drawn over "
            f"{scene.length:.3g} m around the foot of the perpendicular.")
    if scene.off_view:
        text += f" {scene.off_view} axes far outside the scene not drawn."
    return text


def _setup_axes(ax: Any, scene: Scene, lo: np.ndarray, hi: np.ndarray, view: Any) -> None:
    set_equal_3d(ax, lo, hi)
    opts = default_view(scene.lo, scene.hi)
    if view is not None:
        try:
            opts["elev"], opts["azim"] = (float(v) for v in view)
        except (TypeError, ValueError):
            raise PlotError(f"view: expected (elevation, azimuth) in degrees, "
                            f"got {view!r}") from None
    ax.view_init(**opts)


# --------------------------------------------------------------------------- public
def plot_scene(
    traj: Any,
    steps: Any = None,
    *,
    bodies: Any = None,
    relative: Any = "joined",
    ax: Any = None,
    axis_length: float | None = None,
    title: str | None = None,
    pitch_scale: float | None = None,
    view: tuple[float, float] | None = None,
) -> Figure:
    """Several configurations of a motion with body (blue) and relative (red) screw axes.

    The paper's Fig. 1: bodies drawn from their shapes, each ISA a line, each axis linked
    to its body by a triangle whose base shows the pitch (rules: module docstring of
    :mod:`workbench.draw.scene3d`, repeated in the legend and caption).

    Parameters
    ----------
    traj : Trajectory
        The recorded motion (M steps, B bodies).
    steps : int or sequence of int, optional
        Step indices to draw (negative count from the end). Default: 4 steps spread evenly
        over the steps where something moves.
    bodies : sequence of str, optional
        Bodies to draw (default all).
    relative : {"joined", "all"}, None or sequence of (str, str), default "joined"
        Relative axes: of the pairs of moving bodies sharing a joint (pairs with the ground
        are the body axes themselves), of all pairs of drawn bodies, none, or the given
        pairs (``"ground"`` allowed).
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Axes to draw into (its figure is returned); default: a new figure with the legend
        and caption beside the axes.
    axis_length : float, optional
        Length of each drawn axis segment [m]; default the scene size.
    title : str, optional
        Default: the mechanism's name.
    pitch_scale : float, optional
        Triangle base per pitch, k in ``w = k·|h|`` [m per m/rad]; default: a 1-2-5 number
        that maps the largest |h| drawn (at least 0.01 ``axis_length`` per rad) to about
        0.3 ``axis_length``. Pass the same value to compare figures.
    view : (float, float), optional
        (elevation, azimuth) in degrees; default looks along the thinnest direction of the
        scene (for the door: at the wall from the user side, from above).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    PlotError
        Unknown body, step out of range, malformed ``relative``, bad lengths.
    """
    k_steps = check_steps(traj, steps)
    scene = prepare_scene(traj, k_steps, bodies, relative, axis_length, pitch_scale)
    own = ax is None
    if own:
        fig, ax = new_figure_3d()
    else:
        fig = ax.get_figure()
    n = len(k_steps)
    prims = [step_primitives(scene, int(k)) for k in k_steps]
    # Bodies first, then all axes on top (no depth sorting of axes against the translucent
    # panels: an axis is never hidden behind a body).
    ax.computed_zorder = False
    _draw_paths(ax, scene)
    for i, k in enumerate(k_steps):
        _draw_bodies(ax, scene, int(k), (i + 1) / n, label=False)
    for i, pk in enumerate(prims):
        for p in pk:
            _draw_primitive(ax, p, (i + 1) / n)
    _draw_labels(ax, scene, int(k_steps[-1]))
    lo, hi = scene_limits(scene, [p for pk in prims for p in pk])
    _setup_axes(ax, scene, lo, hi, view)
    ax.set_title(title if title is not None else
                 f"{traj.mechanism.name}: instantaneous screw axes", fontsize=12)
    handles = _legend_handles(scene, [p for pk in prims for p in pk])
    caption = _caption(scene, traj.time[k_steps])
    if own:
        fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.7, 0.9), fontsize=9,
                   frameon=False, handlelength=2.2, title="blue: bodies, red: relative",
                   title_fontsize=9)
        fig.text(0.02, 0.015, caption, fontsize=8, wrap=True, color="0.2")
    else:
        ax.legend(handles=handles, loc="upper left", fontsize=7)
    return fig


def animate(
    traj: Any,
    path: str | os.PathLike,
    *,
    fps: int = 20,
    frames: int = 60,
    relative: Any = "joined",
    bodies: Any = None,
    axis_length: float | None = None,
    pitch_scale: float | None = None,
    dpi: int = 80,
) -> Path:
    """Animation of a run with the screw axes moving (GIF via Pillow; MP4 via ffmpeg).

    Parameters
    ----------
    traj : Trajectory
    path : str or os.PathLike
        Output file; ``.gif`` (Pillow) or ``.mp4`` (needs ``ffmpeg`` on the PATH).
    fps : int, default 20
        Frames per second.
    frames : int, default 60
        Number of frames, spread evenly over the run (steps repeat when the run has fewer).
    relative, bodies, axis_length, pitch_scale
        As in :func:`plot_scene`; limits and pitch scale are fixed over the whole run.
    dpi : int, default 80
        Resolution.

    Returns
    -------
    path : pathlib.Path
        The written file (``frames`` frames).

    Raises
    ------
    PlotError
        Unsupported suffix, ``.mp4`` without ffmpeg, ``frames`` or ``fps`` < 1, bad bodies.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise PlotError(f"path: expected a .gif or .mp4 file, got {os.fspath(path)!r}")
    if suffix == ".mp4" and (shutil.which("ffmpeg") is None
                             or not animation.writers.is_available("ffmpeg")):
        raise PlotError(f"path: writing {out.name!r} needs ffmpeg, which is not installed; "
                        f"use a .gif path instead")
    for name, val in (("frames", frames), ("fps", fps)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
            raise PlotError(f"{name}: expected a positive integer, got {val!r}")
    steps = np.round(np.linspace(0, traj.n_steps - 1, int(frames))).astype(int)
    scene = prepare_scene(traj, np.unique(steps), bodies, relative, axis_length, pitch_scale)
    prims = {int(k): step_primitives(scene, int(k)) for k in np.unique(steps)}
    flat = [p for pk in prims.values() for p in pk]
    lo, hi = scene_limits(scene, flat)
    fig, ax = new_figure_3d(size=(8.0, 6.0), rect=(0.0, 0.0, 0.72, 0.92))
    fig.legend(handles=_legend_handles(scene, flat), loc="upper left",
               bbox_to_anchor=(0.7, 0.85), fontsize=8, frameon=False)
    writer: Any = (animation.PillowWriter(fps=int(fps)) if suffix == ".gif"
                   else animation.FFMpegWriter(fps=int(fps)))
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with writer.saving(fig, os.fspath(out), dpi):
            for i, k in enumerate(steps):
                ax.cla()
                ax.computed_zorder = False
                _draw_paths(ax, scene)
                _draw_bodies(ax, scene, int(k), 1.0, label=False)
                for p in prims[int(k)]:
                    _draw_primitive(ax, p, 1.0)
                _draw_labels(ax, scene, int(k))
                _setup_axes(ax, scene, lo, hi, None)
                ax.set_title(f"{traj.mechanism.name}   t = {traj.time[k]:.3f} s   "
                             f"(frame {i + 1}/{len(steps)})", fontsize=10)
                writer.grab_frame()
    finally:
        fig.clear()
    return out
